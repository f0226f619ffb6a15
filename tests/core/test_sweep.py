"""The certified sweep against coal at 10^4 sampled instants, on seeded random scenes and plans.

For each case (a random body, 10 to 1,000 random boxes, spheres, capsules and hulls, a random
plan of one of every /plan profile, a random placement of its axes, a margin) the positions come
from the planner's own evaluation and the distances from coal (``tests.core.sweep_oracle``):

(a) no sampled instant before ``first_contact_time`` is within ``margin`` of an obstacle, and no
    sampled instant at all is below ``min_clearance_lower_bound``;
(b) at ``first_contact_time`` the reported obstacle is within ``[margin, margin + tolerance]``;
(c) ``min_clearance`` is at most the sampled minimum plus the tolerance, at least the sampled
    minimum minus the largest motion between two samples, and is coal's distance at
    ``min_clearance_time``.

Then the thin plate that sampling misses, the sliding case that a speed bound would crawl
through, the budget, and bad input.
"""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidInput
from core.geometry import Body, Box, Capsule, ConvexHull, Sphere, warmup
from core.geometry.shapes import bounding_radius
from core.geometry.sweep import DEFAULT_SWEEP_TOLERANCE, clearance_at, sweep, warm_sweep
from core.motion import plan_trapezoid
from core.motion.path import plan_path
from tests.core.sweep_oracle import PROFILES, CoalScene, make_plan
from tests.core.test_gjk_coal import random_quat

KINDS = ("box", "sphere", "capsule", "hull")
SAMPLES = 10_000
#: [m] slack of coal's answers (tolerance 1e-10, curved bodies converge to about that)
ORACLE = 1e-8
SIZES = (10, 30, 100, 300, 1000)
CASES = [(seed, PROFILES[seed % len(PROFILES)], SIZES[seed % len(SIZES)]) for seed in range(14)]


@pytest.fixture(scope="module", autouse=True)
def _warm() -> None:
    warmup()
    warm_sweep()


def random_shape(rng: np.random.Generator, kind: str, scale: float):
    u = rng.uniform
    if kind == "box":
        return Box(u(0.05, 0.5, 3) * scale)
    if kind == "sphere":
        return Sphere(u(0.05, 0.5) * scale)
    if kind == "capsule":
        return Capsule(u(0.05, 0.3) * scale, u(0.0, 0.6) * scale)
    points = rng.uniform(-1, 1, (int(rng.integers(6, 16)), 3)) * u(0.1, 0.5, 3) * scale
    return ConvexHull(points)


def random_case(seed: int, profile: str, count: int):
    """``(plan, axes, offset, body, obstacles, margin)``: obstacles fill the box around the
    path, about as densely for every ``count`` (smaller when more), so that some cases touch
    and some keep clear."""
    rng = np.random.default_rng(1000 + seed)
    plan = make_plan(profile, seed)
    axes = [list(a) for a in ([0, 2, 1], [1, 0, 2], [2, None, 0], [0, 1, None])][seed % 4]
    offset = rng.uniform(-1, 1, 3)
    path = plan_path(plan, axes, offset)
    lo, hi = path.box(0.0, path.duration)
    lo, hi = lo - 1.5, hi + 1.5
    body = Body(
        random_shape(rng, KINDS[seed % 4], 0.5), rng.uniform(-0.2, 0.2, 3), random_quat(rng)
    )
    reach = bounding_radius(body.shape) + float(np.linalg.norm(body.position))
    scale = (10.0 / count) ** (1 / 3) * (0.9 if seed % 2 else 0.45)
    margin = [0.0, 0.02, 0.1][seed % 3]
    start = body.position + path.position([0.0])[0]
    obstacles = []
    while len(obstacles) < count:
        shape = random_shape(rng, KINDS[len(obstacles) % 4], scale)
        where = rng.uniform(lo, hi)
        # none touching the body where it starts: the move, not the start, should decide
        if np.linalg.norm(where - start) > bounding_radius(shape) + reach + margin:
            obstacles.append(Body(shape, where, random_quat(rng)))
    return plan, axes, offset, body, obstacles, margin


def displacements(profile, seed, axes, offset, times) -> np.ndarray:
    """Offset plus the planner's own positions at ``times``, placed by ``axes``: (k, 3)."""
    q = make_plan(profile, seed, times).position
    out = np.tile(offset, (len(times), 1))
    for c, axis in enumerate(axes):
        if axis is not None:
            out[:, c] += q[axis]
    return out


