"""An independent Monte Carlo of crane cycles, written without ``core.asrs``.

Travel times are the time-optimal rest-to-rest profile written out again (triangle below
``v²/a``, trapezoid above), locations are drawn by the policy's own definition: random uniform
over the face; a class-based request picks its class by request share and a location uniform
in the class's zone (a band of one-way time whose bounds are found from a uniform sample's
empirical quantiles, by rejection); a turnover request is the location at space rank
``v^(1/s)`` of a large sorted uniform sample (the ABC curve ``G(x) = x^s`` inverted).

The quantile error bound is the Dvoretzky-Kiefer-Wolfowitz inequality with Massart's constant:
``P(sup |F_n - F| > ε) <= 2 exp(-2 n ε²)``, so with probability ``1 - α`` every quantile ``q_p`` of
the true law lies between the empirical quantiles at ``p - ε`` and ``p + ε``,
``ε = sqrt(ln(2/α) / (2n))`` (``α = 1e-6``: ``ε = 0.0027`` at ``n = 10^6``).
"""

from __future__ import annotations

import math

import numpy as np

ALPHA = 1e-6


def dkw_epsilon(n: int, alpha: float = ALPHA) -> float:
    return math.sqrt(math.log(2.0 / alpha) / (2.0 * n))


def travel(d, v, a):
    """[s] rest-to-rest time over |d| at speed v and acceleration a (inf: constant speed)."""
    d = np.abs(d)
    if math.isinf(a):
        return d / v
    return np.where(d < v * v / a, 2.0 * np.sqrt(d / a), d / v + v / a)


class Crane:
    """A rack face ``length`` x ``height`` [m] and the axis limits (vx, vz, ax, az)."""

    def __init__(self, length, height, vx, vz, ax=math.inf, az=math.inf):
        self.length, self.height = length, height
        self.vx, self.vz, self.ax, self.az = vx, vz, ax, az

    def one_way(self, x, z):
        return np.maximum(travel(x, self.vx, self.ax), travel(z, self.vz, self.az))

    def leg(self, x1, z1, x2, z2):
        return np.maximum(travel(x1 - x2, self.vx, self.ax), travel(z1 - z2, self.vz, self.az))

    def uniform(self, rng, n):
        return rng.uniform(0.0, self.length, n), rng.uniform(0.0, self.height, n)

    def class_locations(self, rng, classes, n):
        """``classes`` = [(space_share, request_share)]: zones by one-way time, densest first."""
        s = np.array([c[0] for c in classes])
        q = np.array([c[1] for c in classes])
        order = np.argsort(-q / s, kind="stable")
        reference = self.one_way(*self.uniform(rng, 4_000_000))
        bounds = np.concatenate([[0.0], np.quantile(reference, np.cumsum(s[order])[:-1]), [np.inf]])
        zone = rng.choice(len(classes), size=n, p=q[order])
        x, z = np.empty(n), np.empty(n)
        todo = np.arange(n)
        while todo.size:
            xt, zt = self.uniform(rng, todo.size)
            r = self.one_way(xt, zt)
            ok = (r >= bounds[zone[todo]]) & (r < bounds[zone[todo] + 1])
            x[todo[ok]], z[todo[ok]] = xt[ok], zt[ok]
            todo = todo[~ok]
        return x, z

    def turnover_locations(self, rng, skew, n, reference=4_000_000):
        x, z = self.uniform(rng, reference)
        order = np.argsort(self.one_way(x, z))
        rank = np.minimum(
            (rng.uniform(size=n) ** (1.0 / skew) * reference).astype(int), reference - 1
        )
        return x[order][rank], z[order][rank]

    def cycles(self, a, b):
        """(single = I/O->A->I/O, dual = I/O->A->B->I/O) travel times for locations a, b."""
        ra, rb = self.one_way(*a), self.one_way(*b)
        return 2.0 * ra, ra + self.leg(*a, *b) + rb
