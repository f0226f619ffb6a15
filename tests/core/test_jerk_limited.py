"""Third-order (jerk-limited) state-to-state plans against ruckig, case by case and on a grid.

ruckig is the oracle for every duration: each axis's own minimum (its Step 1, all profile cases
and the brake), the common duration of ``time`` (over blocked intervals) and ``phase``. The
profile of a synchronized axis is ours (the convex combination of two extremal profiles), so it
is checked on its own terms: the end state, every limit on a fine grid (the jerk by finite
differences of the acceleration), continuity of p, v and a at every phase boundary.
"""

from __future__ import annotations

import numpy as np
import pytest
import ruckig

from core.errors import InvalidInput
from core.motion import plan_state_to_state
from core.motion.profile import evaluate_profiles
from core.motion.third_order import ThirdOrderAxis, brake_phases
from core.motion.third_order_steps import extremal, of_duration

SYNC = {
    "time": ruckig.Synchronization.Time,
    "none": ruckig.Synchronization.No,
    "phase": ruckig.Synchronization.Phase,
}


def ruckig_plan(state, sync: str):
    """ruckig's trajectory, or None when it refuses the input (a target it cannot arrive in)."""
    p0, v0, a0, pf, vf, af, vmax, amax, jmax = (list(np.atleast_1d(x)) for x in state)
    dofs = len(p0)
    inp = ruckig.InputParameter(dofs)
    inp.current_position, inp.current_velocity, inp.current_acceleration = p0, v0, a0
    inp.target_position, inp.target_velocity, inp.target_acceleration = pf, vf, af
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = vmax, amax, jmax
    inp.synchronization = SYNC[sync]
    trajectory = ruckig.Trajectory(dofs)
    try:
        result = ruckig.Ruckig(dofs).calculate(inp, trajectory)
    except ruckig.RuckigError:
        return None
    assert result in (ruckig.Result.Working, ruckig.Result.Finished), result
    return trajectory


