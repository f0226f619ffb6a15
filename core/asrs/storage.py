"""Storage policies: where on the rack face the storage and retrieval requests go.

Zones are laid out in travel time from the I/O point: with ``R`` the one-way time of a
location (``max(τ_x(x), τ_z(z))``, the Chebyshev-time metric of the travel model) and
``F_R(r)`` the share of the face within ``r`` (:meth:`core.asrs.distributions.Face.space_cdf`),
a policy is its *ABC curve* ``G``: the share of requests that go to the nearest share ``u`` of
the space. The one-way time of a request then has the CDF ``F_req(r) = G(F_R(r))``.

==========  ===================================================  ==========================
policy      ``G(u)``                                             source
==========  ===================================================  ==========================
random      ``u``                                                Bozer & White (1984)
class       piecewise linear: class ``k`` (sorted by request     Hausman, Graves & Schwarz
            density ``q_k/s_k``, the densest nearest) takes the  (1976), §3
            band ``r_{k-1} < R <= r_k`` with ``F_R(r_k) =
            s_1 + ... + s_k``, slope ``q_k/s_k`` on it
turnover    ``u^s``, ``0 < s <= 1`` (the limit of many classes)  Hausman, Graves & Schwarz
                                                                 (1976), §2 (their ABC curve)
==========  ===================================================  ==========================

A zone is a level-set band of the one-way time: the L-shaped region between the corner
rectangles ``[0, x_{k-1}] x [0, z_{k-1}]`` and ``[0, x_k] x [0, z_k]`` (``Face.corner``).
Within a zone the locations are uniform (random storage inside the class), so the request
density on the face depends on ``R`` only, ``g(R) = G'(F_R(R))``, and is a non-negative
*mixture of corner rectangles*: ``g = Σ_k (g_k - g_{k+1}) 1[R <= r_k]`` for classes, and for
turnover ``s · U(face) + (1 - s) · ∫₀¹ U(rectangle at F_R = v^{1/s}) dv``. Inside one
rectangle the axes are independent (``core.asrs.distributions``), which gives every
expectation exactly (classes) or by a graded Gauss-Legendre quadrature over ``v`` (turnover).

Storage and retrieval requests follow the same distribution (what is stored is retrieved), and
the two locations of a dual command are independent (Graves, Hausman & Schwarz 1977).
Units: see ``core.conventions``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from core.asrs.distributions import Face
from core.errors import InvalidInput

#: Shares must sum to 1 within this (absolute, dimensionless).
SHARE_TOLERANCE = 1e-9
#: Smallest turnover skew ``s``: ``G(0.02) = 0.92``, beyond the usual 20/80 (s = 0.14) and
#: 10/90 (s = 0.046) curves; below it the median request sits within ~1e-8 of the I/O time.
MIN_SKEW = 0.02

_GL10 = np.polynomial.legendre.leggauss(10)
_GL6 = np.polynomial.legendre.leggauss(6)
#: The turnover mixture over ``v`` (``between_mean``): 8 equal panels, the first graded 4 times
#: towards 0, 6 nodes each (~90 rectangles): ``E[TB]`` within 4e-7 relative at ``s = 0.05``,
#: 1e-8 at ``s = 0.4``, of a quadrature refined 2x in panels, grading and nodes.
MIXTURE_PANELS = 8
#: Geometric grading towards 0 for the turnover density ``∝ F_R^(s-1)``: panels shrink by 4
#: each, 20 of them (down to 4^-20 ≈ 1e-12 of the first panel); 10 Gauss-Legendre nodes resolve
#: ``u^s`` on each panel to ~1e-10 relative, whatever ``s``.
GRADING_RATIO, GRADING_LEVELS = 0.25, 20


@dataclass(frozen=True)
class StorageClass:
    """One class of items: its share of the locations and of the requests (both in [0, 1])."""

    name: str
    space_share: float
    request_share: float


@dataclass(frozen=True)
class RandomStorage:
    """Every location equally likely (the default)."""


@dataclass(frozen=True)
class ClassBasedStorage:
    """Classes in zones by travel time, the highest request density nearest the I/O point."""

    classes: tuple[StorageClass, ...]

    def __post_init__(self) -> None:
        if not self.classes:
            raise InvalidInput("storage 'class' needs at least one class", loc=("classes",))
        names = [c.name for c in self.classes]
        for i, c in enumerate(self.classes):
            if names.index(c.name) != i:
                raise InvalidInput(
                    f"classes[{i}].name {c.name!r} repeats classes[{names.index(c.name)}]",
                    loc=("classes", i, "name"),
                )
            if not c.space_share > 0.0:
                why = (
                    f"with request_share = {c.request_share}: a class with requests needs space"
                    if c.request_share > 0.0
                    else "; every class needs some space (drop the class instead)"
                )
                raise InvalidInput(
                    f"classes[{i}] {c.name!r}: space_share = {c.space_share} {why}",
                    loc=("classes", i, "space_share"),
                )
        for field in ("space_share", "request_share"):
            total = math.fsum(getattr(c, field) for c in self.classes)
            if abs(total - 1.0) > SHARE_TOLERANCE:
                raise InvalidInput(
                    f"classes: the {field}s sum to {total:.12g}; they must sum to 1 "
                    f"(within {SHARE_TOLERANCE:g})",
                    loc=("classes",),
                )


@dataclass(frozen=True)
class TurnoverStorage:
    """Turnover-based storage with the ABC curve ``G(u) = u^skew`` (``skew = 1``: random)."""

    skew: float

    def __post_init__(self) -> None:
        if not (MIN_SKEW <= self.skew <= 1.0):
            raise InvalidInput(
                f"turnover_skew = {self.skew} must be in [{MIN_SKEW}, 1] (G(u) = u^skew)",
                loc=("turnover_skew",),
            )


StoragePolicy = RandomStorage | ClassBasedStorage | TurnoverStorage


@dataclass(frozen=True)
class Zone:
    """Where one class lives: the band ``inner_time < R <= outer_time`` [s] of one-way time.

    ``inner_corner`` and ``outer_corner`` [m] are the far corners ``(x, z)`` of the corner
    rectangles the band lies between; ``outline`` is the band's polygon on the face.
    """

    name: str
    space_share: float
    request_share: float
    inner_time: float
    outer_time: float
    inner_corner: tuple[float, float]
    outer_corner: tuple[float, float]

    @property
    def outline(self) -> tuple[tuple[float, float], ...]:
        """[m] the L-shaped band as a closed polygon (x, z), counter-clockwise."""
        (xi, zi), (xo, zo) = self.inner_corner, self.outer_corner
        points = [(xi, 0.0), (xo, 0.0), (xo, zo), (0.0, zo), (0.0, zi), (xi, zi)]
        return tuple(p for i, p in enumerate(points) if p != points[i - 1])


def graded_panels(lo: float, hi: float, n: int = GRADING_LEVELS) -> np.ndarray:
    """Knots ``lo, lo + (hi-lo)·r^n, ..., lo + (hi-lo)·r, hi``: panels shrinking towards ``lo``."""
    return lo + (hi - lo) * np.concatenate([[0.0], GRADING_RATIO ** np.arange(n, -1, -1)])


def gauss_on(knots: np.ndarray, rule=_GL10) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights (10 per panel by default) between sorted ``knots``."""
    lo, hi = knots[:-1, None], knots[1:, None]
    x, w = rule
    return (0.5 * (lo + hi) + 0.5 * (hi - lo) * x).ravel(), (0.5 * (hi - lo) * w).ravel()


