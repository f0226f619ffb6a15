"""GJK distance and EPA depth against coal (C++ GJK/EPA, the successor of hpp-fcl).

coal runs at tolerance 1e-10 (our defaults are used on our side). Traps handled here, as listed
in NOTES.md: a fresh ``DistanceResult`` per query (a reused one keeps min(old, new)); coal's
``Box`` takes full sides and ``Cylinder``/``Cone``/``Capsule`` full lengths (cone base at
``-length/2``, as ours); transforms are built from our ``world_from_local`` matrix. coal has no
disk or polygon: a circle is a cylinder of half length 1e-10 (distance error <= 1e-10), a polygon
is the union of its fan triangles (distance = the minimum over the triangles, exact when apart).
coal's EPA is not used as an oracle for flat bodies (it returns -DBL_MAX there).
"""

from __future__ import annotations

import math

import coal
import numpy as np
import pytest
import scipy.optimize
import scipy.spatial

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
from core.geometry.shapes import bounding_radius

KINDS = ("sphere", "box", "cylinder", "cone", "capsule", "hull", "polygon", "circle")
#: kinds on which both we and coal are exact (polytopes, and point/segment cores + radius)
EXACT = {"sphere", "box", "capsule", "hull", "polygon"}
FLAT = {"polygon", "circle"}


@pytest.fixture(scope="module", autouse=True)
def _warm() -> None:
    warmup()


# ---- random shapes and their coal twins ---------------------------------------------------------


def random_quat(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def random_shape(rng: np.random.Generator, kind: str):
    u = rng.uniform
    if kind == "sphere":
        return Sphere(u(0.1, 1.0))
    if kind == "box":
        return Box(u(0.05, 1.0, size=3))
    if kind == "cylinder":
        return Cylinder(u(0.1, 1.0), u(0.05, 1.0))
    if kind == "cone":
        return Cone(u(0.1, 1.0), u(0.1, 1.0))
    if kind == "capsule":
        return Capsule(u(0.05, 0.6), u(0.0, 1.0))
    if kind == "hull":
        n = int(rng.integers(6, 21))
        return ConvexHull(rng.uniform(-1, 1, size=(n, 3)) * u(0.2, 1.0, size=3))
    if kind == "polygon":
        n = int(rng.integers(3, 9))
        return Polygon(rng.uniform(-1, 1, size=(n, 2)) * u(0.2, 1.0, size=2))
    if kind == "circle":
        return Circle(u(0.1, 1.0))
    raise AssertionError(kind)


def _convex(points: np.ndarray) -> coal.Convex:
    """coal Convex from a full-dimensional point set (scipy's qhull, outward triangles)."""
    hull = scipy.spatial.ConvexHull(points)
    index = {v: i for i, v in enumerate(hull.vertices)}
    verts = points[hull.vertices]
    tris = coal.StdVec_Triangle()
    for simplex, eq in zip(hull.simplices, hull.equations, strict=True):
        a, b, c = (index[int(v)] for v in simplex)
        n = np.cross(verts[b] - verts[a], verts[c] - verts[a])
        if n @ eq[:3] < 0:
            b, c = c, b
        tris.append(coal.Triangle(a, b, c))
    pts = coal.StdVec_Vec3s()
    for p in verts:
        pts.append(np.asarray(p, dtype=float))
    return coal.Convex(pts, tris)


def coal_geometries(shape) -> list:
    """The coal geometries whose union is ``shape`` (local frame)."""
    if isinstance(shape, Sphere):
        return [coal.Sphere(shape.radius)]
    if isinstance(shape, Box):
        return [coal.Box(*(2.0 * shape.half_extents))]
    if isinstance(shape, Cylinder):
        return [coal.Cylinder(shape.radius, 2.0 * shape.half_length)]
    if isinstance(shape, Cone):
        return [coal.Cone(shape.radius, 2.0 * shape.half_length)]
    if isinstance(shape, Capsule):
        return [coal.Capsule(shape.radius, 2.0 * shape.half_length)]
    if isinstance(shape, ConvexHull):
        return [_convex(np.asarray(shape.vertices))]
    if isinstance(shape, Circle):
        return [coal.Cylinder(shape.radius, 2e-10)]
    if isinstance(shape, Polygon):
        # one flat coal Convex: the ring of hull vertices, fan triangles in both orientations
        v2 = np.asarray(shape.vertices)
        ring = scipy.spatial.ConvexHull(v2).vertices
        pts = coal.StdVec_Vec3s()
        for i in ring:
            pts.append(np.array([v2[i, 0], v2[i, 1], 0.0]))
        tris = coal.StdVec_Triangle()
        for i in range(1, len(ring) - 1):
            tris.append(coal.Triangle(0, i, i + 1))
            tris.append(coal.Triangle(0, i + 1, i))
        return [coal.Convex(pts, tris)]
    raise AssertionError(shape)


def coal_distance(a: Body, b: Body, *, margin_a: float = 0.0, margin_b: float = 0.0):
    """(signed distance, nearest point on a, on b) from coal at tolerance 1e-10."""
    ga = coal_geometries(a.shape)
    gb = coal_geometries(b.shape)
    ra, ta = a.world_from_local()
    rb, tb = b.world_from_local()
    best = (math.inf, None, None)
    for g1 in ga:
        g1.setSweptSphereRadius(margin_a)
        for g2 in gb:
            g2.setSweptSphereRadius(margin_b)
            req = coal.DistanceRequest()
            req.gjk_tolerance = 1e-10
            req.gjk_max_iterations = 5000
            req.epa_tolerance = 1e-10
            req.epa_max_iterations = 5000
            req.enable_signed_distance = True
            res = coal.DistanceResult()  # fresh: a reused one keeps min(old, new)
            d = coal.distance(g1, coal.Transform3s(ra, ta), g2, coal.Transform3s(rb, tb), req, res)
            if d < best[0]:
                best = (d, res.getNearestPoint1().copy(), res.getNearestPoint2().copy())
    return best


def support_depth(a: Body, b: Body, u: np.ndarray) -> float:
    """Support function of the Minkowski difference a - b along unit ``u``: h_a(u) + h_b(-u).
    When the bodies overlap, the penetration depth is its minimum over directions."""
    u = u / np.linalg.norm(u)
    return float(a.support(u) @ u - b.support(-u) @ u)


def minimal_support_depth(a: Body, b: Body, start: np.ndarray) -> float:
    """min_u h_(a-b)(u): a Fibonacci sphere of directions, then Nelder-Mead from the best few
    and from ``start``. An oracle independent of EPA (it uses only the support maps)."""
    n = 4000
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    theta = np.pi * (1 + 5**0.5) * i
    dirs = np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], 1)
    values = np.array([support_depth(a, b, u) for u in dirs])
    best = float(values.min())
    for u0 in [start, *dirs[np.argsort(values)[:3]]]:
        res = scipy.optimize.minimize(
            lambda u: support_depth(a, b, u),
            u0,
            method="Nelder-Mead",
            options={"xatol": 1e-11, "fatol": 1e-13, "maxiter": 4000},
        )
        best = min(best, float(res.fun))
    return best