@pytest.mark.parametrize(("seed", "profile", "count"), CASES)
def test_sweep_against_coal_at_ten_thousand_instants(seed, profile, count):
    plan, axes, offset, body, obstacles, margin = random_case(seed, profile, count)
    r = sweep(body, obstacles, plan_path(plan, axes, offset), margin=margin)
    assert r.certified and r.tolerance == DEFAULT_SWEEP_TOLERANCE
    tol = r.tolerance
    marks = [r.min_clearance_time] + (
        [] if r.first_contact_time is None else [r.first_contact_time]
    )
    times = np.unique(np.concatenate([np.linspace(0.0, plan.duration, SAMPLES), marks]))
    disp = displacements(profile, seed, axes, offset, times)
    coal_scene = CoalScene(body, obstacles)
    clearance = coal_scene.clearance(disp)
    # (a)
    t_star = r.first_contact_time
    before = times < t_star if t_star is not None else np.ones(times.size, dtype=bool)
    assert np.all(clearance[before] >= margin - ORACLE)
    assert clearance.min() >= r.min_clearance_lower_bound - ORACLE
    # (b)
    if t_star is not None:
        assert r.certified_until == t_star
        k = int(np.searchsorted(times, t_star))
        at = coal_scene.pair(disp[k], r.first_contact_obstacle)
        # within margin from the start: t* = 0, closer than margin
        assert (margin if t_star > 0 else 0.0) - ORACLE <= at <= margin + tol + ORACLE
        # the contact point is on that obstacle, at that distance from the body
        point = r.first_contact_point
        assert coal_scene.point_to_obstacle(point, r.first_contact_obstacle) <= ORACLE
        assert coal_scene.point_to_body(point, disp[k]) == pytest.approx(at, abs=ORACLE)
        np.testing.assert_allclose(r.first_contact_position, body.position + disp[k], atol=1e-9)
    else:
        assert r.certified_until == plan.duration
    # (c)
    motion = np.linalg.norm(np.diff(disp, axis=0), axis=1).max()
    sampled = clearance.min()
    assert sampled - motion <= r.min_clearance <= sampled + tol
    assert r.min_clearance_lower_bound <= sampled + ORACLE
    assert r.min_clearance - r.min_clearance_lower_bound <= tol
    k = int(np.searchsorted(times, r.min_clearance_time))
    achieved = coal_scene.pair(disp[k], r.min_clearance_obstacle)
    assert r.min_clearance == pytest.approx(achieved, abs=ORACLE)


def test_cases_cover_contacts_and_clear_moves():
    """The generator exercises both regimes (as Jolt's GJK tests check their hit rate)."""
    contacts = 0
    for seed, profile, count in CASES:
        plan, axes, offset, body, obstacles, margin = random_case(seed, profile, count)
        r = sweep(body, obstacles, plan_path(plan, axes, offset), margin=margin)
        contacts += r.first_contact_time is not None
    assert 0.25 * len(CASES) <= contacts <= 0.75 * len(CASES)


def line_plan(distance: float, speed: float, acceleration: float, times=None):
    """One axis, rest to rest, minimum time."""
    kw = {} if times is None else {"at_times": list(times)}
    return plan_trapezoid(
        current_position=[0.0], target_position=[distance], max_velocity=speed,
        max_acceleration=acceleration, **kw,
    )  # fmt: skip


def test_a_thin_plate_crossed_at_speed_is_found_where_400_samples_miss_it():
    """A 4 cm ball crosses a 1 mm plate at 10 m/s: 400 samples of the 12 s move are 0.3 m apart
    in the cruise, the plate falls between two of them; the sweep stops at its face."""
    plan = line_plan(100.0, 10.0, 5.0)
    samples = np.linspace(0.0, plan.duration, 400)
    x = line_plan(100.0, 10.0, 5.0, samples).position[0]
    k = 200
    assert x[k + 1] - x[k] > 0.29  # in the cruise
    plate_x, half = 0.5 * (x[k] + x[k + 1]), 0.0005
    plate = Body(Box([half, 1.0, 1.0]), [plate_x, 0.0, 0.0])
    ball = Body(Sphere(0.02), [0.0, 0.0, 0.0])
    coal_scene = CoalScene(ball, [plate])
    sampled = coal_scene.clearance(np.c_[x, np.zeros((x.size, 2))])
    assert sampled.min() > 0.1  # sampling sees a clear move
    r = sweep(ball, [plate], plan_path(plan, [0, None, None]))
    assert r.certified and r.first_contact_obstacle == 0
    at = line_plan(100.0, 10.0, 5.0, [r.first_contact_time]).position[0, 0]
    assert at == pytest.approx(plate_x - half - 0.02, abs=1e-6)  # the ball on the plate's face
    assert r.min_clearance <= r.tolerance and r.min_clearance_lower_bound == 0.0
    np.testing.assert_allclose(r.first_contact_point, [plate_x - half, 0.0, 0.0], atol=1e-6)


