"""``POST /plan``: the seed paper's n-period trajectories for 1 to 16 axes (SPEC §4)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from fastapi import APIRouter, Request, Response

from core.asrs.clearance import crane_clearance
from core.asrs.warehouse import Warehouse
from core.motion import TrajectoryPlan, plan_trapezoid
from schemas.plan import ClearanceOut, PlanAlternative, PlanRequest, PlanResponse, PlanSamples
from service.deps import RecorderDep, record_and_respond

router = APIRouter(tags=["plan"])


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


def _response(plan: TrajectoryPlan) -> PlanResponse:
    # The sample lists come from ndarray.tolist() (plain Python floats, finite by construction
    # in core) and skip re-validation: checking 70,000 floats again would cost about half of
    # what encoding them costs (bench/bench_plan.py measures the route against that encoding).
    samples = PlanSamples.model_construct(
        time=plan.time.tolist(),
        position=plan.position.tolist(),
        velocity=plan.velocity.tolist(),
        acceleration=plan.acceleration.tolist(),
    )
    return PlanResponse(
        mode=plan.mode,
        synchronization=plan.synchronization,
        duration=plan.duration,
        axis_durations=plan.axis_durations.tolist(),
        n=plan.n.tolist(),
        phase_times=plan.phase_times.tolist(),
        peak_velocity=plan.peak_velocity.tolist(),
        peak_acceleration=plan.peak_acceleration.tolist(),
        samples=samples,
        alternatives=None
        if not plan.alternatives
        else [
            PlanAlternative(
                n=alt.n,
                duration=alt.duration,
                axis_durations=alt.axis_durations.tolist(),
                peak_velocity=alt.peak_velocity.tolist(),
                peak_acceleration=alt.peak_acceleration.tolist(),
                within_limits=alt.within_limits,
            )
            for alt in plan.alternatives
        ],
    )


@router.post("/plan", response_model=PlanResponse)
def plan(
    body: PlanRequest, request: Request, response: Response, recorder: RecorderDep
) -> PlanResponse:
    """Plan a rest-to-rest move with the n-period trapezoid and sample it.

    The paper's mode (``duration`` + ``n``), or minimum time within ``max_velocity`` and
    ``max_acceleration`` (optionally for a given ``n``, or stretched to a given ``duration``),
    with ``phase``, ``time`` or ``none`` synchronization across axes.
    """
    warehouse = request.app.state.warehouse
    axes = _axes(body, warehouse)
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
    out = _response(result)
    if axes.names is not None:
        update: dict = {"axes": axes.names}
        if body.clearance:
            c = crane_clearance(warehouse, result)
            update["clearance"] = ClearanceOut(**dataclasses.asdict(c))
        out = out.model_copy(update=update)
    return record_and_respond(request, response, recorder, "plan", body, out)