def random_states(seed: int, count: int, m: int, *, beyond: bool = True):
    """Random states with nonzero start/target velocities and accelerations, some starts
    beyond the limits (a brake), some targets at rest."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        vmax, amax, jmax = rng.uniform(0.2, 5, m), rng.uniform(0.1, 4, m), rng.uniform(0.1, 10, m)
        reach = 1.2 if beyond else 1.0
        p0, pf = rng.uniform(-10, 10, m), rng.uniform(-10, 10, m)
        v0 = rng.uniform(-reach, reach, m) * vmax
        a0 = rng.uniform(-reach, reach, m) * amax * (rng.random(m) > 0.2)
        vf = rng.uniform(-1, 1, m) * vmax * (rng.random(m) > 0.2)
        af = rng.uniform(-1, 1, m) * amax * (rng.random(m) > 0.3)
        yield p0, v0, a0, pf, vf, af, vmax, amax, jmax


def plan(state, sync: str, **sampling):
    p0, v0, a0, pf, vf, af, vmax, amax, jmax = state
    return plan_state_to_state(
        current_position=p0,
        target_position=pf,
        current_velocity=v0,
        target_velocity=vf,
        current_acceleration=a0,
        target_acceleration=af,
        max_velocity=list(vmax),
        max_acceleration=list(amax),
        max_jerk=list(jmax),
        synchronization=sync,
        **(sampling or {"at_times": [0.0]}),
    )


def check_profiles(result, state) -> None:
    """Limits on a fine grid (after any inevitable overspeed at the start), continuity, ends."""
    _, v0, a0, pf, vf, af, vmax, amax, jmax = state
    for i, prof in enumerate(result.profiles):
        # each axis until its own arrival (past it, it cruises on at its target velocity)
        t = np.linspace(0.0, prof.total, 6001)
        _, v, a, j = (x[0] for x in evaluate_profiles([prof], t))
        # a start beyond the limits (or bound to pass them: a0 too large to ramp down before
        # the velocity passes V) is brought back by the brake; the velocity may still be on its
        # way back in the first ramp and hold after it (as in ruckig), never later
        beyond = abs(v0[i] + a0[i] * abs(a0[i]) / (2 * jmax[i])) > vmax[i] or abs(v0[i]) > vmax[i]
        braked = [k for k, kind in enumerate(prof.kinds) if kind == "brake"]
        settle = 0.0
        if braked:
            k = braked[-1] + 3
            settle = prof.start[k] if k < prof.start.size else prof.total
        assert braked or not (beyond or abs(a0[i]) > amax[i])
        later = t >= settle
        assert np.max(np.abs(v[later]), initial=0) <= vmax[i] * (1 + 1e-9)
        assert np.max(np.abs(a[later]), initial=0) <= amax[i] * (1 + 1e-9)
        assert np.max(np.abs(j)) <= jmax[i] * (1 + 1e-9)
        da = np.abs(np.diff(a)) / np.diff(t)
        assert np.max(da, initial=0) <= jmax[i] * (1 + 1e-9)
        for k in range(1, prof.start.size):  # p, v and a continuous at every boundary
            tau, j_k = prof.duration[k - 1], prof.jerk[k - 1]
            p_k, v_k, a_k = prof.position[k - 1], prof.velocity[k - 1], prof.acceleration[k - 1]
            scale = 1 + abs(prof.position[k]) + vmax[i] * prof.total
            assert p_k + tau * (v_k + tau * (a_k / 2 + tau * j_k / 6)) == pytest.approx(
                prof.position[k], abs=1e-12 * scale
            )
            assert v_k + tau * (a_k + tau * j_k / 2) == pytest.approx(
                prof.velocity[k], abs=1e-12 * (1 + abs(prof.velocity[k]))
            )
            assert a_k + tau * j_k == pytest.approx(prof.acceleration[k], abs=1e-12 * amax[i])
        assert prof.end == pytest.approx([pf[i], vf[i], af[i]], abs=1e-8)


# ---- known values -------------------------------------------------------------------------


def test_rest_to_rest_s_curve_closed_form() -> None:
    # 2 m at V = 1, A = 1, J = 2: ramps of 0.5 s, holds of 0.5 s, cruise 1 s: 4 s
    r = plan(([0.0], [0.0], [0.0], [2.0], [0.0], [0.0], [1.0], [1.0], [2.0]), "none")
    assert r.duration == pytest.approx(3.5)
    kinds = [(ph.kind, ph.limit) for ph in r.phases[0]]
    assert kinds == [
        ("jerk", "jerk"),
        ("accelerate", "acceleration"),
        ("jerk", "jerk"),
        ("cruise", "velocity"),
        ("jerk", "jerk"),
        ("decelerate", "acceleration"),
        ("jerk", "jerk"),
    ]
    assert [ph.end for ph in r.phases[0]] == pytest.approx([0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5])
    assert r.profile == "jerk-limited" and r.n == [None]


def test_brake_from_beyond_the_acceleration_limit() -> None:
    # a0 = 3 > A = 1: ramp down at -J = -2 for 1 s (v grows by 2) ...
    phases = brake_phases(0.0, 3.0, 5.0, 1.0, 2.0)
    assert phases == [(pytest.approx(1.0), -2.0)]
    # ... unless the velocity would pass V first: then brake the velocity
    assert brake_phases(0.0, 3.0, 1.0, 1.0, 2.0)[0][1] == -2.0


# ---- against ruckig, case by case -----------------------------------------------------------


def test_every_extremal_case_occurs_and_equals_ruckig() -> None:
    """Step 1 on 3,000 random single axes: the minimum equals ruckig's, and each profile case
    (cruise at V or not, acceleration limit reached at the start, the end, both, neither,
    a brake) is exercised many times."""
    cases: dict[str, int] = {}
    compared = 0
    for state in random_states(41, 3000, 1):
        theirs = ruckig_plan(state, "none")
        if theirs is None:
            continue
        axis = ThirdOrderAxis(*(float(x[0]) for x in state))
        T, _ = ThirdOrderAxis.timings([axis])[0]
        assert T == pytest.approx(theirs.duration, abs=1e-8), state
        compared += 1
        best = min(axis.extremal(), key=lambda item: item[0])[1]
        holds = [dt > 0 for dt, j in best if j == 0.0]
        kind = "brake" if brake_phases(*(float(state[k][0]) for k in (1, 2, 6, 7, 8))) else ""
        kind += "vel" if any(dt > 0 and j == 0.0 for dt, j in best[3:4]) else ""
        kind += f"holds{sum(holds)}"
        cases[kind] = cases.get(kind, 0) + 1
    assert compared >= 2000
    for name in ("vel", "holds0", "holds1", "holds2", "brake"):
        assert sum(v for k, v in cases.items() if name in k) >= 30, cases


@pytest.mark.parametrize("sync", ["time", "none", "phase"])
def test_synchronized_durations_equal_ruckig(sync) -> None:
    compared = blocked = 0
    for state in random_states({"time": 42, "none": 43, "phase": 44}[sync], 1300, 3):
        theirs = ruckig_plan(state, sync)
        if theirs is None:  # a target state the limits cannot arrive in: refused by both
            with pytest.raises(InvalidInput, match="target_"):
                plan(state, sync)
            continue
        ours = plan(state, sync, samples=3)
        assert ours.duration == pytest.approx(theirs.duration, abs=1e-8)
        assert ours.minimum_durations == pytest.approx(
            list(theirs.independent_min_durations), abs=1e-8
        )
        compared += 1
        blocked += any(ours.blocked_intervals)
        if compared <= 150:
            check_profiles(ours, state)
    assert compared >= 1000 and blocked >= 30


def test_phase_synchronization_follows_ruckig_where_it_holds() -> None:
    rng = np.random.default_rng(45)
    held = 0
    for state in random_states(46, 1000, 1, beyond=False):
        p0, v0, a0, pf, vf, af, vmax, amax, jmax = state
        s = np.r_[1.0, rng.uniform(-1.5, 1.5, 2)]
        start = np.r_[p0, rng.uniform(-5, 5, 2)]
        limits = [
            np.r_[lim, rng.uniform(lo, hi, 2)]
            for lim, lo, hi in ((vmax, 0.2, 5), (amax, 0.1, 4), (jmax, 0.1, 10))
        ]
        # the copies' own limits must allow their start and target states
        limits[0] = np.maximum(limits[0], np.abs(np.r_[v0, vf]).max() * np.abs(s) * 1.01)
        limits[1] = np.maximum(limits[1], np.abs(np.r_[a0, af]).max() * np.abs(s) * 1.01)
        limits[2] = np.maximum(limits[2], jmax * np.abs(s) * 0.5)
        scaled = (start, v0 * s, a0 * s, start + (pf - p0) * s, vf * s, af * s, *limits)
        theirs = ruckig_plan(scaled, "phase")
        if theirs is None:
            continue
        ours = plan(scaled, "phase", samples=40)
        assert ours.duration == pytest.approx(theirs.duration, abs=1e-8)
        times = [p.t for p in theirs.profiles[0]]
        if all(np.allclose(t, times[0], rtol=0, atol=1e-12) for t in times):
            held += 1
            assert ours.synchronization_fallback is None
            for k, t in enumerate(ours.time):
                assert ours.position[:, k] == pytest.approx(theirs.at_time(t)[0], abs=1e-8)
    assert held >= 150


def test_steps_end_on_the_target_and_combine_within_the_limits() -> None:
    """Step 1's profiles add up to their durations and end on the target; step 2's profile of
    any duration between the minimum and the next extremal one takes exactly that long."""
    for state in random_states(47, 300, 1):
        axis = ThirdOrderAxis(*(float(x[0]) for x in state))
        if abs(axis.vf - axis.af * abs(axis.af) / (2 * axis.jmax)) > axis.vmax:
            continue  # a target state the limits cannot arrive in (refused by the planner)
        _, _, args = axis._problem()  # after any brake
        V, A, J = args[5:]
        durations, profiles, n = extremal(*args)
        assert n >= 1
        for k in range(n):
            assert profiles[k, :, 0].sum() == pytest.approx(durations[k])
            assert profiles[k, :, 0].min() >= 0.0
        T = durations[0] * 1.5 + 0.1
        phases, count = of_duration(T, *args)
        if count < 0:  # a blocked duration: no profile, and the axis says so
            tb = sum(dt for dt, _ in brake_phases(axis.v0, axis.a0, V, A, J))
            _, blocked = ThirdOrderAxis.timings([axis])[0]
            assert any(lo < T + tb < hi for lo, hi in blocked)
            continue
        assert phases[:count, 0].sum() == pytest.approx(T, rel=1e-12)
        assert abs(phases[:count, 1]).max() <= J * (1 + 1e-12)


def test_bad_third_order_input() -> None:
    body = {
        "current_position": [0.0],
        "target_position": [1.0],
        "max_velocity": 1.0,
        "max_acceleration": 1.0,
        "max_jerk": 2.0,
    }
    with pytest.raises(InvalidInput, match=r"target_acceleration\[0\] = 2 m/s² exceeds"):
        plan_state_to_state(**body, target_acceleration=[2.0])
    with pytest.raises(InvalidInput, match=r"cannot be arrived in"):
        plan_state_to_state(**body, target_velocity=[0.9], target_acceleration=[-1.0])
    with pytest.raises(InvalidInput, match=r"current_acceleration needs max_jerk"):
        plan_state_to_state(**{**body, "max_jerk": None}, current_acceleration=[0.5])
    with pytest.raises(
        InvalidInput, match=r"max_jerk.0 = -1 must be a finite number in \(0, 1000000\]"
    ):
        plan_state_to_state(**{**body, "max_jerk": [-1.0]})


def test_extreme_magnitudes_give_a_plan_or_a_domain_error() -> None:
    """Limits and states across the accepted ranges (1e-9 .. 1e6, subnormal distances): every
    request is planned with finite samples, or refused with a DomainError (a 422), never
    another exception (a 500)."""
    from itertools import product

    from core.errors import DomainError

    planned = 0
    for vm, am, jm, pf, v0, a0 in product(
        (1e-9, 1.0, 1e3),
        (1e-9, 1.0, 1e4),
        (None, 1e-9, 1.0, 1e6),
        (1e-320, 1.0, 1e6),
        (0.0, -1e3, 0.5),
        (0.0, 1e4, -1.0),
    ):
        try:
            r = plan_state_to_state(
                current_position=[0.0],
                target_position=[pf],
                current_velocity=[v0],
                current_acceleration=None if jm is None else [a0],
                max_velocity=vm,
                max_acceleration=am,
                max_jerk=jm,
                samples=3,
            )
        except DomainError:
            continue
        assert np.all(np.isfinite(r.position)) and np.all(np.isfinite(r.velocity))
        planned += 1
    assert planned >= 100


def test_step_1_does_not_depend_on_what_its_reused_buffers_held():
    """``timings`` reuses one workspace from axis to axis: every candidate must be written
    whole. Buffers filled with NaN and with zeros give the same durations and profiles."""
    from core.motion.third_order_steps import sorted_extremal, workspace

    for state in random_states(48, 200, 1):
        axis = ThirdOrderAxis(*(float(x[0]) for x in state))
        _, _, args = axis._problem()
        answers = []
        for fill in (0.0, np.nan):
            cand, roots, durations, kept = workspace()
            for buffer in (cand, roots, durations):
                buffer.fill(fill)
            n = sorted_extremal(*args, cand, roots, durations, kept)
            answers.append((durations[:n].tolist(), cand[kept[:n]].tolist()))
        assert answers[0] == answers[1]
        reachable = abs(axis.vf - axis.af * abs(axis.af) / (2 * axis.jmax)) <= axis.vmax
        assert len(answers[0][0]) >= 1 or not reachable
