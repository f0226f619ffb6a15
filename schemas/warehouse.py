"""Wire contract of the warehouse twin (SPEC §8): ``GET /warehouse`` and the JSON file of
``ASRS_WAREHOUSE_FILE``. Units: see ``core.conventions``.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from schemas.common import (
    Acceleration,
    Count,
    Length,
    NonNegativeDuration,
    RequestModel,
    ResponseModel,
    Speed,
)

MAX_BAYS = 1000
MAX_LEVELS = 200

HalfExtents = tuple[Length, Length, Length]


class Location(RequestModel):
    """A storage location of the configured warehouse (0-based bay and level)."""

    bay: Count = Field(ge=0, le=MAX_BAYS, description="bay index along the aisle, from the I/O end")
    level: Count = Field(ge=0, le=MAX_LEVELS, description="level index, 0 = floor")
    side: Literal["left", "right"] = Field(
        default="left", description="rack side: 'left' = +y, 'right' = -y"
    )


class AxisLimitsConfig(RequestModel):
    max_velocity: Speed = Field(description="[m/s]")
    max_acceleration: Acceleration = Field(description="[m/s²]")


class CraneConfig(RequestModel):
    travel: AxisLimitsConfig = Field(description="x axis, along the aisle")
    lift: AxisLimitsConfig = Field(description="z axis, vertical")
    fork: AxisLimitsConfig = Field(description="y axis, into the rack")
    load_unload_time: NonNegativeDuration = Field(description="[s] one pick or one deposit")
    mast_half_extents: HalfExtents
    carriage_half_extents: HalfExtents
    fork_half_extents: HalfExtents
    camera_half_extents: HalfExtents
    camera_offset: tuple[float, float, float] = Field(description="[m] from the carriage")
    fork_clearance: float = Field(ge=0, le=10, description="[m] fork above the lift position")


class WarehouseConfig(RequestModel):
    """A warehouse model, as ``GET /warehouse`` returns it and ``ASRS_WAREHOUSE_FILE`` holds it."""

    name: str = Field(max_length=200)
    bays: Count = Field(ge=1, le=MAX_BAYS)
    levels: Count = Field(ge=1, le=MAX_LEVELS)
    bay_width: Length = Field(description="[m] along x")
    level_height: Length = Field(description="[m] along z")
    rack_depth: Length = Field(description="[m] along y")
    aisle_width: Length = Field(description="[m] between the two racks")
    upright_width: Length
    beam_height: Length
    crane: CraneConfig


class Box(ResponseModel):
    kind: Literal["box"] = "box"
    half_extents: tuple[float, float, float]


class StructureBody(ResponseModel):
    """A part of the structure as a /distance body (a box, axis-aligned)."""

    name: str
    shape: Box
    position: tuple[float, float, float]
    quat_xyzw: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)


class RackFace(ResponseModel):
    length: float = Field(description="[m] L = bays · bay_width")
    height: float = Field(description="[m] H = levels · level_height")


class WarehouseResponse(ResponseModel):
    config: WarehouseConfig
    rack: RackFace
    io_point: tuple[float, float] = Field(description="[m] (x, z) of the I/O point")
    structure: list[StructureBody]
