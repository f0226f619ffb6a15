"""``POST /plan`` through ASGI: every mode, every sampling option, and every kind of bad input.

Bad input must give a 4xx in FastAPI's ``{"detail": [{"type", "loc", "msg"}]}`` shape whose
message names the field, never a 500.
"""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import HealthCheck, given
from hypothesis import settings as hsettings
from hypothesis import strategies as st

from schemas.plan import PlanResponse

PAPER = {"current_position": [0.0, 0.0], "target_position": [10.0, 4.0], "duration": 8.0, "n": 3.0}
LIMITS = {
    "current_position": [0.0, 0.0],
    "target_position": [44.0, 17.0],
    "max_velocity": [4.0, 1.0],
    "max_acceleration": 0.5,
}


def post(client, body: dict | str):
    if isinstance(body, str):
        return client.post("/plan", content=body, headers={"content-type": "application/json"})
    return client.post("/plan", json=body)


def ok(client, body) -> dict:
    r = post(client, body)
    assert r.status_code == 200, r.text
    data = r.json()
    PlanResponse.model_validate(data)  # the documented contract, field by field
    return data


def error(client, body, status: int = 422) -> dict:
    r = post(client, body)
    assert r.status_code == status, r.text
    detail = r.json()["detail"]
    assert isinstance(detail, list) and detail
    for entry in detail:
        assert {"type", "loc", "msg"} <= set(entry) and entry["loc"][0] == "body"
    return detail[0]


def test_paper_mode(client) -> None:
    data = ok(client, {**PAPER, "samples": 5})
    assert data["mode"] == "duration" and data["synchronization"] == "phase"
    assert data["duration"] == 8.0 and data["axis_durations"] == [8.0, 8.0]
    assert data["n"] == [3.0, 3.0]
    assert data["phase_times"] == [[8 / 3, 8 - 8 / 3]] * 2
    assert data["peak_velocity"] == pytest.approx([1.5 * 10 / 8, 1.5 * 4 / 8])
    assert data["peak_acceleration"] == pytest.approx([4.5 * 10 / 64, 4.5 * 4 / 64])
    samples = data["samples"]
    assert samples["time"] == [0.0, 2.0, 4.0, 6.0, 8.0]
    assert [len(axis) for axis in samples["position"]] == [5, 5]  # axis-major
    assert samples["position"][0][0] == 0.0 and samples["position"][0][-1] == 10.0
    assert samples["position"][1][2] == pytest.approx(2.0)  # the midpoint of a symmetric move
    assert samples["velocity"][0][-1] == 0.0
    assert data["alternatives"] is None
    assert "recording" in data and "recording_id" in data


def test_paper_mode_with_limits_violated_names_axis_limit_value_and_shortest(client) -> None:
    entry = error(client, {**PAPER, "max_velocity": [5.0, 0.5]})
    assert entry["type"] == "infeasible" and entry["loc"] == ["body", "duration"]
    msg = entry["msg"]
    # axis 1 peaks at 1.5·4/8 = 0.75 m/s; shortest for n = 3: 1.5·4/0.5 = 12 s
    assert "axis 1" in msg and "max_velocity[1] = 0.5" in msg and "0.75" in msg
    assert "shortest feasible duration" in msg and "12 s" in msg
    assert ok(client, {**PAPER, "duration": 12.0, "max_velocity": [5.0, 0.5]})["duration"] == 12


@pytest.mark.parametrize("sync", ["phase", "time", "none"])
def test_minimum_time_in_every_synchronization(client, sync) -> None:
    data = ok(client, {**LIMITS, "synchronization": sync})
    assert data["mode"] == "minimum_time" and data["synchronization"] == sync
    expected = {"phase": [17 + 88 / 17] * 2, "time": [19.0, 19.0], "none": [19.0, 19.0]}[sync]
    assert data["axis_durations"] == pytest.approx(expected)
    assert data["duration"] == pytest.approx(max(expected))
    for axis, vmax in enumerate([4.0, 1.0]):
        assert max(map(abs, data["samples"]["velocity"][axis])) <= vmax * (1 + 1e-9)
        assert max(map(abs, data["samples"]["acceleration"][axis])) <= 0.5 * (1 + 1e-9)
        assert data["samples"]["position"][axis][-1] == LIMITS["target_position"][axis]


