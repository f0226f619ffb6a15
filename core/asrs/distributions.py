"""Travel-time distributions on a rack face, for locations uniform over corner rectangles.

Every storage policy of ``core.asrs.storage`` puts the requests on a mixture of *corner
rectangles* ``[0, a] x [0, b]`` (the I/O point at the corner ``(0, 0)``): random storage is the
whole face, a class-based zone is the difference of two rectangles, turnover-based storage a
continuous mixture. Inside one rectangle the two coordinates are independent and uniform, so a
leg's time ``max(τ_x(|Δx|), τ_z(|Δz|))`` (Chebyshev travel, ``core.asrs.cycle_time``) has the
CDF ``F_x(t) F_z(t)``, the product of one factor per axis, each a function of the distance the
axis covers in ``t``, ``d(t)`` (``AxisTravel.distance_within``):

====================  ==========================================  ==============================
leg                   per-axis factor ``P(|Δ| <= w)``, ``w = d(t)``  function
====================  ==========================================  ==============================
I/O → X ~ U(0, a)     ``min(w / a, 1)``                          :func:`one_way_cdf`
X ~ U(0,a) → Y ~      ``1 - [((a' - w)⁺)²/2 + φ(b' - w)]/(a b)``   :func:`between_axis_cdf`
U(0,b)                with ``a' = min(a, b)``, ``b' = max(a, b)``,
                      ``φ(c) = c²/2`` on ``[0, a']``, ``a'c - a'²/2``
                      beyond
point c → X ~ U(0,m)  ``|[c - w, c + w] ∩ [0, m]| / m``           :func:`point_axis_cdf`
====================  ==========================================  ==============================

Expectations are ``E[max(U, V)] = ∫ (1 - F_x F_z) dt``. ``d(t)`` is linear (constant velocity;
trapezoid) or quadratic (triangle) in ``t``, and each factor is piecewise quadratic in ``w``, so
between the breakpoints (where ``w`` meets ``a``, ``b``, ``|a - b|``, ``c``, ``m - c``, or the
profile changes) the integrand is a polynomial of degree <= 8: 5-point Gauss-Legendre per piece
integrates it exactly, to rounding.

Units and frames: see ``core.conventions``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from core.asrs.cycle_time import AxisTravel

_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(5)
#: The most steps of :meth:`Face.space_quantile` (about 6 are taken; a bisection alone would
#: take 64 to reach the rounding of a bracket of 2·10^6 s).
_NEWTON_STEPS = 64


def _speed(axis: AxisTravel, t: np.ndarray) -> np.ndarray:
    """[m/s] ``d distance_within / dt`` of ``axis`` at ``t`` [s]."""
    v, a = axis.max_velocity, axis.max_acceleration
    if axis.constant_velocity:
        return np.full(np.shape(t), v)
    return np.where(t <= 2.0 * v / a, 0.5 * a * np.maximum(t, 0.0), v)


def one_way_cdf(w: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``P(X <= w)`` for ``X ~ U(0, a)``; 1 for an empty side (``a = 0``)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(a > 0, np.clip(w / a, 0.0, 1.0), 1.0)


def between_axis_cdf(w: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``P(|X - Y| <= w)`` for independent ``X ~ U(0, a)``, ``Y ~ U(0, b)``, ``w >= 0`` [m].

    One minus the two corner triangles of ``[0, a] x [0, b]`` cut off by ``|x - y| <= w``;
    continuously differentiable in ``w``, ``a`` and ``b``.
    """
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    w = np.maximum(w, 0.0)
    c = hi - w
    phi = np.where(c <= 0.0, 0.0, np.where(c <= lo, 0.5 * c * c, lo * c - 0.5 * lo * lo))
    cut = 0.5 * np.maximum(lo - w, 0.0) ** 2 + phi
    with np.errstate(divide="ignore", invalid="ignore"):
        out = 1.0 - cut / (lo * hi)
    return np.where(lo > 0, np.clip(out, 0.0, 1.0), one_way_cdf(w, hi))


