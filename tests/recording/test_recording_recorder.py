"""The recorder alone: durable spool, one writer, recovery, caps, faults, retention, drain."""

from __future__ import annotations

import errno
import json
import os
import signal
import threading
import time
import uuid
from pathlib import Path

import pytest

from service import recorder as recorder_mod
from service.recorder import INDEX_FILE, SPOOL_DIR, Recorder, day_of
from service.recording import render as recording
from service.settings import Settings
from tests.recording import rrd

REQ = {"question": "what is recorded", "values": [1.0, 2.5, -3.0]}
RESP = {"answer": 42.0, "ok": True}


def make(tmp_path: Path, **overrides) -> Recorder:
    """A recorder whose writer is a thread, so faults can be injected with monkeypatch."""
    overrides.setdefault("recording_writer", "thread")
    settings = Settings(recordings_dir=tmp_path / "rec", warmup=False, **overrides)
    return Recorder(settings)


def rid() -> str:
    return uuid.uuid4().hex


def sample(r: Recorder, name: str, **labels) -> float:
    return r.metrics.registry.get_sample_value(name, labels) or 0.0


def spool_bytes(r: Recorder) -> int:
    return sum(p.stat().st_size for p in (r.root / SPOOL_DIR).iterdir())


def rrd_path(r: Recorder, rec_id: str) -> Path:
    entry = r.catalog.get(rec_id)
    return r.root / day_of(entry.created_ns) / f"{rec_id}.rrd"


def wait_until(predicate, timeout: float = 15.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.02)
    return predicate()


class Gate:
    """Blocks ``recording.begin`` in one recorder's writer thread until opened."""

    def __init__(self, monkeypatch, recorder: Recorder, *, fail_when_opened: bool = False):
        self.event = threading.Event()
        self.entered = threading.Event()
        real = recording.begin

        def gated(*args, **kwargs):
            if threading.current_thread() is recorder._lanes[0].handle.worker:
                self.entered.set()
                self.event.wait(30)
                if fail_when_opened:
                    raise RuntimeError("writer of a 'killed' recorder")
            return real(*args, **kwargs)

        monkeypatch.setattr(recording, "begin", gated)

    def open(self) -> None:
        self.event.set()


def test_kept_entries_become_complete_files_and_the_spool_empties(tmp_path):
    r = make(tmp_path)
    r.start()
    try:
        ids = [rid() for _ in range(20)]
        assert [r.submit("echo", i, REQ, RESP) for i in ids] == ["kept"] * 20
        assert r.wait_idle(30)
        for i in ids:
            rec = rrd.read(rrd_path(r, i))
            assert rec.complete and rec.recording_id == i
            assert '"question": "what is recorded"' in rec.text("/request")
        assert wait_until(lambda: spool_bytes(r) == 0)  # at the next maintenance tick
        assert sample(r, "asrs_recordings_written_total", endpoint="echo") == 20
        assert sample(r, "asrs_recordings_kept_total", endpoint="echo") == 20
        assert sample(r, "asrs_recording_bytes_total") == sum(
            rrd_path(r, i).stat().st_size for i in ids
        )
        index = (rrd_path(r, ids[0]).parent / INDEX_FILE).read_text().splitlines()
        assert {json.loads(line)["id"] for line in index} == set(ids)
        assert r.ready() == (True, "ok (backlog 0)")
    finally:
        r.stop()


