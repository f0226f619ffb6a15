"""``POST /cycle-time`` over ASGI: every field, SI values, and every kind of bad input."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from schemas.cycle_time import CycleTimeResponse

BASE = {
    "rack": {"length": 100.0, "height": 30.0},
    "max_velocity": {"horizontal": 3.0, "vertical": 1.0},
}


def post(client, body):
    return client.post("/cycle-time", json=body)


def post_raw(client, text: str):
    return client.post("/cycle-time", content=text, headers={"content-type": "application/json"})


def test_constant_velocity_golden_values(client):
    r = post(client, BASE)
    assert r.status_code == 200, r.text
    body = r.json()
    expected = set(CycleTimeResponse.model_fields)
    assert set(body) == expected
    assert body["rack"] == {"length": 100.0, "height": 30.0}
    assert body["load_unload_time"] == 0.0
    assert body["model"] == "constant-velocity"
    assert body["Q"] == pytest.approx(0.9)
    assert body["T"] == pytest.approx(100 / 3)
    assert body["single_command"] == pytest.approx(42.3333, abs=1e-3)
    assert body["dual_command"] == pytest.approx(57.1344, abs=1e-3)
    assert body["throughput_per_hour"]["single"] == pytest.approx(3600 / 42.33333, rel=1e-5)
    assert body["fem_9851"]["p1"] == pytest.approx([20.0, 20.0])
    assert body["fem_9851"]["p2"] == pytest.approx([200 / 3, 6.0])
    assert body["jobs"] == [] and body["jobs_total_time"] == 0.0


def test_acceleration_and_jobs(client):
    body = {
        **BASE,
        "max_acceleration": {"horizontal": 0.5, "vertical": 0.5},
        "load_unload_time": 10,
        "jobs": [
            {"kind": "single", "location": [40, 12]},
            {"kind": "dual", "store": [20.0, 20.0], "retrieve": [66.0, 6.0]},
        ],
    }
    r = post(client, body)
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["model"] == "acceleration-aware"
    assert out["single_command"] == pytest.approx(51.14 + 20, abs=0.01)
    assert [j["index"] for j in out["jobs"]] == [0, 1]
    assert out["jobs"][0]["travel_time"] == pytest.approx(2 * (40 / 3 + 6))
    assert out["jobs"][1]["cycle_time"] == pytest.approx(22 + 64 / 3 + 28 + 40)
    assert out["jobs_total_time"] == pytest.approx(sum(j["cycle_time"] for j in out["jobs"]))


def with_(path, value, base=BASE):
    body = copy.deepcopy(base)
    node = body
    for key in path[:-1]:
        node = node.setdefault(key, {})
    node[path[-1]] = value
    return body


@pytest.mark.parametrize(
    "path, value, bound",
    [
        (("rack", "length"), 0, "greater than 0"),
        (("rack", "length"), -5.0, "greater than 0"),
        (("rack", "height"), 2e6, "less than or equal to 1000000"),
        (("max_velocity", "horizontal"), 0.0, "greater than 0"),
        (("max_velocity", "vertical"), 1e4, "less than or equal to 1000"),
        (("max_velocity", "vertical"), True, "valid number"),
        (("max_velocity", "vertical"), "1", "valid number"),
        (("max_acceleration",), {"horizontal": 0.5, "vertical": -1}, "greater than 0"),
        (("load_unload_time",), -1, "greater than or equal to 0"),
        (("load_unload_time",), 1e7, "less than or equal to 1000000"),
    ],
)
def test_bad_numbers_name_field_value_and_bound(client, path, value, bound):
    r = post(client, with_(path, value))
    assert r.status_code == 422, r.text
    (err,) = r.json()["detail"]
    assert err["loc"][: len(path) + 1] == ["body", *path]
    assert bound in err["msg"]
    assert path[-1] in err["msg"]


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e309"])
def test_non_finite_numbers_are_422_not_500(client, literal):
    text = (
        '{"rack": {"length": %s, "height": 30}, "max_velocity": {"horizontal": 3, "vertical": 1}}'
    )
    r = post_raw(client, text % literal)
    assert r.status_code == 422, r.text
    (err,) = r.json()["detail"]
    assert err["loc"] == ["body", "rack", "length"]
    assert "finite" in err["msg"]


def test_job_outside_the_rack_names_job_and_coordinate(client):
    body = {
        **BASE,
        "jobs": [
            {"kind": "single", "location": [1, 1]},
            {"kind": "dual", "store": [1, 1], "retrieve": [101, 1]},
        ],
    }
    r = post(client, body)
    assert r.status_code == 422
    (err,) = r.json()["detail"]
    assert err["type"] == "invalid_input"
    assert err["loc"] == ["body", "jobs", 1, "retrieve", 0]
    assert "101" in err["msg"] and "100" in err["msg"]


@pytest.mark.parametrize(
    "job",
    [
        {"kind": "triple", "location": [1, 1]},
        {"kind": "single"},
        {"kind": "single", "location": [1, 2, 3]},
        {"kind": "single", "location": [1, True]},
        {"kind": "dual", "store": [1, 1]},
        {"location": [1, 1]},
    ],
)
def test_malformed_jobs(client, job):
    r = post(client, {**BASE, "jobs": [job]})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][:3] == ["body", "jobs", 0]


def test_too_many_jobs(client):
    r = post(client, {**BASE, "jobs": [{"kind": "single", "location": [1, 1]}] * 10_001})
    assert r.status_code == 422
    assert "10000" in r.json()["detail"][0]["msg"]


def test_unknown_and_missing_fields(client):
    r = post(client, {**BASE, "rack_length": 3})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "rack_length"]
    r = post(client, {"rack": BASE["rack"]})
    assert r.status_code == 422
    assert "max_velocity" in r.json()["detail"][0]["msg"]


@pytest.mark.parametrize("text", ["{bad", "", "[]", "null", '"x"', "3"])
def test_malformed_json_and_wrong_top_level(client, text):
    r = post_raw(client, text)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["msg"]


def test_job_paths_go_from_io_and_back(client):
    body = {**BASE, "jobs": [{"kind": "dual", "store": [20, 20], "retrieve": [66, 6]}]}
    (job,) = post(client, body).json()["jobs"]
    assert job["path"] == [[0.0, 0.0], [20.0, 20.0], [66.0, 6.0], [0.0, 0.0]]


def test_warehouse_uses_the_configured_rack_crane_and_locations(client):
    wh = client.get("/warehouse").json()
    cfg = wh["config"]
    r = post(
        client,
        {
            "warehouse": True,
            "jobs": [{"kind": "single", "location": {"bay": 12, "level": 5, "side": "left"}}],
        },
    )
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["rack"] == {
        "length": cfg["bays"] * cfg["bay_width"],
        "height": cfg["levels"] * cfg["level_height"],
    }
    assert out["load_unload_time"] == cfg["crane"]["load_unload_time"]
    assert out["model"] == "acceleration-aware"
    # the same question asked with explicit numbers gives the same answer
    crane = cfg["crane"]
    x, z = (12 + 0.5) * cfg["bay_width"], 5 * cfg["level_height"]
    explicit = post(
        client,
        {
            "rack": out["rack"],
            "max_velocity": {
                "horizontal": crane["travel"]["max_velocity"],
                "vertical": crane["lift"]["max_velocity"],
            },
            "max_acceleration": {
                "horizontal": crane["travel"]["max_acceleration"],
                "vertical": crane["lift"]["max_acceleration"],
            },
            "load_unload_time": crane["load_unload_time"],
            "jobs": [{"kind": "single", "location": [x, z]}],
        },
    ).json()
    for key in ("single_command", "dual_command", "jobs_total_time"):
        assert out[key] == pytest.approx(explicit[key], rel=1e-12)
    assert np.allclose(out["jobs"][0]["path"], explicit["jobs"][0]["path"])


@pytest.mark.parametrize(
    "body, loc, words",
    [
        (
            {"warehouse": True, "jobs": [{"kind": "single", "location": {"bay": 99, "level": 0}}]},
            ["body", "jobs", 0, "location", "bay"],
            "bay = 99",
        ),
        (
            {
                "warehouse": True,
                "jobs": [
                    {
                        "kind": "dual",
                        "store": {"bay": 1, "level": 1},
                        "retrieve": {"bay": 1, "level": 40},
                    }
                ],
            },
            ["body", "jobs", 0, "retrieve", "level"],
            "level = 40",
        ),
        (
            {**BASE, "jobs": [{"kind": "single", "location": {"bay": 1, "level": 1}}]},
            ["body", "jobs", 0, "location"],
            "warehouse: true",
        ),
        ({**BASE, "warehouse": True}, ["body"], "do not also give rack, max_velocity"),
    ],
)
def test_warehouse_errors(client, body, loc, words):
    r = post(client, body)
    assert r.status_code == 422, r.text
    (err,) = r.json()["detail"]
    assert err["loc"] == loc
    assert words in err["msg"]


@pytest.mark.parametrize(
    "patch",
    [
        {"max_acceleration": {"horizontal": 0.5, "vertical": 5e-324}},
        {"rack": {"length": 1e-320, "height": 1e-320}},
        {"max_velocity": {"horizontal": 5e-324, "vertical": 1.0}},
    ],
)
def test_limits_whose_figures_overflow_are_422(client, patch):
    r = post(client, {**BASE, **patch})
    assert r.status_code == 422, r.text
    assert "check their units" in r.json()["detail"][0]["msg"]


def test_response_states_the_limits_used(client):
    out = post(client, BASE).json()
    assert out["max_velocity"] == BASE["max_velocity"] and out["max_acceleration"] is None
    wh = client.get("/warehouse").json()["config"]["crane"]
    out = post(client, {"warehouse": True}).json()
    assert out["max_velocity"] == {
        "horizontal": wh["travel"]["max_velocity"],
        "vertical": wh["lift"]["max_velocity"],
    }
    assert out["max_acceleration"] == {
        "horizontal": wh["travel"]["max_acceleration"],
        "vertical": wh["lift"]["max_acceleration"],
    }


@pytest.mark.parametrize("acceleration", [None, {"horizontal": 0.5, "vertical": 0.5}])
def test_a_plain_request_skips_the_analytics_and_answers_as_they_would(client, acceleration):
    """Without any SPEC §16 field the route answers from the means alone; the same rack asked
    through the analytics (one class holding everything: random storage) agrees."""
    body = {"rack": {"length": 100, "height": 30}, "load_unload_time": 10,
            "max_velocity": {"horizontal": 3, "vertical": 1}}  # fmt: skip
    if acceleration:
        body["max_acceleration"] = acceleration
    plain = client.post("/cycle-time", json=body).json()
    one = {"name": "all", "space_share": 1.0, "request_share": 1.0}
    full = client.post("/cycle-time", json={**body, "storage": "class", "classes": [one]}).json()
    assert plain["storage"] == "random" and plain["classes"] == [] and plain["queue"] is None
    assert plain["dwell"]["location"] == [0.0, 0.0] == full["dwell"]["location"]
    assert plain["dwell"]["retrieval_response"] == pytest.approx(
        full["dwell"]["retrieval_response"], rel=1e-9
    )
    for key in ("single_command", "dual_command", "expected_one_way", "travel_between"):
        assert plain[key] == pytest.approx(full[key], rel=1e-9), key
