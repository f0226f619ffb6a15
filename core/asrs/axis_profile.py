"""One crane axis's rest-to-rest profile, and the roots the dual-cycle quadrature cuts at.

On each side of the profile switch (``t = 2v/a``, distance ``v²/a``) the travel time is
``τ(d) = 2 sqrt(d/a)`` (triangle) or ``d/v + v/a`` (trapezoid), and the distance covered is
``d(t) = a t²/4`` or ``v (t - v/a)`` (``v t`` and ``d/v`` at constant velocity). Every equation
below is therefore linear or quadratic in ``t`` or ``sqrt(d)`` within one regime: it has one
closed-form candidate per regime, and the root is the candidate that lies in its own regime
(``tests/core/test_cycle_analytics_dual.py`` checks them against bisection).

An axis is a record, a float64 array indexed by ``V``, ``A``, ``CV`` ... (:func:`axis_record`),
and each function takes scalars: they are compiled (numba, ``cache=True``) for the loops of
``core.asrs._dual_kernel``, which calls them some 10^5 times per ``F_W(t)``; from Python each
call goes through numba's dispatcher (microseconds), which the tests accept.

Units: see ``core.conventions``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from core.asrs.cycle_time import AxisTravel

_JIT = {"cache": True, "nogil": True, "error_model": "numpy", "boundscheck": False}

#: Fields of an axis record: max velocity [m/s], max acceleration [m/s²] (inf: constant
#: velocity), 1.0 at constant velocity, the profile switch 2v/a [s] and the plateau v/a [s]
#: (0 at constant velocity), the time of the full extent [s], the extent [m].
V, A, CV, SWITCH, PLATEAU, FULL, SIZE = range(7)
#: The most roots :func:`pair_roots` writes: two per pair of regimes.
PAIR_ROOTS = 8


def axis_record(travel: AxisTravel, size: float) -> np.ndarray:
    """The record of an axis of ``travel`` over an extent ``size`` [m] of the face."""
    v, a = travel.max_velocity, travel.max_acceleration
    cv = travel.constant_velocity
    ax = np.array([v, a, 1.0 if cv else 0.0, 0.0 if cv else 2.0 * v / a, 0.0 if cv else v / a,
                   0.0, size])  # fmt: skip
    ax[FULL] = tau(ax, size)
    return ax


@njit(**_JIT)
def dist(ax, t):
    """[m] the longest distance covered in ``t`` [s] (``AxisTravel.distance_within``)."""
    if t < 0.0:
        t = 0.0
    if ax[CV] != 0.0:
        return ax[V] * t
    if t <= ax[SWITCH]:
        return 0.25 * ax[A] * t * t
    return ax[V] * (t - ax[PLATEAU])


@njit(**_JIT)
def speed(ax, t):
    """[m/s] ``d dist / dt``."""
    if ax[CV] != 0.0:
        return ax[V]
    if t <= ax[SWITCH]:
        return 0.5 * ax[A] * max(t, 0.0)
    return ax[V]


@njit(**_JIT)
def tau(ax, d):
    """[s] the travel time of a distance ``d`` [m] (``AxisTravel.time``)."""
    d = abs(d)
    if ax[CV] != 0.0:
        return d / ax[V]
    if d < ax[V] * ax[PLATEAU]:
        return 2.0 * math.sqrt(d / ax[A])
    return d / ax[V] + ax[PLATEAU]


@njit(**_JIT)
def reach(ax, t):
    """[m] the extent covered within ``t``, capped at the face."""
    return min(dist(ax, t), ax[SIZE])


@njit(**_JIT)
def split_point(ax, d, s):
    """``y`` in ``[0, d/2]`` with ``τ(d - y) + τ(y) = s`` (``ψ`` increasing there).

    Both triangles: ``sqrt(y) + sqrt(d - y) = S``, ``S = s sqrt(a)/2``, gives
    ``y (d - y) = ((S² - d)/2)²``. Only ``d - y`` on the trapezoid: with ``u = sqrt(y)``,
    ``u²/v - 2u/sqrt(a) + s - d/v - v/a = 0``, the root below ``v/sqrt(a)`` (where ``ψ``
    rises). Both trapezoids: ``ψ`` is flat, the caller never asks.
    """
    v, a, k = ax[V], ax[A], ax[PLATEAU]
    big_s = 0.5 * s * math.sqrt(a)
    both = 0.5 * d - math.sqrt(max(0.25 * d * d - (0.5 * (big_s * big_s - d)) ** 2, 0.0))
    if d - both < v * k:
        y = both
    else:
        x = a * (s - d / v - k) / v
        u = v / math.sqrt(a) * x / (1.0 + math.sqrt(max(1.0 - x, 0.0)))
        y = u * u
    return clip(y, 0.0, 0.5 * d)


@njit(**_JIT)
def beyond_point(ax, d, s):
    """``r' >= τ(d)`` with ``τ(dist(r') - d) + r' = s``, uncapped.

    ``(r', e = dist(r') - d)`` on (trapezoid, trapezoid): ``r' = (s + d/v)/2``; (trapezoid,
    triangle): ``r'² - (2s + 4v/a) r' + s² + 4(v²/a + d)/a = 0``; (triangle, triangle):
    ``r' = (s² + 4d/a)/(2s)``; (triangle, trapezoid): ``a r'²/(4v) + r' + v/a - d/v - s = 0``.
    """
    v, a, k, switch = ax[V], ax[A], ax[PLATEAU], ax[SWITCH]
    tt = 0.5 * (s + d / v)
    if ax[CV] != 0.0:
        return tt
    c = v * k
    if tt >= switch and dist(ax, tt) - d >= c:
        return tt
    b = s + 2.0 * k
    tr = b - math.sqrt(max(b * b - s * s - 4.0 * (c + d) / a, 0.0))
    if tr >= switch and dist(ax, tr) - d < c:
        return tr
    rr = (s * s + 4.0 * d / a) / (2.0 * s)
    if rr < switch and dist(ax, rr) - d < c:
        return rr
    return 2.0 * k * (math.sqrt(max(1.0 + (s + d / v - k) / k, 0.0)) - 1.0)


@njit(**_JIT)
def middle_point(ax, t):
    """``r`` with ``2 τ(dist(r)/2) + r = t``: where ``ψ``'s top reaches ``t - r``.

    ``r`` and ``dist(r)/2`` on triangles: ``r = t/(1 + sqrt 2)``; ``r`` on the trapezoid,
    ``dist/2`` on the triangle: ``r² - (2t + 8v/a) r + t² + 8v²/a² = 0``; both on
    trapezoids: ``r = (t - v/a)/2``.
    """
    k = ax[PLATEAU]
    rr = t / (1.0 + math.sqrt(2.0))
    if rr < ax[SWITCH]:
        return rr
    b = t + 4.0 * k
    tr = b - math.sqrt(max(b * b - t * t - 8.0 * k * k, 0.0))
    if 0.5 * dist(ax, tr) < ax[V] * k:
        return tr
    return 0.5 * (t - k)


@njit(**_JIT)
def pair_roots(ax, s, c, sign, out, n):
    """Write the ``r'`` in ``[0, s]`` with ``dist(s - r') + sign · dist(r') = c`` to
    ``out[n:]``; returns the new count (at most :data:`PAIR_ROOTS` more).

    ``dist`` is ``a t²/4`` (triangle) or ``v t - v²/a`` (trapezoid) on each side of the
    switch, so each of the four regime pairs of ``(s - r', r')`` gives a quadratic.
    """
    cv = ax[CV] != 0.0
    regimes = 1 if cv else 2
    for i in range(regimes):  # regime of y = s - r'
        a1, b1, c1, lo1, hi1 = _regime(ax, cv, i)
        for j in range(regimes):  # regime of r'
            a2, b2, c2, lo2, hi2 = _regime(ax, cv, j)
            qa = a1 + sign * a2
            qb = -2.0 * a1 * s - b1 + sign * b2
            qc = a1 * s * s + b1 * s + c1 + sign * c2 - c
            x1, x2 = _quadratic_roots(qa, qb, qc)
            for x in (x1, x2):
                y = s - x
                if lo2 <= x <= hi2 and lo1 <= y <= hi1 and 0.0 <= x <= s:
                    out[n] = x
                    n += 1
    return n


@njit(inline="always", **_JIT)
def _regime(ax, cv, i):
    """``dist(t) = α t² + β t + γ`` on ``[lo, hi]``: (α, β, γ, lo, hi) of regime ``i``."""
    if cv:
        return 0.0, ax[V], 0.0, 0.0, np.inf
    if i == 0:
        return 0.25 * ax[A], 0.0, 0.0, 0.0, ax[SWITCH]
    return 0.0, ax[V], -ax[V] * ax[PLATEAU], ax[SWITCH], np.inf


@njit(inline="always", **_JIT)
def _quadratic_roots(a, b, c):
    """Both real roots of ``a x² + b x + c = 0`` (NaN where none; one if ``a = 0``), stably."""
    if a == 0.0:
        return -c / b, np.nan
    disc = b * b - 4.0 * a * c
    if not disc >= 0.0:
        return np.nan, np.nan
    q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
    return q / a, c / q


@njit(inline="always", **_JIT)
def clip(x, lo, hi):
    """``x`` within ``[lo, hi]``; NaN stays NaN."""
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x
