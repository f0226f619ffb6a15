"""Storage policies and dwell points: closed forms of Hausman, Graves & Schwarz, the one-class
limit, and an independent Monte Carlo (``tests/core/crane_mc.py``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.asrs import (
    AxisTravel,
    ClassBasedStorage,
    Face,
    RandomStorage,
    StorageClass,
    TurnoverStorage,
    cycle_analytics,
    cycle_times,
)
from core.errors import InvalidInput
from tests.core.crane_mc import Crane

N = 1_000_000
ABC = (StorageClass("A", 0.2, 0.8), StorageClass("B", 0.3, 0.15), StorageClass("C", 0.5, 0.05))
PALLET = (100.0, 30.0, 3.0, 1.0, 0.5, 0.5)


def face_of(length, height, vx, vz, ax=math.inf, az=math.inf):
    return Face(length, height, AxisTravel(vx, ax), AxisTravel(vz, az))


def hgs_class_single_command(x, q, T):
    """Hausman, Graves & Schwarz (1976), Management Science 22(6):629-638, class-based storage
    on a square-in-time rack (T = L/v_x = H/v_z), constant speeds, classes by turnover nearest
    first: class i holds the share x_i - x_{i-1} of the space in the band r_{i-1} < R <= r_i,
    r_i = sqrt(x_i) T (F_R(r) = (r/T)²), so E[R | i] = 2/3 (r_i³ - r_{i-1}³) / (r_i² - r_{i-1}²)
    and E(SC) = 4/3 T Σ q_i (x_i^{3/2} - x_{i-1}^{3/2}) / (x_i - x_{i-1}). We could not get the
    paper's text here; this is the derivation of its result, written out."""
    x = np.concatenate([[0.0], np.cumsum(x)])
    return (
        4.0
        / 3.0
        * T
        * sum(q[i] * (x[i + 1] ** 1.5 - x[i] ** 1.5) / (x[i + 1] - x[i]) for i in range(len(q)))
    )


def test_hausman_graves_schwarz_class_based_closed_form():
    out = cycle_analytics(face_of(60.0, 20.0, 3.0, 1.0), storage=ClassBasedStorage(ABC))
    expected = hgs_class_single_command([0.2, 0.3, 0.5], [0.8, 0.15, 0.05], T=20.0)
    assert out.single_command == pytest.approx(expected, rel=1e-9)
    # each class alone, from its band
    for c, zone in zip(out.classes, ((0.0, 0.2), (0.2, 0.5), (0.5, 1.0)), strict=True):
        lo, hi = (math.sqrt(v) * 20.0 for v in zone)
        assert c.single_command == pytest.approx(
            4.0 / 3.0 * (hi**3 - lo**3) / (hi**2 - lo**2), rel=1e-12
        )
        assert (c.zone.inner_time, c.zone.outer_time) == pytest.approx((lo, hi), rel=1e-12)


@pytest.mark.parametrize("s", [0.05, 0.139, 0.3, 0.7, 1.0])
def test_hausman_graves_schwarz_turnover_closed_form(s):
    """HGS (1976): with the ABC curve G(x) = x^s on a square-in-time rack,
    E(SC) = 2 ∫ (1 - r^{2s}) dr T = 4s/(1 + 2s) T."""
    out = cycle_analytics(face_of(60.0, 20.0, 3.0, 1.0), storage=TurnoverStorage(s))
    assert out.single_command == pytest.approx(4.0 * s / (1.0 + 2.0 * s) * 20.0, rel=1e-9)


@pytest.mark.parametrize("accel", [math.inf, 0.5])
def test_one_class_is_random_storage_exactly(accel):
    face = face_of(100.0, 30.0, 3.0, 1.0, accel, accel)
    one = cycle_analytics(face, storage=ClassBasedStorage((StorageClass("all", 1.0, 1.0),)))
    rnd = cycle_analytics(face, storage=RandomStorage())
    base = cycle_times(
        length=100.0, height=30.0, horizontal=face.horizontal, vertical=face.vertical
    )
    for a in (one, rnd):
        assert a.single_command == pytest.approx(base.single_command, rel=1e-13)
        assert a.dual_command == pytest.approx(base.dual_command, rel=1e-13)
    assert one.classes[0].single_command == pytest.approx(base.single_command, rel=1e-13)
    assert one.classes[0].dual_command == pytest.approx(base.dual_command, rel=1e-13)
    # random storage leaves the Bozer-White figures of cycle_times exactly as they were
    assert rnd.applied_to(base) is base


def test_turnover_with_skew_one_is_random_storage():
    face = face_of(*PALLET)
    rnd, flat = cycle_analytics(face), cycle_analytics(face, storage=TurnoverStorage(1.0))
    assert flat.single_command == pytest.approx(rnd.single_command, rel=1e-12)
    assert flat.dual_command == pytest.approx(rnd.dual_command, rel=1e-9)


def test_class_and_turnover_expectations_against_monte_carlo():
    crane = Crane(*PALLET)
    rng = np.random.default_rng(21)
    shares = [(c.space_share, c.request_share) for c in ABC]
    for policy, draw in (
        (ClassBasedStorage(ABC), lambda: crane.class_locations(rng, shares, N)),
        (TurnoverStorage(0.3), lambda: crane.turnover_locations(rng, 0.3, N)),
    ):
        single, dual = crane.cycles(draw(), draw())
        out = cycle_analytics(face_of(*PALLET), load_unload_time=5.0, storage=policy)
        for exact, mc in ((out.single_command, single + 10.0), (out.dual_command, dual + 20.0)):
            assert exact == pytest.approx(mc.mean(), abs=5.0 * mc.std() / math.sqrt(N))


