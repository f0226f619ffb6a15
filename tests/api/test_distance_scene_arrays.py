"""A 10,000-obstacle /distance scene mapped as columns gives the per-body path's answer, exactly.

The reference is the path the service took before scenes were mapped as arrays: one
``distance_body_to_core`` per obstacle and one ``core.geometry.distance`` per pair (the pair
kernel, not the scene loop), its result fields written one by one, ``nearest`` the deepest
colliding obstacle or else the closest, ``min_distance`` the least distance. Every kind of shape
is in the scene, with ``linear`` maps (similarities and general ones), margins, 2D positions and
default quaternions mixed in; several hundred obstacles overlap ``a``. Floats must be equal
bit for bit, through ``compute`` and through HTTP (JSON round trip) alike.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from core import geometry
from core.errors import InvalidInput
from schemas.distance import DistanceRequest
from service.mappers import (
    distance_body_to_core,
    distance_obstacles_to_core,
    distance_result_fields,
)
from service.routes.distance import compute

KINDS = ("sphere", "box", "cylinder", "cone", "capsule", "convex", "polygon", "circle")


def random_shape(rng: np.random.Generator, kind: str) -> dict[str, Any]:
    size = lambda: float(rng.uniform(0.1, 1.0))  # noqa: E731
    shape: dict[str, Any] = {"kind": kind}
    if kind in ("sphere", "circle"):
        shape["radius"] = size()
    elif kind == "box":
        shape["half_extents"] = [size(), size(), size()]
    elif kind in ("cylinder", "cone"):
        shape.update(radius=size(), half_length=size())
    elif kind == "capsule":  # a zero half length is a sphere, allowed
        shape.update(radius=size(), half_length=0.0 if rng.random() < 0.2 else size())
    elif kind == "convex":
        points = rng.uniform(-0.8, 0.8, size=(int(rng.integers(1, 13)), 3))
        if rng.random() < 0.2:  # flat, with a duplicate
            points[:, 2] = 0.1
            points = np.concatenate([points, points[:1]])
        shape["vertices"] = points.tolist()
    else:  # polygon
        shape["vertices"] = rng.uniform(-0.8, 0.8, size=(int(rng.integers(1, 9)), 2)).tolist()
    if rng.random() < 0.3:
        shape["margin"] = 0.0 if rng.random() < 0.3 else float(rng.uniform(0.0, 0.3))
    return shape


def random_linear(rng: np.random.Generator) -> list[list[float]]:
    if rng.random() < 0.5:  # a similarity: spheres and capsules keep their closed forms
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        return (float(rng.uniform(0.5, 2.0)) * q).tolist()
    return (np.eye(3) + 0.4 * rng.normal(size=(3, 3))).tolist()  # spheres become ellipsoids


def random_body(rng: np.random.Generator, kind: str, extent: float) -> dict[str, Any]:
    body: dict[str, Any] = {"shape": random_shape(rng, kind)}
    position = rng.uniform(-extent, extent, size=3)
    body["position"] = position[:2].tolist() if rng.random() < 0.2 else position.tolist()
    if rng.random() < 0.8:
        body["quat_xyzw"] = rng.normal(size=4).tolist()
    if rng.random() < 0.15:
        body["linear"] = random_linear(rng)
    return body


def scene_request(n: int, seed: int, **options: Any) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    kinds = [KINDS[k] for k in rng.integers(len(KINDS), size=n)]
    kinds[: len(KINDS)] = KINDS  # every kind, whatever the seed
    a = {
        "shape": {"kind": "capsule", "radius": 0.5, "half_length": 1.0, "margin": 0.05},
        "position": [0.2, -0.1, 0.3],
        "quat_xyzw": [0.2, 0.1, 0.0, 1.0],
        "linear": [[1.0, 0.1, 0.0], [0.0, 1.2, 0.0], [0.0, 0.0, 0.9]],
    }
    obstacles = [random_body(rng, kind, 5.0) for kind in kinds]
    return {"a": a, "obstacles": obstacles, **options}


def per_body_reference(req: DistanceRequest) -> dict[str, Any]:
    """The response as the per-body path computes it: a Body and a pair query per obstacle."""
    options: dict[str, Any] = {"penetration": req.penetration}
    a = distance_body_to_core(req.a, ("a",))
    pairs = [
        geometry.distance(a, distance_body_to_core(ob, ("obstacles", i)), **options)
        for i, ob in enumerate(req.obstacles or ())
    ]
    colliding = [i for i, r in enumerate(pairs) if r.colliding]
    if colliding:
        nearest = max(colliding, key=lambda i: pairs[i].penetration_depth)
    else:
        nearest = min(range(len(pairs)), key=lambda i: pairs[i].distance)
    md = req.max_distance
    return {
        "results": [
            {"index": i, **distance_result_fields(r)}
            for i, r in enumerate(pairs)
            if md is None or r.distance <= md
        ],
        "nearest": nearest,
        "min_distance": pairs[nearest].distance,
    }


@pytest.fixture(scope="module")
def request_10k() -> dict[str, Any]:
    return scene_request(10_000, seed=13)


@pytest.fixture(scope="module")
def reference_10k(request_10k: dict[str, Any]) -> dict[str, Any]:
    return per_body_reference(DistanceRequest.model_validate(request_10k))


def test_the_scene_mixes_every_kind_and_both_regimes(request_10k, reference_10k) -> None:
    obstacles = request_10k["obstacles"]
    assert {ob["shape"]["kind"] for ob in obstacles} == set(KINDS)
    assert sum("linear" in ob for ob in obstacles) > 1000
    assert sum(len(ob["position"]) == 2 for ob in obstacles) > 1000
    assert sum(ob["shape"].get("margin", 0.0) > 0 for ob in obstacles) > 1000
    colliding = sum(r["colliding"] for r in reference_10k["results"])
    assert 100 < colliding < 9_000, colliding
    assert sum(r["penetration_depth"] > 0 for r in reference_10k["results"]) > 100


def test_compute_equals_the_per_body_path_bit_for_bit(request_10k, reference_10k) -> None:
    out = compute(DistanceRequest.model_validate(request_10k))
    assert out["nearest"] == reference_10k["nearest"]
    assert out["min_distance"] == reference_10k["min_distance"]
    assert len(out["results"]) == 10_000
    for got, want in zip(out["results"], reference_10k["results"], strict=True):
        assert got == want, got["index"]  # dict equality: every float identical


def test_over_http_the_same_numbers_arrive(client, request_10k, reference_10k) -> None:
    r = client.post("/distance", json=request_10k)
    assert r.status_code == 200, r.text[:500]
    body = r.json()
    for key in ("nearest", "min_distance"):
        assert body[key] == reference_10k[key]
    for got, want in zip(body["results"], reference_10k["results"], strict=True):
        assert got == want, got["index"]  # the JSON floats round-trip exactly


@pytest.mark.parametrize("max_distance", [0.0, 0.5, 4.0])
def test_max_distance_and_no_penetration_match_too(max_distance: float) -> None:
    for penetration in (True, False):
        raw = scene_request(1_500, seed=7, max_distance=max_distance, penetration=penetration)
        req = DistanceRequest.model_validate(raw)
        want = per_body_reference(req)
        got = compute(req)
        assert got == want


def _error(call) -> InvalidInput:
    with pytest.raises(InvalidInput) as caught:
        call()
    return caught.value


@pytest.mark.parametrize(
    "bad",
    [
        {"quat_xyzw": [0.0, 0.0, 0.0, 0.0]},
        {"quat_xyzw": [1e-10, 0.0, 0.0, 0.0]},
        {"linear": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]]},
        {  # too large once mapped
            "shape": {"kind": "box", "half_extents": [10.0, 10.0, 10.0]},
            "linear": [[1e6, 0.0, 0.0], [0.0, 1e6, 0.0], [0.0, 0.0, 1e6]],
        },
    ],
)
def test_errors_name_the_same_obstacle_and_field(bad: dict[str, Any]) -> None:
    raw = scene_request(50, seed=3)
    raw["obstacles"][37] = {**raw["obstacles"][37], **bad}
    req = DistanceRequest.model_validate(raw)
    obstacles = req.obstacles or []
    want = _error(
        lambda: [distance_body_to_core(ob, ("obstacles", i)) for i, ob in enumerate(obstacles)]
    )
    got = _error(lambda: distance_obstacles_to_core(obstacles))
    assert got.loc == want.loc and got.loc[:2] == ("obstacles", 37)
    assert got.message == want.message


def test_scene_items_have_the_wire_fields_in_order() -> None:
    from schemas.distance import SceneItem
    from service.mappers import _scene_item

    assert tuple(_scene_item(*range(9))) == tuple(SceneItem.model_fields)
