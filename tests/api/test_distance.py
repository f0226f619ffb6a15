"""POST /distance through the ASGI app: every shape kind, pairs and scenes, and bad input.

Expected values are closed forms worked out in the comments (sphere-sphere, box faces, axis-
aligned gaps), never the service's own output. Bad input must be a 4xx naming the field.
"""

from __future__ import annotations

import json
import math
from typing import Any

import pytest

ABS = 1e-6  # [m] the GJK default tolerance reads curved shapes to about a micrometre

SPHERE_HALF = {"kind": "sphere", "radius": 0.5}


def body(shape: dict[str, Any], position: list[float], **extra: Any) -> dict[str, Any]:
    return {"shape": shape, "position": position, **extra}


def post(client, payload: dict[str, Any]):
    return client.post("/distance", json=payload)


def pair(client, a: dict[str, Any], b: dict[str, Any], **options: Any) -> dict[str, Any]:
    r = post(client, {"a": a, "b": b, **options})
    assert r.status_code == 200, r.text
    return r.json()


def assert_vec(got: list[float], want: list[float], tol: float = ABS) -> None:
    assert len(got) == len(want) == 3
    for g, w in zip(got, want, strict=True):
        assert g == pytest.approx(w, abs=tol), (got, want)


def assert_errors_name(r, field: str, *, status: int = 422) -> list[dict[str, Any]]:
    assert r.status_code == status, r.text
    detail = r.json()["detail"]
    assert detail, r.text
    assert any(field in json.dumps(e["loc"]) or field in e["msg"] for e in detail), detail
    return detail


# ---- pairs: closed forms -----------------------------------------------------------------------


def test_sphere_sphere_apart(client) -> None:
    # Centres 5 apart along (0.6, 0.8, 0); radii 0.5 and 0.25: distance 5 - 0.75 = 4.25.
    out = pair(
        client, body(SPHERE_HALF, [0, 0, 0]), body({"kind": "sphere", "radius": 0.25}, [3, 4, 0])
    )
    assert out["distance"] == pytest.approx(4.25, abs=ABS)
    assert out["colliding"] is False and out["penetration_depth"] == 0.0
    assert_vec(out["witness_a"], [0.3, 0.4, 0.0])
    assert_vec(out["witness_b"], [3 - 0.15, 4 - 0.2, 0.0])
    assert_vec(out["normal"], [0.6, 0.8, 0.0])
    assert out["status"] == "converged" and out["iterations"] >= 0  # 0: a closed form
    assert out["recording"] in ("kept", "dropped", "failed", "disabled")
    assert (out["recording_id"] is None) == (out["recording"] != "kept")


def test_sphere_sphere_overlap_depth(client) -> None:
    # Unit spheres 1.5 apart along x overlap by 2 - 1.5 = 0.5.
    unit = {"kind": "sphere", "radius": 1.0}
    out = pair(client, body(unit, [0, 0, 0]), body(unit, [1.5, 0, 0]))
    assert out["colliding"] is True and out["distance"] == 0.0
    assert out["penetration_depth"] == pytest.approx(0.5, abs=ABS)
    assert_vec(out["normal"], [1.0, 0.0, 0.0])
    # Without EPA: colliding, distance 0, no depth.
    out = pair(client, body(unit, [0, 0, 0]), body(unit, [1.5, 0, 0]), penetration=False)
    assert out["colliding"] is True and out["distance"] == 0.0
    assert out["penetration_depth"] == 0.0


def test_box_box_face_gap(client) -> None:
    # Faces x = 1 and x = 3 - 0.5 = 2.5, the small box's y/z range inside the big one's:
    # distance 1.5 along +x; witness on a at x = 1, on b at x = 2.5, same y and z.
    out = pair(
        client,
        body({"kind": "box", "half_extents": [1, 1, 1]}, [0, 0, 0]),
        body({"kind": "box", "half_extents": [0.5, 0.5, 0.5]}, [3, 0.2, -0.1]),
    )
    assert out["distance"] == pytest.approx(1.5, abs=1e-9)
    assert_vec(out["normal"], [1.0, 0.0, 0.0], 1e-9)
    assert out["witness_a"][0] == pytest.approx(1.0, abs=1e-9)
    assert out["witness_b"][0] == pytest.approx(2.5, abs=1e-9)
    assert out["witness_a"][1:] == pytest.approx(out["witness_b"][1:], abs=1e-9)