def test_writer_processes_render_side_by_side_and_a_killed_one_is_restarted(tmp_path):
    r = make(tmp_path, recording_writer="process", recording_writers=2)
    r.start()
    try:
        first = [rid() for _ in range(5)]
        assert [r.submit("echo", i, REQ, RESP) for i in first] == ["kept"] * 5
        assert r.wait_idle(60)
        victim, other = (lane.handle.worker for lane in r._lanes)
        assert len({victim.pid, other.pid, os.getpid()}) == 3
        ids = [rid() for _ in range(120)]
        assert [r.submit("echo", i, REQ, RESP) for i in ids] == ["kept"] * 120
        # both writers have work in hand (the feeder picks the one with fewer jobs)
        assert wait_until(lambda: all(lane.outstanding for lane in r._lanes) or r.idle())
        victim.kill()  # SIGKILL one writer mid-backlog
        assert r.wait_idle(120)
        assert r._lanes[0].handle.worker.pid != victim.pid
        assert r._lanes[1].handle.worker is other and other.poll() is None
        assert all(rrd.is_complete(rrd_path(r, i)) for i in first + ids)
        assert sample(r, "asrs_recordings_written_total", endpoint="echo") == 125
        index = (rrd_path(r, ids[0]).parent / INDEX_FILE).read_text().splitlines()
        assert {json.loads(line)["id"] for line in index} == set(first + ids)  # no torn lines
        assert wait_until(lambda: r.ready()[0])
    finally:
        r.stop()


