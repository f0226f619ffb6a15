"""A planar ``/simulate`` (request ``plane``) seen orthographically from the locked axis.

The 3D view looked at the xy plane from low and oblique: the ball hid the slide behind it.
In the plane, every body is its outline: the boundary of its projection, which for a convex
body is traced by its support points (core's ``Body.support``, margin and ``linear`` map
included) in :data:`OUTLINE_DIRECTIONS` directions of the plane: exact at a box's corners and
a polygon's vertices, a fine polygon for curved shapes. Nothing of the geometry is re-derived
here.

Entities under ``/sim2d/scene`` (y up, :func:`.components2d.y_up`; the plane's two free axes
as x and y: xy → (x, y), xz → (x, z), yz → (y, z)): ``fixed`` (grey outlines, "#i" at their
centres), ``pushable_start`` (green) and ``pushable_end`` (orange), ``path`` (yellow) with
``marks`` (start and goal), ``at_contact`` (the body's outline where the first contact began,
dim: where the slide starts), ``body`` (its outline at its own origin, moved by one translation
per sample on ``t``), ``contacts`` (red points) with ``contact_label`` ("contact #i at t s",
beside the first, on the body's side), ``normals`` (magenta arrows: the obstacle's surface
normal, out of the obstacle; the response's ``normal`` points from the body to it).
"""

from __future__ import annotations

import math

import numpy as np

from schemas.distance import Body
from schemas.simulate import SimulateRequest, SimulateResponse
from service.recording.render import components as c
from service.recording.render import components2d as c2
from service.recording.render import palette, shapes
from service.recording.render.documents import g
from service.recording.render.writer import Recording

#: Support directions of one outline (the plane's unit circle).
OUTLINE_DIRECTIONS = 96
#: The plane's two free axes (indices into x, y, z) and their names.
PLANES = {"xy": ((0, 1), "x", "y"), "xz": ((0, 2), "x", "z"), "yz": ((1, 2), "y", "z")}


def axes_names(plane: str) -> tuple[str, str]:
    _, a, b = PLANES[plane]
    return a, b


def outlines(bodies: list[Body], plane: str) -> list[np.ndarray]:
    """[m] the boundary of each body's projection on ``plane``, closed, shape (k, 2)."""
    (i, j), _, _ = PLANES[plane]
    theta = np.linspace(0.0, 2.0 * math.pi, OUTLINE_DIRECTIONS, endpoint=False)
    directions = np.zeros((OUTLINE_DIRECTIONS, 3))
    directions[:, i], directions[:, j] = np.cos(theta), np.sin(theta)
    out = []
    for body in shapes.core_bodies(bodies, "sim"):
        p = np.array([body.support(d) for d in directions])[:, [i, j]]
        keep = np.r_[True, np.any(np.abs(np.diff(p, axis=0)) > 1e-12, axis=1)]
        p = p[keep]
        out.append(np.vstack([p, p[:1]]))
    return out


def draw_plane(rec: Recording, request: SimulateRequest, out: SimulateResponse) -> None:
    """The planar motion of ``request`` (``plane`` set) in a 2D view (module docstring)."""
    plane = request.plane
    assert plane is not None
    (i, j), _, _ = PLANES[plane]
    obstacles = request.obstacles
    t = np.asarray(out.path.time, dtype=np.float64)
    p = np.asarray(out.path.position, dtype=np.float64).reshape(-1, 3)[:, [i, j]]
    goal = np.array([*request.goal, 0.0][:3])[[i, j]]
    rec.static("sim2d/scene", c2.y_up())
    fixed = [k for k, o in enumerate(obstacles) if not o.pushable]
    pushable = [k for k, o in enumerate(obstacles) if o.pushable]
    if fixed:
        _bodies(rec, "fixed", [obstacles[k] for k in fixed], plane, palette.OBSTACLE,
                [f"#{k}" for k in fixed])  # fmt: skip
    if pushable:
        _bodies(rec, "pushable_start", [obstacles[k] for k in pushable], plane,
                palette.PUSHABLE_START, [f"#{k} start" for k in pushable])  # fmt: skip
        ends = out.obstacle_positions
        moved = [obstacles[k].model_copy(update={"position": list(ends[k])}) for k in pushable
                 if k < len(ends)]  # fmt: skip
        _bodies(rec, "pushable_end", moved, plane, palette.B, [f"#{k} end" for k in pushable])
    rec.static(
        "sim2d/scene/path",
        c2.line_strips2d([p], line_colors=[palette.SEGMENT], radii=[-1.5], draw_order=4),
    )
    rec.static(
        "sim2d/scene/marks",
        c2.points2d([p[0], goal], labels=["start", "goal"], radii=[-4.0],
                    point_colors=[palette.LIGHT], draw_order=6),
    )  # fmt: skip
    at_origin = request.body.model_copy(update={"position": [0.0, 0.0, 0.0]})
    (shape,) = outlines([at_origin], plane)
    first = out.contacts[0] if out.contacts else None
    if first is not None:
        k = int(np.searchsorted(t, first.time))
        where = p[min(k, len(p) - 1)]
        rec.static(
            "sim2d/scene/at_contact",
            c2.line_strips2d([shape + where], line_colors=[palette.dim(palette.A)],
                             radii=[-1.5], draw_order=3),
        )  # fmt: skip
    rec.static(
        "sim2d/scene/body",
        c2.line_strips2d([shape], line_colors=[palette.A], radii=[-2.5], draw_order=5),
    )
    moved = np.zeros((len(p), 3))
    moved[:, :2] = p
    rec.columns("sim2d/scene/body", t, c.translation_column(moved))
    if first is not None:
        points = np.array([k.point for k in out.contacts])[:, [i, j]]
        normals = np.array([k.normal for k in out.contacts])[:, [i, j]]
        size = float(np.ptp(np.vstack([p, goal[None, :], shape]), axis=0).max())
        rec.static(
            "sim2d/scene/contacts",
            c2.points2d(points, radii=[-5.0], point_colors=[palette.CONTACT], draw_order=7),
        )
        # one label, below the first contact on the body's side (a label hangs below its
        # point): more would sit on each other
        rec.static(
            "sim2d/scene/contact_label",
            c2.points2d([points[0] - 0.1 * size * normals[0] - [0.0, 0.02 * size]], radii=[0.0],
                        labels=[f"contact #{first.obstacle} at {g(first.time, 4)} s"],
                        point_colors=[palette.CONTACT]),
        )  # fmt: skip
        # the obstacle's surface normal: out of the obstacle, toward the body (normal is a→b)
        rec.static(
            "sim2d/scene/normals",
            c2.arrows2d(points, -0.12 * size * normals, palette.NORMAL, radii=[-1.5],
                        draw_order=6),
        )  # fmt: skip


def _bodies(rec, name: str, bodies: list[Body], plane: str, color, labels: list[str]) -> None:
    rings = outlines(bodies, plane)
    rec.static(
        f"sim2d/scene/{name}",
        c2.line_strips2d(rings, line_colors=[color], radii=[-2.0], draw_order=2),
        c2.points2d([r[:-1].mean(axis=0) for r in rings], labels=labels, radii=[0.0],
                    point_colors=[color]),
    )  # fmt: skip
