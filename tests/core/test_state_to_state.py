"""Second-order state-to-state plans against ruckig, closed forms, and the limits on a fine grid.

ruckig (test-only, max_jerk left infinite: acceleration-limited profiles) is the oracle for the
durations: each axis's own minimum (synchronization ``none``), the common duration of ``time``
(which must step over each axis's blocked intervals) and, where ruckig's phase synchronization
holds (every DoF shares the limiting DoF's phase times), the sampled straight-line motion.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import ruckig

from core.errors import Infeasible, InvalidInput
from core.motion import plan_state_to_state
from core.motion.profile import evaluate_profiles
from core.motion.second_order import SecondOrderAxis

SYNC = {
    "time": ruckig.Synchronization.Time,
    "none": ruckig.Synchronization.No,
    "phase": ruckig.Synchronization.Phase,
}


def ruckig_plan(p0, v0, pf, vf, vmax, amax, sync: str):
    dofs = len(p0)
    inp = ruckig.InputParameter(dofs)
    inp.current_position, inp.current_velocity = list(p0), list(v0)
    inp.target_position, inp.target_velocity = list(pf), list(vf)
    inp.max_velocity, inp.max_acceleration = list(vmax), list(amax)
    inp.synchronization = SYNC[sync]
    trajectory = ruckig.Trajectory(dofs)
    result = ruckig.Ruckig(dofs).calculate(inp, trajectory)
    assert result in (ruckig.Result.Working, ruckig.Result.Finished), result
    return trajectory


def random_states(seed: int, count: int, m: int, *, overspeed: bool = True):
    """Random start and target states; some starts beyond the velocity limit (a brake)."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        vmax = rng.uniform(0.2, 5.0, m)
        amax = rng.uniform(0.1, 4.0, m)
        p0 = rng.uniform(-10, 10, m)
        pf = np.where(rng.random(m) < 0.2, p0 + rng.uniform(-0.1, 0.1, m), rng.uniform(-10, 10, m))
        v0 = rng.uniform(-1.3 if overspeed else -1.0, 1.3 if overspeed else 1.0, m) * vmax
        vf = rng.uniform(-1, 1, m) * vmax * (rng.random(m) > 0.1)
        yield p0, v0, pf, vf, vmax, amax


def plan(p0, v0, pf, vf, vmax, amax, sync: str, **sampling):
    return plan_state_to_state(
        current_position=p0,
        target_position=pf,
        current_velocity=v0,
        target_velocity=vf,
        max_velocity=list(vmax),
        max_acceleration=list(amax),
        synchronization=sync,
        **(sampling or {"at_times": [0.0]}),
    )


def assert_within_limits_on_a_fine_grid(result, vmax, amax, box=None) -> None:
    """Every sample within every limit (1e-9 relative), the acceleration also by differences."""
    T = result.duration
    t = np.linspace(0.0, T, 4001)
    p, v, a, _ = evaluate_profiles(result.profiles, t)
    v0 = np.asarray(result.current_velocity)
    braking = np.abs(v0) > vmax  # a brake starts beyond the limit and only slows down
    for i in range(len(vmax)):
        bound = max(vmax[i], abs(v0[i])) if braking[i] else vmax[i]
        assert np.max(np.abs(v[i])) <= bound * (1 + 1e-9)
        assert np.max(np.abs(a[i])) <= amax[i] * (1 + 1e-9)
        dv = np.abs(np.diff(v[i])) / np.diff(t)
        assert np.max(dv, initial=0.0) <= amax[i] * (1 + 1e-9)
        if box is not None:
            assert box[0][i] - 1e-9 <= p[i].min() and p[i].max() <= box[1][i] + 1e-9
    # after the brake the speed is within the limit
    for i, prof in enumerate(result.profiles):
        after = t >= prof.start[1] if prof.kinds[0] == "brake" and prof.start.size > 1 else t >= 0
        assert np.max(np.abs(v[i][after]), initial=0.0) <= vmax[i] * (1 + 1e-9)


def assert_continuous(result) -> None:
    """Position and velocity agree on both sides of every phase boundary."""
    for prof in result.profiles:
        for k in range(1, prof.start.size):
            tau = prof.duration[k - 1]
            p = prof.position[k - 1] + tau * (
                prof.velocity[k - 1] + tau * prof.acceleration[k - 1] / 2
            )
            v = prof.velocity[k - 1] + tau * prof.acceleration[k - 1]
            scale = 1.0 + abs(prof.position[k]) + abs(prof.velocity[k]) * prof.total
            assert abs(p - prof.position[k]) <= 1e-12 * scale
            assert abs(v - prof.velocity[k]) <= 1e-12 * (1.0 + abs(prof.velocity[k]))


# ---- known values -------------------------------------------------------------------------


