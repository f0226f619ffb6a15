"""Bodies (``schemas.distance.Body``) as Rerun shapes, in the world frame.

Each body is built as core builds it (``service.mappers.distance_body_to_core``), and its pose,
support points and bounding box are core's (``core.geometry.Body``): the conventions are
converted here and only here (see ``core.conventions``).

- Spheres and capsules (any margin), boxes and cylinders (no margin), none under a ``linear``
  map, are Rerun primitives. Rerun's capsule starts at its translation and extends along its
  local +z, ours is centred: it is shifted by ``-half_length`` along the body's z axis.
- Anything else (cones, hulls, polygons, disks, rounded boxes and cylinders, any ``linear``
  map) is a triangle mesh of the convex hull (scipy) of the body's points: its vertices mapped
  by ``world_from_local`` when it has vertices and no margin (exact), else its support points
  (``Body.support``, margin included) in :data:`DIRECTIONS` directions and along the normals
  of its local coordinate planes (the faces of a box, the caps of a cylinder, a cone's base).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from core import geometry as geo
from schemas.distance import Body
from service.mappers import distance_body_to_core
from service.recording.render import components as c
from service.recording.render.components import Color
from service.recording.render.writer import Recording

#: Support directions of a curved mesh body (nearly uniform: a Fibonacci lattice).
SUPPORT_DIRECTIONS = 256
#: Labels are shown on the 3D entities when there are at most this many.
MAX_LABELS = 30


def _fibonacci(count: int) -> np.ndarray:
    i = np.arange(count) + 0.5
    phi = np.arccos(1.0 - 2.0 * i / count)
    theta = math.pi * (1.0 + 5.0**0.5) * i
    return np.c_[np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)]


DIRECTIONS = _fibonacci(SUPPORT_DIRECTIONS)


def core_bodies(bodies: Sequence[Body], name: str) -> list[geo.Body]:
    """The core bodies of ``bodies`` (``loc`` ``(name, i)`` in core's errors); equal primitive
    shapes share one core shape, as in the service's own mapping of a scene."""
    shapes: dict = {}
    return [distance_body_to_core(b, (name, i), shapes) for i, b in enumerate(bodies)]


def scale(bodies: Sequence[geo.Body]) -> float:
    """[m] the size of the scene (its bounding box's largest side), for point and line radii."""
    boxes = [b.aabb() for b in bodies]
    lo = np.min([lo for lo, _ in boxes], axis=0)
    hi = np.max([hi for _, hi in boxes], axis=0)
    return float(max(np.max(hi - lo), 1e-6))


def _primitive(wire: Body) -> str | None:
    kind, margin = wire.shape.kind, wire.shape.margin
    if wire.linear is not None:
        return None
    if kind in ("sphere", "capsule") or (kind in ("box", "cylinder") and margin == 0.0):
        return kind
    return None


def draw_bodies(
    rec: Recording, path: str, bodies: Sequence[Body], labels: Sequence[str], color: Color
) -> list[geo.Body]:
    """Log ``bodies`` under ``path``, all in ``color``; their core bodies.

    Entities: ``spheres``, ``boxes``, ``capsules``, ``cylinders`` (batched, one instance per
    body), ``meshes`` (all mesh bodies in one mesh), ``degenerate`` and ``degenerate_points``
    (a hull that is a segment or a point), and ``labels`` (a point at each body's position)
    when any label is not empty, above each body (:func:`label_points`).
    """
    posed = core_bodies(bodies, path)
    groups: dict[str | None, list[int]] = {}
    for i, wire in enumerate(bodies):
        groups.setdefault(_primitive(wire), []).append(i)
    rgba = (*color[:3], 255)
    for kind, idx in groups.items():
        sel = [posed[i] for i in idx]
        centres = np.array([b.position for b in sel])
        quats = np.array([b.quat_xyzw for b in sel])
        margin = np.array([b.margin for b in sel])
        shapes = [b.shape for b in sel]
        if kind == "sphere":
            radius = np.array([s.radius for s in shapes]) + margin
            half = np.repeat(radius[:, None], 3, axis=1)
            rec.static(f"{path}/spheres", c.ellipsoids3d(half, centres, quats, rgba))
        elif kind == "box":
            half = np.array([s.half_extents for s in shapes])
            rec.static(
                f"{path}/boxes",
                c.boxes3d(half, centers=centres, quats_xyzw=quats, box_colors=[rgba], solid=True),
            )
        elif kind == "capsule":
            half = np.array([s.half_length for s in shapes])
            axis = np.array([b.world_from_local()[0][:, 2] for b in sel])  # local +z, world
            radii = np.array([s.radius for s in shapes]) + margin
            start = centres - half[:, None] * axis
            rec.static(f"{path}/capsules", c.capsules3d(2.0 * half, radii, start, quats, rgba))
        elif kind == "cylinder":
            lengths = [2.0 * s.half_length for s in shapes]
            radii = [s.radius for s in shapes]
            rec.static(f"{path}/cylinders", c.cylinders3d(lengths, radii, centres, quats, rgba))
        else:
            _draw_meshes(rec, path, sel, color)
    if any(labels):
        rec.static(
            f"{path}/labels",
            c.points3d(
                label_points(posed),
                labels=list(labels),
                show_labels=len(bodies) <= MAX_LABELS,
                radii=[0.0],
                point_colors=[rgba],
            ),
        )
    return posed


def label_points(bodies: Sequence[geo.Body]) -> np.ndarray:
    """[m] where each body's label goes: above the top of its bounding box, at its (x, y)
    centre. A label drawn at a body's centre sat on the labels of the bodies around it (an
    obstacle the body overlaps has its centre next to the body's own)."""
    points = []
    for b in bodies:
        lo, hi = b.aabb()
        points.append([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2] + 0.05 * np.max(hi - lo)])
    return np.array(points).reshape(-1, 3)


