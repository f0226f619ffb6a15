"""Wire contract of ``POST /plan`` (SPEC §4 and §14, seed §4). Units: see ``core.conventions``.

The schema checks each field alone (types, finiteness, bounds, list lengths); the rules that tie
fields together (which fields make a mode, equal axis counts, at most one sampling option, the
sample budget) are checked by ``core.motion.planner`` and come back as the same 422 shape with
``type`` ``invalid_input`` or ``infeasible``.

Warehouse hook (SPEC §8, a later issue): ``from_location``/``to_location`` (``{bay, level,
side}``) will be accepted instead of ``current_position``/``target_position``, and ``clearance``
(bool) will ask for the rack check along the trajectory. They are deliberately absent here, so a
request that sends them today gets a clear 422 (extra fields are refused); adding them means
making the two position fields optional with a model validator requiring one addressing or the
other, and resolving locations to positions in ``service/routes/plan.py``.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import ConfigDict, Field, model_validator

from core import conventions as cv
from schemas.common import (
    Acceleration,
    Coordinate,
    Duration,
    Flag,
    NonNegativeDuration,
    RecordedResponse,
    RequestModel,
    ResponseModel,
    Speed,
)
from schemas.sweep import SweepOut, SweepRequest
from schemas.warehouse import Location

#: Most entries of ``compare_n`` (the paper's family is 2..10).
MAX_COMPARE_N = 100
#: Most intermediate waypoints (``core.motion.inputs.MAX_WAYPOINTS``).
MAX_WAYPOINTS = 1000

#: [-] number of periods of the n-period profile, 2 <= n <= 1e6 (any real number)
Periods = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=2.0, le=cv.MAX_PERIODS)]

AxisList = Annotated[list[Coordinate], Field(min_length=1, max_length=cv.MAX_AXES)]
#: [m/s] a signed velocity, |v| <= 1e3
SignedSpeed = Annotated[
    float, Field(strict=True, allow_inf_nan=False, ge=-cv.MAX_SPEED, le=cv.MAX_SPEED)
]
AxisSpeeds = Annotated[list[SignedSpeed], Field(min_length=1, max_length=cv.MAX_AXES)]
#: [m/s²] a signed acceleration, |a| <= 1e4
SignedAcceleration = Annotated[
    float,
    Field(strict=True, allow_inf_nan=False, ge=-cv.MAX_ACCELERATION, le=cv.MAX_ACCELERATION),
]
AxisAccelerations = Annotated[list[SignedAcceleration], Field(min_length=1, max_length=cv.MAX_AXES)]
#: [m/s³] a strictly positive jerk, <= 1e6
Jerk = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=cv.MAX_JERK)]


class PositionLimits(RequestModel):
    """Per-axis position bounds of a state-to-state move."""

    min: AxisList = Field(description="[m] least position per axis")
    max: AxisList = Field(description="[m] greatest position per axis")


_PAPER = {
    "current_position": [0.0, 0.0],
    "target_position": [10.0, 4.0],
    "duration": 8.0,
    "n": 3.0,
    "samples": 11,
}
_MIN_TIME = {
    "current_position": [0.0, 0.0, 0.0],
    "target_position": [40.0, 12.0, 1.2],
    "max_velocity": [3.0, 1.0, 0.5],
    "max_acceleration": [0.5, 0.5, 0.5],
    "synchronization": "time",
    "sample_period": 0.5,
}
_FAMILY = {
    "current_position": [0.0],
    "target_position": [1.0],
    "duration": 1.0,
    "n": 2.0,
    "compare_n": [2, 3, 4, 5, 6, 7, 8, 9, 10],
}


_CRANE = {
    "from_location": {"bay": 2, "level": 1, "side": "left"},
    "to_location": {"bay": 15, "level": 6, "side": "right"},
    "synchronization": "time",
    "clearance": True,
}


class PlanRequest(RequestModel):
    """A move of 1 to 16 axes: rest to rest with the n-period trapezoid, or state to state.

    Modes: ``duration`` + ``n`` (the paper's; limits, if given, are checked), or
    ``max_velocity`` + ``max_acceleration`` (minimum time; optionally with ``n``, or with
    ``duration`` to stretch the move to exactly that long). Any of ``current_velocity``,
    ``target_velocity``, ``current_acceleration``, ``target_acceleration``, ``max_jerk``,
    ``waypoints`` or ``position_limits`` plans a time-optimal state-to-state move instead
    (SPEC §14, ``core.motion.state_to_state``; ``duration``, ``n``, ``compare_n`` and
    ``clearance`` are then refused). Sampling: at most one of ``samples``, ``sample_period``,
    ``at_times`` (default 101 samples), at most 1,000,000 sample-axis values. ``sweep`` carries
    a body along the planned move through a scene (SPEC §15, any profile): its certified first
    contact and least clearance.
    """

    model_config = ConfigDict(json_schema_extra={"examples": [_PAPER, _MIN_TIME, _FAMILY, _CRANE]})

    current_position: AxisList | None = Field(
        default=None,
        description="[m] (or [rad]) start position per axis, 1 to 16 axes; for a stacker crane "
        "[x travel, z lift, y fork]. Instead: from_location",
    )
    target_position: AxisList | None = Field(
        default=None,
        description="[m] (or [rad]) goal position per axis, as many as current_position. "
        "Instead: to_location",
    )
    from_location: Location | None = Field(
        default=None,
        description="start in front of this location of the configured warehouse (GET "
        "/warehouse), fork retracted: the crane's axes [travel x, lift z, fork y] are planned",
    )
    to_location: Location | None = Field(
        default=None, description="goal location, with from_location"
    )
    clearance: Flag = Field(
        default=False,
        description="check the crane (mast, carriage, fork, camera) against the rack structure "
        "along the move; needs from/to_location or three axes [x, z, y] of the crane",
    )
    sweep: SweepRequest | None = Field(
        default=None,
        description="carry a convex body along the planned move (up to three axes place it on "
        "world x, y, z) through up to 10,000 obstacles: the first contact and the least "
        "clearance, certified over the whole move (not sampled), with any profile",
    )
    duration: Duration | None = Field(
        default=None,
        description="[s] with n: the paper's mode (every axis takes this long); with "
        "max_velocity + max_acceleration: stretch the move to exactly this long, n chosen "
        "within the limits (the smallest feasible n)",
    )
    n: Periods | None = Field(
        default=None,
        description="[-] number of periods, real, 2 <= n <= 1e6: acceleration for duration/n, "
        "cruise for (n-2)/n of it, deceleration for duration/n. n = 2 is the triangle, n = 3 "
        "the 1/3-blend trapezoid. With limits and no duration: minimum time for this n",
    )
    max_velocity: (
        Speed | Annotated[list[Speed], Field(min_length=1, max_length=cv.MAX_AXES)] | None
    ) = Field(
        default=None,
        description="[m/s] velocity limit, one number for all axes or one per axis",
    )
    max_acceleration: (
        Acceleration
        | Annotated[list[Acceleration], Field(min_length=1, max_length=cv.MAX_AXES)]
        | None
    ) = Field(
        default=None,
        description="[m/s²] acceleration limit, one number for all axes or one per axis",
    )
    synchronization: Literal["phase", "time", "none"] = Field(
        default="phase",
        description="'phase': one n and duration for all axes, a straight line in axis space "
        "(the paper's Fig 13); 'time': all axes arrive together at the smallest common "
        "duration, each with its own n; 'none': each axis its own minimum time. A given n "
        "fixes n for every axis ('time' then equals 'phase')",
    )
    samples: Annotated[int, Field(strict=True, ge=2, le=cv.MAX_SAMPLE_VALUES)] | None = Field(
        default=None,
        description="number of evenly spaced samples from 0 to duration, endpoints included "
        "(default 101 when no sampling option is given)",
    )
    sample_period: Duration | None = Field(
        default=None,
        description="[s] sample every sample_period from 0; the arrival time is added when "
        "it is not on the grid",
    )
    at_times: (
        Annotated[list[NonNegativeDuration], Field(min_length=1, max_length=cv.MAX_SAMPLE_VALUES)]
        | None
    ) = Field(
        default=None,
        description="[s] explicit sample times >= 0, kept in the order given; past an axis's "
        "arrival it holds its target",
    )
    current_velocity: AxisSpeeds | None = Field(
        default=None,
        description="[m/s] start velocity per axis (default 0). Any of current_velocity, "
        "target_velocity or position_limits plans a time-optimal state-to-state move "
        "(profile 'state-to-state') instead of the n-period family; a start speed beyond "
        "max_velocity brakes first",
    )
    target_velocity: AxisSpeeds | None = Field(
        default=None,
        description="[m/s] velocity per axis at the arrival (default 0), within max_velocity",
    )
    current_acceleration: AxisAccelerations | None = Field(
        default=None,
        description="[m/s²] start acceleration per axis (default 0), with max_jerk only; "
        "beyond max_acceleration the axis brakes first",
    )
    target_acceleration: AxisAccelerations | None = Field(
        default=None,
        description="[m/s²] acceleration per axis at the arrival (default 0), with max_jerk "
        "only, within max_acceleration",
    )
    max_jerk: Jerk | Annotated[list[Jerk], Field(min_length=1, max_length=cv.MAX_AXES)] | None = (
        Field(
            default=None,
            description="[m/s³] jerk limit, one number for all axes or one per axis: a "
            "time-optimal jerk-limited S-curve (profile 'jerk-limited'), durations as ruckig's",
        )
    )
    waypoints: Annotated[list[AxisList], Field(min_length=1, max_length=MAX_WAYPOINTS)] | None = (
        Field(
            default=None,
            description="[m] up to 1,000 intermediate positions (one list per waypoint, one value "
            "per axis) passed in order without stopping; the planner chooses each waypoint's "
            "velocity (response 'waypoints'), the move is never slower than stopping at each",
        )
    )
    position_limits: PositionLimits | None = Field(
        default=None,
        description="[m] per axis min/max: every instant of the move stays inside, or a 422 "
        "names the axis that cannot",
    )
    compare_n: Annotated[list[Periods], Field(min_length=1, max_length=MAX_COMPARE_N)] | None = (
        Field(
            default=None,
            description="[-] n values to compare (e.g. 2..10, the paper's Figs 10-12): with "
            "duration, the same duration for each n; in minimum-time modes, the minimum time "
            "for each n",
        )
    )

    @model_validator(mode="after")
    def _positions_or_locations(self) -> PlanRequest:
        raw = (self.current_position is not None, self.target_position is not None)
        loc = (self.from_location is not None, self.to_location is not None)
        if any(raw) and any(loc):
            raise ValueError(
                "give current_position and target_position, or from_location and to_location, "
                "not both"
            )
        if not all(raw) and not all(loc):
            raise ValueError(
                "give current_position and target_position (raw axis positions), or "
                "from_location and to_location (warehouse locations)"
            )
        if self.clearance and all(raw) and len(self.current_position) != 3:
            raise ValueError(
                f"clearance: true checks a stacker crane: give from_location/to_location, or "
                f"exactly 3 axes [x travel, z lift, y fork] (got {len(self.current_position)})"
            )
        return self


class ClearanceOut(ResponseModel):
    """The crane's least distance to the rack structure along the move (SPEC §8), certified by
    the sweep of each part (SPEC §15): not sampled."""

    min_distance: float = Field(
        description="[m] the least distance found (0 when touching or overlapping); the true "
        "minimum is at most 1e-6 m below it when certified"
    )
    time_of_min: float = Field(description="[s]")
    part: str = Field(description="crane part nearest the structure: mast, carriage, fork, camera")
    structure: str = Field(description="structure part nearest it (as named by GET /warehouse)")
    first_contact_time: float | None = Field(
        description="[s] the first instant a part touches the structure (within 1e-6 m): "
        "no part touches it before; null when the move is clear"
    )
    first_contact_part: str | None
    first_contact_structure: str | None
    checks: int = Field(description="GJK distance queries the certified sweeps used")
    guaranteed_clear: bool = Field(
        description="certified: no part touches the structure at any instant of the move"
    )
    certified: bool = Field(
        default=True,
        description="the answer holds over the whole move (false only when the sweeps' "
        "evaluation budget ran out)",
    )


class PlanSamples(ResponseModel):
    """The sampled trajectory; ``position``/``velocity``/``acceleration`` are axis-major."""

    time: list[float] = Field(description="[s] sample times")
    position: list[list[float]] = Field(description="[m] position[axis][k]")
    velocity: list[list[float]] = Field(description="[m/s] velocity[axis][k]")
    acceleration: list[list[float]] = Field(
        description="[m/s²] acceleration[axis][k]; at a phase boundary the value of the phase "
        "that starts there, -a at the arrival itself, 0 afterwards"
    )
    jerk: list[list[float]] | None = Field(
        default=None,
        description="[m/s³] jerk[axis][k], with max_jerk only (at a phase boundary the value "
        "of the phase that starts there)",
    )


class PlanPhase(ResponseModel):
    """One phase of a state-to-state profile."""

    kind: Literal["brake", "accelerate", "decelerate", "cruise", "jerk"] = Field(
        description="'brake': bring a start speed beyond max_velocity back to it; "
        "'accelerate'/'decelerate': constant acceleration, the speed rises/falls; 'cruise': "
        "constant velocity; 'jerk': the acceleration ramps"
    )
    start: float = Field(description="[s]")
    end: float = Field(description="[s]")
    acceleration: float = Field(description="[m/s²] at the start of the phase")
    jerk: float = Field(description="[m/s³]")
    limit: Literal["velocity", "acceleration", "jerk", "synchronization"] | None = Field(
        description="the limit that binds: the phase is at max_velocity, max_acceleration or "
        "max_jerk, or below them all because the axis was stretched to the common duration "
        "('synchronization'); null for a cruise between phases of a time-optimal profile"
    )


class PlanWaypoint(ResponseModel):
    """One waypoint as the move passes it."""

    time: float = Field(description="[s] when every axis is at the waypoint")
    position: list[float] = Field(description="[m] the waypoint, per axis")
    velocity: list[float] = Field(description="[m/s] the velocity chosen there, per axis")


class PlanAlternative(ResponseModel):
    """One member of the ``compare_n`` family."""

    n: float = Field(description="[-] number of periods")
    duration: float = Field(description="[s] when the last axis arrives")
    axis_durations: list[float] = Field(description="[s] arrival time per axis")
    peak_velocity: list[float] = Field(description="[m/s] signed cruise velocity per axis")
    peak_acceleration: list[float] = Field(
        description="[m/s²] signed acceleration of the first period per axis"
    )
    within_limits: bool = Field(
        description="false when a given max_velocity or max_acceleration is exceeded"
    )


class PlanResponse(RecordedResponse):
    """The planned move: timing per axis, peaks, samples, and the ``compare_n`` family."""

    mode: Literal["duration", "minimum_time", "stretch"] = Field(
        description="'duration': the paper's mode (duration + n); 'minimum_time': the fastest "
        "move within the limits; 'stretch': exactly the requested duration within the limits"
    )
    synchronization: Literal["phase", "time", "none"]
    duration: float = Field(description="[s] when the last axis arrives")
    current_position: list[float] = Field(
        description="[m] start per axis (as given, or the crane's at from_location)"
    )
    target_position: list[float] = Field(
        description="[m] goal per axis (as given, or the crane's at to_location)"
    )
    axis_durations: list[float] = Field(description="[s] arrival time per axis")
    n: list[float | None] = Field(
        description="[-] number of periods per axis; in a state-to-state plan null for an axis "
        "the n-period family cannot express (one that does not start and end at rest)"
    )
    phase_times: list[list[float]] = Field(
        description="[s] per axis [t1, t2] = [tf/n, (n-1)·tf/n]: end of acceleration, start "
        "of deceleration; for an axis whose n is null, the boundaries between its phases"
    )
    peak_velocity: list[float] = Field(description="[m/s] signed cruise velocity per axis")
    peak_acceleration: list[float] = Field(
        description="[m/s²] signed acceleration of the first period per axis (the last "
        "period has the opposite sign)"
    )
    axes: list[str] | None = Field(
        default=None,
        description="axis names when the crane's axes were planned: [travel, lift, fork]",
    )
    clearance: ClearanceOut | None = Field(
        default=None, description="with clearance: true, the crane against the rack"
    )
    sweep: SweepOut | None = Field(
        default=None,
        description="with sweep: the carried body's certified first contact and least clearance",
    )
    samples: PlanSamples
    alternatives: list[PlanAlternative] | None = Field(
        default=None, description="the compare_n family, in the order asked; null if not asked"
    )
    profile: Literal["n-period", "state-to-state", "jerk-limited"] = Field(
        default="n-period",
        description="'n-period': the paper's rest-to-rest family (the default; the fields "
        "below are then absent); 'state-to-state': time-optimal and acceleration-limited from "
        "any state to any state; 'jerk-limited': the same with max_jerk (S-curves)",
    )
    phases: list[list[PlanPhase]] | None = Field(
        default=None, description="state-to-state: per axis, its phases in order"
    )
    overshoot: list[bool] | None = Field(
        default=None,
        description="state-to-state: per axis, true when it leaves the segment between its "
        "current and target position before it arrives (e.g. it must brake past the target)",
    )
    position_extrema: list[tuple[float, float]] | None = Field(
        default=None, description="[m] state-to-state: per axis [least, greatest] position"
    )
    minimum_durations: list[float] | None = Field(
        default=None,
        description="[s] state-to-state: per axis, its own minimum duration (synchronization "
        "'none')",
    )
    blocked_intervals: list[list[tuple[float, float]]] | None = Field(
        default=None,
        description="[s] state-to-state: per axis, the open intervals of durations it cannot "
        "take (with a target velocity an axis may arrive in 2 s or in 5 s but not in 3 s); "
        "synchronization 'time' avoids them",
    )
    waypoints: list[PlanWaypoint] | None = Field(
        default=None, description="with waypoints: each as passed, in order"
    )
    synchronization_fallback: str | None = Field(
        default=None,
        description="state-to-state with synchronization 'phase': why the axes could not "
        "share a straight line, so that 'time' was used; null when 'phase' held",
    )
