"""``POST /plan``: the seed paper's n-period trajectories for 1 to 16 axes (SPEC §4)."""

from __future__ import annotations

from fastapi import APIRouter, Request, Response

from core.motion import TrajectoryPlan, plan_trapezoid
from schemas.plan import PlanAlternative, PlanRequest, PlanResponse, PlanSamples
from service.deps import RecorderDep, record_and_respond

router = APIRouter(tags=["plan"])


def _axis_positions(body: PlanRequest) -> tuple[list[float], list[float]]:
    """Start and goal per axis.

    Hook for the warehouse (SPEC §8): ``from_location``/``to_location`` will be resolved here to
    the crane's axis positions with the configured warehouse model; core only ever sees
    positions.
    """
    return body.current_position, body.target_position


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
    current, target = _axis_positions(body)
    result = plan_trapezoid(
        current_position=current,
        target_position=target,
        duration=body.duration,
        n=body.n,
        max_velocity=body.max_velocity,
        max_acceleration=body.max_acceleration,
        synchronization=body.synchronization,
        samples=body.samples,
        sample_period=body.sample_period,
        at_times=body.at_times,
        compare_n=body.compare_n,
    )
    return record_and_respond(request, response, recorder, "plan", body, _response(result))
