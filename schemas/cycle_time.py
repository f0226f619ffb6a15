"""Wire contract of ``POST /cycle-time`` (SPEC §5). Units: see ``core.conventions``."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import ConfigDict, Field, model_validator

from schemas.common import (
    Acceleration,
    Coordinate,
    Flag,
    Length,
    NonNegativeDuration,
    RecordedResponse,
    RequestModel,
    ResponseModel,
    Speed,
)
from schemas.warehouse import Location, RackFace

MAX_JOBS = 10_000
#: Most percentiles and storage classes in one request.
MAX_PERCENTILES, MAX_CLASSES = 99, 64
#: Largest arrival rate accepted [requests per hour].
MAX_ARRIVAL_RATE = 1.0e6

#: A percentile level in (0, 100).
Percent = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, lt=100)]
#: A share in [0, 1].
Share = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0, le=1)]

#: [m] a point (x, z) on the rack face: x along the aisle from the I/O point, z up.
RackPoint = Annotated[
    tuple[Coordinate, Coordinate],
    Field(description="[m] (x, z) on the rack face, I/O point at (0, 0)", examples=[[40.0, 12.0]]),
]


class Rack(RequestModel):
    length: Length = Field(description="[m] rack face length L along the aisle (x)")
    height: Length = Field(description="[m] rack face height H (z)")


class AxisSpeeds(RequestModel):
    horizontal: Speed = Field(description="[m/s] travel speed v_x along the aisle")
    vertical: Speed = Field(description="[m/s] lift speed v_z")


class AxisAccelerations(RequestModel):
    horizontal: Acceleration = Field(description="[m/s²] travel acceleration a_x")
    vertical: Acceleration = Field(description="[m/s²] lift acceleration a_z")


#: a point on the rack face, or (with ``warehouse: true``) a location of the configured warehouse
JobPoint = RackPoint | Location


class SingleJobIn(RequestModel):
    kind: Literal["single"]
    location: JobPoint


class DualJobIn(RequestModel):
    kind: Literal["dual"]
    store: JobPoint
    retrieve: JobPoint


JobIn = Annotated[SingleJobIn | DualJobIn, Field(discriminator="kind")]


class StorageClassIn(RequestModel):
    name: str = Field(min_length=1, max_length=64, description="e.g. 'A'")
    space_share: Share = Field(description="[-] share of the locations, > 0; all sum to 1")
    request_share: Share = Field(description="[-] share of the requests; all sum to 1")


_EXAMPLE = {
    "rack": {"length": 100.0, "height": 30.0},
    "max_velocity": {"horizontal": 3.0, "vertical": 1.0},
    "max_acceleration": {"horizontal": 0.5, "vertical": 0.5},
    "load_unload_time": 10.0,
    "jobs": [
        {"kind": "single", "location": [40.0, 12.0]},
        {"kind": "dual", "store": [20.0, 20.0], "retrieve": [66.0, 6.0]},
    ],
}


_WAREHOUSE_EXAMPLE = {
    "warehouse": True,
    "jobs": [
        {"kind": "single", "location": {"bay": 12, "level": 5, "side": "left"}},
        {
            "kind": "dual",
            "store": {"bay": 3, "level": 1, "side": "right"},
            "retrieve": {"bay": 17, "level": 6, "side": "left"},
        },
    ],
}


class CycleTimeRequest(RequestModel):
    """A rack face and the crane's limits (or ``warehouse: true``), and optionally jobs to time."""

    model_config = ConfigDict(json_schema_extra={"examples": [_EXAMPLE, _WAREHOUSE_EXAMPLE]})

    rack: Rack | None = Field(default=None, description="Required unless warehouse is true.")
    max_velocity: AxisSpeeds | None = Field(
        default=None, description="Required unless warehouse is true."
    )
    max_acceleration: AxisAccelerations | None = Field(
        default=None,
        description="With accelerations the exact acceleration-aware model is used; "
        "without, the paper's constant-velocity model (Bozer-White closed forms).",
    )
    load_unload_time: NonNegativeDuration | None = Field(
        default=None,
        description="[s] T_LU, the time of one pick or one deposit; default 0, or the "
        "configured crane's with warehouse: true.",
    )
    warehouse: Flag = Field(
        default=False,
        description="Use the configured warehouse's rack face and crane limits (GET /warehouse);"
        " jobs may then name locations as {bay, level, side}.",
    )
    jobs: list[JobIn] = Field(
        default_factory=list,
        max_length=MAX_JOBS,
        description=f"Concrete cycles to time, in order (at most {MAX_JOBS}).",
    )
    percentiles: list[Percent] = Field(
        default_factory=list,
        max_length=MAX_PERCENTILES,
        description="[%] levels of the single- and dual-command cycle-time percentiles, "
        "e.g. [50, 90, 95, 99]; answered in this order.",
    )
    storage: Literal["random", "class", "turnover"] = Field(
        default="random",
        description="Storage policy: random; class-based (give classes: zones in travel time "
        "from the I/O point, the highest request density nearest); turnover-based (give "
        "turnover_skew: the ABC curve G(x) = x^s).",
    )
    classes: list[StorageClassIn] | None = Field(
        default=None,
        max_length=MAX_CLASSES,
        description="With storage 'class': each class's share of the space and of the requests.",
    )
    turnover_skew: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1)] | None = (
        Field(
            default=None,
            description="With storage 'turnover': s in G(x) = x^s (20 % of the space taking "
            "80 % of the requests is s = 0.139; s = 1 is random).",
        )
    )
    dwell_point: Literal["io", "midpoint", "last"] = Field(
        default="io",
        description="Where the idle crane waits: the I/O point, the middle of the face, or "
        "where its last job ended.",
    )
    arrival_rate: (
        Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=MAX_ARRIVAL_RATE)] | None
    ) = Field(
        default=None,
        description="[1/h] requests per hour: gives the queue (waiting and response times).",
    )
    storage_share: Share = Field(
        default=0.5,
        description="[-] share of the requests that are storages (the rest retrievals).",
    )
    interleave: Flag = Field(
        default=False,
        description="In the queue, serve a waiting storage and a waiting retrieval together "
        "in one dual command (otherwise every request is a single command).",
    )

    @model_validator(mode="after")
    def _rack_or_warehouse(self) -> CycleTimeRequest:
        given = [f for f in ("rack", "max_velocity", "max_acceleration") if getattr(self, f)]
        if self.warehouse and given:
            raise ValueError(
                f"warehouse: true takes the rack and the crane limits from the configured "
                f"warehouse; do not also give {', '.join(given)}"
            )
        if not self.warehouse:
            missing = [f for f in ("rack", "max_velocity") if getattr(self, f) is None]
            if missing:
                raise ValueError(
                    f"give rack and max_velocity (missing: {', '.join(missing)}), "
                    f"or warehouse: true"
                )
        return self


