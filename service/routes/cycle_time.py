"""``POST /cycle-time``: stacker-crane cycle times (SPEC §5, seed §3).

``compute`` and ``inline`` are this endpoint's entries in the registry (``service.endpoints``),
which serves the route.
"""

from __future__ import annotations

import math

from core.asrs import AxisTravel, DualJob, SingleJob, cycle_times
from core.asrs.warehouse import Warehouse
from core.errors import InvalidInput
from schemas.cycle_time import (
    AxisSpeedsOut,
    CycleTimeRequest,
    CycleTimeResponse,
    Fem9851,
    JobOut,
    SingleJobIn,
    Throughput,
)
from schemas.warehouse import Location, RackFace

#: Requests with up to this many jobs are computed on the event loop.
INLINE_JOBS = 200


def _point(p, warehouse: Warehouse | None, loc: tuple) -> tuple[float, float]:
    """A job point on the rack face (x, z) [m]: given, or a warehouse location's."""
    if not isinstance(p, Location):
        return p
    if warehouse is None:
        raise InvalidInput(
            "a location given as {bay, level, side} needs warehouse: true; "
            "otherwise give [x, z] in metres",
            loc=loc,
        )
    x, z, _ = warehouse.location(p.bay, p.level, p.side, loc=loc)
    return (x, z)


def _jobs(body: CycleTimeRequest, warehouse: Warehouse | None) -> list[SingleJob | DualJob]:
    jobs: list[SingleJob | DualJob] = []
    for i, j in enumerate(body.jobs):
        if isinstance(j, SingleJobIn):
            jobs.append(SingleJob(_point(j.location, warehouse, ("jobs", i, "location"))))
        else:
            jobs.append(
                DualJob(
                    _point(j.store, warehouse, ("jobs", i, "store")),
                    _point(j.retrieve, warehouse, ("jobs", i, "retrieve")),
                )
            )
    return jobs


def inline(body: CycleTimeRequest) -> bool:
    """Well under a millisecond without many jobs: less than the hop to the thread pool."""
    return len(body.jobs) <= INLINE_JOBS


def compute(body: CycleTimeRequest, warehouse: Warehouse) -> CycleTimeResponse:
    """Expected single/dual command cycles (Bozer-White), FEM 9.851 cycles, and job times."""
    if body.warehouse:
        w: Warehouse | None = warehouse
        length, height = w.length, w.height
        horizontal, vertical = w.crane.travel.travel(), w.crane.lift.travel()
        tlu = w.crane.load_unload_time if body.load_unload_time is None else body.load_unload_time
    else:
        w, acc = None, body.max_acceleration
        length, height = body.rack.length, body.rack.height
        horizontal = AxisTravel(body.max_velocity.horizontal, acc.horizontal if acc else math.inf)
        vertical = AxisTravel(body.max_velocity.vertical, acc.vertical if acc else math.inf)
        tlu = body.load_unload_time or 0.0
    result = cycle_times(
        length=length,
        height=height,
        horizontal=horizontal,
        vertical=vertical,
        load_unload_time=tlu,
        jobs=_jobs(body, w),
    )
    out = CycleTimeResponse(
        rack=RackFace(length=length, height=height),
        load_unload_time=tlu,
        max_velocity=AxisSpeedsOut(
            horizontal=horizontal.max_velocity, vertical=vertical.max_velocity
        ),
        max_acceleration=None
        if result.model == "constant-velocity"
        else AxisSpeedsOut(
            horizontal=horizontal.max_acceleration, vertical=vertical.max_acceleration
        ),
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
            JobOut(
                index=i,
                kind=j.kind,
                travel_time=j.travel_time,
                cycle_time=j.cycle_time,
                path=list(j.path),
            )
            for i, j in enumerate(result.jobs)
        ],
        jobs_total_time=result.jobs_total_time,
    )
    return out
