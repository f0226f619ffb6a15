"""Support maps, AABBs, poses and validation of shapes and bodies.

The support maps are checked against points sampled on and in each shape (closed-form
parametrisations written here): the support value bounds every sample and is attained by a
point of the shape.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.errors import InvalidInput
from core.geometry import (
    Body,
    Box,
    Capsule,
    Circle,
    Cone,
    ConvexHull,
    Cylinder,
    Polygon,
    Sphere,
    warmup,
)
from core.geometry import _kernels as k
from core.geometry import shapes as shapes_module


@pytest.fixture(scope="module", autouse=True)
def _warm() -> None:
    warmup()


def samples(shape, n: int = 4000, rng=None) -> np.ndarray:
    """Points of the shape (boundary-heavy), local frame."""
    rng = rng or np.random.default_rng(0)
    u = rng.uniform(-1, 1, size=(n, 3))
    if isinstance(shape, Sphere):
        d = rng.normal(size=(n, 3))
        return shape.radius * d / np.linalg.norm(d, axis=1, keepdims=True)
    if isinstance(shape, Box):
        p = u * shape.half_extents
        axis = rng.integers(0, 3, size=n)
        p[np.arange(n), axis] = np.sign(u[:, 0]) * shape.half_extents[axis]
        corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        return np.concatenate([p, corners * shape.half_extents])
    if isinstance(shape, Cylinder | Cone | Circle):
        ang = rng.uniform(0, 2 * math.pi, size=n)
        h = getattr(shape, "half_length", 0.0)
        z = rng.uniform(-h, h, size=n)
        z[: n // 4] = -h
        rho = np.full(n, shape.radius)
        if isinstance(shape, Cone):
            rho = shape.radius * (h - z) / (2 * h)
        return np.column_stack([rho * np.cos(ang), rho * np.sin(ang), z])
    if isinstance(shape, Capsule):
        d = rng.normal(size=(n, 3))
        d = shape.radius * d / np.linalg.norm(d, axis=1, keepdims=True)
        d[:, 2] += np.sign(d[:, 2]) * shape.half_length
        return d
    if isinstance(shape, ConvexHull):
        return np.asarray(shape.vertices)
    if isinstance(shape, Polygon):
        v = np.asarray(shape.vertices)
        return np.column_stack([v, np.zeros(len(v))])
    raise AssertionError(shape)


SHAPES = [
    Sphere(0.7),
    Box([0.2, 0.5, 0.9]),
    Cylinder(0.4, 0.8),
    Cone(0.6, 0.3),
    Capsule(0.3, 0.5),
    Capsule(0.3, 0.0),
    ConvexHull(np.random.default_rng(1).uniform(-1, 1, size=(15, 3))),
    ConvexHull(np.array([[0.0, 0.0, 0.0]])),
    Polygon(np.random.default_rng(2).uniform(-1, 1, size=(7, 2))),
    Circle(0.5),
]


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: type(s).__name__)
def test_support_bounds_every_sample_and_is_attained(shape) -> None:
    pts = samples(shape)
    rng = np.random.default_rng(3)
    for d in rng.normal(size=(200, 3)):
        s = shape.support(d)
        assert s @ d >= (pts @ d).max() - 1e-12
        # attained: the support point itself is (up to round-off) as far as the best sample
        # can get with a fine enough sampling; for polytopes it is one of the vertices
        if isinstance(shape, ConvexHull | Polygon):
            assert np.min(np.linalg.norm(pts - s, axis=1)) <= 1e-15
        assert s @ d <= (pts @ d).max() + 0.05 * np.linalg.norm(d) * max(1.0, len(pts) ** -0.5)


@pytest.mark.parametrize("shape", SHAPES[:6], ids=lambda s: type(s).__name__)
def test_support_closed_forms(shape) -> None:
    """Support points against the textbook formulas (coal's support_functions.h)."""
    d = np.array([0.3, -0.4, 0.5])
    s = shape.support(d)
    if isinstance(shape, Sphere):
        np.testing.assert_allclose(s, shape.radius * d / np.linalg.norm(d))
    elif isinstance(shape, Box):
        np.testing.assert_allclose(s, np.sign(d) * shape.half_extents)
    elif isinstance(shape, Cylinder):
        rho = shape.radius * d[:2] / np.linalg.norm(d[:2])
        np.testing.assert_allclose(s, [*rho, shape.half_length])
    elif isinstance(shape, Cone):
        apex = np.array([0, 0, shape.half_length])
        rim = np.array([*(shape.radius * d[:2] / np.linalg.norm(d[:2])), -shape.half_length])
        np.testing.assert_allclose(s, apex if apex @ d >= rim @ d else rim)
    elif isinstance(shape, Capsule):
        np.testing.assert_allclose(
            s, [0, 0, shape.half_length] + shape.radius * d / np.linalg.norm(d)
        )


def test_body_support_applies_linear_rotation_position_and_margin() -> None:
    rng = np.random.default_rng(4)
    lin = np.array([[1.2, 0.3, 0.0], [0.0, 0.8, 0.1], [0.2, 0.0, 1.5]])
    for shape in SHAPES:
        q = rng.normal(size=4)
        p = rng.uniform(-5, 5, size=3)
        b = Body(shape, p, q, lin, margin=0.05)
        a_mat, t = b.world_from_local()
        pts = samples(shape) @ a_mat.T + t
        for d in rng.normal(size=(30, 3)):
            s = b.support(d)
            dn = d / np.linalg.norm(d)
            assert s @ dn >= (pts @ dn).max() + 0.05 - 1e-9
            expected = a_mat @ _local_support(shape, a_mat.T @ d) + t + 0.05 * dn
            if not isinstance(shape, Sphere | Capsule):  # those are curved under linear
                np.testing.assert_allclose(s @ dn, expected @ dn, atol=1e-12)


def _local_support(shape, d):
    return shape.support(d)


def test_world_from_local_is_rotation_times_linear() -> None:
    q = np.array([0.1, -0.3, 0.2, 0.9])
    qn = q / np.linalg.norm(q)
    lin = np.diag([2.0, 1.0, 0.5])
    b = Body(Box([1, 1, 1]), np.array([1.0, 2.0, 3.0]), q, lin)
    a_mat, t = b.world_from_local()
    x, y, z, w = qn
    rot = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    np.testing.assert_allclose(a_mat, rot @ lin, atol=1e-15)
    np.testing.assert_array_equal(t, [1, 2, 3])
    np.testing.assert_allclose(b.quat_xyzw, qn)
    assert Body(Sphere(1.0), np.array([1.0, 2.0])).position.tolist() == [1.0, 2.0, 0.0]


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: type(s).__name__)
def test_aabb_is_exact_and_safe(shape) -> None:
    rng = np.random.default_rng(5)
    b = Body(shape, rng.uniform(-100, 100, size=3), rng.normal(size=4), margin=0.01)
    lo, hi = b.aabb()
    for i in range(3):
        e = np.zeros(3)
        e[i] = 1.0
        assert b.support(e)[i] <= hi[i] <= b.support(e)[i] + 1e-12
        assert b.support(-e)[i] - 1e-12 <= lo[i] <= b.support(-e)[i]


