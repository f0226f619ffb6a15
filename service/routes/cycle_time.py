"""``POST /cycle-time``: stacker-crane cycle times (SPEC §5, seed §3).

``compute`` and ``inline`` are this endpoint's entries in the registry (``service.endpoints``),
which serves the route.
"""

from __future__ import annotations

import math

from core.asrs import (
    AxisTravel,
    CycleAnalytics,
    DualJob,
    Face,
    SingleJob,
    cycle_analytics,
    cycle_times,
)
from core.asrs.warehouse import Warehouse
from core.errors import InvalidInput
from schemas.cycle_time import (
    AxisSpeedsOut,
    ClassOut,
    CycleTimeRequest,
    CycleTimeResponse,
    Dwell,
    Fem9851,
    JobOut,
    Percentiles,
    Queue,
    QueuePoint,
    SingleJobIn,
    Throughput,
    Zone,
)
from schemas.warehouse import Location, RackFace
from service.mappers import storage_policy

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


def _analytics(body: CycleTimeRequest, face: Face, tlu: float) -> CycleAnalytics:
    """Storage policy, percentiles, dwell point and queue of the request (SPEC §16)."""
    if body.interleave and body.arrival_rate is None:
        raise InvalidInput(
            "interleave: true is a queue option and needs arrival_rate", loc=("interleave",)
        )
    return cycle_analytics(
        face,
        load_unload_time=tlu,
        storage=storage_policy(body),
        percentiles=body.percentiles,
        dwell_point=body.dwell_point,
        arrival_rate=body.arrival_rate,
        storage_share=body.storage_share,
        interleave=body.interleave,
    )


def _asks_analytics(body: CycleTimeRequest) -> bool:
    """Whether the request asks for anything of SPEC §16 beyond the random-storage means."""
    return bool(
        body.percentiles
        or body.storage != "random"
        or body.classes is not None
        or body.turnover_skew is not None
        or body.dwell_point != "io"
        or body.arrival_rate is not None
        or body.interleave
    )


def _none_if_nan(value: float) -> float | None:
    return None if math.isnan(value) else value


def _analytics_fields(a: CycleAnalytics, percentiles: bool) -> dict:
    """The response fields of SPEC §16 from ``a``."""
    q = a.queue
    return {
        "storage": a.storage,
        "percentiles": Percentiles(single=list(a.single_percentiles), dual=list(a.dual_percentiles))
        if percentiles
        else None,
        "classes": [
            ClassOut(
                name=c.name,
                space_share=c.zone.space_share,
                request_share=c.zone.request_share,
                single_command=c.single_command,
                dual_command=c.dual_command,
                throughput_per_hour=Throughput(single=c.throughput_single, dual=c.throughput_dual),
                zone=Zone(
                    inner_time=c.zone.inner_time,
                    outer_time=c.zone.outer_time,
                    inner_corner=c.zone.inner_corner,
                    outer_corner=c.zone.outer_corner,
                    outline=list(c.zone.outline),
                ),
            )
            for c in a.classes
        ],
        "dwell": Dwell(
            dwell_point=a.dwell.dwell_point,
            location=a.dwell.location,
            retrieval_response=a.dwell.retrieval_response,
        ),
        "queue": None
        if q is None
        else Queue(
            arrival_rate=q.arrival_rate,
            storage_share=q.storage_share,
            interleave=q.interleave,
            utilisation=q.utilisation,
            mean_wait=_none_if_nan(q.mean_wait),
            mean_response=_none_if_nan(q.mean_response),
            max_rate=q.max_rate,
            saturated=q.saturated,
            doubling_rate=_none_if_nan(q.doubling_rate),
            response_curve=[
                QueuePoint(rate=p.rate, mean_response=p.mean_response) for p in q.response_curve
            ],
        ),
    }


def inline(body: CycleTimeRequest) -> bool:
    """Cheap enough for the event loop: few jobs, no percentile, no turnover mixture, no
    interleaving chain (those take tens of milliseconds and more; well under a millisecond
    otherwise: less than the hop to the thread pool)."""
    heavy = body.percentiles or body.storage == "turnover" or body.interleave
    return len(body.jobs) <= INLINE_JOBS and not heavy


def compute(body: CycleTimeRequest, warehouse: Warehouse) -> CycleTimeResponse:
    """Expected single/dual command cycles (Bozer-White), FEM 9.851 cycles, and job times;
    percentiles, class-based and turnover storage, the dwell point and the queue at an
    arrival rate (SPEC §16)."""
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
    if _asks_analytics(body):
        analytics = _analytics(body, Face(length, height, horizontal, vertical), tlu)
        result = analytics.applied_to(result)
        fields = _analytics_fields(analytics, bool(body.percentiles))
    else:
        # random storage, the crane idle at the I/O point: a retrieval's response is a single
        # cycle, and nothing else of SPEC §16 was asked (its quadratures would cost 10x the
        # rest of the request)
        fields = {"storage": "random", "percentiles": None, "classes": [], "queue": None,
                  "dwell": Dwell(dwell_point="io", location=(0.0, 0.0),
                                 retrieval_response=result.single_command)}  # fmt: skip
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
        **fields,
    )
    return out
