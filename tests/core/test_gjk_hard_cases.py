"""Named hard cases for GJK distance (the ones that break implementations in issue trackers).

Each test states the exact answer (closed form) and checks that the result is finite, correct,
converged and within a bounded number of iterations. Penetration cases are in
``test_epa_hard_cases.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.geometry import (
    DEFAULT_MAX_ITERATIONS,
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
CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)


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


def assert_sane(r, *, max_iterations: int = DEFAULT_MAX_ITERATIONS) -> None:
    assert r.status == "converged", r
    assert 0 <= r.iterations <= max_iterations, r
    for v in (r.witness_a, r.witness_b, r.normal):
        assert np.all(np.isfinite(v)), r
    assert np.linalg.norm(r.normal) == pytest.approx(1.0, abs=1e-12)
    assert math.isfinite(r.distance) and r.distance >= 0.0
    assert r.colliding == (r.distance == 0.0)


@pytest.mark.parametrize(
    ("offset", "name"),
    [((1.0, 0.0, 0.0), "face-face"), ((1.0, 1.0, 0.0), "edge-edge"), ((1.0, 1.0, 1.0), "vertex")],
)
def test_touching_unit_cubes(offset, name) -> None:
    """Unit cubes whose faces, edges or vertices exactly touch: distance 0, colliding."""
    for fn in (distance, _distance_general):
        r = fn(body(UNIT, (0, 0, 0)), body(UNIT, offset))
        assert_sane(r)
        assert r.distance == 0.0 and r.colliding, (name, r)
        assert r.penetration_depth <= 1e-12


@pytest.mark.parametrize("gap", [1e-13, 1e-9, 1e-6])
def test_face_gap(gap: float) -> None:
    """A face gap of 1e-13, 1e-9 or 1e-6 is measured, not rounded to contact (coal's default
    1e-6 tolerance reads all as 0)."""
    r = distance(body(UNIT, (0, 0, 0)), body(UNIT, (1.0 + gap, 0.1, 0.2)))
    assert_sane(r)
    assert not r.colliding
    assert r.distance == pytest.approx(gap, abs=1e-15)
    # the direction of the gap vector is only known to ~1e-16 / gap: below 1e-8 m the normal
    # comes from the faces (EPA), above it the vector is good to 1e-10 rad
    np.testing.assert_allclose(r.normal, [1, 0, 0], atol=1e-12 if gap < 1e-8 else 1e-9)
    assert r.witness_a[0] == pytest.approx(0.5, abs=1e-15)


def test_coaxial_discs_a_hair_apart() -> None:
    """Two parallel discs 5e-13 m apart on one axis (found by the random hypothesis profile:
    the normal was 0.9 rad off, from the gap vector's round-off alone)."""
    tilt = quat_about([1, 2, 3], 0.9)
    axis = Body(Circle(1.0), np.zeros(3), tilt).world_from_local()[0][:, 2]
    a = body(Circle(0.9), (0.3, 2.9, 2.1), tilt)
    b = body(Circle(0.4), np.array([0.3, 2.9, 2.1]) + 5e-13 * axis, tilt)
    r = distance(a, b)
    assert_sane(r)
    assert r.distance == pytest.approx(5e-13, abs=1e-15)
    assert abs(r.normal @ axis) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("gap", [1e-9, 1e-6])
def test_face_gap_rotated(gap: float) -> None:
    """The same gap between cubes rotated together by an arbitrary rotation."""
    q = quat_about([1, 2, 3], 0.7)
    rot = Body(UNIT, np.zeros(3), q).world_from_local()[0]
    a = body(UNIT, (0, 0, 0), q)
    b = body(UNIT, rot @ np.array([1.0 + gap, 0.1, 0.2]), q)
    r = distance(a, b)
    assert_sane(r)
    assert r.distance == pytest.approx(gap, abs=1e-15)


def test_unit_cubes_far_from_origin() -> None:
    """Unit cubes at 9e4 m with a 1e-3 m gap: round-off of the coordinates is ~1e-11 m."""
    c = np.array([9e4, 9e4, 9e4])
    r = distance(body(UNIT, c), body(UNIT, c + np.array([1.001, 0.0, 0.0])))
    assert_sane(r)
    assert r.distance == pytest.approx(1e-3, abs=1e-9)
    np.testing.assert_allclose(r.witness_b - r.witness_a, [r.distance, 0, 0], atol=1e-9)


def test_floor_and_centimetre_sphere() -> None:
    """A 100 x 100 x 1 m floor and a 1 cm sphere (scale ratio 1e4), apart by 1e-6 m."""
    floor = body(Box([50.0, 50.0, 0.5]), (0, 0, 0))
    ball = body(Sphere(0.01), (3.0, 4.0, 0.5 + 0.01 + 1e-6))
    for fn in (distance, _distance_general):
        r = fn(floor, ball)
        assert_sane(r)
        assert r.distance == pytest.approx(1e-6, abs=1e-12)
        np.testing.assert_allclose(r.witness_a, [3.0, 4.0, 0.5], atol=1e-12)
        np.testing.assert_allclose(r.normal, [0, 0, 1], atol=1e-12)


def test_floor_and_sphere_under_a_tilted_pose() -> None:
    """The same floor tilted, the sphere 2 mm above it along the tilted normal."""
    q = quat_about([1, 1, 0], 0.3)
    floor = body(Box([50.0, 50.0, 0.5]), (10.0, -5.0, 2.0), q)
    rot, t = floor.world_from_local()
    ball = body(Sphere(0.01), t + rot @ np.array([7.0, 3.0, 0.5 + 0.01 + 2e-3]))
    for fn in (distance, _distance_general):
        r = fn(floor, ball)
        assert_sane(r)
        assert r.distance == pytest.approx(2e-3, abs=1e-12)


def test_hull_with_duplicated_points_equals_box() -> None:
    h = np.array([0.3, 0.5, 0.7])
    points = np.concatenate([CORNERS * h, CORNERS * h, [[0.0, 0.0, 0.0]]])
    rng = np.random.default_rng(3)
    for _ in range(20):
        p = rng.uniform(-2, 2, size=3)
        q = rng.normal(size=4)
        ra = distance(body(ConvexHull(points), (0, 0, 0)), body(UNIT, p, q))
        rb = distance(body(Box(h), (0, 0, 0)), body(UNIT, p, q))
        assert_sane(ra)
        assert ra.distance == pytest.approx(rb.distance, abs=1e-12)
        assert ra.penetration_depth == pytest.approx(rb.penetration_depth, abs=1e-9)


def test_collinear_hull_is_a_segment() -> None:
    """Collinear points: their hull is a segment = a capsule's core. d(segment, X) equals
    d(capsule of radius r, X) + r for the capsule of the same segment."""
    points = np.array([[0, 0, -0.4], [0, 0, 0.1], [0, 0, 0.4], [0, 0, 0.4], [0, 0, -0.2]], float)
    rng = np.random.default_rng(4)
    for _ in range(20):
        p = rng.uniform(-2, 2, size=3) + np.array([2.5, 0, 0])
        q = rng.normal(size=4)
        seg = distance(body(ConvexHull(points), (0, 0, 0)), body(UNIT, p, q))
        cap = distance(body(Capsule(0.05, 0.4), (0, 0, 0)), body(UNIT, p, q))
        assert_sane(seg)
        if not cap.colliding:
            assert seg.distance == pytest.approx(cap.distance + 0.05, abs=1e-12)


def test_coplanar_hull_equals_polygon() -> None:
    square = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5], [0.0, 0.5]])
    flat3 = np.column_stack([square, np.zeros(len(square))])
    rng = np.random.default_rng(5)
    for _ in range(20):
        p = rng.uniform(-2, 2, size=3)
        q = rng.normal(size=4)
        rh = distance(body(ConvexHull(flat3), (0.1, 0.2, 0.3)), body(UNIT, p, q))
        rp = distance(body(Polygon(square), (0.1, 0.2, 0.3)), body(UNIT, p, q))
        assert_sane(rh)
        assert rh.distance == pytest.approx(rp.distance, abs=1e-12)
        assert rh.colliding == rp.colliding


