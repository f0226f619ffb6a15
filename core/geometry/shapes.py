"""Convex shapes in their local frame: plain data, validated on construction.

Units and frames: see ``core.conventions`` (SI, half sizes, symmetry axis along local +z, cone
base at ``z = -half_length``, planar shapes in the local ``z = 0`` plane).

Each shape is a frozen dataclass that says exactly what its fields say (no hidden margin: a
rounded shape is ``Body(..., margin=r)``). Its support map, ``support(direction) -> point``, is
``argmax_{p in shape} p·d`` in the local frame (coal's phrasing in ``support_functions.h``).

The compiled kernels (``core.geometry._kernels``) read a packed form of each shape: an integer
code, up to four float parameters and, for hulls and polygons, a C-contiguous ``(N, 3)`` vertex
array. The packing is computed once in ``__post_init__`` and cached on the instance, so that the
per-query cost from Python stays small.

=============  =====================================  =========================================
class          fields                                 the set of points
=============  =====================================  =========================================
``Sphere``     ``radius``                             ``|p| <= radius``
``Box``        ``half_extents`` (3,)                  ``|p_i| <= half_extents_i``
``Cylinder``   ``radius``, ``half_length``            ``x²+y² <= r², |z| <= half_length``
``Cone``       ``radius``, ``half_length``            base disk at ``z = -h``, apex ``(0,0,h)``
``Capsule``    ``radius``, ``half_length`` (>= 0)     points within ``radius`` of the segment
                                                      ``(0,0,-h)-(0,0,h)``; ``h = 0``: a sphere
``ConvexHull`` ``vertices`` (N, 3), 1 <= N <= 10,000  convex hull of the points (duplicates,
                                                      collinear, coplanar, one point: all allowed)
``Polygon``    ``vertices`` (N, 2), 1 <= N <= 10,000  convex hull of the points in ``z = 0``
``Circle``     ``radius``                             disk ``x²+y² <= r²`` in ``z = 0``
=============  =====================================  =========================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core import conventions as cv
from core.errors import InvalidInput

# Shape codes read by the kernels (``_kernels.S_*`` mirror these).
S_SPHERE: Final = 0
S_BOX: Final = 1
S_CYLINDER: Final = 2
S_CONE: Final = 3
S_CAPSULE: Final = 4
S_HULL: Final = 5
S_POLYGON: Final = 6
S_CIRCLE: Final = 7

# Private arrays handed to the kernels stay writeable: numba compiles a separate signature for
# read-only arrays, and one signature per kernel keeps warm-up short.
_NO_VERTICES: Final = np.zeros((0, 3), dtype=np.float64)
_ROW: Final = 32  # == _kernels.ROW (checked in tests)


def _length(name: str, value: object, *, allow_zero: bool = False) -> float:
    """Validate a size [m]: finite, > 0 (or >= 0), <= ``MAX_LENGTH``; return it as a float."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidInput(f"{name} must be a number [m], got {value!r}", loc=(name,)) from None
    bound = ">= 0" if allow_zero else "> 0"
    ok = (x >= 0.0 if allow_zero else x > 0.0) and x <= cv.MAX_LENGTH
    if not ok:  # written so that NaN fails too
        raise InvalidInput(
            f"{name} must be finite, {bound} and <= {cv.MAX_LENGTH:g} m, got {x!r}", loc=(name,)
        )
    return x


def _vertex_array(value: ArrayLike, dim: int) -> NDArray[np.float64]:
    """Validate an ``(N, dim)`` vertex list: 1 <= N <= MAX_VERTICES, finite, bounded."""
    try:
        v = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInput(
            f"vertices must be an array of shape (N, {dim}) of numbers [m]", loc=("vertices",)
        ) from None
    if v.ndim != 2 or v.shape[1] != dim:
        raise InvalidInput(
            f"vertices must have shape (N, {dim}), got shape {v.shape}", loc=("vertices",)
        )
    n = v.shape[0]
    if not 1 <= n <= cv.MAX_VERTICES:
        raise InvalidInput(
            f"vertices must hold 1 to {cv.MAX_VERTICES} points, got {n}", loc=("vertices",)
        )
    bad = ~(np.abs(v) <= cv.MAX_LENGTH)  # NaN fails the comparison
    if bad.any():
        i, j = (int(k) for k in np.argwhere(bad)[0])
        raise InvalidInput(
            f"vertices[{i}][{j}] must be finite with |x| <= {cv.MAX_LENGTH:g} m, got {v[i, j]!r}",
            loc=("vertices", i, j),
        )
    v.setflags(write=False)
    return v


