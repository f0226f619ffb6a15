"""``POST /cycle-time`` with the planner's fields of SPEC §16: round trips and every 422."""

from __future__ import annotations

import json

import pytest

from schemas.cycle_time import CycleTimeResponse
from service.endpoints import ENDPOINTS

BASE = {
    "rack": {"length": 100.0, "height": 30.0},
    "max_velocity": {"horizontal": 3.0, "vertical": 1.0},
}
ACC = {**BASE, "max_acceleration": {"horizontal": 0.5, "vertical": 0.5}, "load_unload_time": 10}
ABC = [
    {"name": "A", "space_share": 0.2, "request_share": 0.8},
    {"name": "B", "space_share": 0.3, "request_share": 0.15},
    {"name": "C", "space_share": 0.5, "request_share": 0.05},
]


def post(client, body):
    return client.post("/cycle-time", json=body)


def test_defaults_keep_the_golden_values_and_add_the_new_fields(client):
    out = post(client, BASE).json()
    assert set(out) == set(CycleTimeResponse.model_fields)
    assert out["Q"] == pytest.approx(0.9)
    assert out["single_command"] == pytest.approx(42.333, abs=5e-4)
    assert out["dual_command"] == pytest.approx(57.134, abs=5e-4)
    assert out["storage"] == "random" and out["percentiles"] is None
    assert out["classes"] == [] and out["queue"] is None
    assert out["dwell"]["dwell_point"] == "io" and out["dwell"]["location"] == [0.0, 0.0]
    # the single cycle by quadrature, the closed form above: equal to rounding
    assert out["dwell"]["retrieval_response"] == pytest.approx(out["single_command"], rel=1e-13)


def test_everything_at_once(client):
    body = {
        **ACC,
        "percentiles": [95, 50],
        "storage": "class",
        "classes": ABC,
        "dwell_point": "midpoint",
        "arrival_rate": 40,
        "storage_share": 0.4,
    }
    r = post(client, body)
    assert r.status_code == 200, r.text
    out = r.json()
    random = post(client, ACC).json()
    assert out["storage"] == "class"
    assert out["single_command"] < random["single_command"]  # ABC slotting gains
    assert out["throughput_per_hour"]["single"] == pytest.approx(3600 / out["single_command"])
    single, dual = out["percentiles"]["single"], out["percentiles"]["dual"]
    assert len(single) == len(dual) == 2 and single[0] > single[1] and dual[0] > dual[1]
    assert [c["name"] for c in out["classes"]] == ["A", "B", "C"]
    a = out["classes"][0]
    assert a["zone"]["inner_time"] == 0.0 and a["zone"]["outline"][0] == [
        a["zone"]["outer_corner"][0],
        0.0,
    ]
    assert a["single_command"] < out["classes"][2]["single_command"]
    assert a["throughput_per_hour"]["dual"] == pytest.approx(3600 / a["dual_command"])
    assert out["dwell"]["location"] == [50.0, 15.0]
    q = out["queue"]
    assert q["arrival_rate"] == 40 and q["storage_share"] == 0.4 and not q["saturated"]
    assert q["mean_response"] == pytest.approx(q["mean_wait"] + out["single_command"])
    assert len(q["response_curve"]) == 20
    assert q["response_curve"][-1]["rate"] == pytest.approx(0.95 * q["max_rate"])
    assert q["doubling_rate"] < q["max_rate"]


def test_turnover_and_interleave(client):
    body = {
        **BASE,
        "storage": "turnover",
        "turnover_skew": 0.139,
        "arrival_rate": 60,
        "interleave": True,
    }
    out = post(client, body).json()
    assert out["storage"] == "turnover" and out["classes"] == []
    assert out["single_command"] < post(client, BASE).json()["single_command"]
    assert out["queue"]["interleave"] is True and out["queue"]["doubling_rate"] is None
    assert out["queue"]["mean_wait"] > 0


def test_saturation_is_an_answer_not_an_error(client):
    r = post(client, {**BASE, "arrival_rate": 1000})
    assert r.status_code == 200, r.text
    q = r.json()["queue"]
    assert q["saturated"] is True and q["utilisation"] > 1
    assert q["mean_wait"] is None and q["mean_response"] is None
    assert q["max_rate"] == pytest.approx(3600 / r.json()["single_command"])


