"""The warehouse of a crane ``/plan`` (SPEC §8, Fig 14): the rack, and the crane moving in it.

``/warehouse/rack`` holds the uprights and beams (static wire boxes, translucent so that the
crane in the aisle shows through), ``/warehouse/crane/<part>`` each crane part (mast,
carriage, fork, camera) as a solid box in its own colour with one translation per instant on
``t``. The camera is 16 cm wide next to a 13 m mast: ``/warehouse/crane/camera/marker`` is a
point of fixed on-screen size on it, so that it can be found at any zoom; the 3D view follows
the carriage (``layouts``). The warehouse is the service's configured one
(``RenderContext.warehouse``): its structure and its direct kinematics
(``Warehouse.crane_parts``) are core's.

With ``clearance`` (:func:`draw_clearance`): ``/warehouse/contact/structure`` (the rack part
of the first contact, solid red, labelled with the part, the structure and the time) and
``/warehouse/contact/part`` (the crane part where it was at that instant, red wire box); with
no contact, the same for the closest approach in yellow. On the time axis, a red (or yellow)
vertical line at that instant in each plot (``/plan/<quantity>/contact``).
"""

from __future__ import annotations

import functools

import numpy as np

from core.asrs.warehouse import Warehouse
from schemas.plan import ClearanceOut
from service.recording.render import components as c
from service.recording.render import palette
from service.recording.render.documents import g
from service.recording.render.plan_marks import instant
from service.recording.render.plan_profile import Curves, Motion
from service.recording.render.writer import Recording

#: Most instants of a crane animation (a plan may have up to 10^6 samples).
CRANE_FRAMES = 2000


def draw_crane(rec: Recording, warehouse: Warehouse, t: np.ndarray, position: np.ndarray) -> None:
    """The rack (static) and the crane moving along the plan by its direct kinematics.

    ``position`` is (3, k): travel x, lift z, fork y [m] at the times ``t`` [s]. The parts'
    centres are affine in the axis positions, so four evaluations of the kinematics give them
    at every instant.
    """
    rack, parts, base, dx, dz, dy, _ = _warehouse(warehouse)
    rec.static("warehouse/rack", rack)
    k = position.shape[1]
    pick = np.unique(np.linspace(0, k - 1, min(k, CRANE_FRAMES)).round().astype(int))
    x, z, y = position[0, pick], position[1, pick], position[2, pick]
    for i, (path, box) in enumerate(parts):
        centers = base[i] + np.outer(x, dx[i]) + np.outer(z, dz[i]) + np.outer(y, dy[i])
        rec.columns(path, t[pick], c.translation_column(centers), style=box)
    rec.static(
        "warehouse/crane/camera/marker",
        c.points3d([[0.0, 0.0, 0.0]], radii=[-5.0], point_colors=[palette.CRANE["camera"]]),
    )


def draw_clearance(
    rec: Recording, warehouse: Warehouse, cl: ClearanceOut, motion: Motion, dense: Curves
) -> None:
    """The first contact (or the closest approach) in 3D and on the plots' time axis."""
    *_, structure = _warehouse(warehouse)
    contact = cl.first_contact_time is not None
    when = cl.first_contact_time if contact else cl.time_of_min
    part = cl.first_contact_part if contact else cl.part
    touched = cl.first_contact_structure if contact else cl.structure
    color = palette.CONTACT if contact else palette.SEGMENT
    short = f"{'first contact' if contact else 'closest'} {g(when, 4)} s"
    text = (
        f"first contact at {g(when, 4)} s: {part} × {touched}"
        if contact
        else f"closest at {g(when, 4)} s: {part} ↔ {touched}, {g(cl.min_distance, 3)} m"
    )
    x, z, y = motion.at(np.array([when])).position[:, 0]
    at = next(
        (p for p in warehouse.crane_parts(float(x), float(z), float(y)) if p.name == part), None
    )
    box = structure.get(touched or "")
    if box is not None:
        rec.static(
            "warehouse/contact/structure",
            c.boxes3d([box.half_extents], centers=[box.center], box_colors=[color], solid=True),
        )
    if at is not None:
        # the label above the part where it touches, not at the upright's mid-height
        rec.static(
            "warehouse/contact/part",
            c.boxes3d([at.half_extents], centers=[at.center], box_colors=[color]),
            c.points3d([np.add(at.center, [0.0, 0.0, 1.2])], labels=[text], radii=[0.0],
                       point_colors=[color]),
        )  # fmt: skip
    instant(rec, dense, ("position", "velocity", "acceleration"), "contact", when, short, color)


@functools.lru_cache(maxsize=8)
def _warehouse(warehouse: Warehouse) -> tuple:
    """What a warehouse's recordings share: the rack's boxes, each crane part's path and box,
    the parts' centres at rest and per unit of travel, lift and fork [m], and the structure by
    name (one set per warehouse: the structure is ~200 parts built in Python)."""
    structure = warehouse.structure()
    rack = c.boxes3d(
        [p.half_extents for p in structure],
        centers=[p.center for p in structure],
        box_colors=[palette.RACK_TRANSLUCENT],
    )
    rest = warehouse.crane_parts(0.0, 0.0, 0.0)
    parts = [
        (
            f"warehouse/crane/{p.name}",
            c.boxes3d(
                [p.half_extents],
                box_colors=[palette.CRANE.get(p.name, palette.CRANE_OTHER)],
                solid=True,
            ),
        )
        for p in rest
    ]
    base = np.array([p.center for p in rest])
    dx = np.array([p.center for p in warehouse.crane_parts(1.0, 0.0, 0.0)]) - base
    dz = np.array([p.center for p in warehouse.crane_parts(0.0, 1.0, 0.0)]) - base
    dy = np.array([p.center for p in warehouse.crane_parts(0.0, 0.0, 1.0)]) - base
    return rack, parts, base, dx, dz, dy, {p.name: p for p in structure}
