"""Cycle times against the closed forms of Bozer & White (1984) and an independent Monte Carlo."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.asrs import AxisTravel, DualJob, SingleJob, cycle_times, job_times
from core.asrs.cycle_time import expected_one_way, expected_travel_between
from core.errors import InvalidInput


def cv_rack(length=100.0, height=30.0, vx=3.0, vz=1.0, **kw):
    return cycle_times(
        length=length, height=height, horizontal=AxisTravel(vx), vertical=AxisTravel(vz), **kw
    )


def test_golden_values_bozer_white():
    """L = 100 m, H = 30 m, v = 3 / 1 m/s: Q = 0.9, SC = 42.333 s, DC = 57.134 s."""
    r = cv_rack()
    assert r.t_horizontal == pytest.approx(100 / 3)
    assert r.t_vertical == pytest.approx(30.0)
    assert r.T == pytest.approx(100 / 3)
    assert r.Q == pytest.approx(0.9)
    assert r.single_command == pytest.approx(42.333, abs=5e-4)
    assert r.dual_command == pytest.approx(57.134, abs=5e-4)
    assert r.model == "constant-velocity"
    assert r.throughput_single == pytest.approx(3600 / 42.3333333, rel=1e-6)
    assert r.throughput_dual == pytest.approx(3600 / r.dual_command)


def test_square_in_time_rack():
    """Q = 1: SC = 4T/3, DC = 1.8 T (Bozer & White)."""
    r = cv_rack(length=60.0, height=20.0, vx=3.0, vz=1.0)
    assert r.Q == pytest.approx(1.0)
    assert r.single_command == pytest.approx(4 * r.T / 3)
    assert r.dual_command == pytest.approx(1.8 * r.T)
    assert r.expected_one_way == pytest.approx(2 * r.T / 3)
    assert r.travel_between == pytest.approx(r.T * (1 / 3 + 1 / 6 - 1 / 30))


def test_handling_time_terms():
    base = cv_rack()
    with_tlu = cv_rack(load_unload_time=12.5)
    assert with_tlu.single_command - base.single_command == pytest.approx(2 * 12.5)
    assert with_tlu.dual_command - base.dual_command == pytest.approx(4 * 12.5)
    assert with_tlu.fem_single - base.fem_single == pytest.approx(2 * 12.5)
    assert with_tlu.fem_dual - base.fem_dual == pytest.approx(4 * 12.5)
    assert with_tlu.expected_one_way == base.expected_one_way


def test_vertical_dominant_rack_is_symmetric_in_q():
    """T and Q only depend on which axis is longer, eq 12; swapping the axes changes nothing."""
    a = cv_rack(length=100.0, height=30.0, vx=3.0, vz=1.0)
    b = cv_rack(length=30.0, height=100.0, vx=1.0, vz=3.0)
    assert (a.T, a.Q) == pytest.approx((b.T, b.Q))
    assert a.single_command == pytest.approx(b.single_command)
    assert a.dual_command == pytest.approx(b.dual_command)


@pytest.mark.parametrize("q", [0.2, 0.5, 0.9, 1.0])
def test_integrator_reproduces_closed_forms_at_constant_velocity(q):
    """The quadrature used by the acceleration model, fed constant velocity, gives eq 13 & TB."""
    x, z = AxisTravel(2.0), AxisTravel(1.0)
    length, height = 40.0, 20.0 * q  # T = 20 s, Q = q
    T = 20.0
    assert expected_one_way(length, height, x, z) == pytest.approx(T * (0.5 + q * q / 6), 1e-12)
    tb = T * (1 / 3 + q * q / 6 - q**3 / 30)
    assert expected_travel_between(length, height, x, z) == pytest.approx(tb, rel=1e-12)


def test_fem_points_reproduce_bozer_white_at_q_1():
    r = cv_rack(length=50.0, height=25.0, vx=2.0, vz=1.0)
    assert r.Q == pytest.approx(1.0)
    assert np.allclose(r.fem_points, [(10.0, 50 / 3), (100 / 3, 5.0)])
    assert r.fem_single == pytest.approx(r.single_command)
    assert r.fem_dual == pytest.approx(r.dual_command)


def test_fem_drifts_below_bozer_white_at_q_half():
    """At Q = 0.5 the FEM single cycle is 7.7 % below Bozer-White (1.0 T vs 13/12 T)."""
    r = cv_rack(length=40.0, height=10.0, vx=2.0, vz=1.0)
    assert r.Q == pytest.approx(0.5)
    assert r.fem_single / r.single_command - 1 == pytest.approx(-1 / 13, abs=1e-12)


def travel_time_mc(d, v, a):
    """Independent time-optimal rest-to-rest time: triangle below v²/a, trapezoid above."""
    d = np.abs(d)
    return np.where(d < v * v / a, 2 * np.sqrt(d / a), d / v + v / a)


def monte_carlo(length, height, vx, vz, ax, az, n=1_000_000, seed=7):
    rng = np.random.default_rng(seed)
    x1, x2 = rng.uniform(0, length, n), rng.uniform(0, length, n)
    z1, z2 = rng.uniform(0, height, n), rng.uniform(0, height, n)
    one_way = np.maximum(travel_time_mc(x1, vx, ax), travel_time_mc(z1, vz, az))
    back = np.maximum(travel_time_mc(x2, vx, ax), travel_time_mc(z2, vz, az))
    between = np.maximum(travel_time_mc(x1 - x2, vx, ax), travel_time_mc(z1 - z2, vz, az))
    return one_way.mean(), between.mean(), (one_way + between + back).mean()


@pytest.mark.parametrize(
    "length, height, vx, vz, ax, az",
    [
        (100.0, 30.0, 3.0, 1.0, 0.5, 0.5),  # pallet crane of NOTES.md: +21 % on SC
        (40.0, 12.0, 5.0, 3.0, 3.0, 2.5),  # miniload
        (20.0, 30.0, 4.0, 1.5, 0.3, 0.4),  # lift-dominant, long triangles
        (5.0, 2.0, 4.0, 1.5, 0.3, 0.4),  # short rack: every move is a triangle
    ],
)
def test_acceleration_aware_equals_monte_carlo(length, height, vx, vz, ax, az):
    r = cycle_times(
        length=length,
        height=height,
        horizontal=AxisTravel(vx, ax),
        vertical=AxisTravel(vz, az),
    )
    e_mc, tb_mc, dc_mc = monte_carlo(length, height, vx, vz, ax, az)
    assert r.model == "acceleration-aware"
    assert r.expected_one_way == pytest.approx(e_mc, rel=2e-3)
    assert r.single_command == pytest.approx(2 * e_mc, rel=2e-3)
    assert r.travel_between == pytest.approx(tb_mc, rel=2e-3)
    assert r.dual_command == pytest.approx(dc_mc, rel=2e-3)


def test_acceleration_adds_about_21_percent_on_the_pallet_crane():
    cv = cv_rack()
    acc = cycle_times(
        length=100.0, height=30.0, horizontal=AxisTravel(3.0, 0.5), vertical=AxisTravel(1.0, 0.5)
    )
    assert acc.single_command == pytest.approx(51.1, abs=0.1)
    assert acc.single_command / cv.single_command - 1 == pytest.approx(0.21, abs=0.01)
    # eqs 8 and 12 stay the constant-velocity quantities
    assert (acc.t_horizontal, acc.t_vertical, acc.T, acc.Q) == (
        cv.t_horizontal,
        cv.t_vertical,
        cv.T,
        cv.Q,
    )


def test_acceleration_model_tends_to_constant_velocity():
    cv = cv_rack()
    previous = math.inf
    for a in (1.0, 10.0, 100.0, 1e4):
        r = cycle_times(
            length=100.0, height=30.0, horizontal=AxisTravel(3.0, a), vertical=AxisTravel(1.0, a)
        )
        gap = r.single_command - cv.single_command
        assert 0 < gap < previous
        previous = gap
    assert r.single_command == pytest.approx(cv.single_command, rel=1e-3)
    assert r.dual_command == pytest.approx(cv.dual_command, rel=1e-3)


def test_jobs_are_hand_computed_chebyshev_legs():
    x, z = AxisTravel(3.0, 0.5), AxisTravel(1.0, 0.5)
    jobs = [SingleJob((40.0, 12.0)), DualJob((20.0, 20.0), (66.0, 6.0)), SingleJob((0.0, 0.0))]
    out = job_times(jobs, length=100.0, height=30.0, horizontal=x, vertical=z, load_unload_time=10)
    # travel 40 m at 3 m/s, 0.5 m/s²: 40/3 + 6 = 19.333 s; lift 12 m at 1 m/s: 12 + 2 = 14 s
    assert out[0].travel_time == pytest.approx(2 * 19.3333333333)
    assert out[0].cycle_time == pytest.approx(2 * 19.3333333333 + 20)
    # I/O->(20,20): max(20/3+6, 20+2) = 22; ->(66,6): max(46/3+6, 14+2) = 21.333;
    # ->I/O: max(66/3+6, 6+2) = 28
    assert out[1].travel_time == pytest.approx(22 + 21.3333333333 + 28)
    assert out[1].cycle_time == pytest.approx(22 + 21.3333333333 + 28 + 40)
    assert out[2].travel_time == 0.0
    assert out[2].kind == "single"


def test_short_move_is_a_triangle():
    x = AxisTravel(3.0, 0.5)  # v²/a = 18 m
    assert float(x.time(8.0)) == pytest.approx(2 * math.sqrt(8.0 / 0.5))
    assert float(x.time(18.0)) == pytest.approx(18 / 3 + 6)
    assert float(x.time(-8.0)) == float(x.time(8.0))


@pytest.mark.parametrize(
    "job, loc",
    [
        (SingleJob((100.5, 3.0)), ("jobs", 0, "location", 0)),
        (SingleJob((3.0, -0.1)), ("jobs", 0, "location", 1)),
        (DualJob((3.0, 3.0), (3.0, 31.0)), ("jobs", 0, "retrieve", 1)),
    ],
)
def test_location_outside_rack_names_the_job_and_coordinate(job, loc):
    with pytest.raises(InvalidInput) as err:
        cv_rack(jobs=[job])
    assert err.value.loc == loc
    assert "outside the rack face" in err.value.message
