"""The seed paper's own 2D GJK variant, implemented faithfully, for comparison (Fig 1 example).

Source: "Trajectory planning and collisions detector for robotic arms", §2 (eqs 1-6, Figs 1-4).
Two convex polygons ``A`` and ``B`` (vertex sets ``Q_A``, ``Q_B``, ``m_A`` and ``m_B`` vertices)
are compared through their Minkowski difference ``X = A - B`` (a convex polygon of at most
``m_A + m_B`` vertices, Fig 1c); ``d(A, B) = min ||x_A - x_B||`` (eq 1) is the distance from the
origin to ``X``. The paper's seven steps:

1. From the polygon ``X`` take three points ``Q = {Q0, Q1, Q2}``.
2. ``P`` = the point of the triangle ``Q`` nearest to the origin (Figs 3-4). The paper finds the
   nearest *side* from "the two smallest vectors": of ``a1, a2, a3`` (origin to ``Q0, Q1, Q2``)
   the two shortest span the side ``P_L1 P_L2``; on it ``P = P_L1 + u (P_L2 - P_L1)`` (eq 2),
   orthogonality ``(0 - P)·(P_L2 - P_L1) = 0`` (eqs 3-4) gives ``u`` (eq 5) and ``P, d`` (eq 6).
3. If ``P`` is the origin, stop: ``d(A, B) = 0``.
4. Keep the side that holds ``P`` (``{Q1, Q2}``, ``{Q0, Q2}`` or ``{Q0, Q1}``).
5. ``V`` = the support vertex: among the vertices of ``X`` other than ``Q0, Q1, Q2``, the one
   reached first by the support line ``f(V)`` parallel to the kept side, i.e. ``argmin v·P``.
6. If ``f(V)`` "finds ``P``" (no vertex lies beyond the line through ``P`` orthogonal to ``P``,
   within ``tolerance``), stop: ``d(A, B) = ||P||``.
7. ``Q`` = the kept side plus ``V``; go to step 2.

What the paper leaves open, and what we chose (each marked in the code):

- Step 1 does not say which three points: the caller may pass them (``initial``, indices into
  the vertices of ``X`` as returned by :func:`minkowski_difference`, counter-clockwise from the
  lowest-then-leftmost vertex); the default spreads them around ``X``: ``0, m//3, 2m//3``.
- Step 3 needs to know when the origin is *inside* the triangle, which the nearest-side rule of
  Figs 3-4 cannot tell: we test it with the signs of three 2D cross products.
- Eq 5 gives the foot on the *line* through the side; we clamp ``u`` to ``[0, 1]`` so that ``P``
  is a point of the side (Fig 4 only draws a foot inside the side).
- The paper has no iteration bound; we stop after ``max_iterations`` and say so in ``status``.

Where the nearest-side rule fails. The two shortest vertex vectors need not span the side
nearest to the origin: a long side ``Q0 Q1`` passing close to the origin can have both ends far
away while a third vertex ``Q2`` is nearer than either end. Triangle ``(-11, 1), (13, 1), (1, 7)``:
the nearest side is ``y = 1`` (distance 1), but the two shortest vectors are ``(1, 7)`` and
``(-11, 1)``, whose side is at ``13/sqrt(5) ≈ 5.81``. The algorithm then keeps the wrong side;
step 5 excludes the triangle's own vertices, so the vertex that would prove ``P`` wrong may be
the one just dropped. The result is a cycle (status ``"max_iterations"``) or, when the other
vertices of ``X`` all lie behind the wrong support line, a wrong answer reported as converged.
Even the paper's Fig 1 pair (a hexagon and a square, distance 0.5) is affected: of the 120
possible starting triangles, 94 reach 0.5 and 26 end in a cycle at a vertex ``sqrt(5)/2`` away
(``tests/core/test_paper2d.py``). Whenever the rule picks the true nearest side at every step,
the result equals the exact distance (:func:`exact_distance`, or GJK with a correct
sub-algorithm, ``core.geometry.distance``).

Units: see ``core.conventions`` (SI; here 2D coordinates in the polygons' common plane, [m]).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput

#: [m] absolute slack of step 6: ``f(V)`` "finds ``P``" when ``V`` lies less than this beyond the
#: line through ``P`` orthogonal to ``P``. Coordinates are metres of order 1-1e3 here, so 1e-9 m
#: is far below any physical gap and far above the rounding of the dot products (~1e-13 m).
DEFAULT_TOLERANCE: Final = 1e-9
#: Step 2-7 loops before giving up. A polygon of m vertices needs at most about m of them when the
#: nearest-side rule is right; the bound stops the cycles it can fall into when it is wrong.
DEFAULT_MAX_ITERATIONS: Final = 100

Status = Literal["converged", "max_iterations"]

Vec2 = NDArray[np.float64]


@dataclass(frozen=True)
class PaperStep:
    """One pass through steps 2-7.

    Attributes
    ----------
    triangle : ndarray, shape (3,), int
        Indices into the vertices of ``X`` of ``Q0, Q1, Q2`` at step 2.
    side : tuple of int
        Indices of ``P_L1, P_L2``: the side chosen by the two-smallest-vectors rule (step 4);
        empty when the origin is inside the triangle (step 3).
    u : float
        Eq 5's parameter on that side, clamped to [0, 1] (NaN when ``side`` is empty).
    point : ndarray, shape (2,), [m]
        ``P`` (eq 6).
    support : int
        Index of ``V`` (step 5), or -1 when the algorithm stopped before choosing one.
    """

    triangle: tuple[int, int, int]
    side: tuple[int, ...]
    u: float
    point: Vec2
    support: int


@dataclass(frozen=True)
class PaperResult:
    """What the paper's algorithm returns, plus how it got there.

    Attributes
    ----------
    distance : float, [m]
        ``||P||`` at the end (eq 6). When ``status`` is ``"converged"`` and the nearest-side rule
        picked the true nearest side, this is ``d(A, B)`` (eq 1); otherwise it may exceed it.
        0 when the origin was found inside a triangle (step 3).
    point : ndarray, shape (2,), [m]
        ``P``: the point of ``X = A - B`` the algorithm ended at.
    witness_a, witness_b : ndarray, shape (2,), [m]
        Points of ``A`` and ``B`` with ``witness_a - witness_b = point`` (the same convex
        combination of the vertices of ``A`` and ``B`` that makes ``P`` from those of ``X``). When
        the distance is 0 they coincide: a point common to both polygons.
    iterations : int
        Passes through step 2.
    status : {"converged", "max_iterations"}
        ``"converged"``: step 3 or step 6 ended it; ``"max_iterations"``: the bound was hit
        (typically a cycle of the nearest-side rule), ``point`` is the last ``P``.
    steps : tuple of PaperStep
        The trace, one entry per iteration.
    """

    distance: float
    point: Vec2
    witness_a: Vec2
    witness_b: Vec2
    iterations: int
    status: Status
    steps: tuple[PaperStep, ...]


def _as_points(vertices: ArrayLike, name: str) -> NDArray[np.float64]:
    pts = np.asarray(vertices, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 1:
        raise InvalidInput(
            f"{name} must be a list of at least 1 point [x, y]; got an array of shape {pts.shape}",
            loc=(name,),
        )
    bad = np.argwhere(~np.isfinite(pts))
    if bad.size:
        i, j = (int(k) for k in bad[0])
        raise InvalidInput(
            f"{name}[{i}][{j}] = {pts[i, j]} is not a finite number", loc=(name, i, j)
        )
    return pts


def convex_hull_2d(points: ArrayLike) -> NDArray[np.float64]:
    """Vertices of the convex hull of 2D points, counter-clockwise (Andrew's monotone chain).

    Parameters
    ----------
    points : array_like, shape (n, 2), [m]
        Any points; duplicates and collinear points are allowed and dropped.

    Returns
    -------
    ndarray, shape (h, 2), [m]
        Hull vertices without collinear ones, counter-clockwise, starting at the
        lowest-then-leftmost vertex. ``h`` is 1 (all points equal), 2 (all collinear) or >= 3.
    """
    pts = _as_points(points, "points")
    # Sort by (y, x) so the chain starts at the lowest-then-leftmost vertex.
    order = np.lexsort((pts[:, 0], pts[:, 1]))
    pts = pts[order]
    pts = pts[np.concatenate(([True], np.any(np.diff(pts, axis=0) != 0.0, axis=1)))]
    if len(pts) <= 2:
        return pts.copy()

    def cross(o: Vec2, a: Vec2, b: Vec2) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    lower: list[Vec2] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0.0:
            lower.pop()
        lower.append(p)
    upper: list[Vec2] = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0.0:
            upper.pop()
        upper.append(p)
    hull = np.array(lower[:-1] + upper[:-1])
    return hull


def minkowski_difference(
    a: ArrayLike, b: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.intp], NDArray[np.intp]]:
    """The Minkowski difference ``X = A - B`` of two convex polygons (Fig 1c).

    Parameters
    ----------
    a, b : array_like, shape (m_A, 2) and (m_B, 2), [m]
        Vertices of the polygons (any order; the hull of each set is used).

    Returns
    -------
    vertices : ndarray, shape (m, 2), [m]
        Vertices of ``X``, counter-clockwise from the lowest-then-leftmost one. ``m <= m_A + m_B``,
        with equality when no side of ``A`` is parallel to a side of ``B`` (the paper's
        "m = m_A + m_B").
    index_a, index_b : ndarray, shape (m,), int
        For each vertex of ``X``, the vertex of ``A`` and of ``B`` it is the difference of (rows
        of the inputs as given).
    """
    pa = _as_points(a, "a")
    pb = _as_points(b, "b")
    # All m_A·m_B differences, then their hull: simple, exact, and cheap for the polygon sizes
    # the paper's example uses; the vertex pairs are kept to recover the witness points.
    diffs = (pa[:, None, :] - pb[None, :, :]).reshape(-1, 2)
    hull = convex_hull_2d(diffs)
    # Recover the (i, j) pair of each hull vertex: the first exact match among the differences.
    match = np.all(diffs[None, :, :] == hull[:, None, :], axis=2)
    flat = np.argmax(match, axis=1)
    return hull, flat // len(pb), flat % len(pb)


def exact_distance(vertices: ArrayLike) -> tuple[float, NDArray[np.float64]]:
    """Exact distance from the origin to a convex polygon, by brute force over its sides.

    The reference the paper's variant is compared with: 0 when the origin is inside (or on) the
    polygon, else the smallest distance to a side, each side by the clamped eq 5.

    Parameters
    ----------
    vertices : array_like, shape (m, 2), [m]
        Vertices of a convex polygon, counter-clockwise (as from :func:`convex_hull_2d`).

    Returns
    -------
    distance : float, [m]
    point : ndarray, shape (2,), [m]
        The point of the polygon nearest to the origin (the origin itself when inside).
    """
    v = _as_points(vertices, "vertices")
    m = len(v)
    if m == 1:
        return float(np.hypot(*v[0])), v[0].copy()
    nxt = np.roll(v, -1, axis=0)
    if m >= 3:
        # Counter-clockwise: the origin is inside when it is left of (or on) every side.
        cross = v[:, 0] * nxt[:, 1] - v[:, 1] * nxt[:, 0]
        if np.all(cross >= 0.0):
            return 0.0, np.zeros(2)
    best = (np.inf, v[0].copy())
    for i in range(m if m >= 3 else 1):
        p, _ = _closest_on_side(v[i], nxt[i])
        d = float(np.hypot(*p))
        if d < best[0]:
            best = (d, p)
    return best


def _closest_on_side(p1: Vec2, p2: Vec2) -> tuple[Vec2, float]:
    """Eqs 2-6: the point ``P = P_L1 + u (P_L2 - P_L1)`` of side ``P_L1 P_L2`` nearest the origin.

    Returns ``(P, u)`` with ``u`` clamped to [0, 1] (our addition: eq 5 alone gives the foot on
    the whole line).
    """
    (x1, y1), (x2, y2) = p1, p2
    # eq 5's denominator, written as the paper expands it
    length2 = x1 * x1 + y1 * y1 - 2.0 * (x1 * x2 + y1 * y2) + x2 * x2 + y2 * y2
    if length2 <= 0.0:
        return p1.copy(), 0.0
    u = (x1 * x1 + y1 * y1 - x1 * x2 - y1 * y2) / length2  # eq 5
    u = min(1.0, max(0.0, u))
    # eq 6 (with eq 2)
    return np.array([x1 + u * (x2 - x1), y1 + u * (y2 - y1)]), u


def _origin_in_triangle(q: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """Barycentric coordinates of the origin in triangle ``q`` (3, 2), or None when outside.

    Step 3 needs this; the paper's nearest-side construction cannot detect it.
    """
    (x0, y0), (x1, y1), (x2, y2) = q
    # Twice the signed areas of the sub-triangles opposite each vertex, with the origin.
    w0 = x1 * y2 - y1 * x2
    w1 = x2 * y0 - y2 * x0
    w2 = x0 * y1 - y0 * x1
    total = w0 + w1 + w2
    if total == 0.0:
        return None  # degenerate (collinear) triangle: no interior
    lam = np.array([w0, w1, w2]) / total
    return lam if np.all(lam >= 0.0) else None


def nearest_side(triangle: ArrayLike) -> tuple[tuple[int, int], Vec2, float]:
    """Step 2 as the paper does it (Figs 3-4): the two smallest vectors give the side; eqs 2-6.

    Parameters
    ----------
    triangle : array_like, shape (3, 2), [m]
        ``P1 = Q0, P2 = Q1, P3 = Q2``.

    Returns
    -------
    side : (int, int)
        Indices (into ``triangle``, ascending) of ``P_L1, P_L2``: the two vertices nearest the
        origin (ties go to the lower index).
    point : ndarray, shape (2,), [m]
        ``P`` on that side (eq 6, with ``u`` clamped to [0, 1]).
    u : float
        Eq 5's parameter.

    Notes
    -----
    This is the rule whose failure the module docstring describes: it is *not* always the side
    nearest to the origin.
    """
    q = _as_points(triangle, "triangle")
    if q.shape != (3, 2):
        raise InvalidInput(f"triangle must have 3 points; got {len(q)}", loc=("triangle",))
    norms2 = np.einsum("ij,ij->i", q, q)
    i, j = sorted(int(k) for k in np.argsort(norms2, kind="stable")[:2])
    p, u = _closest_on_side(q[i], q[j])
    return (i, j), p, u


def paper_distance(
    a: ArrayLike,
    b: ArrayLike,
    *,
    initial: tuple[int, int, int] | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
) -> PaperResult:
    """Distance between convex polygons ``a`` and ``b`` by the paper's 7-step GJK (§2).

    Parameters
    ----------
    a, b : array_like, shape (m_A, 2) and (m_B, 2), [m]
        Polygon vertices in a common plane (any order; their hulls are used).
    initial : (int, int, int), optional
        Step 1's triangle as indices into the vertices of ``X`` (see :func:`minkowski_difference`);
        default ``(0, m // 3, 2 * m // 3)``.
    tolerance : float, [m]
        Step 6's slack (absolute, compared with how far ``V`` lies beyond the line through ``P``
        orthogonal to ``P``); see :data:`DEFAULT_TOLERANCE`.
    max_iterations : int
        Bound on passes through step 2.

    Returns
    -------
    PaperResult
        See its docstring for the meaning of each field in each regime.

    Raises
    ------
    core.errors.InvalidInput
        Non-finite or badly shaped vertices, or an ``initial`` triangle that is not three
        distinct vertex indices of ``X``.
    """
    pa = _as_points(a, "a")
    pb = _as_points(b, "b")
    x, ia, ib = minkowski_difference(pa, pb)
    m = len(x)

    def witnesses(idx: list[int], weights: list[float]) -> tuple[Vec2, Vec2]:
        wa = sum(w * pa[ia[k]] for k, w in zip(idx, weights, strict=True))
        wb = sum(w * pb[ib[k]] for k, w in zip(idx, weights, strict=True))
        return np.asarray(wa, dtype=np.float64), np.asarray(wb, dtype=np.float64)

    if m < 3:
        # X is a point or a segment: no triangle exists for step 1; eqs 2-6 on the segment.
        if m == 1:
            p, idx, w = x[0].copy(), [0], [1.0]
        else:
            p, u = _closest_on_side(x[0], x[1])
            idx, w = [0, 1], [1.0 - u, u]
        wa, wb = witnesses(idx, w)
        return PaperResult(float(np.hypot(*p)), p, wa, wb, 1, "converged", ())

    tri = tuple(int(k) for k in (initial if initial is not None else (0, m // 3, 2 * m // 3)))
    if len(tri) != 3 or len(set(tri)) != 3 or not all(0 <= k < m for k in tri):
        raise InvalidInput(
            f"initial must be 3 distinct vertex indices of X in [0, {m - 1}]; got {initial}",
            loc=("initial",),
        )

    steps: list[PaperStep] = []
    p = x[tri[0]].copy()
    idx: list[int] = [tri[0]]
    w: list[float] = [1.0]
    for it in range(1, max_iterations + 1):
        q = x[list(tri)]
        # Steps 2-3: the origin inside the triangle means P = 0 and d(A, B) = 0.
        lam = _origin_in_triangle(q)
        if lam is not None:
            steps.append(PaperStep(tri, (), float("nan"), np.zeros(2), -1))
            wa, wb = witnesses(list(tri), [float(v) for v in lam])
            mid = 0.5 * (wa + wb)  # equal up to rounding: a point of A ∩ B
            return PaperResult(0.0, np.zeros(2), mid, mid.copy(), it, "converged", tuple(steps))
        # Step 2 the paper's way, and step 4: keep the side that holds P.
        (i, j), p, u = nearest_side(q)
        side = (tri[i], tri[j])
        idx, w = list(side), [1.0 - u, u]
        # Step 5: the support vertex among the vertices of X other than Q0, Q1, Q2.
        others = np.setdiff1d(np.arange(m), tri)
        if others.size == 0:
            steps.append(PaperStep(tri, side, u, p, -1))
            break
        dots = x[others] @ p
        k = int(others[int(np.argmin(dots))])
        steps.append(PaperStep(tri, side, u, p, k))
        # Step 6: f(V) finds P when V is not beyond the line through P orthogonal to P.
        norm_p = float(np.hypot(*p))
        if float(p @ p) - float(dots.min()) <= tolerance * norm_p:
            break
        # Step 7.
        tri = (side[0], side[1], k)
    else:
        wa, wb = witnesses(idx, w)
        return PaperResult(
            float(np.hypot(*p)), p, wa, wb, max_iterations, "max_iterations", tuple(steps)
        )
    wa, wb = witnesses(idx, w)
    return PaperResult(float(np.hypot(*p)), p, wa, wb, len(steps), "converged", tuple(steps))
