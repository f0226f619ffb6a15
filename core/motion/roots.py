"""Real roots of a polynomial of degree <= 4 on an interval, isolated between critical points.

The roots of ``p`` on ``[lo, hi]`` are found between consecutive roots of ``p'`` (found the same
way, down to a quadratic in closed form): on each such piece ``p`` is monotone, so a sign change
brackets exactly one root, which a safeguarded Newton iteration (bisection when Newton leaves the
bracket) finds to the last bits. A critical point where ``|p|`` is at rounding level is a double
root (a tangency), kept as well. This never misses a simple root, unlike a fixed grid, and needs
no complex arithmetic, unlike the companion matrix; it is the standard isolation scheme (e.g.
Press et al., Numerical Recipes, §9.5, on bracketing). Compiled with numba.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["polyval", "real_roots"]

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}

#: Relative size [-] of ``|p(x)|`` against ``sum |c_k x^k|`` below which ``x`` counts as a root:
#: the rounding of evaluating ``p`` is a few ulp of that sum.
ROOT_RTOL = 1e-13


@njit(**_JIT)
def polyval(c, x):
    """``c[0]·x^n + ... + c[n]`` (Horner)."""
    r = 0.0
    for a in c:
        r = r * x + a
    return r


@njit(**_JIT)
def _magnitude(c, x):
    r, ax = 0.0, abs(x)
    for a in c:
        r = r * ax + abs(a)
    return r


@njit(**_JIT)
def _derivative(c):
    n = c.size - 1
    d = np.empty(n)
    for k in range(n):
        d[k] = c[k] * (n - k)
    return d


@njit(**_JIT)
def _quadratic(a, b, c, lo, hi, out):
    """Roots of ``a·x² + b·x + c`` in ``[lo, hi]`` into ``out``, sorted; their count."""
    n = 0
    if a == 0.0:
        if b != 0.0 and lo <= -c / b <= hi:
            out[0] = -c / b
            n = 1
        return n
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        # a double root lost to rounding shows as a slightly negative discriminant
        if disc < -1e-14 * (b * b + abs(4.0 * a * c)):
            return 0
        disc = 0.0
    q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
    r1, r2 = (q / a, c / q) if q != 0.0 else (0.0, 0.0)
    for r in (min(r1, r2), max(r1, r2)):
        if lo <= r <= hi and (n == 0 or r != out[n - 1]):
            out[n] = r
            n += 1
    return n


@njit(**_JIT)
def _bracketed(c, d, a, b, fa):
    """The root of ``c`` in ``[a, b]`` where ``c`` changes sign once (``fa = c(a)``)."""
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
        step = x - fx / dx if dx != 0.0 else math.nan
        x_new = step if a < step < b else 0.5 * (a + b)
        if abs(x_new - x) <= 4e-16 * max(abs(x), 1e-300) or b - a <= 4e-16 * max(abs(a), abs(b)):
            return x_new
        x = x_new
    return x


@njit(**_JIT)
def _isolate(c, d, lo, crit, ncrit, hi, out):
    """Roots of ``c`` in ``[lo, hi]`` given the sorted roots ``crit[:ncrit]`` of ``d = c'``."""
    cuts = np.empty(ncrit + 2)
    cuts[0] = lo
    m = 1
    for k in range(ncrit):
        if lo < crit[k] < hi:
            cuts[m] = crit[k]
            m += 1
    cuts[m] = hi
    m += 1
    n = 0
    prev = polyval(c, cuts[0])
    for k in range(m):
        x = cuts[k]
        fx = polyval(c, x) if k else prev
        if abs(fx) <= ROOT_RTOL * _magnitude(c, x):
            if n == 0 or out[n - 1] != x:  # a root at a cut: an end, or a tangency
                out[n] = x
                n += 1
        elif k and prev != 0.0 and (prev < 0.0) != (fx < 0.0):
            r = _bracketed(c, d, cuts[k - 1], x, prev)
            if n == 0 or out[n - 1] != r:
                out[n] = r
                n += 1
        prev = fx
    return n


@njit(**_JIT)
def real_roots(coefficients, lo, hi, out):
    """Sorted real roots of ``c[0]·x^n + ... + c[n]`` (``n <= 4``) in ``[lo, hi]``.

    Leading zero coefficients lower the degree; a polynomial identically zero has no isolated
    roots. The roots go to ``out`` (length >= 4); returns their count.
    """
    k = 0
    while k < coefficients.size and coefficients[k] == 0.0:
        k += 1
    c = coefficients[k:]
    degree = c.size - 1
    if degree <= 0 or lo > hi:
        return 0
    if degree == 1:
        return _quadratic(0.0, c[0], c[1], lo, hi, out)
    if degree == 2:
        return _quadratic(c[0], c[1], c[2], lo, hi, out)
    d1 = _derivative(c)
    crit = np.empty(4)
    if degree == 3:
        ncrit = _quadratic(d1[0], d1[1], d1[2], lo, hi, crit)
    else:
        d2 = _derivative(d1)
        inner = np.empty(4)
        ninner = _quadratic(d2[0], d2[1], d2[2], lo, hi, inner)
        ncrit = _isolate(d1, d2, lo, inner, ninner, hi, crit)
    return _isolate(c, d1, lo, crit, ncrit, hi, out)
