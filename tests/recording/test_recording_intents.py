"""The two-line spool: an intent when the body arrives, the entry before the answer.

The intent (the client's body) is fsynced by the helper process while the route computes; the
entry line (request and response) is written before the answer and made durable later. These
tests check the helper really does the fsync, that withdrawn and unanswered requests keep
nothing, and that an intent whose entry line was lost (a power loss) is recomputed into a
recording whose response equals the service's answer.
"""

from __future__ import annotations

import errno
import json
import os
import threading
import time

import numpy as np
import pytest

from service import recorder as recorder_mod
from service.recorder import SPOOL_DIR, Recorder
from service.settings import Settings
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


def fail_fsync(monkeypatch, number: int) -> list[int]:
    """The recorder's ``number``-th ``fdatasync`` from now raises EIO (0: none does). Returns
    the descriptors of every call, as they come."""
    calls: list[int] = []
    real = os.fdatasync

    def fdatasync(fd):
        calls.append(fd)
        if len(calls) == number:
            raise OSError(errno.EIO, "Input/output error")
        real(fd)

    monkeypatch.setattr(recorder_mod.os, "fdatasync", fdatasync)
    return calls


def document_json(rec: rrd.Recording, entity: str) -> dict:
    text = rec.text(entity)
    return json.loads(text.split("```json\n", 1)[1].rsplit("\n```", 1)[0])


def test_an_opened_recording_is_kept_and_its_intent_fsynced_by_the_helper(tmp_path, monkeypatch):
    r = make(tmp_path)
    r.start()
    local = fail_fsync(monkeypatch, 0)  # none fails: only counted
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


def test_a_cancel_line_stays_in_the_spool_as_long_as_the_intent_it_withdraws(tmp_path):
    """The cancel line lands in a later segment than its intent, whose segment another open
    request keeps: compacting must not drop the cancel first, or a restart recomputes the
    withdrawn request."""
    r = make(tmp_path)
    r.start()
    gone, other = rid(), rid()
    try:
        withdrawn = r.open("echo", gone, json.dumps(REQ).encode())
        still_open = r.open("echo", other, json.dumps(REQ).encode())
        with r._lock:
            r._retire(r._active)  # the next line starts a new segment
        withdrawn.done()
        r._compact(force=True)
        segments = sorted((r.root / SPOOL_DIR).iterdir())
        assert len(segments) == 2  # the intents', and the cancel line's
        assert [json.loads(line) for line in segments[1].read_bytes().splitlines()] == [
            {"v": 2, "id": gone, "cancel": True}
        ]
    finally:
        r.stop()  # ``other`` is never finished: as if the server died computing it
    assert still_open.state == "open"
    again = make(tmp_path)
    again.start()
    try:
        assert again.catalog.get(gone) is None  # withdrawn: not recomputed
        assert wait_until(lambda: again.catalog.get(other).status == "failed")  # no echo route
        # once the intents' segment is emptied, the cancel line's goes too
        assert wait_until(lambda: spool_bytes(again) == 0)
    finally:
        again.stop()


def test_a_pinned_segment_pins_its_own_lines_not_the_segments_after_it(tmp_path):
    """Segment 1 is kept by a request still open; the cancel of another request's intent
    there is in segment 2, which then has nothing else left: segment 2 goes, its cancel
    line moves to the active segment, and a restart still withdraws that request."""
    r = make(tmp_path)
    r.start()
    gone, other = rid(), rid()
    spool = r.root / SPOOL_DIR
    try:
        withdrawn = r.open("echo", gone, json.dumps(REQ).encode())
        still_open = r.open("echo", other, json.dumps(REQ).encode())
        with r._lock:
            r._retire(r._active)
        withdrawn.done()  # its cancel line starts segment 2
        first, second = sorted(spool.iterdir())
        with r._lock:
            r._retire(r._active)
        r._compact(force=True)
        assert first.exists() and not second.exists()
        (third,) = sorted(set(spool.iterdir()) - {first})
        assert [json.loads(line) for line in third.read_bytes().splitlines()] == [
            {"v": 2, "id": gone, "cancel": True}
        ]
    finally:
        r.stop()
    assert still_open.state == "open"
    again = make(tmp_path)
    again.start()
    try:
        assert again.catalog.get(gone) is None
        assert wait_until(lambda: again.catalog.get(other).status == "failed")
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
        local = fail_fsync(monkeypatch, 0)  # none fails: only counted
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
def test_an_intent_that_replays_to_an_error_leaves_a_failed_entry(tmp_path, endpoint, body):
    """As after a kill mid-request (its cancel line never written): the replay fails; the
    entry says why, no file is made, and the writer is not faulted by it."""
    never = rid()
    write_spool(tmp_path, [intent_line(never, endpoint, body)])
    r = make(tmp_path)
    r.start()
    try:
        assert r.wait_idle(60)
        entry = r.catalog.get(never)
        assert entry.status == "failed" and "ReplayError" in entry.error
        assert not list(r.root.glob(f"*/{never}.rrd"))
        assert sample(r, "asrs_recordings_failed_total", endpoint=endpoint, stage="render") == 1
        assert r.ready()[0]
        assert wait_until(lambda: spool_bytes(r) == 0)
    finally:
        r.stop()


