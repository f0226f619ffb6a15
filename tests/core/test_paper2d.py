"""The seed paper's 2D GJK (§2): its Fig 1 example, and where its nearest-side rule goes wrong.

Expected values are closed forms worked out by hand in the comments, and the brute-force
``exact_distance`` (every side of X by clamped eq 5, plus an inside test) as the reference.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from core.errors import InvalidInput
from core.geometry import Body, Polygon, distance
from core.geometry.paper2d import (
    convex_hull_2d,
    exact_distance,
    minkowski_difference,
    nearest_side,
    paper_distance,
)

# Fig 1: "the person is inside of a hexagon and the load is inside of a cube"; X = A - B has
# m_A + m_B = 10 vertices and the distance is 0.5. Concrete coordinates consistent with that:
# a convex hexagon with no horizontal or vertical side (so no side of A is parallel to a side of
# the axis-aligned square and X keeps all 6 + 4 vertices), whose rightmost point is its vertex
# (2, 0); the square [2.5, 4.5] x [-1, 1] has its left side x = 2.5 facing that vertex.
HEXAGON = np.array([(2, 0), (1, 2), (-1, 3), (-2, 1), (-1, -2), (1, -1)], dtype=float)
SQUARE = np.array([(2.5, -1), (4.5, -1), (4.5, 1), (2.5, 1)], dtype=float)


def test_fig1_minkowski_difference_has_m_a_plus_m_b_vertices() -> None:
    x, ia, ib = minkowski_difference(HEXAGON, SQUARE)
    assert len(x) == len(HEXAGON) + len(SQUARE) == 10
    # Each vertex of X is the difference of the vertices it names.
    np.testing.assert_array_equal(x, HEXAGON[ia] - SQUARE[ib])
    # Counter-clockwise and strictly convex: every turn is a strict left turn.
    e = np.roll(x, -1, axis=0) - x
    turns = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
    assert np.all(turns > 0)
    # The side of X nearest the origin: vertex (2, 0) minus the square's left side.
    assert [-0.5, -1.0] in x.tolist() and [-0.5, 1.0] in x.tolist()


def test_fig1_distance_is_one_half_with_the_paper_algorithm() -> None:
    r = paper_distance(HEXAGON, SQUARE)
    assert r.status == "converged"
    assert r.distance == pytest.approx(0.5, abs=1e-15)
    np.testing.assert_allclose(r.point, [-0.5, 0.0], atol=1e-15)
    # Witnesses: the hexagon's vertex (2, 0) and its foot (2.5, 0) on the square's left side.
    np.testing.assert_allclose(r.witness_a, [2.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(r.witness_b, [2.5, 0.0], atol=1e-15)
    assert exact_distance(minkowski_difference(HEXAGON, SQUARE)[0])[0] == 0.5
    gjk = distance(Body(Polygon(HEXAGON), [0.0, 0.0]), Body(Polygon(SQUARE), [0.0, 0.0]))
    assert gjk.distance == pytest.approx(0.5, abs=1e-12)
    np.testing.assert_allclose(gjk.witness_a, [2.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(gjk.witness_b, [2.5, 0.0, 0.0], atol=1e-12)


def test_eqs_2_to_6_closest_point_on_a_side() -> None:
    # Side from (1, -1) to (1, 3): the foot of the origin is (1, 0), u = 1/4 (eq 5), d = 1 (eq 6).
    (i, j), p, u = nearest_side([(1.0, -1.0), (5.0, 5.0), (1.0, 3.0)])
    assert (i, j) == (0, 2)
    assert u == pytest.approx(0.25, abs=1e-15)
    np.testing.assert_allclose(p, [1.0, 0.0], atol=1e-15)
    # Past an end, u is clamped so P stays on the side: side (1, 1)-(2, 3), foot u = -3/5 -> 0.
    (i, j), p, u = nearest_side([(1.0, 1.0), (2.0, 3.0), (9.0, 9.0)])
    assert (i, j) == (0, 1) and u == 0.0
    np.testing.assert_array_equal(p, [1.0, 1.0])


def test_nearest_side_rule_picks_a_wrong_side_on_a_triangle() -> None:
    # The side y = 1 from (-11, 1) to (13, 1) is nearest (distance 1), but the two shortest
    # vectors are (1, 7) (|.| = sqrt(50)) and (-11, 1) (sqrt(122)); their side has direction
    # (12, 6) and distance |(-11)(6) - (1)(12)| / sqrt(180) = 78 / sqrt(180) = 13 / sqrt(5),
    # foot at u = (122 - (-11 + 7)) / 180 = 0.7: P = (-2.6, 5.2).
    tri = np.array([(-11.0, 1.0), (13.0, 1.0), (1.0, 7.0)])
    (i, j), p, u = nearest_side(tri)
    assert (i, j) == (0, 2)
    assert u == pytest.approx(0.7, abs=1e-15)
    np.testing.assert_allclose(p, [-2.6, 5.2], atol=1e-14)
    assert math.hypot(*p) == pytest.approx(13 / math.sqrt(5), rel=1e-15)
    d_exact, p_exact = exact_distance(convex_hull_2d(tri))
    assert d_exact == 1.0
    np.testing.assert_array_equal(p_exact, [0.0, 1.0])


def test_wrong_side_ends_as_a_wrong_converged_answer() -> None:
    # A's leftmost point is its vertex (-4, 0); B's right side is x = -7 for y in [-1, 11]; so
    # d(A, B) = 3 with witnesses (-4, 0) and (-7, 0). X's side x = 3 from (3, -11) to (3, 1).
    a = np.array([(6, -5), (4, 1), (3, 1), (-4, 0)], dtype=float)
    b = np.array([(-7, -1), (-7, 11), (-8, 7)], dtype=float)
    x, _, _ = minkowski_difference(a, b)
    assert x.tolist() == [[13, -16], [14, -12], [13, -4], [11, 2], [10, 2], [3, 1], [3, -11]]
    assert exact_distance(x)[0] == 3.0

    r = paper_distance(a, b, initial=(0, 2, 4))
    # Third pass: triangle (10, 2), (3, -11), (3, 1). The two shortest vectors are (3, 1)
    # (sqrt(10)) and (10, 2) (sqrt(104)); eq 5 clamps to the vertex (3, 1). The side nearest the
    # origin is x = 3, from (3, -11) to (3, 1), at distance 3.
    last = r.steps[-1]
    assert x[list(last.triangle)].tolist() == [[10, 2], [3, -11], [3, 1]]
    assert sorted(x[list(last.side)].tolist()) == [[3, 1], [10, 2]]
    np.testing.assert_array_equal(last.point, [3.0, 1.0])
    assert exact_distance(convex_hull_2d(x[list(last.triangle)]))[0] == 3.0
    # Step 5 looks only at the vertices outside the triangle; all lie beyond the line
    # v·(3, 1) = 10 (their values are 23, 30, 35, 35), so step 6 stops, although the excluded
    # vertex (3, -11) has (3, -11)·(3, 1) = -2 < 10.
    assert r.status == "converged"
    assert r.distance == pytest.approx(math.sqrt(10), rel=1e-15)
    # Exact GJK on the same pair finds 3.
    gjk = distance(Body(Polygon(a), [0.0, 0.0]), Body(Polygon(b), [0.0, 0.0]))
    assert gjk.distance == pytest.approx(3.0, abs=1e-12)
    np.testing.assert_allclose(gjk.witness_a, [-4.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(gjk.witness_b, [-7.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_array_equal(r.witness_a, [-4.0, 0.0])
    np.testing.assert_array_equal(r.witness_b, [-7.0, -1.0])


def test_fig1_some_starting_triangles_cycle() -> None:
    # From the triangle (-5.5, -3), (-3.5, -3), (-1.5, -2) the rule reaches the triangle
    # (-1.5, -2), (-0.5, -1), (-1.5, 3): its two shortest vectors (sqrt(5)/2 and 5/2) give the
    # side from (-1.5, -2) to (-0.5, -1) with P at the vertex (-0.5, -1), while its nearest side
    # is (-0.5, -1)-(-1.5, 3) at 3 / sqrt(17). The algorithm then swaps the third vertex between
    # (-1.5, 3) and (-3.5, 4) forever.
    x, _, _ = minkowski_difference(HEXAGON, SQUARE)
    r = paper_distance(HEXAGON, SQUARE, initial=(0, 1, 2), max_iterations=40)
    assert r.status == "max_iterations" and r.iterations == 40
    assert r.distance == pytest.approx(math.sqrt(5) / 2, rel=1e-15)
    cycle = {tuple(sorted(map(tuple, x[list(s.triangle)].tolist()))) for s in r.steps[-10:]}
    assert cycle == {
        ((-1.5, -2.0), (-1.5, 3.0), (-0.5, -1.0)),
        ((-3.5, 4.0), (-1.5, -2.0), (-0.5, -1.0)),
    }
    tri = [(-1.5, -2.0), (-0.5, -1.0), (-1.5, 3.0)]
    assert nearest_side(tri)[0] == (0, 1)
    assert exact_distance(convex_hull_2d(tri))[0] == pytest.approx(3 / math.sqrt(17), rel=1e-15)

    # Over all 120 starting triangles of Fig 1: each either converges to the right answer or
    # cycles at that vertex; both happen.
    outcomes: dict[tuple[str, float], int] = {}
    for start in itertools.combinations(range(len(x)), 3):
        r = paper_distance(HEXAGON, SQUARE, initial=start, max_iterations=40)
        key = (r.status, round(r.distance, 12))
        outcomes[key] = outcomes.get(key, 0) + 1
    assert set(outcomes) == {("converged", 0.5), ("max_iterations", round(math.sqrt(5) / 2, 12))}


def _rule_was_right_every_step(x: np.ndarray, steps) -> bool:
    for s in steps:
        if not s.side:
            continue
        exact, _ = exact_distance(convex_hull_2d(x[list(s.triangle)]))
        if not math.isclose(math.hypot(*s.point), exact, rel_tol=1e-12, abs_tol=1e-12):
            return False
    return True


def test_agrees_with_the_exact_distance_whenever_the_rule_picks_the_nearest_side() -> None:
    rng = np.random.default_rng(20240611)
    agree = differ = 0
    for _ in range(400):
        a = rng.uniform(-5, 5, size=(int(rng.integers(3, 8)), 2))
        b = rng.uniform(-5, 5, size=(int(rng.integers(3, 6)), 2)) + rng.uniform(-9, 9, size=2)
        x, _, _ = minkowski_difference(a, b)
        exact, _ = exact_distance(x)
        # Exact GJK (core.geometry, signed volumes) on the same polygons in the z = 0 plane.
        gjk = distance(Body(Polygon(a), [0.0, 0.0]), Body(Polygon(b), [0.0, 0.0]))
        assert gjk.distance == pytest.approx(exact, abs=1e-9)
        r = paper_distance(a, b)
        # The witnesses always make P, and lie in their polygons (within rounding).
        np.testing.assert_allclose(r.witness_a - r.witness_b, r.point, atol=1e-12)
        if _rule_was_right_every_step(x, r.steps):
            agree += 1
            assert r.status == "converged"
            assert r.distance == pytest.approx(exact, rel=1e-12, abs=1e-12)
            assert r.distance == pytest.approx(gjk.distance, abs=1e-9)
        else:
            differ += 1
            assert r.distance >= exact - 1e-12  # P is a point of X: never below the truth
    # Both regimes really occur in the sample.
    assert agree > 100 and differ > 10, (agree, differ)


def test_degenerate_differences_and_bad_input() -> None:
    # X is a single point (5, 0) - (1, 0) = (4, 0) and a segment: eqs 2-6 on it.
    r = paper_distance([(5.0, 0.0)], [(1.0, 0.0)])
    assert r.distance == 4.0 and r.status == "converged"
    r = paper_distance([(3.0, -2.0), (3.0, 2.0)], [(0.0, 0.0)])
    assert r.distance == 3.0
    np.testing.assert_array_equal(r.witness_a, [3.0, 0.0])
    # Overlap: the origin is inside a triangle (step 3); the witnesses coincide in A ∩ B.
    r = paper_distance(HEXAGON, HEXAGON + 0.25)
    assert r.distance == 0.0 and r.status == "converged"
    np.testing.assert_allclose(r.witness_a, r.witness_b, atol=1e-12)
    with pytest.raises(InvalidInput) as err:
        paper_distance([(0.0, float("nan"))], SQUARE)
    assert err.value.loc == ("a", 0, 1) and "nan" in err.value.message
    with pytest.raises(InvalidInput):
        paper_distance(HEXAGON, SQUARE, initial=(0, 0, 1))