def test_minimum_time_for_a_given_n_and_negative_moves(client) -> None:
    body = {
        "current_position": [5.0, 1.0],
        "target_position": [-5.0, 1.0],
        "max_velocity": 2.0,
        "max_acceleration": [1.0, 1.0],
        "n": 4.0,
        "synchronization": "none",
    }
    data = ok(client, body)
    # axis 0: max(4/3·10/2, 4·sqrt(10/3)) = 7.30 s; axis 1 does not move
    assert data["axis_durations"] == pytest.approx([4 * math.sqrt(10 / 3), 0.0])
    assert data["peak_velocity"][0] < 0 and data["peak_acceleration"][0] < 0
    assert data["peak_velocity"][1] == 0.0 and set(data["samples"]["position"][1]) == {1.0}


def test_stretch_to_a_duration(client) -> None:
    data = ok(client, {**LIMITS, "duration": 30.0, "synchronization": "time"})
    assert data["mode"] == "stretch" and data["axis_durations"] == [30.0, 30.0]
    assert data["n"] == pytest.approx([max(2.0, 30 / (30 - 11)), max(2.0, 30 / (30 - 17))])
    entry = error(client, {**LIMITS, "duration": 10.0})
    assert entry["type"] == "infeasible" and entry["loc"] == ["body", "duration"]
    assert f"{17 + 88 / 17:.12g} s" in entry["msg"]  # the shortest feasible duration (phase)


def test_compare_n_family(client) -> None:
    body = {
        "current_position": [0.0],
        "target_position": [1.0],
        "duration": 1.0,
        "n": 2.0,
        "compare_n": list(range(2, 11)),
    }
    data = ok(client, body)
    alternatives = data["alternatives"]
    assert [a["n"] for a in alternatives] == list(range(2, 11))
    for a in alternatives:
        n = a["n"]
        assert a["duration"] == 1.0 and a["within_limits"] is True
        assert a["peak_velocity"] == pytest.approx([n / (n - 1)])
        assert a["peak_acceleration"] == pytest.approx([n * n / (n - 1)])


def test_fig_13_pair_arrives_together(client) -> None:
    body = {"current_position": [0.0, 0.0], "target_position": [2.0, 5.0], "duration": 4.0,
            "n": 10.0, "compare_n": [2.0]}  # fmt: skip
    data = ok(client, body)
    assert data["samples"]["position"][0][-1] == 2.0 and data["samples"]["position"][1][-1] == 5.0
    assert data["alternatives"][0]["duration"] == data["duration"] == 4.0


def test_sampling_options(client) -> None:
    assert len(ok(client, PAPER)["samples"]["time"]) == 101  # the default
    assert ok(client, {**PAPER, "samples": 2})["samples"]["time"] == [0.0, 8.0]
    grid = ok(client, {**PAPER, "sample_period": 3.0})["samples"]["time"]
    assert grid == [0.0, 3.0, 6.0, 8.0]
    at = ok(client, {**PAPER, "at_times": [4.0, 0.0, 100.0]})["samples"]
    assert at["time"] == [4.0, 0.0, 100.0]
    assert [p[2] for p in at["position"]] == [10.0, 4.0]  # past the arrival: the target
    assert [v[2] for v in at["velocity"]] == [0.0, 0.0]


