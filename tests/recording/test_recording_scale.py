"""The service at scale on one store: several uvicorn workers on SQLite, several replicas and a
standalone render worker on PostgreSQL, processes killed mid-burst, the database going away.

Every test starts real processes (``python -m service.serve``, ``python -m
service.recording.worker``) and a real PostgreSQL server (``tests/pg.py``); a client keeps
32 connections busy. Slow (tens of seconds each); they run in CI.
"""

from __future__ import annotations

import asyncio
import itertools
import os
import signal
import subprocess
import sys
import threading
from collections import Counter
from pathlib import Path

import httpx
import pytest

from service.recording.store import open_store
from service.settings import Settings
from tests.pg import wait_for
from tests.recording import rrd
from tests.servers import Service

ROOT = Path(__file__).resolve().parents[2]
CYCLE = {
    "rack": {"length": 100.0, "height": 30.0},
    "max_velocity": {"horizontal": 3.0, "vertical": 1.0},
    "jobs": [{"kind": "single", "location": [40.0, 12.0]}],
}
PLAN = {"current_position": [0.0, 0.0], "target_position": [10.0, 4.0],
        "max_velocity": [2.0, 1.0], "max_acceleration": [1.0, 1.0]}  # fmt: skip
BODIES = (("cycle-time", CYCLE), ("plan", PLAN))


async def burst(bases, total: int, connections: int = 32, at=None) -> tuple[list[str], Counter]:
    """``total`` requests spread over ``bases`` on ``connections`` connections; the recording
    ids the answers acknowledged, and a count of the recording states answered. ``at`` maps an
    answer count to a callback (run once, when that many answers are in)."""
    acked: list[str] = []
    states: Counter = Counter()
    todo = iter(range(total))
    done = itertools.count(1)
    at = dict(at or {})
    clients = [
        httpx.AsyncClient(base_url=b, limits=httpx.Limits(max_connections=connections))
        for b in bases
    ]

    async def one_connection(k: int) -> None:
        for i in todo:
            endpoint, body = BODIES[i % len(BODIES)]
            for attempt in range(len(clients)):  # a load balancer: a dead replica, the next
                client = clients[(k + attempt) % len(clients)]
                try:
                    r = await client.post(f"/{endpoint}", json=body, timeout=30)
                    break
                except httpx.HTTPError:
                    states["no answer"] += 1  # a killed replica: this client got no promise
            else:
                continue
            assert r.status_code == 200, r.text
            out = r.json()
            states[out["recording"]] += 1
            if out["recording"] == "kept":
                assert r.headers["x-recording-id"] == out["recording_id"]
                acked.append(out["recording_id"])
            callback = at.pop(next(done), None)
            if callback is not None:
                callback()

    try:
        await asyncio.gather(*(one_connection(k) for k in range(connections)))
    finally:
        for c in clients:
            await c.aclose()
    return acked, states


def assert_all_kept_once(store, acked: list[str], check_files, unanswered: int = 0) -> None:
    """Every acknowledged id is one kept row; besides them, at most the ``unanswered``
    requests (a replica killed between its commit and its answer) left rows."""
    assert len(set(acked)) == len(acked), "an id was acknowledged twice"
    rows = {rid: store.get(rid) for rid in acked}
    assert all(row is not None for row in rows.values()), "an acknowledged row is missing"
    not_kept = {rid: row.state for rid, row in rows.items() if row.state != "kept"}
    assert not_kept == {}
    assert len(acked) <= store.page(limit=1)[1] <= len(acked) + unanswered
    for rid, row in rows.items():
        check_files(rid, row)


