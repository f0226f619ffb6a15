"""Properties of ``distance`` (hypothesis): symmetry, rigid-motion invariance, witnesses on the
surfaces at the reported distance, colliding iff distance 0, margins, closed forms = GJK."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, example, given
from hypothesis import strategies as st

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
from core.geometry.shapes import bounding_radius

CURVED = (Cylinder, Cone, Circle)


@pytest.fixture(scope="module", autouse=True)
def _warm() -> None:
    warmup()


size = st.floats(0.05, 1.5)


def hull_points(dim: int):
    return st.lists(st.tuples(*[st.floats(-1.0, 1.0)] * dim), min_size=1, max_size=12).map(
        lambda p: np.array(p, dtype=float)
    )


shapes = st.one_of(
    size.map(Sphere),
    st.tuples(size, size, size).map(lambda h: Box(np.array(h))),
    st.tuples(size, size).map(lambda p: Cylinder(*p)),
    st.tuples(size, size).map(lambda p: Cone(*p)),
    st.tuples(size, st.floats(0.0, 1.0)).map(lambda p: Capsule(*p)),
    hull_points(3).map(ConvexHull),
    hull_points(2).map(Polygon),
    size.map(Circle),
)
quats = st.tuples(*[st.floats(-1.0, 1.0)] * 4).filter(lambda q: sum(x * x for x in q) > 1e-2)
vec = st.tuples(*[st.floats(-1.0, 1.0)] * 3).map(np.array)


@st.composite
def pairs(draw):
    """Two bodies whose centres are ``u`` times the sum of their bounding radii apart, ``u`` in
    [0, 1.5]: both overlapping and separated pairs occur."""
    sa, sb = draw(shapes), draw(shapes)
    pa = draw(vec) * 3.0
    direction = draw(vec)
    assume(np.linalg.norm(direction) > 1e-3)
    direction = direction / np.linalg.norm(direction)
    u = draw(st.floats(0.0, 1.5))
    pb = pa + direction * u * (bounding_radius(sa) + bounding_radius(sb))
    return Body(sa, pa, np.array(draw(quats))), Body(sb, pb, np.array(draw(quats)))


def depth_tol(*results) -> float:
    """EPA on curved bodies whose optimal directions form a continuum (a sphere centred in a
    cylinder: every radial direction) cannot certify the depth within the iteration cap: the
    gap closes like (2 pi / N)² / 8 after N iterations. Those results say "max_iterations";
    their depth is then a lower bound within ~1e-3 of the truth for metre-sized bodies."""
    return 5e-3 if any(r.status == "max_iterations" for r in results) else 1e-6


def check_status(r, a: Body, b: Body) -> None:
    if r.status == "max_iterations":
        assert r.colliding and (isinstance(a.shape, CURVED) or isinstance(b.shape, CURVED)), r
    else:
        assert r.status == "converged", r


def normal_tol(a: Body, b: Body) -> float:
    """A distance converged to the tolerance on a curved surface fixes its direction only to
    ~sqrt(tolerance / radius): 3e-5 rad for 1e-9 m on metre-sized bodies."""
    return 2e-4 if isinstance(a.shape, CURVED) or isinstance(b.shape, CURVED) else 1e-6


def tol_for(a: Body, b: Body) -> float:
    return 1e-6 if isinstance(a.shape, CURVED) or isinstance(b.shape, CURVED) else 1e-9


def quat_mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product of scalar-last quaternions: the rotation q, then p."""
    px, py, pz, pw = p
    qx, qy, qz, qw = q
    return np.array(
        [
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
            pw * qw - px * qx - py * qy - pz * qz,
        ]
    )


@given(pairs())
def test_symmetry(pair) -> None:
    a, b = pair
    ab, ba = distance(a, b), distance(b, a)
    tol = tol_for(a, b)
    assert ab.colliding == ba.colliding or abs(ab.distance - ba.distance) <= tol
    assert ab.distance == pytest.approx(ba.distance, abs=tol)
    check_status(ab, a, b)
    check_status(ba, b, a)
    assert ab.penetration_depth == pytest.approx(ba.penetration_depth, abs=depth_tol(ab, ba))
    if ab.distance > 1e-6:
        # the closest point of the Minkowski difference is unique, so is the normal
        np.testing.assert_allclose(ab.normal, -ba.normal, atol=normal_tol(a, b))


@given(pairs(), quats, vec)
def test_rigid_motion_invariance(pair, q, t) -> None:
    a, b = pair
    q = np.array(q) / np.linalg.norm(q)
    rot = Body(Sphere(1.0), np.zeros(3), q).world_from_local()[0]
    t = t * 5.0

    def moved(x: Body) -> Body:
        return Body(x.shape, rot @ x.position + t, quat_mul(q, x.quat_xyzw))

    r0, r1 = distance(a, b), distance(moved(a), moved(b))
    tol = tol_for(a, b)
    assert r1.distance == pytest.approx(r0.distance, abs=tol)
    assert r1.penetration_depth == pytest.approx(r0.penetration_depth, abs=depth_tol(r0, r1))
    if r0.distance > 1e-6:
        np.testing.assert_allclose(r1.normal, rot @ r0.normal, atol=normal_tol(a, b))