class Demand:
    """The distribution of request locations on ``face`` under ``policy``.

    Zones (class-based only) are kept in request order; ``_order`` sorts them by density.
    """

    def __init__(self, face: Face, policy: StoragePolicy) -> None:
        self.face = face
        self.policy = policy
        self._density = np.ones(1)
        self._cum = np.array([0.0, 1.0])  # cumulative space shares at the zone boundaries
        self.zones: tuple[Zone, ...] = ()
        if isinstance(policy, ClassBasedStorage):
            self._layout(policy.classes)

    def _layout(self, classes: tuple[StorageClass, ...]) -> None:
        s = np.array([c.space_share for c in classes])
        q = np.array([c.request_share for c in classes])
        order = np.argsort(-q / s, kind="stable")
        cum = np.concatenate([[0.0], np.cumsum(s[order])])
        cum[-1] = 1.0
        times = self.face.space_quantile(cum)
        times[0], times[-1] = 0.0, self.face.t_max
        xs, zs = self.face.corner(times)
        zones: list[Zone | None] = [None] * len(classes)
        for k, i in enumerate(order):
            zones[i] = Zone(
                classes[i].name,
                classes[i].space_share,
                classes[i].request_share,
                float(times[k]),
                float(times[k + 1]),
                (float(xs[k]), float(zs[k])),
                (float(xs[k + 1]), float(zs[k + 1])),
            )
        self.zones = tuple(zones)
        self._order = order
        self._density = (q / s)[order]
        self._cum = cum
        self._times = times

    @property
    def turnover(self) -> bool:
        return isinstance(self.policy, TurnoverStorage)

    @property
    def boundaries(self) -> tuple[float, ...]:
        """[s] one-way times where the request density jumps (the zone boundaries)."""
        return tuple(float(t) for t in self._times[1:-1]) if self.zones else ()

    # -------------------------------------------------------------- the ABC curve and CDF

    def abc(self, u: np.ndarray) -> np.ndarray:
        """``G(u)``: share of requests to the nearest share ``u`` of the space."""
        u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
        if self.turnover:
            return u**self.policy.skew
        lo, hi = self._cum[:-1], self._cum[1:]
        return np.clip(u[..., None] - lo, 0.0, hi - lo) @ self._density

    @property
    def density_steps(self) -> tuple[np.ndarray, np.ndarray]:
        """``(steps, density)``: ``G'(u)``, the request density at the space share ``u``
        relative to random storage, is ``density[i]`` for ``u`` in ``(steps[i - 1], steps[i]]``
        under random and class-based storage (the inner cumulative space shares;
        ``density[0]`` up to ``steps[0]``). Under turnover storage it is ``s u^(s - 1)``."""
        return np.ascontiguousarray(self._cum[1:-1]), np.ascontiguousarray(self._density)

    def cdf(self, r: np.ndarray) -> np.ndarray:
        """``F_req(r) = G(F_R(r))``: share of requests within one-way time ``r`` [s]."""
        return self.abc(self.face.space_cdf(r))

    def quantile(self, p: np.ndarray) -> np.ndarray:
        """[s] the one-way time ``r`` with ``F_req(r) = p`` (``G`` inverted in closed form)."""
        p = np.asarray(p, dtype=float)
        if self.turnover:
            return self.face.space_quantile(p ** (1.0 / self.policy.skew))
        g_cum = np.concatenate([[0.0], np.cumsum(np.diff(self._cum) * self._density)])
        k = np.clip(np.searchsorted(g_cum, p, side="left") - 1, 0, len(self._density) - 1)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self._cum[k] + (p - g_cum[k]) / self._density[k]
        return self.face.space_quantile(np.where(self._density[k] > 0, u, self._cum[k]))

    def moment(self, power: int = 1) -> float:
        """``E[R^power]`` [s^power] of a request's one-way time: ``∫ p t^(p-1) (1 - F_req) dt``."""
        t, w = gauss_on(self.knots())
        return float(np.sum(w * power * t ** (power - 1) * (1.0 - self.cdf(t))))

    def knots(self) -> np.ndarray:
        """Panel ends over ``[0, t_max]`` [s] where ``F_req`` is smooth in between (graded
        towards 0 for turnover, whose density is singular there)."""
        face = self.face
        knots = np.unique([0.0, face.t_max, *face.breakpoints, *self.boundaries])
        if self.turnover:
            knots = np.unique(np.concatenate([graded_panels(0.0, knots[1]), knots]))
        return knots

    # ---------------------------------------------------------- mixture of corner rectangles

    @cached_property
    def mixture(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(weight, x, z)``: the request density as ``Σ weight · U([0, x] x [0, z])``."""
        face = self.face
        if isinstance(self.policy, RandomStorage):
            return np.ones(1), np.array([face.length]), np.array([face.height])
        if self.turnover:
            s = self.policy.skew
            kinks = (face.space_cdf(np.array(face.breakpoints)) ** s).clip(0.0, 1.0)
            knots = np.unique(
                np.concatenate(
                    [
                        graded_panels(0.0, 1 / MIXTURE_PANELS, 4),
                        np.linspace(0, 1, MIXTURE_PANELS + 1),
                        kinks,
                    ]
                )
            )
            v, w = gauss_on(knots, _GL6)
            x, z = face.corner(face.space_quantile(v ** (1.0 / s)))
            return (
                np.concatenate([[s], (1.0 - s) * w]),
                np.concatenate([[face.length], x]),
                np.concatenate([[face.height], z]),
            )
        step = self._density - np.append(self._density[1:], 0.0)
        keep = step > 0
        x, z = face.corner(self._times[1:])
        return (step * self._cum[1:])[keep], x[keep], z[keep]

    def one_way_mean(self) -> float:
        """[s] expected I/O → request location travel."""
        return self.moment(1)

    def between_mean(self) -> float:
        """[s] expected travel between two independent request locations."""
        w, x, z = self.mixture
        i, j = np.triu_indices(len(w))  # E[TB] is symmetric in the two rectangles
        e = self.face.between_mean(x[i], z[i], x[j], z[j])
        return float(np.sum(np.where(i == j, 1.0, 2.0) * w[i] * w[j] * e))

    def from_point_mean(self, point: tuple[float, float]) -> float:
        """[s] expected travel from ``point`` (x, z) [m] to a request location."""
        w, x, z = self.mixture
        return float(w @ self.face.from_point_mean(point[0], point[1], x, z))

    # ------------------------------------------------------------------------- per class

    def zone_one_way_mean(self, i: int) -> float:
        """[s] expected I/O → location travel for a location uniform in zone ``i``."""
        k = int(np.flatnonzero(self._order == i)[0])
        lo, hi = self._cum[k], self._cum[k + 1]
        t, w = gauss_on(np.unique([*self.knots(), self._times[k], self._times[k + 1]]))
        inside = np.clip((self.face.space_cdf(t) - lo) / (hi - lo), 0.0, 1.0)
        return float(np.sum(w * (1.0 - inside)))

    def zone_between_mean(self, i: int) -> float:
        """[s] expected travel between two independent locations uniform in zone ``i``.

        The zone is the outer corner rectangle minus the inner one, so with areas ``A``, ``B``:
        ``E = (A² E_oo - 2AB E_oi + B² E_ii) / (A - B)²``.
        """
        zone = self.zones[i]
        (xi, zi), (xo, zo) = zone.inner_corner, zone.outer_corner
        face = self.face
        area = np.array([xo * zo, xi * zi]) / (face.length * face.height)
        xs, zs = np.array([xo, xi]), np.array([zo, zi])
        e = face.between_mean(xs[:, None], zs[:, None], xs[None, :], zs[None, :])
        c = np.array([area[0], -area[1]])
        return float(c @ e @ c / (area[0] - area[1]) ** 2)