def assert_drawn_and_kept_once(rec: Path, acked: list[str], unanswered: int) -> None:
    """Once the render workers have drawn every row of the embedded store in ``rec``:
    :func:`assert_all_kept_once`, each file complete and of its row's size."""
    store = open_store(Settings(recordings_dir=rec))
    wait_for(lambda: store.pending()[0] == 0, 300, "the render workers to catch up")

    def file_complete(rid, row):
        path = store.rrd(row)
        assert path is not None and path.stat().st_size == row.size, rid
        assert rrd.is_complete(path), rid

    try:
        assert_all_kept_once(store, acked, file_complete, unanswered)
    finally:
        store.close()


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_two_uvicorn_workers_on_sqlite_keep_5000_requests_exactly_once(tmp_path):
    rec = tmp_path / "rec"
    log = tmp_path / "service.log"
    service = Service(log, workers=2, ASRS_RECORDINGS_DIR=str(rec))
    try:
        acked, states = asyncio.run(burst([service.base], 5000))
        store = open_store(Settings(recordings_dir=rec))
        wait_for(lambda: store.pending()[0] == 0, 300, "the render workers to catch up")
        metrics = httpx.get(service.base + "/metrics").text
    finally:
        code = service.stop()
    assert code == 0
    assert states == Counter(kept=5000)

    def file_complete(rid, row):
        path = store.rrd(row)
        assert path is not None and path.stat().st_size == row.size
        assert rrd.is_complete(path), rid

    try:
        assert_all_kept_once(store, acked, file_complete)
    finally:
        store.close()
    text = log.read_text()
    assert "database is locked" not in text and "Traceback" not in text, text[-3000:]
    # both uvicorn workers' counters in one exposition (prometheus multiprocess mode)
    kept = sum(
        float(line.rsplit(" ", 1)[1])
        for line in metrics.splitlines()
        if line.startswith("asrs_recordings_kept_total{")
    )
    assert kept == 5000


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_two_replicas_and_a_worker_on_postgres_survive_killing_one_of_each(tmp_path, postgres):
    env = {"ASRS_DATABASE_URL": postgres.url, "ASRS_RENDER_WORKERS": "0"}
    a = Service(tmp_path / "a.log", ASRS_RECORDINGS_DIR=str(tmp_path / "a"), **env)
    b = Service(tmp_path / "b.log", ASRS_RECORDINGS_DIR=str(tmp_path / "b"), **env)
    worker_env = {k: v for k, v in os.environ.items() if not k.startswith("ASRS_")}
    worker_env.update(ASRS_DATABASE_URL=postgres.url, ASRS_RENDER_LEASE_SECONDS="5")
    spawn = [sys.executable, "-m", "service.recording.worker"]
    workers = [subprocess.Popen(spawn, cwd=ROOT, env=worker_env) for _ in range(2)]
    try:
        acked, states = asyncio.run(
            burst([a.base, b.base], 1200, at={400: b.kill, 600: workers[0].kill})
        )
        assert b.proc.poll() == -signal.SIGKILL and workers[0].wait(10) == -signal.SIGKILL
        assert states["kept"] == len(acked) == 1200 and set(states) <= {"kept", "no answer"}
        store = open_store(Settings(database_url=postgres.url))
        wait_for(lambda: store.pending()[0] == 0, 300, "the surviving worker to catch up")

        def downloadable_from_a(rid, row):
            r = httpx.get(f"{a.base}/recordings/{rid}", timeout=30)
            assert r.status_code == 200 and len(r.content) == row.size, rid
            path = tmp_path / "check.rrd"
            path.write_bytes(r.content)
            assert rrd.is_complete(path), rid

        try:
            assert_all_kept_once(store, acked, downloadable_from_a, states["no answer"])
        finally:
            store.close()
    finally:
        for w in workers:
            w.kill()
            w.wait(10)
        assert a.stop() == 0
        b.stop()


