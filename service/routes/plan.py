"""``POST /plan``: the seed paper's n-period trajectories for 1 to 16 axes (SPEC §4).

``compute`` and ``inline`` are this endpoint's entries in the registry (``service.endpoints``),
which serves the route. With ``sweep`` (SPEC §15) the planned move also carries a body through
a scene (``core.geometry.sweep``): ``_sweep_scene`` maps the wire bodies, ``_sweep`` the rest.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from core.asrs.clearance import crane_clearance
from core.asrs.warehouse import Warehouse
from core.errors import InvalidInput
from core.geometry import Body, Obstacles
from core.geometry.sweep import clearance_at, sweep
from core.motion import StateToStatePlan, TrajectoryPlan, plan_state_to_state, plan_trapezoid
from core.motion.path import plan_path
from core.motion.state_to_state import kernels_ready
from schemas.distance import Body as WireBody
from schemas.plan import ClearanceOut, PlanRequest
from schemas.sweep import CURVE_POINTS, SweepRequest
from service.mappers import distance_body_to_core

CRANE_AXES = ["travel", "lift", "fork"]


@dataclass(frozen=True)
class _Axes:
    current: list[float]
    target: list[float]
    max_velocity: float | list[float] | None
    max_acceleration: float | list[float] | None
    names: list[str] | None


def _axes(body: PlanRequest, warehouse: Warehouse) -> _Axes:
    """Start, goal and limits per axis: as given, or the crane's.

    The crane's axes [travel x, lift z, fork y] are planned for warehouse locations, and for
    three raw axes with ``clearance``. A location is served with the fork retracted (y = 0), so
    a move between two locations plans travel and lift and holds the fork. Crane axes without
    limits in the request get the crane's.
    """
    if body.from_location is None:
        current, target = body.current_position, body.target_position
        if not body.clearance:
            return _Axes(current, target, body.max_velocity, body.max_acceleration, None)
    else:
        ends = []
        for name in ("from_location", "to_location"):
            where = getattr(body, name)
            x, z, _ = warehouse.location(where.bay, where.level, where.side, loc=(name,))
            ends.append([x, z, 0.0])
        current, target = ends
    v, a = body.max_velocity, body.max_acceleration
    if v is None and a is None:
        axes = (warehouse.crane.travel, warehouse.crane.lift, warehouse.crane.fork)
        v = [ax.max_velocity for ax in axes]
        a = [ax.max_acceleration for ax in axes]
    return _Axes(current, target, v, a, CRANE_AXES)


def _payload(plan: TrajectoryPlan) -> dict[str, Any]:
    """The ``PlanResponse`` body as a mapping with numpy arrays, for ``encode_result``.

    The samples (up to 10^6 values) go straight from float64 arrays to JSON: building the
    pydantic model first would copy them into Python floats and validate them again, which
    costs about three times the encoding (bench/bench_plan.py). Core guarantees them finite;
    the fuzz test checks the bytes against ``PlanResponse``.
    """
    c = np.ascontiguousarray
    return {
        "mode": plan.mode,
        "synchronization": plan.synchronization,
        "duration": plan.duration,
        "current_position": c(plan.current_position),
        "target_position": c(plan.target_position),
        "axis_durations": c(plan.axis_durations),
        "n": c(plan.n),
        "phase_times": c(plan.phase_times),
        "peak_velocity": c(plan.peak_velocity),
        "peak_acceleration": c(plan.peak_acceleration),
        "axes": None,
        "clearance": None,
        "sweep": None,
        "samples": {
            "time": c(plan.time),
            "position": c(plan.position),
            "velocity": c(plan.velocity),
            "acceleration": c(plan.acceleration),
        },
        "alternatives": None
        if not plan.alternatives
        else [
            {
                "n": alt.n,
                "duration": alt.duration,
                "axis_durations": c(alt.axis_durations),
                "peak_velocity": c(alt.peak_velocity),
                "peak_acceleration": c(alt.peak_acceleration),
                "within_limits": alt.within_limits,
            }
            for alt in plan.alternatives
        ],
    }


#: Request fields that ask for a state-to-state plan instead of the n-period family.
STATE_TO_STATE_FIELDS = (
    "current_velocity",
    "target_velocity",
    "current_acceleration",
    "target_acceleration",
    "max_jerk",
    "waypoints",
    "position_limits",
)


def _is_state_to_state(body: PlanRequest) -> bool:
    """Any state-to-state field present (even all zeros) selects the state-to-state planner."""
    return any(getattr(body, name) is not None for name in STATE_TO_STATE_FIELDS)


def _state_to_state(body: PlanRequest, axes: _Axes) -> StateToStatePlan:
    """The request's state-to-state plan (``core.motion.state_to_state``)."""
    limits = body.position_limits
    return plan_state_to_state(
        current_position=axes.current,
        target_position=axes.target,
        max_velocity=axes.max_velocity,
        max_acceleration=axes.max_acceleration,
        current_velocity=body.current_velocity,
        target_velocity=body.target_velocity,
        current_acceleration=body.current_acceleration,
        target_acceleration=body.target_acceleration,
        max_jerk=body.max_jerk,
        position_limits=None if limits is None else (limits.min, limits.max),
        waypoints=body.waypoints,
        synchronization=body.synchronization,
        samples=body.samples,
        sample_period=body.sample_period,
        at_times=body.at_times,
        duration=body.duration,
        n=body.n,
        compare_n=body.compare_n,
        clearance=body.clearance,
    )


