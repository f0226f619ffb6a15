"""Render workers as processes: standalone, killed mid-job, outliving a store outage, and the
service's own pool (a killed child is replaced; a signal to the group leaves shutdown to it).

SQLite and a real PostgreSQL server (``tests/pg.py``) both.
"""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from service.app import create_app
from service.recording.store import open_store
from service.recording.worker import Worker
from service.settings import Settings
from tests.pg import wait_for
from tests.recording import rrd

ROOT = Path(__file__).resolve().parents[2]
#: 10^6 sample values: a drawing that takes a second or more, long enough to be killed in
BIG_PLAN = {"current_position": [0.0] * 16, "target_position": [1.0] * 16, "duration": 10.0,
            "n": 3.0, "samples": 62_500}  # fmt: skip
SMALL_PLAN = {"current_position": [0.0], "target_position": [2.0], "duration": 2.0, "n": 3.0}


@pytest.fixture(params=["sqlite", "postgres"])
def settings(request, tmp_path):
    url = request.getfixturevalue("postgres").url if request.param == "postgres" else None
    return Settings(
        recordings_dir=tmp_path / "rec", database_url=url, warmup=False, render_workers=0
    )


def env_of(settings: Settings, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("ASRS_")}
    env.update(ASRS_RECORDINGS_DIR=str(settings.recordings_dir), ASRS_WARMUP="false", **extra)
    if settings.database_url:
        env["ASRS_DATABASE_URL"] = settings.database_url
    return env


def standalone(settings: Settings, *args: str, **extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "service.recording.worker", *args],
        cwd=ROOT,
        env=env_of(settings, **extra),
    )


def record(settings: Settings, *bodies: dict) -> list[str]:
    """Answer requests (nothing draws them: no render workers); their ids."""
    with TestClient(create_app(settings)) as client:
        ids = []
        for body in bodies:
            out = client.post("/plan", json=body).json()
            assert out["recording"] == "kept", out
            ids.append(out["recording_id"])
    return ids


def complete(store, row) -> bool:
    data = store.rrd(row)
    if data is None:
        return False
    if isinstance(data, bytes):
        path = Path(os.environ.get("TMPDIR", "/tmp")) / f"check-{row.id}.rrd"
        path.write_bytes(data)
        try:
            return rrd.is_complete(path)
        finally:
            path.unlink()
    return rrd.is_complete(data)


def test_a_fetch_while_another_worker_draws_the_row_answers_the_file_it_keeps(settings):
    """The on-demand drawing of a row another worker holds waits for that worker's file instead
    of answering a second drawing of its own: two drawings differ in bytes (the chunks' ids),
    so its answer would disagree with the kept file a ``HEAD`` or a later ``GET`` reports."""
    (rid,) = record(settings, SMALL_PLAN)
    store = open_store(settings)
    drawer, fetcher = Worker(settings, store=store), Worker(settings, store=store)
    try:
        job = store.claim_one(drawer.owner, rid, drawer.lease)
        assert job is not None  # the drawer holds the row: the fetcher cannot claim it
        answered = []
        fetch = threading.Thread(target=lambda: answered.append(fetcher.render_now(rid)))
        fetch.start()
        wait_for(lambda: store.get(rid).attempts >= 1 and fetch.is_alive(), 30, "the fetch")
        done = drawer.draw([job])
        store.finish(drawer.owner, done)
        fetch.join(30)
        assert not fetch.is_alive()
        row = store.get(rid)
        assert row.state == "kept" and row.attempts == 1  # drawn and kept once
        kept = store.rrd(row)
        kept = kept if isinstance(kept, bytes) else kept.read_bytes()
        got = answered[0] if isinstance(answered[0], bytes) else answered[0].read_bytes()
        assert got == kept == done[0].rrd
    finally:
        drawer.close()
        fetcher.close()
        store.close()


@pytest.mark.slow
@pytest.mark.timeout(180)
def test_a_worker_killed_mid_job_leaves_it_to_another_after_its_lease(settings):
    (big,) = record(settings, BIG_PLAN)
    store = open_store(settings)
    try:
        first = standalone(settings, ASRS_RENDER_LEASE_SECONDS="3")
        try:
            wait_for(lambda: store.get(big).lease_owner is not None, 180, "the first claim")
            os.kill(first.pid, signal.SIGSTOP)
            held = store.get(big)
            # still drawing (a drawing of 10^6 values takes seconds): the kill is mid-job
            assert held.state == "pending" and held.attempts == 1, held
            os.kill(first.pid, signal.SIGKILL)
        finally:
            first.kill()
            first.wait(10)
        worker = Worker(settings, store=store)
        try:
            assert worker.run_once() == 0  # the dead worker's lease still holds it
            wait_for(lambda: worker.run_once() == 1, 180, "the lease to expire")
        finally:
            worker.close()
        row = store.get(big)
        assert row.state == "kept" and row.attempts == 2 and row.lease_owner is None
        assert complete(store, row)
        if settings.database_url is None:  # one file, no temporary left by either worker
            day = store.file_path(row.id, row.created_ns).parent
            assert sorted(p.name for p in day.iterdir()) == [f"{big}.rrd"]
    finally:
        store.close()


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_a_standalone_worker_draws_what_is_pending_and_stops_on_sigterm(settings):
    ids = record(settings, *[SMALL_PLAN] * 5)
    worker = standalone(settings)
    store = open_store(settings)
    try:
        wait_for(lambda: all(store.get(i).state == "kept" for i in ids), 180, "the drawings")
        assert all(complete(store, store.get(i)) for i in ids)
        assert len(store.workers(within_seconds=30)) == 1
        worker.send_signal(signal.SIGTERM)
        assert worker.wait(20) == 0
    finally:
        worker.kill()
        worker.wait(10)
        store.close()


