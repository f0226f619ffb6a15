"""``POST /plan`` with ``sweep`` (SPEC §15): a body carried by the plan through a scene.

The certification itself is tested against coal in ``tests/core/test_sweep.py``; here: the wire
(fields, defaults, every profile, the crane's axes), answers checked against the warehouse's
geometry by hand, and bad input as a 4xx naming the field.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.geometry import sweep as core_sweep
from core.motion import plan_trapezoid
from schemas import sweep as wire
from schemas.plan import PlanRequest, PlanResponse
from service.routes import plan as plan_route


@pytest.fixture
def rack(client):
    """The configured warehouse: its config and its structure as /distance bodies."""
    wh = client.get("/warehouse").json()
    bodies = [{"shape": s["shape"], "position": s["position"]} for s in wh["structure"]]
    return wh["config"], bodies, [s["name"] for s in wh["structure"]]


def camera(cfg: dict, reach: float = 0.0) -> dict:
    """The crane's camera as a swept body: carried by travel (x) and lift (z), not the fork."""
    crane = cfg["crane"]
    offset = np.add(crane["camera_offset"], [0.0, reach, crane["carriage_half_extents"][2]])
    return {
        "body": {
            "shape": {"kind": "box", "half_extents": crane["camera_half_extents"]},
            "position": [0.0, 0.0, 0.0],
        },
        "axes_to_xyz": [0, None, 1],
        "offset": offset.tolist(),
    }


