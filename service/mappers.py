"""Wire <-> core conversions: the one place where ``schemas`` meet ``core`` (STYLE §1).

A change of wire format touches ``schemas`` and this module, never ``core``. Conventions are the
same on both sides (see ``core.conventions``); what changes here is the representation
(pydantic models and lists on the wire, frozen dataclasses and numpy arrays in core) and the
error paths: core reports ``loc`` relative to what it was given, and the mappers prefix the
field's path in the request body so that a 422 points at the exact field.

Sections, one per endpoint, each in clearly named functions:

- distance: ``distance_call`` (request -> core call), ``distance_response`` (core -> wire).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from core import geometry as g
from core.errors import InvalidInput
from schemas import distance as wire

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
        A cache of core shapes by :func:`_shape_key`, shared over one request: core shapes are
        immutable, and a scene of 10,000 obstacles (a rack of identical beams and uprights)
        often repeats a few sizes, so each is validated and packed once.

    Raises
    ------
    core.errors.InvalidInput
        A zero quaternion, a singular ``linear``, a shape core cannot use; ``loc`` is the full
        path, e.g. ``("obstacles", 3, "linear")``.
    """
    key = _shape_key(body.shape) if shapes is not None else None
    shape = shapes.get(key) if key is not None and shapes is not None else None
    if shape is None:
        try:
            shape = distance_shape_to_core(body.shape)
        except InvalidInput as err:
            raise _prefixed(err, (*loc, "shape")) from None
        if key is not None and shapes is not None:
            shapes[key] = shape
    try:
        return g.Body(
            shape,
            body.position,  # [x, y] means z = 0 (core's rule too)
            body.quat_xyzw,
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
    obstacles: list[Any] | None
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
    shapes: dict[tuple[Any, ...], Any] = {}
    obstacles = [
        distance_body_to_core(ob, ("obstacles", i), shapes)
        for i, ob in enumerate(req.obstacles or ())
    ]
    return DistanceCall(a, None, obstacles, options, req.max_distance)


def distance_result_fields(result: Any) -> dict[str, Any]:
    """``core.geometry.DistanceResult`` -> the wire's result fields (plain floats and lists).

    Core's results are finite in every regime (best estimates when not converged), so they
    encode as JSON; the response model validates them once more.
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


def distance_pair_response(result: Any) -> wire.DistancePairResponse:
    """A pair's ``DistanceResult`` -> the pair response (result fields at the top level)."""
    return wire.DistancePairResponse.model_validate(distance_result_fields(result))


def distance_scene_response(scene: Any) -> wire.DistanceSceneResponse:
    """``core.geometry.SceneResult`` -> the scene response (results keep their obstacle index).

    Validated in one pydantic-core call over plain dicts: for 10,000 results that is about
    twice as fast as building each item model from Python.
    """
    fields = distance_result_fields
    return wire.DistanceSceneResponse.model_validate(
        {
            "results": [{"index": i, **fields(r)} for i, r in scene.results],
            "nearest": scene.nearest,
            "min_distance": scene.min_distance,
        }
    )
