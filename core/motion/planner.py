"""Multi-axis n-period plans: modes, synchronization, sampling and the ``compare_n`` family.

The profile of each axis is the seed paper's n-period trapezoid (§4, eqs 15-35), see
``core.motion.trapezoid``. This module decides ``(n, tf)`` for every axis and samples the result.
Vocabulary follows ruckig (``current_position``, ``target_position``, ``max_velocity``,
``max_acceleration``, ``duration``); units: see ``core.conventions``.

Modes (anything else is :class:`~core.errors.InvalidInput` naming the fields that go together):

================================================  =============================================
given                                             plan
================================================  =============================================
``duration`` + ``n`` (limits optional)            the paper's mode: every axis takes ``duration``
                                                  with ``n`` periods; limits, when given, are
                                                  checked (:class:`~core.errors.Infeasible`)
``max_velocity`` + ``max_acceleration``           minimum time
... + ``n``                                       minimum time with ``n`` periods
... + ``duration``                                exactly ``duration``, ``n`` chosen within the
                                                  limits (the smallest feasible ``n``)
================================================  =============================================

Synchronization (limits modes):

- ``"phase"`` (default): one ``(n, tf)`` for all axes, so the path is the straight line from
  current to target in axis space (the paper's Fig 13). ``n`` minimises ``max_i tf_i(n)``;
  because the velocity bound falls with ``n`` and the acceleration bound rises, the best shared
  ``(n, tf)`` is the time-optimal one of a virtual axis with ``A = max_i A_i``,
  ``B² = max_i B_i²`` (``core.motion.trapezoid.time_optimal``).
- ``"time"``: all axes arrive together at the smallest common duration ``max_i tf_i*``; each axis
  has its own ``n``, the smallest that fits that duration within its limits (the gentlest).
- ``"none"``: each axis its own minimum time ``tf_i*`` with ``n_i*``.
- A given ``n`` fixes ``n`` for every axis: ``"time"`` then equals ``"phase"`` and ``"none"``
  gives each axis its own minimum time for that ``n``.
- With a given ``duration`` (stretch), ``"phase"`` shares one ``n``; ``"time"`` and ``"none"``
  both give every axis its own smallest feasible ``n`` for that duration (there is nothing left
  for ``"none"`` to choose, all axes take the duration asked for).
- The paper's mode gives every axis the same ``(n, tf)`` whatever the synchronization.

An axis with zero displacement stays put: velocity and acceleration 0, ``n = 2``; under
``"none"`` its duration is 0. An axis that arrives before the others holds its target.

Hook for the warehouse digital twin (SPEC §8, not implemented here): addressing by
``from_location``/``to_location`` resolves to ``current_position``/``target_position`` before
:func:`plan_trapezoid` is called (the route does it, with the warehouse model), and a
``clearance`` check consumes the sampled :class:`TrajectoryPlan` afterwards; neither changes
this module.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from core import conventions as cv
from core.errors import Infeasible, InvalidInput
from core.motion import trapezoid as tz

__all__ = [
    "DEFAULT_SAMPLES",
    "LIMIT_RTOL",
    "Alternative",
    "Synchronization",
    "TrajectoryPlan",
    "plan_trapezoid",
    "sample_times",
]

Synchronization = Literal["phase", "time", "none"]
Mode = Literal["duration", "minimum_time", "stretch"]
FloatArray = NDArray[np.float64]

#: Samples when the request names no sampling option (SPEC §4).
DEFAULT_SAMPLES = 101
#: Most entries in ``compare_n``.
MAX_COMPARE_N = 100
#: Relative slack when checking a peak against a limit [-]: compared with ``|peak|/limit - 1``.
#: 1e-9 absorbs the rounding of ``n²/(n-1)·D/tf²`` (a few ulp) and of a duration that a client
#: copied from an earlier response, while still flagging any violation a machine could feel.
LIMIT_RTOL = 1e-9
#: Most sample times a ``sample_period`` grid may have before the request is refused; also
#: computed in floating point first, so that ``duration/sample_period`` never allocates.
_MAX_SAMPLES = cv.MAX_SAMPLE_VALUES


@dataclass(frozen=True, eq=False)
class Alternative:
    """One member of the ``compare_n`` family (Figs 10-12): the same request with this ``n``.

    In the paper's mode and the stretch mode the family shares the request's duration (and may
    break the limits: ``within_limits``); in the minimum-time modes each member is the minimum
    time for its ``n`` under the request's synchronization.

    Attributes
    ----------
    n : float
    duration : float, [s]
        When the last axis arrives.
    axis_durations, peak_velocity, peak_acceleration : ndarray, shape (m,)
        [s], signed [m/s], signed [m/s²] (the first period's acceleration).
    within_limits : bool
        False when a given ``max_velocity`` or ``max_acceleration`` is exceeded.
    """

    n: float
    duration: float
    axis_durations: FloatArray
    peak_velocity: FloatArray
    peak_acceleration: FloatArray
    within_limits: bool


@dataclass(frozen=True, eq=False)
class TrajectoryPlan:
    """A planned and sampled multi-axis move.

    Attributes
    ----------
    mode : {"duration", "minimum_time", "stretch"}
    synchronization : {"phase", "time", "none"}
    current_position, target_position : ndarray, shape (m,), [m]
    n : ndarray, shape (m,)
        Periods per axis.
    axis_durations : ndarray, shape (m,), [s]
        Arrival time per axis.
    duration : float, [s]
        When the last axis arrives.
    phase_times : ndarray, shape (m, 2), [s]
        ``[tf/n, (n-1)·tf/n]`` per axis.
    peak_velocity, peak_acceleration : ndarray, shape (m,)
        Signed, [m/s] and [m/s²].
    time : ndarray, shape (k,), [s]
    position, velocity, acceleration : ndarray, shape (m, k)
        Axis-major samples.
    alternatives : tuple of Alternative
        The ``compare_n`` family, in the order asked; empty when not asked.
    """

    mode: Mode
    synchronization: Synchronization
    current_position: FloatArray
    target_position: FloatArray
    n: FloatArray
    axis_durations: FloatArray
    duration: float
    phase_times: FloatArray
    peak_velocity: FloatArray
    peak_acceleration: FloatArray
    time: FloatArray
    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    alternatives: tuple[Alternative, ...] = field(default=())


@dataclass(frozen=True)
class _Limits:
    velocity: FloatArray | None  # (m,) or None
    acceleration: FloatArray | None


def _fmt(x: float) -> str:
    return f"{x:.12g}"


def _axis_values(name: str, value: float | Sequence[float], m: int, *, bound: float) -> FloatArray:
    """A per-axis positive limit from one number or a list of ``m`` numbers."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        values = np.full(m, float(value))
        locs: list[tuple[str | int, ...]] = [(name,)] * m
    else:
        values = np.asarray(list(value), dtype=np.float64)
        if values.ndim != 1 or values.size != m:
            raise InvalidInput(
                f"{name} has {values.size} values but current_position and target_position "
                f"have {m} axes: give one number for all axes or one per axis",
                loc=(name,),
            )
        locs = [(name, i) for i in range(m)]
    for i, v in enumerate(values):
        if not (math.isfinite(v) and 0.0 < v <= bound):
            raise InvalidInput(
                f"{'.'.join(map(str, locs[i]))} = {_fmt(v)} must be a finite number in "
                f"(0, {_fmt(bound)}]",
                loc=locs[i],
            )
    return values


def _positions(current: Sequence[float], target: Sequence[float]) -> tuple[FloatArray, FloatArray]:
    c = np.asarray(list(current), dtype=np.float64)
    g = np.asarray(list(target), dtype=np.float64)
    for name, arr in (("current_position", c), ("target_position", g)):
        if arr.ndim != 1 or not 1 <= arr.size <= cv.MAX_AXES:
            raise InvalidInput(
                f"{name} has {arr.size} axes; between 1 and {cv.MAX_AXES} are allowed",
                loc=(name,),
            )
        bad = np.flatnonzero(~(np.isfinite(arr) & (np.abs(arr) <= cv.MAX_LENGTH)))
        if bad.size:
            i = int(bad[0])
            raise InvalidInput(
                f"{name}[{i}] = {_fmt(arr[i])} must be finite with |x| <= {_fmt(cv.MAX_LENGTH)}",
                loc=(name, i),
            )
    if c.size != g.size:
        raise InvalidInput(
            f"current_position has {c.size} axes but target_position has {g.size}: "
            "they must have the same length",
            loc=("target_position",),
        )
    return c, g


def _check_scalar(name: str, value: float, lo: float, hi: float, *, lo_open: bool) -> float:
    ok = (lo < value if lo_open else lo <= value) and value <= hi
    if isinstance(value, bool) or not (math.isfinite(value) and ok):
        interval = f"{'(' if lo_open else '['}{_fmt(lo)}, {_fmt(hi)}]"
        raise InvalidInput(f"{name} = {value!r} must be a finite number in {interval}", loc=(name,))
    return float(value)


def _mode(duration: float | None, n: float | None, have_v: bool, have_a: bool) -> Mode:
    if duration is not None and n is not None:
        return "duration"
    if have_v and have_a:
        return "stretch" if duration is not None else "minimum_time"
    if have_v != have_a:
        given, missing = ("max_velocity", "max_acceleration")[:: 1 if have_v else -1]
        raise InvalidInput(
            f"{given} needs {missing}: max_velocity and max_acceleration go together for a "
            "minimum-time plan (or give duration and n for the paper's mode, where either "
            "limit alone is checked)",
            loc=(missing,),
        )
    if duration is not None:
        raise InvalidInput(
            "duration needs n (the paper's mode: duration + n) or max_velocity and "
            "max_acceleration (the slowest acceptable move within the limits)",
            loc=("n",),
        )
    if n is not None:
        raise InvalidInput(
            "n needs duration (the paper's mode: duration + n) or max_velocity and "
            "max_acceleration (the minimum time with n periods)",
            loc=("duration",),
        )
    raise InvalidInput(
        "give duration and n (the paper's mode), or max_velocity and max_acceleration "
        "(minimum time; optionally with n, or with duration)",
        loc=(),
    )


def sample_times(
    duration: float,
    axes: int,
    *,
    samples: int | None = None,
    sample_period: float | None = None,
    at_times: Sequence[float] | None = None,
) -> FloatArray:
    """The sample times of a plan, checked against the sample budget before allocating.

    Parameters
    ----------
    duration : float, [s]
        When the last axis arrives.
    axes : int
        Number of axes (the budget counts sample-axis values: ``len(times) · axes``).
    samples : int, optional
        ``>= 2`` evenly spaced times from 0 to ``duration``, both included.
    sample_period : float, optional, [s]
        ``0, p, 2p, ...`` up to ``duration``, plus ``duration`` itself when it is not on the grid.
    at_times : sequence of float, optional, [s]
        Explicit times ``>= 0``, kept in the order given.

    At most one option may be given; none means ``DEFAULT_SAMPLES``.

    Returns
    -------
    ndarray, shape (k,), [s]

    Raises
    ------
    InvalidInput
        Several options, a bad value, or more than ``MAX_SAMPLE_VALUES`` sample-axis values.
    """
    given = [
        name
        for name, value in (
            ("samples", samples),
            ("sample_period", sample_period),
            ("at_times", at_times),
        )
        if value is not None
    ]
    if len(given) > 1:
        raise InvalidInput(
            f"give at most one of samples, sample_period and at_times (got {', '.join(given)})",
            loc=(given[1],),
        )
    budget = cv.MAX_SAMPLE_VALUES

    def too_many(name: str, count: float, how: str) -> InvalidInput:
        return InvalidInput(
            f"{name}: {how} gives {_fmt(count)} samples × {axes} axes = {_fmt(count * axes)} "
            f"values, more than the limit of {budget:,} sample-axis values",
            loc=(name,),
        )

    if at_times is not None:
        t = np.asarray(list(at_times), dtype=np.float64)
        if t.ndim != 1 or t.size < 1:
            raise InvalidInput("at_times must list at least one time", loc=("at_times",))
        if t.size * axes > budget:
            raise too_many("at_times", t.size, f"{t.size} times")
        bad = np.flatnonzero(~(np.isfinite(t) & (t >= 0.0) & (t <= cv.MAX_DURATION)))
        if bad.size:
            i = int(bad[0])
            raise InvalidInput(
                f"at_times[{i}] = {_fmt(t[i])} must be a finite time in [0, "
                f"{_fmt(cv.MAX_DURATION)}] s",
                loc=("at_times", i),
            )
        return t
    if sample_period is not None:
        p = _check_scalar("sample_period", sample_period, 0.0, cv.MAX_DURATION, lo_open=True)
        steps = duration / p  # float: a tiny period cannot allocate before this check
        count = math.floor(steps * (1.0 + 1e-12)) + 1.0 if math.isfinite(steps) else math.inf
        on_grid = (count - 1.0) * p >= duration * (1.0 - 1e-12)
        total = count + (0.0 if on_grid else 1.0)
        if not math.isfinite(total) or total * axes > budget:
            how = f"duration {_fmt(duration)} s / sample_period {_fmt(p)} s"
            raise too_many("sample_period", total, how)
        t = np.arange(int(count), dtype=np.float64) * p
        if on_grid:
            t[-1] = duration  # the last grid point is the arrival, up to rounding
            return t
        return np.append(t, duration)
    k = DEFAULT_SAMPLES if samples is None else samples
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 2:
        raise InvalidInput(f"samples = {k!r} must be an integer >= 2", loc=("samples",))
    if k * axes > budget:
        raise too_many("samples", k, f"{k} samples")
    return np.linspace(0.0, duration, int(k))


def _limit_terms(distance: FloatArray, limits: _Limits) -> tuple[FloatArray, FloatArray]:
    zeros = np.zeros_like(distance)
    A = zeros if limits.velocity is None else tz.velocity_terms(distance, limits.velocity)
    B = (
        zeros
        if limits.acceleration is None
        else tz.acceleration_terms(distance, limits.acceleration)
    )
    return A, B


def _violations(
    displacement: FloatArray, durations: FloatArray, n: FloatArray, limits: _Limits
) -> list[tuple[str, int, float, float]]:
    """``(limit name, axis, |peak|, limit)`` for each exceeded limit, worst first."""
    found: list[tuple[float, str, int, float, float]] = []
    for name, peak, lim in (
        ("max_velocity", tz.peak_velocity(displacement, durations, n), limits.velocity),
        ("max_acceleration", tz.peak_acceleration(displacement, durations, n), limits.acceleration),
    ):
        if lim is None:
            continue
        ratio = np.abs(peak) / lim
        for i in np.flatnonzero(ratio > 1.0 + LIMIT_RTOL):
            found.append((float(ratio[i]), name, int(i), float(abs(peak[i])), float(lim[i])))
    found.sort(key=lambda item: -item[0])
    return [item[1:] for item in found]


def _solve(
    mode: Mode,
    sync: Synchronization,
    displacement: FloatArray,
    limits: _Limits,
    duration: float | None,
    n: float | None,
) -> tuple[FloatArray, FloatArray]:
    """``(n, tf)`` per axis for the mode and synchronization (module docstring)."""
    m = displacement.size
    distance = np.abs(displacement)
    if mode == "duration":
        assert duration is not None and n is not None
        return np.full(m, n), np.full(m, duration)

    A, B = _limit_terms(distance, limits)
    if mode == "minimum_time":
        if n is not None:
            tf = tz.minimum_duration_for_n(A, B, n)
            if sync != "none":
                tf = np.full(m, tf.max())
            return np.full(m, n), tf
        if sync == "phase":
            n_shared, tf_shared = tz.time_optimal(A.max(), B.max())
            return np.full(m, float(n_shared)), np.full(m, float(tf_shared))
        n_opt, tf_opt = tz.time_optimal(A, B)
        if sync == "none":
            return n_opt, tf_opt
        T = float(tf_opt.max())
        return _stretch_each(A, np.full(m, T), n_opt, tf_opt), np.full(m, T)

    # stretch: exactly `duration`, the smallest feasible n
    assert duration is not None
    T = duration
    if sync == "phase":
        n_best, tf_best = tz.time_optimal(A.max(), B.max())
        _require_at_least(T, float(tf_best), "phase", A, B, limits)
        n_shared = _stretch_each(A.max(), np.asarray(T), n_best, tf_best)
        return np.full(m, float(n_shared)), np.full(m, T)
    n_opt, tf_opt = tz.time_optimal(A, B)
    _require_at_least(T, float(tf_opt.max()), sync, A, B, limits)
    return _stretch_each(A, np.full(m, T), n_opt, tf_opt), np.full(m, T)


def _stretch_each(
    A: FloatArray, T: FloatArray, n_opt: FloatArray, tf_opt: FloatArray
) -> FloatArray:
    """Per axis, the smallest ``n`` that takes ``T >= tf*`` within the limits.

    An axis whose optimum is ``T`` itself keeps ``n*``, so that the rounding of ``T/(T - A)``
    cannot nudge the limiting axis off its time-optimal profile; mathematically the smallest
    feasible ``n`` never exceeds ``n*``, and the ``minimum`` keeps it so in floating point.
    """
    n = np.minimum(tz.smallest_n_for_duration(A, T), n_opt)
    return np.where(T <= tf_opt, n_opt, n)


def _require_at_least(
    T: float, shortest: float, sync: str, A: FloatArray, B2: FloatArray, limits: _Limits
) -> None:
    if T >= shortest * (1.0 - LIMIT_RTOL):
        return
    assert limits.velocity is not None and limits.acceleration is not None
    if sync == "phase":
        # the shared n is set by the largest |D|/vmax and the largest |D|/amax
        i, j = int(np.argmax(A)), int(np.argmax(B2))
        why = (
            f"one n for all axes must suit max_velocity[{i}] = {_fmt(limits.velocity[i])} m/s "
            f"on axis {i} and max_acceleration[{j}] = {_fmt(limits.acceleration[j])} m/s² on "
            f"axis {j}"
        )
        per_axis = float(tz.time_optimal(A, B2)[1].max())
        if per_axis < shortest * (1.0 - LIMIT_RTOL):
            why += f"; synchronization 'time' needs only {_fmt(per_axis)} s"
    else:
        _, tf_axes = tz.time_optimal(A, B2)
        i = int(np.argmax(tf_axes))
        why = (
            f"axis {i} limits it with max_velocity[{i}] = {_fmt(limits.velocity[i])} m/s and "
            f"max_acceleration[{i}] = {_fmt(limits.acceleration[i])} m/s²"
        )
    raise Infeasible(
        f"duration = {_fmt(T)} s is too short: the shortest feasible duration with "
        f"synchronization '{sync}' is {_fmt(shortest)} s ({why})",
        loc=("duration",),
    )


def _check_paper_mode(displacement: FloatArray, duration: float, n: float, limits: _Limits) -> None:
    problems = _violations(
        displacement, np.full(displacement.size, duration), np.full(displacement.size, n), limits
    )
    if not problems:
        return
    name, i, value, lim = problems[0]
    A, B = _limit_terms(np.abs(displacement), limits)
    shortest = float(tz.minimum_duration_for_n(A, B, n).max())
    unit = "m/s" if name == "max_velocity" else "m/s²"
    quantity = "peak velocity" if name == "max_velocity" else "peak acceleration"
    raise Infeasible(
        f"axis {i}: {quantity} {_fmt(value)} {unit} exceeds {name}[{i}] = {_fmt(lim)} {unit} "
        f"with duration = {_fmt(duration)} s and n = {_fmt(n)}; the shortest feasible "
        f"duration for n = {_fmt(n)} within the given limits is {_fmt(shortest)} s",
        loc=("duration",),
    )


def _check_bounded(
    displacement: FloatArray, n: FloatArray, tf: FloatArray, limits: _Limits
) -> None:
    """Refuse plans whose numbers leave the accepted or the representable range.

    A duration above ``MAX_DURATION`` comes from limits far too low for the distance; a
    non-finite ``n``, ``tf`` or peak from magnitudes whose ratios overflow or underflow double
    precision (a displacement of 1e-320 m, a speed of 1e-306 m/s).
    """
    with np.errstate(all="ignore"):
        peaks = np.abs(tz.peak_velocity(displacement, tf, n)) + np.abs(
            tz.peak_acceleration(displacement, tf, n)
        )
    finite = np.isfinite(n) & np.isfinite(tf) & np.isfinite(peaks)
    bad = np.flatnonzero(~(finite & (tf <= cv.MAX_DURATION)))
    if not bad.size:
        return
    i = int(bad[0])
    what = []
    if limits.velocity is not None:
        what.append(f"max_velocity[{i}] = {_fmt(limits.velocity[i])} m/s")
    if limits.acceleration is not None:
        what.append(f"max_acceleration[{i}] = {_fmt(limits.acceleration[i])} m/s²")
    given = " and ".join(what) or "these limits"
    loc = ("max_velocity", i) if limits.velocity is not None else ("max_acceleration", i)
    if finite[i]:
        raise Infeasible(
            f"axis {i} would take {_fmt(tf[i])} s (n = {_fmt(n[i])}), beyond the bound of "
            f"{_fmt(cv.MAX_DURATION)} s for a duration, with {given}; raise the limits",
            loc=loc,
        )
    raise InvalidInput(
        f"axis {i}: a displacement of {_fmt(displacement[i])} m with {given} gives numbers "
        f"outside double precision (n = {_fmt(n[i])}, duration = {_fmt(tf[i])} s); use "
        "magnitudes whose ratios stay within about 1e±300",
        loc=loc,
    )


def _alternative(
    mode: Mode,
    sync: Synchronization,
    displacement: FloatArray,
    limits: _Limits,
    duration: float | None,
    n: float,
) -> Alternative:
    if mode == "minimum_time":
        n_axes, tf = _solve("minimum_time", sync, displacement, limits, None, n)
        within = True
    else:
        assert duration is not None
        n_axes, tf = np.full(displacement.size, n), np.full(displacement.size, duration)
        within = not _violations(displacement, tf, n_axes, limits)
    _check_bounded(displacement, n_axes, tf, limits)
    return Alternative(
        n=n,
        duration=float(tf.max()),
        axis_durations=tf,
        peak_velocity=tz.peak_velocity(displacement, tf, n_axes),
        peak_acceleration=tz.peak_acceleration(displacement, tf, n_axes),
        within_limits=within,
    )


def plan_trapezoid(
    *,
    current_position: Sequence[float],
    target_position: Sequence[float],
    duration: float | None = None,
    n: float | None = None,
    max_velocity: float | Sequence[float] | None = None,
    max_acceleration: float | Sequence[float] | None = None,
    synchronization: Synchronization = "phase",
    samples: int | None = None,
    sample_period: float | None = None,
    at_times: Sequence[float] | None = None,
    compare_n: Sequence[float] | None = None,
) -> TrajectoryPlan:
    """Plan and sample an n-period move of 1 to 16 axes (SPEC §4; modes in the module docstring).

    Parameters
    ----------
    current_position, target_position : sequence of float, length m, [m]
        Start and goal per axis (1 <= m <= 16).
    duration : float, optional, [s]
        With ``n``: the paper's mode. With both limits: stretch the move to exactly this long.
    n : float, optional
        Number of periods, ``2 <= n <= 1e6``.
    max_velocity, max_acceleration : float or sequence of float, optional
        [m/s], [m/s²]; one number for all axes or one per axis; both for the minimum-time modes.
    synchronization : {"phase", "time", "none"}
    samples, sample_period, at_times
        Sampling, see :func:`sample_times`; default ``DEFAULT_SAMPLES`` samples.
    compare_n : sequence of float, optional
        n values for the family of :class:`Alternative`.

    Returns
    -------
    TrajectoryPlan

    Raises
    ------
    InvalidInput
        A combination of fields that is not a mode, lists of different lengths, a value out of
        its range, too many samples.
    Infeasible
        ``duration`` too short for the limits (the message gives the shortest feasible one), or
        a plan longer than ``MAX_DURATION``.

    Examples
    --------
    >>> plan = plan_trapezoid(current_position=[0.0], target_position=[3.0], duration=2.0, n=3.0,
    ...                       samples=5)
    >>> plan.peak_velocity.tolist(), plan.position[0].tolist()
    ([2.25], [0.0, 0.421875, 1.5, 2.578125, 3.0])
    """
    if synchronization not in ("phase", "time", "none"):
        raise InvalidInput(
            f"synchronization = {synchronization!r} must be one of 'phase', 'time', 'none'",
            loc=("synchronization",),
        )
    c, g = _positions(current_position, target_position)
    m = c.size
    if duration is not None:
        duration = _check_scalar("duration", duration, 0.0, cv.MAX_DURATION, lo_open=True)
    if n is not None:
        n = _check_scalar("n", n, 2.0, cv.MAX_PERIODS, lo_open=False)
    limits = _Limits(
        velocity=None
        if max_velocity is None
        else _axis_values("max_velocity", max_velocity, m, bound=cv.MAX_SPEED),
        acceleration=None
        if max_acceleration is None
        else _axis_values("max_acceleration", max_acceleration, m, bound=cv.MAX_ACCELERATION),
    )
    mode = _mode(duration, n, limits.velocity is not None, limits.acceleration is not None)
    family: list[float] = []
    if compare_n is not None:
        family = list(compare_n)
        if not 1 <= len(family) <= MAX_COMPARE_N:
            raise InvalidInput(
                f"compare_n has {len(family)} values; between 1 and {MAX_COMPARE_N} are allowed",
                loc=("compare_n",),
            )
        for j, value in enumerate(family):
            _check_scalar(f"compare_n[{j}]", value, 2.0, cv.MAX_PERIODS, lo_open=False)

    d = g - c
    with np.errstate(all="ignore"):
        if mode == "duration":
            assert duration is not None and n is not None
            _check_paper_mode(d, duration, n, limits)
        n_axes, tf = _solve(mode, synchronization, d, limits, duration, n)
        _check_bounded(d, n_axes, tf, limits)
        total = float(tf.max())
        times = sample_times(
            total, m, samples=samples, sample_period=sample_period, at_times=at_times
        )
        position, velocity, acceleration = tz.evaluate(c, g, tf, n_axes, times)
        alternatives = tuple(
            _alternative(mode, synchronization, d, limits, duration, float(value))
            for value in family
        )
    return TrajectoryPlan(
        mode=mode,
        synchronization=synchronization,
        current_position=c,
        target_position=g,
        n=n_axes,
        axis_durations=tf,
        duration=total,
        phase_times=tz.phase_times(tf, n_axes),
        peak_velocity=tz.peak_velocity(d, tf, n_axes),
        peak_acceleration=tz.peak_acceleration(d, tf, n_axes),
        time=times,
        position=position,
        velocity=velocity,
        acceleration=acceleration,
        alternatives=alternatives,
    )
