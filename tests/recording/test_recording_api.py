"""Recordings over HTTP: listing, fetching (drawn on demand), path safety, and faults that never
fail a request."""

from __future__ import annotations

import time
from datetime import UTC, datetime, timedelta

import pytest

from service.recording import render
from service.recording.store import MAX_ATTEMPTS
from service.settings import Settings
from tests.conftest import drain
from tests.pg import wait_for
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
    assert client.get("/recordings").json()["items"][0]["status"] == "pending"
    assert drain(client) == 7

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


def test_a_pending_recording_is_drawn_when_fetched(client):
    out = post(client, "cycle-time", CYCLE).json()
    recorder = client.app.state.recorder
    assert recorder.get(out["recording_id"]).state == "pending"
    r = client.get(f"/recordings/{out['recording_id']}")
    assert r.status_code == 200
    assert r.headers["content-type"] == "application/octet-stream"
    assert f'filename="{out["recording_id"]}.rrd"' in r.headers["content-disposition"]
    row = recorder.get(out["recording_id"])
    assert row.state == "kept" and row.size == len(r.content)
    path = recorder.store.rrd(row)
    assert r.content == path.read_bytes() and rrd.read(path).complete
    assert metric(client, "asrs_recordings_rendered_on_demand_total", endpoint="cycle-time") == 1
    again = client.get(f"/recordings/{out['recording_id']}")  # now served from the file
    assert again.content == r.content
    assert metric(client, "asrs_recordings_rendered_on_demand_total", endpoint="cycle-time") == 1

    r = client.get("/recordings/" + "0" * 32)
    assert r.status_code == 404
    assert r.json()["detail"][0]["type"] == "not_found"


def test_a_kept_recording_whose_file_was_lost_is_drawn_again(client):
    out = post(client, "plan", PLAN).json()
    assert drain(client) == 1
    recorder = client.app.state.recorder
    row = recorder.get(out["recording_id"])
    path = recorder.store.rrd(row)
    first = rrd.read(path)
    path.unlink()
    r = client.get(f"/recordings/{out['recording_id']}")
    assert r.status_code == 200 and path.read_bytes() == r.content
    again = rrd.read(path)
    assert again.complete and again.recording_id == out["recording_id"]
    assert again.static == first.static and again.entities == first.entities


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


def test_only_recorded_files_are_served(client, recordings_dir):
    """A file that looks like a recording but was never recorded is not served."""
    out = post(client, "cycle-time", CYCLE).json()
    assert drain(client) == 1
    recorder = client.app.state.recorder
    path = recorder.store.rrd(recorder.get(out["recording_id"]))
    stranger = "f" * 32
    (path.parent / f"{stranger}.rrd").write_bytes(b"planted")
    (recordings_dir.parent / f"{'e' * 32}.rrd").write_bytes(b"outside")
    assert client.get(f"/recordings/{stranger}").status_code == 404
    assert client.get(f"/recordings/{'e' * 32}").status_code == 404


def test_a_recording_that_cannot_be_drawn_is_failed_not_the_request(client, monkeypatch):
    def broken(self, job):
        raise RuntimeError("rerun exploded")

    monkeypatch.setattr(render.Renderer, "render", broken)
    monkeypatch.setattr(render.Renderer, "render_many", lambda self, jobs: broken(self, jobs[0]))
    out = post(client, "cycle-time", CYCLE).json()
    assert out["recording"] == "kept"
    assert drain(client) == MAX_ATTEMPTS  # claimed again after each failure, then given up
    assert drain(client) == 0
    row = client.app.state.recorder.get(out["recording_id"])
    assert row.state == "failed" and "rerun exploded" in row.error
    r = client.get(f"/recordings/{out['recording_id']}")
    assert r.status_code == 410 and "rerun exploded" in r.json()["detail"]
    listed = client.get("/recordings", params={"status": "failed"}).json()
    assert [i["id"] for i in listed["items"]] == [out["recording_id"]]
    # the service itself is fine: the next request is recorded as usual
    assert post(client, "cycle-time", CYCLE).json()["recording"] == "kept"
    assert client.get("/ready").status_code == 200


def test_an_unusable_recordings_dir_never_fails_a_request(make_client, tmp_path):
    blocker = tmp_path / "not-a-dir"
    blocker.write_text("x")
    settings = Settings(recordings_dir=blocker / "rec", warmup=False, api_key=None)
    with make_client(settings) as client:
        r = post(client, "cycle-time", CYCLE)
        assert r.json()["recording"] == "failed" and r.json()["recording_id"] is None
        ready = client.get("/ready")
        assert ready.status_code == 503 and "not-a-dir" in ready.json()["recorder"]["fault"]
        assert client.get("/recordings").status_code == 503
        failed = metric(
            client, "asrs_recordings_failed_total", endpoint="cycle-time", stage="recorder"
        )
        assert failed == 1
        assert "asrs_recorder_healthy 0.0" in client.get("/metrics").text