def _state_to_state_payload(plan: StateToStatePlan) -> dict[str, Any]:
    """The ``PlanResponse`` body of a state-to-state plan (same encoding as :func:`_payload`)."""
    c = np.ascontiguousarray
    samples = {
        "time": c(plan.time),
        "position": c(plan.position),
        "velocity": c(plan.velocity),
        "acceleration": c(plan.acceleration),
    }
    if plan.jerk is not None:
        samples["jerk"] = c(plan.jerk)
    return {
        "mode": plan.mode,
        "synchronization": plan.synchronization,
        "duration": plan.duration,
        "current_position": c(plan.current_position),
        "target_position": c(plan.target_position),
        "axis_durations": c(plan.axis_durations),
        "n": plan.n,
        "phase_times": plan.phase_times,
        "peak_velocity": c(plan.peak_velocity),
        "peak_acceleration": c(plan.peak_acceleration),
        "axes": None,
        "clearance": None,
        "sweep": None,
        "samples": samples,
        "alternatives": None,
        "profile": plan.profile,
        "phases": [[dataclasses.asdict(ph) for ph in axis] for axis in plan.phases],
        "overshoot": plan.overshoot,
        "position_extrema": c(plan.position_extrema),
        "minimum_durations": None if plan.minimum_durations is None else c(plan.minimum_durations),
        "blocked_intervals": plan.blocked_intervals,
        "synchronization_fallback": plan.synchronization_fallback,
        "waypoints": None
        if plan.waypoints is None
        else [dataclasses.asdict(w) for w in plan.waypoints],
    }


#: Sample-axis values up to which a plan is computed on the event loop (about 2 ms of work).
INLINE_VALUES = 100_000


def inline(body: PlanRequest) -> bool:
    """A plan cheap enough to compute on the event loop: bounded sampling, no clearance check,
    no sweep (up to 10,000 obstacles: milliseconds to seconds, and a first compile), no
    waypoints (up to 1,000 segments to choose velocities for: tens of ms to seconds) and, for a
    state-to-state plan, its compiled kernels already in this process (the first such
    plan compiles or loads them: up to tens of seconds, which must not hold the event loop).

    A typical plan takes a millisecond or two; the hop to the thread pool costs about as much
    again (bench/bench_plan.py), so light plans run inline and only the others go to the pool.
    """
    axes = len(body.current_position) if body.current_position is not None else 3
    count = body.samples if body.samples is not None else None
    if body.at_times is not None:
        count = len(body.at_times)
    if body.sample_period is None and count is None:
        count = 101
    simple = not body.clearance and body.sweep is None and body.waypoints is None
    simple = simple and (not _is_state_to_state(body) or kernels_ready())
    return simple and count is not None and count * axes <= INLINE_VALUES