class _Packed:
    """Mixin: the packed form read by the kernels (set once in ``__post_init__``)."""

    _code: ClassVar[int]

    def _pack(self, params: tuple[float, ...], vertices: NDArray[np.float64]) -> None:
        p = np.zeros(4, dtype=np.float64)
        p[: len(params)] = params
        object.__setattr__(self, "_params", p)
        object.__setattr__(self, "_verts", vertices)
        # the first entries of a packed body row (``_kernels``): code, parameters, vertex count
        template = np.zeros(_ROW, dtype=np.float64)
        template[0] = self._code
        template[2:6] = p
        template[6] = vertices.shape[0]
        object.__setattr__(self, "_template", template)
        object.__setattr__(self, "_has_vertices", vertices.shape[0] > 0)
        # what ``Body`` reads, in one attribute: the template and the vertices (None if none)
        object.__setattr__(self, "_pk", (template, vertices if vertices.shape[0] > 0 else None))

    def support(self, direction: ArrayLike) -> NDArray[np.float64]:
        """Support point in the local frame: ``argmax_{p in shape} p·direction``.

        Parameters
        ----------
        direction : ndarray, shape (3,)
            Any non-zero vector (its length does not matter); local frame.

        Returns
        -------
        ndarray, shape (3,), [m]
            A point of the shape with the largest projection on ``direction``.
        """
        from core.geometry import _kernels

        d = np.ascontiguousarray(direction, dtype=np.float64)
        if d.shape != (3,):
            raise InvalidInput(f"direction must have shape (3,), got {d.shape}", loc=("direction",))
        return _kernels.shape_support(self._code, self._params, self._verts, d)  # type: ignore[attr-defined]


@dataclass(frozen=True, eq=False)
class Sphere(_Packed):
    """A ball of ``radius`` [m] centred at the local origin."""

    radius: float
    _code: ClassVar[int] = S_SPHERE

    def __post_init__(self) -> None:
        r = _length("radius", self.radius)
        object.__setattr__(self, "radius", r)
        self._pack((r,), _NO_VERTICES)


@dataclass(frozen=True, eq=False)
class Box(_Packed):
    """A box centred at the local origin; ``half_extents`` [m], shape (3,), each > 0."""

    half_extents: NDArray[np.float64]
    _code: ClassVar[int] = S_BOX

    def __post_init__(self) -> None:
        try:
            h = np.array(self.half_extents, dtype=np.float64)
        except (TypeError, ValueError):
            raise InvalidInput(
                "half_extents must be 3 numbers [m]", loc=("half_extents",)
            ) from None
        if h.shape != (3,):
            raise InvalidInput(
                f"half_extents must have shape (3,), got {h.shape}", loc=("half_extents",)
            )
        for i in range(3):
            try:
                _length("half_extents", h[i])
            except InvalidInput as e:
                raise InvalidInput(
                    e.message.replace("half_extents", f"half_extents[{i}]"),
                    loc=("half_extents", i),
                ) from None
        h.setflags(write=False)
        object.__setattr__(self, "half_extents", h)
        self._pack((h[0], h[1], h[2]), _NO_VERTICES)


@dataclass(frozen=True, eq=False)
class Cylinder(_Packed):
    """A solid cylinder along local z: ``radius`` > 0, ``half_length`` > 0 [m]."""

    radius: float
    half_length: float
    _code: ClassVar[int] = S_CYLINDER

    def __post_init__(self) -> None:
        r = _length("radius", self.radius)
        h = _length("half_length", self.half_length)
        object.__setattr__(self, "radius", r)
        object.__setattr__(self, "half_length", h)
        self._pack((r, h), _NO_VERTICES)