COAL_EPA_DISAGREEMENTS: list[tuple[str, float, float]] = []


def check_depth(a: Body, b: Body, r, depth_coal: float) -> None:
    """Our depth against coal's EPA; where they differ, against the support-function minimum.

    Our answer is a real translation: along ``normal`` the support value equals the depth, so
    it is an upper bound of the true depth. coal's EPA is unreliable on deep curved overlaps
    (it overestimates, or returns -DBL_MAX): when it disagrees, the minimum of the support
    function over directions decides, and coal must be the one that is too large.
    """
    assert r.penetration_depth >= 0.0
    assert support_depth(a, b, r.normal) == pytest.approx(r.penetration_depth, abs=1e-6)
    assert np.linalg.norm(r.witness_a - r.witness_b) == pytest.approx(r.penetration_depth, abs=1e-9)
    if abs(r.penetration_depth - depth_coal) <= 1e-6:
        return
    oracle = minimal_support_depth(a, b, r.normal)
    assert r.penetration_depth == pytest.approx(oracle, abs=1e-6), (a, b, r, depth_coal, oracle)
    assert depth_coal > r.penetration_depth, (a, b, r, depth_coal)
    COAL_EPA_DISAGREEMENTS.append((f"{a.shape!r} / {b.shape!r}", r.penetration_depth, depth_coal))


def random_pair(rng: np.random.Generator, ka: str, kb: str) -> tuple[Body, Body]:
    sa, sb = random_shape(rng, ka), random_shape(rng, kb)
    pa = rng.uniform(-2, 2, size=3)
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    reach = bounding_radius(sa) + bounding_radius(sb)
    pb = pa + direction * reach * rng.uniform(0.0, 1.25)
    return Body(sa, pa, random_quat(rng)), Body(sb, pb, random_quat(rng))


PAIRS = [(ka, kb) for ka in KINDS for kb in KINDS]
PER_PAIR = 14


def _tolerance(ka: str, kb: str) -> float:
    return 1e-9 if ka in EXACT and kb in EXACT else 1e-6


