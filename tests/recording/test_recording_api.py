"""Recordings over HTTP: listing, fetching, path safety, and faults that never fail a request."""

from __future__ import annotations

import threading
import time
from datetime import UTC, datetime, timedelta

import pytest

from service.recording import render as recording
from service.settings import Settings
from tests.recording import rrd

CYCLE = {
    "rack": {"length": 60.0, "height": 20.0},
    "max_velocity": {"horizontal": 2.0, "vertical": 0.8},
}
PLAN = {"current_position": [0.0], "target_position": [1.0], "duration": 1.0, "n": 3.0}


def post(client, endpoint: str, body: dict) -> dict:
    r = client.post(f"/{endpoint}", json=body)
    assert r.status_code == 200, r.text
    return r


def metric(client, name: str, **labels) -> float:
    return client.app.state.metrics.registry.get_sample_value(name, labels) or 0.0


def test_list_newest_first_with_filters_and_pages(client):
    ids = []
    for k in range(7):
        endpoint, body = ("plan", PLAN) if k % 3 == 0 else ("cycle-time", CYCLE)
        ids.append((endpoint, post(client, endpoint, body).json()["recording_id"]))
        time.sleep(0.002)
    assert client.app.state.recorder.wait_idle(30)

    everything = client.get("/recordings").json()
    assert everything["count"] == 7 and everything["next_cursor"] is None
    assert [i["id"] for i in everything["items"]] == [rid for _, rid in reversed(ids)]
    item = everything["items"][0]
    assert (
        item["status"] == "kept" and item["size"] > 0 and item["url"] == f"/recordings/{item['id']}"
    )
    assert datetime.fromisoformat(item["created"]).tzinfo is not None

    plans = client.get("/recordings", params={"endpoint": "plan"}).json()
    assert [i["id"] for i in plans["items"]] == [r for e, r in reversed(ids) if e == "plan"]
    assert plans["count"] == 3

    seen, cursor = [], None
    while True:
        params = {"limit": 2} | ({"cursor": cursor} if cursor else {})
        page = client.get("/recordings", params=params).json()
        seen += [i["id"] for i in page["items"]]
        cursor = page["next_cursor"]
        if cursor is None:
            break
    assert seen == [r for _, r in reversed(ids)]

    created = [datetime.fromisoformat(i["created"]) for i in everything["items"]]
    middle = created[3]
    newer = client.get("/recordings", params={"since": middle.isoformat()}).json()
    assert [i["id"] for i in newer["items"]] == [i["id"] for i in everything["items"][:4]]
    older = client.get("/recordings", params={"until": middle.isoformat()}).json()
    assert [i["id"] for i in older["items"]] == [i["id"] for i in everything["items"][4:]]
    future = (datetime.now(UTC) + timedelta(days=1)).isoformat()
    assert client.get("/recordings", params={"since": future}).json()["items"] == []


def test_get_recording_file_pending_and_unknown(make_client, settings, monkeypatch):
    with make_client(settings.model_copy(update={"recording_writer": "thread"})) as client:
        _file_pending_unknown(client, monkeypatch)


def _file_pending_unknown(client, monkeypatch):
    out = post(client, "cycle-time", CYCLE).json()
    assert client.app.state.recorder.wait_idle(30)
    r = client.get(f"/recordings/{out['recording_id']}")
    assert r.status_code == 200
    assert r.headers["content-type"] == "application/octet-stream"
    assert f'filename="{out["recording_id"]}.rrd"' in r.headers["content-disposition"]
    _, path = client.app.state.recorder.lookup(out["recording_id"])
    assert r.content == path.read_bytes()

    gate = threading.Event()
    real = recording.begin

    def held(*args, **kwargs):
        gate.wait(10)
        return real(*args, **kwargs)

    monkeypatch.setattr(recording, "begin", held)
    pending = post(client, "cycle-time", CYCLE).json()["recording_id"]
    r = client.get(f"/recordings/{pending}")
    assert r.status_code == 202
    assert r.json()["status"] == "pending" and r.json()["id"] == pending
    gate.set()
    assert client.app.state.recorder.wait_idle(30)
    assert client.get(f"/recordings/{pending}").status_code == 200

    r = client.get("/recordings/" + "0" * 32)
    assert r.status_code == 404
    assert r.json()["detail"][0]["type"] == "not_found"


@pytest.mark.parametrize(
    "attempt",
    [
        "../../../etc/passwd",
        "..%2F..%2F..%2Fetc%2Fpasswd",
        "%2e%2e%2f%2e%2e%2fetc%2fpasswd",
        "..",
        "%2e%2e",
        "/etc/passwd",
        "%2Fetc%2Fpasswd",
        "0123456789abcdef0123456789abcdef.rrd",
        "0123456789ABCDEF0123456789ABCDEF",
        "0123456789abcdef0123456789abcde",
        "0123456789abcdef0123456789abcdef0",
        ".spool",
        "%00",
        "0123456789abcdef0123456789abcdef%00",
        "index.jsonl",
    ],
)
def test_path_safety(client, attempt):
    r = client.get(f"/recordings/{attempt}")
    assert r.status_code in (404, 422), (attempt, r.status_code)
    assert r.headers["content-type"].startswith("application/json")