@dataclass(frozen=True, eq=False)
class Cone(_Packed):
    """A solid cone along local z: base disk of ``radius`` at ``z = -half_length``, apex at
    ``z = +half_length`` (both > 0, [m])."""

    radius: float
    half_length: float
    _code: ClassVar[int] = S_CONE

    def __post_init__(self) -> None:
        r = _length("radius", self.radius)
        h = _length("half_length", self.half_length)
        object.__setattr__(self, "radius", r)
        object.__setattr__(self, "half_length", h)
        self._pack((r, h), _NO_VERTICES)


@dataclass(frozen=True, eq=False)
class Capsule(_Packed):
    """Points within ``radius`` (> 0) of the segment ``(0,0,-h)-(0,0,h)``, ``h = half_length``
    (>= 0; 0 gives a sphere) [m]. ``half_length`` excludes the caps (see ``core.conventions``)."""

    radius: float
    half_length: float
    _code: ClassVar[int] = S_CAPSULE

    def __post_init__(self) -> None:
        r = _length("radius", self.radius)
        h = _length("half_length", self.half_length, allow_zero=True)
        object.__setattr__(self, "radius", r)
        object.__setattr__(self, "half_length", h)
        self._pack((r, h), _NO_VERTICES)


@dataclass(frozen=True, eq=False)
class ConvexHull(_Packed):
    """The convex hull of ``vertices`` [m], shape (N, 3), 1 <= N <= 10,000.

    Any point set is allowed: duplicates, collinear or coplanar points, a single point (the hull
    is then a polygon, a segment or a point, and distances to it are still exact). The support
    map scans all vertices, so large hulls cost O(N) per support call.
    """

    vertices: NDArray[np.float64]
    _code: ClassVar[int] = S_HULL

    def __post_init__(self) -> None:
        v = _vertex_array(self.vertices, 3)
        object.__setattr__(self, "vertices", v)
        self._pack((), np.array(v, dtype=np.float64, order="C"))


@dataclass(frozen=True, eq=False)
class Polygon(_Packed):
    """The convex hull of 2D ``vertices`` [m], shape (N, 2), placed in the local ``z = 0`` plane.

    Order and convexity of the input do not matter (the hull is taken, as for ``ConvexHull``).
    A polygon is flat: two overlapping coplanar polygons have penetration depth 0.
    """

    vertices: NDArray[np.float64]
    _code: ClassVar[int] = S_POLYGON

    def __post_init__(self) -> None:
        v = _vertex_array(self.vertices, 2)
        object.__setattr__(self, "vertices", v)
        v3 = np.zeros((v.shape[0], 3), dtype=np.float64)
        v3[:, :2] = v
        self._pack((), v3)


@dataclass(frozen=True, eq=False)
class Circle(_Packed):
    """A disk of ``radius`` [m] (> 0) in the local ``z = 0`` plane, centred at the origin."""

    radius: float
    _code: ClassVar[int] = S_CIRCLE

    def __post_init__(self) -> None:
        r = _length("radius", self.radius)
        object.__setattr__(self, "radius", r)
        self._pack((r,), _NO_VERTICES)


#: Any shape accepted by ``Body``.
Shape = Sphere | Box | Cylinder | Cone | Capsule | ConvexHull | Polygon | Circle


def bounding_radius(shape: Shape) -> float:
    """Radius of the smallest origin-centred ball containing ``shape`` [m]."""
    if isinstance(shape, Sphere | Circle):
        return shape.radius
    if isinstance(shape, Box):
        return float(np.linalg.norm(shape.half_extents))
    if isinstance(shape, Cylinder | Cone):
        return math.hypot(shape.radius, shape.half_length)
    if isinstance(shape, Capsule):
        return shape.radius + shape.half_length
    return float(np.sqrt((shape._verts**2).sum(axis=1).max()))  # type: ignore[attr-defined]


__all__ = [
    "Box",
    "Capsule",
    "Circle",
    "Cone",
    "ConvexHull",
    "Cylinder",
    "Polygon",
    "Shape",
    "Sphere",
    "bounding_radius",
]