def test_recording_disabled(make_client, tmp_path):
    settings = Settings(
        recordings_dir=tmp_path / "rec", recording_enabled=False, warmup=False, api_key=None
    )
    with make_client(settings) as client:
        r = post(client, "cycle-time", CYCLE)
        assert r.json()["recording"] == "disabled" and r.json()["recording_id"] is None
        assert "x-recording-id" not in r.headers
        assert client.get("/ready").json()["recorder"] == {"state": "disabled"}


def test_recordings_survive_an_app_restart(make_client, settings):
    with make_client(settings) as client:
        rid = post(client, "cycle-time", CYCLE).json()["recording_id"]
    with make_client(settings) as client:  # nothing drew it: the row waited in the store
        listing = client.get("/recordings").json()
        assert [i["id"] for i in listing["items"]] == [rid]
        assert listing["items"][0]["endpoint"] == "cycle-time"
        assert listing["items"][0]["status"] == "pending"
        r = client.get(f"/recordings/{rid}")
        assert r.status_code == 200
    path = settings.recordings_dir / listing["items"][0]["created"][:10] / f"{rid}.rrd"
    assert rrd.read(path).complete


def test_metrics_count_requests_and_the_render_workers_recordings(make_client, settings):
    with make_client(settings.model_copy(update={"render_workers": 1})) as client:
        post(client, "cycle-time", CYCLE)
        assert client.app.state.recorder.wait_idle(60)
        text = client.get("/metrics").text
    assert 'asrs_http_requests_total{method="POST",route="/cycle-time",status="200"} 1.0' in text
    assert 'asrs_recordings_kept_total{endpoint="cycle-time"} 1.0' in text
    # counted by the render worker process, read from its multiprocess files
    assert 'asrs_recordings_written_total{endpoint="cycle-time"} 1.0' in text
    assert 'asrs_recordings{state="kept"} 1.0' in text and "asrs_recording_backlog 0.0" in text
    assert "asrs_recording_bytes_total" in text and "asrs_http_request_duration_seconds" in text


def test_pending_rows_over_their_cap_are_dropped_and_counted(make_client, settings):
    with make_client(settings.model_copy(update={"pending_max_bytes": 3_000})) as client:
        states = [post(client, "cycle-time", CYCLE).json()["recording"] for _ in range(6)]
        assert states[0] == "kept" and states[-1] == "dropped"
        kept = states.count("kept")
        assert states == ["kept"] * kept + ["dropped"] * (6 - kept)
        assert metric(client, "asrs_recordings_dropped_total", endpoint="cycle-time") == 6 - kept
        assert drain(client) == kept  # what was kept is all there
        wait_for(lambda: post(client, "cycle-time", CYCLE).json()["recording"] == "kept", 10,
                 "room again once the backlog is drawn")  # fmt: skip


@pytest.mark.parametrize("value", ["0.5", "yesterday", "2026-13-45", "2026-02-30T10:00:00Z"])
def test_time_filters_must_be_iso_8601(client, value):
    r = client.get("/recordings", params={"since": value})
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["query", "since"]


def test_time_filters_accept_dates_and_offsets(client):
    for value in ("2026-03-01", "2026-03-01T08:00:00Z", "2026-03-01T08:00:00.5+02:00"):
        assert client.get("/recordings", params={"until": value}).status_code == 200


def test_retention_removes_the_oldest_recordings_beyond_the_size_limit(make_client, settings):
    with make_client(settings) as client:
        ids = [post(client, "cycle-time", CYCLE).json()["recording_id"] for _ in range(4)]
        assert drain(client) == 4
        recorder = client.app.state.recorder
        sizes = [recorder.get(i).size for i in ids]
        recorder.settings = settings.model_copy(update={"retention_max_bytes": sum(sizes[2:])})
        paths = [recorder.store.rrd(recorder.get(i)) for i in ids]
        recorder.retention()
        assert [client.get(f"/recordings/{i}").status_code for i in ids] == [404, 404, 200, 200]
        assert not paths[0].exists() and not paths[1].exists() and paths[3].exists()
        assert metric(client, "asrs_recordings_removed_total", reason="bytes") == 2
        assert client.get("/recordings").json()["count"] == 2
