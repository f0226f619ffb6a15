"""Moves through waypoints: never slower than stopping at each, on the waypoints at the reported
times, continuous there, within every limit, inside position limits, and bad input refused."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from core.errors import InvalidInput
from core.motion import plan_state_to_state
from core.motion.profile import evaluate_profiles
from core.motion.waypoints import heuristic_velocities


def through(points, sync="time", jerk=None, **extra):
    return plan_state_to_state(
        current_position=points[0],
        target_position=points[-1],
        waypoints=[list(p) for p in points[1:-1]],
        max_velocity=extra.pop("vmax", [1.0] * len(points[0])),
        max_acceleration=extra.pop("amax", [1.0] * len(points[0])),
        max_jerk=jerk,
        synchronization=sync,
        **({"at_times": [0.0]} | extra),
    )


def stopping_at_each(points, sync="time", jerk=None, **limits) -> float:
    """The duration when every waypoint is a rest-to-rest stop (the bound to beat)."""
    return sum(
        through([a, b], sync, jerk, **limits).duration for a, b in itertools.pairwise(points)
    )


def random_paths(seed: int, count: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        m = int(rng.integers(1, 4))
        n = int(rng.integers(1, 6))
        steps = rng.uniform(-3, 3, (n + 1, m)) * (rng.random((n + 1, m)) > 0.15)
        points = np.vstack([rng.uniform(-5, 5, m), np.cumsum(steps, axis=0)])
        points[1:] += points[0]
        yield points, rng.uniform(0.3, 3, m), rng.uniform(0.3, 3, m), rng.uniform(0.5, 8, m)


def test_a_zigzag_passes_without_stopping_where_it_need_not() -> None:
    points = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 1.0], [4.0, 0.0]]
    r = through(points)
    # stopping at each: four 1 m triangles of 2 s; passing: 6 s
    assert stopping_at_each(points) == pytest.approx(8.0)
    assert r.duration == pytest.approx(6.0)
    # axis 1 turns at [2, 2] and passes it at rest; axis 0 keeps going elsewhere
    assert [w.velocity for w in r.waypoints] == [[1.0, 1.0], [0.0, 0.0], [1.0, -1.0]]
    assert [w.time for w in r.waypoints] == pytest.approx([1.5, 3.0, 4.5])


def test_heuristic_rests_where_an_axis_turns() -> None:
    points = np.array([[0.0, 0.0], [2.0, 1.0], [4.0, 0.0]])
    h = heuristic_velocities(points, np.array([1.0, 1.0]), np.array([0.5, 0.5]))
    assert h.tolist() == [[1.0, 0.0]]  # min(V, sqrt(A·2)) = 1 on axis 0; axis 1 turns


@pytest.mark.parametrize("sync, jerk", [("time", None), ("phase", None), ("time", 3.0)])
def test_random_paths_beat_stopping_and_pass_every_waypoint(sync, jerk) -> None:
    count = 60 if jerk is None else 25
    for points, vmax, amax, jmax in random_paths(51, count):
        limits = {"vmax": list(vmax), "amax": list(amax)}
        jerks = None if jerk is None else list(jmax)
        r = through(points, sync, jerks, **limits)
        assert r.duration <= stopping_at_each(points, sync, jerks, **limits) * (1 + 1e-12)
        times = np.array([w.time for w in r.waypoints])
        p, v, _, _ = evaluate_profiles(r.profiles, times)
        assert p.T == pytest.approx(points[1:-1], abs=1e-9)  # on the waypoints at those times
        assert v.T == pytest.approx(np.array([w.velocity for w in r.waypoints]), abs=1e-9)
        # continuity at every phase boundary, waypoints included
        for prof in r.profiles:
            for k in range(1, prof.start.size):
                tau = prof.duration[k - 1]
                p_, v_, a_, j_ = (
                    x[k - 1] for x in (prof.position, prof.velocity, prof.acceleration, prof.jerk)
                )
                assert p_ + tau * (v_ + tau * (a_ / 2 + tau * j_ / 6)) == pytest.approx(
                    prof.position[k], abs=1e-9
                )
                assert v_ + tau * (a_ + tau * j_ / 2) == pytest.approx(prof.velocity[k], abs=1e-9)
                if jerk is not None:
                    assert a_ + tau * j_ == pytest.approx(prof.acceleration[k], abs=1e-9)
        # every limit on a fine grid
        t = np.linspace(0.0, r.duration, 4001)
        p, v, a, _j = evaluate_profiles(r.profiles, t)
        assert np.all(np.abs(v) <= vmax[:, None] * (1 + 1e-9))
        assert np.all(np.abs(a) <= amax[:, None] * (1 + 1e-9))
        if jerk is not None:
            assert np.all(np.abs(np.diff(a, axis=1)) / np.diff(t) <= jmax[:, None] * (1 + 1e-9))


def test_position_limits_hold_through_waypoints() -> None:
    # passing [1] at speed would overshoot the wall at 1.05 on the way back to 0
    points = [[0.0], [1.0], [0.0], [1.0]]
    box = ([-0.05], [1.05])
    free = through(points)
    assert free.position_extrema[0][1] <= 1.0 + 1e-12  # an axis that turns passes at rest
    r = through(points, position_limits=box)
    t = np.linspace(0.0, r.duration, 2001)
    p = evaluate_profiles(r.profiles, t)[0]
    assert p.min() >= -0.05 - 1e-12 and p.max() <= 1.05 + 1e-12


@pytest.mark.parametrize(
    "extra, match",
    [
        ({"waypoints": [[0.5]] * 1001}, r"waypoints has 1001 entries; at most 1,000"),
        ({"waypoints": [[0.5, 1.0]]}, r"waypoints\[0\] has 2 values"),
        ({"waypoints": [[0.5]], "synchronization": "none"}, r"use synchronization 'time'"),
        (
            {"waypoints": [[5.0]], "position_limits": ([-1.0], [2.0])},
            r"waypoints\[0\]\[0\] = 5 m is outside position_limits",
        ),
    ],
)
def test_bad_waypoints(extra, match) -> None:
    body = {
        "current_position": [0.0],
        "target_position": [1.0],
        "max_velocity": 1.0,
        "max_acceleration": 1.0,
    }
    with pytest.raises(InvalidInput, match=match):
        plan_state_to_state(**{**body, **extra})