def world_points(body: geo.Body) -> np.ndarray:
    """[m] points of ``body`` in the world frame whose convex hull is the body, shape (n, 3)."""
    shape = body.shape
    if isinstance(shape, geo.ConvexHull | geo.Polygon) and body.margin == 0.0:
        local = np.zeros((len(shape.vertices), 3))
        local[:, : shape.vertices.shape[1]] = shape.vertices
        A, t = body.world_from_local()
        return local @ A.T + t
    A, _ = body.world_from_local()
    planes = np.linalg.inv(A)  # row i: the world normal of the local plane x_i = const
    directions = np.r_[DIRECTIONS, planes, -planes]
    return np.array([body.support(d) for d in directions])


def _draw_meshes(rec: Recording, path: str, bodies: Sequence[geo.Body], color: Color) -> None:
    verts, norms, tris, loose = [], [], [], []
    offset = 0
    for body in bodies:
        mesh = hull_mesh(world_points(body))
        if isinstance(mesh, np.ndarray):
            loose.append(mesh)
            continue
        v, n, t = mesh
        verts.append(v)
        norms.append(n)
        tris.append(t + offset)
        offset += len(v)
    if verts:
        rec.static(
            f"{path}/meshes",
            c.mesh3d(
                np.concatenate(verts),
                np.concatenate(tris),
                normals=np.concatenate(norms),
                albedo=(*color[:3], 255),
            ),
        )
    if loose:
        rec.static(
            f"{path}/degenerate",
            c.line_strips3d([p for p in loose if len(p) > 1], line_colors=[color[:3]]),
        )
        rec.static(
            f"{path}/degenerate_points",
            c.points3d(np.concatenate(loose), point_colors=[color[:3]]),
        )


def hull_mesh(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | np.ndarray:
    """Triangles of the convex hull of ``points``: ``(vertices, normals, triangles)`` with one
    vertex per triangle corner (flat shading); a flat set gives a two-sided fan; a segment or
    a point gives the points themselves (an ``ndarray`` of shape (k, 3))."""
    pts = np.unique(np.round(points, 12), axis=0)
    if len(pts) >= 4:
        try:
            hull = ConvexHull(pts)
        except QhullError:
            hull = None
        if hull is not None:
            tri = pts[hull.simplices]  # (f, 3, 3)
            normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            flip = np.einsum("ij,ij->i", normal, hull.equations[:, :3]) < 0
            tri[flip] = tri[flip][:, ::-1]
            return _flat(tri, hull.equations[:, :3])
    if len(pts) >= 3:
        centre = pts.mean(axis=0)
        _, sv, vt = np.linalg.svd(pts - centre)
        if sv[1] > 1e-12 * max(sv[0], 1e-300):
            uv = (pts - centre) @ vt[:2].T
            try:
                ring = pts[ConvexHull(uv).vertices]
            except QhullError:
                ring = None
            if ring is not None:
                k = len(ring)
                tri = np.stack([np.repeat([centre], k, 0), ring, np.roll(ring, -1, 0)], axis=1)
                n = np.tile(vt[2], (k, 1))
                return _flat(np.r_[tri, tri[:, ::-1]], np.r_[n, -n])
    return pts


def _flat(tri: np.ndarray, normal: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    f = len(tri)
    normals = np.repeat(normal / np.linalg.norm(normal, axis=1, keepdims=True), 3, axis=0)
    return tri.reshape(-1, 3), normals, np.arange(3 * f, dtype=np.uint32).reshape(f, 3)