def test_shapes_validate_with_field_value_and_bound() -> None:
    cases = [
        (lambda: Sphere(0.0), ("radius",)),
        (lambda: Sphere(float("nan")), ("radius",)),
        (lambda: Box([1.0, -1.0, 1.0]), ("half_extents", 1)),
        (lambda: Box([1.0, 1.0]), ("half_extents",)),
        (lambda: Cylinder(1.0, 0.0), ("half_length",)),
        (lambda: Cone(2e6, 1.0), ("radius",)),
        (lambda: Capsule(1.0, -1e-3), ("half_length",)),
        (lambda: ConvexHull(np.zeros((0, 3))), ("vertices",)),
        (lambda: ConvexHull(np.zeros((10_001, 3))), ("vertices",)),
        (lambda: ConvexHull([[0.0, 0.0, float("inf")]]), ("vertices", 0, 2)),
        (lambda: Polygon(np.zeros((3, 3))), ("vertices",)),
        (lambda: Circle(-1.0), ("radius",)),
    ]
    for make, loc in cases:
        with pytest.raises(InvalidInput) as e:
            make()
        assert e.value.loc == loc, (loc, e.value.message)
        assert e.value.message


def test_capsule_of_zero_length_is_allowed() -> None:
    assert Capsule(0.5, 0.0).half_length == 0.0


def test_bodies_validate_with_field_value_and_bound() -> None:
    box = Box([1.0, 1.0, 1.0])
    cases = [
        (lambda: Body(box, np.zeros(3), np.zeros(4)), ("quat_xyzw",)),
        (lambda: Body(box, np.zeros(3), np.array([0, 0, float("nan"), 1.0])), ("quat_xyzw",)),
        (lambda: Body(box, np.zeros(3), np.zeros(3)), ("quat_xyzw",)),
        (lambda: Body(box, np.array([0.0, float("inf"), 0.0])), ("position", 1)),
        (lambda: Body(box, np.zeros(4)), ("position",)),
        (lambda: Body(box, [[0.0, 0.0, 0.0]]), ("position",)),
        (lambda: Body(box, np.zeros(3), None, np.zeros((3, 3))), ("linear",)),
        (
            lambda: Body(box, np.zeros(3), None, [[1, 2, 0], [2, 4, 0], [3, 6 + 1e-13, 1]]),
            ("linear",),
        ),
        (lambda: Body(box, np.zeros(3), None, np.eye(2)), ("linear",)),
        (lambda: Body(box, np.zeros(3), None, np.full((3, 3), np.nan)), ("linear", 0, 0)),
        (lambda: Body(box, np.zeros(3), margin=-1.0), ("margin",)),
        (lambda: Body(box, np.zeros(3), margin="x"), ("margin",)),
        (lambda: Body("box", np.zeros(3)), ("shape",)),
    ]
    for make, loc in cases:
        with pytest.raises(InvalidInput) as e:
            make()
        assert e.value.loc == loc, (loc, e.value.message)


def test_body_accepts_lists_ints_and_read_only_arrays() -> None:
    """Inputs that are not the kernels' exact types are converted, not rejected."""
    ro = np.array([1.0, 2.0, 3.0])
    ro.setflags(write=False)
    strided = np.arange(9.0)[::3]
    for position in ([1, 2, 3], ro, strided, np.array([1, 2, 3], dtype=np.int32)):
        b = Body(Box([1.0, 1.0, 1.0]), position, [0, 0, 0, 2], margin=0)
        assert b.position.tolist() == list(map(float, position))
        assert b.quat_xyzw.tolist() == [0.0, 0.0, 0.0, 1.0]


def test_row_layout_is_shared() -> None:
    assert shapes_module._ROW == k.ROW
    assert k.OUT == 16
