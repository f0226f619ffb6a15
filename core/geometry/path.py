"""A translation path: a body's displacement in the world, piecewise cubic in time.

Every profile of ``/plan`` moves each axis along a piecewise polynomial of degree <= 3 (the
n-period trapezoid and the second-order state-to-state profiles are piecewise quadratic, the
jerk-limited ones piecewise cubic, waypoint chains concatenations of these), so a body carried
by up to three axes is translated by

    p(t) = C[k, :, 0] + C[k, :, 1]·τ + C[k, :, 2]·τ² + C[k, :, 3]·τ³,   τ = t - breaks[k],

for ``breaks[k] <= t < breaks[k+1]`` (the last piece also holds at ``t = breaks[-1]``; a
zero-length last piece carries the exact end state). Units: see ``core.conventions``.

What the sweep needs from a path is not a speed bound but something sharper: for a unit
direction ``n`` and an instant ``t``, the exact maximum of the displacement along ``n``,

    max_{s in [t0, t1]} n·(p(s) - p(t)),

and the first instant after ``t`` at which ``n·(p(s) - p(t))`` reaches a given value ``c``. On
one piece ``n·p`` is a cubic ``g(τ)``; its maximum over an interval is at an end or at a root
of ``g'(τ) = 0`` (a quadratic, solved without cancellation), and between two consecutive such
points ``g`` is monotone, so the first crossing is bracketed and found by bisection from the
safe side. This dominates the classic bound ``|p(s) - p(t)| <= v_max·(s - t)`` (``n·Δp <=
|Δp| <= ∫|v|``), and is exact where it matters: a body sliding parallel to a face has
``n·Δp = 0`` however fast it goes.

Rounding: positions are evaluated by Horner's rule from the piece start, so ``n·p`` is off by a
few ulps of the coordinates (~1e-14 m at warehouse scale); :attr:`TranslationPath.rounding` is a
bound of that error, which the sweep subtracts from every clearance it certifies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput

__all__ = ["TranslationPath"]

FloatArray = NDArray[np.float64]
_JIT = {"cache": True, "nogil": True, "error_model": "numpy", "boundscheck": False}
_EPS = 2.220446049250313e-16


@dataclass(frozen=True, eq=False)
class TranslationPath:
    """A piecewise cubic translation over ``[0, duration]`` (module docstring).

    Attributes
    ----------
    breaks : ndarray, shape (k + 1,), [s]
        Non-decreasing, ``breaks[0] = 0``, ``breaks[-1] = duration``.
    coefficients : ndarray, shape (k, 3, 4)
        Per piece and world coordinate, the cubic in ``τ = t - breaks[piece]``: [m], [m/s],
        [m/s²], [m/s³].
    """

    breaks: FloatArray
    coefficients: FloatArray

    def __post_init__(self) -> None:
        b = np.ascontiguousarray(self.breaks, dtype=np.float64)
        c = np.ascontiguousarray(self.coefficients, dtype=np.float64)
        if b.ndim != 1 or b.size < 2 or c.shape != (b.size - 1, 3, 4):
            raise InvalidInput(
                f"a path needs k + 1 >= 2 breaks and (k, 3, 4) coefficients, got breaks of "
                f"shape {b.shape} and coefficients of shape {c.shape}",
                loc=("path",),
            )
        if not (np.all(np.isfinite(b)) and np.all(np.isfinite(c))):
            raise InvalidInput("a path's breaks and coefficients must be finite", loc=("path",))
        if b[0] != 0.0 or np.any(np.diff(b) < 0.0):
            raise InvalidInput("a path's breaks must start at 0 and never decrease", loc=("path",))
        object.__setattr__(self, "breaks", b)
        object.__setattr__(self, "coefficients", c)

    @property
    def duration(self) -> float:
        """[s] the end of the path."""
        return float(self.breaks[-1])

    @property
    def rounding(self) -> float:
        """[m] a bound of the rounding error of ``n·p(t)`` for a unit ``n``: 64 ulps of the
        largest coordinate the path reaches (Horner's rule on terms no larger than that)."""
        lo, hi = self.box(0.0, self.duration)
        scale = float(np.max(np.abs(np.concatenate([lo, hi])))) + 1.0
        return 64.0 * _EPS * scale

    def position(self, times: ArrayLike) -> FloatArray:
        """The displacement at each time, [m], shape (len(times), 3); times are clipped to
        ``[0, duration]``."""
        t = np.atleast_1d(np.asarray(times, dtype=np.float64))
        out = np.empty((t.size, 3))
        for j, tj in enumerate(t.tolist()):
            out[j] = position(self.breaks, self.coefficients, min(max(tj, 0.0), self.duration))
        return out

    def box(self, t0: float, t1: float) -> tuple[FloatArray, FloatArray]:
        """Least and greatest displacement per coordinate over ``[t0, t1]``, [m], each (3,)."""
        lo, hi = np.empty(3), np.empty(3)
        for c in range(3):
            n = np.zeros(3)
            n[c] = 1.0
            hi[c] = max_projection(self.breaks, self.coefficients, n, 0.0, t0, t1)
            lo[c] = -max_projection(self.breaks, self.coefficients, -n, 0.0, t0, t1)
        return lo, hi


# ---- kernels -----------------------------------------------------------------------------------


@njit(**_JIT)
def piece_of(breaks, t):
    """The last piece whose start is ``<= t`` (piece 0 for ``t <= 0``), in ``[0, k - 1]``."""
    lo, hi = 0, breaks.size - 2
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if breaks[mid] <= t:
            lo = mid
        else:
            hi = mid - 1
    return lo


@njit(**_JIT)
def position(breaks, coef, t):
    """``p(t)`` as an array of 3 [m] (module docstring)."""
    k = piece_of(breaks, t)
    tau = t - breaks[k]
    out = np.empty(3)
    for c in range(3):
        out[c] = coef[k, c, 0] + tau * (coef[k, c, 1] + tau * (coef[k, c, 2] + tau * coef[k, c, 3]))
    return out


@njit(inline="always", **_JIT)
def _cubic(g0, g1, g2, g3, tau):
    return g0 + tau * (g1 + tau * (g2 + tau * g3))


@njit(inline="always", **_JIT)
def _projected(coef, k, nx, ny, nz, j):
    return nx * coef[k, 0, j] + ny * coef[k, 1, j] + nz * coef[k, 2, j]


@njit(**_JIT)
def _critical_points(g1, g2, g3, u, w, out):
    """Roots of ``g'(τ) = g1 + 2·g2·τ + 3·g3·τ²`` strictly inside ``(u, w)``, sorted, into
    ``out``; returns how many (0 to 2). Cancellation-free quadratic formula."""
    a, b, c = 3.0 * g3, 2.0 * g2, g1
    count = 0
    if a == 0.0:
        if b != 0.0:
            r = -c / b
            if u < r < w:
                out[0] = r
                count = 1
        return count
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return 0
    q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
    r1 = q / a
    r2 = c / q if q != 0.0 else r1
    if r1 > r2:
        r1, r2 = r2, r1
    if u < r1 < w:
        out[count] = r1
        count += 1
    if u < r2 < w and r2 != r1:
        out[count] = r2
        count += 1
    return count


@njit(**_JIT)
def max_projection(breaks, coef, n, base, t0, t1):
    """``max_{s in [t0, t1]} n·p(s) - base`` [m]: ends and critical points of each piece."""
    nx, ny, nz = n[0], n[1], n[2]
    if t1 < t0:
        t0, t1 = t1, t0
    roots = np.empty(2)
    best = -np.inf
    k = piece_of(breaks, t0)
    last = breaks.size - 2
    while True:
        a = breaks[k]
        u = max(t0, a) - a
        end = breaks[k + 1] if k < last else t1
        w = min(t1, end) - a
        if w < u:
            w = u
        g0 = _projected(coef, k, nx, ny, nz, 0) - base
        g1 = _projected(coef, k, nx, ny, nz, 1)
        g2 = _projected(coef, k, nx, ny, nz, 2)
        g3 = _projected(coef, k, nx, ny, nz, 3)
        best = max(best, _cubic(g0, g1, g2, g3, u), _cubic(g0, g1, g2, g3, w))
        for j in range(_critical_points(g1, g2, g3, u, w, roots)):
            best = max(best, _cubic(g0, g1, g2, g3, roots[j]))
        if k >= last or breaks[k + 1] > t1:
            return best
        k += 1


@njit(**_JIT)
def first_crossing(breaks, coef, t, nx, ny, nz, level):
    """The first instant ``s >= t`` with ``n·(p(s) - p(t)) >= level`` (``level > 0``).

    Returns ``(s, crossed)``. ``crossed = False``: the displacement stays below ``level`` on
    all of ``[t, duration]`` (``s = duration``). Otherwise it stays below on ``[t, s]`` (closed)
    and reaches ``level`` within a few ulps of time after ``s``: the crossing is bracketed on a
    monotone stretch of a piece's cubic and bisected, ``s`` kept on the safe side.
    """
    k = piece_of(breaks, t)
    last = breaks.size - 2
    tau = t - breaks[k]
    base = 0.0
    for c, nc in enumerate((nx, ny, nz)):
        base += nc * (
            coef[k, c, 0] + tau * (coef[k, c, 1] + tau * (coef[k, c, 2] + tau * coef[k, c, 3]))
        )
    pts = np.empty(4)
    roots = np.empty(2)
    while True:
        a = breaks[k]
        u = max(t, a) - a
        w = max(breaks[k + 1] - a, u)
        g0 = _projected(coef, k, nx, ny, nz, 0) - base
        g1 = _projected(coef, k, nx, ny, nz, 1)
        g2 = _projected(coef, k, nx, ny, nz, 2)
        g3 = _projected(coef, k, nx, ny, nz, 3)
        if _cubic(g0, g1, g2, g3, u) >= level:
            # a jump at a piece start (an axis's exact end state): safe up to the break only
            return a + u, True
        m = _critical_points(g1, g2, g3, u, w, roots)
        pts[0] = u
        for j in range(m):
            pts[1 + j] = roots[j]
        pts[1 + m] = w
        for j in range(m + 1):
            lo, hi = pts[j], pts[j + 1]
            if _cubic(g0, g1, g2, g3, hi) < level:
                continue
            # monotone on [lo, hi], below level at lo, at or above it at hi
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                if mid <= lo or mid >= hi:
                    break
                if _cubic(g0, g1, g2, g3, mid) < level:
                    lo = mid
                else:
                    hi = mid
            return a + lo, True
        if k >= last:
            return breaks[last + 1], False
        k += 1