def test_cruise_then_stop_and_brake_first_closed_forms() -> None:
    # already at 1 m/s = max_velocity: cruise 0.5 m, then 1 s of deceleration covers 0.5 m
    r = plan([0.0], [1.0], [1.0], [0.0], [1.0], [1.0], "none", samples=3)
    assert r.duration == 1.5 and r.position[0].tolist() == [0.0, 0.71875, 1.0]
    assert [ph.kind for ph in r.phases[0]] == ["cruise", "decelerate"]
    assert [ph.limit for ph in r.phases[0]] == ["velocity", "acceleration"]
    # 3 m/s against a 1 m/s limit: brake 2 s (4 m), reverse from 1 to -1 m/s (2 s, 0 m), cruise
    # back 2.5 m at -1 m/s, stop in 1 s (0.5 m): 7.5 s, overshooting to 4.5 m
    r = plan([0.0], [3.0], [1.0], [0.0], [1.0], [1.0], "none")
    assert r.duration == pytest.approx(7.5, abs=1e-12)
    assert [ph.kind for ph in r.phases[0]] == ["brake", "decelerate", "cruise", "decelerate"]
    assert r.overshoot == [True] and r.position_extrema[0].tolist() == pytest.approx([0.0, 4.5])


def test_rest_to_rest_axes_report_their_n_period_timing() -> None:
    # 2 m at v = a = 1 takes 3 s: n = 3, phase times [1, 2]; the 1 m axis is stretched to 3 s
    r = plan([0.0, 0.0], [0.0, 0.0], [2.0, 1.0], [0.0, 0.0], [1.0, 1.0], [1.0, 1.0], "time")
    assert r.duration == 3.0 and r.n[0] == pytest.approx(3.0)
    assert r.phase_times[0] == pytest.approx([1.0, 2.0])
    # axis 1 cruises below its limit for synchronization: c = (3 - sqrt(5))/2
    c = (3 - math.sqrt(5)) / 2
    assert r.n[1] == pytest.approx(3.0 / c) and r.phases[1][1].limit == "synchronization"
    moving = plan([0.0], [0.5], [1.0], [0.0], [1.0], [1.0], "none")
    assert moving.n == [None] and moving.phase_times[0] == [p.start for p in moving.phases[0][1:]]


# ---- against ruckig -----------------------------------------------------------------------


def test_minimum_durations_equal_ruckig_with_start_and_target_velocities() -> None:
    braking = 0
    for p0, v0, pf, vf, vmax, amax in random_states(11, 1200, 1):
        ours = plan(p0, v0, pf, vf, vmax, amax, "none")
        theirs = ruckig_plan(p0, v0, pf, vf, vmax, amax, "none")
        assert ours.duration == pytest.approx(theirs.duration, abs=1e-8)
        assert ours.position[0, 0] == p0[0]
        braking += abs(v0[0]) > vmax[0]
    assert 100 < braking < 400  # the brake is exercised, and so are the starts within limits


def test_time_synchronization_equals_ruckig_over_blocked_intervals() -> None:
    with_blocked = 0
    for p0, v0, pf, vf, vmax, amax in random_states(12, 1000, 3):
        ours = plan(p0, v0, pf, vf, vmax, amax, "time")
        theirs = ruckig_plan(p0, v0, pf, vf, vmax, amax, "time")
        assert ours.duration == pytest.approx(theirs.duration, abs=1e-8)
        assert ours.minimum_durations == pytest.approx(
            list(theirs.independent_min_durations), abs=1e-8
        )
        assert ours.axis_durations == pytest.approx([ours.duration] * 3, abs=1e-9)
        with_blocked += any(ours.blocked_intervals)
    assert with_blocked >= 50  # enough plans had to avoid a blocked interval


def test_phase_synchronization_follows_ruckig_where_it_holds() -> None:
    rng = np.random.default_rng(13)
    held = 0
    for p0, v0, pf, vf, vmax, amax in random_states(14, 1000, 1, overspeed=False):
        # collinear inputs: the same displacement and velocities scaled per axis
        s = np.r_[1.0, rng.uniform(-1.5, 1.5, 2)]
        start = np.r_[p0, rng.uniform(-5, 5, 2)]
        dp = (pf - p0) * s
        v0s, vfs = v0 * s, vf * s
        vm = np.r_[vmax, rng.uniform(0.2, 5.0, 2)]
        am = np.r_[amax, rng.uniform(0.1, 4.0, 2)]
        vm = np.maximum(vm, np.maximum(np.abs(v0s), np.abs(vfs)))
        theirs = ruckig_plan(start, v0s, start + dp, vfs, vm, am, "phase")
        ours = plan(start, v0s, start + dp, vfs, vm, am, "phase", samples=50)
        assert ours.duration == pytest.approx(theirs.duration, abs=1e-8)
        times = [p.t for p in theirs.profiles[0]]
        if all(np.allclose(t, times[0], rtol=0, atol=1e-12) for t in times):
            held += 1
            assert ours.synchronization_fallback is None
            for k, t in enumerate(ours.time):
                position = theirs.at_time(t)[0]
                assert ours.position[:, k] == pytest.approx(position, abs=1e-8)
    assert held >= 300


