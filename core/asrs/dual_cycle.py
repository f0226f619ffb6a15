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
are then taken in ``u = (r / t_max)^(m s)``, where the weight is smooth.

Quantiles: ``W >= 2 max(R_A, R_B)`` and, by the triangle inequality, ``W <= 2 (R_A + R_B)``,
so ``2 q(√p) <= W_p <= 4 q(√p)`` with ``q`` the one-way quantile. A coarse ``F_W`` on a grid
inside those bounds gives a first guess; secant steps kept inside the bounds finish
(``quantile``), to ``|F_W(W_p) - p| < 1e-8`` on the test racks.

Units: see ``core.conventions``.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import PchipInterpolator

from core.asrs.axis_profile import AxisProfile
from core.asrs.distributions import between_axis_cdf, point_axis_cdf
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
        self.x = AxisProfile(face.horizontal, face.length)
        self.z = AxisProfile(face.vertical, face.height)
        self.fixed = np.array(sorted({*face.breakpoints, *demand.boundaries}))
        # exponent of the turnover substitution r = b ξ^k on panels starting at 0
        # (the arm density is ∝ r^(m s - 1) near 0; singular only when m s < 1)
        m = sum(1 if a.constant_velocity else 2 for a in (face.horizontal, face.vertical))
        self.k = max(1.0, 1.0 / (m * demand.policy.skew)) if demand.turnover else 1.0
        self.scale = face.t_max
        # between the cuts the inner integrand is a polynomial of degree <= 5 (3 nodes are
        # exact), except under turnover storage, whose density is F_R^(s-1)
        self.inner_nodes = INNER_NODES_TURNOVER if demand.turnover else INNER_NODES

    # ---------------------------------------------------------------------- ingredients

    def _arm(self, p: AxisProfile, q: AxisProfile, r):
        """Arm density ``w_p(r)`` (one-way time ``r`` reached last by axis ``p``) and the arm's
        extent along ``q``, ``min(d_q(r), size_q)`` [m]."""
        reach = q.reach(r)
        space = np.minimum(p.dist(r) / p.size, 1.0) * reach / q.size  # F_R(r)
        arm = p.speed(r) / p.size * reach / q.size
        with np.errstate(divide="ignore", invalid="ignore"):
            w = self.demand.abc_slope(space) * arm
        # r = 0 occurs only on empty padding parts (weight 0), where turnover's slope is inf
        return np.where((r < p.full) & (space > 0.0), w, 0.0), reach

    def _nodes(self, lo, hi, cuts, n, split=1, roots=None):
        """Gauss nodes and weights on ``[lo, hi]`` cut at ``cuts`` (..., k; NaN: none), each
        part split in ``split``; shapes (..., parts·split·n).

        A part ``[a, b]`` is mapped from ``u`` in [0, 1] as ``r = a + (b - a) u``, or as
        ``a + (b - a) u²`` if ``a`` is one of ``roots`` (..., j): the integrand has a square-root
        singularity there. Under turnover storage everything is done in ``(r / t_max)^(1/k)``,
        where the density ``∝ r^(1/k - 1)`` becomes smooth.
        """
        k = self.k
        if k != 1.0:
            lo, hi, cuts = (self._to_u(v) for v in (lo, hi, cuts))
            roots = None if roots is None else self._to_u(roots)
        if roots is not None:
            cuts = np.concatenate([cuts, roots], -1)
        cuts = np.where(np.isnan(cuts), lo[..., None], cuts)
        edges = np.sort(np.clip(cuts, lo[..., None], hi[..., None]), axis=-1)
        edges = np.concatenate([lo[..., None], edges, hi[..., None]], axis=-1)
        a, b = edges[..., :-1], edges[..., 1:]
        # most cuts fall outside [lo, hi]: move the empty parts last and drop the columns
        # that are empty in every row
        order = np.argsort(b <= a, axis=-1, kind="stable")
        a, b = np.take_along_axis(a, order, -1), np.take_along_axis(b, order, -1)
        used = int(np.max(np.sum(b > a, axis=-1), initial=1))
        a, b = a[..., :used, None], np.maximum(b[..., :used], a[..., :used])[..., None]
        xi, w = _GAUSS[n]
        u = ((np.arange(split)[:, None] + xi) / split).ravel()
        wu = np.tile(w / split, split)
        r, wr = a + (b - a) * u, (b - a) * wu
        if roots is not None:
            at = np.any(a == roots[..., None, :], axis=-1, keepdims=True)
            r, wr = np.where(at, a + (b - a) * u * u, r), np.where(at, 2.0 * (b - a) * u * wu, wr)
        if k != 1.0:
            r, wr = self.scale * r**k, wr * self.scale * k * r ** (k - 1.0)
        return r.reshape(*r.shape[:-2], -1), wr.reshape(*r.shape[:-2], -1)

    def _to_u(self, r):
        return (np.maximum(r, 0.0) / self.scale) ** (1.0 / self.k)

    def _outer(self, t, top, cuts, axes, rule):
        """Outer nodes on ``[0, top]`` cut at the fixed points, ``cuts`` (list of (n_t, 1)) and,
        for each of ``axes``, the two points past which a set boundary moves like a square
        root: ``(t - v/a)/2`` (``ψ``'s top is a plateau) and ``AxisProfile.middle_point``."""
        tt = t[:, None]
        fixed = np.broadcast_to(self.fixed, (len(t), len(self.fixed)))
        roots = [x for a in axes if a.plateau for x in (0.5 * (tt - a.plateau), a.middle_point(tt))]
        return self._nodes(
            np.zeros_like(t),
            top,
            np.concatenate([fixed, *cuts], -1),
            *rule,
            np.concatenate(roots, -1) if roots else None,
        )

    def _inner_cuts(self, s, r, kinks):
        """r' cuts of an inner integral with ``y = s - r'``: where ``y`` meets ``r``, ``r'``, a
        full travel or a profile switch (linear), the fixed points, and ``kinks``."""
        c = [s - r, 0.5 * s]
        for a in (self.x, self.z):
            c.append(s - a.full)
            if a.switch:
                c.append(s - a.switch)
        fixed = np.broadcast_to(self.fixed, (*r.shape, len(self.fixed)))
        return np.concatenate([np.stack(c, -1), fixed, *kinks], -1)

    # ------------------------------------------------------------------------ the terms

    def _same_arm(self, p: AxisProfile, q: AxisProfile, t, rule):
        """Both locations reached last by axis ``p``: the x, x (or z, z) term of ``F_W``."""
        tt = t[:, None]
        # rho3 (below) reaches the far end of the arm where psi over the whole size,
        # tau(size - d(r)) + tau(d(r)), equals t - t_p: d(r) = y* or size - y*
        ends = [0.5 * tt]
        if not p.cv:
            y = p.split_point(np.full_like(tt, p.size), tt - p.full)
            ends += [p.tau(y), p.tau(p.size - y)]
        r, wr = self._outer(t, np.minimum(p.full, 0.5 * t), ends, (p,), rule)
        d, s = p.dist(r), tt - r
        # r' < r: keep psi(d(r')) = tau(D - y) + tau(y) <= s, y = d(r') in [0, y*] u [D - y*, D]
        # (at constant velocity psi = r <= s: all of [0, r], whatever the rounding)
        whole = (2.0 * p.tau(0.5 * d) <= s) | p.cv
        ystar = np.where(whole, 0.0, p.split_point(d, s))
        rho1 = np.where(whole, r, p.tau(ystar))
        rho2 = np.where(whole, r, p.tau(d - ystar))
        # r' > r: tau(d(r') - D) + r' <= s, increasing in r'
        rho3 = np.clip(p.beyond_point(d, s), r, p.full)
        # kinks of the z-factor at d_q(y) = |Q(r') - Q(r)|, Q(r) = min(d_q(r), size_q)
        qr = q.reach(r)
        kinks = [
            q.pair_roots(s, qr, 1.0),  # r' < r
            q.pair_roots(s, -qr, -1.0),  # r' > r, d_q(r') below size_q
            (s - q.tau(q.size - qr))[..., None],  # r' > r, d_q(r') capped
        ]
        # the set is [0, rho3] without (rho1, rho2): one node set cut at both, middle masked
        ends = np.stack([rho1, rho2, r], -1)
        rp, wp = self._nodes(
            np.zeros_like(r), rho3, self._inner_cuts(s, r, [*kinks, ends]), self.inner_nodes
        )
        wp = np.where((rp > rho1[..., None]) & (rp < rho2[..., None]), 0.0, wp)
        weight, reach = self._arm(p, q, rp)
        f = weight * between_axis_cdf(q.dist(s[..., None] - rp), qr[..., None], reach)
        return np.sum(wr * self._arm(p, q, r)[0] * np.sum(f * wp, axis=-1), axis=-1)

    def _cross(self, t, rule):
        """A reached last by x, B by z (the z, x term is equal by symmetry)."""
        x, z = self.x, self.z
        tt = t[:, None]
        cuts = [tt / 3.0, 0.5 * tt, tt - z.full, 0.5 * (tt - z.full)]
        r, wr = self._outer(t, np.minimum(x.full, t), cuts, (x, z), rule)
        s, dx, zr = tt - r, x.dist(r), z.reach(r)
        kinks = [  # where the two overlaps of the x- and z-factors change form
            x.pair_roots(s, -dx, -1.0),
            x.pair_roots(s, dx, 1.0),
            (s - x.tau(x.size - dx))[..., None],
            z.pair_roots(s, zr, 1.0),
            z.pair_roots(s, -zr, -1.0),
        ]
        hi = np.minimum(z.full, s)
        rp, wp = self._nodes(np.zeros_like(r), hi, self._inner_cuts(s, r, kinks), self.inner_nodes)
        y = s[..., None] - rp
        weight, reach = self._arm(z, x, rp)
        f = (
            weight
            * point_axis_cdf(x.dist(y), dx[..., None], reach)
            * point_axis_cdf(z.dist(y), z.dist(rp), zr[..., None])
        )
        return np.sum(wr * self._arm(x, z, r)[0] * np.sum(f * wp, axis=-1), axis=-1)

    # ------------------------------------------------------------------------ the answer

    def cdf(self, t, *, rule=OUTER_RULE) -> np.ndarray:
        """``P(W <= t)`` for travel times ``t`` [s] (any shape; the legs only).

        ``rule`` = (Gauss nodes, parts) per outer panel: the default is accurate to ~1e-6
        (module docstring), ``COARSE_RULE`` to ~1e-4 at a quarter of the cost.
        """
        t = np.asarray(t, dtype=float)
        flat = np.maximum(t.ravel(), 0.0)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            total = (
                self._same_arm(self.x, self.z, flat, rule)
                + self._same_arm(self.z, self.x, flat, rule)
                + 2.0 * self._cross(flat, rule)
            )
        return np.clip(total, 0.0, 1.0).reshape(t.shape)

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