def test_box_box_overlap_depth(client) -> None:
    # Unit half-extent boxes 1.75 apart along y overlap by 2 - 1.75 = 0.25 (least translation y).
    cube = {"kind": "box", "half_extents": [1, 1, 1]}
    out = pair(client, body(cube, [0, 0, 0]), body(cube, [0.1, 1.75, 0]))
    assert out["colliding"] is True and out["distance"] == 0.0
    assert out["penetration_depth"] == pytest.approx(0.25, abs=1e-6)
    assert_vec(out["normal"], [0.0, 1.0, 0.0], 1e-6)


@pytest.mark.parametrize(
    ("shape", "position", "sphere_at", "radius", "expected", "witness_a"),
    [
        # cylinder along z: side at x = 0.5, end caps at z = +-1
        (
            {"kind": "cylinder", "radius": 0.5, "half_length": 1.0},
            [0, 0, 0],
            [3, 0, 0],
            0.5,
            2.0,
            [0.5, 0, 0],
        ),
        (
            {"kind": "cylinder", "radius": 0.5, "half_length": 1.0},
            [0, 0, 0],
            [0, 0, 4],
            0.5,
            2.5,
            None,
        ),
        # cone: base disk r = 1 at z = -1, apex at z = +1; the base rim (1, 0, -1) is nearest to
        # (2, 0, -1): 1 - 0.25. (Apex down, the slanted side would be 4/sqrt(5) - 0.25 away.)
        ({"kind": "cone", "radius": 1, "half_length": 1}, [0, 0, 0], [2, 0, -1], 0.25, 0.75, None),
        # apex at (0, 0, 1): sphere at z = 3 is 2 - 0.5 away
        (
            {"kind": "cone", "radius": 1, "half_length": 1},
            [0, 0, 0],
            [0, 0, 3],
            0.5,
            1.5,
            [0, 0, 1],
        ),
        # capsule: inner segment z in [-1, 1], caps of radius 0.5 -> top at z = 1.5
        (
            {"kind": "capsule", "radius": 0.5, "half_length": 1},
            [0, 0, 0],
            [0, 0, 4],
            0.5,
            2.0,
            [0, 0, 1.5],
        ),
        (
            {"kind": "capsule", "radius": 0.5, "half_length": 1},
            [0, 0, 0],
            [3, 0, 0.5],
            0.5,
            2.0,
            [0.5, 0, 0.5],
        ),
        # zero-length capsule is a sphere
        (
            {"kind": "capsule", "radius": 0.5, "half_length": 0},
            [0, 0, 0],
            [0, 3, 0],
            0.5,
            2.0,
            [0, 0.5, 0],
        ),
        # tetrahedron: the face x = 0 faces the sphere at x = -2
        (
            {"kind": "convex", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]},
            [0, 0, 0],
            [-2, 0.2, 0.2],
            0.5,
            1.5,
            [0, 0.2, 0.2],
        ),
        # a single point hull
        ({"kind": "convex", "vertices": [[1, 1, 1]]}, [0, 0, 0], [1, 1, 4], 0.5, 2.5, [1, 1, 1]),
        # triangle in z = 0, sphere above its interior point (1, 1)
        (
            {"kind": "polygon", "vertices": [[0, 0], [4, 0], [0, 4]]},
            [0, 0, 0],
            [1, 1, 3],
            0.5,
            2.5,
            [1, 1, 0],
        ),
        # circle (disk) r = 1 in z = 0: beside it and above it
        ({"kind": "circle", "radius": 1}, [0, 0, 0], [3, 0, 0], 0.5, 1.5, [1, 0, 0]),
        ({"kind": "circle", "radius": 1}, [0, 0, 0], [0.5, 0, 2], 0.5, 1.5, [0.5, 0, 0]),
        # margin inflates: sphere 0.5 + margin 0.25 against sphere 0.5 at distance 3
        (
            {"kind": "sphere", "radius": 0.5, "margin": 0.25},
            [0, 0, 0],
            [3, 0, 0],
            0.5,
            1.75,
            [0.75, 0, 0],
        ),
        (
            {"kind": "box", "half_extents": [1, 1, 1], "margin": 0.5},
            [0, 0, 0],
            [0, 0, 5],
            0.5,
            3.0,
            [0, 0, 1.5],
        ),
    ],
)
def test_every_shape_kind_against_a_sphere(
    client, shape, position, sphere_at, radius, expected, witness_a
) -> None:
    out = pair(client, body(shape, position), body({"kind": "sphere", "radius": radius}, sphere_at))
    assert out["distance"] == pytest.approx(expected, abs=ABS), out
    assert out["colliding"] is False
    gap = [w - v for w, v in zip(out["witness_b"], out["witness_a"], strict=True)]
    assert math.dist(out["witness_a"], out["witness_b"]) == pytest.approx(expected, abs=ABS)
    assert_vec(out["normal"], [g / expected for g in gap], 1e-5)
    if witness_a is not None:
        assert_vec(out["witness_a"], witness_a, 1e-5)