@pytest.mark.slow
@pytest.mark.timeout(180)
def test_the_services_workers_are_replaced_when_killed_and_ignore_a_group_signal(tmp_path):
    settings = Settings(recordings_dir=tmp_path / "rec", warmup=False, render_workers=2)
    with TestClient(create_app(settings)) as client:
        pool = client.app.state.recorder.pool
        store = client.app.state.recorder.store

        def working() -> list[int]:
            """The pool's workers that have said they are alive (past their start-up, signal
            dispositions in place)."""
            seen = {int(owner.split(":")[1]) for owner in store.workers(within_seconds=60)}
            return [pid for pid in pool.pids() if pid in seen]

        wait_for(lambda: len(working()) == 2, 180, "two render workers at work")
        (victim, other) = working()
        os.kill(victim, signal.SIGKILL)
        wait_for(lambda: pool.alive() == 2 and victim not in pool.pids(), 180, "a replacement")
        assert pool.restarts == 1
        os.kill(other, signal.SIGTERM)  # what a signal to the whole process group does to them
        ids = [client.post("/plan", json=SMALL_PLAN).json()["recording_id"] for _ in range(4)]
        assert client.app.state.recorder.wait_idle(60)
        assert other in pool.pids() and pool.restarts == 1
        store = client.app.state.recorder.store
        assert all(store.get(i).state == "kept" for i in ids)
        children = pool.pids()
    # the service stopped: its workers are gone
    for pid in children:
        wait_for(lambda pid=pid: not Path(f"/proc/{pid}").exists() or _zombie(pid), 20, "exit")


def _zombie(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] in "ZX"
    except OSError:
        return True


@pytest.mark.slow
@pytest.mark.timeout(180)
def test_a_worker_waits_out_a_store_outage(settings, request):
    """PostgreSQL stopped, or the SQLite file unwritable: the worker retries, then resumes."""
    (first,) = record(settings, SMALL_PLAN)
    worker = standalone(settings)
    store = open_store(settings)
    try:
        wait_for(lambda: store.get(first).state == "kept", 180, "the first drawing")
        with _outage(settings, request):
            wait_for(lambda: _failing(store), 10, "the outage")
            assert worker.poll() is None
        (second,) = record(settings, SMALL_PLAN)
        wait_for(lambda: store.get(second).state == "kept", 180, "a drawing after the outage")
        assert worker.poll() is None
    finally:
        worker.kill()
        worker.wait(10)
        store.close()


def _failing(store) -> bool:
    from service.recording.rows import StoreError

    try:
        store.probe()
    except StoreError:
        return True
    return False


class _outage:
    """Make the store unwritable for the ``with`` block."""

    def __init__(self, settings: Settings, request) -> None:
        self.settings = settings
        self.pg = request.getfixturevalue("postgres") if settings.database_url else None

    def __enter__(self):
        if self.pg is not None:
            self.pg.stop()
        else:
            self.db = Path(self.settings.recordings_dir) / "recordings.db"
            read_only(self.db)
        return self

    def __exit__(self, *exc):
        if self.pg is not None:
            self.pg.start()
        else:
            writable(self.db)


def _files(db: Path) -> list[Path]:
    # not the shared-memory file: SQLite maps it, and a mapping it cannot extend is a SIGBUS
    return [p for p in (db, db.with_name(db.name + "-wal")) if p.exists()]


def read_only(db: Path) -> None:
    """Make a database unwritable, even for root: an immutable attribute (``chattr +i``) on
    the file and its write-ahead log."""
    for path in _files(db):
        subprocess.run(["chattr", "+i", str(path)], check=True)


def writable(db: Path) -> None:
    for path in _files(db):
        subprocess.run(["chattr", "-i", str(path)], check=True)


def test_chattr_makes_a_database_read_only_for_this_user(tmp_path):
    """The outage tests rely on it: writes to an immutable file fail, reads still work."""
    db = tmp_path / "x.db"
    conn = sqlite3.connect(db)
    conn.execute("CREATE TABLE t (x)")
    conn.commit()
    conn.close()
    read_only(db)
    try:
        conn = sqlite3.connect(db)
        with pytest.raises(sqlite3.OperationalError):
            conn.execute("INSERT INTO t VALUES (1)")
            conn.commit()
        assert conn.execute("SELECT count(*) FROM t").fetchone() == (0,)
        conn.close()
    finally:
        writable(db)
