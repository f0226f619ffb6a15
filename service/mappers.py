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


def distance_shape_to_core(shape: wire.Shape) -> Any:
    """One wire shape -> the core shape of its ``kind`` (half sizes on both sides)."""
    from core import geometry as g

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


def distance_body_to_core(body: wire.Body, loc: tuple[str | int, ...]) -> Any:
    """One wire body -> ``core.geometry.Body``; core's errors come back with ``loc`` prefixed.

    Parameters
    ----------
    body : schemas.distance.Body
    loc : tuple
        Path of this body in the request, e.g. ``("obstacles", 3)``.

    Raises
    ------
    core.errors.InvalidInput
        A zero quaternion, a singular ``linear``, a shape core cannot use; ``loc`` is the full
        path, e.g. ``("obstacles", 3, "linear")``.
    """
    from core import geometry as g

    try:
        shape = distance_shape_to_core(body.shape)
    except InvalidInput as err:
        raise _prefixed(err, (*loc, "shape")) from None
    try:
        return g.Body(
            shape,
            np.array(body.position, dtype=np.float64),  # [x, y] means z = 0 (core's rule too)
            np.array(body.quat_xyzw, dtype=np.float64),
            None if body.linear is None else np.array(body.linear, dtype=np.float64),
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
    obstacles = [
        distance_body_to_core(ob, ("obstacles", i)) for i, ob in enumerate(req.obstacles or ())
    ]
    return DistanceCall(a, None, obstacles, options, req.max_distance)


def _vec(v: Any) -> tuple[float, float, float]:
    x, y, z = (float(c) for c in v)
    return (x, y, z)


def distance_result_fields(result: Any) -> dict[str, Any]:
    """``core.geometry.DistanceResult`` -> the wire's result fields (plain floats and tuples)."""
    return {
        "distance": float(result.distance),
        "colliding": bool(result.colliding),
        "penetration_depth": float(result.penetration_depth),
        "witness_a": _vec(result.witness_a),
        "witness_b": _vec(result.witness_b),
        "normal": _vec(result.normal),
        "iterations": int(result.iterations),
        "status": str(result.status),
    }


def distance_pair_response(result: Any) -> wire.DistancePairResponse:
    """A pair's ``DistanceResult`` -> the pair response (result fields at the top level)."""
    return wire.DistancePairResponse(**distance_result_fields(result))


def distance_scene_response(scene: Any) -> wire.DistanceSceneResponse:
    """``core.geometry.SceneResult`` -> the scene response (results keep their obstacle index)."""
    return wire.DistanceSceneResponse(
        results=[
            wire.SceneItem(index=int(i), **distance_result_fields(r)) for i, r in scene.results
        ],
        nearest=int(scene.nearest),
        min_distance=float(scene.min_distance),
    )