@given(pairs())
def test_witnesses_on_surfaces_at_the_distance(pair) -> None:
    a, b = pair
    r = distance(a, b)
    check_status(r, a, b)
    assert r.colliding == (r.distance == 0.0)
    n = r.normal
    assert np.linalg.norm(n) == pytest.approx(1.0, abs=1e-12)
    tol = tol_for(a, b)
    if not r.colliding:
        assert np.linalg.norm(r.witness_b - r.witness_a) == pytest.approx(r.distance, abs=1e-12)
    elif r.penetration_depth > 0:
        np.testing.assert_allclose(r.witness_a - r.witness_b, r.penetration_depth * n, atol=1e-9)
    if r.status == "converged" and (not r.colliding or r.penetration_depth > 0):
        # each witness is a's (b's) extreme point along n (-n): it lies on the surface
        assert n @ r.witness_a == pytest.approx(n @ a.support(n), abs=tol)
        assert -n @ r.witness_b == pytest.approx(-n @ b.support(-n), abs=tol)


@given(pairs(), st.floats(0.0, 0.5), st.floats(0.0, 0.5))
def test_margin_inflates(pair, ma: float, mb: float) -> None:
    a, b = pair
    r = distance(a, b)
    ra = Body(a.shape, a.position, a.quat_xyzw, margin=ma)
    rb = Body(b.shape, b.position, b.quat_xyzw, margin=mb)
    rm = distance(ra, rb)
    tol = tol_for(a, b)
    assert rm.distance == pytest.approx(max(0.0, r.distance - ma - mb), abs=tol)
    if r.colliding:
        assert rm.penetration_depth == pytest.approx(
            r.penetration_depth + ma + mb, abs=depth_tol(r, rm)
        )


@given(pairs())
def test_penetration_false_reports_a_common_point(pair) -> None:
    a, b = pair
    r = distance(a, b, penetration=False)
    full = distance(a, b)
    assert r.colliding == full.colliding
    assert r.distance == pytest.approx(full.distance, abs=tol_for(a, b))
    if r.colliding:
        assert r.penetration_depth == 0.0
        np.testing.assert_array_equal(r.witness_a, r.witness_b)
        # the common point is in both bodies: its distance to each is 0
        point = Body(ConvexHull(r.witness_a[None, :]), np.zeros(3))
        tol = tol_for(a, b) + 1e-12
        assert distance(point, a).distance <= tol
        assert distance(point, b).distance <= tol


sphere_box = st.tuples(size, st.tuples(size, size, size), vec, vec, quats, st.floats(0.0, 0.3))


@given(sphere_box)
# a centre 2 nm off a face of a box turned by pi - 2e-9: the closed form's normal came from a
# 2 nm world difference, tilted by its rounding, and its support missed the depth by 4 nm
@example((1.0, (1.0, 1.0, 1.0), np.zeros(3), np.array([1.0, 0.0, 1.0]), (0.0, 1.0, 0.0, 1e-9), 0.0))
@example((1.0, (1.0, 1.0, 1.0), np.zeros(3), np.array([0.0, 1.0, 1.0]), (1.0, 0.0, 1.0, 1e-9), 0.0))
def test_sphere_box_closed_form_equals_gjk(case) -> None:
    r, h, pa, pb, q, margin = case
    s = Body(Sphere(r), pa * 2.0)
    box = Body(Box(np.array(h)), pb, np.array(q), margin=margin)
    for x, y in ((s, box), (box, s)):
        fast, general = distance(x, y), _distance_general(x, y)
        assert fast.iterations == 0  # the closed form ran
        assert fast.colliding == general.colliding
        assert fast.distance == pytest.approx(general.distance, abs=1e-12)
        assert fast.penetration_depth == pytest.approx(general.penetration_depth, abs=1e-9)
        if fast.distance > 1e-9:  # the direction is unique when apart
            np.testing.assert_allclose(fast.normal, general.normal, atol=1e-6)
        elif fast.colliding:  # when penetrating, several directions may be least: each works
            # EPA's normal is the normal of a Minkowski face whose vertices can be nanometres
            # apart (a box turned by pi - 1e-9, the centre on its face): its direction is then
            # known to ~1e-16 / 1e-9 rad, and the support along it to ~1e-7 (the depth itself
            # is exact, checked above); the closed form's comes from the face itself
            for res, tol in ((fast, 1e-9), (general, 1e-7)):
                n = res.normal
                along = x.support(n) @ n - y.support(-n) @ n
                assert along == pytest.approx(res.penetration_depth, abs=tol)


@given(st.tuples(size, size, vec, vec))
def test_sphere_sphere_closed_form_equals_gjk(case) -> None:
    ra, rb, pa, pb = case
    a, b = Body(Sphere(ra), pa), Body(Sphere(rb), pb * 2.0)
    fast, general = distance(a, b), _distance_general(a, b)
    d = float(np.linalg.norm(pb * 2.0 - pa))
    assert fast.distance == pytest.approx(max(0.0, d - ra - rb), abs=1e-12)
    assert general.distance == pytest.approx(fast.distance, abs=1e-12)
    assert fast.penetration_depth == pytest.approx(max(0.0, ra + rb - d), abs=1e-12)
    assert general.penetration_depth == pytest.approx(fast.penetration_depth, abs=1e-12)
    assert math.isfinite(fast.normal.sum())