def test_each_class_against_monte_carlo_in_its_zone():
    crane = Crane(*PALLET)
    rng = np.random.default_rng(22)
    out = cycle_analytics(face_of(*PALLET), storage=ClassBasedStorage(ABC))
    for c in out.classes:  # uniform in the zone's band of one-way time, by rejection
        x, z = crane.uniform(rng, 3 * N)
        r = crane.one_way(x, z)
        inside = (r > c.zone.inner_time) & (r <= c.zone.outer_time)
        x, z = x[inside], z[inside]
        half = len(x) // 2
        a, b = (x[:half], z[:half]), (x[half : 2 * half], z[half : 2 * half])
        single, dual = crane.cycles(a, b)
        assert c.single_command == pytest.approx(
            single.mean(), abs=5 * single.std() / math.sqrt(len(single))
        )
        assert c.dual_command == pytest.approx(
            dual.mean(), abs=5 * dual.std() / math.sqrt(len(dual))
        )


def test_zones_are_bands_of_one_way_time_densest_nearest():
    classes = (
        StorageClass("slow", 0.5, 0.05),
        StorageClass("fast", 0.2, 0.8),
        StorageClass("mid", 0.3, 0.15),
    )
    out = cycle_analytics(face_of(*PALLET), storage=ClassBasedStorage(classes))
    assert [c.name for c in out.classes] == ["slow", "fast", "mid"]  # request order
    fast, mid, slow = out.classes[1].zone, out.classes[2].zone, out.classes[0].zone
    assert fast.inner_time == 0.0 and fast.outer_time == mid.inner_time
    assert mid.outer_time == slow.inner_time and slow.outer_corner == (100.0, 30.0)
    # the zone's area is its share of the face: outer minus inner corner rectangle
    for zone, share in ((fast, 0.2), (mid, 0.3), (slow, 0.5)):
        (xi, zi), (xo, zo) = zone.inner_corner, zone.outer_corner
        assert (xo * zo - xi * zi) / 3000.0 == pytest.approx(share, rel=1e-12)
        xs, zs = np.array(zone.outline).T  # shoelace area of the L-shaped outline
        area = 0.5 * abs(np.dot(xs, np.roll(zs, -1)) - np.dot(zs, np.roll(xs, -1)))
        assert area / 3000.0 == pytest.approx(share, rel=1e-12)
    assert out.single_command < cycle_analytics(face_of(*PALLET)).single_command


@pytest.mark.parametrize(
    "classes, loc, words",
    [
        ((StorageClass("A", 0.5, 0.5), StorageClass("B", 0.4, 0.5)), ("classes",), "sum to 0.9"),
        (
            (StorageClass("A", 1.0, 0.9), StorageClass("B", 0.0, 0.1)),
            ("classes", 1, "space_share"),
            "needs space",
        ),
        (
            (StorageClass("A", 0.5, 0.5), StorageClass("A", 0.5, 0.5)),
            ("classes", 1, "name"),
            "repeats",
        ),
    ],
)
def test_bad_classes_name_the_field(classes, loc, words):
    with pytest.raises(InvalidInput) as err:
        ClassBasedStorage(classes)
    assert err.value.loc == loc and words in err.value.message


def test_dwell_points_against_monte_carlo():
    crane = Crane(*PALLET)
    rng = np.random.default_rng(23)
    b = crane.uniform(rng, N)  # the retrieval
    back = crane.one_way(*b)
    face, tlu = face_of(*PALLET), 5.0
    io = cycle_analytics(face, load_unload_time=tlu, dwell_point="io").dwell
    assert io.location == (0.0, 0.0)
    assert io.retrieval_response == pytest.approx(
        cycle_analytics(face, load_unload_time=tlu).single_command
    )
    mid = cycle_analytics(face, load_unload_time=tlu, dwell_point="midpoint").dwell
    mc = crane.leg(50.0, 15.0, *b) + back + 2 * tlu
    assert mid.location == (50.0, 15.0)
    assert mid.retrieval_response == pytest.approx(mc.mean(), abs=5 * mc.std() / math.sqrt(N))
    last = cycle_analytics(face, load_unload_time=tlu, dwell_point="last", storage_share=0.3).dwell
    stored = crane.uniform(rng, N)  # where the last job, a storage with probability 0.3, ended
    after_storage = rng.uniform(size=N) < 0.3
    start = crane.leg(*stored, *b) * after_storage + back * ~after_storage
    mc = start + back + 2 * tlu
    assert last.location is None
    assert last.retrieval_response == pytest.approx(mc.mean(), abs=5 * mc.std() / math.sqrt(N))
    assert mid.retrieval_response < io.retrieval_response


@pytest.mark.parametrize(
    "kwargs, loc",
    [
        ({"percentiles": [0.0]}, ("percentiles", 0)),
        ({"percentiles": [50.0, 100.0]}, ("percentiles", 1)),
        ({"dwell_point": "corner"}, ("dwell_point",)),
        ({"storage_share": 1.5}, ("storage_share",)),
        ({"arrival_rate": -1.0}, ("arrival_rate",)),
    ],
)
def test_bad_arguments_name_the_field(kwargs, loc):
    with pytest.raises(InvalidInput) as err:
        cycle_analytics(face_of(*PALLET), **kwargs)
    assert err.value.loc == loc


def test_turnover_skew_bounds():
    with pytest.raises(InvalidInput) as err:
        TurnoverStorage(0.01)
    assert err.value.loc == ("turnover_skew",) and "0.01" in err.value.message