def test_rotation_and_linear_map(client) -> None:
    # A 4 x 1 x 1 box turned 90° about z lies along y: its face y = 2 is 4 - 2 - 0.5 = 1.5 from
    # the sphere at (0, 4, 0) (unturned it would be 4 - 0.5 - 0.5 = 3).
    s = math.sqrt(0.5)
    long_box = {"kind": "box", "half_extents": [2, 0.5, 0.5]}
    out = pair(
        client, body(long_box, [0, 0, 0], quat_xyzw=[0, 0, s, s]), body(SPHERE_HALF, [0, 4, 0])
    )
    assert out["distance"] == pytest.approx(1.5, abs=1e-9)
    # Quaternions are normalised: the same turn scaled by 10.
    out = pair(
        client,
        body(long_box, [0, 0, 0], quat_xyzw=[0, 0, 10 * s, 10 * s]),
        body(SPHERE_HALF, [0, 4, 0]),
    )
    assert out["distance"] == pytest.approx(1.5, abs=1e-9)
    # linear = diag(3, 1, 1) stretches a unit sphere into an ellipsoid with semi-axis 3 along x.
    out = pair(
        client,
        body({"kind": "sphere", "radius": 1}, [0, 0, 0], linear=[[3, 0, 0], [0, 1, 0], [0, 0, 1]]),
        body(SPHERE_HALF, [5, 0, 0]),
    )
    assert out["distance"] == pytest.approx(1.5, abs=ABS)
    assert_vec(out["witness_a"], [3, 0, 0], 1e-5)


def test_two_dimensional_positions_mean_z_zero(client) -> None:
    # Circle r = 1 at (0, 0) and the square [3, 4] x [-1, 1] (a polygon placed at [3, 0]):
    # distance 2, everything in z = 0.
    out = pair(
        client,
        body({"kind": "circle", "radius": 1}, [0, 0]),
        body({"kind": "polygon", "vertices": [[0, -1], [1, -1], [1, 1], [0, 1]]}, [3, 0]),
    )
    assert out["distance"] == pytest.approx(2.0, abs=ABS)
    assert_vec(out["witness_a"], [1, 0, 0], 1e-5)
    assert_vec(out["witness_b"], [3, 0, 0], 1e-5)
    assert_vec(out["normal"], [1, 0, 0], 1e-5)


def test_paper_fig1_hexagon_and_square(client) -> None:
    # The seed paper's Fig 1 (concrete coordinates as in tests/core/test_paper2d.py): the
    # hexagon's vertex (2, 0) faces the square's side x = 2.5: distance 0.5.
    hexagon = [[2, 0], [1, 2], [-1, 3], [-2, 1], [-1, -2], [1, -1]]
    square = [[2.5, -1], [4.5, -1], [4.5, 1], [2.5, 1]]
    out = pair(
        client,
        body({"kind": "polygon", "vertices": hexagon}, [0, 0]),
        body({"kind": "polygon", "vertices": square}, [0, 0]),
    )
    assert out["distance"] == pytest.approx(0.5, abs=1e-9)
    assert_vec(out["witness_a"], [2, 0, 0], 1e-9)
    assert_vec(out["witness_b"], [2.5, 0, 0], 1e-9)


# ---- scenes --------------------------------------------------------------------------------------


