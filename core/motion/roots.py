"""Real roots of a polynomial of degree <= 4 on an interval, isolated between critical points.

The roots of ``p`` on ``[lo, hi]`` are found between consecutive roots of ``p'`` (found the same
way, down to a quadratic in closed form): on each such piece ``p`` is monotone, so a sign change
brackets exactly one root, which a safeguarded Newton iteration (bisection when Newton leaves the
bracket) finds to the last bits. A critical point where ``|p|`` is at rounding level is a double
root (a tangency), kept as well. This never misses a simple root, unlike a fixed grid, and needs
no complex arithmetic, unlike the companion matrix; it is the standard isolation scheme (e.g.
Press et al., Numerical Recipes, §9.5, on bracketing). Compiled with numba.

Most calls (the step-1 polynomials of ``core.motion.third_order_steps``, six per axis) have no
root or one in the interval: Descartes' rule of signs on the Bernstein coefficients over the
interval (:func:`_sign_variations`) settles those first, for a tenth of the work (0 changes: no
root; 1: exactly one, bracketed by the ends); the isolation above runs only when it cannot.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["polyval", "real_roots"]

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}

#: Relative size [-] of ``|p(x)|`` against ``sum |c_k x^k|`` below which ``x`` counts as a root:
#: the rounding of evaluating ``p`` is a few ulp of that sum.
ROOT_RTOL = 1e-13


@njit(**_JIT)
def polyval(c, x):
    """``c[0]·x^4 + ... + c[4]`` (Horner) for a 5-tuple ``c`` (leading zeros for lower degrees)."""
    return (((c[0] * x + c[1]) * x + c[2]) * x + c[3]) * x + c[4]


@njit(**_JIT)
def _magnitude(c, x):
    ax = abs(x)
    return (((abs(c[0]) * ax + abs(c[1])) * ax + abs(c[2])) * ax + abs(c[3])) * ax + abs(c[4])


@njit(**_JIT)
def _derivative(c):
    return 0.0, 4.0 * c[0], 3.0 * c[1], 2.0 * c[2], c[3]


@njit(**_JIT)
def _quadratic(a, b, c, lo, hi, out, at):
    """Roots of ``a·x² + b·x + c`` in ``[lo, hi]`` into ``out[at:]``, sorted; the new end."""
    n = at
    if a == 0.0:
        if b != 0.0 and lo <= -c / b <= hi:
            out[n] = -c / b
            n += 1
        return n
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        # a double root lost to rounding shows as a slightly negative discriminant
        if disc < -1e-14 * (b * b + abs(4.0 * a * c)):
            return n
        disc = 0.0
    q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
    r1, r2 = (q / a, c / q) if q != 0.0 else (0.0, 0.0)
    for r in (min(r1, r2), max(r1, r2)):
        if lo <= r <= hi and (n == at or r != out[n - 1]):
            out[n] = r
            n += 1
    return n


@njit(**_JIT)
def _bracketed(c, d, a, b, fa, fb):
    """The root of ``c`` in ``[a, b]`` where ``c`` changes sign once (``fa = c(a)``,
    ``fb = c(b)``).

    Newton from the secant point, the bracket shrunk at every step; a Newton step that leaves
    it is replaced by bisection. Converged when a Newton step moves less than 2 ulp (tested
    before the bracket, which one-sided convergence pins to the iterate itself).
    """
    x = a - fa * (b - a) / (fb - fa)
    if not a < x < b:
        x = 0.5 * (a + b)
    for _ in range(100):
        fx = polyval(c, x)
        if fx == 0.0:
            return x
        if (fx < 0.0) == (fa < 0.0):
            a, fa = x, fx
        else:
            b = x
        dx = polyval(d, x)
        if dx != 0.0:
            step = x - fx / dx
            if abs(step - x) <= 4.5e-16 * abs(x) + 1e-300:
                return min(max(step, a), b)
            if a < step < b:
                x = step
                continue
        x = 0.5 * (a + b)
        if b - a <= 4.5e-16 * max(abs(a), abs(b)):
            return x
    return x


@njit(**_JIT)
def _isolate(c, d, lo, hi, crit, start, stop, out, at):
    """Roots of ``c`` in ``[lo, hi]`` into ``out[at:]``, given the sorted roots
    ``crit[start:stop]`` of ``d = c'``; the new end."""
    n = at
    prev_x, prev = lo, polyval(c, lo)
    k = start
    while True:
        x = crit[k] if k < stop else hi
        if k < stop and not lo < x < hi:
            k += 1
            continue
        fx = polyval(c, x) if k > start or x != lo else prev
        if k == start and abs(prev) <= ROOT_RTOL * _magnitude(c, lo):
            out[n] = lo  # a root at the lower end
            n += 1
        if abs(fx) <= ROOT_RTOL * _magnitude(c, x):
            if n == at or out[n - 1] != x:  # a root at a cut: a tangency, or the upper end
                out[n] = x
                n += 1
        elif (
            prev != 0.0
            and (prev < 0.0) != (fx < 0.0)
            and abs(prev) > ROOT_RTOL * _magnitude(c, prev_x)
        ):
            r = _bracketed(c, d, prev_x, x, prev, fx)
            if n == at or out[n - 1] != r:
                out[n] = r
                n += 1
        if k >= stop:
            return n
        prev_x, prev = x, fx
        k += 1


