"""State-to-state plans of 1 to 16 axes: any start and target velocity, within the limits.

The n-period family (``core.motion.planner``) moves rest to rest; this module plans from any
state to any state, time-optimally, with ruckig's vocabulary and synchronizations
(``core.motion.synchronize``): second order (``core.motion.second_order``, ``max_velocity`` and
``max_acceleration``) or, with ``max_jerk``, third order (``core.motion.third_order``, S-curves).
Units: see ``core.conventions``.

What the request may combine (anything else is :class:`~core.errors.InvalidInput`):

- ``max_velocity`` and ``max_acceleration`` are required: the plan is always minimum time.
- ``current_velocity``/``target_velocity`` default to 0 per axis. A start speed beyond
  ``max_velocity`` is allowed: the axis brakes first (phase kind ``brake``). A target speed
  beyond it is :class:`~core.errors.InvalidInput`: the axis could never arrive within its limits.
- ``current_acceleration``/``target_acceleration`` (default 0) need ``max_jerk``: without a jerk
  limit the acceleration jumps freely and a start or target acceleration means nothing. A start
  acceleration beyond ``max_acceleration`` brakes first; a target one beyond it, or a target
  state the limits cannot arrive in (``|vf - af·|af|/(2·max_jerk)| > max_velocity``: coming
  into it the velocity must have been beyond the limit), is :class:`~core.errors.InvalidInput`.
- ``duration`` and ``n`` belong to the n-period family and are refused here, as is
  ``compare_n`` (what they would mean for a move that does not start or end at rest is not
  the paper's family) and ``clearance`` (it checks n-period plans).
- ``position_limits``: the planned move (until the last axis arrives) must stay inside; when it
  cannot, :class:`~core.errors.Infeasible` names the axis, the extreme and when it is reached.

Where the n-period family expresses an axis's move (start and target at rest, accelerating and
decelerating for equal times), its ``n`` and ``phase_times`` ``[t1, t2]`` are reported as the
n-period planner would; otherwise ``n`` is None and ``phase_times`` lists the profile's own phase
boundaries.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from core import conventions as cv
from core.errors import Infeasible, InvalidInput
from core.motion import second_order, third_order
from core.motion.inputs import (
    check_target_accelerations,
    check_targets,
    check_units,
    per_axis,
    position_box,
    refuse_paper_fields,
    waypoint_points,
)
from core.motion.planner import _axis_values, _fmt, _positions, sample_times
from core.motion.profile import Phase, Profile, evaluate_profiles
from core.motion.profile import _evaluate as evaluate_kernel
from core.motion.second_order import SecondOrderAxis
from core.motion.synchronize import synchronize
from core.motion.third_order import ThirdOrderAxis
from core.motion.waypoints import Passage, plan_waypoints

__all__ = ["StateToStatePlan", "kernels_ready", "plan_state_to_state"]

FloatArray = NDArray[np.float64]

#: Relative slack [-] of a position-limit check: compared with ``excess / (1 + |limit|)``.
POSITION_RTOL = 1e-9


@dataclass(frozen=True, eq=False)
class StateToStatePlan:
    """A planned and sampled state-to-state move (attributes as ``TrajectoryPlan``, plus these).

    Attributes
    ----------
    profile : {"state-to-state"}
    n : list of (float or None)
        Periods per axis where the n-period family expresses the axis's move, else None.
    phase_times : list of list of float, [s]
        ``[t1, t2]`` for an n-period axis, else the boundaries between its phases.
    phases : list of list of Phase
    overshoot : list of bool
        The axis leaves the segment between its start and target positions during the move.
    position_extrema : ndarray, shape (m, 2), [m]
        Least and greatest position of each axis until the last arrival.
    minimum_durations : ndarray, shape (m,), or None, [s]
        Each axis's own minimum duration (None with waypoints).
    blocked_intervals : list of list of (float, float), or None, [s]
        Per axis, the durations it cannot take (None with waypoints).
    waypoints : list of Passage or None
        Each waypoint's time, position and chosen velocity, in order.
    synchronization_fallback : str or None
        Why a ``phase`` request was planned with ``time`` synchronization.
    jerk : ndarray or None
        Samples of the jerk (third order only).
    """

    mode: str
    synchronization: str
    profile: str
    current_position: FloatArray
    target_position: FloatArray
    current_velocity: FloatArray
    target_velocity: FloatArray
    n: list[float | None]
    axis_durations: FloatArray
    duration: float
    phase_times: list[list[float]]
    peak_velocity: FloatArray
    peak_acceleration: FloatArray
    phases: list[list[Phase]]
    overshoot: list[bool]
    position_extrema: FloatArray
    minimum_durations: FloatArray | None
    blocked_intervals: list[list[tuple[float, float]]] | None
    synchronization_fallback: str | None
    waypoints: list[Passage] | None
    time: FloatArray
    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    jerk: FloatArray | None
    profiles: tuple[Profile, ...]


def _n_period(profile: Profile, v0: float, vf: float) -> tuple[float | None, list[float]]:
    """``(n, [t1, t2])`` when the profile is an n-period trapezoid, else ``(None, boundaries)``."""
    T = profile.total
    kinds = profile.kinds
    if v0 == 0.0 and vf == 0.0:
        if T == 0.0:
            return 2.0, [0.0, 0.0]
        if kinds[0] == "accelerate" and kinds[-1] == "decelerate" and "brake" not in kinds:
            t1, t3 = float(profile.duration[0]), float(profile.duration[-1])
            if abs(t1 - t3) <= 1e-12 * T:
                return T / t1, [t1, T - t1]
    return None, [float(x) for x in profile.start[1:]]


def _check_position_limits(
    profiles: Sequence[Profile], until: float, box: tuple[FloatArray, FloatArray] | None
) -> FloatArray:
    """Each axis's least and greatest position until ``until`` [m]; Infeasible outside ``box``."""
    extrema = np.empty((len(profiles), 2))
    for i, prof in enumerate(profiles):
        lo, t_lo, hi, t_hi = prof.extrema(until)
        extrema[i] = lo, hi
        if box is None:
            continue
        low, high = float(box[0][i]), float(box[1][i])
        for value, t, bound, side, where in (
            (lo, t_lo, low, "min", "below"),
            (hi, t_hi, high, "max", "above"),
        ):
            excess = (bound - value) if side == "min" else (value - bound)
            if excess > POSITION_RTOL * (1.0 + abs(bound)):
                raise Infeasible(
                    f"axis {i} cannot stay inside position_limits: the planned move reaches "
                    f"{_fmt(value)} m at t = {_fmt(t)} s, {where} {side}[{i}] = {_fmt(bound)} m",
                    loc=("position_limits", side, i),
                )
    return extrema