def test_sliding_along_a_wall_takes_a_handful_of_evaluations():
    """A unit cube slides 100 m along a wall 1 mm away. A speed bound (|Δp| <= v·Δt) could
    advance 1 mm at a time: 10^5 steps; the support plane's bound is exact here (the cube
    does not move along the wall's normal) and certifies the whole move at once."""
    plan = line_plan(100.0, 3.0, 0.5)
    wall = Body(Box([60.0, 0.5, 1.0]), [50.0, 1.001, 0.0])
    cube = Body(Box([0.5, 0.5, 0.5]), [0.0, 0.0, 0.0])
    r = sweep(cube, [wall], plan_path(plan, [0, None, None]))
    assert r.certified and r.first_contact_time is None
    assert r.min_clearance == pytest.approx(0.001, abs=1e-12)
    assert r.min_clearance - r.min_clearance_lower_bound <= 1e-9
    assert r.evaluations <= 5
    # a margin above the gap: the first contact is at the start
    assert sweep(cube, [wall], plan_path(plan, [0]), margin=0.002).first_contact_time == 0.0


def test_an_exhausted_budget_is_a_status_and_what_it_says_still_holds():
    seed, profile, count = CASES[13]
    plan, axes, offset, body, obstacles, margin = random_case(seed, profile, count)
    path = plan_path(plan, axes, offset)
    full = sweep(body, obstacles, path, margin=margin)
    assert full.certified and full.evaluations > 2 and full.first_contact_time is not None
    r = sweep(body, obstacles, path, margin=margin, max_evaluations=2)
    assert not r.certified and r.evaluations == 2
    assert r.first_contact_time is None and r.certified_until < full.first_contact_time
    times = np.linspace(0.0, plan.duration, 2001)
    clearance = CoalScene(body, obstacles).clearance(
        displacements(profile, seed, axes, offset, times)
    )
    assert np.all(clearance[times < r.certified_until] >= margin - ORACLE)
    assert clearance.min() >= r.min_clearance_lower_bound - ORACLE


def test_a_move_of_zero_length_is_the_scene_distance_at_its_one_instant():
    plan = plan_trapezoid(
        current_position=[1.0, 2.0], target_position=[1.0, 2.0], duration=3.0, n=3.0
    )
    body = Body(Capsule(0.2, 0.5), [0.0, 0.0, 0.0], random_quat(np.random.default_rng(3)))
    obstacles = [Body(Box([0.3, 0.2, 0.1]), [2.0, 2.5, 0.4]), Body(Sphere(0.4), [0.0, 3.5, 0.0])]
    r = sweep(body, obstacles, plan_path(plan, [0, 1]))
    d, i = CoalScene(body, obstacles).nearest(np.array([1.0, 2.0, 0.0]))
    assert r.certified and r.first_contact_time is None
    assert r.min_clearance_obstacle == i and r.min_clearance == pytest.approx(d, abs=ORACLE)


def test_clearance_curve_is_the_scene_distance_at_each_instant():
    seed, profile, count = CASES[7]
    plan, axes, offset, body, obstacles, _ = random_case(seed, profile, count)
    times = np.linspace(0.0, plan.duration, 50)
    distance, nearest = clearance_at(body, obstacles, plan_path(plan, axes, offset), times)
    coal_scene = CoalScene(body, obstacles)
    for t, d, i, disp in zip(
        times, distance, nearest, displacements(profile, seed, axes, offset, times), strict=True
    ):
        want, _ = coal_scene.nearest(disp)
        assert d == pytest.approx(want, abs=ORACLE), t
        assert coal_scene.pair(disp, int(i)) == pytest.approx(want, abs=ORACLE)


def test_no_obstacles_and_bad_options():
    path = plan_path(line_plan(1.0, 1.0, 1.0), [0])
    ball = Body(Sphere(0.1), [0.0, 0.0, 0.0])
    r = sweep(ball, [], path)
    assert r.certified and r.min_clearance == np.inf and r.first_contact_time is None
    for kwargs, loc in (
        ({"margin": -1.0}, ("margin",)),
        ({"margin": float("nan")}, ("margin",)),
        ({"tolerance": 0.0}, ("tolerance",)),
        ({"tolerance": 2.0}, ("tolerance",)),
        ({"max_evaluations": 0}, ("max_evaluations",)),
    ):
        with pytest.raises(InvalidInput) as err:
            sweep(ball, [ball], path, **kwargs)
        assert err.value.loc == loc


def test_the_crane_parts_are_carried_by_the_axes_of_their_kinematics():
    from core.asrs.clearance import carried_parts
    from core.asrs.warehouse import DEMO_WAREHOUSE

    axes = {p.name: p.axes_to_xyz for p in carried_parts(DEMO_WAREHOUSE)}
    assert axes == {
        "mast": (0, None, None),
        "carriage": (0, None, 1),
        "fork": (0, 2, 1),
        "camera": (0, None, 1),
    }


def test_the_oracles_branch_and_bound_is_the_minimum_over_every_pair():
    seed, profile, count = CASES[3]
    plan, axes, offset, body, obstacles, _ = random_case(seed, profile, count)
    times = np.linspace(0.0, plan.duration, 25)
    coal_scene = CoalScene(body, obstacles)
    for disp in displacements(profile, seed, axes, offset, times):
        every = min(coal_scene.pair(disp, i) for i in range(len(obstacles)))
        assert coal_scene.nearest(disp)[0] == every
