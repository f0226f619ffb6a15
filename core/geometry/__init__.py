"""Convex geometry: shapes, posed bodies, GJK distance, EPA penetration, scene queries.

Units and frames: see ``core.conventions``. Algorithms and result semantics:
``core.geometry.gjk`` (module docstring). Kernels are compiled with numba (``cache=True``);
call :func:`warmup` once at start-up.
"""

from core.geometry.body import Body
from core.geometry.gjk import DEFAULT_MAX_ITERATIONS, DEFAULT_TOLERANCE, DistanceResult, distance
from core.geometry.packing import pack_bodies
from core.geometry.scene import Obstacles, SceneColumns, SceneResult, scene_distance
from core.geometry.shapes import (
    Box,
    Capsule,
    Circle,
    Cone,
    ConvexHull,
    Cylinder,
    Polygon,
    Shape,
    Sphere,
)
from core.geometry.warmup import warmup

__all__ = [
    "DEFAULT_MAX_ITERATIONS",
    "DEFAULT_TOLERANCE",
    "Body",
    "Box",
    "Capsule",
    "Circle",
    "Cone",
    "ConvexHull",
    "Cylinder",
    "DistanceResult",
    "Obstacles",
    "Polygon",
    "SceneColumns",
    "SceneResult",
    "Shape",
    "Sphere",
    "distance",
    "pack_bodies",
    "scene_distance",
    "warmup",
]
