"""The warehouse digital twin: one aisle, a rack on each side, a stacker crane (seed §5 Ex. 2).

Layout (see ``core.conventions``: x along the aisle, y across it, z up; SI units)::

           y
           ^      left rack   (y in [+aisle/2, +aisle/2 + depth])
           |  ─────────────────────────────────────────
           |      aisle: the crane travels along x, its carriage lifts along z,
    I/O ●──┼──────────────────────────────────────────> x      its fork reaches ±y
           |  ─────────────────────────────────────────
                  right rack  (y in [-aisle/2 - depth, -aisle/2])

* The rack face is ``bays × levels`` locations of ``bay_width × level_height``; its length is
  ``L = bays · bay_width`` and its height ``H = levels · level_height``, the I/O point at
  x = 0, z = 0 (the lower corner of the face, as in the cycle-time model).
* Location ``(bay, level, side)`` (0-based) is served with the carriage at
  ``x = (bay + 1/2) · bay_width``, ``z = level · level_height`` and the fork at
  ``y = ±(aisle_width/2 + rack_depth/2)`` (``+`` for the left rack, ``-`` for the right).
* Structure: uprights (one at each bay boundary, at the front and back of each rack) and beams
  (one per level above the floor, front and back, spanning the rack), all boxes.
* The crane's direct kinematics: the mast at the travel position x, the carriage at (x, z), the
  fork at (x, y, z) and the camera fixed to the carriage, looking along +x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from core.asrs.cycle_time import AxisTravel
from core.errors import InvalidInput

Side = Literal["left", "right"]


@dataclass(frozen=True)
class AxisLimits:
    """[m/s], [m/s²] limits of one crane axis."""

    max_velocity: float
    max_acceleration: float

    def travel(self) -> AxisTravel:
        return AxisTravel(self.max_velocity, self.max_acceleration)


@dataclass(frozen=True)
class Crane:
    """A stacker crane: travel (x), lift (z) and fork (y) axes, the handling time and its parts.

    Part sizes are half extents [m] (see ``core.conventions``); the carriage's origin is at the
    lift height z, the camera at ``camera_offset`` from it.
    """

    travel: AxisLimits = AxisLimits(3.0, 0.5)
    lift: AxisLimits = AxisLimits(1.0, 0.5)
    fork: AxisLimits = AxisLimits(0.6, 0.6)
    load_unload_time: float = 10.0
    mast_half_extents: tuple[float, float, float] = (0.25, 0.2, 6.5)
    carriage_half_extents: tuple[float, float, float] = (0.6, 0.5, 0.15)
    fork_half_extents: tuple[float, float, float] = (0.5, 0.6, 0.04)
    camera_half_extents: tuple[float, float, float] = (0.08, 0.06, 0.06)
    camera_offset: tuple[float, float, float] = (0.7, 0.0, 0.3)
    #: [m] the fork rides this far above the lift position (clear of the beam it serves)
    fork_clearance: float = 0.1


@dataclass(frozen=True)
class StructurePart:
    """One box of the rack structure: a name, its centre [m] and half extents [m]."""

    name: str
    center: tuple[float, float, float]
    half_extents: tuple[float, float, float]


@dataclass(frozen=True)
class Warehouse:
    """One aisle with a rack on each side and its stacker crane (module docstring)."""

    name: str = "demo aisle"
    bays: int = 20
    levels: int = 8
    bay_width: float = 2.8
    level_height: float = 1.5
    rack_depth: float = 1.2
    aisle_width: float = 1.6
    upright_width: float = 0.1
    beam_height: float = 0.12
    crane: Crane = field(default_factory=Crane)

    def __post_init__(self) -> None:
        for name in ("bays", "levels"):
            if getattr(self, name) < 1:
                raise InvalidInput(f"{name} must be >= 1, got {getattr(self, name)}", loc=(name,))
        for name in ("bay_width", "level_height", "rack_depth", "aisle_width"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidInput(f"{name} must be > 0, got {value} m", loc=(name,))
        if not (0 < self.upright_width < self.bay_width / 2):
            raise InvalidInput(
                f"upright_width must be in (0, bay_width/2 = {self.bay_width / 2}) m, "
                f"got {self.upright_width} m",
                loc=("upright_width",),
            )
        if not (0 < self.beam_height < self.level_height / 2):
            raise InvalidInput(
                f"beam_height must be in (0, level_height/2 = {self.level_height / 2}) m, "
                f"got {self.beam_height} m",
                loc=("beam_height",),
            )

    @property
    def length(self) -> float:
        """[m] rack face length L along the aisle."""
        return self.bays * self.bay_width

    @property
    def height(self) -> float:
        """[m] rack face height H."""
        return self.levels * self.level_height

    def fork_reach(self, side: Side) -> float:
        """[m] fork position y that reaches the centre of a location on ``side``."""
        reach = self.aisle_width / 2.0 + self.rack_depth / 2.0
        return reach if side == "left" else -reach

    def location(
        self, bay: int, level: int, side: Side = "left", *, loc: tuple = ()
    ) -> tuple[float, float, float]:
        """Crane axis positions ``(x, z, y)`` [m] that serve location ``(bay, level, side)``.

        Raises
        ------
        InvalidInput
            ``bay`` or ``level`` out of range; ``loc`` is prefixed to the field name.
        """
        if not (0 <= bay < self.bays):
            raise InvalidInput(
                f"bay = {bay} is outside [0, {self.bays - 1}] (the warehouse has {self.bays} bays)",
                loc=(*loc, "bay"),
            )
        if not (0 <= level < self.levels):
            raise InvalidInput(
                f"level = {level} is outside [0, {self.levels - 1}] (the warehouse has "
                f"{self.levels} levels)",
                loc=(*loc, "level"),
            )
        if side not in ("left", "right"):
            raise InvalidInput(f"side must be 'left' or 'right', got {side!r}", loc=(*loc, "side"))
        return ((bay + 0.5) * self.bay_width, level * self.level_height, self.fork_reach(side))

    def structure(self) -> list[StructurePart]:
        """The rack structure as boxes: uprights and beams of both racks."""
        parts: list[StructurePart] = []
        uw, bh, depth = self.upright_width, self.beam_height, self.rack_depth
        top = self.height
        for side, sign in (("left", 1.0), ("right", -1.0)):
            front = sign * (self.aisle_width / 2.0 + uw / 2.0)
            back = sign * (self.aisle_width / 2.0 + depth - uw / 2.0)
            for face, y in (("front", front), ("back", back)):
                for i in range(self.bays + 1):
                    x = min(max(i * self.bay_width, uw / 2.0), self.length - uw / 2.0)
                    parts.append(
                        StructurePart(
                            f"{side}/upright_{i}_{face}",
                            (x, y, top / 2.0),
                            (uw / 2.0, uw / 2.0, top / 2.0),
                        )
                    )
                for k in range(1, self.levels + 1):
                    z = k * self.level_height - bh / 2.0
                    parts.append(
                        StructurePart(
                            f"{side}/beam_{k}_{face}",
                            (self.length / 2.0, y, z),
                            (self.length / 2.0, uw / 2.0, bh / 2.0),
                        )
                    )
        return parts

    def crane_parts(self, x: float, z: float, y: float = 0.0) -> list[StructurePart]:
        """The crane's boxes at axis positions x (travel), z (lift), y (fork): direct kinematics."""
        c = self.crane
        mast_z = c.mast_half_extents[2]
        carriage = (x, 0.0, z + c.carriage_half_extents[2])
        return [
            StructurePart("mast", (x, 0.0, mast_z), c.mast_half_extents),
            StructurePart("carriage", carriage, c.carriage_half_extents),
            StructurePart(
                "fork",
                (x, y, z + c.fork_clearance + c.fork_half_extents[2]),
                c.fork_half_extents,
            ),
            StructurePart(
                "camera",
                tuple(np.add(carriage, c.camera_offset).tolist()),
                c.camera_half_extents,
            ),
        ]


DEMO_WAREHOUSE = Warehouse()
