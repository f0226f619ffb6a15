"""``core.motion.roots.real_roots`` against polynomials built from known roots.

The oracle is the construction: ``p = s · Π (x - r_i)`` (times an irreducible quadratic for the
quartics with two real roots), so the real roots in ``[lo, hi]`` are known exactly; numpy's
companion-matrix roots are not needed. The hard cases are the ones the step-1 polynomials of
``core.motion.third_order_steps`` meet: roots at an end of the interval, a double root (the
tangency of an extremal profile), two roots 1e-5 apart, and lower degrees.
"""

from __future__ import annotations

import numpy as np
import pytest

from core.motion.roots import real_roots


def found(coefficients, lo, hi):
    out = np.empty(12)
    n = real_roots(tuple(float(c) for c in coefficients), lo, hi, out)
    return out[8 : 8 + n].copy()


def quartic(real, pair=None, scale=1.0):
    """Coefficients (leading first, padded to 5) of ``scale · Π (x - r) · (x² + b x + c)``."""
    p = np.poly(real) if len(real) else np.ones(1)
    if pair is not None:
        p = np.polymul(p, pair)
    return np.concatenate([np.zeros(5 - len(p)), scale * p])


def assert_roots(coefficients, lo, hi, expected, tol=1e-9):
    got = found(coefficients, lo, hi)
    expected = np.sort([r for r in expected if lo <= r <= hi])
    assert len(got) == len(expected), (got, expected)
    assert np.all(np.diff(got) >= 0.0)
    assert got == pytest.approx(expected, abs=tol * max(1.0, abs(lo), abs(hi)))


@pytest.mark.parametrize("seed", range(40))
def test_random_quartics_cubics_and_quadratics(seed):
    rng = np.random.default_rng(seed)
    degree = (4, 4, 3, 2)[seed % 4]
    real = rng.uniform(-3.0, 3.0, degree if seed % 8 < 4 else degree - 2)
    pair = None
    if len(real) < degree:  # two complex roots: x² + b x + c with b² < 4c
        b = rng.uniform(-2.0, 2.0)
        pair = np.array([1.0, b, b * b / 4.0 + rng.uniform(0.1, 2.0)])
    coefficients = quartic(real, pair, scale=rng.choice([-1.0, 1.0]) * 10 ** rng.uniform(-3, 3))
    lo, hi = np.sort(rng.uniform(-3.5, 3.5, 2))
    assert_roots(coefficients, lo, hi, real)


def test_no_root_in_the_interval():
    assert_roots(quartic([-2.0, -1.0, 4.0, 5.0]), 0.0, 3.0, [])
    assert_roots(quartic([], np.polymul([1.0, 0.0, 1.0], [1.0, 1.0, 2.0])), -10.0, 10.0, [])


def test_a_root_at_either_end_is_kept():
    assert_roots(quartic([0.0, 1.5, 2.5, -4.0]), 0.0, 2.0, [0.0, 1.5])
    assert_roots(quartic([0.0, 1.5, 2.0, -4.0]), 0.5, 2.0, [1.5, 2.0])


def test_a_double_root_is_a_tangency_and_kept_once():
    assert_roots(quartic([1.0, 1.0, -2.0, 3.0]), 0.0, 2.0, [1.0], tol=1e-7)
    assert_roots(quartic([1.0, 1.0], [1.0, 0.0, 1.0]), -5.0, 5.0, [1.0], tol=1e-7)


def test_two_roots_a_hair_apart_are_both_found_or_one_tangency():
    assert_roots(quartic([1.0, 1.0 + 1e-5, -2.0, 3.0]), 0.0, 2.0, [1.0, 1.0 + 1e-5])
    # closer, |p| between them is at rounding level (ROOT_RTOL): one double root
    assert_roots(quartic([1.0, 1.0 + 1e-8, -2.0, 3.0]), 0.0, 2.0, [1.0], tol=1e-7)


def test_the_step_1_polynomials_of_random_states():
    """The ``none`` quartic of third_order_steps (``3u⁴ + c2 u² + c3 u + c4``) on random
    coefficients: every root found is a root (|p| at rounding level), and every sign change
    of a fine scan of ``[0, 2A]`` has a root found next to it."""
    rng = np.random.default_rng(7)
    for _ in range(300):
        A = rng.uniform(0.5, 3.0)
        c = np.array([3.0, 0.0, *rng.uniform(-50.0, 50.0, 3)])
        got = found(c, 0.0, 2.0 * A)
        magnitude = np.polyval(np.abs(c), np.abs(got))
        assert np.all(np.abs(np.polyval(c, got)) <= 1e-12 * magnitude)
        x = np.linspace(0.0, 2.0 * A, 20001)
        for x0 in x[1:][np.diff(np.sign(np.polyval(c, x))) != 0]:
            assert np.min(np.abs(got - x0), initial=np.inf) <= 2.0 * A / 20000