def test_only_catalogued_files_are_served(client, recordings_dir):
    """A file that looks like a recording but was never recorded is not served."""
    out = post(client, "cycle-time", CYCLE).json()
    assert client.app.state.recorder.wait_idle(30)
    _, path = client.app.state.recorder.lookup(out["recording_id"])
    stranger = "f" * 32
    (path.parent / f"{stranger}.rrd").write_bytes(b"planted")
    (recordings_dir.parent / f"{'e' * 32}.rrd").write_bytes(b"outside")
    assert client.get(f"/recordings/{stranger}").status_code == 404
    assert client.get(f"/recordings/{'e' * 32}").status_code == 404


def test_a_broken_writer_never_fails_a_request(make_client, settings, monkeypatch):
    with make_client(settings.model_copy(update={"recording_writer": "thread"})) as client:
        _broken_writer(client, monkeypatch)


def _broken_writer(client, monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("rerun exploded")

    monkeypatch.setattr(recording, "begin", broken)
    recorder = client.app.state.recorder
    first = post(client, "cycle-time", CYCLE)
    assert first.json()["recording"] == "kept"
    deadline = time.monotonic() + 15
    while recorder.ready()[0] and time.monotonic() < deadline:
        time.sleep(0.02)

    r = post(client, "cycle-time", CYCLE)
    assert r.json()["recording"] == "failed" and r.json()["recording_id"] is None
    assert "x-recording-id" not in r.headers
    assert r.json()["single_command"] == first.json()["single_command"]
    ready = client.get("/ready")
    assert ready.status_code == 503 and "rerun exploded" in ready.json()["recorder"]
    assert metric(client, "asrs_recordings_failed_total", endpoint="cycle-time", stage="recorder")
    text = client.get("/metrics").text
    assert 'asrs_recordings_failed_total{endpoint="cycle-time",stage="recorder"} 1.0' in text
    assert "asrs_recorder_healthy 0.0" in text


def test_an_unusable_recordings_dir_never_fails_a_request(make_client, tmp_path):
    blocker = tmp_path / "not-a-dir"
    blocker.write_text("x")
    settings = Settings(recordings_dir=blocker / "rec", warmup=False, api_key=None)
    with make_client(settings) as client:
        r = post(client, "cycle-time", CYCLE)
        assert r.json()["recording"] == "failed" and r.json()["recording_id"] is None
        assert client.get("/ready").status_code == 503
        assert client.get("/recordings").json()["items"] == []


def test_recording_disabled(make_client, tmp_path):
    settings = Settings(
        recordings_dir=tmp_path / "rec", recording_enabled=False, warmup=False, api_key=None
    )
    with make_client(settings) as client:
        r = post(client, "cycle-time", CYCLE)
        assert r.json()["recording"] == "disabled" and r.json()["recording_id"] is None
        assert "x-recording-id" not in r.headers
        assert client.get("/ready").json()["recorder"] == "disabled"


def test_recordings_survive_an_app_restart(make_client, settings):
    with make_client(settings) as client:
        rid = post(client, "cycle-time", CYCLE).json()["recording_id"]
    with make_client(settings) as client:  # the lifespan drained the first app's writer
        listing = client.get("/recordings").json()
        assert [i["id"] for i in listing["items"]] == [rid]
        assert listing["items"][0]["endpoint"] == "cycle-time"
        r = client.get(f"/recordings/{rid}")
        assert r.status_code == 200
    path = settings.recordings_dir / listing["items"][0]["created"][:10] / f"{rid}.rrd"
    assert rrd.read(path).complete


def test_metrics_count_requests_and_recordings(client):
    post(client, "cycle-time", CYCLE)
    assert client.app.state.recorder.wait_idle(30)
    text = client.get("/metrics").text
    assert 'asrs_http_requests_total{method="POST",route="/cycle-time",status="200"} 1.0' in text
    assert 'asrs_recordings_written_total{endpoint="cycle-time"} 1.0' in text
    assert "asrs_recording_bytes_total" in text and "asrs_http_request_duration_seconds" in text


@pytest.mark.parametrize("value", ["0.5", "yesterday", "2026-13-45", "2026-02-30T10:00:00Z"])
def test_time_filters_must_be_iso_8601(client, value):
    r = client.get("/recordings", params={"since": value})
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["query", "since"]


def test_time_filters_accept_dates_and_offsets(client):
    for value in ("2026-03-01", "2026-03-01T08:00:00Z", "2026-03-01T08:00:00.5+02:00"):
        assert client.get("/recordings", params={"until": value}).status_code == 200
