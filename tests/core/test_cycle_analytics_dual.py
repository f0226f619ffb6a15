"""Cycle-time percentiles (single and dual command) against an independent Monte Carlo.

The bound: with 10^6 sampled cycles, every true quantile lies between the empirical quantiles
at ``p ± ε``, ``ε = 0.0027`` (DKW, α = 1e-6, ``tests/core/crane_mc.py``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.asrs import (
    AxisTravel,
    ClassBasedStorage,
    Face,
    StorageClass,
    TurnoverStorage,
    axis_profile,
)
from core.asrs.analytics import cycle_analytics
from core.asrs.dual_cycle import DualCycle
from core.asrs.storage import Demand, RandomStorage
from tests.core.crane_mc import Crane, dkw_epsilon

N = 1_000_000
LEVELS = [1.0, 10.0, 50.0, 90.0, 95.0, 99.0]
RACKS = [  # length, height, vx, vz, ax, az: the four racks of tests/core/test_cycle_time.py
    (100.0, 30.0, 3.0, 1.0, 0.5, 0.5),  # pallet crane
    (40.0, 12.0, 5.0, 3.0, 3.0, 2.5),  # miniload
    (20.0, 30.0, 4.0, 1.5, 0.3, 0.4),  # lift-dominant, long triangles
    (5.0, 2.0, 4.0, 1.5, 0.3, 0.4),  # short rack: every move a triangle
]
ABC = ((0.2, 0.8), (0.3, 0.15), (0.5, 0.05))


def face_of(length, height, vx, vz, ax, az):
    return Face(length, height, AxisTravel(vx, ax), AxisTravel(vz, az))


def assert_within_dkw(samples, levels, quantiles):
    eps = dkw_epsilon(len(samples))
    p = np.asarray(levels) / 100.0
    lo = np.quantile(samples, np.clip(p - eps, 0.0, 1.0))
    hi = np.quantile(samples, np.clip(p + eps, 0.0, 1.0))
    inside = (np.asarray(quantiles) >= lo) & (np.asarray(quantiles) <= hi)
    assert inside.all(), (list(quantiles), list(lo), list(hi))


@pytest.mark.parametrize("model", ["constant-velocity", "acceleration-aware"])
@pytest.mark.parametrize("rack", RACKS, ids=["pallet", "miniload", "lift", "short"])
def test_percentiles_random_storage_against_monte_carlo(rack, model):
    length, height, vx, vz, ax, az = rack
    if model == "constant-velocity":
        ax = az = math.inf
    crane = Crane(length, height, vx, vz, ax, az)
    rng = np.random.default_rng(11)
    single, dual = crane.cycles(crane.uniform(rng, N), crane.uniform(rng, N))
    tlu = 7.5
    out = cycle_analytics(
        face_of(length, height, vx, vz, ax, az), load_unload_time=tlu, percentiles=LEVELS
    )
    assert_within_dkw(single + 2 * tlu, LEVELS, out.single_percentiles)
    assert_within_dkw(dual + 4 * tlu, LEVELS, out.dual_percentiles)


@pytest.mark.parametrize("rack", RACKS[:2], ids=["pallet", "miniload"])
def test_percentiles_class_storage_against_monte_carlo(rack):
    crane = Crane(*rack)
    rng = np.random.default_rng(12)
    a, b = crane.class_locations(rng, ABC, N), crane.class_locations(rng, ABC, N)
    single, dual = crane.cycles(a, b)
    policy = ClassBasedStorage(tuple(StorageClass(n, *c) for n, c in zip("ABC", ABC, strict=True)))
    out = cycle_analytics(face_of(*rack), storage=policy, percentiles=LEVELS)
    assert_within_dkw(single, LEVELS, out.single_percentiles)
    assert_within_dkw(dual, LEVELS, out.dual_percentiles)


@pytest.mark.parametrize("ax", [0.5, math.inf], ids=["acceleration-aware", "constant-velocity"])
def test_percentiles_turnover_storage_against_monte_carlo(ax):
    rack = (100.0, 30.0, 3.0, 1.0, ax, ax)
    crane = Crane(*rack)
    rng = np.random.default_rng(13)
    a, b = crane.turnover_locations(rng, 0.3, N), crane.turnover_locations(rng, 0.3, N)
    single, dual = crane.cycles(a, b)
    out = cycle_analytics(face_of(*rack), storage=TurnoverStorage(0.3), percentiles=LEVELS)
    assert_within_dkw(single, LEVELS, out.single_percentiles)
    assert_within_dkw(dual, LEVELS, out.dual_percentiles)


def test_square_in_time_single_cycle_percentiles_in_closed_form():
    """Q = 1 at constant velocity: F_R(r) = (r/T)², so 2R has the quantile 2T sqrt(p)."""
    out = cycle_analytics(face_of(60.0, 20.0, 3.0, 1.0, math.inf, math.inf), percentiles=LEVELS)
    expected = [2.0 * 20.0 * math.sqrt(p / 100.0) for p in LEVELS]
    assert out.single_percentiles == pytest.approx(expected, rel=1e-13)


def test_dual_cycle_cdf_is_within_its_stated_accuracy():
    """The module's accuracy claim: |ΔF| <= 2e-5 against the same quadrature refined 8x."""
    for rack in (
        *RACKS,
        (100.0, 30.0, 3.0, 1.0, math.inf, math.inf),
        (75.0, 3.0, 0.7, 1.7, math.inf, math.inf),
    ):
        for policy in (
            RandomStorage(),
            ClassBasedStorage(tuple(StorageClass(n, *c) for n, c in zip("ABC", ABC, strict=True))),
        ):
            dual = DualCycle(Demand(face_of(*rack), policy))
            t = np.linspace(0.1, 2.9, 15) * dual.demand.face.t_max
            assert np.abs(dual.cdf(t) - dual.cdf(t, rule=(16, 8))).max() <= 2e-5