def point_axis_cdf(w: np.ndarray, c: np.ndarray, m: np.ndarray) -> np.ndarray:
    """``P(|X - c| <= w)`` for ``X ~ U(0, m)`` and a fixed coordinate ``c`` [m]."""
    overlap = np.minimum(c + w, m) - np.maximum(c - w, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(m > 0, np.clip(overlap / m, 0.0, 1.0), (np.abs(c) <= w) * 1.0)


@dataclass(frozen=True)
class Face:
    """A rack face of ``length`` (x) by ``height`` (z) [m] served by two crane axes."""

    length: float
    height: float
    horizontal: AxisTravel
    vertical: AxisTravel

    @cached_property
    def t_x(self) -> float:
        """[s] time to travel the whole length."""
        return float(self.horizontal.time(self.length))

    @cached_property
    def t_z(self) -> float:
        """[s] time to lift the whole height."""
        return float(self.vertical.time(self.height))

    @cached_property
    def t_max(self) -> float:
        """[s] the longest one-way leg, ``max(t_x, t_z)``."""
        return max(self.t_x, self.t_z)

    @cached_property
    def breakpoints(self) -> tuple[float, ...]:
        """[s] one-way times where a leg's CDF changes formula: full travel, profile switch."""
        return tuple(
            sorted(
                {self.t_x, self.t_z, *self.horizontal.breakpoints(), *self.vertical.breakpoints()}
            )
        )

    def corner(self, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """[m] the far corner ``(x, z)`` of the rectangle of locations within one-way time ``r``."""
        r = np.asarray(r, dtype=float)
        return (
            np.minimum(self.horizontal.distance_within(r), self.length),
            np.minimum(self.vertical.distance_within(r), self.height),
        )

    def space_cdf(self, r: np.ndarray) -> np.ndarray:
        """Share of the face within one-way time ``r`` [s]: ``F_R(r)`` of random storage."""
        x, z = self.corner(r)
        return x * z / (self.length * self.height)

    def space_quantile(self, u: np.ndarray) -> np.ndarray:
        """[s] the one-way time ``r`` with ``F_R(r) = u``, to float64 rounding.

        ``F_R`` rises strictly on ``[0, t_max]`` and between its breakpoints it is a polynomial
        (a product of one quadratic or linear factor per axis): Newton's steps from the middle
        of the piece holding ``u``, kept inside a bracket that shrinks with every step (a step
        leaving it bisects), converge quadratically, in about 6 steps.
        """
        u = np.asarray(u, dtype=float)
        knots = np.array([0.0, *(b for b in self.breakpoints if b < self.t_max), self.t_max])
        piece = np.clip(np.searchsorted(self.space_cdf(knots), u, side="left"), 1, len(knots) - 1)
        lo, hi = knots[piece - 1], knots[piece]
        r = 0.5 * (lo + hi)
        ends = (u <= 0.0) | (u >= 1.0)  # 0 and t_max: F_R has a multiple root at 0
        for _ in range(_NEWTON_STEPS):
            f = self.space_cdf(r) - u
            lo, hi = np.where(f < 0.0, r, lo), np.where(f > 0.0, r, hi)
            with np.errstate(divide="ignore", invalid="ignore"):
                step = f / self._space_slope(r)
            done = ends | (np.abs(step) <= 4.0 * np.finfo(float).eps * r)
            inside = (r - step > lo) & (r - step < hi)
            r = np.where(done | inside, r - step, 0.5 * (lo + hi))
            if np.all(done):
                break
        return np.where(u <= 0.0, 0.0, np.where(u >= 1.0, self.t_max, r))

    def _space_slope(self, r: np.ndarray) -> np.ndarray:
        """``F_R'(r)`` [1/s]: each axis's speed while it is short of the face's edge."""
        x, z = self.corner(r)
        vx = np.where(x < self.length, _speed(self.horizontal, r), 0.0)
        vz = np.where(z < self.height, _speed(self.vertical, r), 0.0)
        return (vx * z + x * vz) / (self.length * self.height)

    # ------------------------------------------------------------------ exact expectations

    def _integrate(self, cdf, breaks: list[np.ndarray]) -> np.ndarray:
        """``∫₀^t_max (1 - cdf(t)) dt`` per row, 5-point Gauss-Legendre per piece.

        ``breaks`` are arrays (one per kind of breakpoint) broadcast to the rows' shape; the
        pieces are cut at every one of them that falls inside ``(0, t_max)``.
        """
        shape = np.broadcast_shapes(*(np.shape(b) for b in breaks))
        fixed = [np.full(shape, b) for b in (0.0, *self.breakpoints)]
        knots = np.sort(
            np.stack([*fixed, *(np.broadcast_to(b, shape) for b in breaks)], -1), axis=-1
        )
        knots = np.clip(knots, 0.0, self.t_max)
        lo, hi = knots[..., :-1], knots[..., 1:]
        half = 0.5 * (hi - lo)
        t = (0.5 * (hi + lo))[..., None] + half[..., None] * _GL_NODES
        return np.sum(half * ((1.0 - cdf(t)) @ _GL_WEIGHTS), axis=-1)

    def _times(self, axis: AxisTravel, d: np.ndarray) -> np.ndarray:
        """[s] the axis's time over distance ``d``, capped so that breakpoints stay finite."""
        return np.minimum(axis.time(d), self.t_max)

    def between_mean(self, ax, az, bx, bz) -> np.ndarray:
        """[s] ``E[TB]`` between independent X ~ U([0,ax]x[0,az]) and Y ~ U([0,bx]x[0,bz])."""
        ax, az, bx, bz = np.broadcast_arrays(*(np.asarray(v, float) for v in (ax, az, bx, bz)))
        e = [v[..., None, None] for v in (ax, az, bx, bz)]

        def cdf(t):
            return between_axis_cdf(self.horizontal.distance_within(t), e[0], e[2]) * (
                between_axis_cdf(self.vertical.distance_within(t), e[1], e[3])
            )

        h, v = self.horizontal, self.vertical
        breaks = [
            self._times(h, np.minimum(ax, bx)),
            self._times(h, np.maximum(ax, bx)),
            self._times(h, np.abs(ax - bx)),
            self._times(v, np.minimum(az, bz)),
            self._times(v, np.maximum(az, bz)),
            self._times(v, np.abs(az - bz)),
        ]
        return self._integrate(cdf, breaks)

    def from_point_mean(self, px: float, pz: float, bx, bz) -> np.ndarray:
        """[s] expected leg from the point ``(px, pz)`` to Y ~ U([0,bx]x[0,bz]) [m]."""
        bx, bz = np.broadcast_arrays(np.asarray(bx, float), np.asarray(bz, float))
        bx_, bz_ = bx[..., None, None], bz[..., None, None]

        def cdf(t):
            return point_axis_cdf(self.horizontal.distance_within(t), px, bx_) * (
                point_axis_cdf(self.vertical.distance_within(t), pz, bz_)
            )

        h, v = self.horizontal, self.vertical
        breaks = [
            self._times(h, np.full_like(bx, px)),
            self._times(h, np.abs(bx - px)),
            self._times(v, np.full_like(bz, pz)),
            self._times(v, np.abs(bz - pz)),
        ]
        return self._integrate(cdf, breaks)
