"""Compiled loops of the dual-cycle CDF ``F_W(t)`` (``core.asrs.dual_cycle``).

Private module; the math (arms, terms, cuts, the substitutions) is in ``core.asrs.dual_cycle``'s
docstring, and the names here follow it. Each ``t`` is one loop over the outer nodes ``r``;
for each, the inner cuts are gathered in a small buffer, sorted, and the inner rule summed on
the parts between them, so no intermediate array of (t, r, r') is ever built: about 15,000
inner nodes per ``t`` take 0.19 ms on the bench's pallet crane (the numpy form of the same
quadrature, through ~60 temporaries of that size, took 2.7 ms).

The request density is a step function of the space share under random and class-based
storage (``steps`` and ``density``, ``Demand.density_steps``) or ``s u^(s - 1)`` under turnover
storage (``skew`` > 0).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from core.asrs.axis_profile import (
    CV,
    FULL,
    PAIR_ROOTS,
    PLATEAU,
    SIZE,
    SWITCH,
    beyond_point,
    clip,
    dist,
    middle_point,
    pair_roots,
    reach,
    speed,
    split_point,
    tau,
)

_JIT = {"cache": True, "nogil": True, "error_model": "numpy", "boundscheck": False}
#: Room in the cut buffers beyond the fixed points: the inner integral of the cross term has
#: the most, 6 linear cuts and 4 · PAIR_ROOTS + 1 kinks.
_CUT_ROOM = 8 + 5 * PAIR_ROOTS


# ---- the density and the arms --------------------------------------------------------------


@njit(inline="always", **_JIT)
def _density(x, z, r, demand):
    """``G'(F_R(r))``: the request density at one-way time ``r``, relative to random storage."""
    skew, steps, density = demand
    space = reach(x, r) / x[SIZE] * reach(z, r) / z[SIZE]  # F_R(r)
    if skew > 0.0:
        return skew * space ** (skew - 1.0) if space > 0.0 else 0.0
    i = 0
    while i < steps.shape[0] and steps[i] < space:
        i += 1
    return density[i]


@njit(inline="always", **_JIT)
def _arm(p, q, r):
    """``w_p(r) / G'(F_R(r))``: one-way time ``r`` reached last by axis ``p``, under random
    storage (the density is in the nodes' weights, ``_nodes``)."""
    if r >= p[FULL]:
        return 0.0
    return speed(p, r) / p[SIZE] * reach(q, r) / q[SIZE]


# ---- the per-axis factors (core.asrs.distributions' between_axis_cdf, point_axis_cdf) -------


@njit(inline="always", **_JIT)
def _between(w, a, b):
    """``P(|X - Y| <= w)``, ``X ~ U(0, a)``, ``Y ~ U(0, b)``."""
    lo, hi = min(a, b), max(a, b)
    w = max(w, 0.0)
    if not lo > 0.0:
        return clip(w / hi, 0.0, 1.0) if hi > 0.0 else 1.0
    c = hi - w
    phi = 0.0 if c <= 0.0 else (0.5 * c * c if c <= lo else lo * c - 0.5 * lo * lo)
    cut = 0.5 * max(lo - w, 0.0) ** 2 + phi
    return clip(1.0 - cut / (lo * hi), 0.0, 1.0)


@njit(inline="always", **_JIT)
def _point(w, c, m):
    """``P(|X - c| <= w)``, ``X ~ U(0, m)``."""
    if not m > 0.0:
        return 1.0 if abs(c) <= w else 0.0
    return clip((min(c + w, m) - max(c - w, 0.0)) / m, 0.0, 1.0)


# ---- nodes on a cut interval ---------------------------------------------------------------


