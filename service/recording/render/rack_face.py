"""The /cycle-time rack face: a 2D view of the face from the aisle, x along it, z up.

A 2D view is orthographic and fits its contents to the panel (the 3D view with a fixed camera
left 40 % of the panel to a 56 m × 12 m face). Everything is drawn under ``/rack/face``, which
turns Rerun's y-down 2D space into the face's z up (:func:`.components2d.y_up`); positions are
the face's own (x, z) [m].

Entities under ``/rack/face``: ``lines`` (the outline, then the grid: the configured
warehouse's bays and levels with ``warehouse: true``, else a metric grid); ``labels`` (the bay
and level numbers, or the grid's metres, on the top and right edges, and "I/O" left of the
face, clear of them); ``fem``
(the I/O point, P1 and P2 labelled "P1", "P2", and the FEM 9.851 dual cycle through them);
``jobs`` (each job's path in its colour, over the FEM cycle, and a mark on its first
location: unlabelled, the job bars in the same colours say which is which); ``crane`` (a
point on the carriage) and ``mast`` (a line from the floor to the top) moving on ``t``.
Labels sit on the top and the right edges and left of the I/O point, so that no two share a
place; the jobs' names are in the bar chart (:mod:`.bars`). Marks share entities where they
can: each entity costs about 0.1 ms of a recording.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from core.asrs.warehouse import Warehouse
from service.recording.render import components as c
from service.recording.render import components2d as c2
from service.recording.render import palette
from service.recording.render.writer import Recording

Point = tuple[float, float]

#: Lines of the metric grid along the longer side of a face without a warehouse.
METRIC_LINES = 10
#: Most bay and level numbers on the face (beyond, every k-th): the viewer hides all the
#: labels of an entity past about 30 of them unless told to show them, and 20 numbers fill the
#: top edge of a full-width face.
MAX_BAY_LABELS = 20
MAX_LEVEL_LABELS = 12


def _nice_step(span: float, lines: int) -> float:
    """[m] a 1, 2 or 5 × 10^k step giving about ``lines`` lines over ``span``."""
    raw = max(span, 1e-9) / lines
    base = 10.0 ** math.floor(math.log10(raw))
    return next(s * base for s in (1.0, 2.0, 5.0, 10.0) if s * base >= raw)


def _label(x: float) -> str:
    return f"{x:g}"


def draw_face(
    rec: Recording,
    length: float,
    height: float,
    io: Point,
    fem: tuple[Point, Point],
    warehouse: Warehouse | None,
) -> float:
    """The face, its grid, the I/O and FEM points; returns the scene size [m] (for radii)."""
    size = max(length, height)
    rec.static("rack/face", c2.y_up())
    corners = [[0, 0], [length, 0], [length, height], [0, height], [0, 0]]
    if warehouse is not None:
        xs = np.arange(warehouse.bays + 1) * warehouse.bay_width
        zs = np.arange(warehouse.levels + 1) * warehouse.level_height
        # every bay and level numbered while they fit side by side, else every k-th
        kb, kl = -(-warehouse.bays // MAX_BAY_LABELS), -(-warehouse.levels // MAX_LEVEL_LABELS)
        bays = [((i + 0.5) * warehouse.bay_width, str(i)) for i in range(0, warehouse.bays, kb)]
        levels = [((k + 0.5) * warehouse.level_height, str(k))
                  for k in range(0, warehouse.levels, kl)]  # fmt: skip
    else:
        step = _nice_step(size, METRIC_LINES)  # square cells: the face is drawn to scale
        xs = np.arange(0.0, length + 1e-9 * size, step)
        zs = np.arange(0.0, height + 1e-9 * size, step)
        bays = [(x, _label(x)) for x in xs]
        levels = [(z, _label(z)) for z in zs]
    grid = [[[x, 0.0], [x, height]] for x in xs] + [[[0.0, z], [length, z]] for z in zs]
    rec.static(
        "rack/face/lines",  # the outline first, then the grid
        c2.line_strips2d([corners, *grid], line_colors=[palette.RACK_EDGE] + [palette.RACK_GRID]
                         * len(grid), radii=[-1.5] + [-0.6] * len(grid), draw_order=1),
    )  # fmt: skip
    pad = 0.035 * size
    # numbers on the top and right edges, "I/O" left of the face; no titles: the view's name
    # says what the numbers are (a title past the last number was cut at the panel's edge,
    # which the view fits to the points, not to their labels' text)
    top = [(x, height + pad) for x, _ in bays]
    right = [(length + pad, z) for z, _ in levels]
    texts = [t for _, t in bays] + [t for _, t in levels]
    rec.static(
        "rack/face/labels",
        c2.points2d([*top, *right, (io[0] - 1.5 * pad, io[1])], radii=[0.0],
                    labels=[*texts, "I/O"], show_labels=True,
                    point_colors=[palette.RACK_LABEL] * len(texts) + [palette.LIGHT]),
    )  # fmt: skip
    p1, p2 = fem
    rec.static(
        "rack/face/fem",  # the I/O point, P1, P2, and the FEM dual cycle through them
        c2.points2d([io, p1, p2], labels=["", "P1", "P2"], radii=[-4.5],
                    show_labels=True,
                    point_colors=[palette.LIGHT, palette.FEM, palette.FEM], draw_order=5),
        c2.line_strips2d([[io, p1, p2, io]], line_colors=[palette.FEM], radii=[-1.0],
                         draw_order=2.5),
    )  # fmt: skip
    return size


def draw_jobs(rec: Recording, paths: Sequence[Sequence[Point]]) -> None:
    """Each job's path in its colour, a mark on its first location (no label: the bars)."""
    colors = [palette.axis(i) for i in range(len(paths))]
    rec.static(
        "rack/face/jobs",
        c2.line_strips2d([list(p) for p in paths], line_colors=colors, radii=[-1.5], draw_order=3),
        c2.points2d([p[1] if len(p) > 1 else p[0] for p in paths], point_colors=colors,
                    radii=[-4.0], draw_order=4),
    )  # fmt: skip


def draw_crane(rec: Recording, t: np.ndarray, x: np.ndarray, z: np.ndarray, height: float) -> None:
    """The crane on ``t``: a point on its carriage and its mast, floor to top."""
    rec.columns(
        "rack/face/crane",
        t,
        c2.positions2d_column(np.c_[x, z]),
        style=c2.points2d(radii=[-6.0], point_colors=[palette.NOW], draw_order=7),
    )
    rec.columns(
        "rack/face/mast",
        t,
        c.translation_column(np.c_[x, 0 * x, 0 * x]),
        style=c2.line_strips2d([[[0.0, 0.0], [0.0, height]]], line_colors=[palette.NOW],
                               radii=[-2.0], draw_order=6),
    )  # fmt: skip