def test_concurrent_submits_share_fsyncs_and_all_render(tmp_path):
    r = make(tmp_path)
    r.start()
    ids: list[str] = []
    states: list[str] = []
    lock = threading.Lock()

    def client() -> None:
        for _ in range(40):
            i = rid()
            state = r.submit("echo", i, REQ, RESP)
            with lock:
                ids.append(i)
                states.append(state)

    threads = [threading.Thread(target=client) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    try:
        assert states == ["kept"] * 320
        assert r.wait_idle(60)
        assert all(rrd.is_complete(rrd_path(r, i)) for i in ids)
    finally:
        r.stop()


def test_over_the_cap_is_dropped_and_counted_nothing_kept_is_lost(tmp_path, monkeypatch):
    line = len(Recorder._encode("echo", rid(), time.time_ns(), REQ, RESP))
    r = make(tmp_path, spool_max_bytes=5 * line + line // 2)
    r.start()
    gate = Gate(monkeypatch, r)
    try:
        ids = [rid() for _ in range(9)]
        states = [r.submit("echo", i, REQ, RESP) for i in ids]
        assert states == ["kept"] * 5 + ["dropped"] * 4
        assert sample(r, "asrs_recordings_dropped_total", endpoint="echo") == 4
        gate.open()
        assert r.wait_idle(30)
        assert all(rrd.is_complete(rrd_path(r, i)) for i in ids[:5])
        assert all(r.catalog.get(i) is None for i in ids[5:])
        # caught up: the spool is emptied (at the next maintenance tick) and takes new entries
        assert wait_until(lambda: spool_bytes(r) == 0)
        assert r.submit("echo", rid(), REQ, RESP) == "kept"
    finally:
        gate.open()
        r.stop()


def test_a_restart_renders_what_the_spool_holds(tmp_path, monkeypatch):
    """A recorder whose writer never got to render (as if killed) leaves its spool behind."""
    first = make(tmp_path)
    first.start()
    gate = Gate(monkeypatch, first, fail_when_opened=True)
    ids = [rid() for _ in range(10)]
    assert [first.submit("echo", i, REQ, RESP) for i in ids] == ["kept"] * 10
    assert gate.entered.wait(10)

    second = make(tmp_path)
    second.start()
    try:
        assert second.wait_idle(30)
        for i in ids:
            assert rrd.read(rrd_path(second, i)).complete
        assert sample(second, "asrs_recordings_written_total", endpoint="echo") == 10
        assert wait_until(lambda: spool_bytes(second) == 0)
    finally:
        first._lanes[0].handle.abort_event.set()
        gate.open()
        second.stop()
        first.stop(timeout=5)


def test_recovery_cuts_torn_lines_skips_finished_entries_and_stale_temporaries(tmp_path):
    r0 = make(tmp_path)
    r0.start()
    done = rid()
    assert r0.submit("echo", done, REQ, RESP) == "kept"
    assert r0.wait_idle(10)
    r0.stop()
    finished = rrd_path(r0, done)
    mtime = finished.stat().st_mtime_ns

    pending = rid()
    spool = tmp_path / "rec" / SPOOL_DIR
    lines = [
        Recorder._encode("echo", pending, time.time_ns(), REQ, RESP),
        Recorder._encode("echo", done, time.time_ns(), REQ, RESP),  # already rendered
        b'{"v":1,"id":"garbage"}\n',
        Recorder._encode("echo", rid(), time.time_ns(), REQ, RESP)[:-40],  # torn by a kill
    ]
    (spool / "000000000099.jsonl").write_bytes(b"".join(lines))
    stale = finished.parent / f".{rid()}.rrd.tmp"
    stale.write_bytes(b"half a file")

    r = make(tmp_path)
    r.start()
    try:
        assert r.wait_idle(10)
        assert rrd.read(rrd_path(r, pending)).complete
        assert finished.stat().st_mtime_ns == mtime  # not rendered twice
        assert sample(r, "asrs_recordings_written_total", endpoint="echo") == 1
        assert not stale.exists()
        assert wait_until(lambda: spool_bytes(r) == 0)
        assert not (spool / "000000000099.jsonl").exists()
        # new entries go to a new segment after the recovered ones
        assert r.submit("echo", rid(), REQ, RESP) == "kept"
        assert any(p.name > "000000000099.jsonl" for p in spool.iterdir())
    finally:
        r.stop()


def test_stop_drains_the_backlog(tmp_path, monkeypatch):
    r = make(tmp_path)
    r.start()
    real = recording.begin

    def slow(*args, **kwargs):
        time.sleep(0.01)
        return real(*args, **kwargs)

    monkeypatch.setattr(recording, "begin", slow)
    ids = [rid() for _ in range(60)]
    assert [r.submit("echo", i, REQ, RESP) for i in ids] == ["kept"] * 60
    assert r.backlog() > 0
    r.stop()
    assert all(rrd.is_complete(rrd_path(r, i)) for i in ids)
    assert r.submit("echo", rid(), REQ, RESP) == "failed"  # stopped: no new promises


def test_stop_with_nothing_to_render_does_not_wait_for_writers_still_starting(tmp_path):
    r = make(tmp_path, recording_writer="process")
    r.start()
    writers = [lane.handle.worker for lane in r._lanes]
    r.stop()  # at once: the writers are still importing Rerun
    assert [w.returncode for w in writers] == [-signal.SIGTERM] * len(writers)


def test_stop_right_after_start_still_drains_what_was_accepted(tmp_path):
    r = make(tmp_path, recording_writer="process")
    r.start()
    rec_id = rid()
    assert r.submit("echo", rec_id, REQ, RESP) == "kept"
    writers = [lane.handle.worker for lane in r._lanes]
    r.stop()
    assert rrd.is_complete(rrd_path(r, rec_id))
    assert [w.returncode for w in writers] == [0] * len(writers)  # drained, then exited


def test_stop_after_the_drain_timeout_leaves_the_rest_in_the_spool(tmp_path, monkeypatch):
    r = make(tmp_path)
    r.start()
    gate = Gate(monkeypatch, r)
    ids = [rid() for _ in range(5)]
    for i in ids:
        r.submit("echo", i, REQ, RESP)
    assert gate.entered.wait(10)
    threading.Timer(0.5, gate.open).start()
    r.stop(timeout=0.1)
    monkeypatch.undo()
    again = make(tmp_path)
    again.start()
    try:
        assert again.wait_idle(10)
        assert all(rrd.is_complete(rrd_path(again, i)) for i in ids)
    finally:
        again.stop()


# ---------------------------------------------------------------------------- faults


def test_an_unusable_directory_fails_requests_not_the_service(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    r = Recorder(Settings(recordings_dir=blocker / "rec", warmup=False, recording_writer="thread"))
    r.start()
    try:
        ok, state = r.ready()
        assert not ok and "not usable" in state
        assert r.submit("echo", rid(), REQ, RESP) == "failed"
        assert sample(r, "asrs_recordings_failed_total", endpoint="echo", stage="recorder") == 1
        assert sample(r, "asrs_recorder_healthy") == 0
    finally:
        r.stop()


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores directory permissions")
def test_a_read_only_directory_fails_requests_not_the_service(tmp_path):
    r = make(tmp_path)
    r.root.mkdir(parents=True)
    r.root.chmod(0o555)
    try:
        r.start()
        assert not r.ready()[0]
        assert r.submit("echo", rid(), REQ, RESP) == "failed"
    finally:
        r.root.chmod(0o755)
        r.stop()


def test_a_failing_spool_append_fails_the_recording_and_leaves_no_torn_line(tmp_path, monkeypatch):
    r = make(tmp_path)
    r.start()
    gate = Gate(monkeypatch, r)
    real = recorder_mod._write_all

    def half_then_enospc(fd, data):
        os.write(fd, data[: len(data) // 2])
        raise OSError(errno.ENOSPC, "No space left on device")

    try:
        assert r.submit("echo", rid(), REQ, RESP) == "kept"
        monkeypatch.setattr(recorder_mod, "_write_all", half_then_enospc)
        assert r.submit("echo", rid(), REQ, RESP) == "failed"
        assert sample(r, "asrs_recordings_failed_total", endpoint="echo", stage="spool") == 1
        monkeypatch.setattr(recorder_mod, "_write_all", real)
        assert r.submit("echo", rid(), REQ, RESP) == "kept"
        (segment,) = (r.root / SPOOL_DIR).iterdir()
        lines = segment.read_bytes().splitlines()
        assert len(lines) == 2 and all(json.loads(line)["v"] == 2 for line in lines)
    finally:
        gate.open()
        r.stop()


def test_a_failing_fsync_fails_the_recording(tmp_path, monkeypatch):
    r = make(tmp_path)
    r.start()
    try:

        def eio(fd):
            raise OSError(errno.EIO, "Input/output error")

        monkeypatch.setattr(recorder_mod.os, "fdatasync", eio)
        assert r.submit("echo", rid(), REQ, RESP) == "failed"
        monkeypatch.undo()
        assert sample(r, "asrs_recordings_failed_total", endpoint="echo", stage="spool") == 1
        assert r.submit("echo", rid(), REQ, RESP) == "kept"
        assert r.wait_idle(10)
    finally:
        r.stop()


def test_a_disk_fault_in_the_writer_keeps_the_entry_until_it_can_be_written(tmp_path, monkeypatch):
    r = make(tmp_path)
    r.start()
    real = os.replace

    def refuse(src, dst, *args, **kwargs):
        if str(dst).endswith(".rrd"):
            raise OSError(errno.EROFS, "Read-only file system")
        return real(src, dst, *args, **kwargs)

    monkeypatch.setattr(recorder_mod.os, "replace", refuse)
    first = rid()
    try:
        assert r.submit("echo", first, REQ, RESP) == "kept"
        assert wait_until(lambda: not r.ready()[0])
        assert "Read-only file system" in r.ready()[1]
        assert r.submit("echo", rid(), REQ, RESP) == "failed"  # no promise it cannot keep
        assert sample(r, "asrs_recordings_failed_total", endpoint="echo", stage="recorder") == 1
        monkeypatch.setattr(recorder_mod.os, "replace", real)
        assert wait_until(lambda: r.ready()[0])
        assert r.wait_idle(10)
        assert rrd.read(rrd_path(r, first)).complete  # the promise was kept
        assert r.submit("echo", rid(), REQ, RESP) == "kept"
    finally:
        r.stop()


def test_a_raising_writer_gives_up_the_entry_then_recovers(tmp_path, monkeypatch):
    r = make(tmp_path)
    r.start()
    real = recording.begin

    def broken(*args, **kwargs):
        raise RuntimeError("rerun exploded")

    monkeypatch.setattr(recording, "begin", broken)
    first = rid()
    try:
        assert r.submit("echo", first, REQ, RESP) == "kept"
        assert wait_until(lambda: r.catalog.get(first).status == "failed")
        assert "rerun exploded" in r.catalog.get(first).error
        assert sample(r, "asrs_recordings_failed_total", endpoint="echo", stage="render") == 1
        ok, state = r.ready()
        assert not ok and "rerun exploded" in state
        assert r.submit("echo", rid(), REQ, RESP) == "failed"
        monkeypatch.setattr(recording, "begin", real)
        assert wait_until(lambda: r.ready()[0])  # the probe found the writer working again
        again = rid()
        assert r.submit("echo", again, REQ, RESP) == "kept"
        assert r.wait_idle(10)
        assert rrd.read(rrd_path(r, again)).complete
    finally:
        r.stop()
    # the given-up entry is remembered as failed across a restart
    restarted = make(tmp_path)
    restarted.start()
    try:
        assert restarted.catalog.get(first).status == "failed"
    finally:
        restarted.stop()


def test_failing_visuals_still_save_the_documents(tmp_path, monkeypatch):
    r = make(tmp_path)
    r.start()

    def broken(rec, request, response):
        raise ValueError("bad geometry")

    monkeypatch.setitem(recording.LOGGERS, "echo", broken)
    i = rid()
    try:
        assert r.submit("echo", i, REQ, RESP) == "kept"
        assert r.wait_idle(10)
        rec = rrd.read(rrd_path(r, i))
        assert rec.complete
        assert "bad geometry" in rec.text("/error")
        assert '"answer": 42.0' in rec.text("/response")
        assert sample(r, "asrs_recording_render_errors_total", endpoint="echo") == 1
        assert r.ready()[0]
    finally:
        r.stop()


def test_bad_ids_and_unencodable_payloads_are_refused(tmp_path):
    r = make(tmp_path)
    r.start()
    try:
        assert r.submit("echo", "../../etc/passwd", REQ, RESP) == "failed"
        assert r.submit("echo", "A" * 32, REQ, RESP) == "failed"
        assert r.submit("../x", rid(), REQ, RESP) == "failed"
        assert r.submit("echo", rid(), {"x": object()}, RESP) == "failed"
        assert list((r.root / SPOOL_DIR).iterdir()) == []
    finally:
        r.stop()


def test_disabled_recorder_records_nothing(tmp_path):
    r = make(tmp_path, recording_enabled=False)
    r.start()
    try:
        assert r.submit("echo", rid(), REQ, RESP) == "disabled"
        assert r.ready() == (True, "disabled")
        assert r._lanes == []
    finally:
        r.stop()


# ---------------------------------------------------------------------------- retention


def test_retention_by_bytes_removes_the_oldest_first(tmp_path):
    r = make(tmp_path)
    r.start()
    ids = []
    for _ in range(6):
        ids.append(rid())
        r.submit("echo", ids[-1], REQ, RESP)
        r.wait_idle(10)
    r.stop()
    sizes = [rrd_path(r, i).stat().st_size for i in ids]
    paths = [rrd_path(r, i) for i in ids]

    kept = make(tmp_path, retention_max_bytes=sum(sizes[3:]))
    kept.start()
    try:
        assert wait_until(lambda: sum(p.exists() for p in paths) == 3)
        assert [p.exists() for p in paths] == [False] * 3 + [True] * 3
        assert sample(kept, "asrs_recordings_removed_total", reason="bytes") == 3
        assert [kept.catalog.get(i) is None for i in ids] == [True] * 3 + [False] * 3
    finally:
        kept.stop()


def test_retention_by_age_removes_old_days(tmp_path):
    r = make(tmp_path)
    r.start()
    fresh = rid()
    r.submit("echo", fresh, REQ, RESP)
    r.wait_idle(10)
    r.stop()
    old_ns = time.time_ns() - int(40 * 86400e9)
    old_day = tmp_path / "rec" / day_of(old_ns)
    old_day.mkdir()
    old = rid()
    (old_day / f"{old}.rrd").write_bytes(rrd_path(r, fresh).read_bytes())
    (old_day / INDEX_FILE).write_text(
        json.dumps({"id": old, "endpoint": "echo", "created_ns": old_ns, "status": "kept"}) + "\n"
    )

    aged = make(tmp_path, retention_max_age_days=30)
    aged.start()
    try:
        assert wait_until(lambda: not old_day.exists())
        assert rrd_path(aged, fresh).exists()
        assert sample(aged, "asrs_recordings_removed_total", reason="age") == 1
    finally:
        aged.stop()
