"""Wire contract of ``POST /distance`` (SPEC §6): convex bodies in, GJK/EPA results out.

Units and conventions: see ``core.conventions`` (SI, +z up, ``quat_xyzw`` scalar-last, half sizes
along local +z, cone base at ``-half_length``, planar shapes in the local z = 0 plane, distances
unsigned with the penetration depth its own field, ``normal`` from a to b).

Validation here is declarative (bounded finite types, list lengths), so pydantic-core checks
10,000 obstacles without calling Python per item. What the schema cannot state (a zero
quaternion, a singular ``linear`` map, a degenerate hull) is checked when the bodies are mapped
to ``core`` (``service.mappers``, vectorised over obstacles) and raised as ``InvalidInput``: a
422 with the body's path in ``loc``, e.g. ``["body", "obstacles", 3, "linear"]``.

Polygons: like ``convex``, a ``polygon`` is the convex hull of its vertices (1 to 10,000 points,
in any order, duplicates and collinear points allowed), so 1 or 2 distinct points make a point
or a segment in the plane; whatever ``core`` cannot use is a 422 naming the field.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import ConfigDict, Field, model_validator

from core import conventions as cv
from schemas.common import (
    Coordinate,
    Count,
    FiniteFloat,
    Flag,
    Length,
    NonNegativeLength,
    RecordedResponse,
    RequestModel,
    ResponseModel,
)

#: [m] the GJK tolerance accepted on the wire (absolute, compared with the duality gap).
MIN_TOLERANCE = 1e-12
MAX_TOLERANCE = 1.0
#: Iteration cap accepted on the wire (GJK and EPA each).
MAX_ITERATIONS = 10_000
#: core.geometry's defaults, restated so the wire contract does not import the kernels
#: (tests/api/test_distance.py checks they match).
DEFAULT_TOLERANCE = 1e-9
DEFAULT_MAX_ITERATIONS = 128
#: Smallest quaternion norm accepted before normalisation (a zero quaternion has no rotation).
MIN_QUAT_NORM = 1e-9

Margin = Annotated[
    NonNegativeLength,
    Field(description="[m] inflate the shape by this radius (a rounded shape); default 0"),
]
Point3 = tuple[Coordinate, Coordinate, Coordinate]
Point2 = tuple[Coordinate, Coordinate]
#: A quaternion component: any finite scale is accepted, the quaternion is normalised.
QuatComponent = Annotated[
    float, Field(strict=True, allow_inf_nan=False, ge=-cv.MAX_LENGTH, le=cv.MAX_LENGTH)
]
#: An entry of the 3x3 ``linear`` map (dimensionless).
LinearEntry = Annotated[
    float, Field(strict=True, allow_inf_nan=False, ge=-cv.MAX_LENGTH, le=cv.MAX_LENGTH)
]


# ---- shapes: a discriminated union on `kind` -------------------------------------------------


class SphereShape(RequestModel):
    """A ball of ``radius`` centred at the local origin."""

    kind: Literal["sphere"]
    radius: Length = Field(description="[m] radius, > 0")
    margin: Margin = 0.0


class BoxShape(RequestModel):
    """A box centred at the local origin, sides along the local axes."""

    kind: Literal["box"]
    half_extents: tuple[Length, Length, Length] = Field(
        description="[m] half sizes along local x, y, z, each > 0", examples=[[0.5, 0.5, 0.5]]
    )
    margin: Margin = 0.0


class CylinderShape(RequestModel):
    """A solid cylinder along local z, from ``-half_length`` to ``+half_length``."""

    kind: Literal["cylinder"]
    radius: Length = Field(description="[m] radius, > 0")
    half_length: Length = Field(description="[m] half its length along local z, > 0")
    margin: Margin = 0.0


class ConeShape(RequestModel):
    """A solid cone along local z: base disk at ``-half_length``, apex at ``+half_length``."""

    kind: Literal["cone"]
    radius: Length = Field(description="[m] base radius, > 0")
    half_length: Length = Field(description="[m] half its height along local z, > 0")
    margin: Margin = 0.0


class CapsuleShape(RequestModel):
    """A segment from ``(0, 0, -half_length)`` to ``(0, 0, +half_length)`` swept by a ball."""

    kind: Literal["capsule"]
    radius: Length = Field(description="[m] radius of the swept ball, > 0")
    half_length: NonNegativeLength = Field(
        description="[m] half the inner segment (the caps add radius beyond it); 0 is a sphere"
    )
    margin: Margin = 0.0


class ConvexShape(RequestModel):
    """The convex hull of 1 to 10,000 points in the local frame."""

    kind: Literal["convex"]
    vertices: list[Point3] = Field(
        min_length=1,
        max_length=cv.MAX_VERTICES,
        description="[m] points [x, y, z] (local frame); duplicates, collinear and coplanar "
        "points allowed: the shape is their convex hull",
        examples=[[[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]],
    )
    margin: Margin = 0.0


class PolygonShape(RequestModel):
    """A convex polygon in the local z = 0 plane: the convex hull of its vertices."""

    kind: Literal["polygon"]
    vertices: list[Point2] = Field(
        min_length=1,
        max_length=cv.MAX_VERTICES,
        description="[m] points [x, y] in the local z = 0 plane; the shape is their convex hull",
        examples=[[[0, 0], [1, 0], [0, 1]]],
    )
    margin: Margin = 0.0


class CircleShape(RequestModel):
    """A disk of ``radius`` in the local z = 0 plane, centred at the local origin."""

    kind: Literal["circle"]
    radius: Length = Field(description="[m] radius, > 0")
    margin: Margin = 0.0


Shape = Annotated[
    SphereShape
    | BoxShape
    | CylinderShape
    | ConeShape
    | CapsuleShape
    | ConvexShape
    | PolygonShape
    | CircleShape,
    Field(discriminator="kind"),
]


class Body(RequestModel):
    """A shape placed in the world: ``p_world = R(quat_xyzw) @ (linear @ p_local) + position``."""

    shape: Shape
    position: list[Coordinate] = Field(
        min_length=2,
        max_length=3,
        description="[m] origin of the shape's local frame in the world, [x, y, z]; "
        "[x, y] means z = 0",
        examples=[[0.0, 0.0, 0.0]],
    )
    quat_xyzw: tuple[QuatComponent, QuatComponent, QuatComponent, QuatComponent] = Field(
        default=(0.0, 0.0, 0.0, 1.0),
        description="orientation, scalar last (x, y, z, w); normalised on input; a zero "
        f"quaternion (norm < {MIN_QUAT_NORM:g}) is rejected. Default: identity",
    )
    linear: (
        tuple[
            tuple[LinearEntry, LinearEntry, LinearEntry],
            tuple[LinearEntry, LinearEntry, LinearEntry],
            tuple[LinearEntry, LinearEntry, LinearEntry],
        ]
        | None
    ) = Field(
        default=None,
        description="optional 3x3 matrix (rows) applied in the local frame before the rotation: "
        "the shape's image under an affine map (seed §1); must be invertible",
    )


# ---- request -------------------------------------------------------------------------------

_PAIR_EXAMPLE = {
    "a": {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0.0, 0.0, 0.0]},
    "b": {
        "shape": {"kind": "box", "half_extents": [0.5, 0.5, 0.5]},
        "position": [2.0, 0.0, 0.0],
        "quat_xyzw": [0.0, 0.0, 0.3826834, 0.9238795],
    },
}
_SCENE_EXAMPLE = {
    "a": {"shape": {"kind": "capsule", "radius": 0.2, "half_length": 0.5}, "position": [0, 0, 1]},
    "obstacles": [
        {"shape": {"kind": "box", "half_extents": [1, 1, 1]}, "position": [3, 0, 1]},
        {"shape": {"kind": "cylinder", "radius": 0.3, "half_length": 1}, "position": [0, 2, 1]},
        {"shape": {"kind": "polygon", "vertices": [[0, 0], [4, 0], [0, 4]]}, "position": [-2, -2]},
    ],
    "max_distance": 2.0,
}


class DistanceRequest(RequestModel):
    """Body ``a`` against one body ``b`` (a pair) or against ``obstacles`` (a scene)."""

    model_config = ConfigDict(json_schema_extra={"examples": [_PAIR_EXAMPLE, _SCENE_EXAMPLE]})

    a: Body
    b: Body | None = Field(default=None, description="the other body (a pair query)")
    obstacles: list[Body] | None = Field(
        default=None,
        min_length=1,
        max_length=cv.MAX_OBSTACLES,
        description="a scene: a against each of these bodies (1 to 10,000); give this or b",
    )
    penetration: Flag = Field(
        default=True,
        description="when bodies overlap, compute the penetration depth and the direction of "
        "least translation (EPA); false: overlap reports only colliding and distance 0",
    )
    tolerance: FiniteFloat | None = Field(
        default=None,
        ge=MIN_TOLERANCE,
        le=MAX_TOLERANCE,
        description=f"[m] absolute GJK/EPA stopping tolerance, {MIN_TOLERANCE:g} to "
        f"{MAX_TOLERANCE:g}; default {DEFAULT_TOLERANCE:g} (core.geometry.DEFAULT_TOLERANCE)",
    )
    max_iterations: Count | None = Field(
        default=None,
        ge=1,
        le=MAX_ITERATIONS,
        description=f"iteration cap of GJK and of EPA, 1 to {MAX_ITERATIONS}; reaching it is "
        f"reported as status 'max_iterations', not an error. Default {DEFAULT_MAX_ITERATIONS}",
    )
    max_distance: NonNegativeLength | None = Field(
        default=None,
        description="[m] scene only: list only the obstacles within this distance of a "
        "(nearest and min_distance still cover all obstacles)",
    )

    @model_validator(mode="after")
    def _pair_or_scene(self) -> DistanceRequest:
        if (self.b is None) == (self.obstacles is None):
            got = "both" if self.b is not None else "neither"
            raise ValueError(
                f"give exactly one of 'b' (a pair query) or 'obstacles' (a scene query); got {got}"
            )
        if self.b is not None and self.max_distance is not None:
            raise ValueError(
                f"'max_distance' = {self.max_distance} applies to a scene ('obstacles'); "
                "a pair query with 'b' does not take it"
            )
        return self


# ---- responses -----------------------------------------------------------------------------

Vector3 = tuple[float, float, float]


class PairResult(ResponseModel):
    """GJK/EPA result for one pair (world frame; see ``core.conventions``).

    Regimes: apart (``distance`` > 0, ``colliding`` false, ``penetration_depth`` 0, witnesses
    the closest points, ``normal`` = (witness_b - witness_a) / distance); touching or
    overlapping (``distance`` 0, ``colliding`` true; with ``penetration`` the depth and the
    direction of least translation from EPA, the witnesses the deepest points of each body;
    without it, depth 0). ``status`` says whether the iteration converged.
    """

    distance: float = Field(description="[m] unsigned distance, >= 0; 0 when touching/overlapping")
    colliding: bool = Field(description="true when the bodies touch or overlap (distance 0)")
    penetration_depth: float = Field(
        description="[m] overlap depth along normal (EPA); 0 when apart or penetration=false"
    )
    witness_a: Vector3 = Field(description="[m] point on a's surface (world frame)")
    witness_b: Vector3 = Field(description="[m] point on b's surface (world frame)")
    normal: Vector3 = Field(
        description="unit vector from a to b: the direction that separates them fastest"
    )
    iterations: int = Field(description="GJK (plus EPA) iterations used")
    status: str = Field(
        description="'converged', or why not (e.g. 'max_iterations'); never an HTTP error"
    )


class DistancePairResponse(PairResult, RecordedResponse):
    """Response to a pair query: the result at the top level, plus the recording fields."""


class _Indexed(ResponseModel):
    index: int = Field(description="position of the obstacle in the request's 'obstacles'")


class SceneItem(PairResult, _Indexed):
    """The result of ``a`` against one obstacle (``index`` first, then the result fields)."""


class DistanceSceneResponse(RecordedResponse):
    """Response to a scene query."""

    results: list[SceneItem] = Field(
        description="one entry per obstacle in input order, or only those within max_distance"
    )
    nearest: int = Field(
        description="index of the nearest obstacle (over all obstacles); among colliding ones, "
        "the deepest"
    )
    min_distance: float = Field(description="[m] distance to the nearest obstacle (exact)")


DistanceResponse = DistancePairResponse | DistanceSceneResponse