def scene_obstacles() -> list[dict[str, Any]]:
    cube = {"kind": "box", "half_extents": [0.5, 0.5, 0.5]}
    return [
        body(cube, [4, 0, 0]),  # 0: face x = 3.5, distance 3.5 - 0.5 = 3.0
        body(cube, [0, 2, 0]),  # 1: face y = 1.5, distance 1.0
        body({"kind": "sphere", "radius": 1}, [0, 0, -7]),  # 2: 7 - 1.5 = 5.5
        body(cube, [0.75, 0, 0]),  # 3: overlaps; face x = 0.25, depth 0.5 - 0.25 = 0.25
        body({"kind": "sphere", "radius": 1}, [-1, 0, 0]),  # 4: overlaps by 1.5 - 1 = 0.5
    ]


def test_scene_results_in_input_order_and_nearest_is_deepest(client) -> None:
    r = post(client, {"a": body(SPHERE_HALF, [0, 0, 0]), "obstacles": scene_obstacles()})
    assert r.status_code == 200, r.text
    out = r.json()
    assert [item["index"] for item in out["results"]] == [0, 1, 2, 3, 4]
    d = [item["distance"] for item in out["results"]]
    assert d[:3] == pytest.approx([3.0, 1.0, 5.5], abs=ABS)
    assert d[3] == 0.0 and d[4] == 0.0
    depths = [item["penetration_depth"] for item in out["results"]]
    assert depths[3] == pytest.approx(0.25, abs=ABS)
    assert depths[4] == pytest.approx(0.5, abs=ABS)
    # Two collide; the deeper one (index 4) is the nearest.
    assert out["nearest"] == 4 and out["min_distance"] == 0.0


def test_scene_max_distance_filters_results_not_the_nearest(client) -> None:
    obstacles = scene_obstacles()[:3]
    a = body(SPHERE_HALF, [0, 0, 0])
    r = post(client, {"a": a, "obstacles": obstacles, "max_distance": 3.2})
    assert r.status_code == 200, r.text
    out = r.json()
    assert [item["index"] for item in out["results"]] == [0, 1]
    assert out["results"][1]["distance"] == pytest.approx(1.0, abs=ABS)
    assert out["nearest"] == 1 and out["min_distance"] == pytest.approx(1.0, abs=ABS)
    # Nothing within 0.5: no results, nearest and min_distance still exact over all.
    out = post(client, {"a": a, "obstacles": obstacles, "max_distance": 0.5}).json()
    assert out["results"] == []
    assert out["nearest"] == 1 and out["min_distance"] == pytest.approx(1.0, abs=ABS)


def test_scene_of_every_kind_in_two_dimensions(client) -> None:
    # A circle r = 1 at the origin among planar and solid obstacles on the x axis, each at a
    # known gap from the circle's rim x = 1 (or -1).
    obstacles = [
        body({"kind": "polygon", "vertices": [[0, -1], [1, -1], [1, 1], [0, 1]]}, [3, 0]),  # 2
        body({"kind": "circle", "radius": 0.5}, [-4, 0]),  # 4 - 1 - 0.5 = 2.5
        body({"kind": "box", "half_extents": [1, 1, 1]}, [0, 5]),  # 5 - 1 - 1 = 3
        body({"kind": "cylinder", "radius": 1, "half_length": 1}, [0, -3.5]),  # 1.5
        body({"kind": "cone", "radius": 1, "half_length": 1}, [0, 0, 4]),  # base z = 3: 3
        body({"kind": "capsule", "radius": 0.5, "half_length": 2}, [0, 0, -3]),  # top -0.5: 0.5
        body({"kind": "convex", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]]}, [1.25, 0]),
    ]
    r = post(client, {"a": body({"kind": "circle", "radius": 1}, [0, 0]), "obstacles": obstacles})
    assert r.status_code == 200, r.text
    out = r.json()
    d = [item["distance"] for item in out["results"]]
    assert d == pytest.approx([2.0, 2.5, 3.0, 1.5, 3.0, 0.5, 0.25], abs=ABS)
    assert out["nearest"] == 6 and out["min_distance"] == pytest.approx(0.25, abs=ABS)


# ---- bad input: 4xx naming the field, never a 500 -----------------------------------------------


def raw(client, text: str):
    return client.post("/distance", content=text, headers={"content-type": "application/json"})


def test_zero_quaternion(client) -> None:
    r = post(
        client,
        {"a": body(SPHERE_HALF, [0, 0, 0], quat_xyzw=[0, 0, 0, 0]), "b": body(SPHERE_HALF, [3, 0])},
    )
    detail = assert_errors_name(r, "quat_xyzw")
    assert detail[0]["loc"][:3] == ["body", "a", "quat_xyzw"]


