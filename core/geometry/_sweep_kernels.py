"""Compiled loops of the certified sweep (``core.geometry.sweep``): broad phase, conservative
advancement to the first contact, branch and bound for the least clearance.

Private module; the math and the guarantees are in ``core.geometry.sweep``'s docstring. Bodies are
the packed rows of ``core.geometry._kernels``; the moving body's row is copied and its position
(and AABB) shifted by the path's displacement at each instant evaluated.

Heaps are arrays whose column 0 is the key (a binary min-heap on it): the advancement's heap
holds ``[time, obstacle]`` (one entry per obstacle), the branch and bound's
``[lower bound, obstacle, t0, t1]`` (``t0 < 0`` marks an obstacle's root, not yet split into
chunks).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from core.geometry import _kernels as _k
from core.geometry.path import first_crossing, max_projection, piece_of, position

_JIT = {"cache": True, "nogil": True, "error_model": "numpy", "boundscheck": False}
_EPS = 2.220446049250313e-16

#: Status codes of the loops.
OK = 0
BUDGET = 1  # the evaluation budget ran out
STALLED = 2  # a lower bound could not be certified above the threshold (GJK not converged)


# ---- heaps --------------------------------------------------------------------------------------


@njit(**_JIT)
def _swap(h, i, j):
    for c in range(h.shape[1]):
        h[i, c], h[j, c] = h[j, c], h[i, c]


@njit(**_JIT)
def _push(h, size, row):
    """Push ``row`` (its key first); returns the heap (grown when full) and the new size."""
    if size == h.shape[0]:
        bigger = np.empty((2 * h.shape[0] + 16, h.shape[1]))
        bigger[:size] = h[:size]
        h = bigger
    for c in range(h.shape[1]):
        h[size, c] = row[c]
    i = size
    while i > 0:
        parent = (i - 1) // 2
        if h[parent, 0] <= h[i, 0]:
            break
        _swap(h, i, parent)
        i = parent
    return h, size + 1


@njit(**_JIT)
def _pop(h, size):
    """Remove the root (read it first); returns the new size."""
    size -= 1
    if size > 0:
        for c in range(h.shape[1]):
            h[0, c] = h[size, c]
        i = 0
        while True:
            left = 2 * i + 1
            if left >= size:
                break
            c = left
            if left + 1 < size and h[left + 1, 0] < h[left, 0]:
                c = left + 1
            if h[c, 0] >= h[i, 0]:
                break
            _swap(h, i, c)
            i = c
    return size


# ---- geometry -----------------------------------------------------------------------------------


@njit(**_JIT)
def place(base, moved, p):
    """``moved`` = the packed row ``base`` translated by ``p`` (position and AABB)."""
    for c in range(3):
        moved[_k.T + c] = base[_k.T + c] + p[c]
        moved[_k.LO + c] = base[_k.LO + c] + p[c]
        moved[_k.HI + c] = base[_k.HI + c] + p[c]


@njit(**_JIT)
def evaluate(moved, va, row, verts, gtol, maxit, out, ws):
    """GJK distance ``d`` [m], unit normal ``n`` (a -> b) and the support-plane bound ``σ``.

    ``σ = min_{b in B} n·b - max_{a in A} n·a`` from two support queries: a lower bound of the
    distance for any unit ``n`` (every pair of points is at least that far apart along ``n``),
    tight (``d - σ <= GJK tolerance``) when ``n`` is GJK's normal. ``d = 0``: touching or
    overlapping, ``σ = -inf``.
    """
    rt = _k._tup(moved)
    ro = _k._tup(row)
    _k.pair_into(rt, va, ro, verts, gtol, maxit, 0, out, ws)
    d = out[_k.O_DIST]
    if not d > 0.0:
        return 0.0, 0.0, 0.0, 1.0, -np.inf
    nx, ny, nz = out[_k.O_N], out[_k.O_N + 1], out[_k.O_N + 2]
    length = math.sqrt(nx * nx + ny * ny + nz * nz)
    nx, ny, nz = nx / length, ny / length, nz / length
    ax, ay, az = _k.support_world(rt, va, nx, ny, nz)
    bx, by, bz = _k.support_world(ro, verts, -nx, -ny, -nz)
    sigma = (nx * bx + ny * by + nz * bz - ro[_k.RAD]) - (nx * ax + ny * ay + nz * az + rt[_k.RAD])
    return d, nx, ny, nz, sigma


@njit(**_JIT)
def chunk_boxes(breaks, coef, base, edges, slack):
    """Per chunk ``[edges[k], edges[k+1]]``, the AABB swept by the body: its AABB at zero
    displacement plus the exact range of each coordinate over the chunk; rows ``lo(3), hi(3)``."""
    k_count = edges.size - 1
    boxes = np.empty((k_count, 6))
    e = np.zeros(3)
    for k in range(k_count):
        for c in range(3):
            e[:] = 0.0
            e[c] = 1.0
            hi = max_projection(breaks, coef, e, 0.0, edges[k], edges[k + 1])
            e[c] = -1.0
            lo = -max_projection(breaks, coef, e, 0.0, edges[k], edges[k + 1])
            boxes[k, c] = base[_k.LO + c] + lo - slack
            boxes[k, 3 + c] = base[_k.HI + c] + hi + slack
    return boxes


@njit(inline="always", **_JIT)
def _gap(box, rows, i):
    """Distance between an AABB ``box`` (lo, hi) and obstacle ``i``'s AABB: a lower bound of the
    distance between anything inside them (shrunk by a few ulps against rounding)."""
    g2 = 0.0
    for c in range(3):
        g = max(rows[i, _k.LO + c] - box[3 + c], box[c] - rows[i, _k.HI + c], 0.0)
        g2 += g * g
    return math.sqrt(g2) * (1.0 - 8.0 * _EPS)


@njit(**_JIT)
def _grow(gaps, grown, boxes, rows, i):
    """Fill row ``i`` of the chunk gaps once."""
    if grown[i] == 0:
        for k in range(boxes.shape[0]):
            gaps[i, k] = _gap(boxes[k], rows, i)
        grown[i] = 1


@njit(**_JIT)
def _next_chunk(gaps, i, k, level):
    """The first chunk ``>= k`` whose gap to obstacle ``i`` is ``<= level``; -1 if none."""
    for j in range(k, gaps.shape[1]):
        if gaps[i, j] <= level:
            return j
    return -1


@njit(**_JIT)
def whole_box(boxes):
    out = np.empty(6)
    for c in range(3):
        out[c] = boxes[:, c].min()
        out[3 + c] = boxes[:, 3 + c].max()
    return out


# ---- first contact: conservative advancement in time order --------------------------------------


@njit(**_JIT)
def advance(ra, va, rows, verts, breaks, coef, edges, boxes, gaps, grown, margin, tol, slack,
            gtol, maxit, budget):  # fmt: skip
    """Conservative advancement of every obstacle that can come within ``margin``.

    Returns ``(status, evaluations, until, contact_obstacle, contact_time, point (3),
    best_distance, best_time, best_obstacle)``: ``contact_obstacle = -1`` when no obstacle comes
    within ``margin + tol`` on ``[0, until]``; ``until`` is the path's duration unless the
    budget ran out or a bound stalled.
    """
    n = rows.shape[0]
    duration = edges[-1]
    heap = np.empty((max(n, 1), 2))
    size = 0
    everything = whole_box(boxes)
    row = np.empty(2)
    for i in range(n):
        if _gap(everything, rows, i) > margin:
            continue
        _grow(gaps, grown, boxes, rows, i)
        k = _next_chunk(gaps, i, 0, margin)
        if k >= 0:
            row[0], row[1] = edges[k], i
            heap, size = _push(heap, size, row)
    moved = ra.copy()
    out = np.zeros(_k.OUT)
    ws = np.zeros(_k.WS)
    point = np.zeros(3)
    status, evaluations, until = OK, 0, duration
    hit, hit_time = -1, np.inf
    best, best_time, best_i = np.inf, 0.0, -1
    while size > 0:
        t, i = heap[0, 0], int(heap[0, 1])
        if evaluations >= budget:
            status, until = BUDGET, t
            break
        size = _pop(heap, size)
        p = position(breaks, coef, t)
        place(ra, moved, p)
        d, nx, ny, nz, sigma = evaluate(moved, va, rows[i], verts, gtol, maxit, out, ws)
        evaluations += 1
        if d < best:
            best, best_time, best_i = d, t, i
        if d <= margin + tol:
            hit, hit_time, until = i, t, t
            for c in range(3):
                point[c] = out[_k.O_WB + c]
            break
        level = sigma - slack - margin
        if not level > 0.0:
            status, until = STALLED, t
            break
        s, crossed = first_crossing(breaks, coef, t, nx, ny, nz, level)
        if not crossed:
            continue
        if not s > t:
            status, until = STALLED, t
            break
        k = _next_chunk(gaps, i, piece_of(edges, s), margin)
        if k < 0:
            continue
        row[0], row[1] = max(s, edges[k]), i
        heap, size = _push(heap, size, row)
    return (status, evaluations, until, hit, hit_time, point, best, best_time, best_i)


# ---- least clearance: branch and bound on (obstacle, time interval) -----------------------------


@njit(**_JIT)
def minimize(ra, va, rows, verts, breaks, coef, edges, boxes, gaps, grown, tol, slack, gtol,
             maxit, budget, best, best_time, best_i):  # fmt: skip
    """The least distance over the path and all obstacles, certified to ``tol``.

    Nodes ``(obstacle, [t0, t1])`` are expanded in increasing order of their lower bound; a node
    is evaluated at its midpoint and split in two, each half bounded by the support plane found
    there; the search stops when the least bound left is within ``tol`` of the best distance
    found (``best``, seeded by the caller). Returns ``(status, evaluations, best, best_time,
    best_obstacle, lower_bound)``: the true minimum lies in ``[lower_bound, best]``.
    """
    n = rows.shape[0]
    duration = edges[-1]
    width = 16.0 * _EPS * max(duration, 1e-300)
    heap = np.empty((max(n, 1) + 16, 4))
    size = 0
    everything = whole_box(boxes)
    row = np.empty(4)
    for i in range(n):
        row[0], row[1], row[2], row[3] = _gap(everything, rows, i), i, -1.0, -1.0
        heap, size = _push(heap, size, row)
    moved = ra.copy()
    out = np.zeros(_k.OUT)
    ws = np.zeros(_k.WS)
    normal = np.empty(3)
    status, evaluations = OK, 0
    lower = np.inf
    while size > 0:
        bound, i, t0, t1 = heap[0, 0], int(heap[0, 1]), heap[0, 2], heap[0, 3]
        if bound >= best - tol:
            lower = min(lower, bound)
            break
        if evaluations >= budget:
            status = BUDGET
            lower = min(lower, bound)
            break
        size = _pop(heap, size)
        if t0 < 0.0:  # an obstacle's root: split into the chunks it may come near
            _grow(gaps, grown, boxes, rows, i)
            for k in range(boxes.shape[0]):
                g = gaps[i, k]
                if g < best - tol:
                    row[0], row[1], row[2], row[3] = g, i, edges[k], edges[k + 1]
                    heap, size = _push(heap, size, row)
                else:
                    lower = min(lower, g)
            continue
        tm = 0.5 * (t0 + t1)
        p = position(breaks, coef, tm)
        place(ra, moved, p)
        d, nx, ny, nz, sigma = evaluate(moved, va, rows[i], verts, gtol, maxit, out, ws)
        evaluations += 1
        if d < best:
            best, best_time, best_i = d, tm, i
        if not d > 0.0:
            lower = 0.0
            break
        normal[0], normal[1], normal[2] = nx, ny, nz
        base = nx * p[0] + ny * p[1] + nz * p[2]
        for half in range(2):
            a, b = (t0, tm) if half == 0 else (tm, t1)
            plane = sigma - slack - max_projection(breaks, coef, normal, base, a, b)
            child = max(bound, plane)
            if child >= best - tol or b - a <= width:
                lower = min(lower, child)
            else:
                row[0], row[1], row[2], row[3] = child, i, a, b
                heap, size = _push(heap, size, row)
    return status, evaluations, best, best_time, best_i, max(0.0, min(lower, best))


# ---- the clearance at given instants, for drawing -----------------------------------------------


@njit(**_JIT)
def clearance_at(ra, va, rows, verts, breaks, coef, times, gtol, maxit):
    """Exact least distance and nearest obstacle at each time (the scene query, branch and
    bound on the AABB gaps): ``(distance (k,), obstacle (k,))``."""
    k = times.size
    n = rows.shape[0]
    dist = np.empty(k)
    nearest = np.empty(k, dtype=np.int64)
    moved = ra.copy()
    out = np.empty((n, _k.OUT))
    done = np.zeros(n, dtype=np.uint8)
    for j in range(k):
        place(ra, moved, position(breaks, coef, times[j]))
        best_i, best_d, _ = _k.scene(moved, va, rows, verts, gtol, maxit, 0, 0.0, out, done)
        dist[j] = best_d
        nearest[j] = best_i
    return dist, nearest
