"""Wire <-> core conversions: the one place where ``schemas`` meet ``core`` (STYLE §1).

A change of wire format touches ``schemas`` and this module, never ``core``. Conventions are the
same on both sides (see ``core.conventions``); what changes here is the representation
(pydantic models and lists on the wire, frozen dataclasses and numpy arrays in core) and the
error paths: core reports ``loc`` relative to what it was given, and the mappers prefix the
field's path in the request body so that a 422 points at the exact field.

Sections, one per endpoint, each in clearly named functions:

- distance: ``distance_call`` (request -> core call), ``distance_pair_response`` and
  ``distance_scene_response`` (core -> wire). A scene's obstacles are mapped as columns
  (``distance_obstacles_to_core`` -> ``core.geometry.pack_bodies``) and its results written as
  columns: no Python object per obstacle on either side, no pydantic model per result.
- cycle-time: ``storage_policy`` (the request's storage fields -> core's policy), used by the
  route and by its recording's drawing.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import chain, repeat
from operator import is_not, itemgetter
from typing import Any

import numpy as np

from core import geometry as g
from core.asrs import (
    ClassBasedStorage,
    RandomStorage,
    StorageClass,
    StoragePolicy,
    TurnoverStorage,
)
from core.errors import InvalidInput
from core.geometry import shapes as sh
from schemas import distance as wire
from schemas.cycle_time import CycleTimeRequest

# ==== distance (POST /distance) ==================================================================


def _path(loc: Sequence[str | int]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _prefixed(err: InvalidInput, prefix: tuple[str | int, ...]) -> InvalidInput:
    """The same error with ``prefix`` (the body's path in the request) put before its ``loc``."""
    return type(err)(f"{_path(prefix)}: {err.message}", loc=(*prefix, *err.loc))


def _shape_key(shape: wire.Shape) -> tuple[Any, ...] | None:
    """A hashable key for a primitive shape (equal keys: equal core shapes); None for vertices."""
    kind = shape.kind
    if kind in ("sphere", "circle"):
        return (kind, shape.radius)
    if kind == "box":
        return (kind, *shape.half_extents)
    if kind in ("cylinder", "cone", "capsule"):
        return (kind, shape.radius, shape.half_length)
    return None  # convex, polygon: keyed by up to 10,000 vertices, not worth hashing


def distance_shape_to_core(shape: wire.Shape) -> Any:
    """One wire shape -> the core shape of its ``kind`` (half sizes on both sides).

    ``margin`` is not part of the core shape: it goes to the ``Body``.
    """
    kind = shape.kind
    if kind == "sphere":
        return g.Sphere(shape.radius)
    if kind == "box":
        return g.Box(np.array(shape.half_extents, dtype=np.float64))
    if kind == "cylinder":
        return g.Cylinder(shape.radius, shape.half_length)
    if kind == "cone":
        return g.Cone(shape.radius, shape.half_length)
    if kind == "capsule":
        return g.Capsule(shape.radius, shape.half_length)
    if kind == "convex":
        return g.ConvexHull(np.array(shape.vertices, dtype=np.float64))
    if kind == "polygon":
        return g.Polygon(np.array(shape.vertices, dtype=np.float64))
    if kind == "circle":
        return g.Circle(shape.radius)
    raise AssertionError(f"unmapped shape kind {kind!r}")  # the schema's union is closed


#: Core shapes of primitive kinds by :func:`_shape_key`, across requests: core shapes are
#: immutable, and the clients of a warehouse ask about the same few sizes again and again, so
#: each is validated and packed once (a third of mapping a pair). Emptied when it is full.
_SHAPES: dict[tuple[Any, ...], Any] = {}
_SHAPES_MAX = 4096
_f64 = np.float64


def distance_body_to_core(
    body: wire.Body, loc: tuple[str | int, ...], shapes: dict[tuple[Any, ...], Any] | None = None
) -> Any:
    """One wire body -> ``core.geometry.Body``; core's errors come back with ``loc`` prefixed.

    Parameters
    ----------
    body : schemas.distance.Body
    loc : tuple
        Path of this body in the request, e.g. ``("obstacles", 3)``.
    shapes : dict, optional
        A cache of core shapes by :func:`_shape_key` to use instead of the service's own
        (``_SHAPES``, shared by every request).

    Raises
    ------
    core.errors.InvalidInput
        A zero quaternion, a singular ``linear``, a shape core cannot use; ``loc`` is the full
        path, e.g. ``("obstacles", 3, "linear")``.
    """
    cache = _SHAPES if shapes is None else shapes
    key = _shape_key(body.shape)
    shape = cache.get(key) if key is not None else None
    if shape is None:
        try:
            shape = distance_shape_to_core(body.shape)
        except InvalidInput as err:
            raise _prefixed(err, (*loc, "shape")) from None
        if key is not None:
            if len(cache) >= _SHAPES_MAX:
                cache.clear()
            cache[key] = shape
    try:
        return g.Body(
            shape,
            np.array(body.position, dtype=_f64),  # [x, y] means z = 0 (core's rule too)
            np.array(body.quat_xyzw, dtype=_f64),  # float64 arrays: core's direct path
            body.linear,
            margin=body.shape.margin,
        )
    except InvalidInput as err:
        raise _prefixed(err, loc) from None


@dataclass(frozen=True)
class DistanceCall:
    """A /distance request in core terms: the bodies and the keyword options for core."""

    a: Any
    b: Any | None
    obstacles: g.Obstacles | None
    options: dict[str, Any] = field(default_factory=dict)
    max_distance: float | None = None


def distance_call(req: wire.DistanceRequest) -> DistanceCall:
    """Wire request -> core bodies and options (``None`` options are left to core's defaults)."""
    options: dict[str, Any] = {"penetration": req.penetration}
    if req.tolerance is not None:
        options["tolerance"] = req.tolerance
    if req.max_iterations is not None:
        options["max_iterations"] = req.max_iterations
    a = distance_body_to_core(req.a, ("a",))
    if req.b is not None:
        return DistanceCall(a, distance_body_to_core(req.b, ("b",)), None, options)
    obstacles = distance_obstacles_to_core(req.obstacles or ())
    return DistanceCall(a, None, obstacles, options, req.max_distance)


_CODES = {
    "sphere": sh.S_SPHERE,
    "box": sh.S_BOX,
    "cylinder": sh.S_CYLINDER,
    "cone": sh.S_CONE,
    "capsule": sh.S_CAPSULE,
    "convex": sh.S_HULL,
    "polygon": sh.S_POLYGON,
    "circle": sh.S_CIRCLE,
}
_RADIUS = [sh.S_SPHERE, sh.S_CYLINDER, sh.S_CONE, sh.S_CAPSULE, sh.S_CIRCLE]
_HALF_LENGTH = [sh.S_CYLINDER, sh.S_CONE, sh.S_CAPSULE]
_shape, _kind, _position, _quat = (
    itemgetter(k) for k in ("shape", "kind", "position", "quat_xyzw")
)
_linear, _margin, _vertices = (itemgetter(k) for k in ("linear", "margin", "vertices"))


def _pick(items: Sequence[Any], index: np.ndarray) -> list[Any]:
    return list(map(items.__getitem__, index.tolist()))


def _floats(items: Any, count: int) -> np.ndarray:
    return np.fromiter(items, dtype=np.float64, count=count)


def _ragged(lists: list[Sequence[float]], lengths: np.ndarray, width: int) -> np.ndarray:
    """Rows of up to ``width`` numbers -> an (n, width) array, short rows padded with 0."""
    n = len(lists)
    flat = _floats(chain.from_iterable(lists), int(lengths.sum()))
    if flat.size == n * width:
        return flat.reshape(n, width)
    out = np.zeros((n, width))
    starts = np.cumsum(lengths) - lengths
    rows = np.repeat(np.arange(n), lengths)
    out[rows, np.arange(flat.size) - np.repeat(starts, lengths)] = flat
    return out


def distance_obstacles_to_core(obstacles: Sequence[wire.Body]) -> g.Obstacles:
    """A scene's wire bodies -> ``core.geometry.Obstacles``, as columns in one pass.

    Each field is read once over all bodies by C-level iteration (``map`` over the models'
    ``__dict__``), poses and sizes land in numpy arrays (bodies of one kind share one layout of
    parameters), and ``core.geometry.pack_bodies`` packs every row in one kernel call. The rows,
    hence the results, are those of ``distance_body_to_core`` body by body, bit for bit; errors
    are the same too (``loc`` ``("obstacles", i, ...)``, the message naming ``obstacles[i]``).
    """
    n = len(obstacles)
    bodies = list(map(vars, obstacles))
    shapes = list(map(vars, map(_shape, bodies)))
    codes = np.fromiter(map(_CODES.__getitem__, map(_kind, shapes)), dtype=np.int64, count=n)
    kinds = np.bincount(codes, minlength=len(_CODES))
    params = np.zeros((n, 4))
    for j, name, users in ((0, "radius", _RADIUS), (1, "half_length", _HALF_LENGTH)):
        if kinds[users].any():  # read only the fields some body of the scene has
            params[:, j] = _floats(map(dict.get, shapes, repeat(name), repeat(0.0)), n)
    if kinds[sh.S_BOX]:
        boxes = np.flatnonzero(codes == sh.S_BOX)
        extents = map(
            itemgetter("half_extents"), shapes if boxes.size == n else _pick(shapes, boxes)
        )
        params[boxes, :3] = _floats(chain.from_iterable(extents), 3 * boxes.size).reshape(-1, 3)
    positions = list(map(_position, bodies))
    lengths = np.fromiter(map(len, positions), dtype=np.int64, count=n)
    pos = _ragged(positions, lengths, 3)  # [x, y] means z = 0
    quats = _floats(chain.from_iterable(map(_quat, bodies)), 4 * n).reshape(n, 4)
    margins = _floats(map(_margin, shapes), n)
    linears = list(map(_linear, bodies))
    has_linear = np.fromiter(map(is_not, linears, repeat(None)), dtype=np.bool_, count=n)
    linear = None
    if has_linear.any():
        linear = np.zeros((n, 3, 3))
        mapped = np.flatnonzero(has_linear)
        linear[mapped] = np.array(_pick(linears, mapped), dtype=np.float64)
    counts, vertices = _scene_vertices(shapes, codes)
    try:
        return g.pack_bodies(
            codes, params, pos, quats, linear=linear, has_linear=has_linear, margins=margins,
            vertices=vertices, vertex_counts=counts,
        )  # fmt: skip
    except InvalidInput as err:  # loc (i, ...), message "[i]...": put the field in front
        raise type(err)(f"obstacles{err.message}", loc=("obstacles", *err.loc)) from None


def _scene_vertices(shapes: list[dict[str, Any]], codes: np.ndarray) -> tuple[np.ndarray, Any]:
    """Vertex counts (n,) and the hulls' and polygons' vertices, body after body, (N, 3)."""
    counts = np.zeros(len(shapes), dtype=np.int64)
    with_vertices = np.flatnonzero((codes == sh.S_HULL) | (codes == sh.S_POLYGON))
    if not with_vertices.size:
        return counts, None
    lists = list(map(_vertices, _pick(shapes, with_vertices)))
    counts[with_vertices] = np.fromiter(map(len, lists), dtype=np.int64, count=len(lists))
    offsets = np.cumsum(counts) - counts
    out = np.zeros((int(counts.sum()), 3))
    for code, width in ((sh.S_HULL, 3), (sh.S_POLYGON, 2)):  # points [x, y, z] or [x, y]
        group = np.flatnonzero(codes[with_vertices] == code)
        if not group.size:
            continue
        c = counts[with_vertices[group]]
        flat = chain.from_iterable(chain.from_iterable(_pick(lists, group)))
        points = _floats(flat, width * int(c.sum())).reshape(-1, width)
        at = np.repeat(offsets[with_vertices[group]] - (np.cumsum(c) - c), c)
        out[at + np.arange(points.shape[0]), :width] = points
    return counts, out


def distance_result_fields(result: Any) -> dict[str, Any]:
    """``core.geometry.DistanceResult`` -> the wire's result fields (plain floats and lists).

    Core's results are finite in every regime (best estimates when not converged), so they
    encode as JSON.
    """
    return {
        "distance": result.distance,
        "colliding": result.colliding,
        "penetration_depth": result.penetration_depth,
        "witness_a": result.witness_a.tolist(),
        "witness_b": result.witness_b.tolist(),
        "normal": result.normal.tolist(),
        "iterations": result.iterations,
        "status": result.status,
    }


def distance_pair_response(result: Any) -> dict[str, Any]:
    """A pair's ``DistanceResult`` -> the pair response's fields (at the top level), a mapping
    in the shape of ``schemas.distance.DistancePairResponse`` that the service encodes as is."""
    return distance_result_fields(result)


def _scene_item(index, distance, colliding, depth, witness_a, witness_b, normal, iterations,
                status):  # fmt: skip
    """One entry of a scene response's ``results``: ``schemas.distance.SceneItem``'s fields, in
    its order (tests/api/test_distance_scene_arrays.py checks the two agree). A dict display is
    the cheapest way to build 10,000 of them (a third of ``dict(zip(keys, row))``)."""
    return {
        "index": index,
        "distance": distance,
        "colliding": colliding,
        "penetration_depth": depth,
        "witness_a": witness_a,
        "witness_b": witness_b,
        "normal": normal,
        "iterations": iterations,
        "status": status,
    }


def distance_scene_response(scene: g.SceneResult) -> dict[str, Any]:
    """``core.geometry.SceneResult`` -> the scene response's fields, from its columns.

    Each column becomes a list in one ``tolist`` and the items are built from them by ``map``,
    so no pydantic model is built per item: the service encodes the mapping (orjson) in the
    shape of ``schemas.distance.DistanceSceneResponse``, which documents it
    (tests/api/test_fuzz.py checks the two agree). Core's results are finite in every regime,
    so they encode as JSON.
    """
    c = scene.columns()
    results = map(
        _scene_item,
        c.index.tolist(),
        c.distance.tolist(),
        c.colliding.tolist(),
        c.penetration_depth.tolist(),
        c.witness_a.tolist(),
        c.witness_b.tolist(),
        c.normal.tolist(),
        c.iterations.tolist(),
        c.status.tolist(),
    )
    return {"results": list(results), "nearest": scene.nearest, "min_distance": scene.min_distance}


# ---------------------------------------------------------------------------- cycle-time


def storage_policy(body: CycleTimeRequest) -> StoragePolicy:
    """The request's storage policy; its fields must match ``storage`` (a 422 naming the field
    that does not)."""
    if body.classes is not None and body.storage != "class":
        raise InvalidInput(
            f"classes are given but storage is {body.storage!r}: set storage: 'class' "
            "or leave classes out",
            loc=("classes",),
        )
    if body.turnover_skew is not None and body.storage != "turnover":
        raise InvalidInput(
            f"turnover_skew = {body.turnover_skew} is given but storage is {body.storage!r}: "
            "set storage: 'turnover' or leave turnover_skew out",
            loc=("turnover_skew",),
        )
    if body.storage == "class":
        if not body.classes:
            raise InvalidInput("storage 'class' needs classes (at least one)", loc=("classes",))
        return ClassBasedStorage(
            tuple(StorageClass(c.name, c.space_share, c.request_share) for c in body.classes)
        )
    if body.storage == "turnover":
        if body.turnover_skew is None:
            raise InvalidInput(
                "storage 'turnover' needs turnover_skew (s in G(x) = x^s, e.g. 0.139 for "
                "20 % of the space taking 80 % of the requests)",
                loc=("turnover_skew",),
            )
        return TurnoverStorage(body.turnover_skew)
    return RandomStorage()