def test_limits_continuity_and_targets_of_random_plans() -> None:
    for sync, seed in (("time", 21), ("phase", 22), ("none", 23)):
        for p0, v0, pf, vf, vmax, amax in random_states(seed, 150, 3):
            r = plan(p0, v0, pf, vf, vmax, amax, sync, samples=3)
            assert_within_limits_on_a_fine_grid(r, vmax, amax)
            assert_continuous(r)
            for i, prof in enumerate(r.profiles):  # each axis at its own arrival
                # the integrated phases end on the target (the sampled end state is exact)
                tau = prof.duration[-1]
                last = prof.position[-1] + tau * (
                    prof.velocity[-1] + tau * prof.acceleration[-1] / 2
                )
                assert last == pytest.approx(pf[i], abs=1e-9)
                assert prof.velocity[-1] + tau * prof.acceleration[-1] == pytest.approx(
                    vf[i], abs=1e-9
                )
            if sync != "none":
                assert r.position[:, -1].tolist() == list(pf)  # the last sample is the target


# ---- position limits and bad input ----------------------------------------------------------


def test_position_limits_hold_or_name_the_axis() -> None:
    box = ([-1.0, -5.0], [1.2, 5.0])
    ok = plan_state_to_state(
        current_position=[0.0, 0.0],
        target_position=[1.0, 2.0],
        current_velocity=[1.0, 0.0],
        max_velocity=1.0,
        max_acceleration=1.0,
        position_limits=box,
        synchronization="time",
    )
    assert_within_limits_on_a_fine_grid(ok, [1.0, 1.0], [1.0, 1.0], box)
    # 1 m/s toward a wall 0.3 m away needs 0.5 m to stop
    with pytest.raises(Infeasible, match=r"axis 0 .*above max\[0\] = 0.3 m") as err:
        plan_state_to_state(
            current_position=[0.0, 0.0],
            target_position=[0.0, 2.0],
            current_velocity=[1.0, 0.0],
            max_velocity=1.0,
            max_acceleration=1.0,
            position_limits=([-1.0, -5.0], [0.3, 5.0]),
        )
    assert err.value.loc == ("position_limits", "max", 0)
    with pytest.raises(InvalidInput, match=r"target_position\[1\] = 2 m is outside"):
        plan_state_to_state(
            current_position=[0.0, 0.0],
            target_position=[0.0, 2.0],
            max_velocity=1.0,
            max_acceleration=1.0,
            position_limits=([-1.0, -1.0], [1.0, 1.0]),
        )


@pytest.mark.parametrize(
    "extra, match",
    [
        ({"target_velocity": [2.0]}, r"target_velocity\[0\] = 2 m/s exceeds max_velocity\[0\]"),
        ({"current_velocity": [0.0, 1.0]}, r"current_velocity has 2 values"),
        ({"n": 3.0}, r"n belongs to the n-period family"),
        ({"duration": 3.0}, r"duration belongs to the n-period family"),
        ({"max_acceleration": None}, r"needs max_acceleration"),
        ({"position_limits": ([1.0], [0.0])}, r"min\[0\] = 1 m is above max\[0\] = 0 m"),
    ],
)
def test_bad_input_names_the_field(extra, match) -> None:
    body = {
        "current_position": [0.0],
        "target_position": [0.5],
        "current_velocity": [0.0],
        "max_velocity": 1.0,
        "max_acceleration": 1.0,
    }
    with pytest.raises(InvalidInput, match=match):
        plan_state_to_state(**{**body, **extra})


def test_single_axis_timing_is_consistent_with_its_feasibility_test() -> None:
    """The blocked intervals are exactly the infeasible durations between extremal ones."""
    for p0, v0, pf, vf, vmax, amax in random_states(31, 300, 1):
        axis = SecondOrderAxis(p0[0], v0[0], pf[0], vf[0], vmax[0], amax[0])
        shortest, blocked = SecondOrderAxis.timings([axis])[0]
        assert not axis.feasible(shortest * (1 - 1e-6) - 1e-9)
        for left, right in blocked:
            assert axis.feasible(left) and axis.feasible(right)
            assert not axis.feasible(0.5 * (left + right))
        last = max([shortest] + [right for _, right in blocked])
        assert axis.feasible(last + 1.0) and axis.feasible(2 * last + 100.0)
