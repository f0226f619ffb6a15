"""A plan's axes as the translation of a carried body: the exact polynomials, per profile type.

A body carried by up to three axes of a plan (``axes_to_xyz``: which axis drives world x, y, z;
None for a fixed coordinate) is translated by ``offset + (q_{axes_to_xyz[c]}(t))_c`` over the
plan's duration. This module writes that as a :class:`~core.geometry.path.TranslationPath`,
i.e. gives for each profile type the polynomials the motion bound of the sweep works on:

==========================  ===================================================================
profile                     position of one axis
==========================  ===================================================================
n-period (seed §4)          piecewise quadratic: ``+a`` on ``[0, tf/n)``, cruise, ``-a`` on
                            ``[(n-1)·tf/n, tf)`` (eqs 24, 28, 32), ``a = n²/(n-1)·D/tf²``
                            (eq 33); the target from ``tf`` on
state-to-state (2nd order)  piecewise quadratic: the phases of ``core.motion.profile``
jerk-limited (3rd order)    piecewise cubic: the same, with jerk
waypoints                   the concatenation of the segments' profiles
after an axis arrives       its target velocity (0 but for a ``target_velocity``), no
                            acceleration; at and after the arrival the exact target state
==========================  ===================================================================

The pieces of the three coordinates are merged on the union of their phase boundaries and each
cubic is re-expanded about its piece's start (a Taylor shift), so positions agree with the
plan's samples (``trapezoid.evaluate``, ``profile.evaluate_profiles``) to a few ulps. The
path's last piece has zero length and carries the exact end state, as the samples do.
Units: see ``core.conventions``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from core import conventions as cv
from core.errors import InvalidInput
from core.geometry.path import TranslationPath
from core.motion import trapezoid as tz
from core.motion.planner import TrajectoryPlan
from core.motion.profile import Profile, profile_from_phases
from core.motion.state_to_state import StateToStatePlan

__all__ = ["CRANE_AXES_TO_XYZ", "axis_profiles", "plan_path"]

FloatArray = NDArray[np.float64]

#: The crane's axes [travel x, lift z, fork y] placed on world [x, y, z].
CRANE_AXES_TO_XYZ = (0, 2, 1)


def axis_profiles(plan: TrajectoryPlan | StateToStatePlan) -> tuple[list[Profile], FloatArray]:
    """Each axis's profile and its exact end state ``(position, velocity)`` per axis (m, 2).

    A state-to-state plan carries its profiles; an n-period axis is the three phases of the
    module docstring (zero-length phases dropped, so a zero move is one resting phase).
    """
    if isinstance(plan, StateToStatePlan):
        ends = np.c_[plan.target_position, plan.target_velocity]
        return list(plan.profiles), ends
    c, g = plan.current_position, plan.target_position
    a = tz.peak_acceleration(g - c, plan.axis_durations, plan.n)
    t1 = plan.axis_durations / plan.n
    profiles = []
    for i in range(c.size):
        tf = float(plan.axis_durations[i])
        cruise = tf - 2.0 * float(t1[i])
        phases = [
            (float(t1[i]), float(a[i]), 0.0, "accelerate", None),
            (max(cruise, 0.0), 0.0, 0.0, "cruise", None),
            (float(t1[i]), -float(a[i]), 0.0, "decelerate", None),
        ]
        profiles.append(
            profile_from_phases(c[i], 0.0, 0.0, phases, continuous_acceleration=False, total=tf)
        )
    return profiles, np.c_[g, np.zeros_like(g)]


def _check_axes(axes_to_xyz: Sequence[int | None], m: int) -> list[int | None]:
    axes = list(axes_to_xyz)
    if not 1 <= len(axes) <= 3:
        raise InvalidInput(
            f"axes_to_xyz has {len(axes)} entries; give 1 to 3 (world x, y, z in order), each "
            "an axis index of the plan or null for a fixed coordinate",
            loc=("axes_to_xyz",),
        )
    for j, axis in enumerate(axes):
        if axis is None:
            continue
        if isinstance(axis, bool) or not isinstance(axis, int | np.integer) or not 0 <= axis < m:
            raise InvalidInput(
                f"axes_to_xyz[{j}] = {axis!r} names an axis the plan does not have: it has {m} "
                f"axes, 0 to {m - 1} (or null for a fixed coordinate)",
                loc=("axes_to_xyz", j),
            )
    return axes + [None] * (3 - len(axes))


def _check_offset(offset: Sequence[float]) -> FloatArray:
    o = np.asarray(list(offset), dtype=np.float64)
    if o.shape != (3,):
        raise InvalidInput(f"offset must be [x, y, z], got {o.size} values", loc=("offset",))
    bad = np.flatnonzero(~(np.abs(o) <= cv.MAX_LENGTH))
    if bad.size:
        i = int(bad[0])
        raise InvalidInput(
            f"offset[{i}] = {o[i]!r} must be finite with |x| <= {cv.MAX_LENGTH:g} m",
            loc=("offset", i),
        )
    return o


def _axis_table(profile: Profile, end: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Segment starts (k + 1,) and states ``[p, v, a, j]`` (k + 1, 4): the phases, then the
    state held from the arrival on (the exact end position and velocity)."""
    starts = np.append(profile.start, profile.total)
    table = np.empty((starts.size, 4))
    table[:-1, 0] = profile.position
    table[:-1, 1] = profile.velocity
    table[:-1, 2] = profile.acceleration
    table[:-1, 3] = profile.jerk
    table[-1] = end[0], end[1], 0.0, 0.0
    return starts, table


