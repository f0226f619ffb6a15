"""The distribution of the dual-command travel time, I/O → A → B → I/O, and its quantiles.

``W = R_A + TB + R_B``: the one-way legs ``R_A``, ``R_B`` and the leg between them are *not*
independent (a far ``A`` makes a long ``TB`` likely), so ``F_W`` is not a convolution. We
condition on the one-way times instead. The locations with one-way time ``r`` form an L-shaped
level set of the Chebyshev-time metric: the *x-arm* ``{x = d_x(r), z <= d_z(r)}`` (the travel axis
arrives last) and the *z-arm* ``{z = d_z(r), x <= d_x(r)}``. Every storage policy's density on
the face depends on ``R`` only (``core.asrs.storage``, ``g(R)``), so given ``R = r`` and the arm,
the location is uniform along the arm, and ``R``'s arm densities are

    w_x(r) = g(r) d_x'(r)/L · min(d_z(r), H)/H   (r < t_x),   w_z(r) likewise with x, z swapped.

Given the arms and ``(R_A, R_B) = (r, r')`` the between leg has a closed-form CDF, a product of
one factor per axis (``core.asrs.distributions``; ``d(y)`` is the distance an axis covers in
``y``, ``Z(r) = min(d_z(r), H)``):

=====  =====================================================================================
arms   ``P(TB <= y | r, r')``
=====  =====================================================================================
x, x   ``1[τ_x(|d_x(r) - d_x(r')|) <= y] · P(|U(0, Z(r)) - U(0, Z(r'))| <= d_z(y))``
x, z   ``P(|U(0, X(r')) - d_x(r)| <= d_x(y)) · P(|U(0, Z(r)) - d_z(r')| <= d_z(y))``
=====  =====================================================================================

(z, z and z, x by symmetry), and

    F_W(t) = Σ_arms ∬ w_a(r) w_b(r') P(TB <= t - r - r' | r, r') dr dr'.

The two-dimensional integral is computed by Gauss-Legendre quadrature on panels cut where the
integrand jumps, kinks or has a square-root singularity (``core.asrs.axis_profile`` gives each
cut in closed form):

* the jump of the same-arm terms, where ``r + r' + τ(|d(r) - d(r')|) = t``: for ``r' > r`` the
  left side increases in ``r'`` (one root ``ρ₃``); for ``r' < r`` it is ``r + ψ(d(r'))`` with
  ``ψ(y) = τ(D - y) + τ(y)`` concave and symmetric about ``D/2``, so the set is
  ``[0, ρ₁] ∪ [ρ₂, r]``;
* inner (``r'``) kinks: ``t - r - r'`` equal to ``r``, ``r'``, a full travel or a profile
  switch, the zone boundaries, and the points where a per-axis factor changes form,
  ``d(t - r - r') ± d(r') = c`` (a quadratic in each pair of regimes). Between them the
  integrand is a polynomial of degree <= 5 in ``r'``: 3 nodes integrate it exactly;
* outer (``r``) points: ``t/2``; where ``ρ₃`` reaches the far end of the arm; and, with a
  quadratic change of variable on their right, ``(t - v/a)/2`` (``ψ`` has a plateau) and
  ``2 τ(d(r)/2) + r = t`` (the middle of ``[0, r]`` leaves the set).

What is left are kinks where two of the inner cuts meet, at points of ``r`` that depend on
``t``: over 40 random racks, both travel models, random and 3-class storage,
``|ΔF| <= 1.2e-5`` (median 8e-7) against the same quadrature with 8x the outer nodes, i.e. the
error of a Monte Carlo of ~10^9 samples. Under turnover storage the density ``g ∝ F_R^(s-1)``
is singular at ``r = 0`` when ``m s < 1`` (``F_R ∝ r^m`` there, ``m`` = 2 to 4); both integrals
are then taken in ``u = (r / t_max)^(m s)``, where the weight is smooth; there the error is
larger, ``|ΔF| <= 1.1e-4`` over 17 racks at ``s = 0.3`` against the same refinement.

The loops run compiled (``core.asrs._dual_kernel``, about 0.2 ms per ``t``).

Quantiles: ``W >= 2 max(R_A, R_B)`` and, by the triangle inequality, ``W <= 2 (R_A + R_B)``,
so ``2 q(√p) <= W_p <= 4 q(√p)`` with ``q`` the one-way quantile. A coarse ``F_W`` on a grid
inside those bounds gives a first guess; secant steps kept inside the bounds finish
(``quantile``), to ``|F_W(W_p) - p| < 1e-8`` on the test racks.

Units: see ``core.conventions``.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import PchipInterpolator

from core.asrs._dual_kernel import dual_cdf
from core.asrs.axis_profile import axis_record
from core.asrs.storage import Demand

#: Outer rule (r): Gauss-Legendre nodes per part, parts per panel between cuts; the coarse
#: one guesses the quantiles. Inner rule (r'): nodes per panel (exact for the polynomial
#: pieces; more under turnover storage).
OUTER_RULE, COARSE_RULE = (8, 2), (4, 1)
INNER_NODES, INNER_NODES_TURNOVER = 3, 8
#: The grid of the coarse F_W that gives a quantile's first guess: these multiples of
#: the one-way quantile ``q(√p)`` span the exact bounds ``[2, 4] q(√p)``, denser at the low end
#: where ``W_p`` lies (1.1-1.5 times the lower bound on the racks of the tests).
BRACKET_FACTORS = np.array([2.0, 2.2, 2.45, 2.75, 3.2, 4.0])
#: |F_W(t) - p| below which one more (unevaluated) secant step ends the search, and the most
#: secant steps taken (one is usual, after the guess).
QUANTILE_TOLERANCE, QUANTILE_ITERATIONS = 1e-5, 20


_GAUSS = {
    n: (0.5 * (x + 1.0), 0.5 * w)
    for n in (3, 4, 5, 6, 8, 10, 12, 16)
    for x, w in [np.polynomial.legendre.leggauss(n)]
}


class DualCycle:
    """``F_W`` and its quantiles for the request distribution ``demand``."""

    def __init__(self, demand: Demand) -> None:
        face = demand.face
        self.demand = demand
        self.x = axis_record(face.horizontal, face.length)
        self.z = axis_record(face.vertical, face.height)
        self.fixed = np.array(sorted({*face.breakpoints, *demand.boundaries}))
        self.skew = demand.policy.skew if demand.turnover else 0.0
        self.steps, self.density = demand.density_steps
        # exponent of the turnover substitution r = b ξ^k on panels starting at 0
        # (the arm density is ∝ r^(m s - 1) near 0; singular only when m s < 1)
        m = sum(1 if a.constant_velocity else 2 for a in (face.horizontal, face.vertical))
        self.k = max(1.0, 1.0 / (m * demand.policy.skew)) if demand.turnover else 1.0
        self.scale = face.t_max
        # between the cuts the inner integrand is a polynomial of degree <= 5 (3 nodes are
        # exact), except under turnover storage, whose density is F_R^(s-1)
        self.inner = (*_GAUSS[INNER_NODES_TURNOVER if demand.turnover else INNER_NODES], 1)

    def cdf(self, t, *, rule=OUTER_RULE) -> np.ndarray:
        """``P(W <= t)`` for travel times ``t`` [s] (any shape; the legs only).

        ``rule`` = (Gauss nodes, parts) per outer panel: the default is accurate to ~1e-6
        (module docstring), ``COARSE_RULE`` to ~1e-4 at a quarter of the cost.
        """
        t = np.asarray(t, dtype=float)
        nodes, split = rule
        total = dual_cdf(
            np.ascontiguousarray(t.ravel()), self.x, self.z, self.fixed, self.skew, self.steps,
            self.density, self.k, self.scale, (*_GAUSS[nodes], split), self.inner,
        )  # fmt: skip
        return total.reshape(t.shape)

    def quantile(self, p) -> np.ndarray:
        """[s] travel times ``W_p`` with ``F_W(W_p) = p`` for probabilities ``p`` in (0, 1).

        A coarse ``F_W`` on a grid within the exact bounds (one evaluation); its monotone
        cubic inverse ``t(F)`` gives a first guess and, with its slope, a second
        (Newton's step); secant steps kept inside the bounds follow until ``|F_W - p| <=
        1e-5``, then one more, not evaluated (usually two evaluations in all).
        """
        p = np.asarray(p, dtype=float)
        flat = p.ravel()
        one_way = self.demand.quantile(np.sqrt(flat))
        grid = np.unique(np.outer(one_way, BRACKET_FACTORS))
        below = np.maximum.accumulate(self.cdf(grid, rule=COARSE_RULE))
        # the coarse grid only guesses; the exact bounds keep the steps safe
        lo, hi = 2.0 * one_way, 4.0 * one_way
        rises = np.concatenate([[True], np.diff(below) > 0])
        if rises.sum() < 2:  # nothing to interpolate (not seen on any rack): bisection
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                short = self.cdf(mid) < flat
                lo, hi = np.where(short, mid, lo), np.where(short, hi, mid)
            return (0.5 * (lo + hi)).reshape(p.shape)
        inverse = PchipInterpolator(below[rises], grid[rises], extrapolate=True)
        x = np.clip(inverse(flat), lo, hi)
        fx = self.cdf(x) - flat
        step = fx * inverse.derivative()(np.clip(flat + fx, below[0], below[-1]))
        for _ in range(QUANTILE_ITERATIONS):
            lo, hi = np.where(fx < 0, x, lo), np.where(fx > 0, x, hi)
            x_new = np.clip(x - step, lo, hi)
            x_new = np.where(np.isfinite(x_new), x_new, 0.5 * (lo + hi))
            f_new = self.cdf(x_new) - flat
            with np.errstate(divide="ignore", invalid="ignore"):
                step = np.where(f_new != fx, f_new * (x_new - x) / (f_new - fx), 0.0)  # secant
            x, fx = x_new, f_new
            if np.all(np.abs(fx) <= QUANTILE_TOLERANCE):
                # the secant converges superlinearly: its next step is accurate to ~1e-9 in
                # probability, far below the quadrature's error; take it without evaluating
                lo, hi = np.where(fx < 0, x, lo), np.where(fx > 0, x, hi)
                x = np.clip(x - np.where(np.isfinite(step), step, 0.0), lo, hi)
                break
        return x.reshape(p.shape)