class AxisSpeedsOut(ResponseModel):
    horizontal: float
    vertical: float


class Throughput(ResponseModel):
    single: float = Field(description="[1/h] single-command cycles per hour")
    dual: float = Field(description="[1/h] dual-command cycles per hour (2 operations each)")


class Fem9851(ResponseModel):
    single: float = Field(description="[s] FEM 9.851 single cycle, mean of I/O→P1→I/O, I/O→P2→I/O")
    dual: float = Field(description="[s] FEM 9.851 dual cycle I/O→P1→P2→I/O")
    p1: tuple[float, float] = Field(description="[m] P1 = (L/5, 2H/3)")
    p2: tuple[float, float] = Field(description="[m] P2 = (2L/3, H/5)")


class JobOut(ResponseModel):
    index: int = Field(description="position of the job in the request")
    kind: Literal["single", "dual"]
    travel_time: float = Field(description="[s] the legs only")
    cycle_time: float = Field(description="[s] legs plus 2 (single) or 4 (dual) handling times")
    path: list[tuple[float, float]] = Field(
        description="[m] the (x, z) waypoints of the cycle, from the I/O point back to it"
    )


class Percentiles(ResponseModel):
    single: list[float] = Field(description="[s] single-command cycle, handling included")
    dual: list[float] = Field(description="[s] dual-command cycle, handling included")


