"""A planar ``/simulate`` (request ``plane``) seen orthographically from the locked axis.

The 3D view looked at the xy plane from low and oblique: the ball hid the slide behind it.
In the plane, every body is its outline: the boundary of its projection, which for a convex
body is traced by its support points (core's ``Body.support``, margin and ``linear`` map
included) in :data:`OUTLINE_DIRECTIONS` directions of the plane: exact at a box's corners and
a polygon's vertices, a 48-gon for curved shapes (a support query is ~8 µs from Python: 96
directions cost a body 0.8 ms). Nothing of the geometry is re-derived here.

Entities under ``/sim2d/scene`` (y up, :func:`.components2d.y_up`; the plane's two free axes
as x and y: xy → (x, y), xz → (x, z), yz → (y, z)): ``fixed`` (grey outlines, "#i" at their
centres), ``pushable_start`` (green) and ``pushable_end`` (orange), ``path`` (yellow, and
the body's outline where the first contact began, dim: where the slide starts), ``marks``
(start and goal; the contacts, red, and "contact #i at t s" beside the first, on the body's
side), ``body`` (its outline at its own origin, moved by one translation per sample on
``t``), ``normals`` (magenta arrows: the obstacle's surface normal, out of the obstacle; the
response's ``normal`` points from the body to it). Marks share entities where they can: each
entity costs about 0.1 ms of a recording.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from schemas.distance import Body
from schemas.simulate import SimulateRequest, SimulateResponse
from service.recording.render import components as c
from service.recording.render import components2d as c2
from service.recording.render import palette, shapes
from service.recording.render.documents import g
from service.recording.render.writer import Recording

#: Support directions of one outline (the plane's unit circle).
OUTLINE_DIRECTIONS = 48
#: The plane's two free axes (indices into x, y, z) and their names.
PLANES = {"xy": ((0, 1), "x", "y"), "xz": ((0, 2), "x", "z"), "yz": ((1, 2), "y", "z")}


def axes_names(plane: str) -> tuple[str, str]:
    _, a, b = PLANES[plane]
    return a, b


def outlines(bodies: list[Body], plane: str) -> list[np.ndarray]:
    """[m] the boundary of each body's projection on ``plane``, closed, shape (k, 2).

    From core's body: a ball (any margin, no ``linear`` map) is a circle of its inflated
    radius; a box, polygon or hull without margin the hull of its corners (its vertices mapped
    by ``world_from_local``, as ``shapes.world_points`` maps a hull's: exact); anything else
    its support points in :data:`OUTLINE_DIRECTIONS` directions of the plane (a support query
    is ~10 µs from Python: a ball by support points took half a planar recording)."""
    (i, j), _, _ = PLANES[plane]
    theta = np.linspace(0.0, 2.0 * math.pi, OUTLINE_DIRECTIONS, endpoint=False)
    ring = np.c_[np.cos(theta), np.sin(theta)]
    out = []
    for wire, body in zip(bodies, shapes.core_bodies(bodies, "sim"), strict=True):
        kind = wire.shape.kind
        if kind == "sphere" and body.linear is None:
            p = body.position[[i, j]] + (wire.shape.radius + body.margin) * ring
        elif kind == "box" and body.margin == 0.0:  # its corners, mapped as a hull's vertices
            h = body.shape.half_extents
            local = np.array(list(itertools.product((-h[0], h[0]), (-h[1], h[1]), (-h[2], h[2]))))
            A, tr = body.world_from_local()
            p = _hull((local @ A.T + tr)[:, [i, j]])
        elif kind in ("convex", "polygon") and body.margin == 0.0:
            p = _hull(shapes.world_points(body)[:, [i, j]])
        else:
            directions = np.zeros((OUTLINE_DIRECTIONS, 3))
            directions[:, i], directions[:, j] = ring[:, 0], ring[:, 1]
            p = np.array([body.support(d) for d in directions])[:, [i, j]]
            keep = np.r_[True, np.any(np.abs(np.diff(p, axis=0)) > 1e-12, axis=1)]
            p = p[keep]
        out.append(np.vstack([p, p[:1]]))
    return out


#: Points up to which a 2D hull is built by the monotone chain in Python (Qhull's setup alone
#: is ~150 µs; a box's projection has 8 points).
SMALL_HULL = 64


def _hull(points: np.ndarray) -> np.ndarray:
    """The convex hull of 2D ``points``, counter-clockwise (a segment or a point as they are):
    Andrew's monotone chain for a few points, Qhull for many."""
    pts = np.unique(np.round(points, 12), axis=0)  # sorted by x, then y
    if len(pts) < 3:
        return pts
    if len(pts) > SMALL_HULL:
        try:
            return pts[ConvexHull(pts).vertices]
        except QhullError:  # collinear
            return pts

    def half(seq: list) -> list:
        chain: list = []
        for x, y in seq:
            while len(chain) >= 2:
                (ax, ay), (bx, by) = chain[-2], chain[-1]
                if (bx - ax) * (y - ay) - (by - ay) * (x - ax) > 0:  # a left turn: keep
                    break
                chain.pop()
            chain.append((x, y))
        return chain[:-1]

    seq = pts.tolist()
    return np.array(half(seq) + half(seq[::-1]))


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
    at_origin = request.body.model_copy(update={"position": [0.0, 0.0, 0.0]})
    (shape,) = outlines([at_origin], plane)
    first = out.contacts[0] if out.contacts else None
    strips, strip_colors = [p], [palette.SEGMENT]
    points, radii, colors, labels = (
        [p[0], goal],
        [-4.0, -4.0],
        [palette.LIGHT] * 2,
        ["start", "goal"],
    )
    if first is not None:
        k = int(np.searchsorted(t, first.time))
        strips.append(shape + p[min(k, len(p) - 1)])  # where the first contact began
        strip_colors.append(palette.dim(palette.A))
        contacts = np.array([x.point for x in out.contacts])[:, [i, j]]
        normals = np.array([x.normal for x in out.contacts])[:, [i, j]]
        size = float(np.ptp(np.vstack([p, goal[None, :], shape]), axis=0).max())
        # one label, below the first contact on the body's side (a label hangs below its
        # point): more would sit on each other
        points += [contacts[0] - 0.1 * size * normals[0] - [0.0, 0.02 * size], *contacts]
        radii += [0.0] + [-5.0] * len(contacts)
        colors += [palette.CONTACT] * (1 + len(contacts))
        labels += [f"contact #{first.obstacle} at {g(first.time, 4)} s"] + [""] * len(contacts)
        # the obstacle's surface normal: out of the obstacle, toward the body (normal is a→b)
        rec.static(
            "sim2d/scene/normals",
            c2.arrows2d(contacts, -0.12 * size * normals, palette.NORMAL, radii=[-1.5],
                        draw_order=6),
        )  # fmt: skip
    rec.static(
        "sim2d/scene/path",
        c2.line_strips2d(strips, line_colors=strip_colors, radii=[-1.5], draw_order=4),
    )
    rec.static(
        "sim2d/scene/marks",
        c2.points2d(
            points, labels=labels, show_labels=True, radii=radii, point_colors=colors, draw_order=7
        ),
    )
    moved = np.zeros((len(p), 3))
    moved[:, :2] = p
    rec.columns(
        "sim2d/scene/body",
        t,
        c.translation_column(moved),
        style=c2.line_strips2d([shape], line_colors=[palette.A], radii=[-2.5], draw_order=5),
    )


def _bodies(rec, name: str, bodies: list[Body], plane: str, color, labels: list[str]) -> None:
    rings = outlines(bodies, plane)
    rec.static(
        f"sim2d/scene/{name}",
        c2.line_strips2d(rings, line_colors=[color], radii=[-2.0], draw_order=2),
        c2.points2d([r[:-1].mean(axis=0) for r in rings], labels=labels, radii=[0.0],
                    point_colors=[color]),
    )  # fmt: skip