def plan_path(
    plan: TrajectoryPlan | StateToStatePlan,
    axes_to_xyz: Sequence[int | None] = CRANE_AXES_TO_XYZ,
    offset: Sequence[float] = (0.0, 0.0, 0.0),
) -> TranslationPath:
    """The translation ``offset + axes`` of a body carried by the plan, over ``[0, duration]``.

    Parameters
    ----------
    plan : TrajectoryPlan or StateToStatePlan
        Any profile of ``/plan``.
    axes_to_xyz : sequence of (int or None), length 1 to 3
        The plan axis driving world x, y, z (missing trailing entries: fixed); default the
        crane's ``(0, 2, 1)``.
    offset : sequence of float, length 3, [m]

    Raises
    ------
    InvalidInput
        An entry naming an axis the plan does not have (``loc`` ``("axes_to_xyz", j)``),
        more than 3 entries, a bad offset.

    Examples
    --------
    >>> from core.motion import plan_trapezoid
    >>> plan = plan_trapezoid(current_position=[0.0, 1.0], target_position=[3.0, 1.0],
    ...                       duration=2.0, n=3.0)
    >>> path = plan_path(plan, [0, None, 1], [0.0, 0.5, 0.0])
    >>> path.position([0.0, 1.0, 2.0]).tolist()
    [[0.0, 0.5, 1.0], [1.5, 0.5, 1.0], [3.0, 0.5, 1.0]]
    """
    m = plan.current_position.size
    axes = _check_axes(axes_to_xyz, m)
    o = _check_offset(offset)
    duration = float(plan.duration)
    profiles, ends = axis_profiles(plan)
    tables = {i: _axis_table(profiles[i], ends[i]) for i in set(axes) if i is not None}
    starts = [s for s, _ in tables.values()]
    inner = np.unique(np.concatenate([np.zeros(1), *starts]))
    inner = inner[(inner > 0.0) & (inner < duration)]
    breaks = np.concatenate([[0.0], inner, [duration, duration]]) if duration > 0 else np.zeros(2)
    begin = breaks[:-1]
    coef = np.zeros((begin.size, 3, 4))
    for c, axis in enumerate(axes):
        coef[:, c, 0] = o[c]
        if axis is None:
            continue
        seg_start, table = tables[axis]
        arrival = seg_start[-1]
        # the segment active at each piece start: the last phase starting there or before, or
        # the held end state from the arrival on (as the plan's own evaluation decides)
        idx = np.searchsorted(seg_start[:-1], begin, side="right") - 1
        idx = np.where(begin >= arrival, seg_start.size - 1, np.maximum(idx, 0))
        tau = begin - np.where(idx == seg_start.size - 1, arrival, seg_start[idx])
        p, v, a, j = table[idx].T
        coef[:, c, 0] += p + tau * (v + tau * (a / 2.0 + tau * j / 6.0))
        coef[:, c, 1] = v + tau * (a + tau * j / 2.0)
        coef[:, c, 2] = a / 2.0 + tau * j / 2.0
        coef[:, c, 3] = j / 6.0
    return TranslationPath(breaks, coef)