def test_a_recomputed_response_uses_the_servers_settings(tmp_path, make_client, client):
    """Settings built in code (here a warehouse file), not in the environment, reach the
    writer that recomputes: the recording shows this warehouse, not the demo."""
    cfg = client.get("/warehouse").json()["config"]
    cfg.update(name="aisle 7", bays=4, levels=3)
    (tmp_path / "wh.json").write_text(json.dumps(cfg))
    settings = Settings(
        recordings_dir=tmp_path / "rec", warmup=False, warehouse_file=tmp_path / "wh.json"
    )
    body = {"warehouse": True, "jobs": [{"kind": "single", "location": [3.0, 2.0]}]}
    with make_client(settings) as c:
        answer = c.post("/cycle-time", json=body).json()
    assert answer["rack"] != client.post("/cycle-time", json=body).json()["rack"]
    lost = rid()
    write_spool(tmp_path, [intent_line(lost, "cycle-time", body)])
    r = Recorder(settings.model_copy(update={"recording_writer": "thread"}))
    r.start()
    try:
        assert r.wait_idle(60)
        rec = rrd.read(rrd_path(r, lost))
        recomputed = document_json(rec, "/response")
        assert recomputed["rack"] == answer["rack"]
        assert recomputed["jobs"] == answer["jobs"]
    finally:
        r.stop()


def test_an_unreadably_deep_intent_does_not_stop_a_restart(tmp_path):
    """A body nested as deep as orjson allows (the route rejects it) left in the spool by a
    kill: recovery skips the line instead of failing to start."""
    deep = b'{"a":' + b"[" * 1020 + b"]" * 1020 + b"}"
    r = make(tmp_path)
    r.start()
    try:
        assert r.open("echo", rid(), deep).state == "open"  # never finished, never withdrawn
        kept = rid()
        assert r.submit("echo", kept, REQ, RESP) == "kept"
        assert r.wait_idle(10)
    finally:
        r._compact = lambda force=False: None  # as if killed: the spool stays as it is
        r.stop()
    again = make(tmp_path)
    again.start()
    try:
        assert again.ready()[0] and again.wait_idle(30)
        assert again.catalog.get(kept).status == "kept"
        assert again.ready()[0]  # its replay failed as a request, not as the writer
    finally:
        again.stop()


def test_a_failed_reply_from_the_helper_vouches_for_nothing_after_it(tmp_path):
    """Replies are cumulative only while every fsync succeeds: after ``(5, False)`` a later
    ``(8, True)`` (Linux reports an fsync error once) must not cover tokens 3 to 8."""
    from service.spool_sync import REPLY

    r = make(tmp_path)
    r.start()
    link = r._fsync
    try:
        to_r, to_w = os.pipe()
        from_r, from_w = os.pipe()
        fake = recorder_mod._FsyncLink(link.proc, to_w, from_r)
        os.write(from_w, REPLY.pack(2, True) + REPLY.pack(5, False) + REPLY.pack(8, True))
        assert fake.wait(2)
        assert not fake.wait(3) and not fake.wait(8)
        assert fake.wait(1)  # known good before the failure
        for fd in (to_r, to_w, from_r, from_w):
            os.close(fd)
    finally:
        r.stop()


