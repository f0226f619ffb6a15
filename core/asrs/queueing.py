"""Waiting and response times of an aisle's requests at a given arrival rate.

Requests (storages with probability ``storage_share``, retrievals otherwise) arrive as a
Poisson stream of rate ``λ``; one crane serves them in cycles that start and end at the I/O
point (the crane waits there: ``dwell_point`` "io"). The response time of a request is its wait
plus the whole cycle that serves it (for a retrieval: until its load is at the I/O point).

Single commands (the default): every request is one single-command cycle ``S``, whatever its
kind (both kinds go to locations of the same distribution), so the aisle is an M/G/1 queue
and the Pollaczek-Khinchine formula, with the exact moments of ``S``, is exact (Kleinrock 1975,
*Queueing Systems* vol. 1, eq. 5.105; for AS/RS, Roodbergen & Vis 2009, §4):

    ρ = λ E[S],   W = λ E[S²] / (2 (1 - ρ)),   response = W + E[S],   λ_max = 1 / E[S].

The mean response doubles (from ``E[S]`` at no load) at ``ρ = 2 / (2 + E[S²]/E[S]²)``.

Interleaving (``interleave``): when the crane is free and a storage and a retrieval are both
waiting, it serves them in one dual command (Graves, Hausman & Schwarz 1977); otherwise a
single command for whichever waits; an idle crane starts a single command for the next
arrival. This two-queue system has no closed form. The numbers ``(n_s, n_r)`` waiting just
after each cycle form a Markov chain (Hur & Nam 2006): the cycle that follows is dual if both
are positive, and during a cycle of time ``S`` the arrivals are ``(i, j)`` with probability
``C(i+j, i) p_s^i p_r^j E[pois(i + j; λS)]``. The chain is truncated at ``n_s, n_r <= K``
(``K`` grown until the boundary holds < 1e-9 of the mass, at most ``MAX_K``) and solved
directly; by the semi-Markov argument the time-average number waiting is
``Σ π (n - served) E[S] + λ E[S²]/2`` over ``Σ π E[cycle + idle]``, and Little's law gives the
wait. The crane's capacity is ``λ_max = 1 / (min(p_s, p_r) E[DC] + |p_s - p_r| E[SC])``.

Rates are in requests per hour (``core.conventions.SECONDS_PER_HOUR``); times in seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import gammaln

from core import conventions as cv

#: Points of the response curve, at 0.95·i/20 of the maximum rate, i = 1..20.
CURVE_POINTS, CURVE_TOP = 20, 0.95
#: The interleaving chain's truncation K: first, largest, and the boundary mass accepted.
START_K, MAX_K, BOUNDARY_MASS = 16, 40, 1e-9


@dataclass(frozen=True)
class CycleDistribution:
    """A cycle time ``S = lower + X``: exact moments, and ``P(X > t)`` at quadrature nodes.

    ``E[h(S)] = h(lower) + Σ weights · h'(lower + nodes) · survival`` (integration by parts).
    """

    mean: float
    second_moment: float
    lower: float
    nodes: np.ndarray
    weights: np.ndarray
    survival: np.ndarray

    def poisson_pmf(self, rate: float, n: np.ndarray) -> np.ndarray:
        """``E[pois(n; rate · S)]`` [rate in 1/s]: ``n`` Poisson arrivals during the cycle."""
        n = np.asarray(n, dtype=float)[:, None]

        def pmf(s, m):
            with np.errstate(divide="ignore", invalid="ignore"):
                x = rate * s
                return np.where(m >= 0, np.exp(m * np.log(x) - x - gammaln(m + 1.0)), 0.0)

        s = self.lower + self.nodes[None, :]
        slope = rate * (pmf(s, n - 1.0) - pmf(s, n))
        start = pmf(self.lower, n)[:, 0] if self.lower > 0 else (n[:, 0] == 0) * 1.0
        return start + slope @ (self.weights * self.survival)


@dataclass(frozen=True)
class QueuePoint:
    rate: float  # [1/h]
    mean_response: float  # [s]


@dataclass(frozen=True)
class QueueFigures:
    """The queue at ``arrival_rate`` [1/h]; ``mean_wait``/``mean_response`` [s] are NaN when
    ``saturated`` (``λ >= max_rate``), and ``utilisation`` is then the offered load (the busy
    share of the crane otherwise). ``doubling_rate`` [1/h]: where the mean response is twice
    its no-load value (single commands; NaN with interleaving)."""

    arrival_rate: float
    storage_share: float
    interleave: bool
    utilisation: float
    mean_wait: float
    mean_response: float
    max_rate: float
    saturated: bool
    doubling_rate: float
    response_curve: tuple[QueuePoint, ...]


def _curve(max_rate: float, response) -> tuple[QueuePoint, ...]:
    rates = max_rate * CURVE_TOP * np.arange(1, CURVE_POINTS + 1) / CURVE_POINTS
    return tuple(QueuePoint(float(r), float(response(r))) for r in rates)


def single_command_queue(arrival_rate: float, storage_share: float, sc: CycleDistribution):
    """M/G/1 with single-command cycles ``sc`` (module docstring)."""
    m, m2 = sc.mean, sc.second_moment
    max_rate = cv.SECONDS_PER_HOUR / m

    def wait(rate):
        lam = rate / cv.SECONDS_PER_HOUR
        rho = lam * m
        return lam * m2 / (2.0 * (1.0 - rho)) if rho < 1.0 else math.nan

    rho = arrival_rate / max_rate
    w = wait(arrival_rate)
    return QueueFigures(
        arrival_rate=arrival_rate,
        storage_share=storage_share,
        interleave=False,
        utilisation=rho,
        mean_wait=w,
        mean_response=w + m,
        max_rate=max_rate,
        saturated=rho >= 1.0,
        doubling_rate=max_rate * 2.0 / (2.0 + m2 / (m * m)),
        response_curve=_curve(max_rate, lambda r: wait(r) + m),
    )


def _arrivals(dist: CycleDistribution, lam: float, ps: float, n_max: int) -> np.ndarray:
    """``a[i, j]``: probability of ``i`` storage and ``j`` retrieval arrivals in one cycle."""
    b = dist.poisson_pmf(lam, np.arange(n_max + 1))
    i, j = np.meshgrid(np.arange(n_max + 1), np.arange(n_max + 1), indexing="ij")
    with np.errstate(divide="ignore", invalid="ignore"):
        log_mix = gammaln(i + j + 1.0) - gammaln(i + 1.0) - gammaln(j + 1.0)
        mix = np.exp(log_mix + i * np.log(ps) + j * np.log1p(-ps))
    mix = np.where((i == 0) & (ps == 0.0) | (j == 0) & (ps == 1.0), 1.0, np.nan_to_num(mix))
    return np.where(i + j <= n_max, mix * b[np.minimum(i + j, n_max)], 0.0)


def _chain(lam, ps, sc: CycleDistribution, dc: CycleDistribution, k: int):
    """The truncated chain at rate ``lam`` [1/s]: (mean wait [s], share of the requests served
    in dual cycles, mass on the truncation's edge, busy share of the crane)."""
    longest = lam * (dc.lower + dc.nodes[-1])
    n_max = int(longest + 12.0 * math.sqrt(longest) + 12.0)
    a_sc, a_dc = _arrivals(sc, lam, ps, n_max), _arrivals(dc, lam, ps, n_max)
    size = k + 1
    # after each cycle the one or two served leave and the arrivals join (beyond the
    # truncation they stay at its edge); an idle crane serves the next arrival
    i, j = np.meshgrid(np.arange(size), np.arange(size), indexing="ij")
    dual = (i > 0) & (j > 0)
    reach = np.minimum(np.arange(n_max + 1), k)
    rows = np.minimum(np.maximum(i - 1, 0)[..., None] + reach, k)  # (size, size, n + 1)
    cols = np.minimum(np.maximum(j - 1, 0)[..., None] + reach, k)
    target = rows[..., :, None] * size + cols[..., None, :]
    source = (i * size + j)[..., None, None]
    weight = np.where(dual[..., None, None], a_dc, a_sc)
    p = np.bincount(
        (source * size * size + target).ravel(), weight.ravel(), minlength=size**4
    ).reshape(size * size, size * size)
    a = p.T - np.eye(size * size)
    a[-1, :] = 1.0
    rhs = np.zeros(size * size)
    rhs[-1] = 1.0
    pi = np.linalg.solve(a, rhs).reshape(size, size)
    idle = (i == 0) & (j == 0)
    served = np.where(dual, 2, np.where(idle, 0, 1))
    mean = np.where(dual, dc.mean, sc.mean)
    area = (i + j - served) * mean + lam * np.where(dual, dc.second_moment, sc.second_moment) / 2
    length = mean + np.where(idle, 1.0 / lam, 0.0)
    waiting = np.sum(pi * area) / np.sum(pi * length)
    in_dual = np.sum(pi * dual * 2) / np.sum(pi * np.maximum(served, 1))
    edge = pi[k, :].sum() + pi[:, k].sum()
    busy = np.sum(pi * mean) / np.sum(pi * length)
    return waiting / lam, in_dual, edge, busy


def _interleaved(rate, ps, sc, dc, k=START_K):
    """(wait [s], response [s], busy share, K used) of the interleaving chain at ``rate``
    [1/h], from the truncation ``k`` up."""
    lam = rate / cv.SECONDS_PER_HOUR
    while True:
        wait, in_dual, edge, busy = _chain(lam, ps, sc, dc, k)
        if edge <= BOUNDARY_MASS or k >= MAX_K:
            break
        k = min(MAX_K, int(1.5 * k))
    return wait, wait + in_dual * dc.mean + (1.0 - in_dual) * sc.mean, busy, k


def interleaved_queue(
    arrival_rate: float, storage_share: float, sc: CycleDistribution, dc: CycleDistribution
) -> QueueFigures:
    """Dual commands whenever a storage and a retrieval both wait (module docstring)."""
    ps = storage_share
    pair = min(ps, 1.0 - ps)
    max_rate = cv.SECONDS_PER_HOUR / (pair * dc.mean + abs(2.0 * ps - 1.0) * sc.mean)
    saturated = arrival_rate >= max_rate
    if saturated:
        wait = response = math.nan
        load = arrival_rate / max_rate
    else:
        wait, response, load, _ = _interleaved(arrival_rate, ps, sc, dc)
    k = [START_K]  # the truncation grows with the rate: carry it up the curve

    def response_at(r):
        *_, response, _, k[0] = _interleaved(r, ps, sc, dc, k[0])
        return response

    return QueueFigures(
        arrival_rate=arrival_rate,
        storage_share=ps,
        interleave=True,
        utilisation=load,
        mean_wait=wait,
        mean_response=response,
        max_rate=max_rate,
        saturated=saturated,
        doubling_rate=math.nan,  # not computed: a root search costs ~10 chain solves
        response_curve=_curve(max_rate, response_at),
    )
