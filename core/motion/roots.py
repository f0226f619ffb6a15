"""Real roots of a small polynomial on an interval, by isolating them between critical points.

The roots of ``p`` on ``[lo, hi]`` are found between consecutive roots of ``p'`` (found the same
way, down to a quadratic in closed form): on each such piece ``p`` is monotone, so a sign change
brackets exactly one root, which a safeguarded Newton iteration (bisection when Newton leaves the
bracket) finds to the last bits. A critical point where ``|p|`` is at rounding level is a double
root (a tangency), kept as well. This never misses a simple root, unlike a fixed grid, and needs
no complex arithmetic, unlike the companion matrix; it is the standard isolation scheme (e.g.
Press et al., Numerical Recipes, §9.5, on bracketing).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = ["polyval", "real_roots"]

#: Relative size [-] of ``|p(x)|`` against ``sum |c_k x^k|`` below which ``x`` counts as a root:
#: the rounding of evaluating ``p`` is a few ulp of that sum.
ROOT_RTOL = 1e-13


def polyval(c: Sequence[float], x: float) -> float:
    """``c[0]·x^n + ... + c[n]`` (Horner)."""
    r = 0.0
    for a in c:
        r = r * x + a
    return r


def _magnitude(c: Sequence[float], x: float) -> float:
    r = 0.0
    ax = abs(x)
    for a in c:
        r = r * ax + abs(a)
    return r


def _derivative(c: Sequence[float]) -> list[float]:
    n = len(c) - 1
    return [a * (n - k) for k, a in enumerate(c[:-1])]


def _quadratic(c: Sequence[float]) -> list[float]:
    a, b, cc = c
    if a == 0.0:
        return [-cc / b] if b != 0.0 else []
    disc = b * b - 4.0 * a * cc
    if disc < 0.0:
        # a double root lost to rounding shows as a slightly negative discriminant
        if disc < -1e-14 * (b * b + abs(4.0 * a * cc)):
            return []
        disc = 0.0
    q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
    if q == 0.0:
        return [0.0]
    return sorted((q / a, cc / q))


def _bracketed(c: Sequence[float], d: Sequence[float], a: float, b: float, fa: float) -> float:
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


def real_roots(coefficients: Sequence[float], lo: float, hi: float) -> list[float]:
    """Sorted real roots of ``c[0]·x^n + ... + c[n]`` in ``[lo, hi]`` (degree <= 8).

    Leading zero coefficients lower the degree. A polynomial that is identically zero has no
    isolated roots and gives ``[]``.
    """
    c = list(coefficients)
    while c and c[0] == 0.0:
        c.pop(0)
    if len(c) <= 1 or lo > hi:
        return []
    if len(c) == 2:
        roots = [-c[1] / c[0]]
    elif len(c) == 3:
        roots = _quadratic(c)
    else:
        d = _derivative(c)
        cuts = [lo, *(x for x in real_roots(d, lo, hi) if lo < x < hi), hi]
        roots = []
        values = [polyval(c, x) for x in cuts]
        for k, x in enumerate(cuts):
            if abs(values[k]) <= ROOT_RTOL * _magnitude(c, x):
                roots.append(x)  # a root at a cut: an end, or a tangency at a critical point
        for k in range(len(cuts) - 1):
            fa, fb = values[k], values[k + 1]
            if (fa < 0.0) != (fb < 0.0) and fa != 0.0 and fb != 0.0:
                roots.append(_bracketed(c, d, cuts[k], cuts[k + 1], fa))
        roots.sort()
        return [x for k, x in enumerate(roots) if k == 0 or x != roots[k - 1]]
    return [x for x in roots if lo <= x <= hi]