def test_after_a_failed_fsync_the_segment_is_not_trusted_again(tmp_path, monkeypatch):
    """Two intents in one segment, the helper gone; the first fsync fails, the second would
    return 0 (the kernel reports a writeback error once): both requests say failed."""
    r = make(tmp_path)
    r.start()
    try:
        r._fsync.proc.kill()
        r._fsync.proc.wait()
        a = r.open("echo", rid(), json.dumps(REQ).encode())
        b = r.open("echo", rid(), json.dumps(REQ).encode())
        assert a.segment is b.segment
        calls = fail_fsync(monkeypatch, 1)
        assert a.finish(REQ, RESP) == "failed"
        assert b.finish(REQ, RESP) == "failed"
        assert len(calls) == 1  # b was refused without asking the disk again
        a.done()
        b.done()
        c = r.open("echo", rid(), json.dumps(REQ).encode())  # a new segment
        assert c.segment is not a.segment and c.finish(REQ, RESP) == "kept"
        c.done()
        assert r.wait_idle(10)
    finally:
        r.stop()


def test_a_failed_recovery_is_retried_without_losing_what_it_had_read(tmp_path, monkeypatch):
    """An I/O error on the second of two recovered segments: the recorder reports a fault,
    and its retry renders the entries of both."""
    ids = [rid(), rid()]
    spool = tmp_path / "rec" / SPOOL_DIR
    spool.mkdir(parents=True)
    for k, i in enumerate(ids):
        line = Recorder._encode("echo", i, time.time_ns(), REQ, RESP)
        (spool / f"{k + 1:012d}.jsonl").write_bytes(line)
    fail_fsync(monkeypatch, 2)  # the second segment's
    r = make(tmp_path)
    r.start()
    try:
        assert not r.ready()[0]  # faulted: the recordings dir is not usable
        assert wait_until(lambda: r.ready()[0], timeout=20)  # the maintenance tick retries
        assert r.wait_idle(30)
        for i in ids:
            assert rrd.read(rrd_path(r, i)).complete
    finally:
        r.stop()


def test_withdrawn_requests_by_the_thousand_never_block_the_request_path(tmp_path):
    """Nobody reads the helper's replies for withdrawn requests; the helper must not block
    on them (and then stop reading requests, and then block the request thread)."""
    r = make(tmp_path)
    r.start()
    try:
        body = json.dumps(REQ).encode()
        done = threading.Event()

        def withdraw_many():
            for _ in range(15_000):  # more replies than a pipe holds
                r.open("echo", rid(), body).done()
            done.set()

        threading.Thread(target=withdraw_many, daemon=True).start()
        assert done.wait(120), "the request path blocked"
        ticket = r.open("echo", rid(), body)
        assert ticket.token > 0 and ticket.finish(REQ, RESP) == "kept"
        assert r._fsync.usable and r._fsync._durable >= ticket.token
        ticket.done()
        assert r.wait_idle(10)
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


def test_a_large_body_is_recorded_in_one_line_at_the_end(client, monkeypatch):
    """Past ``_INTENT_MAX_BYTES`` no intent is spooled when the body arrives (a large body that
    fails validation costs no spooled copy and fsync); the recording is kept all the same."""
    recorder = client.app.state.recorder
    opened = []
    real = Recorder.open
    monkeypatch.setattr(
        Recorder, "open", lambda self, *a: opened.append(ticket := real(self, *a)) or ticket
    )
    times = [k * 1e-3 for k in range(40_000)]  # about 0.5 MB of JSON
    body = {**PLAN, "at_times": times}
    assert len(json.dumps(body)) > recorder_mod._INTENT_MAX_BYTES
    r = client.post("/plan", json=body)
    assert r.status_code == 200, r.text
    assert opened == [None] and r.json()["recording"] == "kept"
    assert recorder.wait_idle(30)
    rec = rrd.read(recorder.lookup(r.json()["recording_id"])[1])
    t, _ = rec.scalars("/plan/position")
    assert len(t) == len(times)