def compute(body: PlanRequest, warehouse: Warehouse) -> dict[str, Any]:
    """Plan a move of 1 to 16 axes and sample it.

    Rest to rest, the paper's n-period trapezoid: the paper's mode (``duration`` + ``n``), or
    minimum time within ``max_velocity`` and ``max_acceleration`` (optionally for a given
    ``n``, or stretched to a given ``duration``). From any state to any state
    (``current_velocity``, ``target_velocity``, accelerations), jerk-limited with ``max_jerk``,
    through ``waypoints`` and within ``position_limits``: the time-optimal profile. With
    ``phase``, ``time`` or ``none`` synchronization across axes. With ``sweep``, a convex body
    carried by up to three of the axes through up to 10,000 obstacles: its first contact and
    least clearance, certified at every instant of the move (not sampled).
    """
    axes = _axes(body, warehouse)
    if _is_state_to_state(body):
        moved = _state_to_state(body, axes)
        out = _state_to_state_payload(moved)
        if axes.names is not None:
            out["axes"] = axes.names
        if body.sweep is not None:
            out["sweep"] = _sweep(body.sweep, moved)
        return out
    result = plan_trapezoid(
        current_position=axes.current,
        target_position=axes.target,
        duration=body.duration,
        n=body.n,
        max_velocity=axes.max_velocity,
        max_acceleration=axes.max_acceleration,
        synchronization=body.synchronization,
        samples=body.samples,
        sample_period=body.sample_period,
        at_times=body.at_times,
        compare_n=body.compare_n,
    )
    out = _payload(result)
    if axes.names is not None:
        out["axes"] = axes.names
    if body.clearance:
        clearance = crane_clearance(warehouse, result)
        out["clearance"] = ClearanceOut(**dataclasses.asdict(clearance)).model_dump()
    if body.sweep is not None:
        out["sweep"] = _sweep(body.sweep, result)
    return out


class _ArrayPose(NamedTuple):
    """A wire body with its pose as float64 arrays, for ``distance_body_to_core``: once the
    kernels are warm, ``core.geometry.Body`` packs arrays in one compiled call, while lists go
    through numba's failed dispatch first (0.2-0.6 ms a body: most of a 1,000-body request)."""

    shape: Any
    position: np.ndarray
    quat_xyzw: np.ndarray
    linear: Any


def _posed(body: WireBody) -> _ArrayPose:
    f64 = np.float64
    return _ArrayPose(
        body.shape, np.asarray(body.position, f64), np.asarray(body.quat_xyzw, f64), body.linear
    )


def _sweep_scene(req: SweepRequest) -> tuple[Body, Obstacles]:
    """The wire's moving body and obstacles as core bodies (errors name ``sweep.<field>``)."""
    body = distance_body_to_core(_posed(req.body), ("sweep", "body"))  # type: ignore[arg-type]
    shapes: dict[tuple[Any, ...], Any] = {}
    obstacles = [
        distance_body_to_core(_posed(ob), ("sweep", "obstacles", i), shapes)  # type: ignore[arg-type]
        for i, ob in enumerate(req.obstacles)
    ]
    return body, Obstacles(obstacles)


def _sweep(req: SweepRequest, plan: TrajectoryPlan | StateToStatePlan) -> dict[str, Any]:
    """The ``sweep`` response: the certified first contact and least clearance of the carried
    body, and the clearance curve at ``CURVE_POINTS`` instants (plus the two reported ones)."""
    try:
        path = plan_path(plan, req.axes_to_xyz, req.offset)
    except InvalidInput as err:
        raise type(err)(f"sweep.{err.message}", loc=("sweep", *err.loc)) from None
    body, obstacles = _sweep_scene(req)
    r = sweep(body, obstacles, path, margin=req.margin, tolerance=req.tolerance)
    marks = [r.min_clearance_time]
    if r.first_contact_time is not None:
        marks.append(r.first_contact_time)
    times = np.unique(np.concatenate([np.linspace(0.0, path.duration, CURVE_POINTS), marks]))
    clearance, nearest = clearance_at(body, obstacles, path, times)
    vector = None if r.first_contact_point is None else r.first_contact_point.tolist()
    return {
        "first_contact_time": r.first_contact_time,
        "first_contact_obstacle": r.first_contact_obstacle,
        "first_contact_point": vector,
        "first_contact_position": None
        if r.first_contact_position is None
        else r.first_contact_position.tolist(),
        "min_clearance": r.min_clearance,
        "min_clearance_lower_bound": r.min_clearance_lower_bound,
        "min_clearance_time": r.min_clearance_time,
        "min_clearance_obstacle": r.min_clearance_obstacle,
        "certified": r.certified,
        "certified_until": r.certified_until,
        "evaluations": r.evaluations,
        "samples": {"time": times, "clearance": clearance, "obstacle": nearest},
    }
