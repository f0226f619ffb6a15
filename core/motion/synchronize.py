"""Synchronizing state-to-state axes: ``none``, ``time`` (blocked intervals) and ``phase``.

Each axis is an object with ruckig's two steps (``core.motion.second_order.SecondOrderAxis``,
``core.motion.third_order.ThirdOrderAxis``): ``timings(axes)`` gives each minimum duration and the
open intervals of durations it cannot take ("blocked", ruckig's word: with a target velocity,
an axis that can arrive in 2 s and in 5 s may be unable to arrive in 3 s), and
``profile(T, optimal=...)`` its profile of any feasible duration ``T``.

- ``none``: every axis its own minimum.
- ``time``: the common duration is the smallest candidate (an axis's minimum or the right end
  of one of its blocked intervals) that is at least every axis's minimum and inside no axis's
  blocked interval (ruckig's Step 2 search); every other axis is re-profiled to it.
- ``phase``: the *limiting* axis (the one that sets the common duration) keeps its profile and
  every other axis follows a scaled copy, ``p_i(t) = p0_i + s_i·(p_L(t) - p0_L)``, so the path
  is a straight line in axis space. That needs collinear inputs (displacements, start and target
  velocities and accelerations all in the same ratio ``s_i``, ruckig's condition) and each copy
  within its own limits; when either fails the plan falls back to ``time`` and says why.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from core.motion.profile import Profile

__all__ = ["Synchronized", "common_duration", "synchronize"]

#: Relative tolerance [-] of the collinearity test, on each quantity against the scale of the
#: inputs (ruckig uses the machine epsilon absolute; a relative test suits any unit).
COLLINEAR_RTOL = 1e-12
#: Relative slack [-] when a scaled copy is compared with its own limits.
LIMIT_RTOL = 1e-9


@dataclass(frozen=True)
class Synchronized:
    """Profiles per axis, the common duration, and what happened to a ``phase`` request.

    Attributes
    ----------
    profiles : list of Profile
    minimum_durations : list of float, [s]
        Each axis's own minimum (ruckig's ``independent_min_durations``).
    blocked : list of list of (float, float), [s]
        Each axis's blocked intervals.
    limiting_axis : int or None
        The axis that set the common duration (None for ``none``).
    fallback : str or None
        Why a ``phase`` request was planned with ``time`` synchronization instead.
    """

    profiles: list[Profile]
    minimum_durations: list[float]
    blocked: list[list[tuple[float, float]]]
    limiting_axis: int | None
    fallback: str | None


def common_duration(timings: list[tuple[float, list[tuple[float, float]]]]) -> tuple[float, int]:
    """The smallest duration every axis can take, and the axis whose candidate it is."""
    shortest = max(t for t, _ in timings)
    candidates = sorted(
        [(t, i) for i, (t, _) in enumerate(timings)]
        + [(right, i) for i, (_, blocked) in enumerate(timings) for _, right in blocked]
    )
    for T, i in candidates:
        if T < shortest:
            continue
        if any(left < T < right for _, blocked in timings for left, right in blocked):
            continue
        return T, i
    raise AssertionError("the last right end of a blocked interval is never blocked")


def _is_optimal(T: float, timing: tuple[float, list[tuple[float, float]]]) -> bool:
    """``T`` is the axis's own minimum or a right end of its blocked intervals (an extremal)."""
    tol = 4 * 2.2e-16 * max(T, 1.0)
    return abs(T - timing[0]) <= tol or any(abs(T - r) <= tol for _, r in timing[1])


def _scales(states: np.ndarray, limiting: int) -> np.ndarray | None:
    """Ratios ``s_i`` with ``states[i] = s_i·states[L]`` (rows: axes; columns: displacement,
    start/target velocity and acceleration); None when the inputs are not collinear."""
    ref = states[limiting]
    k = int(np.argmax(np.abs(ref)))
    if ref[k] == 0.0:
        return None
    s = states[:, k] / ref[k]
    scale = np.abs(states).max(axis=0)
    err = np.abs(states - np.outer(s, ref))
    return s if bool(np.all(err <= COLLINEAR_RTOL * np.maximum(scale, 1e-300))) else None


