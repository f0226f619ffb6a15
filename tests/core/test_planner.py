"""Multi-axis plans: modes, synchronization (against ruckig), sampling, errors, properties.

ruckig (test-only) is the independent oracle for the time-optimal durations: with ``max_jerk``
left infinite it plans acceleration-limited rest-to-rest profiles, the closed-form trapezoid or
triangle, for Time synchronization (all DoFs arrive together) and None (each its own minimum).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import ruckig
from hypothesis import given
from hypothesis import strategies as st

from core import conventions as cv
from core.errors import Infeasible, InvalidInput
from core.motion import plan_trapezoid, sample_times
from core.motion import trapezoid as tz
from core.motion.planner import LIMIT_RTOL


def ruckig_durations(current, target, vmax, amax, sync: str) -> tuple[float, list[float]]:
    dofs = len(current)
    inp = ruckig.InputParameter(dofs)
    inp.current_position = list(current)
    inp.target_position = list(target)
    inp.max_velocity = list(vmax)
    inp.max_acceleration = list(amax)  # max_jerk stays inf: acceleration-limited profiles
    inp.synchronization = {"time": ruckig.Synchronization.Time, "none": ruckig.Synchronization.No}[
        sync
    ]
    trajectory = ruckig.Trajectory(dofs)
    result = ruckig.Ruckig(dofs).calculate(inp, trajectory)
    assert result in (ruckig.Result.Working, ruckig.Result.Finished)
    return trajectory.duration, list(trajectory.independent_min_durations)


def random_moves(seed: int, count: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        m = int(rng.integers(1, 7))
        current = rng.uniform(-50, 50, m)
        target = current + rng.uniform(-60, 60, m) * (rng.random(m) > 0.1)  # some zero moves
        # short moves too, so that both the triangle and the trapezoid regime occur
        target = np.where(rng.random(m) < 0.3, current + rng.uniform(-0.5, 0.5, m), target)
        vmax = rng.uniform(0.2, 5.0, m)
        amax = rng.uniform(0.1, 4.0, m)
        yield current, target, vmax, amax


def test_random_moves_cover_both_regimes() -> None:
    triangle = trapezoid = 0
    for current, target, vmax, amax in random_moves(7, 300):
        d = np.abs(target - current)
        moving = d > 0
        triangle += int(np.sum(moving & (d < vmax**2 / amax)))
        trapezoid += int(np.sum(moving & (d >= vmax**2 / amax)))
    assert triangle > 100 and trapezoid > 100


@pytest.mark.parametrize("sync", ["time", "none"])
def test_durations_equal_ruckig(sync: str) -> None:
    for current, target, vmax, amax in random_moves(7, 300):
        plan = plan_trapezoid(
            current_position=current,
            target_position=target,
            max_velocity=vmax,
            max_acceleration=amax,
            synchronization=sync,
            samples=2,
        )
        duration, per_axis = ruckig_durations(current, target, vmax, amax, sync)
        assert plan.duration == pytest.approx(duration, rel=0, abs=1e-9)
        if sync == "none":
            np.testing.assert_allclose(plan.axis_durations, per_axis, rtol=0, atol=1e-9)
        else:
            assert np.all(plan.axis_durations == plan.duration)


def test_phase_is_never_faster_than_time_and_shares_one_profile() -> None:
    slower = 0
    for current, target, vmax, amax in random_moves(11, 300):
        kw = dict(current_position=current, target_position=target, max_velocity=vmax,
                  max_acceleration=amax, samples=2)  # fmt: skip
        phase = plan_trapezoid(**kw, synchronization="phase")
        time = plan_trapezoid(**kw, synchronization="time")
        assert phase.duration >= time.duration * (1 - 1e-12)
        slower += phase.duration > time.duration * (1 + 1e-9)
        assert np.all(phase.n == phase.n[0]) and np.all(phase.axis_durations == phase.duration)
        # the shared (n, tf) is the best one: no n on a grid does better for all axes at once
        d = np.abs(target - current)
        A, B2 = tz.velocity_terms(d, vmax), tz.acceleration_terms(d, amax)
        grid = np.linspace(2.0, max(3.0, 3 * phase.n[0]), 4001)
        best = tz.minimum_duration_for_n(A[:, None], B2[:, None], grid).max(axis=0).min()
        assert phase.duration <= best * (1 + 1e-12)
    assert slower > 50  # the comparison is not vacuous


def test_crane_move_phase_loss_and_time_sync_recovers_it() -> None:
    """A pallet crane (travel 4 m/s, lift 1 m/s, both 0.5 m/s²), 44 m along and 17 m up.

    Travel is acceleration-bound and lift velocity-bound, so one shared n suits neither.
    """
    kw = dict(current_position=[0.0, 0.0], target_position=[44.0, 17.0],
              max_velocity=[4.0, 1.0], max_acceleration=[0.5, 0.5], samples=2)  # fmt: skip
    phase = plan_trapezoid(**kw)
    time = plan_trapezoid(**kw, synchronization="time")
    duration, per_axis = ruckig_durations([0, 0], [44, 17], [4, 1], [0.5, 0.5], "time")
    assert time.duration == pytest.approx(duration, abs=1e-9)
    np.testing.assert_allclose(per_axis, [44 / 4 + 4 / 0.5, 17 / 1 + 1 / 0.5])  # 19 s both
    # phase: A = max(11, 17) s, B² = max(88, 34) s² -> n = 1 + 17²/88, tf = 17 + 88/17
    assert phase.n[0] == pytest.approx(1 + 17**2 / 88)
    assert phase.duration == pytest.approx(17 + 88 / 17)
    assert phase.duration / time.duration == pytest.approx(1.1672, abs=1e-4)


def test_given_n_time_equals_phase_and_none_is_per_axis() -> None:
    kw = dict(current_position=[0.0, 1.0, 2.0], target_position=[10.0, -3.0, 2.0],
              max_velocity=[2.0, 1.0, 1.0], max_acceleration=[1.0, 0.5, 1.0], n=4.0,
              samples=7)  # fmt: skip
    phase = plan_trapezoid(**kw, synchronization="phase")
    time = plan_trapezoid(**kw, synchronization="time")
    none = plan_trapezoid(**kw, synchronization="none")
    for field in ("n", "axis_durations", "peak_velocity", "peak_acceleration", "position"):
        np.testing.assert_array_equal(getattr(phase, field), getattr(time, field))
    assert np.all(none.n == 4.0)
    expected = [max(4 / 3 * d / v, 4 * math.sqrt(d / (3 * a))) for d, v, a in
                [(10.0, 2.0, 1.0), (4.0, 1.0, 0.5), (0.0, 1.0, 1.0)]]  # fmt: skip
    np.testing.assert_allclose(none.axis_durations, expected, rtol=1e-14)
    assert phase.duration == pytest.approx(max(expected))


def test_zero_displacement_axis_stays_put() -> None:
    for sync in ("phase", "time", "none"):
        plan = plan_trapezoid(current_position=[1.0, 2.0], target_position=[1.0, 5.0],
                              max_velocity=1.0, max_acceleration=1.0,
                              synchronization=sync)  # fmt: skip
        assert np.all(plan.position[0] == 1.0) and np.all(plan.velocity[0] == 0.0)
        assert np.all(plan.acceleration[0] == 0.0) and plan.peak_velocity[0] == 0.0
        assert plan.axis_durations[0] == (0.0 if sync == "none" else plan.duration)
    all_zero = plan_trapezoid(current_position=[3.0], target_position=[3.0], max_velocity=1.0,
                              max_acceleration=1.0, sample_period=0.1)  # fmt: skip
    assert all_zero.duration == 0.0 and all_zero.time.tolist() == [0.0]
    paper = plan_trapezoid(current_position=[3.0], target_position=[3.0], duration=2.0, n=3.0)
    assert np.all(paper.position == 3.0) and paper.duration == 2.0


def test_paper_mode_checks_limits_and_names_the_shortest_duration() -> None:
    kw = dict(current_position=[0.0, 0.0], target_position=[2.0, 9.0], n=3.0)
    with pytest.raises(Infeasible) as err:
        plan_trapezoid(**kw, duration=4.0, max_velocity=[5.0, 2.0], max_acceleration=10.0)
    msg = err.value.message
    assert err.value.loc == ("duration",)
    # axis 1 peaks at 1.5·9/4 = 3.375 m/s > 2 m/s; shortest for n = 3: 1.5·9/2 = 6.75 s
    assert "axis 1" in msg and "max_velocity[1] = 2" in msg and "3.375" in msg
    shortest = float(re.search(r"shortest feasible duration .* is ([0-9.e+-]+) s", msg).group(1))
    assert shortest == pytest.approx(6.75)
    ok = plan_trapezoid(**kw, duration=shortest, max_velocity=[5.0, 2.0], max_acceleration=10.0)
    assert abs(ok.peak_velocity[1]) == pytest.approx(2.0)
    with pytest.raises(Infeasible, match=r"max_acceleration\[0\] = 0.1"):
        plan_trapezoid(**kw, duration=4.0, max_acceleration=[0.1, 100.0])  # one limit alone


def test_stretch_takes_exactly_the_duration_with_the_smallest_feasible_n() -> None:
    kw = dict(current_position=[0.0, 0.0], target_position=[10.0, -4.0],
              max_velocity=[2.0, 1.0], max_acceleration=[1.0, 1.0], samples=501)  # fmt: skip
    fastest = plan_trapezoid(**kw, synchronization="time").duration
    for sync in ("phase", "time", "none"):
        plan = plan_trapezoid(**kw, duration=12.0, synchronization=sync)
        assert plan.mode == "stretch" and np.all(plan.axis_durations == 12.0)
        assert np.all(np.abs(plan.velocity) <= np.array([[2.0], [1.0]]) * (1 + 1e-12))
        assert np.all(np.abs(plan.acceleration) <= 1.0 * (1 + 1e-12))
        for i, d in enumerate((10.0, 4.0)):  # smallest n: A·n/(n-1) = 12 with A = d/v
            A = d / [2.0, 1.0][i]
            assert plan.n[i] == pytest.approx(max(2.0, 12 / (12 - A)) if sync != "phase" else
                                              max(2.0, 12 / (12 - 5.0)))  # fmt: skip
    with pytest.raises(Infeasible) as err:
        plan_trapezoid(**kw, duration=fastest * 0.9, synchronization="time")
    assert err.value.loc == ("duration",)
    assert f"{fastest:.12g}" in err.value.message and "axis 0" in err.value.message
    exact = plan_trapezoid(**kw, duration=fastest, synchronization="time")
    assert exact.n[0] == pytest.approx(1 + 10 * 1 / 4)


def test_phase_stretch_refuses_what_only_time_sync_can_do() -> None:
    kw = dict(current_position=[0.0, 0.0], target_position=[44.0, 17.0],
              max_velocity=[4.0, 1.0], max_acceleration=[0.5, 0.5], samples=2)  # fmt: skip
    time_min = plan_trapezoid(**kw, synchronization="time").duration
    phase_min = plan_trapezoid(**kw).duration
    assert phase_min > time_min
    with pytest.raises(Infeasible, match="synchronization 'phase'"):
        plan_trapezoid(**kw, duration=(time_min + phase_min) / 2)
    plan_trapezoid(**kw, duration=(time_min + phase_min) / 2, synchronization="time")


@pytest.mark.parametrize(
    ("kwargs", "loc", "words"),
    [
        ({}, (), "give duration and n"),
        ({"duration": 2.0}, ("n",), "duration needs n"),
        ({"n": 3.0}, ("duration",), "n needs duration"),
        ({"max_velocity": 1.0}, ("max_acceleration",), "go together"),
        ({"max_acceleration": 1.0, "n": 3.0}, ("max_velocity",), "go together"),
        ({"duration": 2.0, "n": 3.0, "synchronization": "fast"}, ("synchronization",), "one of"),
        ({"duration": 2.0, "n": 1.5}, ("n",), "[2, 1000000]"),
        ({"duration": -2.0, "n": 3.0}, ("duration",), "(0, 1000000]"),
        ({"max_velocity": [1.0, 2.0, 3.0], "max_acceleration": 1.0}, ("max_velocity",), "3 values"),
        ({"max_velocity": [1.0, 0.0], "max_acceleration": 1.0}, ("max_velocity", 1), "(0, 1000]"),
        ({"max_velocity": 1.0, "max_acceleration": math.nan}, ("max_acceleration",), "finite"),
        (
            {"duration": 2.0, "n": 3.0, "samples": 5, "at_times": [1.0]},
            ("at_times",),
            "at most one",
        ),
        ({"duration": 2.0, "n": 3.0, "compare_n": [3.0, 1.0]}, ("compare_n[1]",), "compare_n[1]"),
    ],
)
def test_invalid_combinations_name_the_fields(kwargs, loc, words) -> None:
    with pytest.raises(InvalidInput) as err:
        plan_trapezoid(current_position=[0.0, 0.0], target_position=[1.0, 2.0], **kwargs)
    assert err.value.loc == loc
    assert words in err.value.message


def test_axis_lists_are_checked() -> None:
    with pytest.raises(InvalidInput, match="current_position has 2 axes but target_position has 3"):
        plan_trapezoid(current_position=[0, 0], target_position=[1, 2, 3], duration=1.0, n=2.0)
    with pytest.raises(InvalidInput, match="between 1 and 16"):
        plan_trapezoid(current_position=[0] * 17, target_position=[1] * 17, duration=1.0, n=2.0)
    with pytest.raises(InvalidInput, match=r"target_position\[1\] = inf"):
        plan_trapezoid(current_position=[0, 0], target_position=[1, math.inf], duration=1, n=2)


def test_too_slow_limits_are_refused_not_overflowed() -> None:
    with pytest.raises(Infeasible, match="beyond the bound of 1000000 s"):
        plan_trapezoid(current_position=[0.0], target_position=[1e6], max_velocity=1e-3,
                       max_acceleration=1.0)  # fmt: skip
    # n* = 1 + |D|·a/v² overflows to inf; |D|/a underflows to 0: refused, never inf or NaN out
    for target, vmax in ((1e-300, 1e-306), (5e-324, 1e-3)):
        with pytest.raises(InvalidInput, match="outside double precision") as err:
            plan_trapezoid(current_position=[0.0], target_position=[target], max_velocity=vmax,
                           max_acceleration=1e4)  # fmt: skip
        assert err.value.loc == ("max_velocity", 0)


def test_sampling_options() -> None:
    kw = dict(current_position=[0.0, 5.0], target_position=[3.0, 5.5], duration=2.0, n=3.0)
    default = plan_trapezoid(**kw)
    assert default.time.size == 101 and default.time[0] == 0.0 and default.time[-1] == 2.0
    assert default.position.shape == (2, 101)
    np.testing.assert_array_equal(default.position[:, -1], [3.0, 5.5])
    counted = plan_trapezoid(**kw, samples=2)
    assert counted.time.tolist() == [0.0, 2.0]
    grid = plan_trapezoid(**kw, sample_period=0.3)
    np.testing.assert_allclose(grid.time, [0.0, 0.3, 0.6, 0.9, 1.2, 1.5, 1.8, 2.0])
    on_grid = plan_trapezoid(**kw, sample_period=0.5)
    assert on_grid.time.tolist() == [0.0, 0.5, 1.0, 1.5, 2.0]
    chosen = plan_trapezoid(**kw, at_times=[1.0, 0.0, 7.0, 0.5])
    assert chosen.time.tolist() == [1.0, 0.0, 7.0, 0.5]  # order kept
    assert chosen.position[:, 2].tolist() == [3.0, 5.5]  # past the arrival: the target
    assert chosen.position[0, 1] == 0.0 and chosen.velocity[0, 2] == 0.0
    # an axis that arrives early holds its target while the others move
    none = plan_trapezoid(current_position=[0.0, 0.0], target_position=[1.0, 30.0],
                          max_velocity=1.0, max_acceleration=1.0, synchronization="none",
                          samples=50)  # fmt: skip
    early = none.time >= none.axis_durations[0]
    assert np.all(none.position[0, early] == 1.0) and np.all(none.velocity[0, early] == 0.0)


def test_sample_budget_is_checked_before_allocating() -> None:
    budget = cv.MAX_SAMPLE_VALUES
    assert sample_times(1.0, 2, samples=budget // 2).size == budget // 2
    with pytest.raises(InvalidInput) as err:
        sample_times(1.0, 2, samples=budget // 2 + 1)
    assert err.value.loc == ("samples",) and "1,000,000" in err.value.message
    with pytest.raises(InvalidInput, match="sample_period") as err:
        sample_times(1e6, 16, sample_period=1e-300)  # 1e306 samples: refused, not allocated
    assert err.value.loc == ("sample_period",)
    with pytest.raises(InvalidInput, match="sample_period"):
        sample_times(1e6, 16, sample_period=5e-324)  # the ratio overflows to inf
    with pytest.raises(InvalidInput, match="at_times"):
        sample_times(1.0, 16, at_times=[0.0] * (budget // 16 + 1))
    with pytest.raises(InvalidInput, match=r"at_times\[1\] = -1"):
        sample_times(1.0, 1, at_times=[0.0, -1.0])


def test_compare_n_family() -> None:
    # the paper's Figs 10-12: one duration, n from 2 to 10
    plan = plan_trapezoid(current_position=[0.0], target_position=[1.0], duration=1.0, n=2.0,
                          compare_n=list(range(2, 11)))  # fmt: skip
    assert [alt.n for alt in plan.alternatives] == list(range(2, 11))
    for alt in plan.alternatives:
        n = alt.n
        assert alt.duration == 1.0 and alt.within_limits
        assert alt.peak_velocity[0] == pytest.approx(n / (n - 1))
        assert alt.peak_acceleration[0] == pytest.approx(n * n / (n - 1))
    # with limits in the paper's mode, members beyond the limits are flagged, not refused
    flagged = plan_trapezoid(current_position=[0.0], target_position=[1.0], duration=1.0, n=3.0,
                             max_velocity=1.9, compare_n=[2, 3])  # fmt: skip
    assert [alt.within_limits for alt in flagged.alternatives] == [False, True]
    # minimum-time family: the minimum time for each n
    fam = plan_trapezoid(current_position=[0.0, 0.0], target_position=[10.0, 3.0],
                         max_velocity=[2.0, 1.0], max_acceleration=1.0, compare_n=[2, 3.5, 8],
                         synchronization="none")  # fmt: skip
    for alt in fam.alternatives:
        n = alt.n
        expected = [max(n / (n - 1) * d / v, n * math.sqrt(d / ((n - 1) * 1.0)))
                    for d, v in ((10.0, 2.0), (3.0, 1.0))]  # fmt: skip
        np.testing.assert_allclose(alt.axis_durations, expected, rtol=1e-14)
        assert alt.duration == pytest.approx(max(expected))
    assert fam.alternatives[1].duration == pytest.approx(7.0)  # n* = 3.5 is axis 0's optimum


# ---------------------------------------------------------------- properties (hypothesis)

coordinate = st.floats(-100.0, 100.0, allow_nan=False)
speed = st.floats(0.05, 10.0)
accel = st.floats(0.05, 10.0)


@st.composite
def moves(draw):
    m = draw(st.integers(1, 6))
    current = draw(st.lists(coordinate, min_size=m, max_size=m))
    target = draw(st.lists(coordinate, min_size=m, max_size=m))
    # a share of exact zero moves and of tiny ones
    zero = draw(st.lists(st.sampled_from([False, False, False, True]), min_size=m, max_size=m))
    target = [c if z else t for c, t, z in zip(current, target, zero, strict=True)]
    vmax = draw(st.lists(speed, min_size=m, max_size=m))
    amax = draw(st.lists(accel, min_size=m, max_size=m))
    return current, target, vmax, amax


@given(moves(), st.sampled_from(["phase", "time", "none"]),
       st.none() | st.floats(2.0, 20.0), st.floats(1.0, 2.0))  # fmt: skip
def test_limits_never_exceeded_at_any_sample(move, sync, n, stretch) -> None:
    current, target, vmax, amax = move
    kw = dict(current_position=current, target_position=target, max_velocity=vmax,
              max_acceleration=amax, synchronization=sync, samples=301)  # fmt: skip
    plan = plan_trapezoid(**kw, n=n)
    if n is None and plan.duration > 0:  # also the stretched move, 1 to 2 times slower
        plan = plan_trapezoid(**kw, duration=plan.duration * stretch)
    v = np.asarray(vmax)[:, None]
    a = np.asarray(amax)[:, None]
    assert np.all(np.abs(plan.velocity) <= v * (1 + LIMIT_RTOL))
    assert np.all(np.abs(plan.acceleration) <= a * (1 + LIMIT_RTOL))
    assert np.all(np.abs(plan.peak_velocity) <= v[:, 0] * (1 + LIMIT_RTOL))
    # positions stay between current and target
    lo = np.minimum(current, target)[:, None]
    hi = np.maximum(current, target)[:, None]
    assert np.all((plan.position >= lo - 1e-9) & (plan.position <= hi + 1e-9))
    # the duration is never below the closed-form minimum of any axis
    d = np.abs(np.subtract(target, current))
    _, tf_opt = tz.time_optimal(tz.velocity_terms(d, vmax), tz.acceleration_terms(d, amax))
    assert plan.duration >= tf_opt.max() * (1 - 1e-12)


@given(moves(), st.sampled_from(["phase", "time"]))
def test_all_axes_arrive_together(move, sync) -> None:
    current, target, vmax, amax = move
    plan = plan_trapezoid(current_position=current, target_position=target, max_velocity=vmax,
                          max_acceleration=amax, synchronization=sync, samples=201)  # fmt: skip
    assert np.all(plan.axis_durations == plan.duration)
    np.testing.assert_array_equal(plan.position[:, -1], target)
    assert np.all(plan.velocity[:, -1] == 0.0)
    if plan.duration > 0:
        # just before the end every moving axis is still on its way
        before = plan_trapezoid(current_position=current, target_position=target,
                                max_velocity=vmax, max_acceleration=amax, synchronization=sync,
                                at_times=[plan.duration * (1 - 1e-6)])  # fmt: skip
        moving = np.asarray(current) != np.asarray(target)
        assert np.all(before.position[moving, 0] != np.asarray(target)[moving])
        assert np.all(np.abs(before.velocity[moving, 0]) > 0)


@given(moves())
def test_phase_mode_stays_on_the_straight_line(move) -> None:
    current, target, vmax, amax = move
    plan = plan_trapezoid(current_position=current, target_position=target, max_velocity=vmax,
                          max_acceleration=amax, synchronization="phase", samples=201)  # fmt: skip
    c = np.asarray(current)[:, None]
    D = np.subtract(target, current)
    if not np.any(D):
        assert np.all(plan.position == c)
        return
    # p(t) = c + s(t)·D with one s(t) in [0, 1] for all axes
    j = int(np.argmax(np.abs(D)))
    s = (plan.position[j] - c[j]) / D[j]
    assert np.all((s >= -1e-12) & (s <= 1 + 1e-12))
    scale = np.abs(D).max() + np.abs(c).max()
    np.testing.assert_allclose(plan.position, c + D[:, None] * s, rtol=0, atol=1e-12 * scale)
