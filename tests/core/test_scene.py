"""Scene queries: one body against many obstacles, exact against one ``distance`` per pair."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidInput
from core.geometry import (
    Body,
    Box,
    Capsule,
    Cone,
    ConvexHull,
    Cylinder,
    Obstacles,
    Sphere,
    distance,
    scene_distance,
    warmup,
)


@pytest.fixture(scope="module", autouse=True)
def _warm() -> None:
    warmup()


def warehouse(n: int, seed: int = 0, mixed: bool = False) -> list[Body]:
    """``n`` obstacles scattered in a 100 x 20 x 30 m aisle volume."""
    rng = np.random.default_rng(seed)
    shapes = [Box(rng.uniform(0.2, 1.0, size=3)) for _ in range(8)]
    if mixed:
        shapes += [
            Sphere(0.5),
            Cylinder(0.4, 0.7),
            Cone(0.5, 0.6),
            Capsule(0.3, 0.5),
            ConvexHull(rng.uniform(-0.6, 0.6, size=(12, 3))),
            ConvexHull(rng.uniform(-0.6, 0.6, size=(5, 3))),
        ]
    return [
        Body(
            shapes[int(rng.integers(len(shapes)))],
            rng.uniform([0, 0, 0], [100, 20, 30]),
            rng.normal(size=4),
        )
        for _ in range(n)
    ]


def brute(a: Body, obstacles: list[Body]):
    return [distance(a, o) for o in obstacles]


def expected_nearest(results) -> int:
    colliding = [i for i, r in enumerate(results) if r.colliding]
    if colliding:
        return max(colliding, key=lambda i: results[i].penetration_depth)
    return int(np.argmin([r.distance for r in results]))


@pytest.mark.parametrize("mixed", [False, True])
def test_all_obstacles_equal_pairwise_distances(mixed: bool) -> None:
    obstacles = warehouse(300, seed=1, mixed=mixed)
    a = Body(Capsule(0.4, 1.0), np.array([50.0, 10.0, 15.0]), np.array([0.3, 0.1, 0.0, 1.0]))
    res = scene_distance(a, obstacles)
    ref = brute(a, obstacles)
    assert [i for i, _ in res.results] == list(range(len(obstacles)))
    assert res.evaluated == len(obstacles)
    for (i, r), e in zip(res.results, ref, strict=True):
        assert r.distance == e.distance and r.colliding == e.colliding, i
        assert r.penetration_depth == e.penetration_depth
        np.testing.assert_array_equal(r.witness_a, e.witness_a)
        np.testing.assert_array_equal(r.normal, e.normal)
        assert r.status == e.status and r.iterations == e.iterations
    assert res.nearest == expected_nearest(ref)
    assert res.min_distance == min(e.distance for e in ref)


@pytest.mark.parametrize("max_distance", [0.0, 0.5, 3.0, 1000.0])
def test_max_distance_filters_and_nearest_stays_exact(max_distance: float) -> None:
    obstacles = warehouse(2000, seed=2, mixed=True)
    rng = np.random.default_rng(3)
    for _ in range(5):
        a = Body(Sphere(0.3), rng.uniform([0, 0, 0], [100, 20, 30]))
        res = scene_distance(a, obstacles, max_distance=max_distance)
        ref = brute(a, obstacles)
        within = [i for i, e in enumerate(ref) if e.distance <= max_distance]
        assert [i for i, _ in res.results] == within
        for i, r in res.results:
            assert r.distance == ref[i].distance
        assert res.nearest == expected_nearest(ref)
        assert res.min_distance == min(e.distance for e in ref)
        if max_distance <= 3.0:
            # the broad phase settles most obstacles without GJK
            assert res.evaluated < len(obstacles) // 10, res.evaluated


def test_nearest_among_colliding_is_deepest() -> None:
    a = Body(Box([1.0, 1.0, 1.0]), np.zeros(3))
    obstacles = [
        Body(Sphere(0.5), np.array([5.0, 0.0, 0.0])),
        Body(Sphere(0.5), np.array([1.3, 0.0, 0.0])),  # depth 0.2
        Body(Sphere(0.5), np.array([0.0, 1.1, 0.0])),  # depth 0.4
        Body(Sphere(0.5), np.array([0.0, 0.0, 1.5])),  # touching
    ]
    for md in (None, 0.0, 10.0):
        res = scene_distance(a, obstacles, max_distance=md)
        assert res.nearest == 2 and res.min_distance == 0.0
    res = scene_distance(a, obstacles, max_distance=0.0)
    assert [i for i, _ in res.results] == [1, 2, 3]


def test_touching_counts_as_colliding() -> None:
    a = Body(Box([0.5, 0.5, 0.5]), np.zeros(3))
    obstacles = [Body(Box([0.5, 0.5, 0.5]), np.array([1.0, 0.0, 0.0]))]
    res = scene_distance(a, obstacles, max_distance=0.0)
    assert res.nearest == 0 and res.results[0][1].colliding


def test_penetration_false_and_options_pass_through() -> None:
    obstacles = warehouse(100, seed=4, mixed=True)
    a = Body(Cylinder(2.0, 3.0), np.array([50.0, 10.0, 15.0]))
    res = scene_distance(a, obstacles, penetration=False, tolerance=1e-6, max_iterations=50)
    for i, r in res.results:
        e = distance(a, obstacles[i], penetration=False, tolerance=1e-6, max_iterations=50)
        assert r.distance == e.distance and r.penetration_depth == 0.0


def test_empty_scene_and_validation() -> None:
    a = Body(Sphere(1.0), np.zeros(3))
    res = scene_distance(a, [])
    assert res.results == [] and res.nearest is None and res.min_distance == float("inf")
    for md in (-1.0, float("nan"), float("inf")):
        with pytest.raises(InvalidInput) as e:
            scene_distance(a, [a], max_distance=md)
        assert e.value.loc == ("max_distance",)
    with pytest.raises(InvalidInput) as e:
        scene_distance(a, [a, "x"])
    assert e.value.loc == ("obstacles", 1)
    with pytest.raises(InvalidInput) as e:
        scene_distance(a, [a] * 10_001)
    assert e.value.loc == ("obstacles",)
    with pytest.raises(InvalidInput) as e:
        scene_distance(a, [a], tolerance=0.0)
    assert e.value.loc == ("tolerance",)


def test_prepacked_obstacles_give_the_same_answers() -> None:
    bodies = warehouse(500, seed=5, mixed=True)
    packed = Obstacles(bodies)
    assert len(packed) == 500 and packed[3] is bodies[3] and list(packed) == bodies
    rng = np.random.default_rng(6)
    for _ in range(5):
        a = Body(Cone(0.5, 1.0), rng.uniform([0, 0, 0], [100, 20, 30]), rng.normal(size=4))
        for md in (None, 1.0):
            x, y = (
                scene_distance(a, bodies, max_distance=md),
                scene_distance(a, packed, max_distance=md),
            )
            assert x.nearest == y.nearest and x.min_distance == y.min_distance
            assert [(i, r.distance) for i, r in x.results] == [
                (i, r.distance) for i, r in y.results
            ]
