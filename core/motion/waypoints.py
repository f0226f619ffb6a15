"""Moves through intermediate waypoints without stopping, each velocity chosen by the planner.

The move is a chain of state-to-state segments, current -> w1 -> ... -> target, each synchronized
(``time`` or ``phase``: every axis passes a waypoint at the same instant) and planned with the
segment planners of :mod:`core.motion.synchronize`. What is chosen is each waypoint's velocity
(its acceleration is 0):

1. **Candidates.** Per waypoint, the zero velocity and the heuristic velocity ``h`` and
   ``h/2`` (``h`` and 0 only, for jerk-limited plans, whose segments cost more to plan). The
   heuristic is the via-point rule of Craig (Introduction to Robotics, 3rd ed., §7.3): an axis
   whose displacement changes sign at the waypoint passes it at rest; otherwise it keeps its
   direction, here at the peak speed of a rest-to-rest move over the shorter of its two
   neighbouring segments, ``min(V, sqrt(A·min(|d1|, |d2|)))``, a speed it can reach and shed
   on either side.
2. **Choice.** Dynamic programming over the chain picks the candidates that minimise the total
   duration (the sum of the segments' synchronized minimum durations, each depending on the
   velocities at its two ends). Stopping at every waypoint is one of the paths searched, so
   **the move is never slower than stopping at each waypoint** (the guarantee the tests check);
   every segment is within every limit at every instant, so the whole move is.
3. **Position limits.** A chosen segment that leaves ``position_limits`` is removed from the
   search and the choice is made again; segments between waypoints at rest never leave the box
   spanned by their ends, so a path always remains while the waypoints are inside.

Units: see ``core.conventions``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from core.errors import Infeasible
from core.motion.profile import Profile, concatenate
from core.motion.synchronize import common_duration, synchronize

__all__ = ["Passage", "Waypoints", "heuristic_velocities", "plan_waypoints"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Passage:
    """One waypoint as passed: when, where and how fast (per axis)."""

    time: float
    position: list[float]
    velocity: list[float]


@dataclass(frozen=True)
class Waypoints:
    """The planned chain: one profile per axis for the whole move, and the waypoints passed."""

    profiles: list[Profile]
    passages: list[Passage]
    fallback: str | None


def heuristic_velocities(points: FloatArray, vmax: FloatArray, amax: FloatArray) -> FloatArray:
    """The heuristic velocity at each interior point of ``points`` (step 1 of the docstring).

    Parameters
    ----------
    points : ndarray, shape (n + 2, m), [m]
        Start, the n waypoints, target.
    vmax, amax : ndarray, shape (m,)

    Returns
    -------
    ndarray, shape (n, m), [m/s]
    """
    before = points[1:-1] - points[:-2]
    after = points[2:] - points[1:-1]
    speed = np.minimum(vmax, np.sqrt(amax * np.minimum(np.abs(before), np.abs(after))))
    return np.where(before * after > 0.0, np.sign(before) * speed, 0.0)


def plan_waypoints(
    points: FloatArray,
    start: tuple[FloatArray, FloatArray],
    end: tuple[FloatArray, FloatArray],
    make_axis: Callable[..., object],
    segment_timings: Callable[[list], list],
    synchronization: str,
    limits: Sequence[dict[str, float]],
    vmax: FloatArray,
    amax: FloatArray,
    fits: Callable[[Sequence[Profile]], bool],
    *,
    halves: bool,
) -> Waypoints:
    """Plan the chain through ``points`` (module docstring).

    Parameters
    ----------
    points : ndarray, shape (n + 2, m)
        Start, waypoints, target.
    start, end : (ndarray, ndarray)
        Velocity and acceleration per axis at the start and at the target.
    make_axis : callable
        ``make_axis(i, p0, v0, a0, pf, vf, af)`` -> the axis problem of axis ``i``.
    segment_timings : callable
        The axes of a segment -> their ``timing()``s (one compiled call for all).
    synchronization : {"time", "phase"}
    limits : sequence of dict
        Per axis, for :func:`core.motion.synchronize.synchronize`.
    vmax, amax : ndarray, shape (m,)
    fits : callable
        Whether a segment's profiles stay inside the position limits.
    halves : bool
        Whether ``h/2`` is a candidate too.
    """
    n = points.shape[0] - 2
    m = points.shape[1]
    h = heuristic_velocities(points, vmax, amax)
    zero = np.zeros(m)
    options = [[start[0]]] + [[zero, h[k]] + ([0.5 * h[k]] if halves else []) for k in range(n)]
    options.append([end[0]])
    accel = [start[1]] + [zero] * n + [end[1]]

    timing_cache: dict[tuple[int, bytes, bytes], list] = {}

    def axes(k: int, vs: FloatArray, ve: FloatArray) -> list:
        a, b = points[k], points[k + 1]
        return [
            make_axis(i, a[i], vs[i], accel[k][i], b[i], ve[i], accel[k + 1][i]) for i in range(m)
        ]

    def timings(k: int, vs: FloatArray, ve: FloatArray) -> list:
        key = (k, vs.tobytes(), ve.tobytes())
        if key not in timing_cache:
            timing_cache[key] = segment_timings(axes(k, vs, ve))
        return timing_cache[key]

    banned: set[tuple[int, int, int]] = set()
    while True:
        choice, total = _cheapest_path(
            options, lambda k, c, d: _duration(k, c, d, options, timings, banned)
        )
        if not math.isfinite(total):
            raise Infeasible(
                "no choice of waypoint velocities keeps the move inside position_limits: the "
                "start velocity leaves them whatever follows",
                loc=("position_limits",),
            )
        segments, fallbacks = [], []
        for k in range(n + 1):
            vs, ve = options[k][choice[k]], options[k + 1][choice[k + 1]]
            states = np.c_[points[k + 1] - points[k], vs, ve, accel[k], accel[k + 1]]
            synced = synchronize(
                axes(k, vs, ve), synchronization, states, limits, timings(k, vs, ve)
            )
            if not fits(synced.profiles):
                banned.add((k, choice[k], choice[k + 1]))
                break
            segments.append(synced.profiles)
            if synced.fallback:
                fallbacks.append(f"segment {k}: {synced.fallback}")
        else:
            break
    profiles = [concatenate([seg[i] for seg in segments]) for i in range(m)]
    passages, t = [], 0.0
    for k in range(n):
        t += segments[k][0].total
        v = options[k + 1][choice[k + 1]]
        passages.append(Passage(t, points[k + 1].tolist(), [float(x) + 0.0 for x in v]))
    fallback = "; ".join(fallbacks[:3]) + (" ..." if len(fallbacks) > 3 else "") or None
    return Waypoints(profiles, passages, fallback)


def _duration(k, c, d, options, timings, banned) -> float:
    if (k, c, d) in banned:
        return math.inf
    return common_duration(timings(k, options[k][c], options[k + 1][d]))[0]


def _cheapest_path(
    options: list[list[FloatArray]], cost: Callable[[int, int, int], float]
) -> tuple[list[int], float]:
    """The candidate index per point minimising the sum of ``cost(k, c_k, c_k+1)``, and it."""
    best = [0.0]
    back: list[list[int]] = []
    for k in range(len(options) - 1):
        row, links = [], []
        for d in range(len(options[k + 1])):
            totals = [best[c] + cost(k, c, d) for c in range(len(options[k]))]
            c = int(np.argmin(totals))
            row.append(totals[c])
            links.append(c)
        best, back = row, [*back, links]
    path = [int(np.argmin(best))]
    for links in reversed(back):
        path.append(links[path[-1]])
    return path[::-1], float(min(best))