def test_single_point_hull() -> None:
    """A one-point hull against a box: the point-box distance (closed form)."""
    point = np.array([[1.3, 0.2, -0.9]])
    r = distance(body(ConvexHull(point), (0, 0, 0)), body(UNIT, (0, 0, 0)))
    assert_sane(r)
    assert r.distance == pytest.approx(math.hypot(0.8, 0.4), abs=1e-15)
    np.testing.assert_allclose(r.witness_a, point[0], atol=0)
    inside = distance(body(ConvexHull(np.zeros((1, 3))), (0.1, 0, 0)), body(UNIT, (0, 0, 0)))
    assert inside.colliding and inside.penetration_depth == pytest.approx(0.4, abs=1e-12)


def test_zero_length_capsule_is_a_sphere() -> None:
    rng = np.random.default_rng(6)
    for _ in range(30):
        p = rng.uniform(-1.5, 1.5, size=3)
        q = rng.normal(size=4)
        rc = distance(body(Capsule(0.3, 0.0), p), body(UNIT, (0, 0, 0), q))
        rs = _distance_general(body(Sphere(0.3), p), body(UNIT, (0, 0, 0), q))
        assert_sane(rc)
        assert rc.distance == pytest.approx(rs.distance, abs=1e-12)
        assert rc.penetration_depth == pytest.approx(rs.penetration_depth, abs=1e-9)