def test_warehouse_with_percentiles(client):
    r = post(client, {"warehouse": True, "percentiles": [50], "dwell_point": "last"})
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["model"] == "acceleration-aware" and len(out["percentiles"]["dual"]) == 1
    assert out["dwell"]["location"] is None


@pytest.mark.parametrize(
    "patch, loc, words",
    [
        ({"percentiles": [0]}, ["body", "percentiles", 0], "greater than 0"),
        ({"percentiles": [50, 100]}, ["body", "percentiles", 1], "less than 100"),
        ({"percentiles": [True]}, ["body", "percentiles", 0], "valid number"),
        ({"storage": "abc"}, ["body", "storage"], "'random', 'class' or 'turnover'"),
        ({"classes": ABC}, ["body", "classes"], "storage is 'random'"),
        ({"storage": "class"}, ["body", "classes"], "needs classes"),
        ({"storage": "class", "classes": []}, ["body", "classes"], "needs classes"),
        (
            {"storage": "class", "classes": [{**ABC[0], "space_share": 0.25}, *ABC[1:]]},
            ["body", "classes"],
            "space_shares sum to 1.05",
        ),
        (
            {"storage": "class", "classes": [{**ABC[0], "request_share": 0.7}, *ABC[1:]]},
            ["body", "classes"],
            "request_shares sum to 0.9",
        ),
        (
            {
                "storage": "class",
                "classes": [
                    {"name": "A", "space_share": 1.0, "request_share": 0.9},
                    {"name": "Z", "space_share": 0.0, "request_share": 0.1},
                ],
            },
            ["body", "classes", 1, "space_share"],
            "space_share = 0.0 with request_share = 0.1",
        ),
        (
            {
                "storage": "class",
                "classes": [{"name": "A", "space_share": 1.2, "request_share": 1}],
            },
            ["body", "classes", 0, "space_share"],
            "less than or equal to 1",
        ),
        ({"storage": "turnover"}, ["body", "turnover_skew"], "needs turnover_skew"),
        ({"turnover_skew": 0.3}, ["body", "turnover_skew"], "storage is 'random'"),
        ({"storage": "turnover", "turnover_skew": 0.01}, ["body", "turnover_skew"], "[0.02, 1]"),
        (
            {"storage": "turnover", "turnover_skew": 1.5},
            ["body", "turnover_skew"],
            "less than or equal to 1",
        ),
        ({"dwell_point": "corner"}, ["body", "dwell_point"], "'io', 'midpoint' or 'last'"),
        ({"arrival_rate": 0}, ["body", "arrival_rate"], "greater than 0"),
        ({"arrival_rate": 2e6}, ["body", "arrival_rate"], "less than or equal to 1000000"),
        ({"storage_share": -0.1}, ["body", "storage_share"], "greater than or equal to 0"),
        ({"interleave": True}, ["body", "interleave"], "needs arrival_rate"),
        ({"interleave": 1}, ["body", "interleave"], "valid boolean"),
    ],
)
def test_bad_input_is_a_422_naming_field_value_and_bound(client, patch, loc, words):
    r = post(client, {**BASE, **patch})
    assert r.status_code == 422, r.text
    (err,) = r.json()["detail"]
    assert err["loc"] == loc
    assert words in err["msg"], err["msg"]


@pytest.mark.parametrize("field", ["percentiles", "arrival_rate", "turnover_skew"])
def test_non_finite_numbers_are_422_not_500(client, field):
    value = "[NaN]" if field == "percentiles" else "Infinity"
    extra = ', "storage": "turnover"' if field == "turnover_skew" else ""
    text = (
        '{"rack": {"length": 100, "height": 30}, "max_velocity": {"horizontal": 3, '
        f'"vertical": 1}}, "{field}": {value}{extra}}}'
    )
    r = client.post("/cycle-time", content=text, headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"][:2] == ["body", field]


def test_responses_recorded_before_these_fields_still_parse(client):
    """The recording store reads responses back with the wire model (service.endpoints)."""
    new = post(client, BASE).json()
    old = {
        k: v
        for k, v in new.items()
        if k
        not in {"storage", "percentiles", "classes", "dwell", "queue", "recording_id", "recording"}
    }
    parsed = ENDPOINTS["cycle-time"].parse_response(json.dumps(old).encode())
    assert parsed.storage == "random" and parsed.classes == [] and parsed.dwell is None
    assert parsed.single_command == new["single_command"]