@pytest.mark.parametrize(
    ("body", "field", "words"),
    [
        ({"duration": 8.0}, "n", "duration needs n"),
        ({"n": 3.0}, "duration", "n needs duration"),
        ({"max_velocity": 1.0}, "max_acceleration", "go together"),
        ({"max_acceleration": 1.0, "duration": 3.0}, "max_velocity", "go together"),
        (
            {"max_velocity": 1.0, "max_acceleration": 1.0, "samples": 3, "sample_period": 1.0},
            "sample_period",
            "at most one of samples, sample_period and at_times",
        ),
        ({"max_velocity": [1.0, 2.0, 3.0], "max_acceleration": 1.0}, "max_velocity", "3 values"),
    ],
)
def test_bad_combinations_say_which_fields_go_together(client, body, field, words) -> None:
    entry = error(client, {"current_position": [0.0, 0.0], "target_position": [1.0, 2.0], **body})
    assert entry["type"] == "invalid_input" and entry["loc"] == ["body", field]
    assert words in entry["msg"]


def test_no_mode_at_all(client) -> None:
    entry = error(client, {"current_position": [0.0], "target_position": [1.0]})
    assert "give duration and n" in entry["msg"] and entry["loc"] == ["body"]


@pytest.mark.parametrize(
    ("raw", "field"),
    [
        (
            '{"current_position": [NaN], "target_position": [1], "duration": 1, "n": 2}',
            "current_position",
        ),
        (
            '{"current_position": [0], "target_position": [1e309], "duration": 1, "n": 2}',
            "target_position",
        ),
        (
            '{"current_position": [0], "target_position": [1], "duration": Infinity, "n": 2}',
            "duration",
        ),
        ('{"current_position": [0], "target_position": [1], "duration": 1, "n": NaN}', "n"),
        (
            '{"current_position": [0], "target_position": [1], "max_velocity": -Infinity, '
            '"max_acceleration": 1}',
            "max_velocity",
        ),
        (
            '{"current_position": [0], "target_position": [1], "duration": 1, "n": 2, '
            '"at_times": [0, NaN]}',
            "at_times",
        ),
        (
            '{"current_position": [0], "target_position": [1], "duration": 1, "n": 2, '
            '"sample_period": 1e309}',
            "sample_period",
        ),
    ],
)
def test_non_finite_numbers_are_422_not_500(client, raw, field) -> None:
    entry = error(client, raw)
    assert entry["loc"][1] == field and field in entry["msg"]
    json.dumps(entry)  # the echoed input is encodable


def test_17_axes(client) -> None:
    entry = error(client, {"current_position": [0.0] * 17, "target_position": [1.0] * 17,
                           "duration": 1.0, "n": 2.0})  # fmt: skip
    assert entry["loc"][:2] == ["body", "current_position"] and "16" in entry["msg"]


def test_mismatched_lengths_name_both_fields(client) -> None:
    entry = error(client, {"current_position": [0.0, 0.0], "target_position": [1.0],
                           "duration": 1.0, "n": 2.0})  # fmt: skip
    assert "current_position" in entry["msg"] and "target_position" in entry["msg"]
    assert "2 axes" in entry["msg"] and "1" in entry["msg"]


@pytest.mark.parametrize(
    ("sampling", "field"),
    [
        ({"samples": 500_001}, "samples"),  # x 2 axes > 1,000,000
        ({"samples": 1_000_001}, "samples"),  # over the schema bound alone
        ({"sample_period": 1e-9}, "sample_period"),  # 8e9 samples: refused before allocating
        ({"sample_period": 5e-324}, "sample_period"),
    ],
)
def test_too_many_samples(client, sampling, field) -> None:
    entry = error(client, {**PAPER, **sampling})
    assert entry["loc"] == ["body", field]
    assert field in entry["msg"] and ("1,000,000" in entry["msg"] or "1000000" in entry["msg"])


def test_too_many_explicit_times(client) -> None:
    body = {"current_position": [0.0] * 16, "target_position": [1.0] * 16, "duration": 1.0,
            "n": 2.0, "at_times": [0.5] * 62_501}  # 62,501 x 16 > 1,000,000  # fmt: skip
    entry = error(client, body)
    assert entry["loc"] == ["body", "at_times"] and "1,000,000" in entry["msg"]