def _limit_names(profile: Profile, s: float, limits: dict[str, float]) -> list[str | None]:
    """The limit that binds in each phase of the copy ``s·profile``, against the axis's own."""
    names: list[str | None] = []
    for k in range(profile.start.size):
        v_end = profile.velocity[k] + profile.duration[k] * profile.acceleration[k]
        if profile.jerk[k] != 0.0:
            value, name = abs(s * profile.jerk[k]), "jerk"
        elif profile.acceleration[k] != 0.0:
            value, name = abs(s * profile.acceleration[k]), "acceleration"
        else:
            value, name = abs(s * max(abs(profile.velocity[k]), abs(v_end))), "velocity"
        bound = limits.get(name, math.inf)
        names.append(name if value >= bound * (1.0 - LIMIT_RTOL) else "synchronization")
    return names


def _phase_copies(
    axes: Sequence[Any],
    states: np.ndarray,
    limiting: int,
    leader: Profile,
    limits: Sequence[dict[str, float]],
) -> tuple[list[Profile] | None, str | None]:
    s = _scales(states, limiting)
    if s is None:
        return None, (
            "the axes' displacements, start and target velocities (and accelerations) are not "
            "in one ratio, so no straight line joins the start and target states"
        )
    copies: list[Profile] = []
    for i, axis in enumerate(axes):
        if i == limiting:
            copies.append(leader)
            continue
        peaks = {
            "velocity": float(np.max(np.abs(leader.velocity))),
            "acceleration": float(np.max(np.abs(leader.acceleration))),
            "jerk": float(np.max(np.abs(leader.jerk))),
        }
        peaks["velocity"] = max(peaks["velocity"], abs(float(leader.end[1])))
        for name, peak in peaks.items():
            bound = limits[i].get(name, math.inf)
            if abs(s[i]) * peak > bound * (1.0 + LIMIT_RTOL):
                return None, (
                    f"axis {i} would need {name} {abs(s[i]) * peak:.6g} on the straight line "
                    f"(limit {bound:.6g})"
                )
        copies.append(leader.scaled(s[i], axis.p0, _limit_names(leader, s[i], limits[i])))
    return copies, None


def synchronize(
    axes: Sequence[Any],
    synchronization: str,
    states: np.ndarray,
    limits: Sequence[dict[str, float]],
    timings: Sequence[tuple[float, list[tuple[float, float]]]],
) -> Synchronized:
    """Profiles of every axis under ``synchronization`` (module docstring).

    Parameters
    ----------
    axes : sequence of axis problems
        With ``profile(T, optimal=...)`` and ``p0``.
    synchronization : {"phase", "time", "none"}
    states : ndarray, shape (m, 5)
        Per axis: displacement, start velocity, target velocity, start and target
        acceleration (for the collinearity test of ``phase``).
    limits : sequence of dict
        Per axis ``{"velocity": V, "acceleration": A[, "jerk": J]}``.
    timings : sequence of (float, list of (float, float))
        Per axis its ``(minimum duration, blocked intervals)`` (``timings(axes)``).
    """
    timings = list(timings)
    minimum = [t for t, _ in timings]
    blocked = [b for _, b in timings]
    if synchronization == "none":
        profiles = [axis.profile(t, optimal=True) for axis, t in zip(axes, minimum, strict=True)]
        return Synchronized(profiles, minimum, blocked, None, None)
    T, limiting = common_duration(timings)
    fallback = None
    if synchronization == "phase":
        leader = axes[limiting].profile(T, optimal=True)
        copies, fallback = _phase_copies(axes, states, limiting, leader, limits)
        if copies is not None:
            return Synchronized(copies, minimum, blocked, limiting, None)
        fallback += "; planned with time synchronization instead"
    profiles = [
        axis.profile(T, optimal=_is_optimal(T, timing))
        for axis, timing in zip(axes, timings, strict=True)
    ]
    return Synchronized(profiles, minimum, blocked, limiting, fallback)
