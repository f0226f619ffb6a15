"""``POST /plan`` between warehouse locations, with the crane's clearance to the rack (SPEC §8)."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture
def wh(client):
    return client.get("/warehouse").json()


def test_move_between_locations_plans_the_crane_axes(client, wh):
    cfg = wh["config"]
    body = {
        "from_location": {"bay": 2, "level": 1, "side": "left"},
        "to_location": {"bay": 15, "level": 6, "side": "right"},
        "synchronization": "time",
        "samples": 11,
    }
    r = client.post("/plan", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["axes"] == ["travel", "lift", "fork"]
    pos = np.array(out["samples"]["position"])
    bw, lh = cfg["bay_width"], cfg["level_height"]
    assert pos[:, 0] == pytest.approx([2.5 * bw, 1 * lh, 0.0])
    assert pos[:, -1] == pytest.approx([15.5 * bw, 6 * lh, 0.0])
    crane = cfg["crane"]
    # the crane's limits were used: minimum time of the travel axis, eq tf* = D/v + v/a
    d, v, a = 13 * bw, crane["travel"]["max_velocity"], crane["travel"]["max_acceleration"]
    assert out["duration"] == pytest.approx(d / v + v / a)
    assert out["clearance"] is None


def test_clearance_of_a_retracted_fork_and_an_extended_one(client, wh):
    cfg = wh["config"]
    body = {
        "from_location": {"bay": 2, "level": 1},
        "to_location": {"bay": 15, "level": 6},
        "clearance": True,
    }
    c = client.post("/plan", json=body).json()["clearance"]
    # retracted, the fork (the widest part) is half the aisle minus its half width from a rack
    fork_half_y = cfg["crane"]["fork_half_extents"][1]
    assert c["min_distance"] == pytest.approx(cfg["aisle_width"] / 2 - fork_half_y, abs=1e-9)
    assert c["first_contact_time"] is None and c["guaranteed_clear"] is True
    # travelling with the fork extended into the left rack hits the next upright
    bw, lh = cfg["bay_width"], cfg["level_height"]
    reach = cfg["aisle_width"] / 2 + cfg["rack_depth"] / 2
    extended = {
        "current_position": [2.5 * bw, lh, reach],
        "target_position": [6.5 * bw, lh, reach],
        "max_velocity": [3, 1, 0.6],
        "max_acceleration": 0.5,
    }
    r = client.post("/plan", json={**extended, "clearance": True})
    c = r.json()["clearance"]
    # certified (SPEC §15): touching within the sweep's tolerance, not a sampled 0
    assert c["min_distance"] <= 1e-6 and c["first_contact_part"] == "fork"
    assert c["first_contact_structure"].startswith("left/upright_3")
    assert c["certified"] is True and c["guaranteed_clear"] is False
    # contact when the fork's leading edge reaches the upright at x = 3·bay_width
    fork_half_x = cfg["crane"]["fork_half_extents"][0]
    x_contact = 3 * bw - cfg["upright_width"] / 2 - fork_half_x
    t = np.array(r.json()["samples"]["time"])
    x = np.array(r.json()["samples"]["position"][0])
    t_contact = np.interp(x_contact, x, t)
    assert c["first_contact_time"] == pytest.approx(t_contact, abs=r.json()["duration"] / 300)
    # ... and exactly there: the plan at first_contact_time puts the edge on the upright
    at = client.post("/plan", json={**extended, "at_times": [c["first_contact_time"]]}).json()
    assert at["samples"]["position"][0][0] == pytest.approx(x_contact, abs=1e-6)


@pytest.mark.parametrize(
    "body, words",
    [
        ({"from_location": {"bay": 1, "level": 1}}, "from_location and to_location"),
        ({"current_position": [0], "to_location": {"bay": 1, "level": 1}}, "not both"),
        (
            {
                "current_position": [0, 0],
                "target_position": [1, 1],
                "max_velocity": 1,
                "max_acceleration": 1,
                "clearance": True,
            },
            "exactly 3 axes",
        ),
    ],
)
def test_bad_combinations(client, body, words):
    r = client.post("/plan", json=body)
    assert r.status_code == 422, r.text
    assert words in r.json()["detail"][0]["msg"]


def test_location_out_of_range_names_the_field(client):
    r = client.post(
        "/plan",
        json={"from_location": {"bay": 1, "level": 1}, "to_location": {"bay": 1, "level": 50}},
    )
    assert r.status_code == 422
    (err,) = r.json()["detail"]
    assert err["loc"] == ["body", "to_location", "level"] and "level = 50" in err["msg"]
