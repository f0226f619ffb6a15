"""The sweep at the edges of the accepted ranges: scales from 1 mm to 10 km, far coordinates,
large margins, the finest tolerance. It always answers (certified unless the budget ran out),
and what it certifies holds at sampled instants (coal, relative to the scene's scale)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from core.geometry import Body, Box, Capsule, Sphere
from core.geometry.sweep import MIN_SWEEP_TOLERANCE, sweep
from core.motion import plan_trapezoid
from core.motion.path import plan_path
from tests.core.sweep_oracle import CoalScene
from tests.core.test_gjk_coal import random_quat


def shape(rng: np.random.Generator, scale: float):
    kind = int(rng.integers(3))
    if kind == 0:
        return Box(rng.uniform(0.05, 1.0, 3) * scale)
    if kind == 1:
        return Sphere(rng.uniform(0.05, 1.0) * scale)
    return Capsule(rng.uniform(0.05, 0.5) * scale, rng.uniform(0.0, 1.0) * scale)


@given(
    seed=st.integers(0, 2**32 - 1),
    exponent=st.integers(-3, 4),
    far=st.sampled_from([0.0, 1e3, 1e5]),
    tolerance=st.sampled_from([MIN_SWEEP_TOLERANCE, 1e-6, 1e-3]),
    count=st.integers(1, 30),
)
def test_any_scale_gets_an_answer_that_holds(seed, exponent, far, tolerance, count):
    rng = np.random.default_rng(seed)
    scale = 10.0**exponent
    start = far + rng.uniform(-5, 5, 3) * scale
    goal = start + rng.uniform(-10, 10, 3) * scale
    move = {
        "current_position": start.tolist(),
        "target_position": goal.tolist(),
        "max_velocity": rng.uniform(0.5, 3) * min(scale, 1e3 / 20),
        "max_acceleration": rng.uniform(0.5, 3) * min(scale, 1e4 / 20),
        "synchronization": "time",
    }
    plan = plan_trapezoid(**move)
    path = plan_path(plan, [0, 1, 2])
    body = Body(shape(rng, scale), [0.0, 0.0, 0.0], random_quat(rng))
    lo, hi = path.box(0.0, path.duration)
    obstacles = [
        Body(shape(rng, scale), rng.uniform(lo - scale, hi + scale), random_quat(rng))
        for _ in range(count)
    ]
    margin = float(rng.choice([0.0, 0.1 * scale, 2.0 * scale]))
    r = sweep(body, obstacles, path, margin=margin, tolerance=tolerance)
    assert r.certified
    assert r.tolerance >= tolerance
    assert 0.0 <= r.min_clearance_lower_bound <= r.min_clearance < math.inf
    assert r.min_clearance - r.min_clearance_lower_bound <= r.tolerance
    assert 0.0 <= r.min_clearance_time <= plan.duration
    if r.first_contact_time is not None:
        assert 0.0 <= r.first_contact_time == r.certified_until <= plan.duration
    else:
        assert r.certified_until == plan.duration
    if far or exponent > 3:
        return  # coal's own accuracy at these coordinates is the limit, not ours
    times = np.linspace(0.0, plan.duration, 300)
    disp = plan_trapezoid(**move, at_times=times.tolist()).position.T
    clearance = CoalScene(body, obstacles).clearance(disp)
    slack = 1e-8 * scale
    before = times < (r.first_contact_time if r.first_contact_time is not None else math.inf)
    assert np.all(clearance[before] >= margin - slack)
    assert clearance.min() >= r.min_clearance_lower_bound - slack
    assert r.min_clearance <= clearance.min() + r.tolerance + slack
