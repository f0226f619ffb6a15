"""The two-line spool: an intent when the body arrives, the entry before the answer.

The intent (the client's body) is fsynced by the helper process while the route computes; the
entry line (request and response) is written before the answer and made durable later. These
tests check the helper really does the fsync, that withdrawn and unanswered requests keep
nothing, and that an intent whose entry line was lost (a power loss) is recomputed into a
recording whose response equals the service's answer.
"""

from __future__ import annotations

import json
import os
import time

import numpy as np
import pytest

from service import recorder as recorder_mod
from service.recorder import SPOOL_DIR, Recorder
from tests.recording import rrd
from tests.recording.test_recording_recorder import (
    REQ,
    RESP,
    make,
    rid,
    rrd_path,
    sample,
    spool_bytes,
    wait_until,
)

PLAN = {
    "current_position": [0.0, 0.0],
    "target_position": [44.0, 17.0],
    "max_velocity": [4.0, 1.0],
    "max_acceleration": 0.5,
    "synchronization": "time",
}


def spool_lines(r: Recorder) -> list[dict]:
    return [
        json.loads(line)
        for path in sorted((r.root / SPOOL_DIR).iterdir())
        for line in path.read_bytes().splitlines()
    ]


def document_json(rec: rrd.Recording, entity: str) -> dict:
    text = rec.text(entity)
    return json.loads(text.split("```json\n", 1)[1].rsplit("\n```", 1)[0])


def test_an_opened_recording_is_kept_and_its_intent_fsynced_by_the_helper(tmp_path, monkeypatch):
    r = make(tmp_path)
    r.start()
    local = []
    real = os.fdatasync
    monkeypatch.setattr(recorder_mod.os, "fdatasync", lambda fd: local.append(fd) or real(fd))
    try:
        helper = r._fsync
        assert helper is not None and helper.proc.poll() is None
        rec_id = rid()
        body = b'{"question": "what is recorded",\n "values": [1.0, 2.5, -3.0]}'  # two lines
        ticket = r.open("echo", rec_id, body)
        assert ticket.state == "open" and ticket.token > 0
        (intent,) = spool_lines(r)
        assert intent["id"] == rec_id and intent["body"] == REQ and intent["v"] == 2
        if len(os.sched_getaffinity(0)) > 1:  # kept off the CPU the request thread was on
            mask = os.sched_getaffinity(helper.proc.pid)
            assert helper._avoided not in mask and len(mask) == len(os.sched_getaffinity(0)) - 1
        assert ticket.finish(REQ, RESP) == "kept"
        assert helper._durable >= ticket.token  # the helper vouched for the intent...
        assert local == []  # ...so the request thread did not fsync
        assert r.catalog.get(rec_id).status == "pending"  # listed before the answer goes out
        ticket.done()  # after the answer: to the writers
        assert r.wait_idle(10)
        rec = rrd.read(rrd_path(r, rec_id))
        assert rec.complete
        assert document_json(rec, "/response") == RESP
        assert sample(r, "asrs_recordings_kept_total", endpoint="echo") == 1
        assert wait_until(lambda: spool_bytes(r) == 0)  # intent and entry both compacted
    finally:
        r.stop()
    assert helper.proc.poll() is not None  # stopped with the recorder


def test_a_cancelled_recording_keeps_nothing_now_or_after_a_restart(tmp_path):
    r = make(tmp_path)
    r.start()
    rec_id = rid()
    try:
        ticket = r.open("echo", rec_id, json.dumps(REQ).encode())
        ticket.done()  # not finished: withdrawn
        ticket.done()  # idempotent
        assert ticket.finish(REQ, RESP) == "cancelled"
        assert r.catalog.get(rec_id) is None and r.backlog() == 0
        assert [line.get("cancel") for line in spool_lines(r)] == [None, True]
    finally:
        r.stop()
    again = make(tmp_path)
    again.start()
    try:
        assert again.backlog() == 0 and again.catalog.get(rec_id) is None
        assert wait_until(lambda: spool_bytes(again) == 0)
    finally:
        again.stop()


def test_a_body_that_is_not_a_json_object_opens_no_recording(tmp_path):
    r = make(tmp_path)
    r.start()
    try:
        for body in (b"", b"not json", b"[1, 2]", b'{"a": 1', b'{"a": 1} {"b": 2}'):
            assert r.open("echo", rid(), body) is None
        assert spool_bytes(r) == 0
    finally:
        r.stop()


def test_without_the_helper_the_request_fsyncs_itself(tmp_path, monkeypatch):
    r = make(tmp_path)
    r.start()
    try:
        r._fsync.proc.kill()
        r._fsync.proc.wait()
        local = []
        real = os.fdatasync
        monkeypatch.setattr(recorder_mod.os, "fdatasync", lambda fd: local.append(fd) or real(fd))
        states = []
        for _ in range(3):
            ticket = r.open("echo", rid(), json.dumps(REQ).encode())
            states.append(ticket.finish(REQ, RESP))
            ticket.done()
        assert states == ["kept"] * 3
        assert len(local) >= 3 and not r._fsync.usable
        assert r.wait_idle(10)
        assert sample(r, "asrs_recordings_written_total", endpoint="echo") == 3
    finally:
        r.stop()


