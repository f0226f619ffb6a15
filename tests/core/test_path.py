"""Translation paths: every /plan profile as exact polynomials, and the bounds the sweep uses.

The oracles: the planners' own sampled positions (``at_times``), and dense evaluation of the
path for the maxima and crossings (10^5 instants), never the quantity under test.
"""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidInput
from core.geometry.path import TranslationPath, first_crossing, max_projection
from core.motion import plan_trapezoid
from core.motion.path import plan_path
from tests.core.sweep_oracle import PROFILES, make_plan


@pytest.mark.parametrize("kind", PROFILES)
@pytest.mark.parametrize("seed", range(4))
def test_path_positions_equal_the_plans_samples(kind, seed):
    plan = make_plan(kind, seed)
    times = np.linspace(0.0, plan.duration, 2001)
    sampled = make_plan(kind, seed, times).position  # the planner's own evaluation
    axes = [0, 2, 1] if seed % 2 else [2, None, 0]
    offset = np.array([1.5, -2.0, 0.25])
    path = plan_path(plan, axes, offset)
    want = np.tile(offset, (times.size, 1))
    for c, axis in enumerate(axes):
        if axis is not None:
            want[:, c] += sampled[axis]
    assert path.duration == plan.duration
    np.testing.assert_allclose(path.position(times), want, rtol=0, atol=1e-12)
    # the last piece carries the exact end state, as the samples do
    np.testing.assert_array_equal(path.position([plan.duration])[0], want[-1])


def random_path(rng: np.random.Generator, pieces: int) -> TranslationPath:
    breaks = np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 1.0, pieces))])
    coef = rng.normal(size=(pieces, 3, 4)) * np.array([1.0, 1.0, 0.8, 0.5])
    # continuous position, as a profile is (the kernels do not rely on it)
    for k in range(1, pieces):
        tau = breaks[k] - breaks[k - 1]
        prev = coef[k - 1]
        coef[k, :, 0] = prev[:, 0] + tau * (prev[:, 1] + tau * (prev[:, 2] + tau * prev[:, 3]))
    return TranslationPath(breaks, coef)


@pytest.mark.parametrize("seed", range(20))
def test_max_projection_is_the_dense_maximum(seed):
    rng = np.random.default_rng(seed)
    path = random_path(rng, int(rng.integers(1, 8)))
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    t0, t1 = np.sort(rng.uniform(0.0, path.duration, 2))
    dense = path.position(np.linspace(t0, t1, 100_001)) @ n
    base = float(rng.normal())
    got = max_projection(path.breaks, path.coefficients, n, base, t0, t1)
    # an upper bound of every sampled value, and no higher than the motion between samples
    speed = np.abs(np.diff(dense)).max()
    assert dense.max() - base <= got + 1e-12
    assert got <= dense.max() - base + speed + 1e-12
    lo, hi = path.box(t0, t1)
    box = path.position(np.linspace(t0, t1, 100_001))
    assert np.all(box.min(axis=0) >= lo - 1e-12) and np.all(box.max(axis=0) <= hi + 1e-12)


@pytest.mark.parametrize("seed", range(20))
def test_first_crossing_is_safe_before_and_reached_after(seed):
    rng = np.random.default_rng(seed)
    path = random_path(rng, int(rng.integers(1, 8)))
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    t = float(rng.uniform(0.0, 0.5 * path.duration))
    level = float(rng.uniform(0.01, 2.0))
    s, crossed = first_crossing(path.breaks, path.coefficients, t, *n, level)
    start = path.position([t])[0] @ n
    before = path.position(np.linspace(t, s, 100_001)) @ n - start
    assert before.max() < level + 1e-12  # up to rounding (the sweep subtracts a bound of it)
    if crossed:
        after = path.position([min(s + 1e-9, path.duration)])[0] @ n - start
        assert after >= level - 1e-7  # reached within a nanosecond (|v| < 100 m/s here)
    else:
        assert s == path.duration


def test_a_body_at_rest_never_crosses():
    path = TranslationPath(np.array([0.0, 5.0]), np.zeros((1, 3, 4)))
    s, crossed = first_crossing(path.breaks, path.coefficients, 1.0, 1.0, 0.0, 0.0, 1e-12)
    assert (s, crossed) == (5.0, False)


@pytest.mark.parametrize(
    ("axes", "loc", "words"),
    [
        ([0, 3, 1], ("axes_to_xyz", 1), "axes_to_xyz[1] = 3 names an axis the plan does not have"),
        ([0, 1, 2, 0], ("axes_to_xyz",), "4 entries; give 1 to 3"),
        ([], ("axes_to_xyz",), "0 entries"),
        ([True, 1, 2], ("axes_to_xyz", 0), "names an axis"),
        ([-1], ("axes_to_xyz", 0), "-1"),
    ],
)
def test_axes_to_xyz_must_name_axes_the_plan_has(axes, loc, words):
    plan = make_plan("phase", 0)
    with pytest.raises(InvalidInput) as err:
        plan_path(plan, axes)
    assert err.value.loc == loc and words in err.value.message
    assert "3 axes" in err.value.message or "entries" in err.value.message


def test_fewer_entries_fix_the_other_coordinates():
    plan = plan_trapezoid(current_position=[0.0], target_position=[2.0], duration=1.0, n=2.0)
    path = plan_path(plan, [0], [0.0, 7.0, -1.0])
    np.testing.assert_allclose(path.position([0.0, 0.5, 1.0]), [[0, 7, -1], [1, 7, -1], [2, 7, -1]])


def test_bad_offset_names_the_coordinate():
    plan = make_plan("phase", 0)
    with pytest.raises(InvalidInput) as err:
        plan_path(plan, [0, 1, 2], [0.0, float("nan"), 0.0])
    assert err.value.loc == ("offset", 1)