def kernels_ready() -> bool:
    """Whether this process has the compiled kernels of the state-to-state planners.

    They are numba functions with ``cache=True``: the first plan that needs them compiles them
    (tens of seconds for the third order on a machine without numba's on-disk cache) or loads
    them (a fraction of a second); a caller that must not stall can plan elsewhere until then.
    With numba's JIT disabled (``NUMBA_DISABLE_JIT=1``) they are plain Python: always ready.
    """
    kernels = (evaluate_kernel, second_order.timings, third_order.timings)
    return all(getattr(kernel, "signatures", True) for kernel in kernels)


def _axis_factory(vmax: FloatArray, amax: FloatArray, jmax: FloatArray | None):
    """``make(i, p0, v0, a0, pf, vf, af)`` -> axis ``i``'s problem (second or third order)."""
    if jmax is None:
        return lambda i, p0, v0, a0, pf, vf, af: SecondOrderAxis(p0, v0, pf, vf, vmax[i], amax[i])
    return lambda i, p0, v0, a0, pf, vf, af: ThirdOrderAxis(
        p0, v0, a0, pf, vf, af, vmax[i], amax[i], jmax[i]
    )


def timings(axes: Sequence) -> list:
    """Each axis's ``(minimum duration, blocked intervals)``, all of one order in one call;
    Infeasible naming the first axis without a profile."""
    out = type(axes[0]).timings(list(axes))
    for i, timing in enumerate(out):
        if timing is None:
            raise Infeasible(
                f"axis {i}: no time-optimal profile: its start, target and limits differ by "
                "more than double precision resolves",
                loc=("max_velocity", i),
            )
    return out


def _inside(profiles: Sequence[Profile], box: tuple[FloatArray, FloatArray] | None) -> bool:
    if box is None:
        return True
    for i, prof in enumerate(profiles):
        lo, _, hi, _ = prof.extrema()
        slack = POSITION_RTOL * (1.0 + abs(box[0][i]) + abs(box[1][i]))
        if lo < box[0][i] - slack or hi > box[1][i] + slack:
            return False
    return True


