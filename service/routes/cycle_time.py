"""``POST /cycle-time``: stacker-crane cycle times (SPEC §5, seed §3)."""

from __future__ import annotations

import math

from fastapi import APIRouter, Request, Response

from core.asrs import AxisTravel, DualJob, SingleJob, cycle_times
from schemas.cycle_time import (
    CycleTimeRequest,
    CycleTimeResponse,
    Fem9851,
    JobOut,
    SingleJobIn,
    Throughput,
)
from service.deps import RecorderDep, record_and_respond

router = APIRouter(tags=["cycle-time"])


@router.post("/cycle-time", response_model=CycleTimeResponse)
def cycle_time(
    body: CycleTimeRequest, request: Request, response: Response, recorder: RecorderDep
) -> CycleTimeResponse:
    """Expected single/dual command cycles (Bozer-White), FEM 9.851 cycles, and job times."""
    acc = body.max_acceleration
    result = cycle_times(
        length=body.rack.length,
        height=body.rack.height,
        horizontal=AxisTravel(body.max_velocity.horizontal, acc.horizontal if acc else math.inf),
        vertical=AxisTravel(body.max_velocity.vertical, acc.vertical if acc else math.inf),
        load_unload_time=body.load_unload_time,
        jobs=[
            SingleJob(j.location) if isinstance(j, SingleJobIn) else DualJob(j.store, j.retrieve)
            for j in body.jobs
        ],
    )
    out = CycleTimeResponse(
        t_horizontal=result.t_horizontal,
        t_vertical=result.t_vertical,
        T=result.T,
        Q=result.Q,
        expected_one_way=result.expected_one_way,
        single_command=result.single_command,
        dual_command=result.dual_command,
        travel_between=result.travel_between,
        throughput_per_hour=Throughput(
            single=result.throughput_single, dual=result.throughput_dual
        ),
        fem_9851=Fem9851(
            single=result.fem_single,
            dual=result.fem_dual,
            p1=result.fem_points[0],
            p2=result.fem_points[1],
        ),
        model=result.model,
        jobs=[
            JobOut(index=i, kind=j.kind, travel_time=j.travel_time, cycle_time=j.cycle_time)
            for i, j in enumerate(result.jobs)
        ],
        jobs_total_time=result.jobs_total_time,
    )
    return record_and_respond(request, response, recorder, "cycle-time", body, out)
