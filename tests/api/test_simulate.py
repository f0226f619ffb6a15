"""``POST /simulate`` over ASGI: the Fig 7-9 scenes, and bad input."""

from __future__ import annotations

import pytest

WALL = {"shape": {"kind": "box", "half_extents": [0.1, 5.0, 1.0]}, "position": [3, 0, 0]}
BALL = {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0, 0]}


def post(client, body):
    return client.post("/simulate", json=body)


def test_slide_up_the_wall(client):
    r = post(
        client,
        {
            "body": BALL,
            "goal": [6, 3],
            "speed": 1.0,
            "time_step": 0.05,
            "obstacles": [WALL],
            "plane": "xy",
        },
    )
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["reason"] == "blocked" and out["blocking_obstacle"] == 0
    assert out["path"]["position"][-1] == pytest.approx([2.4, 3.0, 0.0], abs=1e-4)
    assert len(out["path"]["time"]) == len(out["path"]["position"])
    assert out["contacts"][0]["normal"] == pytest.approx([1, 0, 0], abs=1e-6)
    assert out["min_clearance"] >= 0
    assert out["obstacle_positions"] == [[3.0, 0.0, 0.0]]


def test_push_and_detour(client):
    cube = {
        "shape": {"kind": "box", "half_extents": [0.25, 0.25, 0.25]},
        "position": [1.5, 0],
        "pushable": True,
    }
    r = post(
        client,
        {"body": BALL, "goal": [4, 0], "speed": 1.0, "obstacles": [cube], "on_contact": "push"},
    )
    assert r.status_code == 200, r.text
    assert r.json()["reached"] is True
    assert r.json()["obstacle_positions"][0] == pytest.approx([4.75, 0, 0], abs=1e-4)
    short_wall = {"shape": {"kind": "box", "half_extents": [0.1, 2.0, 1.0]}, "position": [3, 1]}
    cam = {"shape": {"kind": "box", "half_extents": [0.2, 0.2, 0.2]}, "position": [0, 0]}
    r = post(
        client,
        {
            "body": cam,
            "goal": [6, 0],
            "speed": 1.0,
            "time_step": 0.05,
            "obstacles": [short_wall],
            "on_contact": "detour",
            "plane": "xy",
        },
    )
    assert r.status_code == 200, r.text
    assert r.json()["reached"] is True and r.json()["detour_side"] == "right"


@pytest.mark.parametrize(
    "patch, loc",
    [
        ({"speed": 0}, ["body", "speed"]),
        ({"speed": True}, ["body", "speed"]),
        ({"goal": [1]}, ["body", "goal"]),
        ({"goal": [1, 2, 3, 4]}, ["body", "goal"]),
        ({"time_step": -1}, ["body", "time_step"]),
        ({"max_steps": 10**6}, ["body", "max_steps"]),
        ({"on_contact": "bounce"}, ["body", "on_contact"]),
        ({"plane": "xyz"}, ["body", "plane"]),
        ({"time_step": 0.1, "steps": 10}, ["body"]),
        ({"tolerance": 1.0}, ["body", "tolerance"]),
    ],
)
def test_bad_input(client, patch, loc):
    r = post(client, {"body": BALL, "goal": [6, 0], "speed": 1.0, **patch})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][: len(loc)] == loc


def test_start_inside_an_obstacle_is_422(client):
    r = post(
        client,
        {"body": {**BALL, "position": [3, 0]}, "goal": [6, 0], "speed": 1.0, "obstacles": [WALL]},
    )
    assert r.status_code == 422
    (err,) = r.json()["detail"]
    assert err["loc"] == ["body", "obstacles", 0] and "starts inside" in err["msg"]


def test_non_finite_goal(client):
    r = client.post(
        "/simulate",
        content='{"body": {"shape": {"kind": "sphere", "radius": 1},'
        ' "position": [0, 0]}, "goal": [NaN, 0], "speed": 1}',
        headers={"content-type": "application/json"},
    )
    assert r.status_code == 422


def test_a_speed_too_small_for_any_duration_is_a_422_naming_it(client):
    """Found by the fuzzer: a subnormal speed made the time step infinite (null on the wire)."""
    body = {"body": {"shape": {"kind": "sphere", "radius": 0.1}, "position": [0, 5]},
            "goal": [0, 0], "speed": 5e-324, "steps": 10}  # fmt: skip
    r = client.post("/simulate", json=body)
    assert r.status_code == 422, r.text
    (err,) = r.json()["detail"]
    assert err["loc"] == ["body", "speed"] and "5e-324" in err["msg"] and "1e+06 s" in err["msg"]
