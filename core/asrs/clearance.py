"""Clearance of a stacker crane moving along a planned trajectory in its rack (SPEC §8).

The crane's parts (mast, carriage, fork, camera) are placed by the direct kinematics of
``core.asrs.warehouse.Warehouse.crane_parts`` at the axis positions of the plan (axes in the
order travel x, lift z, fork y) and their GJK distance to the rack structure is measured at
``checks`` instants evenly spread over the move. Between two instants a part moves at most
``speed · Δt`` (``speed`` = the norm of the axes' peak speeds), so a minimum distance above
``speed · Δt`` at every instant guarantees the whole move is clear; ``guaranteed_clear`` says
whether that bound holds. Units and frames: see ``core.conventions``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from core.asrs.warehouse import Warehouse
from core.geometry import Body, Box, scene_distance
from core.motion.planner import TrajectoryPlan
from core.motion.trapezoid import evaluate

#: Parts checked against the structure, in the order ``Warehouse.crane_parts`` returns them.
CRANE_PARTS = ("mast", "carriage", "fork", "camera")
DEFAULT_CHECKS = 400


@dataclass(frozen=True)
class Clearance:
    """The least distance between the crane and the structure along the move.

    ``min_distance`` [m] (0 when touching or overlapping) at ``time_of_min`` [s], between crane
    part ``part`` and structure part ``structure``; ``first_contact_time`` [s] is the first
    checked instant at which a part touches the structure (None if none does);
    ``guaranteed_clear`` is True when the margin covers the motion between checks.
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


@lru_cache(maxsize=8)
def _structure(warehouse: Warehouse) -> tuple[tuple[Body, ...], tuple[str, ...]]:
    parts = warehouse.structure()
    bodies = tuple(Body(Box(np.asarray(p.half_extents)), np.asarray(p.center)) for p in parts)
    return bodies, tuple(p.name for p in parts)


def crane_clearance(
    warehouse: Warehouse, plan: TrajectoryPlan, *, checks: int = DEFAULT_CHECKS
) -> Clearance:
    """Check the crane against the rack along ``plan`` (3 axes: travel x, lift z, fork y).

    Parameters
    ----------
    warehouse : Warehouse
    plan : TrajectoryPlan
        With exactly three axes, [m].
    checks : int
        Instants checked, evenly spread over ``[0, plan.duration]`` (at least 2).
    """
    structure, names = _structure(warehouse)
    k = max(int(checks), 2)
    times = np.linspace(0.0, plan.duration, k)
    q, _, _ = evaluate(
        plan.current_position, plan.target_position, plan.axis_durations, plan.n, times
    )
    speed = float(np.linalg.norm(plan.peak_velocity))
    step = speed * (plan.duration / (k - 1)) if k > 1 else 0.0
    best = (math.inf, 0.0, "", "")
    first: tuple[float, str, str] | None = None
    for j, t in enumerate(times):
        x, z, y = q[0, j], q[1, j], q[2, j]
        for part in warehouse.crane_parts(x, z, y):
            body = Body(Box(np.asarray(part.half_extents)), np.asarray(part.center))
            # nearest and min_distance are exact over the whole structure whatever max_distance;
            # 0 keeps the per-obstacle results to the colliding ones
            res = scene_distance(body, structure, max_distance=0.0, penetration=False)
            if res.nearest is None:
                continue
            d = res.min_distance
            if d < best[0]:
                best = (d, float(t), part.name, names[res.nearest])
            if d <= 0.0 and first is None:
                first = (float(t), part.name, names[res.nearest])
    return Clearance(
        min_distance=float(best[0]),
        time_of_min=best[1],
        part=best[2],
        structure=best[3],
        first_contact_time=None if first is None else first[0],
        first_contact_part=None if first is None else first[1],
        first_contact_structure=None if first is None else first[2],
        checks=k,
        guaranteed_clear=best[0] > step,
    )
