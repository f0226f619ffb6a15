"""The single-axis n-period profile (seed §4, eqs 15-35) against the paper's closed forms.

The oracles here are written independently of ``core.motion.trapezoid``: the paper's piecewise
equations with explicit branches, the triangular profile, the Robotics-Toolbox-style 1/3-blend
trapezoid, numerical quadrature, and brute-force searches over n.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from core.motion import trapezoid as tz

N_VALUES = [2.0, 2.5, 3.0, 4.0, 10.0, 50.0]


def paper_state(t: float, q0: float, qf: float, tf: float, n: float) -> tuple[float, float, float]:
    """Eqs 17/19/22 (velocity), 24/28/32 (position), 33-35 (acceleration), with branches.

    The paper starts at q = 0 with distance q_f; here D = qf - q0 and the result is shifted by q0.
    """
    D = qf - q0
    t1, t2 = tf / n, (n - 1) * tf / n
    if t < t1:
        q = n**2 / (n - 1) * D / tf**2 * t**2 / 2  # eq 24
        v = n**2 / (n - 1) * D / tf**2 * t  # eq 17
        a = n**2 / (n - 1) * D / tf**2  # eq 33
    elif t < t2:
        q = n / (n - 1) * D / tf * t - 0.5 * D / (n - 1)  # eq 28
        v = n / (n - 1) * D / tf  # eq 19
        a = 0.0  # eq 34
    elif t <= tf:
        q = D / (n - 1) * (n**2 / tf * (t - t**2 / (2 * tf)) + n - 1 - n**2 / 2)  # eq 32
        v = n**2 / (n - 1) * D / tf * (1 - t / tf)  # eq 22
        a = -(n**2) / (n - 1) * D / tf**2  # eq 35
    else:
        q, v, a = D, 0.0, 0.0
    return q0 + q, v, a


def one_axis(q0: float, qf: float, tf: float, n: float, times) -> tuple[np.ndarray, ...]:
    p, v, a = tz.evaluate([q0], [qf], [tf], [n], np.asarray(times, dtype=float))
    return p[0], v[0], a[0]


@pytest.mark.parametrize("n", N_VALUES)
@pytest.mark.parametrize(
    ("q0", "qf", "tf"), [(0.0, 1.0, 1.0), (2.5, -7.0, 4.2), (-3.0, 40.0, 17.0)]
)
def test_closed_forms_at_phase_boundaries(n: float, q0: float, qf: float, tf: float) -> None:
    D = qf - q0
    np.testing.assert_allclose(tz.phase_times(tf, n), [tf / n, (n - 1) * tf / n], rtol=1e-14)
    # the boundaries as the module computes them (an ulp away from (n-1)·tf/n matters only to
    # the acceleration, which jumps there)
    t1, t2 = tz.phase_times(tf, n).tolist()
    p, v, a = one_axis(q0, qf, tf, n, [0.0, t1, t2, tf])
    vmax = n / (n - 1) * D / tf  # eq 16
    amax = n**2 / (n - 1) * D / tf**2  # eq 33
    scale = abs(D) + abs(q0)
    np.testing.assert_allclose(
        p,
        [q0, q0 + 0.5 * D / (n - 1), q0 + D / (n - 1) * (n - 1.5), qf],  # eqs 27 and 31
        rtol=0,
        atol=1e-12 * scale,
    )
    assert p[-1] == qf  # exactly the target
    np.testing.assert_allclose(v, [0.0, vmax, vmax, 0.0], rtol=0, atol=1e-12 * abs(vmax))
    assert v[0] == 0.0 and v[-1] == 0.0
    # at t = 0 eq 33 holds; at tf eq 35; at t1 and t2 the phase that starts there
    assert a[0] == pytest.approx(amax, rel=1e-12)
    assert a[-1] == pytest.approx(-amax, rel=1e-12)
    assert a[1] == pytest.approx(0.0 if n > 2 else -amax, abs=1e-12 * abs(amax))
    assert a[2] == pytest.approx(-amax, rel=1e-12)
    np.testing.assert_allclose(tz.peak_velocity(D, tf, n), vmax, rtol=1e-14)
    np.testing.assert_allclose(tz.peak_acceleration(D, tf, n), amax, rtol=1e-14)


@pytest.mark.parametrize("n", [*N_VALUES, 7.3])
def test_matches_the_papers_piecewise_equations_everywhere(n: float) -> None:
    q0, qf, tf = 1.5, -4.0, 3.0
    times = np.linspace(0.0, 1.2 * tf, 997)  # includes times past the arrival
    p, v, a = one_axis(q0, qf, tf, n, times)
    expected = np.array([paper_state(t, q0, qf, tf, n) for t in times])
    np.testing.assert_allclose(p, expected[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(v, expected[:, 1], rtol=0, atol=1e-12)
    t1, t2 = tf / n, (n - 1) * tf / n
    off_boundary = (np.abs(times - t1) > 1e-9) & (np.abs(times - t2) > 1e-9)
    np.testing.assert_allclose(a[off_boundary], expected[off_boundary, 2], rtol=0, atol=1e-12)


@pytest.mark.parametrize("n", N_VALUES)
def test_position_and_velocity_are_continuous_at_the_phase_boundaries(n: float) -> None:
    q0, qf, tf = 0.3, 12.0, 5.0
    eps = 1e-7
    vmax = n / (n - 1) * (qf - q0) / tf
    amax = n**2 / (n - 1) * (qf - q0) / tf**2
    for boundary in (tf / n, (n - 1) * tf / n, tf):
        p, v, _ = one_axis(q0, qf, tf, n, [boundary - eps, boundary, boundary + eps])
        # a jump would be O(1); continuity leaves O(eps·v) and O(eps·a)
        assert abs(p[2] - p[0]) <= 2.1 * eps * abs(vmax)
        assert abs(v[2] - v[0]) <= 2.1 * eps * abs(amax)
        assert abs(v[1] - v[0]) <= 1.1 * eps * abs(amax)


@pytest.mark.parametrize("n", N_VALUES)
@pytest.mark.parametrize("D", [3.7, -3.7])
def test_velocity_integrates_to_the_displacement(n: float, D: float) -> None:
    q0, tf = -1.0, 2.2
    t1, t2 = tf / n, (n - 1) * tf / n

    def velocity(t: float) -> float:
        return float(one_axis(q0, q0 + D, tf, n, [t])[1][0])

    def acceleration(t: float) -> float:
        return float(one_axis(q0, q0 + D, tf, n, [t])[2][0])

    integral, _ = quad(velocity, 0.0, tf, points=[t1, t2], epsabs=1e-13, epsrel=1e-13)
    assert integral == pytest.approx(D, rel=1e-10)
    dv, _ = quad(acceleration, 0.0, tf, points=[t1, t2], epsabs=1e-13, epsrel=1e-13)
    assert dv == pytest.approx(0.0, abs=1e-10 * abs(D))
    # and the trapezoid rule on a dense grid with the breakpoints (exact for piecewise linear v)
    grid = np.union1d(np.linspace(0.0, tf, 20001), [t1, t2])
    _, v, _ = one_axis(q0, q0 + D, tf, n, grid)
    assert np.trapezoid(v, grid) == pytest.approx(D, rel=1e-12)


def test_n_2_is_the_triangular_profile() -> None:
    q0, qf, tf = 1.0, 9.0, 4.0
    D = qf - q0
    times = np.linspace(0.0, tf, 401)
    p, v, a = one_axis(q0, qf, tf, 2.0, times)
    half = times <= tf / 2
    triangle_p = np.where(
        half, q0 + 2 * D * times**2 / tf**2, qf - 2 * D * (tf - times) ** 2 / tf**2
    )
    triangle_v = np.where(half, 4 * D * times / tf**2, 4 * D * (tf - times) / tf**2)
    np.testing.assert_allclose(p, triangle_p, rtol=0, atol=1e-12)
    np.testing.assert_allclose(v, triangle_v, rtol=0, atol=1e-12)
    assert v.max() == pytest.approx(2 * D / tf)  # peak at the middle, no cruise
    assert np.all(np.abs(np.abs(a) - 4 * D / tf**2) < 1e-12)  # never 0 before the arrival


def test_n_3_is_the_one_third_blend_trapezoid() -> None:
    """The common LSPB with V = 1.5·D/tf (Robotics Toolbox's ``trapezoidal`` default)."""
    q0, qf, tf = -2.0, 4.0, 3.0
    V = 1.5 * (qf - q0) / tf
    tb = (q0 - qf + V * tf) / V  # blend time; = tf/3 for this V
    accel = V / tb
    assert tb == pytest.approx(tf / 3)

    def lspb(t: float) -> float:
        if t <= tb:
            return q0 + accel / 2 * t**2
        if t <= tf - tb:
            return (qf + q0 - V * tf) / 2 + V * t
        return qf - accel / 2 * tf**2 + accel * tf * t - accel / 2 * t**2

    times = np.linspace(0.0, tf, 301)
    p, v, _ = one_axis(q0, qf, tf, 3.0, times)
    np.testing.assert_allclose(p, [lspb(t) for t in times], rtol=0, atol=1e-12)
    assert v.max() == pytest.approx(1.5 * (qf - q0) / tf, rel=1e-14)


def test_holds_target_after_arrival_and_zero_move_stays_put() -> None:
    p, v, a = tz.evaluate(
        [0.1, 5.0, -2.0], [0.7, 5.0, -9.0], [1.0, 0.0, 2.0], [3.0, 2.0, 2.0], [0.0, 1.0, 1.5, 3.0]
    )
    assert p[0, 1:].tolist() == [0.7, 0.7, 0.7]
    assert p[1].tolist() == [5.0] * 4  # zero displacement, zero duration: no NaN
    assert v[1].tolist() == [0.0] * 4 and a[1].tolist() == [0.0] * 4
    assert p[2, -1] == -9.0 and v[2, -1] == 0.0 and a[2, -1] == 0.0
    assert np.all(np.isfinite(p)) and np.all(np.isfinite(v)) and np.all(np.isfinite(a))
    # no negative zeros on the wire for a negative move at rest or cruising
    assert not np.any(np.signbit(v[2, -1:])) and not np.any(np.signbit(a[:, -1]))


@pytest.mark.parametrize(
    ("D", "vmax", "amax"),
    [(10.0, 2.0, 1.0), (0.2, 2.0, 1.0), (4.0, 2.0, 1.0), (-35.0, 3.0, 0.5), (1e-4, 1.0, 10.0)],
)
def test_time_optimal_single_axis(D: float, vmax: float, amax: float) -> None:
    A = tz.velocity_terms(D, vmax)
    B2 = tz.acceleration_terms(D, amax)
    n, tf = (float(x) for x in tz.time_optimal(A, B2))
    d = abs(D)
    assert n == pytest.approx(max(2.0, 1 + d * amax / vmax**2), rel=1e-14)
    expected = d / vmax + vmax / amax if d >= vmax**2 / amax else 2 * math.sqrt(d / amax)
    assert tf == pytest.approx(expected, rel=1e-14)
    # it meets both limits, one of them exactly...
    vpk = abs(float(tz.peak_velocity(D, tf, n)))
    apk = abs(float(tz.peak_acceleration(D, tf, n)))
    assert vpk <= vmax * (1 + 1e-12) and apk == pytest.approx(amax, rel=1e-12)
    # ...and no n on a fine grid does better (brute force over the minimum time per n)
    grid = np.linspace(2.0, 2 * n + 10, 200001)
    assert tz.minimum_duration_for_n(A, B2, grid).min() >= tf * (1 - 1e-12)


def test_time_optimal_zero_move() -> None:
    n, tf = tz.time_optimal(0.0, 0.0)
    assert float(n) == 2.0 and float(tf) == 0.0
    # unbounded acceleration (|D|/amax = 0): the constant-velocity limit, not a zero duration
    n, tf = tz.time_optimal(2.5, 0.0)
    assert math.isinf(float(n)) and float(tf) == 2.5


@pytest.mark.parametrize(
    ("D", "vmax", "amax", "T"),
    [(10.0, 2.0, 1.0, 7.5), (10.0, 2.0, 1.0, 30.0), (0.5, 2.0, 1.0, 3.0), (3.0, 1.0, 0.5, 7.0)],
)
def test_smallest_n_for_duration_is_the_smallest_feasible(
    D: float, vmax: float, amax: float, T: float
) -> None:
    n = float(tz.smallest_n_for_duration(tz.velocity_terms(D, vmax), T))
    vpk = abs(float(tz.peak_velocity(D, T, n)))
    apk = abs(float(tz.peak_acceleration(D, T, n)))
    assert vpk <= vmax * (1 + 1e-12) and apk <= amax * (1 + 1e-12)
    grid = np.linspace(2.0, n, 5001)[:-1]  # every smaller n breaks a limit
    if grid.size:
        ok = (np.abs(tz.peak_velocity(D, T, grid)) <= vmax) & (
            np.abs(tz.peak_acceleration(D, T, grid)) <= amax
        )
        assert not ok.any() or n == 2.0


def test_doc_examples_hold() -> None:
    assert float(tz.peak_velocity(6.0, 4.0, 3.0)) == 2.25
    assert float(tz.peak_acceleration(0.0, 0.0, 2.0)) == 0.0  # no 0/0
