"""Clearance of a stacker crane moving along a planned trajectory in its rack (SPEC §8), certified.

Each crane part (mast, carriage, fork, camera: ``Warehouse.crane_parts``) is a box carried by
some of the crane's axes (the mast by travel, the carriage and the camera by travel and lift,
the fork by all three). Which axes, and where the part is at zero, are read from the direct
kinematics itself: the part's centre at zero axis values, and how it moves per unit of each
axis. Each part is then swept along the plan through the rack's uprights and beams
(``core.geometry.sweep``, SPEC §15): no part touches the structure before
``first_contact_time``, certified at every instant (not at sampled ones), and the least
distance is known within the sweep's tolerance. Units and frames: see ``core.conventions``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from core.asrs.warehouse import Warehouse
from core.geometry import Body, Box, Obstacles
from core.geometry.sweep import DEFAULT_SWEEP_TOLERANCE, SweepResult, sweep
from core.motion.path import plan_path
from core.motion.planner import TrajectoryPlan
from core.motion.state_to_state import StateToStatePlan

#: Parts checked against the structure, in the order ``Warehouse.crane_parts`` returns them.
CRANE_PARTS = ("mast", "carriage", "fork", "camera")


@dataclass(frozen=True)
class Clearance:
    """The least distance between the crane and the structure along the move, certified.

    ``min_distance`` [m] (0 when touching or overlapping; at most the sweep's tolerance above
    the true minimum when ``certified``) at ``time_of_min`` [s], between crane part ``part`` and
    structure part ``structure``; ``first_contact_time`` [s] is the first instant at which a
    part touches the structure (within the tolerance; no part touches it before), None if none
    does; ``checks`` counts the GJK queries of the sweeps; ``guaranteed_clear``: certified that
    no part touches the structure at any instant; ``certified``: both answers hold over the
    whole move (False only when a sweep's evaluation budget ran out).
    """

    min_distance: float
    time_of_min: float
    part: str
    structure: str
    first_contact_time: float | None
    first_contact_part: str | None
    first_contact_structure: str | None
    checks: int
    guaranteed_clear: bool
    certified: bool


@dataclass(frozen=True)
class CarriedPart:
    """A crane part as a swept body: its box at zero axis values and the axes that carry it."""

    name: str
    body: Body
    axes_to_xyz: tuple[int | None, int | None, int | None]


@lru_cache(maxsize=8)
def _structure(warehouse: Warehouse) -> tuple[Obstacles, tuple[str, ...]]:
    parts = warehouse.structure()
    bodies = [Body(Box(np.asarray(p.half_extents)), np.asarray(p.center)) for p in parts]
    return Obstacles(bodies), tuple(p.name for p in parts)


@lru_cache(maxsize=8)
def carried_parts(warehouse: Warehouse) -> tuple[CarriedPart, ...]:
    """The crane's parts with the plan axis (travel 0, lift 1, fork 2) moving each world
    coordinate, read from ``crane_parts(x, z, y)``: a unit step of an axis must move a part
    by a unit along one world coordinate, or not at all."""
    zero = warehouse.crane_parts(0.0, 0.0, 0.0)
    axes: list[list[int | None]] = [[None, None, None] for _ in zero]
    for axis, args in enumerate(((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))):
        for j, (moved, still) in enumerate(zip(warehouse.crane_parts(*args), zero, strict=True)):
            step = np.subtract(moved.center, still.center)  # a unit vector, up to rounding
            if np.all(np.abs(step) <= 1e-9):
                continue
            coordinate = int(np.argmax(np.abs(step)))
            unit = np.zeros(3)
            unit[coordinate] = 1.0
            if not np.allclose(step, unit, rtol=0.0, atol=1e-9):
                raise AssertionError(f"{still.name}: the crane's axes must translate its parts")
            axes[j][coordinate] = axis
    return tuple(
        CarriedPart(p.name, Body(Box(np.asarray(p.half_extents)), np.asarray(p.center)), tuple(a))  # type: ignore[arg-type]
        for p, a in zip(zero, axes, strict=True)
    )


def crane_clearance(
    warehouse: Warehouse,
    plan: TrajectoryPlan | StateToStatePlan,
    *,
    tolerance: float = DEFAULT_SWEEP_TOLERANCE,
) -> Clearance:
    """Sweep the crane's parts along ``plan`` (3 axes: travel x, lift z, fork y) through the rack.

    Parameters
    ----------
    warehouse : Warehouse
    plan : TrajectoryPlan or StateToStatePlan
        With exactly three axes, [m].
    tolerance : float, [m]
        Of each part's sweep (``core.geometry.sweep``).
    """
    structure, names = _structure(warehouse)
    results: list[tuple[str, SweepResult]] = []
    for part in carried_parts(warehouse):
        path = plan_path(plan, part.axes_to_xyz)
        results.append((part.name, sweep(part.body, structure, path, tolerance=tolerance)))
    nearest_part, nearest = min(results, key=lambda item: item[1].min_clearance)
    touching = [
        (r.first_contact_time, name, r) for name, r in results if r.first_contact_time is not None
    ]
    first = min(touching, key=lambda item: item[0]) if touching else None
    certified = all(r.certified for _, r in results)
    lower = min(r.min_clearance_lower_bound for _, r in results)
    obstacle = nearest.min_clearance_obstacle
    return Clearance(
        min_distance=float(nearest.min_clearance) if math.isfinite(nearest.min_clearance) else 0.0,
        time_of_min=nearest.min_clearance_time,
        part=nearest_part,
        structure=names[obstacle] if obstacle is not None else "",
        first_contact_time=None if first is None else first[0],
        first_contact_part=None if first is None else first[1],
        first_contact_structure=None if first is None else names[first[2].first_contact_obstacle],  # type: ignore[index]
        checks=sum(r.evaluations for _, r in results),
        guaranteed_clear=certified and first is None and lower > 0.0,
        certified=certified,
    )