X = "__X__"  # replaced by a raw JSON literal httpx would refuse to send in json=


def with_literal(payload: dict[str, Any], literal: str) -> str:
    return json.dumps(payload).replace(f'"{X}"', literal)


_NON_FINITE_CASES = {
    "radius": {
        "a": body({"kind": "sphere", "radius": X}, [0, 0, 0]),
        "b": body(SPHERE_HALF, [3, 0]),
    },
    "position": {"a": body(SPHERE_HALF, [0, X, 0]), "b": body(SPHERE_HALF, [3, 0, 0])},
    "quat_xyzw": {
        "a": body(SPHERE_HALF, [0, 0, 0], quat_xyzw=[0, 0, X, 1]),
        "b": body(SPHERE_HALF, [3, 0, 0]),
    },
    "vertices": {
        "a": body({"kind": "convex", "vertices": [[0, 0, X]]}, [0, 0, 0]),
        "obstacles": [body(SPHERE_HALF, [3, 0, 0])],
    },
    "linear": {
        "a": body(SPHERE_HALF, [0, 0, 0], linear=[[1, 0, 0], [0, X, 0], [0, 0, 1]]),
        "b": body(SPHERE_HALF, [3, 0, 0]),
    },
    "tolerance": {
        "a": body(SPHERE_HALF, [0, 0, 0]),
        "b": body(SPHERE_HALF, [3, 0, 0]),
        "tolerance": X,
    },
}


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e309"])
@pytest.mark.parametrize("field", sorted(_NON_FINITE_CASES))
def test_non_finite_numbers(client, field: str, literal: str) -> None:
    text = with_literal(_NON_FINITE_CASES[field], literal)
    assert literal in text
    assert_errors_name(raw(client, text), field)


def test_booleans_are_not_numbers_and_numbers_are_bounded(client) -> None:
    b = body(SPHERE_HALF, [3, 0, 0])
    r = post(client, {"a": body({"kind": "sphere", "radius": True}, [0, 0, 0]), "b": b})
    assert_errors_name(r, "radius")
    r = post(client, {"a": body(SPHERE_HALF, [0, 0, 2e6]), "b": b})
    detail = assert_errors_name(r, "position")
    assert "1000000" in detail[0]["msg"] and "2000000" in detail[0]["msg"]
    r = post(client, {"a": body({"kind": "sphere", "radius": -1}, [0, 0, 0]), "b": b})
    assert_errors_name(r, "radius")
    r = post(client, {"a": body({"kind": "box", "half_extents": [1, 0, 1]}, [0, 0, 0]), "b": b})
    assert_errors_name(r, "half_extents")
    r = post(
        client,
        {"a": body({"kind": "cylinder", "radius": 1, "half_length": 0}, [0, 0, 0]), "b": b},
    )
    assert_errors_name(r, "half_length")
    r = post(client, {"a": body({"kind": "sphere", "radius": 1, "margin": -0.1}, [0, 0]), "b": b})
    assert_errors_name(r, "margin")
    r = post(client, {"a": body(SPHERE_HALF, [0, 0, 0, 0]), "b": b})
    assert_errors_name(r, "position")
    r = post(client, {"a": body({"kind": "torus", "radius": 1}, [0, 0, 0]), "b": b})
    assert_errors_name(r, "shape")
    r = post(client, {"a": body(SPHERE_HALF, [0, 0, 0]), "b": b, "max_iterations": 0})
    assert_errors_name(r, "max_iterations")
    r = post(client, {"a": body(SPHERE_HALF, [0, 0, 0]), "b": b, "penetration": 1})
    assert_errors_name(r, "penetration")


def test_too_many_vertices(client) -> None:
    vertices = [[math.cos(k), math.sin(k), 0.001 * k] for k in range(10_001)]
    r = post(
        client,
        {
            "a": body({"kind": "convex", "vertices": vertices}, [0, 0, 0]),
            "b": body(SPHERE_HALF, [5, 0, 0]),
        },
    )
    detail = assert_errors_name(r, "vertices")
    assert "10000" in detail[0]["msg"]
    # 10,000 is allowed
    r = post(
        client,
        {
            "a": body({"kind": "convex", "vertices": vertices[:10_000]}, [0, 0, 0]),
            "b": body(SPHERE_HALF, [5, 0, 0]),
        },
    )
    assert r.status_code == 200, r.text
    polygon = [[math.cos(k), math.sin(k)] for k in range(10_001)]
    r = post(
        client,
        {
            "a": body({"kind": "polygon", "vertices": polygon}, [0, 0]),
            "b": body(SPHERE_HALF, [5, 0, 0]),
        },
    )
    assert_errors_name(r, "vertices")