@njit(**_JIT)
def _sign_variations(c, lo, hi):
    """Sign changes of ``p``'s Bernstein coefficients on ``[lo, hi]`` (-1: a coefficient at
    rounding level, or ``lo = hi``, so no conclusion).

    By Descartes' rule in the Bernstein basis, ``p`` has as many roots in ``(lo, hi)`` as sign
    changes, or fewer by an even number; 0 excludes a root and 1 proves exactly one (and its
    bracket). The coefficients come from the Taylor shift of ``p`` to ``lo`` (synthetic
    division), scaled to ``t = (x - lo)/(hi - lo)`` in [0, 1].
    """
    w = hi - lo
    if not w > 0.0:
        return -1
    # a[k]: coefficient of t^k of p(lo + w·t)
    a4, a3, a2, a1, a0 = c[0], c[1], c[2], c[3], c[4]
    a0 = (((a4 * lo + a3) * lo + a2) * lo + a1) * lo + a0
    a1 = ((4.0 * a4 * lo + 3.0 * a3) * lo + 2.0 * a2) * lo + a1
    a2 = (6.0 * a4 * lo + 3.0 * a3) * lo + a2
    a3 = 4.0 * a4 * lo + a3
    a1, a2, a3, a4 = a1 * w, a2 * w * w, a3 * w**3, a4 * w**4
    b = (a0, a0 + 0.25 * a1, a0 + 0.5 * a1 + a2 / 6.0, a0 + 0.75 * a1 + 0.5 * a2 + 0.25 * a3,
         a0 + a1 + a2 + a3 + a4)  # fmt: skip
    tol = ROOT_RTOL * (abs(a0) + abs(a1) + abs(a2) + abs(a3) + abs(a4)) * 64.0
    n = 0
    for k in range(5):
        if abs(b[k]) <= tol:
            return -1
        if k > 0 and (b[k] < 0.0) != (b[k - 1] < 0.0):
            n += 1
    return n


@njit(**_JIT)
def real_roots(c, lo, hi, out):
    """Sorted real roots of ``c[0]·x^4 + ... + c[4]`` (a 5-tuple; leading zeros lower the
    degree) in ``[lo, hi]``, into ``out`` (length >= 12: the first 8 entries are workspace);
    returns their count, the roots being ``out[8:8 + count]``.

    A polynomial identically zero has no isolated roots.
    """
    if lo > hi or (c[0] == 0.0 and c[1] == 0.0 and c[2] == 0.0 and c[3] == 0.0):
        return 0
    d1 = _derivative(c)
    variations = _sign_variations(c, lo, hi)
    if variations == 0:
        return 0
    if variations == 1:  # exactly one root, inside: p(lo) and p(hi) of opposite signs
        out[8] = _bracketed(c, d1, lo, hi, polyval(c, lo), polyval(c, hi))
        return 1
    d2 = _derivative(d1)
    # roots of p'' (a quadratic) -> of p' (a cubic) between them -> of p between those
    n2 = _quadratic(d2[2], d2[3], d2[4], lo, hi, out, 0)
    n1 = _isolate(d1, d2, lo, hi, out, 0, n2, out, 4)
    return _isolate(c, d1, lo, hi, out, 4, n1, out, 8) - 8