def plan_state_to_state(
    *,
    current_position: Sequence[float],
    target_position: Sequence[float],
    max_velocity: float | Sequence[float] | None,
    max_acceleration: float | Sequence[float] | None,
    current_velocity: Sequence[float] | None = None,
    target_velocity: Sequence[float] | None = None,
    current_acceleration: Sequence[float] | None = None,
    target_acceleration: Sequence[float] | None = None,
    max_jerk: float | Sequence[float] | None = None,
    position_limits: tuple[Sequence[float], Sequence[float]] | None = None,
    waypoints: Sequence[Sequence[float]] | None = None,
    synchronization: str = "phase",
    samples: int | None = None,
    sample_period: float | None = None,
    at_times: Sequence[float] | None = None,
    duration: float | None = None,
    n: float | None = None,
    compare_n: Sequence[float] | None = None,
    clearance: bool = False,
) -> StateToStatePlan:
    """Plan and sample a time-optimal state-to-state move (rules in the module docstring).

    Parameters
    ----------
    current_position, target_position : sequence of float, length m, [m]
    max_velocity, max_acceleration : float or sequence of float
        [m/s], [m/s²], one for all axes or one per axis; both required.
    current_velocity, target_velocity : sequence of float, optional, [m/s]
        Per axis, default 0.
    current_acceleration, target_acceleration : sequence of float, optional, [m/s²]
        Per axis, default 0; only with ``max_jerk``.
    max_jerk : float or sequence of float, optional, [m/s³]
        One for all axes or one per axis: a jerk-limited (third-order) plan.
    position_limits : (sequence of float, sequence of float), optional, [m]
        ``(min, max)`` per axis.
    waypoints : sequence of sequence of float, optional, [m]
        Up to ``MAX_WAYPOINTS`` intermediate positions, passed without stopping
        (:mod:`core.motion.waypoints`).
    synchronization : {"phase", "time", "none"}
    samples, sample_period, at_times
        Sampling, see :func:`core.motion.planner.sample_times`.
    duration, n, compare_n, clearance
        n-period fields: refused (InvalidInput) when given.

    Returns
    -------
    StateToStatePlan

    Raises
    ------
    InvalidInput
        A missing limit, lists of different lengths, a value out of range, a target velocity
        beyond its limit, n-period fields, a position outside ``position_limits``.
    Infeasible
        A move that cannot stay inside ``position_limits``, or one longer than
        ``MAX_DURATION``.

    Examples
    --------
    >>> plan = plan_state_to_state(current_position=[0.0], target_position=[1.0],
    ...                            current_velocity=[1.0], max_velocity=1.0,
    ...                            max_acceleration=1.0, samples=3)
    >>> plan.duration, plan.position[0].tolist()  # cruise at 1 m/s, then stop: 0.5 + 1
    (1.5, [0.0, 0.71875, 1.0])
    """
    refuse_paper_fields(duration=duration, n=n, compare_n=compare_n, clearance=clearance)
    if synchronization not in ("phase", "time", "none"):
        raise InvalidInput(
            f"synchronization = {synchronization!r} must be one of 'phase', 'time', 'none'",
            loc=("synchronization",),
        )
    c, g = _positions(current_position, target_position)
    m = c.size
    for name, value in (("max_velocity", max_velocity), ("max_acceleration", max_acceleration)):
        if value is None:
            raise InvalidInput(
                f"a state-to-state plan needs {name}: it is the minimum time within "
                "max_velocity and max_acceleration",
                loc=(name,),
            )
    vmax = _axis_values("max_velocity", max_velocity, m, bound=cv.MAX_SPEED)
    amax = _axis_values("max_acceleration", max_acceleration, m, bound=cv.MAX_ACCELERATION)
    jmax = None if max_jerk is None else _axis_values("max_jerk", max_jerk, m, bound=cv.MAX_JERK)
    check_units(vmax, amax, jmax)
    v0 = per_axis("current_velocity", current_velocity, m, cv.MAX_SPEED)
    vf = per_axis("target_velocity", target_velocity, m, cv.MAX_SPEED)
    check_targets(vf, vmax)
    box = position_box(position_limits, c, g)
    if jmax is None:
        for name, value in (
            ("current_acceleration", current_acceleration),
            ("target_acceleration", target_acceleration),
        ):
            if value is not None:
                raise InvalidInput(
                    f"{name} needs max_jerk: without a jerk limit the acceleration jumps "
                    "freely, so a start or target acceleration has no meaning",
                    loc=(name,),
                )
        a0 = af = np.zeros(m)
        limits = [{"velocity": vmax[i], "acceleration": amax[i]} for i in range(m)]
    else:
        a0 = per_axis("current_acceleration", current_acceleration, m, cv.MAX_ACCELERATION)
        af = per_axis("target_acceleration", target_acceleration, m, cv.MAX_ACCELERATION)
        check_target_accelerations(vf, af, vmax, amax, jmax)
        limits = [{"velocity": vmax[i], "acceleration": amax[i], "jerk": jmax[i]} for i in range(m)]
    make = _axis_factory(vmax, amax, jmax)
    points = waypoint_points(waypoints, c, g, box)
    if points is not None and synchronization == "none":
        raise InvalidInput(
            "waypoints need every axis to pass each waypoint at the same instant: use "
            "synchronization 'time' or 'phase', not 'none'",
            loc=("synchronization",),
        )
    with np.errstate(all="ignore"):
        if points is None:
            axes = [make(i, c[i], v0[i], a0[i], g[i], vf[i], af[i]) for i in range(m)]
            states = np.c_[g - c, v0, vf, a0, af]
            synced = synchronize(axes, synchronization, states, limits, timings(axes))
            profiles, fallback, passages = synced.profiles, synced.fallback, None
            minimum, blocked = np.array(synced.minimum_durations), synced.blocked
        else:
            chain = plan_waypoints(
                points,
                (v0, a0),
                (vf, af),
                make,
                timings,
                synchronization,
                limits,
                vmax,
                amax,
                lambda segment: _inside(segment, box),
                halves=jmax is None,
            )
            profiles, fallback, passages = chain.profiles, chain.fallback, chain.passages
            minimum, blocked = None, None
    durations = np.array([p.total for p in profiles])
    total = float(durations.max())
    if not math.isfinite(total) or total > cv.MAX_DURATION:
        i = int(np.argmax(durations))
        raise Infeasible(
            f"axis {i} would take {_fmt(durations[i])} s, beyond the bound of "
            f"{_fmt(cv.MAX_DURATION)} s for a duration: raise max_velocity[{i}] = "
            f"{_fmt(vmax[i])} m/s or max_acceleration[{i}] = {_fmt(amax[i])} m/s²",
            loc=("max_velocity", i),
        )
    extrema = _check_position_limits(profiles, total, box)
    times = sample_times(total, m, samples=samples, sample_period=sample_period, at_times=at_times)
    ends = np.c_[g, vf, af]
    position, velocity, acceleration, jerk = evaluate_profiles(profiles, times, ends=ends)
    timing = [_n_period(p, v0[i], vf[i]) for i, p in enumerate(profiles)]
    return StateToStatePlan(
        mode="minimum_time",
        synchronization=synchronization,
        profile="state-to-state" if max_jerk is None else "jerk-limited",
        current_position=c,
        target_position=g,
        current_velocity=v0,
        target_velocity=vf,
        n=[t[0] for t in timing],
        axis_durations=durations,
        duration=total,
        phase_times=[t[1] for t in timing],
        peak_velocity=np.array([p.peaks()[0] for p in profiles]),
        peak_acceleration=np.array([p.peaks()[1] for p in profiles]),
        phases=[p.phases() for p in profiles],
        overshoot=[_overshoots(p, extrema[i], c[i], g[i]) for i, p in enumerate(profiles)],
        position_extrema=extrema,
        minimum_durations=minimum,
        blocked_intervals=blocked,
        synchronization_fallback=fallback,
        waypoints=passages,
        time=times,
        position=position,
        velocity=velocity,
        acceleration=acceleration,
        jerk=None if max_jerk is None else jerk,
        profiles=tuple(profiles),
    )


def _overshoots(profile: Profile, extrema: FloatArray, start: float, target: float) -> bool:
    """The axis leaves ``[min(start, target), max(start, target)]`` before it arrives."""
    lo, _, hi, _ = profile.extrema()
    tol = POSITION_RTOL * (1.0 + abs(start) + abs(target))
    return lo < min(start, target) - tol or hi > max(start, target) + tol