def ok(client, body: dict) -> dict:
    r = client.post("/plan", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    PlanResponse.model_validate(out)
    return out


def test_the_camera_passes_the_rack_at_a_certified_clearance(client, rack):
    cfg, bodies, names = rack
    out = ok(
        client,
        {
            "from_location": {"bay": 2, "level": 1, "side": "left"},
            "to_location": {"bay": 15, "level": 6, "side": "right"},
            "synchronization": "time",
            "sweep": {**camera(cfg), "obstacles": bodies},
        },
    )
    s = out["sweep"]
    # centred in the aisle: half the aisle minus the camera's half width, to the front faces
    want = cfg["aisle_width"] / 2 - cfg["crane"]["camera_half_extents"][1]
    assert s["first_contact_time"] is None and s["certified"] is True
    assert s["min_clearance"] == pytest.approx(want, abs=1e-9)
    assert want - 1e-6 <= s["min_clearance_lower_bound"] <= s["min_clearance"]
    assert "front" in names[s["min_clearance_obstacle"]]
    assert s["certified_until"] == out["duration"]
    curve = s["samples"]
    assert len(curve["time"]) >= wire.CURVE_POINTS and curve["time"] == sorted(curve["time"])
    assert s["min_clearance_time"] in curve["time"]
    assert min(curve["clearance"]) >= s["min_clearance_lower_bound"]
    assert all(0 <= i < len(bodies) for i in curve["obstacle"])


def test_a_camera_reaching_toward_the_rack_breaks_its_margin_at_the_next_upright(client, rack):
    cfg, bodies, names = rack
    reach, margin = 0.7, 0.05
    out = ok(
        client,
        {
            "from_location": {"bay": 2, "level": 1, "side": "left"},
            "to_location": {"bay": 15, "level": 6, "side": "left"},
            "synchronization": "time",
            "sweep": {**camera(cfg, reach), "obstacles": bodies, "margin": margin},
        },
    )
    s = out["sweep"]
    assert names[s["first_contact_obstacle"]] == "left/upright_3_front"
    # the camera (half sizes hx, hy) at y = reach passes 0.04 m from the front faces (y = 0.8):
    # the margin breaks when its leading edge is dx from the upright, dx² + gap² = margin²
    crane = cfg["crane"]
    hx, hy = crane["camera_half_extents"][:2]
    gap = cfg["aisle_width"] / 2 - reach - hy
    dx = math.sqrt(margin**2 - gap**2)
    start = 2.5 * cfg["bay_width"] + crane["camera_offset"][0] + hx
    travel = 3 * cfg["bay_width"] - cfg["upright_width"] / 2 - dx - start
    # from rest at the travel axis's acceleration: travel = a·t²/2
    a = crane["travel"]["max_acceleration"]
    assert s["first_contact_time"] == pytest.approx(math.sqrt(2 * travel / a), abs=1e-6)
    assert s["certified"] is True and s["certified_until"] == s["first_contact_time"]
    assert s["min_clearance"] == pytest.approx(gap, abs=1e-9)
    x, y, _ = s["first_contact_point"]
    assert x == pytest.approx(3 * cfg["bay_width"] - cfg["upright_width"] / 2, abs=1e-6)
    assert y == pytest.approx(cfg["aisle_width"] / 2, abs=1e-9)
    assert s["first_contact_position"][1] == pytest.approx(reach, abs=1e-12)


GANTRY = {
    "current_position": [0.0, 0.0],
    "target_position": [1.2, 0.8],
    "max_velocity": [1.0, 0.8],
    "max_acceleration": [2.0, 2.0],
}
TOOL = {"shape": {"kind": "capsule", "radius": 0.02, "half_length": 0.05}, "position": [0, 0, 0]}
FIXTURES = [
    {"shape": {"kind": "cylinder", "radius": 0.05, "half_length": 0.2}, "position": [0.6, 0.4, 0]},
    {"shape": {"kind": "box", "half_extents": [0.3, 0.02, 0.1]}, "position": [0.6, 1.2, 0.0]},
    {
        "shape": {"kind": "convex", "vertices": [[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]]},
        "position": [1.0, 0.2, -0.05],
    },
]


@pytest.mark.parametrize(
    "extra",
    [
        {},
        {"synchronization": "time"},
        {"synchronization": "none"},
        {"current_velocity": [0.2, 0.0]},
        {"max_jerk": 10.0},
        {"waypoints": [[0.9, 0.1]], "max_jerk": 10.0, "synchronization": "time"},
    ],
    ids=["phase", "time", "none", "state-to-state", "jerk-limited", "waypoints"],
)
def test_every_profile_sweeps(client, extra):
    body = {
        **GANTRY,
        **extra,
        "sweep": {"body": TOOL, "axes_to_xyz": [0, 1], "obstacles": FIXTURES},
    }
    s = ok(client, body)["sweep"]
    assert s["certified"] is True and s["evaluations"] > 0
    if s["first_contact_time"] is not None:
        assert s["min_clearance"] <= 1e-6 and s["min_clearance_lower_bound"] == 0.0
    else:
        assert s["min_clearance"] - s["min_clearance_lower_bound"] <= 1e-6


def test_the_route_answers_what_core_answers(client):
    """Same request through the wire and through core directly: the same numbers."""
    body = {**GANTRY, "sweep": {"body": TOOL, "axes_to_xyz": [0, 1], "obstacles": FIXTURES}}
    s = ok(client, body)["sweep"]
    req = PlanRequest.model_validate(body)
    plan = plan_trapezoid(**{k: getattr(req, k) for k in GANTRY})
    direct = plan_route._sweep(req.sweep, plan)
    for key, value in direct.items():
        if key == "samples":
            for name, column in value.items():
                np.testing.assert_array_equal(s["samples"][name], column)
        else:
            assert s[key] == value, key
    assert s["first_contact_time"] is not None and s["first_contact_obstacle"] == 0


def test_a_sweep_never_runs_on_the_event_loop():
    body = {**GANTRY, "samples": 3, "sweep": {"body": TOOL, "obstacles": FIXTURES[:1]}}
    assert plan_route.inline(PlanRequest.model_validate(body)) is False
    assert plan_route.inline(PlanRequest.model_validate({**GANTRY, "samples": 3})) is True


def test_wire_constants_are_cores():
    assert wire.MIN_SWEEP_TOLERANCE == core_sweep.MIN_SWEEP_TOLERANCE
    assert wire.MAX_SWEEP_TOLERANCE == core_sweep.MAX_SWEEP_TOLERANCE
    assert wire.DEFAULT_SWEEP_TOLERANCE == core_sweep.DEFAULT_SWEEP_TOLERANCE


def error(client, body, status=422) -> dict:
    r = client.post("/plan", json=body)
    assert r.status_code == status, r.text
    (entry,) = r.json()["detail"][:1]
    assert entry["loc"][0] == "body"
    return entry


def test_an_axis_the_plan_does_not_have_is_named(client):
    sweep = {"body": TOOL, "axes_to_xyz": [0, 1, 2], "obstacles": FIXTURES}
    entry = error(client, {**GANTRY, "sweep": sweep})
    assert entry["loc"] == ["body", "sweep", "axes_to_xyz", 2]
    assert entry["type"] == "invalid_input"
    assert "axes_to_xyz[2] = 2" in entry["msg"] and "2 axes, 0 to 1" in entry["msg"]
    # the crane's default [0, 2, 1] on a 2-axis plan
    entry = error(client, {**GANTRY, "sweep": {"body": TOOL, "obstacles": FIXTURES}})
    assert entry["loc"] == ["body", "sweep", "axes_to_xyz", 1]


@pytest.mark.parametrize(
    ("sweep", "loc"),
    [
        ({"axes_to_xyz": [0, 1, None, 0]}, ["body", "sweep", "axes_to_xyz"]),
        ({"axes_to_xyz": []}, ["body", "sweep", "axes_to_xyz"]),
        ({"axes_to_xyz": [0, 16]}, ["body", "sweep", "axes_to_xyz", 1]),
        ({"axes_to_xyz": [0, True]}, ["body", "sweep", "axes_to_xyz", 1]),
        ({"margin": -0.1}, ["body", "sweep", "margin"]),
        ({"tolerance": 1e-12}, ["body", "sweep", "tolerance"]),
        ({"offset": [0, 0]}, ["body", "sweep", "offset"]),
        ({"obstacles": []}, ["body", "sweep", "obstacles"]),
    ],
)
def test_bad_sweep_fields_are_422s_that_name_them(client, sweep, loc):
    body = {
        **GANTRY,
        "sweep": {"body": TOOL, "axes_to_xyz": [0, 1], "obstacles": FIXTURES, **sweep},
    }
    entry = error(client, body)
    assert entry["loc"][: len(loc)] == loc


def test_a_bad_body_in_the_scene_names_its_index(client):
    bad = {"shape": {"kind": "box", "half_extents": [1, 1, 1]}, "position": [0, 0, 0],
           "quat_xyzw": [0, 0, 0, 0]}  # fmt: skip
    body = {**GANTRY, "sweep": {"body": TOOL, "axes_to_xyz": [0, 1], "obstacles": [*FIXTURES, bad]}}
    entry = error(client, body)
    assert entry["loc"] == ["body", "sweep", "obstacles", 3, "quat_xyzw"]


def test_more_than_ten_thousand_obstacles_are_refused(client):
    sphere = {"shape": {"kind": "sphere", "radius": 0.1}, "position": [5, 5, 5]}
    sweep = {"body": TOOL, "axes_to_xyz": [0, 1], "obstacles": [sphere] * 10_001}
    r = client.post("/plan", json={**GANTRY, "sweep": sweep})
    assert 400 <= r.status_code < 500, r.text
    assert r.status_code == 413 or r.json()["detail"][0]["loc"] == ["body", "sweep", "obstacles"]


def test_nan_in_the_sweep_is_a_422_not_a_500(client):
    raw = (
        '{"current_position": [0, 0], "target_position": [1, 1], "max_velocity": 1, '
        '"max_acceleration": 1, "sweep": {"body": {"shape": {"kind": "sphere", "radius": 0.1}, '
        '"position": [0, 0, 0]}, "axes_to_xyz": [0, 1], "margin": NaN, "obstacles": '
        '[{"shape": {"kind": "sphere", "radius": 0.1}, "position": [3, 3, 0]}]}}'
    )
    r = client.post("/plan", content=raw, headers={"content-type": "application/json"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][:3] == ["body", "sweep", "margin"]


def test_a_sweep_is_kept_and_drawn_like_any_plan(client, rack):
    """The stored row validates again as a PlanResponse (the renderer's input) and draws."""
    cfg, bodies, _ = rack
    body = {
        "from_location": {"bay": 2, "level": 1},
        "to_location": {"bay": 5, "level": 2},
        "samples": 11,
        "sweep": {**camera(cfg, 0.7), "obstacles": bodies, "margin": 0.05},
    }
    out = ok(client, body)
    assert out["recording"] == "kept"
    r = client.get(f"/recordings/{out['recording_id']}")
    assert r.status_code == 200 and len(r.content) > 0
    row = client.app.state.recorder.get(out["recording_id"])
    assert row.state == "kept"