def write_spool(tmp_path, lines: list[bytes]) -> None:
    spool = tmp_path / "rec" / SPOOL_DIR
    spool.mkdir(parents=True, exist_ok=True)
    (spool / "000000000007.jsonl").write_bytes(b"".join(lines))


def intent_line(rec_id: str, endpoint: str, body: dict) -> bytes:
    head = {"v": 2, "id": rec_id, "endpoint": endpoint, "created_ns": time.time_ns()}
    return (json.dumps({**head, "body": body}) + "\n").encode()


def test_an_intent_whose_entry_line_was_lost_is_recomputed(tmp_path, client):
    """As after a power loss: the intent reached the disk, the entry line did not."""
    answer = client.post("/plan", json=PLAN).json()  # the service's answer, independently
    lost, answered = rid(), rid()
    write_spool(
        tmp_path,
        [
            intent_line(lost, "plan", PLAN),
            intent_line(answered, "echo", REQ),
            Recorder._encode("echo", answered, time.time_ns(), REQ, RESP),  # its entry line
        ],
    )
    r = make(tmp_path)
    r.start()
    try:
        assert r.wait_idle(60)
        rec = rrd.read(rrd_path(r, lost))
        assert rec.complete
        assert "recomputed" in rec.text("/response")
        assert rec.value("/__properties", "RecordingInfo:name") == [f"plan {lost} (recomputed)"]
        assert document_json(rec, "/request") == {**document_json(rec, "/request"), **PLAN}
        t, position = rec.scalars("/plan/position")
        assert np.allclose(t, answer["samples"]["time"], rtol=0, atol=2e-9)  # t: whole ns
        assert np.array_equal(position.T, answer["samples"]["position"])
        other = rrd.read(rrd_path(r, answered))
        assert "recomputed" not in other.text("/response")  # its own entry line, as it was
        assert other.value("/__properties", "RecordingInfo:name") == [f"echo {answered}"]
        assert document_json(other, "/response") == RESP
        assert sample(r, "asrs_recordings_written_total", endpoint="plan") == 1
        assert wait_until(lambda: spool_bytes(r) == 0)
    finally:
        r.stop()


@pytest.mark.parametrize(
    ("endpoint", "body"),
    [("plan", {"current_position": "nowhere"}), ("no-such-endpoint", REQ)],
)
def test_an_intent_that_was_never_answered_keeps_nothing(tmp_path, endpoint, body):
    """As after a kill mid-request (or a cancel line lost): the replay fails, nothing is kept,
    nothing is counted as a failed recording."""
    never = rid()
    write_spool(tmp_path, [intent_line(never, endpoint, body)])
    r = make(tmp_path)
    r.start()
    try:
        assert r.wait_idle(60)
        assert r.catalog.get(never) is None
        assert not list(r.root.glob(f"*/{never}.rrd"))
        assert sample(r, "asrs_recordings_failed_total", endpoint=endpoint, stage="render") == 0
        assert r.ready()[0]  # the writer is not faulted by it
        assert wait_until(lambda: spool_bytes(r) == 0)
    finally:
        r.stop()


SPHERE = {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0.0, 0.0, 0.0]}


@pytest.mark.parametrize(
    ("path", "body"),
    [
        ("/plan", PLAN),
        ("/distance", {"a": SPHERE, "b": {**SPHERE, "position": [3.0, 0.0, 0.0]}}),
        ("/cycle-time", {"warehouse": True, "jobs": [{"kind": "single", "location": [40, 12]}]}),
        (
            "/simulate",
            {"body": {**SPHERE, "position": [0, 0]}, "goal": [2, 0], "speed": 1.0, "plane": "xy"},
        ),
    ],
)
def test_each_recorded_endpoint_opens_its_recording_when_the_body_arrives(
    client, monkeypatch, path, body
):
    recorder = client.app.state.recorder
    opened = []
    real = Recorder.open

    def spy(self, endpoint, request_id, raw):
        ticket = real(self, endpoint, request_id, raw)
        opened.append((endpoint, request_id, ticket))
        return ticket

    monkeypatch.setattr(Recorder, "open", spy)
    r = client.post(path, json=body)
    assert r.status_code == 200, r.text
    ((endpoint, request_id, ticket),) = opened
    assert endpoint == path[1:] and request_id == r.json()["recording_id"]
    assert ticket.state == "kept"
    assert recorder.wait_idle(30)
    assert recorder.lookup(request_id)[1] is not None

    bad = client.post(path, json={**body, "no such field": 1})
    assert bad.status_code == 422
    ((_, bad_id, bad_ticket),) = opened[1:]
    assert bad_ticket.state == "cancelled"  # withdrawn by the middleware
    assert recorder.catalog.get(bad_id) is None