@njit(**_JIT)
def _nodes(lo, hi, cuts, n_cuts, roots, n_roots, rule, x, z, demand, k, scale, edges, r_out, w_out):
    """Gauss nodes and weights on ``[lo, hi]`` cut at ``cuts[:n_cuts]`` and
    ``roots[:n_roots]`` (NaN: none), each part split in ``split``, the weights times the
    request density (``_density``); returns their count.

    The cuts hold the zone boundaries, so the density of class-based storage is one value per
    part, taken at its middle: looked up per node, it cost two thirds of the kernel's time.

    A part ``[a, b]`` is mapped from ``u`` in [0, 1] as ``r = a + (b - a) u``, or as
    ``a + (b - a) u²`` if ``a`` is one of the roots (a square-root singularity there). With
    ``k != 1`` (turnover storage) everything is done in ``u = (r / scale)^(1/k)``.
    """
    xi, wi, split = rule
    turnover = demand[0] > 0.0
    if k != 1.0:
        lo, hi = _to_u(lo, k, scale), _to_u(hi, k, scale)
    if not hi > lo:
        return 0
    m = 0
    for j in range(n_cuts + n_roots):
        c = cuts[j] if j < n_cuts else roots[j - n_cuts]
        if k != 1.0:
            c = _to_u(c, k, scale)
        if lo < c < hi:  # NaN and the cuts outside are left out: their parts are empty
            # insertion sort: a few cuts fall inside
            i = m
            while i > 0 and edges[i - 1] > c:
                edges[i] = edges[i - 1]
                i -= 1
            edges[i] = c
            m += 1
    count = 0
    a = lo
    for e in range(m + 1):
        b = edges[e] if e < m else hi
        if b > a:
            root = False
            for j in range(n_roots):
                ra = roots[j] if k == 1.0 else _to_u(roots[j], k, scale)
                if ra == a:
                    root = True
            width = b - a
            if not turnover:
                step = _density(x, z, a + 0.5 * width, demand)
            for part in range(split):
                for i in range(xi.shape[0]):
                    u = (part + xi[i]) / split
                    wu = wi[i] / split
                    if root:
                        r, w = a + width * u * u, 2.0 * width * u * wu
                    else:
                        r, w = a + width * u, width * wu
                    if k != 1.0:
                        r, w = scale * r**k, w * scale * k * r ** (k - 1.0)
                    w *= _density(x, z, r, demand) if turnover else step
                    r_out[count], w_out[count] = r, w
                    count += 1
        a = max(a, b)
    return count


@njit(inline="always", **_JIT)
def _to_u(r, k, scale):
    return (max(r, 0.0) / scale) ** (1.0 / k) if r == r else r


@njit(inline="always", **_JIT)
def _linear_cuts(x, z, s, r, fixed, cuts):
    """The inner cuts where ``y = s - r'`` meets ``r``, ``r'``, a full travel or a profile
    switch, and the fixed points; returns their count."""
    cuts[0], cuts[1] = s - r, 0.5 * s
    n = 2
    for ax in (x, z):
        cuts[n] = s - ax[FULL]
        n += 1
        if ax[SWITCH] != 0.0:
            cuts[n] = s - ax[SWITCH]
            n += 1
    return n + _fixed_cuts(fixed, cuts[n:])


@njit(inline="always", **_JIT)
def _outer_roots(t, ax, roots, n):
    """Add the two outer points of axis ``ax`` past which a set boundary moves like a square
    root, ``(t - v/a)/2`` (``ψ``'s top is a plateau) and ``middle_point``; the new count."""
    if ax[PLATEAU] == 0.0:
        return n
    roots[n], roots[n + 1] = 0.5 * (t - ax[PLATEAU]), middle_point(ax, t)
    return n + 2


# ---- the terms -----------------------------------------------------------------------------


@njit(**_JIT)
def _same_arm(p, q, t, problem, rules, buffers):
    """Both locations reached last by axis ``p``: the x, x (or z, z) term of ``F_W(t)``."""
    x, z, fixed, demand, k, scale = problem
    outer_rule, inner_rule = rules
    cuts, roots, edges, r_out, w_out, rp_out, wp_out = buffers
    # outer cuts: t/2, the fixed points and where rho3 reaches the far end of the arm
    n = _fixed_cuts(fixed, cuts)
    cuts[n] = 0.5 * t
    n += 1
    if p[CV] == 0.0:
        y = split_point(p, p[SIZE], t - p[FULL])
        cuts[n], cuts[n + 1] = tau(p, y), tau(p, p[SIZE] - y)
        n += 2
    n_roots = _outer_roots(t, p, roots, 0)
    n_outer = _nodes(0.0, min(p[FULL], 0.5 * t), cuts, n, roots, n_roots, outer_rule, x, z,
                     demand, k, scale, edges, r_out, w_out)  # fmt: skip
    total = 0.0
    for o in range(n_outer):
        r = r_out[o]
        outer = w_out[o] * _arm(p, q, r)
        if outer == 0.0:
            continue
        d, s = dist(p, r), t - r
        # r' < r: keep psi(d(r')) <= s, i.e. d(r') in [0, y*] u [D - y*, D] (all of [0, r] at
        # constant velocity, whatever the rounding); r' > r: up to rho3
        if p[CV] != 0.0 or 2.0 * tau(p, 0.5 * d) <= s:
            rho1 = rho2 = r
        else:
            ystar = split_point(p, d, s)
            rho1, rho2 = tau(p, ystar), tau(p, d - ystar)
        rho3 = clip(beyond_point(p, d, s), r, p[FULL])
        qr = reach(q, r)
        m = _linear_cuts(x, z, s, r, fixed, cuts)
        # kinks of the q-factor at d_q(y) = |Q(r') - Q(r)|, Q(r) = min(d_q(r), size_q)
        m = pair_roots(q, s, qr, 1.0, cuts, m)  # r' < r
        m = pair_roots(q, s, -qr, -1.0, cuts, m)  # r' > r, d_q(r') below size_q
        cuts[m], cuts[m + 1], cuts[m + 2], cuts[m + 3] = s - tau(q, q[SIZE] - qr), rho1, rho2, r
        n_inner = _nodes(0.0, rho3, cuts, m + 4, roots, 0, inner_rule, x, z, demand, k, scale,
                         edges, rp_out, wp_out)  # fmt: skip
        inner = 0.0
        for i in range(n_inner):
            rp = rp_out[i]
            if not rho1 < rp < rho2:  # the middle of [0, r] left the set
                inner += wp_out[i] * _arm(p, q, rp) * _between(dist(q, s - rp), qr, reach(q, rp))
        total += outer * inner
    return total