@pytest.mark.parametrize("half_length", [1e-12, 1e-9, 2e-8, 1e-6])
@pytest.mark.parametrize("height", [0.7, 1.0, 2.0, 3.7])
def test_short_capsule_level_over_a_disc_centre(half_length: float, height: float) -> None:
    """A capsule of length 2e-12 to 2e-6 m lying level over the centre of a disc (found by
    the random hypothesis profile): after one step |v| shrinks by less than its ulp, while the
    gap measured with the old direction (tilted by ~half_length / height) is ~1.5 x that tilt;
    it was reported "degenerate" although the distance was exact."""
    level = quat_about([0, 1, 0], math.pi / 2)
    disc = body(Circle(1.5), (0, 0, 0))
    for radius in (0.1, 0.5):
        capsule = body(Capsule(radius, half_length), (0, 0, height), level)
        for a, b in ((capsule, disc), (disc, capsule)):
            r = distance(a, b)
            assert_sane(r)
            assert r.distance == pytest.approx(height - radius, abs=1e-12)
            assert abs(r.normal[2]) == pytest.approx(1.0, abs=1e-9)


def test_cone_apex_under_a_slightly_tilted_disc() -> None:
    """A cone's apex 0.38 m under a disc tilted by 3e-7 rad (found by the random hypothesis
    profile): the disc's support jumps from rim to rim as the direction crosses its normal, and
    after the last real step |v| stalls within an ulp; reported "degenerate" before."""
    cone = body(
        Cone(1.3579475122509468, 0.3098644773875899),
        (-1.3847189812067473, 0.0, -0.2866420719603153),
        (0.0, 0.0, -0.45309890358941335, 0.8914602534976371),
    )
    disc = body(
        Circle(1.25902243134293),
        (-0.9374078907180714, 0.0, 0.40505898289596276),
        (0.0, -1.5264958797470891e-07, 0.0, 0.9999999999999883),
    )
    apex = cone.position + cone.world_from_local()[0] @ [0.0, 0.0, cone.shape.half_length]
    up = disc.world_from_local()[0][:, 2]
    for a, b in ((cone, disc), (disc, cone)):
        r = distance(a, b)
        assert_sane(r)
        assert r.distance == pytest.approx((disc.position - apex) @ up, abs=1e-12)
        assert abs(r.normal @ up) == pytest.approx(1.0, abs=1e-12)


