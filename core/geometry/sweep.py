"""Certified sweep of a translating convex body through a scene: first contact, least clearance.

A convex body ``A`` (a :class:`~core.geometry.Body`, as posed) is translated by a path ``p(t)``,
``t in [0, T]`` (:class:`~core.geometry.path.TranslationPath`: piecewise cubic, which every
profile of ``/plan`` is), among convex obstacles ``B_i``. With ``A(t) = A + p(t)`` and
``D(t) = min_i dist(A(t), B_i)``, :func:`sweep` answers, without sampling time:

1. the **first contact**: the first ``t*`` at which ``D`` comes down to ``margin``, with
   ``D(s) >= margin`` for every ``s < t*`` and ``margin <= dist(A(t*), B_j) <= margin +
   tolerance`` for the reported obstacle ``j``; or none, with ``D(s) >= margin`` on all of
   ``[0, T]``;
2. the **least clearance** ``min_t D(t)``, as an interval: an achieved distance
   ``min_clearance = dist(A(t_m), B_j)`` (an upper bound of the minimum) and a certified
   ``min_clearance_lower_bound``, at most ``tolerance`` below it.

Units and frames: see ``core.conventions``. The body does not rotate: its orientation, linear
map and margin are those of ``body``; at time ``t`` its origin is at ``body.position + p(t)``.

The bound that moves time forward
---------------------------------

At an instant ``t`` GJK gives the distance ``d`` and the unit normal ``n`` (from ``A(t)`` to
``B``); two support queries give the separation of the two bodies along ``n``,

    σ(t) = min_{b in B} n·b - max_{a in A(t)} n·a     (a lower bound of dist(A(t), B)).

For any later ``s`` and any ``a + p(s)`` in ``A(s)``, ``b`` in ``B``:
``|b - a - p(s)| >= n·(b - a) - n·p(s) >= σ(t) - n·(p(s) - p(t))``, so

    dist(A(s), B) >= σ(t) - n·(p(s) - p(t))       for every s.              (*)

The right side is a known piecewise cubic in ``s`` (``core.geometry.path``): the first ``s`` at
which it falls to a level is found exactly, and its least value over an interval too. This is
conservative advancement (Mirtich 1996; Zhang, Redon, Lee & Kim, "Continuous collision
detection for articulated models using Taylor models and temporal culling", 2007) with the
sharpest motion bound a translation has: it is never weaker than ``d(t) - v_max·(s - t)``
(``n·Δp <= |Δp|``) and it lets a body that slides along a face go as far as it slides. Rounding
of positions and supports is bounded and subtracted from ``σ`` (``slack``), so (*) holds in
floating point too; ``σ`` itself does not rely on GJK having converged.

Broad phase
-----------

``[0, T]`` is cut into ``CHUNKS`` equal chunks; over each, the body's AABB swept by the exact
coordinate ranges of ``p`` bounds everything the body touches, so the gap from that box to an
obstacle's AABB is a lower bound of their distance over the chunk. An obstacle whose gap to the
whole move's box exceeds the threshold at hand is never looked at; one that is near only in a
few chunks is looked at only there.

First contact (``advance``): every obstacle that may come within ``margin`` enters a queue at
the start of its first near chunk; the queue is served in time order: evaluate ``d``, ``n``,
``σ`` at the obstacle's time ``t``; if ``d <= margin + tolerance`` that is the first contact
(every other obstacle is certified up to its own, later, time); else the obstacle is certified
above ``margin`` up to the first ``s`` where (*) reaches ``margin`` and waits there (or at its
next near chunk). Approaching a face head-on, one step lands on the contact; obliquely, (*) is
the tangent of a convex function along a straight path, so the steps converge like Newton's.

Least clearance (``minimize``): branch and bound over nodes ``(obstacle, time interval)``,
lower-bounded first by the chunk gaps, then, once a node is evaluated at its midpoint, by (*)
over each half (a child keeps its parent's bound when that is higher). Nodes are expanded
lowest bound first; the search stops when the lowest bound left is within ``tolerance`` of the
best distance found, every discarded node's bound being recorded in the lower bound.

Budget and status
-----------------

Each GJK query counts as one evaluation; ``max_evaluations`` (default ``MAX_EVALUATIONS``)
bounds the work. The answer is ``certified`` when both guarantees hold in full. It is not when
the budget ran out, or (never seen in tests, possible with a GJK that did not converge) when
``σ`` could not be certified above the threshold while ``d`` was: then ``certified_until`` is
the instant up to which guarantee 1 holds, and ``min_clearance_lower_bound`` is still a valid,
looser, lower bound. Non-convergence is a status, not an exception (as in ``gjk``).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core import conventions as cv
from core.errors import InvalidInput
from core.geometry import _kernels as _k
from core.geometry import _sweep_kernels as _sk
from core.geometry.body import Body
from core.geometry.gjk import DEFAULT_TOLERANCE
from core.geometry.path import TranslationPath
from core.geometry.scene import Obstacles
from core.geometry.shapes import Box, ConvexHull

__all__ = [
    "DEFAULT_SWEEP_TOLERANCE",
    "MAX_EVALUATIONS",
    "SweepResult",
    "clearance_at",
    "sweep",
    "warm_sweep",
]

FloatArray = NDArray[np.float64]

#: [m] absolute: how close to ``margin`` the first contact is found, and how wide the certified
#: interval of the least clearance may be. A micrometre: far below any warehouse clearance, and
#: coal's own default GJK tolerance.
DEFAULT_SWEEP_TOLERANCE: Final = 1e-6
MIN_SWEEP_TOLERANCE: Final = 1e-8
MAX_SWEEP_TOLERANCE: Final = 1.0
#: Default cap on GJK queries per sweep (about a second of work on one core).
MAX_EVALUATIONS: Final = 1_000_000
#: Chunks of the broad phase over the move.
CHUNKS: Final = 64
#: GJK iteration cap inside the sweep: enough for curved bodies at 1e-11 m.
_GJK_ITERATIONS: Final = 1000
_EPS: Final = 2.220446049250313e-16


@dataclass(frozen=True, eq=False)
class SweepResult:
    """The certified sweep of a body along a path (module docstring: guarantees 1 and 2).

    Attributes
    ----------
    first_contact_time : float or None, [s]
        ``t*``; None when the body keeps ``margin`` over the whole path.
    first_contact_obstacle : int or None
        Index of the obstacle reached at ``t*``.
    first_contact_point : ndarray, shape (3,), or None, [m]
        The point of that obstacle nearest the body at ``t*`` (the contact point when
        touching).
    first_contact_position : ndarray, shape (3,), or None, [m]
        Where the body's origin is at ``t*``: ``body.position + p(t*)``.
    min_clearance : float, [m]
        The least distance found, ``dist(A(t_m), B_j)`` (an upper bound of the minimum over
        the path); ``inf`` without obstacles.
    min_clearance_lower_bound : float, [m]
        Certified: no distance along the path is below it; ``min_clearance`` minus it is at
        most ``tolerance`` when ``certified``.
    min_clearance_time : float, [s]
    min_clearance_obstacle : int or None
    certified : bool
        Both guarantees hold in full (module docstring, "Budget and status").
    certified_until : float, [s]
        Guarantee 1 holds on ``[0, certified_until)``: ``T`` or ``t*`` when certified.
    evaluations : int
        GJK queries used.
    margin, tolerance : float, [m]
        As asked; ``tolerance`` raised, if need be, to what double precision certifies at the
        scene's coordinates (``4·slack + 2·GJK tolerance``: ~1e-13 m at 100 m, ~1e-8 m at
        1e5 m).
    """

    first_contact_time: float | None
    first_contact_obstacle: int | None
    first_contact_point: FloatArray | None
    first_contact_position: FloatArray | None
    min_clearance: float
    min_clearance_lower_bound: float
    min_clearance_time: float
    min_clearance_obstacle: int | None
    certified: bool
    certified_until: float
    evaluations: int
    margin: float
    tolerance: float


def _packed(obstacles: Sequence[Body] | Obstacles) -> Obstacles:
    if isinstance(obstacles, Obstacles):
        return obstacles
    return Obstacles(obstacles)  # raises InvalidInput past MAX_OBSTACLES


def _vertices(body: Body) -> FloatArray:
    return np.zeros((0, 3)) if body._verts is None else body._verts


def _slack(body: Body, scene: Obstacles, path: TranslationPath) -> float:
    """[m] bound of the rounding in (*) and in the chunk boxes: the path's, plus 64 ulps of the
    largest coordinate of the scene and of the swept body."""
    rows = scene._rows
    scale = float(np.max(np.abs(body._row[_k.LO : _k.HI + 3]))) + 1.0
    if len(rows):
        scale = max(scale, float(np.max(np.abs(rows[:, _k.LO : _k.HI + 3]))))
    return path.rounding + 64.0 * _EPS * scale


def _check(margin: float, tolerance: float, max_evaluations: int) -> tuple[float, float, int]:
    m, tol = float(margin), float(tolerance)
    if not 0.0 <= m <= cv.MAX_LENGTH:
        raise InvalidInput(
            f"margin = {margin!r} must be a finite length in [0, {cv.MAX_LENGTH:g}] m",
            loc=("margin",),
        )
    if not MIN_SWEEP_TOLERANCE <= tol <= MAX_SWEEP_TOLERANCE:
        raise InvalidInput(
            f"tolerance = {tolerance!r} must be in [{MIN_SWEEP_TOLERANCE:g}, "
            f"{MAX_SWEEP_TOLERANCE:g}] m",
            loc=("tolerance",),
        )
    if isinstance(max_evaluations, bool) or not int(max_evaluations) >= 1:
        raise InvalidInput(
            f"max_evaluations = {max_evaluations!r} must be an integer >= 1",
            loc=("max_evaluations",),
        )
    return m, tol, int(max_evaluations)


def sweep(
    body: Body,
    obstacles: Sequence[Body] | Obstacles,
    path: TranslationPath,
    *,
    margin: float = 0.0,
    tolerance: float = DEFAULT_SWEEP_TOLERANCE,
    max_evaluations: int = MAX_EVALUATIONS,
) -> SweepResult:
    """First contact and least clearance of ``body`` translated by ``path`` (module docstring).

    Parameters
    ----------
    body : Body
        The moving body at zero displacement.
    obstacles : sequence of Body, or Obstacles
        Up to ``MAX_OBSTACLES`` fixed bodies; an :class:`~core.geometry.Obstacles` is reused
        as packed.
    path : TranslationPath
        ``p(t)`` over ``[0, T]``, [m].
    margin : float, [m]
        The clearance required: a "contact" is ``D(t)`` coming down to ``margin``.
    tolerance : float, [m]
        ``1e-8`` to ``1``; see ``DEFAULT_SWEEP_TOLERANCE``.
    max_evaluations : int
        Cap on GJK queries (``certified`` is False when it is reached).

    Returns
    -------
    SweepResult

    Raises
    ------
    InvalidInput
        ``margin``, ``tolerance`` or ``max_evaluations`` out of range; too many obstacles.

    Examples
    --------
    A unit cube slides 10 m along x past a 1 mm plate standing across its way at x = 5:

    >>> from core.geometry import Box
    >>> path = TranslationPath(np.array([0.0, 1.0]),
    ...                        np.array([[[0.0, 10.0, 0.0, 0.0], [0.0] * 4, [0.0] * 4]]))
    >>> plate = Body(Box([0.0005, 2.0, 2.0]), [5.0, 0.0, 0.0])
    >>> r = sweep(Body(Box([0.5, 0.5, 0.5]), [0.0, 0.0, 0.0]), [plate], path)
    >>> round(r.first_contact_time, 9), r.first_contact_obstacle, r.certified
    (0.44995, 0, True)
    >>> r.min_clearance <= r.tolerance, r.min_clearance_lower_bound
    (True, 0.0)
    """
    margin, tolerance, budget = _check(margin, tolerance, max_evaluations)
    scene = _packed(obstacles)
    rows, verts = scene._rows, scene._verts
    va = _vertices(body)
    duration = path.duration
    n = len(scene)
    if n == 0:
        return SweepResult(
            None, None, None, None, float("inf"), float("inf"), 0.0, None, True, duration, 0,
            margin, tolerance,
        )  # fmt: skip
    slack = _slack(body, scene, path)
    gtol = min(DEFAULT_TOLERANCE, tolerance * 1e-2)
    # no finer than double precision certifies at these coordinates (~1e-13 m at 100 m)
    tolerance = max(tolerance, 4.0 * slack + 2.0 * gtol)
    edges = np.linspace(0.0, duration, CHUNKS + 1)
    boxes = _sk.chunk_boxes(path.breaks, path.coefficients, body._row, edges, slack)
    gaps = np.empty((n, CHUNKS))
    grown = np.zeros(n, dtype=np.uint8)
    args = (body._row, va, rows, verts, path.breaks, path.coefficients, edges, boxes, gaps, grown)
    status, used, until, hit, hit_time, point, best, best_t, best_i = _sk.advance(
        *args, margin, tolerance, slack, gtol, _GJK_ITERATIONS, budget
    )
    status2, used2, best, best_t, best_i, lower = _sk.minimize(
        *args, tolerance, slack, gtol, _GJK_ITERATIONS, max(budget - used, 0), best, best_t, best_i
    )
    contact = hit >= 0
    return SweepResult(
        first_contact_time=float(hit_time) if contact else None,
        first_contact_obstacle=int(hit) if contact else None,
        first_contact_point=point.copy() if contact else None,
        first_contact_position=body.position + path.position(hit_time)[0] if contact else None,
        min_clearance=float(best),
        min_clearance_lower_bound=float(lower),
        min_clearance_time=float(best_t),
        min_clearance_obstacle=int(best_i) if best_i >= 0 else None,
        certified=status == _sk.OK and status2 == _sk.OK,
        certified_until=float(until),
        evaluations=int(used + used2),
        margin=margin,
        tolerance=tolerance,
    )


def clearance_at(
    body: Body, obstacles: Sequence[Body] | Obstacles, path: TranslationPath, times: ArrayLike
) -> tuple[FloatArray, NDArray[np.int64]]:
    """The exact least distance [m] and the nearest obstacle at each of ``times`` [s] (clipped
    to the path): a curve for drawing and inspection, not the basis of any guarantee.

    Returns
    -------
    distance : ndarray, shape (k,), [m]
        GJK distances (tolerance 1e-9 m); ``inf`` without obstacles.
    obstacle : ndarray of int, shape (k,)
        Index of the nearest obstacle (-1 without obstacles).
    """
    scene = _packed(obstacles)
    t = np.clip(np.atleast_1d(np.asarray(times, dtype=np.float64)), 0.0, path.duration)
    if len(scene) == 0:
        return np.full(t.size, np.inf), np.full(t.size, -1, dtype=np.int64)
    return _sk.clearance_at(
        body._row, _vertices(body), scene._rows, scene._verts, path.breaks,
        path.coefficients, np.ascontiguousarray(t), DEFAULT_TOLERANCE, 128,
    )  # fmt: skip


def warm_sweep() -> float:
    """Compile (or load from numba's cache) the sweep's kernels: one small sweep and curve per
    kind of moving body (with and without vertices). Seconds taken: about 30 on a machine
    without the cache, a fraction of a second with it. Call it after
    ``core.geometry.warmup`` (the sweep calls its kernels) and before the first request."""
    t0 = time.perf_counter()
    path = TranslationPath(
        np.array([0.0, 1.0]), np.array([[[0.0, 1.0, 0.0, 0.0]] + [[0.0] * 4] * 2])
    )
    hull = ConvexHull(
        np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.0, 0.2, 0.0], [0.0, 0.0, 0.2]])
    )
    scene = [
        Body(Box(np.array([0.1, 1.0, 1.0])), np.array([0.8, 0.0, 0.0])),
        Body(hull, np.zeros(3)),
    ]
    for shape in (Box(np.array([0.1, 0.1, 0.1])), hull):
        body = Body(shape, np.array([0.0, 0.0, -1.0]))
        sweep(body, scene, path, margin=0.01)
        clearance_at(body, scene, path, np.array([0.0, 1.0]))
    return time.perf_counter() - t0