@njit(**_JIT)
def _cross(t, problem, rules, buffers):
    """A reached last by x, B by z (the z, x term is equal by symmetry)."""
    x, z, fixed, demand, k, scale = problem
    outer_rule, inner_rule = rules
    cuts, roots, edges, r_out, w_out, rp_out, wp_out = buffers
    n = _fixed_cuts(fixed, cuts)
    cuts[n], cuts[n + 1] = t / 3.0, 0.5 * t
    cuts[n + 2], cuts[n + 3] = t - z[FULL], 0.5 * (t - z[FULL])
    n_roots = _outer_roots(t, z, roots, _outer_roots(t, x, roots, 0))
    n_outer = _nodes(0.0, min(x[FULL], t), cuts, n + 4, roots, n_roots, outer_rule, x, z,
                     demand, k, scale, edges, r_out, w_out)  # fmt: skip
    total = 0.0
    for o in range(n_outer):
        r = r_out[o]
        outer = w_out[o] * _arm(x, z, r)
        if outer == 0.0:
            continue
        s, dx, zr = t - r, dist(x, r), reach(z, r)
        m = _linear_cuts(x, z, s, r, fixed, cuts)
        # where the two overlaps of the x- and z-factors change form
        m = pair_roots(x, s, -dx, -1.0, cuts, m)
        m = pair_roots(x, s, dx, 1.0, cuts, m)
        cuts[m] = s - tau(x, x[SIZE] - dx)
        m = pair_roots(z, s, zr, 1.0, cuts, m + 1)
        m = pair_roots(z, s, -zr, -1.0, cuts, m)
        n_inner = _nodes(0.0, min(z[FULL], s), cuts, m, roots, 0, inner_rule, x, z, demand, k,
                         scale, edges, rp_out, wp_out)  # fmt: skip
        inner = 0.0
        for i in range(n_inner):
            rp = rp_out[i]
            y = s - rp
            inner += (
                wp_out[i]
                * _arm(z, x, rp)
                * _point(dist(x, y), dx, reach(x, rp))
                * _point(dist(z, y), dist(z, rp), zr)
            )
        total += outer * inner
    return total


@njit(inline="always", **_JIT)
def _fixed_cuts(fixed, cuts):
    for i in range(fixed.shape[0]):
        cuts[i] = fixed[i]
    return fixed.shape[0]


@njit(**_JIT)
def dual_cdf(t, x, z, fixed, skew, steps, density, k, scale, outer_rule, inner_rule):
    """``F_W`` at each of ``t`` [s] (1-D), clipped to [0, 1].

    ``x``, ``z``: the axis records (``core.asrs.axis_profile``); ``fixed``: the one-way times
    where a leg's CDF or the request density changes [s]; ``skew``, ``steps``, ``density``: the
    request density (module docstring); ``k``, ``scale``: the turnover substitution
    ``r = scale · u^k`` (``k = 1``: none); ``outer_rule``, ``inner_rule``: (Gauss nodes, weights
    on [0, 1], parts per panel).
    """
    room = fixed.shape[0] + _CUT_ROOM
    cuts, roots, edges = np.empty(room), np.empty(4), np.empty(room + 4)
    outer_room = (room + 5) * outer_rule[2] * outer_rule[0].shape[0]
    inner_room = (room + 1) * inner_rule[2] * inner_rule[0].shape[0]
    buffers = (cuts, roots, edges, np.empty(outer_room), np.empty(outer_room),
               np.empty(inner_room), np.empty(inner_room))  # fmt: skip
    problem = (x, z, fixed, (skew, steps, density), k, scale)
    rules = (outer_rule, inner_rule)
    out = np.empty(t.shape[0])
    for i in range(t.shape[0]):
        ti = max(t[i], 0.0)
        total = (
            _same_arm(x, z, ti, problem, rules, buffers)
            + _same_arm(z, x, ti, problem, rules, buffers)
            + 2.0 * _cross(ti, problem, rules, buffers)
        )
        out[i] = clip(total, 0.0, 1.0)
    return out