class Zone(ResponseModel):
    inner_time: float = Field(description="[s] one-way travel time where the zone begins")
    outer_time: float = Field(description="[s] one-way travel time where it ends")
    inner_corner: tuple[float, float] = Field(
        description="[m] (x, z) far corner of the rectangle inside the zone (the nearer zones)"
    )
    outer_corner: tuple[float, float] = Field(
        description="[m] (x, z) far corner of the rectangle the zone closes"
    )
    outline: list[tuple[float, float]] = Field(
        description="[m] the zone as a polygon (x, z) on the rack face, counter-clockwise"
    )


class ClassOut(ResponseModel):
    name: str
    space_share: float
    request_share: float
    single_command: float = Field(description="[s] expected single cycle to a location of it")
    dual_command: float = Field(description="[s] expected dual cycle storing and retrieving in it")
    throughput_per_hour: Throughput
    zone: Zone


class Dwell(ResponseModel):
    dwell_point: Literal["io", "midpoint", "last"]
    location: tuple[float, float] | None = Field(
        description="[m] where the idle crane waits; null for 'last' (where the last job ended)"
    )
    retrieval_response: float = Field(
        description="[s] expected response time of a retrieval arriving at an idle crane"
    )


class QueuePoint(ResponseModel):
    rate: float = Field(description="[1/h] arrival rate")
    mean_response: float = Field(description="[s] mean response time at that rate")


class Queue(ResponseModel):
    arrival_rate: float = Field(description="[1/h] the rate asked")
    storage_share: float
    interleave: bool
    utilisation: float = Field(
        description="[-] busy share of the crane; when saturated, the offered load (>= 1)"
    )
    mean_wait: float | None = Field(description="[s] mean wait before the cycle; null saturated")
    mean_response: float | None = Field(
        description="[s] mean wait plus the request's whole cycle; null when saturated"
    )
    max_rate: float = Field(description="[1/h] the largest sustainable arrival rate")
    saturated: bool = Field(description="arrival_rate >= max_rate: the queue grows without end")
    doubling_rate: float | None = Field(
        description="[1/h] the rate at which the mean response is twice its no-load value "
        "(single commands; null with interleave)"
    )
    response_curve: list[QueuePoint] = Field(
        description="mean response against rate, at 0.95·i/20 of max_rate, i = 1..20"
    )


class CycleTimeResponse(RecordedResponse):
    """All times in seconds. ``t_horizontal``..``Q`` are the constant-velocity eqs 8 and 12."""

    rack: RackFace = Field(description="[m] the rack face used (the configured one with warehouse)")
    load_unload_time: float = Field(description="[s] the T_LU used")
    max_velocity: AxisSpeedsOut = Field(description="[m/s] the speeds used")
    max_acceleration: AxisSpeedsOut | None = Field(
        description="[m/s²] the accelerations used; null for the constant-velocity model"
    )
    t_horizontal: float = Field(description="[s] t_X = L / v_x (eq 8)")
    t_vertical: float = Field(description="[s] t_Z = H / v_z (eq 8)")
    T: float = Field(description="[s] max(t_X, t_Z) (eq 12)")
    Q: float = Field(description="[-] shape factor min(t_X/t_Z, t_Z/t_X) (eq 12)")
    expected_one_way: float = Field(description="[s] E, I/O → location (storage policy)")
    single_command: float = Field(description="[s] 2E + 2 T_LU")
    dual_command: float = Field(description="[s] 2E + E(TB) + 4 T_LU")
    travel_between: float = Field(description="[s] E(TB) between two locations")
    throughput_per_hour: Throughput
    fem_9851: Fem9851
    model: Literal["constant-velocity", "acceleration-aware"]
    jobs: list[JobOut]
    jobs_total_time: float = Field(description="[s] sum of the jobs' cycle times")
    # Defaults: responses recorded before these fields existed still parse (service.endpoints
    # reads stored responses back with this model); the route always sets them.
    storage: Literal["random", "class", "turnover"] = Field(
        default="random",
        description="the storage policy of expected_one_way, travel_between, single_command, "
        "dual_command and throughput_per_hour",
    )
    percentiles: Percentiles | None = Field(
        default=None,
        description="in the order of the request's percentiles; null when none were asked",
    )
    classes: list[ClassOut] = Field(
        default_factory=list, description="per class, in request order (storage 'class')"
    )
    dwell: Dwell | None = Field(
        default=None, description="always set (null only in responses recorded before it)"
    )
    queue: Queue | None = Field(default=None, description="with arrival_rate; null otherwise")