@pytest.mark.parametrize(("ka", "kb"), PAIRS, ids=[f"{a}-{b}" for a, b in PAIRS])
def test_distance_matches_coal(ka: str, kb: str) -> None:
    rng = np.random.default_rng(KINDS.index(ka) * 8 + KINDS.index(kb))
    tol = _tolerance(ka, kb)
    for _ in range(PER_PAIR):
        a, b = random_pair(rng, ka, kb)
        r = distance(a, b)
        d_coal, _, _ = coal_distance(a, b)
        assert r.status == "converged", (a, b, r)
        if abs(d_coal) < 1e-8:
            continue  # touching within the oracle's precision: either answer is right
        assert r.colliding == (d_coal < 0.0), (a, b, r, d_coal)
        if d_coal > 0.0:
            assert r.distance == pytest.approx(d_coal, abs=tol), (a, b, r, d_coal)
            assert np.linalg.norm(r.witness_b - r.witness_a) == pytest.approx(r.distance, abs=1e-12)
        elif ka not in FLAT and kb not in FLAT:
            check_depth(a, b, r, -d_coal)


def test_random_pairs_mix_overlapping_and_separated() -> None:
    """The generator above really exercises both regimes (as Jolt's GJKTests asserts)."""
    colliding = 0
    total = 0
    for ka, kb in PAIRS:
        rng = np.random.default_rng(KINDS.index(ka) * 8 + KINDS.index(kb))
        for _ in range(PER_PAIR):
            a, b = random_pair(rng, ka, kb)
            colliding += distance(a, b).colliding
            total += 1
    assert 0.3 <= colliding / total <= 0.7, colliding / total


@pytest.mark.parametrize("kind", ["sphere", "box", "capsule", "hull", "cylinder"])
def test_margin_matches_coal_swept_sphere(kind: str) -> None:
    """``margin`` inflates like coal's swept-sphere radius."""
    rng = np.random.default_rng(7)
    for _ in range(10):
        sa, sb = random_shape(rng, kind), random_shape(rng, "box")
        ma, mb = rng.uniform(0, 0.3, size=2)
        pa = rng.uniform(-1, 1, size=3)
        pb = pa + rng.normal(size=3) * (bounding_radius(sa) + bounding_radius(sb))
        qa, qb = random_quat(rng), random_quat(rng)
        a, b = Body(sa, pa, qa, margin=float(ma)), Body(sb, pb, qb, margin=float(mb))
        r = distance(a, b)
        d_coal, _, _ = coal_distance(a, b, margin_a=float(ma), margin_b=float(mb))
        tol = 1e-6 if kind == "cylinder" else 1e-9
        if d_coal > 1e-8:
            assert r.distance == pytest.approx(d_coal, abs=tol)
        elif d_coal < -1e-8:
            assert r.colliding
            check_depth(a, b, r, -d_coal)


def test_linear_map_matches_coal() -> None:
    """``linear``: a box becomes a parallelepiped (coal Convex of its mapped corners) and a
    sphere an ellipsoid (coal Ellipsoid along the singular vectors of the map)."""
    rng = np.random.default_rng(11)
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    for _ in range(20):
        lin = rng.uniform(-1, 1, size=(3, 3)) + 1.5 * np.eye(3)
        h = rng.uniform(0.2, 1.0, size=3)
        pa = rng.uniform(-1, 1, size=3)
        pb = pa + rng.normal(size=3) * 2.0
        qa, qb = random_quat(rng), random_quat(rng)
        box = Body(Box(h), pa, qa, lin)
        other = Body(Box(rng.uniform(0.2, 1, size=3)), pb, qb)
        a_world, ta = box.world_from_local()
        g1 = _convex(corners * h @ lin.T)
        rb, tb = other.world_from_local()
        r_rot = a_world @ np.linalg.inv(lin)  # the rotation alone
        req = coal.DistanceRequest()
        req.gjk_tolerance = 1e-10
        req.enable_signed_distance = True
        res = coal.DistanceResult()
        d = coal.distance(
            g1,
            coal.Transform3s(r_rot, ta),
            coal_geometries(other.shape)[0],
            coal.Transform3s(rb, tb),
            req,
            res,
        )
        r = distance(box, other)
        if d > 1e-8:
            assert r.distance == pytest.approx(d, abs=1e-9)
        # sphere under the same map: an ellipsoid U diag(r s) with rotation R U
        radius = float(rng.uniform(0.2, 1.0))
        ell = Body(Sphere(radius), pa, qa, lin)
        u, s, _ = np.linalg.svd(lin)
        if np.linalg.det(u) < 0:
            u[:, 0] *= -1
        g_ell = coal.Ellipsoid(*(radius * s))
        res = coal.DistanceResult()
        req.gjk_max_iterations = 5000
        d = coal.distance(
            g_ell,
            coal.Transform3s(r_rot @ u, ta),
            coal_geometries(other.shape)[0],
            coal.Transform3s(rb, tb),
            req,
            res,
        )
        r = distance(ell, other)
        if d > 1e-8:
            assert r.distance == pytest.approx(d, abs=1e-6)