def test_too_many_obstacles(client) -> None:
    obstacles = [body(SPHERE_HALF, [3 + k, 0, 0]) for k in range(10_001)]
    r = post(client, {"a": body(SPHERE_HALF, [0, 0, 0]), "obstacles": obstacles})
    detail = assert_errors_name(r, "obstacles")
    assert "10000" in detail[0]["msg"]
    r = post(client, {"a": body(SPHERE_HALF, [0, 0, 0]), "obstacles": []})
    assert_errors_name(r, "obstacles")


def test_degenerate_linear_map_points_at_the_body(client) -> None:
    singular = [[1, 0, 0], [0, 1, 0], [1, 1, 0]]  # rank 2: flattens z
    obstacles = [body(SPHERE_HALF, [3 + k, 0, 0]) for k in range(5)]
    obstacles[3] = body(SPHERE_HALF, [3, 0, 0], linear=singular)
    r = post(client, {"a": body(SPHERE_HALF, [0, 0, 0]), "obstacles": obstacles})
    detail = assert_errors_name(r, "linear")
    assert detail[0]["loc"] == ["body", "obstacles", 3, "linear"]
    r = post(
        client,
        {"a": body(SPHERE_HALF, [0, 0, 0], linear=[[0] * 3] * 3), "b": body(SPHERE_HALF, [3, 0])},
    )
    detail = assert_errors_name(r, "linear")
    assert detail[0]["loc"] == ["body", "a", "linear"]


def test_exactly_one_of_b_or_obstacles(client) -> None:
    a, b = body(SPHERE_HALF, [0, 0, 0]), body(SPHERE_HALF, [3, 0, 0])
    r = post(client, {"a": a, "b": b, "obstacles": [b]})
    detail = assert_errors_name(r, "obstacles")
    assert "'b'" in detail[0]["msg"] and "both" in detail[0]["msg"]
    r = post(client, {"a": a})
    detail = assert_errors_name(r, "obstacles")
    assert "neither" in detail[0]["msg"]
    r = post(client, {"a": a, "b": b, "max_distance": 1.0})
    assert_errors_name(r, "max_distance")
    r = post(client, {"b": b})
    assert_errors_name(r, "a")
    r = post(client, {"a": a, "b": b, "colour": "red"})
    assert_errors_name(r, "colour")


@pytest.mark.parametrize(
    "text",
    ["", "{", "[]", "null", '{"a": 1, "b": 2}', '{"a": {"shape": {}}, "b": {}}', '"x"'],
)
def test_malformed_bodies_are_4xx(client, text: str) -> None:
    r = raw(client, text)
    assert 400 <= r.status_code < 500, r.text
    assert r.json()["detail"]


def test_wire_bounds_and_defaults_match_core() -> None:
    from core.geometry import gjk
    from schemas import distance as wire

    assert (wire.MIN_TOLERANCE, wire.MAX_TOLERANCE) == (gjk.MIN_TOLERANCE, gjk.MAX_TOLERANCE)
    assert wire.MAX_ITERATIONS == gjk.MAX_ITERATIONS
    assert wire.DEFAULT_TOLERANCE == gjk.DEFAULT_TOLERANCE
    assert wire.DEFAULT_MAX_ITERATIONS == gjk.DEFAULT_MAX_ITERATIONS
    assert set(gjk.STATUSES) >= {"converged", "max_iterations"}


def test_openapi_documents_every_shape_kind(client) -> None:
    spec = client.get("/openapi.json").json()
    schemas = spec["components"]["schemas"]
    kinds = {
        schemas[name]["properties"]["kind"].get("const")
        for name in schemas
        if name.endswith("Shape") and "kind" in schemas[name].get("properties", {})
    }
    assert kinds == {"sphere", "box", "cylinder", "cone", "capsule", "convex", "polygon", "circle"}
    request = schemas["DistanceRequest"]
    assert len(request["examples"]) == 2
    # The request examples are valid requests.
    for example in request["examples"]:
        assert client.post("/distance", json=example).status_code == 200