def test_dual_cycle_quantiles_invert_the_cdf():
    dual = DualCycle(Demand(face_of(*RACKS[0]), RandomStorage()))
    p = np.array([0.001, 0.01, 0.5, 0.99, 0.999])
    assert dual.cdf(dual.quantile(p)) == pytest.approx(p, abs=1e-7)
    assert dual.cdf(np.array([0.0, 3.0 * dual.demand.face.t_max])) == pytest.approx([0.0, 1.0])


def bisect(f, lo, hi):
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        up = f(mid) > 0
        lo, hi = np.where(up, lo, mid), np.where(up, mid, hi)
    return lo


@pytest.mark.parametrize("seed", range(6))
def test_closed_form_roots_against_bisection(seed):
    """The compiled scalar roots of core.asrs.axis_profile against bisection on the travel
    model's own time and distance (``AxisTravel``, numpy)."""
    rng = np.random.default_rng(seed)
    accel = math.inf if seed == 0 else rng.uniform(0.1, 5.0)
    travel, size = AxisTravel(rng.uniform(0.5, 5.0), accel), rng.uniform(1.0, 200.0)
    ax = axis_profile.axis_record(travel, size)
    tau, dist = travel.time, travel.distance_within
    r = rng.uniform(0.0, float(tau(size)), 200)
    t = rng.uniform(2.0 * r, 4.0 * r + 1.0)
    d, s = dist(r), t - r
    scalar = {
        name: np.vectorize(lambda *args, f=getattr(axis_profile, name): f(ax, *args))
        for name in ("split_point", "middle_point", "beyond_point", "dist", "tau")
    }
    assert scalar["dist"](t) == pytest.approx(dist(t), rel=1e-14)
    assert scalar["tau"](d) == pytest.approx(tau(d), rel=1e-14)
    if not travel.constant_velocity:  # psi(y) = tau(d - y) + tau(y) = s on [0, d/2]
        rises = 2.0 * tau(0.5 * d) > s  # where psi rises above s
        y = bisect(lambda y: tau(d - y) + tau(y) - s, np.zeros_like(d), 0.5 * d)
        split = scalar["split_point"](d, s)
        assert split[rises] == pytest.approx(y[rises], rel=1e-12, abs=1e-9)
        m = bisect(lambda x: 2.0 * tau(0.5 * dist(x)) + x - t, np.zeros_like(t), t)
        assert scalar["middle_point"](t) == pytest.approx(m, rel=1e-12)
    b = bisect(lambda x: tau(dist(x) - d) + x - s, r.copy(), s.copy())
    assert scalar["beyond_point"](d, s) == pytest.approx(b, rel=1e-12)
    c = rng.uniform(0.0, 2.0 * size, 200)
    out = np.empty(axis_profile.PAIR_ROOTS)
    for sign in (1.0, -1.0):  # every sign change of d(s - x) + sign d(x) - c on a fine scan
        for row in range(200):
            found = out[: axis_profile.pair_roots(ax, s[row], c[row], sign, out, 0)]
            x = np.linspace(0.0, 1.0, 4001) * s[row]
            f = dist(s[row] - x) + sign * dist(x) - c[row]
            crossings = x[1:][np.diff(np.sign(f)) != 0]
            for x0 in crossings:
                assert np.min(np.abs(found - x0)) <= s[row] / 4000 + 1e-9
            # and no root where there is no crossing
            for x1 in found:
                assert np.min(np.abs(crossings - x1), initial=np.inf) <= s[row] / 4000 + 1e-9