@pytest.mark.parametrize(
    "patch",
    [
        {"n": True},
        {"duration": True},
        {"samples": True},
        {"current_position": [True, 0.0]},
        {"max_velocity": True},
        {"samples": 2.5},
        {"samples": "10"},
        {"n": "3"},
        {"synchronization": "fast"},
        {"duration": 0.0},
        {"duration": -1.0},
        {"n": 1.0},
        {"n": 2e6},
        {"max_velocity": 0.0},
        {"max_acceleration": -1.0},
        {"max_velocity": []},
        {"target_position": [2e6, 0.0]},
        {"at_times": [-1.0]},
        {"at_times": []},
        {"compare_n": [1.5]},
        {"compare_n": [3.0] * 101},
        {"current_position": []},
    ],
)
def test_bad_fields_are_422_naming_the_field(client, patch) -> None:
    body = {**PAPER, **patch}
    if "max_velocity" in patch or "max_acceleration" in patch:
        body = {**LIMITS, **patch}
    entry = error(client, body)
    name = next(iter(patch))
    assert entry["loc"][1] == name and name in entry["msg"]


def test_malformed_json(client) -> None:
    entry = error(client, '{"current_position": [0], ')
    assert "JSON" in entry["msg"]


def test_slow_limits_that_would_overflow_are_422(client) -> None:
    for target, vmax in ((1e-300, 1e-306), (5e-324, 1e-3)):
        entry = error(client, {"current_position": [0.0], "target_position": [target],
                               "max_velocity": vmax, "max_acceleration": 1e4})  # fmt: skip
        assert entry["type"] == "invalid_input" and "double precision" in entry["msg"]
    entry = error(client, {"current_position": [0.0], "target_position": [1e6],
                           "max_velocity": 5e-324, "max_acceleration": 1e4})  # fmt: skip
    assert entry["loc"][1] == "max_velocity"


# Any combination of fields with awkward but schema-valid numbers: 200 or 422, never a 500.
awkward = st.sampled_from([5e-324, 1e-300, 1e-9, 0.5, 1.0, 2.0, 3.7, 1e3, 1e4, 1e6])
signed = st.builds(lambda x, s: x * s, awkward, st.sampled_from([1.0, -1.0])) | st.just(0.0)


@st.composite
def plan_bodies(draw):
    m = draw(st.integers(1, 3))
    body = {
        "current_position": draw(st.lists(signed, min_size=m, max_size=m)),
        "target_position": draw(st.lists(signed, min_size=m, max_size=m)),
    }
    for name, values in [
        ("duration", awkward),
        ("n", st.sampled_from([2.0, 2.0000001, 3.0, 1e3, 1e6])),
        ("max_velocity", awkward | st.lists(awkward, min_size=m, max_size=m)),
        ("max_acceleration", awkward | st.lists(awkward, min_size=m, max_size=m)),
        ("synchronization", st.sampled_from(["phase", "time", "none"])),
        ("samples", st.integers(2, 50)),
        ("sample_period", awkward),
        ("at_times", st.lists(awkward | st.just(0.0), min_size=1, max_size=4)),
        ("compare_n", st.lists(st.sampled_from([2.0, 3.0, 1e6]), min_size=1, max_size=3)),
    ]:
        if draw(st.booleans()):
            body[name] = draw(values)
    return body


@hsettings(max_examples=150, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(body=plan_bodies())
def test_awkward_bodies_never_500(client, body) -> None:
    r = post(client, body)
    assert r.status_code in (200, 422), (body, r.text)
    if r.status_code == 200:
        data = r.json()
        PlanResponse.model_validate(data)
        assert all(math.isfinite(x) for x in data["samples"]["time"])
    else:
        assert r.json()["detail"][0]["msg"]
