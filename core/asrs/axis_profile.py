"""One crane axis's rest-to-rest profile, and the roots the dual-cycle quadrature cuts at.

On each side of the profile switch (``t = 2v/a``, distance ``v²/a``) the travel time is
``τ(d) = 2 sqrt(d/a)`` (triangle) or ``d/v + v/a`` (trapezoid), and the distance covered is
``d(t) = a t²/4`` or ``v (t - v/a)`` (``v t`` and ``d/v`` at constant velocity). Every equation
below is therefore linear or quadratic in ``t`` or ``sqrt(d)`` within one regime: it has one
closed-form candidate per regime, and the root is the candidate that lies in its own regime
(``tests/core/test_cycle_analytics_dual.py`` checks them against bisection).

Units: see ``core.conventions``.
"""

from __future__ import annotations

import numpy as np

from core.asrs.cycle_time import AxisTravel


class AxisProfile:
    """One crane axis over an extent ``size`` [m] of the face.

    ``tau`` and ``dist`` are ``AxisTravel.time`` and ``AxisTravel.distance_within`` (the
    ``/plan`` time-optimal rest-to-rest profile) with the constants computed once:
    ``core.asrs.dual_cycle`` evaluates them some 10^6 times per answer.
    """

    def __init__(self, travel: AxisTravel, size: float) -> None:
        self.travel, self.size = travel, size
        v, a = travel.max_velocity, travel.max_acceleration
        self.v, self.a = v, a
        self.cv = travel.constant_velocity
        self.switch = 0.0 if self.cv else 2.0 * v / a  # [s] triangle -> trapezoid
        self.plateau = 0.0 if self.cv else v / a  # [s] tau(d) = d/v + v/a on the trapezoid
        self.full = float(self.tau(size))

    def dist(self, t):
        t = np.maximum(t, 0.0)
        if self.cv:
            return self.v * t
        return np.where(t <= self.switch, 0.25 * self.a * t * t, self.v * (t - self.plateau))

    def speed(self, t):
        if self.cv:
            return np.full(np.shape(t), self.v)
        return np.where(t <= self.switch, 0.5 * self.a * np.maximum(t, 0.0), self.v)

    def tau(self, d):
        d = np.abs(d)
        if self.cv:
            return d / self.v
        return np.where(
            d < self.v * self.plateau, 2.0 * np.sqrt(d / self.a), d / self.v + self.plateau
        )

    def reach(self, t):
        """[m] the extent covered within ``t``, capped at the face."""
        return np.minimum(self.dist(t), self.size)

    # The three roots of the same-arm term, in closed form. On each side of the profile switch
    # ``τ`` is ``2 sqrt(d/a)`` or ``d/v + v/a`` and ``d`` is ``a t²/4`` or ``v (t - v/a)``, so
    # each equation is linear or quadratic in ``t`` or ``sqrt(d)``: one candidate per regime,
    # and the root is the candidate that lies in its own regime.

    def split_point(self, d, s):
        """``y`` in ``[0, d/2]`` with ``τ(d - y) + τ(y) = s`` (``ψ`` increasing there).

        Both triangles: ``sqrt(y) + sqrt(d - y) = S``, ``S = s sqrt(a)/2``, gives
        ``y (d - y) = ((S² - d)/2)²``. Only ``d - y`` on the trapezoid: with ``u = sqrt(y)``,
        ``u²/v - 2u/sqrt(a) + s - d/v - v/a = 0``, the root below ``v/sqrt(a)`` (where ``ψ``
        rises). Both trapezoids: ``ψ`` is flat, the caller never asks.
        """
        c = self.v * self.plateau  # [m] v²/a, where the triangle becomes a trapezoid
        big_s = 0.5 * s * np.sqrt(self.a)
        with np.errstate(invalid="ignore"):
            both = 0.5 * d - np.sqrt(np.maximum(0.25 * d * d - (0.5 * (big_s**2 - d)) ** 2, 0.0))
            x = self.a * (s - d / self.v - self.plateau) / self.v
            u = self.v / np.sqrt(self.a) * x / (1.0 + np.sqrt(np.maximum(1.0 - x, 0.0)))
        return np.clip(np.where(d - both < c, both, u * u), 0.0, 0.5 * d)

    def beyond_point(self, d, s):
        """``r' >= τ(d)`` with ``τ(dist(r') - d) + r' = s``, uncapped.

        ``(r', e = dist(r') - d)`` on (trapezoid, trapezoid): ``r' = (s + d/v)/2``; (trapezoid,
        triangle): ``r'² - (2s + 4v/a) r' + s² + 4(v²/a + d)/a = 0``; (triangle, triangle):
        ``r' = (s² + 4d/a)/(2s)``; (triangle, trapezoid): ``a r'²/(4v) + r' + v/a - d/v - s = 0``.
        """
        if self.cv:
            return 0.5 * (s + d / self.v)
        v, a, k = self.v, self.a, self.plateau
        c = v * k
        with np.errstate(invalid="ignore", divide="ignore"):
            tt = 0.5 * (s + d / v)
            b = s + 2.0 * k
            tr = b - np.sqrt(np.maximum(b * b - s * s - 4.0 * (c + d) / a, 0.0))
            rr = (s * s + 4.0 * d / a) / (2.0 * s)
            rt = 2.0 * k * (np.sqrt(np.maximum(1.0 + (s + d / v - k) / k, 0.0)) - 1.0)
        e = {n: self.dist(x) - d for n, x in (("tt", tt), ("tr", tr), ("rr", rr), ("rt", rt))}
        return np.select(
            [
                (tt >= self.switch) & (e["tt"] >= c),
                (tr >= self.switch) & (e["tr"] < c),
                (rr < self.switch) & (e["rr"] < c),
            ],
            [tt, tr, rr],
            rt,
        )

    def middle_point(self, t):
        """``r`` with ``2 τ(dist(r)/2) + r = t``: where ``ψ``'s top reaches ``t - r``.

        ``r`` and ``dist(r)/2`` on triangles: ``r = t/(1 + sqrt 2)``; ``r`` on the trapezoid,
        ``dist/2`` on the triangle: ``r² - (2t + 8v/a) r + t² + 8v²/a² = 0``; both on
        trapezoids: ``r = (t - v/a)/2``.
        """
        k, c = self.plateau, self.v * self.plateau
        rr = t / (1.0 + np.sqrt(2.0))
        b = t + 4.0 * k
        tr = b - np.sqrt(np.maximum(b * b - t * t - 8.0 * k * k, 0.0))
        tt = 0.5 * (t - k)
        return np.where(rr < self.switch, rr, np.where(0.5 * self.dist(tr) < c, tr, tt))

    def pair_roots(self, s, c, sign):
        """``r'`` in ``[0, s]`` with ``dist(s - r') + sign · dist(r') = c``: shape (..., 8), NaN
        where a regime pair has no root.

        ``dist`` is ``a t²/4`` (triangle) or ``v t - v²/a`` (trapezoid) on each side of the
        switch, so each of the four regime pairs of ``(s - r', r')`` gives a quadratic.
        """
        if self.cv:
            regimes = [(0.0, self.v, 0.0, 0.0, np.inf)]
        else:
            regimes = [
                (0.25 * self.a, 0.0, 0.0, 0.0, self.switch),
                (0.0, self.v, -self.v * self.plateau, self.switch, np.inf),
            ]
        roots = []
        for a1, b1, c1, lo1, hi1 in regimes:  # regime of y = s - r'
            for a2, b2, c2, lo2, hi2 in regimes:  # regime of r'
                qa = a1 + sign * a2
                qb = -2.0 * a1 * s - b1 + sign * b2
                qc = a1 * s * s + b1 * s + c1 + sign * c2 - c
                for x in _quadratic_roots(qa, qb, qc):
                    ok = (x >= lo2) & (x <= hi2) & (s - x >= lo1) & (s - x <= hi1)
                    roots.append(np.where(ok & (x >= 0.0) & (x <= s), x, np.nan))
        return np.stack(np.broadcast_arrays(*roots), -1)


def _quadratic_roots(a, b, c):
    """Both real roots of ``a x² + b x + c = 0`` (NaN where none; one if ``a = 0``), stably."""
    with np.errstate(invalid="ignore", divide="ignore"):
        disc = b * b - 4.0 * a * c
        q = -0.5 * (b + np.copysign(np.sqrt(disc), b))
        x1 = np.where(a == 0.0, -c / b, q / a)
        x2 = np.where(a == 0.0, np.nan, c / q)
    bad = (a != 0.0) & ~(disc >= 0.0)
    return np.where(bad, np.nan, x1), np.where(bad, np.nan, x2)
