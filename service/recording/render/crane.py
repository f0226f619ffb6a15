"""The warehouse of a crane ``/plan`` (SPEC §8, Fig 14): the rack, and the crane moving in it.

``/warehouse/rack`` holds the uprights and beams (static boxes), ``/warehouse/crane/<part>``
each crane part (mast, carriage, fork, camera) as a box with one translation per instant on
``t``. The warehouse is the service's configured one (``RenderContext.warehouse``): its
structure and its direct kinematics (``Warehouse.crane_parts``) are core's.
"""

from __future__ import annotations

import functools

import numpy as np

from core.asrs.warehouse import Warehouse
from service.recording.render import components as c
from service.recording.render import palette
from service.recording.render.writer import Recording

#: Most instants of a crane animation (a plan may have up to 10^6 samples).
CRANE_FRAMES = 2000


def draw_crane(rec: Recording, warehouse: Warehouse, t: np.ndarray, position: np.ndarray) -> None:
    """The rack (static) and the crane moving along the plan by its direct kinematics.

    ``position`` is (3, k): travel x, lift z, fork y [m] at the times ``t`` [s]. The parts'
    centres are affine in the axis positions, so four evaluations of the kinematics give them
    at every instant.
    """
    rack, parts, base, dx, dz, dy = _warehouse(warehouse)
    rec.static("warehouse/rack", rack)
    k = position.shape[1]
    pick = np.unique(np.linspace(0, k - 1, min(k, CRANE_FRAMES)).round().astype(int))
    x, z, y = position[0, pick], position[1, pick], position[2, pick]
    for i, (path, box) in enumerate(parts):
        rec.static(path, box)
        centers = base[i] + np.outer(x, dx[i]) + np.outer(z, dz[i]) + np.outer(y, dy[i])
        rec.columns(path, t[pick], c.translation_column(centers))


@functools.lru_cache(maxsize=8)
def _warehouse(warehouse: Warehouse) -> tuple:
    """What a warehouse's recordings share: the rack's boxes, each crane part's path and box,
    and the parts' centres at rest and per unit of travel, lift and fork [m] (one set per
    warehouse: the structure is ~200 parts built in Python)."""
    structure = warehouse.structure()
    rack = c.boxes3d(
        [p.half_extents for p in structure],
        centers=[p.center for p in structure],
        box_colors=[palette.RACK],
    )
    rest = warehouse.crane_parts(0.0, 0.0, 0.0)
    parts = [
        (
            f"warehouse/crane/{p.name}",
            c.boxes3d(
                [p.half_extents], box_colors=[palette.CRANE.get(p.name, palette.CRANE_OTHER)]
            ),
        )
        for p in rest
    ]
    base = np.array([p.center for p in rest])
    dx = np.array([p.center for p in warehouse.crane_parts(1.0, 0.0, 0.0)]) - base
    dz = np.array([p.center for p in warehouse.crane_parts(0.0, 1.0, 0.0)]) - base
    dy = np.array([p.center for p in warehouse.crane_parts(0.0, 0.0, 1.0)]) - base
    return rack, parts, base, dx, dz, dy
