"""The queue against a discrete-event simulation (SimPy) of the same aisle.

The simulation draws each cycle's time from an independent Monte Carlo of the crane
(``tests/core/crane_mc.py``), not from ``core.asrs``; requests arrive as a seeded Poisson
stream. Mean wait and response are estimated by batch means after a warm-up; the test asserts
the analytic answer is within 2 % and that the simulation is precise enough for that to mean
something (its 95 % interval within 1.2 %).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest
import simpy

from core.asrs import AxisTravel, Face, cycle_analytics
from tests.core.crane_mc import Crane

RACK = (100.0, 30.0, 3.0, 1.0, 0.5, 0.5)
TLU = 10.0
BATCHES = 20


@pytest.fixture(scope="module")
def pools():
    """10^6 single- and dual-cycle times [s] of the crane, handling included."""
    crane = Crane(*RACK)
    rng = np.random.default_rng(31)
    single, dual = crane.cycles(crane.uniform(rng, 1_000_000), crane.uniform(rng, 1_000_000))
    return single + 2 * TLU, dual + 4 * TLU


def simulate(rate_per_hour, storage_share, pools, interleave, n, seed):
    """(waits, responses) [s] of n requests, in arrival order."""
    rng = np.random.default_rng(seed)
    gaps = rng.exponential(3600.0 / rate_per_hour, n)
    storage = rng.uniform(size=n) < storage_share
    single = rng.choice(pools[0], n)
    dual = rng.choice(pools[1], n)
    env = simpy.Environment()
    waiting = {True: deque(), False: deque()}  # storages, retrievals: (arrival, index)
    wait, response = np.full(n, np.nan), np.full(n, np.nan)
    bell = [env.event()]

    def arrivals():
        for i in range(n):
            yield env.timeout(gaps[i])
            waiting[bool(storage[i])].append((env.now, i))
            if not bell[0].triggered:
                bell[0].succeed()

    def crane():
        served = 0
        while served < n:
            if not waiting[True] and not waiting[False]:
                bell[0] = env.event()
                yield bell[0]
            if interleave and waiting[True] and waiting[False]:
                jobs = [waiting[True].popleft(), waiting[False].popleft()]
                duration = dual[served]
            else:  # the oldest request, whatever its kind
                s, r = waiting[True], waiting[False]
                first = s if s and (not r or s[0][0] <= r[0][0]) else r
                jobs, duration = [first.popleft()], single[served]
            for arrived, i in jobs:
                wait[i] = env.now - arrived
                response[i] = wait[i] + duration
            served += len(jobs)
            yield env.timeout(duration)

    env.process(arrivals())
    env.process(crane())
    env.run()
    return wait, response


def batch_mean(x, warmup):
    batches = np.array_split(x[warmup:], BATCHES)
    means = np.array([b.mean() for b in batches])
    return means.mean(), 2.09 * means.std(ddof=1) / math.sqrt(BATCHES)  # t(19) 97.5 %


@pytest.mark.slow
@pytest.mark.parametrize("load", [0.5, 0.8])
@pytest.mark.parametrize("interleave", [False, True], ids=["single", "interleave"])
def test_queue_against_discrete_event_simulation(pools, load, interleave):
    face = Face(RACK[0], RACK[1], AxisTravel(RACK[2], RACK[4]), AxisTravel(RACK[3], RACK[5]))
    probe = cycle_analytics(face, load_unload_time=TLU, arrival_rate=1.0, interleave=interleave)
    rate = load * probe.queue.max_rate
    q = cycle_analytics(face, load_unload_time=TLU, arrival_rate=rate, interleave=interleave).queue
    assert not q.saturated
    n = 1_000_000 if load == 0.5 else 3_000_000  # ~5 and ~10 s
    wait, response = simulate(rate, 0.5, pools, interleave, n, seed=int(10 * load) + interleave)
    for exact, samples in ((q.mean_wait, wait), (q.mean_response, response)):
        mean, half_width = batch_mean(samples, warmup=n // 20)
        assert half_width <= 0.012 * mean
        assert exact == pytest.approx(mean, rel=0.02)


def test_single_command_queue_is_pollaczek_khinchine(pools):
    """The single-command queue's formulas, with the cycle moments checked by Monte Carlo."""
    face = Face(RACK[0], RACK[1], AxisTravel(RACK[2], RACK[4]), AxisTravel(RACK[3], RACK[5]))
    q = cycle_analytics(face, load_unload_time=TLU, arrival_rate=30.0).queue
    s = pools[0]
    lam = 30.0 / 3600.0
    rho = lam * s.mean()
    assert q.utilisation == pytest.approx(rho, rel=1e-3)
    assert q.max_rate == pytest.approx(3600.0 / s.mean(), rel=1e-3)
    assert q.mean_wait == pytest.approx(lam * (s**2).mean() / (2 * (1 - rho)), rel=2e-3)
    assert q.mean_response == pytest.approx(q.mean_wait + s.mean(), rel=1e-3)
    # the curve: 20 points up to 0.95 of the maximum, response rising
    rates = [p.rate for p in q.response_curve]
    assert len(rates) == 20 and rates[-1] == pytest.approx(0.95 * q.max_rate)
    assert np.all(np.diff([p.mean_response for p in q.response_curve]) > 0)
    # at the doubling rate the response is twice the no-load one, E[S]
    d = cycle_analytics(face, load_unload_time=TLU, arrival_rate=q.doubling_rate).queue
    assert d.mean_response == pytest.approx(2 * s.mean(), rel=1e-3)


def test_saturated_queue_answers_with_the_maximum_rate():
    face = Face(100.0, 30.0, AxisTravel(3.0), AxisTravel(1.0))
    for interleave in (False, True):
        q = cycle_analytics(face, arrival_rate=500.0, interleave=interleave).queue
        assert q.saturated and q.utilisation > 1.0
        assert math.isnan(q.mean_wait) and math.isnan(q.mean_response)
        assert q.max_rate < 500.0 and len(q.response_curve) == 20


def test_interleaving_capacity_pairs_the_rarer_kind():
    """1/λ_max = min(p_s, p_r) E[DC] + |p_s - p_r| E[SC]: all storages of the rarer kind ride in
    dual cycles; the surplus of the other kind goes single."""
    face = Face(100.0, 30.0, AxisTravel(3.0), AxisTravel(1.0))
    a = cycle_analytics(face, arrival_rate=10.0, storage_share=0.3, interleave=True)
    expected = 3600.0 / (0.3 * a.dual_command + 0.4 * a.single_command)
    assert a.queue.max_rate == pytest.approx(expected, rel=1e-12)
    single = cycle_analytics(face, arrival_rate=10.0)
    assert a.queue.max_rate > single.queue.max_rate
    assert a.queue.mean_wait < single.queue.mean_wait
