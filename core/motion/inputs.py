"""Validation of the state-to-state fields of a plan: each rule names the field, value and bound.

Shared by :mod:`core.motion.state_to_state` and :mod:`core.motion.waypoints`; the messages are
those of the 422 a client gets. Units: see ``core.conventions``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from core import conventions as cv
from core.errors import InvalidInput
from core.motion.planner import _fmt

FloatArray = NDArray[np.float64]

#: Most intermediate waypoints in one plan.
MAX_WAYPOINTS = 1000

#: Range [s] and [m] of an axis's own time and length units ``V/A`` and ``V²/A``: the closed
#: forms square and divide velocities and accelerations, and beyond it they leave double
#: precision (a limit of 1e-300 m/s with 1e4 m/s² has ``V²/A`` = 1e-604 m).
UNIT_RANGE = (1e-100, 1e100)


def per_axis(
    name: str,
    values: Sequence[float] | None,
    m: int,
    bound: float,
    loc: tuple[str | int, ...] | None = None,
) -> FloatArray:
    """A per-axis state list (default 0), finite and within ``±bound``; errors at ``loc``
    (default ``(name,)``)."""
    where = (name,) if loc is None else loc
    if values is None:
        return np.zeros(m)
    arr = np.asarray(list(values), dtype=np.float64)
    if arr.ndim != 1 or arr.size != m:
        raise InvalidInput(
            f"{name} has {arr.size} values but current_position and target_position have "
            f"{m} axes: give one per axis",
            loc=where,
        )
    bad = np.flatnonzero(~(np.isfinite(arr) & (np.abs(arr) <= bound)))
    if bad.size:
        i = int(bad[0])
        raise InvalidInput(
            f"{name}[{i}] = {_fmt(arr[i])} must be finite with |x| <= {_fmt(bound)}",
            loc=(*where, i),
        )
    return arr


def refuse_paper_fields(**given: object) -> None:
    for name, value in given.items():
        if value is not None and value is not False:
            raise InvalidInput(
                f"{name} belongs to the n-period family (rest to rest); a state-to-state plan "
                "(current/target velocity or acceleration, max_jerk, waypoints, "
                "position_limits) is always minimum time within max_velocity and "
                "max_acceleration: leave out duration, n, compare_n and clearance",
                loc=(name,),
            )


def check_targets(vf: FloatArray, vmax: FloatArray) -> None:
    bad = np.flatnonzero(np.abs(vf) > vmax)
    if bad.size:
        i = int(bad[0])
        raise InvalidInput(
            f"target_velocity[{i}] = {_fmt(vf[i])} m/s exceeds max_velocity[{i}] = "
            f"{_fmt(vmax[i])} m/s: the axis could not arrive within its limits",
            loc=("target_velocity", i),
        )


def check_target_accelerations(
    vf: FloatArray, af: FloatArray, vmax: FloatArray, amax: FloatArray, jmax: FloatArray
) -> None:
    for i in range(vf.size):
        if abs(af[i]) > amax[i]:
            raise InvalidInput(
                f"target_acceleration[{i}] = {_fmt(af[i])} m/s² exceeds max_acceleration[{i}] "
                f"= {_fmt(amax[i])} m/s²: the axis could not arrive within its limits",
                loc=("target_acceleration", i),
            )
        # the velocity where the acceleration was last 0 before the arrival
        before = vf[i] - af[i] * abs(af[i]) / (2.0 * jmax[i])
        if abs(before) > vmax[i] * (1.0 + 1e-12):
            raise InvalidInput(
                f"target_velocity[{i}] = {_fmt(vf[i])} m/s with target_acceleration[{i}] = "
                f"{_fmt(af[i])} m/s² cannot be arrived in: at max_jerk[{i}] = {_fmt(jmax[i])} "
                f"m/s³ the velocity must have been {_fmt(before)} m/s before, beyond "
                f"max_velocity[{i}] = {_fmt(vmax[i])} m/s",
                loc=("target_acceleration", i),
            )


def check_units(vmax: FloatArray, amax: FloatArray, jmax: FloatArray | None) -> None:
    lo, hi = UNIT_RANGE
    for i in range(vmax.size):
        time, length = vmax[i] / amax[i], vmax[i] * (vmax[i] / amax[i])
        if jmax is not None and not lo <= amax[i] / jmax[i] <= hi:
            raise InvalidInput(
                f"axis {i}: max_acceleration[{i}] = {_fmt(amax[i])} m/s² with max_jerk[{i}] = "
                f"{_fmt(jmax[i])} m/s³ gives A/J = {_fmt(amax[i] / jmax[i])} s, outside "
                f"[{_fmt(lo)}, {_fmt(hi)}] for double precision",
                loc=("max_jerk", i),
            )
        if not (lo <= time <= hi and lo <= length <= hi):
            raise InvalidInput(
                f"axis {i}: max_velocity[{i}] = {_fmt(vmax[i])} m/s with max_acceleration[{i}] "
                f"= {_fmt(amax[i])} m/s² gives V/A = {_fmt(time)} s and V²/A = {_fmt(length)} "
                f"m; both must lie within [{_fmt(lo)}, {_fmt(hi)}] for double precision",
                loc=("max_velocity", i),
            )


def position_box(
    limits: tuple[Sequence[float], Sequence[float]] | None, c: FloatArray, g: FloatArray
) -> tuple[FloatArray, FloatArray] | None:
    if limits is None:
        return None
    m = c.size
    low = per_axis("position_limits.min", limits[0], m, cv.MAX_LENGTH, ("position_limits", "min"))
    high = per_axis("position_limits.max", limits[1], m, cv.MAX_LENGTH, ("position_limits", "max"))
    for i in range(m):
        if low[i] > high[i]:
            raise InvalidInput(
                f"position_limits: min[{i}] = {_fmt(low[i])} m is above max[{i}] = "
                f"{_fmt(high[i])} m",
                loc=("position_limits", "min", i),
            )
        for name, x in (("current_position", c[i]), ("target_position", g[i])):
            if not low[i] <= x <= high[i]:
                raise InvalidInput(
                    f"{name}[{i}] = {_fmt(x)} m is outside position_limits "
                    f"[{_fmt(low[i])}, {_fmt(high[i])}] m",
                    loc=(name, i),
                )
    return low, high


def waypoint_points(
    waypoints: Sequence[Sequence[float]] | None,
    c: FloatArray,
    g: FloatArray,
    box: tuple[FloatArray, FloatArray] | None,
) -> FloatArray | None:
    """Start, waypoints and target as one ``(n + 2, m)`` array; None without waypoints."""
    if not waypoints:
        return None
    if len(waypoints) > MAX_WAYPOINTS:
        raise InvalidInput(
            f"waypoints has {len(waypoints)} entries; at most {MAX_WAYPOINTS:,} are allowed",
            loc=("waypoints",),
        )
    m = c.size
    rows = []
    for k, point in enumerate(waypoints):
        row = per_axis(f"waypoints[{k}]", point, m, cv.MAX_LENGTH, loc=("waypoints", k))
        if box is not None:
            for i in range(m):
                if not box[0][i] <= row[i] <= box[1][i]:
                    raise InvalidInput(
                        f"waypoints[{k}][{i}] = {_fmt(row[i])} m is outside position_limits "
                        f"[{_fmt(box[0][i])}, {_fmt(box[1][i])}] m",
                        loc=("waypoints", k, i),
                    )
        rows.append(row)
    return np.vstack([c, *rows, g])