def test_disc_like_cylinder() -> None:
    """A cylinder of height 1e-4 (half length 5e-5) above a box, and tilted next to a sphere."""
    disc = body(Cylinder(0.5, 5e-5), (0.2, 0.1, 0.5 + 5e-5 + 1e-7))
    r = distance(disc, body(UNIT, (0, 0, 0)))
    assert_sane(r)
    assert r.distance == pytest.approx(1e-7, abs=1e-12)
    tilted = body(Cylinder(0.5, 5e-5), (0, 0, 0), quat_about([1, 0, 0], math.pi / 2))
    ball = body(Sphere(0.1), (0.0, 0.0, 0.8))
    r = distance(tilted, ball)
    assert_sane(r)
    assert r.distance == pytest.approx(0.2, abs=1e-9)


def test_micrometre_plate() -> None:
    """A 2 m x 2 m plate 1e-6 m thick, 1e-7 m under a box and 1e-9 m over a sphere."""
    plate = body(Box([1.0, 1.0, 5e-7]), (0, 0, 0))
    r = distance(plate, body(UNIT, (0.3, 0.3, 5e-7 + 0.5 + 1e-7)))
    assert_sane(r)
    assert r.distance == pytest.approx(1e-7, abs=1e-13)
    r = distance(plate, body(Sphere(0.2), (0.0, 0.5, -(5e-7 + 0.2 + 1e-9))))
    assert_sane(r)
    assert r.distance == pytest.approx(1e-9, abs=1e-15)


def test_rotated_kissing_boxes() -> None:
    """A cube rotated 45 degrees about z with its edge exactly on another cube's face, and
    lifted by 1e-9."""
    q = quat_about([0, 0, 1], math.pi / 4)
    x = 0.5 + 0.5 * math.sqrt(2.0)
    for lift, expect in ((0.0, 0.0), (1e-9, 1e-9)):
        r = distance(body(UNIT, (0, 0, 0)), body(UNIT, (x + lift, 0.1, 0.0), q))
        assert_sane(r)
        assert r.distance == pytest.approx(expect, abs=1e-15)


def test_cone_tip_on_box() -> None:
    """A cone standing on its apex 1e-6 above a box (a vertex-face contact of a curved body)."""
    flipped = quat_about([1, 0, 0], math.pi)
    r = distance(body(Cone(0.4, 0.3), (0.1, 0.1, 0.5 + 0.3 + 1e-6), flipped), body(UNIT, (0, 0, 0)))
    assert_sane(r)
    assert r.distance == pytest.approx(1e-6, abs=1e-12)


def test_large_tolerance_still_bounded() -> None:
    """A tolerance of 1 m is accepted: the answer is coarse but finite and an upper bound."""
    a, b = body(Cylinder(0.5, 0.5), (0, 0, 0)), body(Cone(0.5, 0.5), (2.0, 0.3, 0.1))
    coarse = distance(a, b, tolerance=1.0)
    fine = distance(a, b)
    assert_sane(coarse)
    assert fine.distance <= coarse.distance <= fine.distance + 1.0


def test_max_iterations_is_a_status() -> None:
    a = body(Cylinder(0.5, 0.5), (0, 0, 0), quat_about([1, 1, 0], 0.4))
    b = body(Cone(0.5, 0.5), (2.0, 0.3, 0.1), quat_about([0, 1, 1], 1.1))
    r = distance(a, b, max_iterations=1, tolerance=1e-12)
    assert r.status == "max_iterations" and r.iterations == 1
    assert r.distance >= distance(a, b).distance - 1e-12  # an upper bound