@pytest.mark.slow
@pytest.mark.timeout(300)
@pytest.mark.parametrize("database", ["sqlite", "postgres"])
def test_with_the_database_gone_requests_are_answered_and_it_all_recovers(
    tmp_path, request, database
):
    from tests.recording.test_render_workers import read_only, writable

    rec = tmp_path / "rec"
    env = {"ASRS_RECORDINGS_DIR": str(rec)}
    pg = None
    if database == "postgres":
        pg = request.getfixturevalue("postgres")
        env["ASRS_DATABASE_URL"] = pg.url
    service = Service(tmp_path / "service.log", **env)
    try:
        before, _ = asyncio.run(burst([service.base], 50, connections=4))
        if pg is not None:
            pg.stop()
        else:
            read_only(rec / "recordings.db")
        try:
            _, states = asyncio.run(burst([service.base], 60, connections=4))
            assert states["failed"] >= 50, states  # answered, and saying it was not kept
            ready = httpx.get(service.base + "/ready", timeout=10)
            assert ready.status_code == 503 and ready.json()["recorder"]["state"] == "faulted"
        finally:
            if pg is not None:
                pg.start()
            else:
                writable(rec / "recordings.db")
        wait_for(
            lambda: httpx.get(service.base + "/ready", timeout=10).status_code == 200,
            30,
            "the service to see the store back",
        )
        after, states = asyncio.run(burst([service.base], 50, connections=4))
        assert states == Counter(kept=50)
        for rid in before + after:
            r = httpx.get(f"{service.base}/recordings/{rid}", timeout=30)
            assert r.status_code == 200, (rid, r.text)
    finally:
        assert service.stop() == 0


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_two_services_on_one_recordings_dir_one_restarted_under_load(tmp_path):
    """Two services share one embedded store; one is stopped and started again while both are
    loaded: neither takes the other's work, every id either acknowledged is kept once."""
    rec = tmp_path / "rec"
    a = Service(tmp_path / "a.log", ASRS_RECORDINGS_DIR=str(rec))
    b = Service(tmp_path / "b.log", ASRS_RECORDINGS_DIR=str(rec))
    restarted = []
    starting = threading.Thread(
        target=lambda: restarted.append(Service(tmp_path / "b2.log", ASRS_RECORDINGS_DIR=str(rec)))
    )

    def restart_b() -> None:
        b.kill()  # SIGKILL: its render workers die with it, mid-batch
        starting.start()  # and a new one starts while the load goes on (on a, meanwhile)

    try:
        acked, states = asyncio.run(burst([a.base, b.base], 1500, at={500: restart_b}))
        starting.join(120)
        assert restarted and set(states) <= {"kept", "no answer"}
        assert states["kept"] == len(acked) == 1500
        more, _ = asyncio.run(burst([restarted[0].base], 200))
        assert_drawn_and_kept_once(rec, acked + more, states["no answer"])
    finally:
        assert a.stop() == 0
        for s in restarted:
            assert s.stop() == 0
    for log in tmp_path.glob("*.log"):
        assert "database is locked" not in log.read_text()


def uvicorn_workers(pid: int) -> set[int]:
    """The uvicorn worker processes of the server ``pid`` (multiprocessing's spawned children;
    the render workers are ``-m service.recording.worker``)."""
    found = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            parent = int(stat.read_text().rsplit(")", 1)[1].split()[1])
            cmdline = (stat.parent / "cmdline").read_bytes()
        except (OSError, ValueError, IndexError):
            continue  # gone meanwhile
        if parent == pid and b"spawn_main" in cmdline:
            found.add(int(stat.parent.name))
    return found


def connections_on(pid: int, port: int) -> int:
    """How many established TCP connections to ``port`` the process ``pid`` holds."""
    sockets = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            sockets.add(target[8:-1])
    established = set()
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        fields = line.split()
        if int(fields[1].rsplit(":", 1)[1], 16) == port and fields[3] == "01":
            established.add(fields[9])
    return len(sockets & established)


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_a_uvicorn_worker_killed_under_load_is_respawned_and_nothing_acknowledged_is_lost(
    tmp_path,
):
    """``ASRS_WORKERS=2``: one uvicorn worker is SIGKILLed mid-burst; uvicorn starts another on
    the same store, and every id either acknowledged is kept once, its file complete."""
    rec = tmp_path / "rec"
    service = Service(tmp_path / "service.log", workers=2, ASRS_RECORDINGS_DIR=str(rec))
    try:
        wait_for(lambda: len(uvicorn_workers(service.proc.pid)) == 2, 60, "two uvicorn workers")
        victims: list[int] = []
        held: list[int] = []

        def kill_the_busier() -> None:  # the one serving connections (it may be both)
            pids = uvicorn_workers(service.proc.pid)
            victims.append(max(pids, key=lambda p: connections_on(p, service.port)))
            held.append(connections_on(victims[0], service.port))
            os.kill(victims[0], signal.SIGKILL)

        acked, states = asyncio.run(burst([service.base], 2000, at={600: kill_the_busier}))
        victim = victims[0]
        wait_for(
            lambda: (now := uvicorn_workers(service.proc.pid)) and len(now) == 2
            and victim not in now,
            120,
            "uvicorn to replace the killed worker",
        )  # fmt: skip
        assert set(states) <= {"kept", "no answer"} and states["kept"] == len(acked) >= 1000
        # the kill hit a worker holding the burst's connections; whether one of them had a
        # request in flight at that instant is the scheduler's call (a client slower than the
        # server often has none there: its next request goes to the survivor), so the requests
        # cut ("no answer") may be none
        assert held[0] > 0
        # and the service goes on answering and recording after the respawn
        more, more_states = asyncio.run(burst([service.base], 400))
        assert more_states == Counter(kept=400)
        assert_drawn_and_kept_once(rec, acked + more, states["no answer"])
    finally:
        assert service.stop() == 0
    assert "database is locked" not in service.log.read_text()
