"""Named hard cases for EPA penetration depth, each against its closed form.

Convention (coal's): ``normal`` is the direction in which translating b by
``penetration_depth`` separates the bodies, and ``witness_a - witness_b = depth * normal``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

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
    distance,
    warmup,
)
from core.geometry.gjk import _distance_general

UNIT = Box([0.5, 0.5, 0.5])


@pytest.fixture(scope="module", autouse=True)
def _warm() -> None:
    warmup()


def body(shape, position, quat=None, **kw) -> Body:
    return Body(
        shape, np.asarray(position, float), None if quat is None else np.asarray(quat), **kw
    )


def quat_about(axis, angle: float) -> np.ndarray:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.array([*(axis * math.sin(angle / 2)), math.cos(angle / 2)])


def assert_penetration(r, depth: float, *, abs_tol: float = 1e-9, max_iterations: int = 256):
    assert r.colliding and r.distance == 0.0, r
    assert r.status == "converged", r
    assert r.iterations <= max_iterations, r
    for v in (r.witness_a, r.witness_b, r.normal):
        assert np.all(np.isfinite(v)), r
    assert np.linalg.norm(r.normal) == pytest.approx(1.0, abs=1e-12)
    assert r.penetration_depth == pytest.approx(depth, abs=abs_tol), r
    np.testing.assert_allclose(
        r.witness_a - r.witness_b, r.penetration_depth * r.normal, atol=max(abs_tol, 1e-12)
    )


def separates(a: Body, b: Body, r, slack: float = 1e-7) -> bool:
    """Translating b by (depth + slack) * normal leaves the bodies apart."""
    moved = Body(b.shape, b.position + (r.penetration_depth + slack) * r.normal, b.quat_xyzw)
    return not distance(a, moved).colliding


@pytest.mark.parametrize("fn", [distance, _distance_general])
def test_coincident_identical_boxes(fn) -> None:
    """Identical boxes at the same pose: the least translation is the smallest full side."""
    box = Box([0.3, 0.5, 0.7])
    q = quat_about([1, 2, 3], 0.4)
    a, b = body(box, (1, 2, 3), q), body(box, (1, 2, 3), q)
    r = fn(a, b)
    assert_penetration(r, 0.6)
    assert separates(a, b, r)


def test_box_inside_box() -> None:
    big, small = body(Box([1.0, 1.0, 1.0]), (0, 0, 0)), body(Box([0.1, 0.1, 0.1]), (0.3, 0.1, 0))
    r = distance(big, small)
    assert_penetration(r, 1.0 - 0.3 + 0.1)
    np.testing.assert_allclose(r.normal, [1, 0, 0], atol=1e-12)
    assert separates(big, small, r)
    r = distance(small, big)  # the other order: the big box moves the other way
    assert_penetration(r, 0.8)
    np.testing.assert_allclose(r.normal, [-1, 0, 0], atol=1e-12)


@pytest.mark.parametrize("fn", [distance, _distance_general])
def test_concentric_spheres(fn) -> None:
    r = fn(body(Sphere(0.4), (1, 1, 1)), body(Sphere(0.7), (1, 1, 1)))
    assert_penetration(r, 1.1, abs_tol=1e-12)


@pytest.mark.parametrize("offset", [1e-12, 1e-9, 1e-6])
@pytest.mark.parametrize("fn", [distance, _distance_general])
def test_near_concentric_spheres(fn, offset: float) -> None:
    """Cores a hair apart: the analytic path (no EPA), exact depth and direction."""
    r = fn(body(Sphere(0.4), (0, 0, 0)), body(Sphere(0.7), (0, offset, 0)))
    assert_penetration(r, 1.1 - offset, abs_tol=1e-15)
    np.testing.assert_allclose(r.normal, [0, 1, 0], atol=1e-12)


@pytest.mark.parametrize(
    "offset",
    [
        (0, 0, 1e-150),
        (0, 0, 1.2270443268523562e-158),
        (0, 0, 1e-160),
        (0, 0, 5e-324),
        (3e-161, -4e-161, 0),
        (5e-324, 5e-324, 0),
        (1e-323, 5e-324, 0),
        (3e-323, 3e-323, 3e-323),
    ],
)
@pytest.mark.parametrize("penetration", [True, False])
def test_spheres_offset_below_the_square_root_of_the_smallest_double(offset, penetration) -> None:
    """Centres 1e-150 m down to the smallest subnormal apart (found by the random hypothesis
    profile): the squared offset underflows, and the normal came out 1.0000056 long; with
    subnormal offsets off the axes (review) 1.414 long."""
    offset = np.array(offset, float)
    a, b = body(Sphere(1.0), (0, 0, 0)), body(Sphere(1.0), offset)
    r = distance(a, b, penetration=penetration)
    if penetration:
        assert_penetration(r, 2.0, abs_tol=1e-15)
    else:
        assert r.colliding and r.penetration_depth == 0.0
    assert np.linalg.norm(r.normal) == pytest.approx(1.0, abs=1e-15)
    scaled = offset / np.abs(offset).max()  # the offset's direction, exactly representable
    np.testing.assert_allclose(r.normal, scaled / np.linalg.norm(scaled), atol=1e-15)


def test_concentric_capsule_and_sphere() -> None:
    r = distance(body(Capsule(0.2, 0.5), (0, 0, 0)), body(Sphere(0.3), (0, 0, 0.1)))
    assert_penetration(r, 0.5, abs_tol=1e-12)  # the cores (segment and point) touch


def test_sphere_in_box_closed_form_and_epa() -> None:
    rng = np.random.default_rng(8)
    for _ in range(50):
        q = rng.normal(size=4)
        box = body(Box([0.4, 0.6, 0.8]), (0.1, 0.2, 0.3), q)
        rot, t = box.world_from_local()
        local = rng.uniform(-1, 1, size=3) * [0.4, 0.6, 0.8]
        ball = body(Sphere(0.05), t + rot @ local)
        depth = 0.05 + float(np.min([0.4, 0.6, 0.8] - np.abs(local)))
        for fn in (distance, _distance_general):
            assert_penetration(fn(ball, box), depth, abs_tol=1e-9)
            assert_penetration(fn(box, ball), depth, abs_tol=1e-9)


@pytest.mark.parametrize("angle", [0.0, math.pi / 4, 0.3])
def test_kissing_and_rotated_boxes(angle: float) -> None:
    """Boxes pressed 1 mm into each other, the upper one rotated about the contact normal
    (the case that makes some EPAs report "origin outside polytope")."""
    a = body(UNIT, (0, 0, 0))
    b = body(UNIT, (0.1, 0.05, 1.0 - 1e-3), quat_about([0, 0, 1], angle))
    r = distance(a, b)
    assert_penetration(r, 1e-3, abs_tol=1e-12)
    np.testing.assert_allclose(r.normal, [0, 0, 1], atol=1e-9)


@pytest.mark.parametrize(
    "offset", [(1.0, 0.0, 0.0), (1.0, 1.0, 0.0), (1.0, 1.0, 1.0), (0.0, 0.0, 1.0)]
)
def test_touching_has_zero_depth(offset) -> None:
    r = distance(body(UNIT, (0, 0, 0)), body(UNIT, offset))
    assert r.colliding and r.status == "converged"
    assert r.penetration_depth == pytest.approx(0.0, abs=1e-12)
    assert np.all(np.isfinite(r.normal))


def test_floor_and_centimetre_sphere_penetrating() -> None:
    floor = body(Box([50.0, 50.0, 0.5]), (0, 0, 0))
    ball = body(Sphere(0.01), (3.0, -4.0, 0.5 + 0.005))
    for fn in (distance, _distance_general):
        r = fn(floor, ball)
        assert_penetration(r, 0.005, abs_tol=1e-12)
        np.testing.assert_allclose(r.normal, [0, 0, 1], atol=1e-12)


def test_unit_cubes_far_from_origin_penetrating() -> None:
    c = np.array([9e4, 9e4, 9e4])
    r = distance(body(UNIT, c), body(UNIT, c + np.array([1.0 - 1e-3, 0.2, 0.0])))
    assert_penetration(r, 1e-3, abs_tol=1e-9)


def test_micrometre_plate_penetrating() -> None:
    plate = body(Box([1.0, 1.0, 5e-7]), (0, 0, 0))
    r = distance(plate, body(UNIT, (0.2, 0.1, 0.5)))
    assert_penetration(r, 5e-7, abs_tol=1e-13)


def test_disc_cylinder_penetrating() -> None:
    disc = body(Cylinder(0.5, 5e-5), (0.2, 0.1, 0.5))  # half its height sunk in the cube
    r = distance(disc, body(UNIT, (0, 0, 0)))
    assert_penetration(r, 5e-5, abs_tol=1e-12)
    np.testing.assert_allclose(r.normal, [0, 0, -1], atol=1e-12)


def test_zero_length_capsule_penetrating() -> None:
    r = distance(body(Capsule(0.3, 0.0), (0, 0, 0.6)), body(UNIT, (0, 0, 0)))
    assert_penetration(r, 0.2, abs_tol=1e-12)


@pytest.mark.parametrize("gap", [0.0, 1e-13, 5e-13, 2e-12, 1e-10, 1e-9, 1e-8, 3e-8])
@pytest.mark.parametrize("fn", [distance, _distance_general])
def test_capsule_resting_on_a_box_gets_the_face_normal(fn, gap: float) -> None:
    """The capsule's core segment lies ``gap`` above the box's top face, its radius sinks in:
    the normal is the face's. From the direction of the core distance vector instead, it was
    5e-4 rad off at a gap of 1e-13 m (the vector's round-off, ~5e-17 m, over its length)."""
    box = body(Box([1.0, 1.0, 1.0]), [0.0, 0.0, 0.0])
    lying = quat_about([0, 1, 0], math.pi / 2)  # axis along x
    cap = body(Capsule(0.5, 1.0), [0.3, 0.2, 1.0 + gap], lying)
    r = fn(box, cap)
    assert_penetration(r, 0.5 - gap, abs_tol=1e-12)
    np.testing.assert_allclose(r.normal, [0.0, 0.0, 1.0], atol=1e-12)
    assert r.witness_a[2] == pytest.approx(1.0, abs=1e-12)  # on the face
    assert r.witness_b[2] == pytest.approx(0.5 + gap, abs=1e-12)  # the capsule's lowest point


@pytest.mark.parametrize("fn", [distance, _distance_general])
def test_polygon_edge_through_a_cylinder_centre(fn) -> None:
    """A triangle in a cylinder's mid-plane with an edge through its centre (found by the random
    hypothesis profile): depth 0.05 three ways (out of the plane both ways, or off the edge).
    The cap's coplanar faces differ in offset by round-off; the one that won by 1e-12 m did
    not hold the origin's projection, and the witnesses were 5 cm off ``depth * normal``."""
    pose = (0.9180393437916051, -6.063518096995063e-103, -0.3964892977757143, 0.0)
    centre = (-0.44356456400643496, -4.018602901957839e-120, 0.0)  # as found: it is that brittle
    triangle = Polygon(  # the edge x = 0 (to a subnormal) runs through the centre
        [[-0.4512337981960427, 0.0], [1e-150, 0.5300435377811525], [5e-324, -0.7457927262402348]]
    )
    a = body(triangle, centre, pose)
    b = body(Cylinder(0.05, 0.05), centre, pose)
    for r in (fn(a, b), fn(b, a)):
        assert_penetration(r, 0.05, abs_tol=1e-9)


def test_sphere_like_capsule_centred_in_a_circle() -> None:
    """A capsule 2e-12 m long (a unit sphere) centred in a tilted disc of radius 1.5: the
    cores' difference is a sheet 1e-12 m thin, the depth is the radius along the disc's
    normal (found by the random hypothesis profile: the normal was 5e-4 rad off)."""
    disc_normal = np.array([-2.0, 2.0, -1.0]) / 3.0
    tilt = np.array([-0.5773502691896258, 0.5773502691896258, 0.5773502691896258, 0.0])
    a = body(Capsule(1.0, 1e-12), [0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0])
    b = body(Circle(1.5), [0.0, 0.0, 0.0], tilt)
    r = distance(a, b)
    assert_penetration(r, 1.0, abs_tol=1e-12)
    assert abs(r.normal @ disc_normal) == pytest.approx(1.0, abs=1e-12)
    assert -r.normal @ r.witness_b == pytest.approx(-r.normal @ b.support(-r.normal), abs=1e-9)


def test_degenerate_hulls_penetrating() -> None:
    """Duplicated, collinear, coplanar and single-point hulls inside a box."""
    seg = np.array([[0, 0, -0.2], [0, 0, 0.2], [0, 0, 0.2], [0, 0, 0.0]])
    square = np.array([[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0], [0, 0, 0]])
    cases = [
        (seg, (0.0, 0.0, 0.1), 0.5),  # a segment on the z axis: leaves sideways
        (square, (0.3, 0.0, 0.0), 0.5 - 0.2),  # square over x in [0.2, 0.4]: through +x
        (np.array([[0.0, 0.45, 0.0]] * 3), (0.0, 0.0, 0.0), 0.05),  # a point at y = 0.45
    ]
    for points, position, depth in cases:
        hull = body(ConvexHull(points), position)
        r = distance(body(UNIT, (0, 0, 0)), hull)
        assert_penetration(r, depth, abs_tol=1e-12)


def test_overlapping_coplanar_polygons_are_flat() -> None:
    """Two overlapping polygons in one plane: flat bodies have no interior, depth 0 (coal
    returns -DBL_MAX and NaN witnesses here). The normal is the plane's."""
    q = quat_about([1, 0, 0], 0.3)
    a = body(Polygon([[0, 0], [1, 0], [1, 1], [0, 1]]), (0, 0, 0), q)
    b = body(Polygon([[0, 0], [1, 0], [0.5, 1]]), (0, 0, 0), q)
    b = Body(b.shape, a.world_from_local()[0] @ np.array([0.5, 0.2, 0.0]), q)
    r = distance(a, b)
    assert r.colliding and r.status == "converged"
    assert r.penetration_depth == pytest.approx(0.0, abs=1e-12)
    plane_normal = a.world_from_local()[0] @ np.array([0.0, 0.0, 1.0])
    assert abs(abs(r.normal @ plane_normal) - 1.0) < 1e-9
    # with margins the flat bodies become slabs: depth = the sum of the margins
    am = Body(a.shape, a.position, q, margin=0.01)
    bm = Body(b.shape, b.position, q, margin=0.02)
    assert_penetration(distance(am, bm), 0.03, abs_tol=1e-12)
    # a circle in the same plane too
    c = Body(Circle(0.3), a.world_from_local()[0] @ np.array([0.2, 0.2, 0.0]), q)
    r = distance(a, c)
    assert r.colliding and r.penetration_depth == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    ("sa", "sb"),
    [
        (Cylinder(0.5, 0.5), Cylinder(0.4, 0.6)),
        (Cone(0.5, 0.5), Cylinder(0.3, 0.4)),
        (Cone(0.6, 0.4), Cone(0.5, 0.5)),
        (Cylinder(0.5, 0.5), Sphere(0.5)),
    ],
    ids=["cyl-cyl", "cone-cyl", "cone-cone", "cyl-sphere"],
)
def test_curved_epa_converges_in_bounded_iterations(sa, sb) -> None:
    """Deep overlaps of curved bodies: EPA converges to the tolerance, it does not hang. The
    depth is a real separating translation, and matches the minimum of the support function
    over directions (checked from the answer's normal with a local search)."""
    import scipy.optimize

    rng = np.random.default_rng(9)
    for _ in range(10):
        a = body(sa, (0, 0, 0), rng.normal(size=4))
        b = body(sb, rng.uniform(-0.3, 0.3, size=3), rng.normal(size=4))
        r = distance(a, b)
        assert r.colliding and r.status == "converged", r
        assert r.iterations <= 2 * 128
        assert separates(a, b, r, slack=1e-6)

        def h(u, a=a, b=b):
            u = u / np.linalg.norm(u)
            return a.support(u) @ u - b.support(-u) @ u

        assert h(r.normal) == pytest.approx(r.penetration_depth, abs=1e-8)
        local = scipy.optimize.minimize(h, r.normal, method="Nelder-Mead", options={"xatol": 1e-10})
        assert r.penetration_depth <= local.fun + 1e-8


@pytest.mark.parametrize(
    ("sa", "sb", "depth"),
    [
        (Sphere(1.0), Cylinder(1.0, 1.0), 2.0),
        (Cylinder(0.5, 1.0), Cylinder(0.5, 1.0), 1.0),
    ],
    ids=["sphere-centred-in-cylinder", "coincident-cylinders"],
)
def test_continuum_of_optimal_directions_is_bounded(sa, sb, depth: float) -> None:
    """A documented limit: when every radial direction is optimal (coaxial, concentric curved
    bodies), EPA cannot certify 1e-9 within the cap (its gap closes like (2 pi / N)² / 8). The
    answer stays finite and bounded: a lower bound within 5e-3 of the depth, status
    "max_iterations" (or "converged" if the faces happen to certify), never a hang."""
    r = distance(body(sa, (0, 0, 0)), body(sb, (0, 0, 0)))
    assert r.colliding and r.status in ("converged", "max_iterations")
    assert r.iterations <= 2 * 128
    assert depth - 5e-3 <= r.penetration_depth <= depth + 1e-9
    assert np.all(np.isfinite(r.normal)) and np.linalg.norm(r.normal) == pytest.approx(1.0)
