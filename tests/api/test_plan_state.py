"""``POST /plan`` beyond rest to rest (SPEC §14): start/target velocities, position limits.

Rest-to-rest requests (none of the new fields) must give exactly today's n-period responses;
the new fields give a state-to-state plan that explains itself; bad combinations are 422s in
FastAPI's shape that name the field.
"""

from __future__ import annotations

import orjson
import pytest

from core.motion import plan_trapezoid
from schemas.plan import PlanResponse
from service.deps import encode_result
from service.routes.plan import _payload

STATE = {
    "current_position": [0.0, 0.0],
    "target_position": [1.0, 2.0],
    "current_velocity": [1.0, 0.5],
    "target_velocity": [0.0, 0.5],
    "max_velocity": 1.0,
    "max_acceleration": 1.0,
    "samples": 5,
}
RECORDING = ("recording", "recording_id")


def ok(client, body) -> dict:
    r = client.post("/plan", json=body)
    assert r.status_code == 200, r.text
    data = r.json()
    PlanResponse.model_validate(data)
    return data


def error(client, body) -> dict:
    r = client.post("/plan", json=body)
    assert r.status_code == 422, r.text
    entry = r.json()["detail"][0]
    assert {"type", "loc", "msg"} <= set(entry) and entry["loc"][0] == "body"
    return entry


REST_TO_REST = [
    {"current_position": [0.0, 0.0], "target_position": [10.0, 4.0], "duration": 8.0, "n": 3},
    *(
        {
            "current_position": [0.0, 0.0],
            "target_position": [44.0, -17.0],
            "max_velocity": [4.0, 1.0],
            "max_acceleration": 0.5,
            "synchronization": sync,
            "samples": 7,
        }
        for sync in ("phase", "time", "none")
    ),
]


@pytest.mark.parametrize("body", REST_TO_REST)
def test_rest_to_rest_requests_give_exactly_todays_responses(client, body) -> None:
    r = client.post("/plan", json=body)
    assert r.status_code == 200
    got = {k: v for k, v in r.json().items() if k not in RECORDING}
    today = orjson.loads(encode_result(_payload(plan_trapezoid(**body))))
    assert got == today  # same keys (no state-to-state field appears) and the same numbers
    assert PlanResponse.model_validate(r.json()).profile == "n-period"


def test_state_to_state_plan_explains_itself(client) -> None:
    data = ok(client, {**STATE, "synchronization": "time"})
    assert data["profile"] == "state-to-state" and data["mode"] == "minimum_time"
    # axis 1 is limiting: 0.5 -> 1 m/s in 0.5 s, cruise at the limit, 1 -> 0.5 m/s in 0.5 s
    assert data["duration"] == pytest.approx(2.25) and data["minimum_durations"][1] == 2.25
    kinds = [[ph["kind"] for ph in axis] for axis in data["phases"]]
    limits = [[ph["limit"] for ph in axis] for axis in data["phases"]]
    assert kinds == [["decelerate", "cruise", "decelerate"], ["accelerate", "cruise", "decelerate"]]
    assert limits[1] == ["acceleration", "velocity", "acceleration"]
    assert limits[0][1] == "synchronization"  # axis 0 cruises below its limit to arrive with 1
    assert data["n"] == [None, None] and data["phase_times"][1] == [0.5, 1.75]
    assert data["samples"]["velocity"][0][0] == 1.0 and data["samples"]["velocity"][1][-1] == 0.5
    assert data["samples"]["position"][0][-1] == 1.0 and data["samples"]["position"][1][-1] == 2.0
    assert data["overshoot"] == [False, False] and data["synchronization_fallback"] is None


def test_phase_falls_back_to_time_and_says_why(client) -> None:
    data = ok(client, STATE)  # velocities not in the ratio of the displacements
    assert data["synchronization"] == "phase"
    assert "not in one ratio" in data["synchronization_fallback"]
    straight = ok(client, {**STATE, "current_velocity": [0.25, 0.5], "target_velocity": [0, 0]})
    assert straight["synchronization_fallback"] is None
    p = straight["samples"]["position"]
    assert [2 * x for x in p[0]] == pytest.approx(p[1], abs=1e-12)  # a straight line


def test_brake_first_and_overshoot_are_reported(client) -> None:
    data = ok(client, {**STATE, "current_velocity": [3.0, 0.0], "target_velocity": [0.0, 0.0]})
    assert data["phases"][0][0]["kind"] == "brake" and data["overshoot"][0] is True
    assert data["position_extrema"][0] == pytest.approx([0.0, 4.5])


def test_position_limits_422_names_the_axis(client) -> None:
    body = {**STATE, "current_velocity": [1.0, 0.0], "target_velocity": [0.0, 0.0]}
    inside = ok(client, {**body, "position_limits": {"min": [-1, -1], "max": [1.2, 2.0]}})
    assert max(inside["samples"]["position"][0]) <= 1.2
    entry = error(
        client,
        {
            **body,
            "target_position": [0.0, 2.0],
            "position_limits": {"min": [-1, -1], "max": [0.3, 2]},
        },
    )
    assert entry["type"] == "infeasible" and entry["loc"] == ["body", "position_limits", "max", 0]
    assert "axis 0" in entry["msg"] and "max[0] = 0.3 m" in entry["msg"]


@pytest.mark.parametrize(
    "extra, loc, words",
    [
        ({"target_velocity": [0.0, 2.0]}, ["target_velocity", 1], "exceeds max_velocity[1]"),
        ({"current_velocity": [1.0]}, ["current_velocity"], "has 1 values"),
        ({"n": 3.0}, ["n"], "n-period family"),
        ({"duration": 4.0}, ["duration"], "n-period family"),
        ({"compare_n": [2, 3]}, ["compare_n"], "n-period family"),
        ({"max_velocity": None}, ["max_velocity"], "needs max_velocity"),
        ({"position_limits": {"min": [0], "max": [1]}}, ["position_limits", "min"], "has 1 values"),
        ({"current_velocity": [1e4, 0]}, ["current_velocity", 0], "less than or equal to 1000"),
    ],
)
def test_bad_state_to_state_input_is_a_422_naming_the_field(client, extra, loc, words) -> None:
    body = {k: v for k, v in {**STATE, **extra}.items() if v is not None}
    entry = error(client, body)
    assert entry["loc"][1 : 1 + len(loc)] == loc, entry
    assert words in entry["msg"], entry["msg"]


JERK = {
    "current_position": [0.0, 0.0],
    "target_position": [2.0, -1.0],
    "current_velocity": [0.5, 0.0],
    "current_acceleration": [0.5, 0.0],
    "target_velocity": [0.0, -0.2],
    "max_velocity": 1.0,
    "max_acceleration": 1.0,
    "max_jerk": [2.0, 4.0],
    "synchronization": "time",
    "samples": 201,
}


def test_jerk_limited_plan_samples_the_jerk(client) -> None:
    data = ok(client, JERK)
    assert data["profile"] == "jerk-limited"
    jerk = data["samples"]["jerk"]
    assert len(jerk) == 2 and max(map(abs, jerk[0])) <= 2.0 and max(map(abs, jerk[1])) <= 4.0
    assert data["samples"]["acceleration"][0][0] == 0.5  # the start acceleration
    kinds = {ph["kind"] for axis in data["phases"] for ph in axis}
    assert "jerk" in kinds and {ph["limit"] for ph in data["phases"][0]} & {"jerk"}
    assert data["samples"]["position"][1][-1] == -1.0
    assert data["samples"]["velocity"][1][-1] == -0.2


@pytest.mark.parametrize(
    "extra, loc, words",
    [
        ({"max_jerk": 0.0}, ["max_jerk"], "greater than 0"),
        ({"max_jerk": -2.0}, ["max_jerk"], "greater than 0"),
        ({"max_jerk": [1.0, 2.0, 3.0]}, ["max_jerk"], "has 3 values"),
        ({"target_acceleration": [0.0, 2.0]}, ["target_acceleration", 1], "exceeds"),
        ({"max_jerk": None}, ["current_acceleration"], "needs max_jerk"),
    ],
)
def test_bad_jerk_input_is_a_422_naming_the_field(client, extra, loc, words) -> None:
    body = {k: v for k, v in {**JERK, **extra}.items() if v is not None}
    entry = error(client, body)
    assert entry["loc"][1 : 1 + len(loc)] == loc, entry
    assert words in entry["msg"], entry["msg"]


def test_waypoints_are_passed_and_reported(client) -> None:
    body = {
        "current_position": [0.0, 0.0],
        "target_position": [4.0, 0.0],
        "waypoints": [[1.0, 1.0], [2.0, 2.0], [3.0, 1.0]],
        "max_velocity": 1.0,
        "max_acceleration": 1.0,
        "synchronization": "time",
        "at_times": [1.5, 3.0, 4.5, 6.0],
    }
    data = ok(client, body)
    assert data["duration"] == 6.0 and data["profile"] == "state-to-state"
    assert [w["time"] for w in data["waypoints"]] == [1.5, 3.0, 4.5]
    assert [w["position"] for w in data["waypoints"]] == body["waypoints"]
    assert [w["velocity"] for w in data["waypoints"]] == [[1.0, 1.0], [0.0, 0.0], [1.0, -1.0]]
    assert data["samples"]["position"] == [[1.0, 2.0, 3.0, 4.0], [1.0, 2.0, 1.0, 0.0]]
    assert data["minimum_durations"] is None and data["blocked_intervals"] is None
    too_many = {**body, "waypoints": [[1.0, 1.0]] * 1001}
    entry = error(client, too_many)
    assert entry["loc"][:2] == ["body", "waypoints"] and "1000" in entry["msg"]
    entry = error(client, {**body, "waypoints": [[1.0]]})
    assert entry["loc"] == ["body", "waypoints", 0] and "has 1 values" in entry["msg"]
    entry = error(client, {**body, "synchronization": "none"})
    assert entry["loc"] == ["body", "synchronization"]
