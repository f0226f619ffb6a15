"""A real server, SIGKILLed mid-burst: every recording id a client received exists, complete.

And the leak test: thousands of recordings drawn in one process keep threads and memory flat.
Both are slow (tens of seconds) and run in CI (``.ci/run`` runs the whole suite).
"""

from __future__ import annotations

import asyncio
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

from service.recording.sqlite import SqliteStore
from service.recording.worker import Worker
from tests.recording import rrd

ROOT = Path(__file__).resolve().parents[2]
JOB_BODY = {
    "rack": {"length": 100.0, "height": 30.0},
    "max_velocity": {"horizontal": 3.0, "vertical": 1.0},
    "max_acceleration": {"horizontal": 0.5, "vertical": 0.5},
    "load_unload_time": 10.0,
    "jobs": [
        {"kind": "single", "location": [40.0, 12.0]},
        {"kind": "dual", "store": [20.0, 20.0], "retrieve": [66.0, 6.0]},
    ],
}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(recordings: Path, port: int, log: Path) -> subprocess.Popen:
    env = {
        **os.environ,
        "ASRS_RECORDINGS_DIR": str(recordings),
        "ASRS_WARMUP": "false",
        "ASRS_API_KEY": "",
    }
    env.pop("ASRS_API_KEY")
    cmd = [sys.executable, "-m", "uvicorn", "--factory", "service.app:create_app",
           "--host", "127.0.0.1", "--port", str(port), "--log-level", "warning"]  # fmt: skip
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=log.open("ab"), stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"server exited: {log.read_text()[-2000:]}")
        try:
            if httpx.get(f"http://127.0.0.1:{port}/health", timeout=1).status_code == 200:
                return proc
        except httpx.HTTPError:
            time.sleep(0.1)
    proc.kill()
    raise RuntimeError("server did not start")


async def burst(
    port: int, total: int, concurrency: int, kill_after: int, proc
) -> tuple[list[str], int]:
    """Fire ``total`` requests; SIGKILL the server once ``kill_after`` answers are in. The ids
    received, and how many requests got no answer."""
    received: list[str] = []
    unanswered = 0
    todo = iter(range(total))
    limits = httpx.Limits(max_connections=concurrency)
    async with httpx.AsyncClient(base_url=f"http://127.0.0.1:{port}", limits=limits) as client:

        async def worker() -> None:
            nonlocal unanswered
            for _ in todo:
                try:
                    r = await client.post("/cycle-time", json=JOB_BODY, timeout=10)
                except httpx.HTTPError:
                    unanswered += 1  # the server is gone: this client got no promise
                    continue
                assert r.status_code == 200, r.text
                out = r.json()
                if out["recording"] == "kept":
                    assert r.headers["x-recording-id"] == out["recording_id"]
                    received.append(out["recording_id"])
                if len(received) == kill_after and proc.poll() is None:
                    proc.send_signal(signal.SIGKILL)

        await asyncio.gather(*(worker() for _ in range(concurrency)))
    return received, unanswered


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_sigkill_mid_burst_loses_no_acknowledged_recording(tmp_path):
    recordings = tmp_path / "rec"
    port = free_port()
    log = tmp_path / "server.log"
    proc = start_server(recordings, port, log)
    workers = _children(proc.pid)  # the render worker processes
    assert len(workers) == 2, workers
    try:
        received, unanswered = asyncio.run(
            burst(port, total=900, concurrency=24, kill_after=450, proc=proc)
        )
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    assert proc.returncode == -signal.SIGKILL
    assert len(received) >= 450
    # The orphaned render workers see their stdin close and exit (they do not keep drawing).
    deadline = time.monotonic() + 20
    while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(pid) for pid in workers), "orphaned render worker still running"
    store = SqliteStore(recordings)
    try:
        rows = {rid: store.get(rid) for rid in received}
    finally:
        store.close()
    assert all(row is not None for row in rows.values()), "an acknowledged row was lost"
    pending_at_kill = [rid for rid, row in rows.items() if row.state == "pending"]

    port = free_port()
    proc = start_server(recordings, port, log)
    try:
        base = f"http://127.0.0.1:{port}"
        for rid in received:  # a pending one is drawn by the fetch if no worker did yet
            r = httpx.get(f"{base}/recordings/{rid}", timeout=30)
            assert r.status_code == 200, (rid, r.status_code, r.text)
        listing = httpx.get(f"{base}/recordings", params={"limit": 1000}, timeout=10).json()
    finally:
        proc.terminate()
        proc.wait(30)
    incomplete = [rid for rid in received if not rrd.is_complete(_path(recordings, rid))]
    assert incomplete == []
    assert len(set(received)) == len(received)  # each id acknowledged once
    # besides them, at most the requests in flight at the kill (committed, never answered)
    assert len(received) <= listing["count"] <= len(received) + min(unanswered, 24)
    # The kill really left work for the restart (else this test proves nothing).
    assert pending_at_kill, "the render workers had caught up before the kill; burst harder"
    print(
        f"kill test: {len(received)} acknowledged, {len(pending_at_kill)} not yet drawn at the "
        "SIGKILL, all drawn after the restart, 0 lost"
    )


def _children(pid: int) -> list[int]:
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        kids = [
            int(k)
            for task in Path(f"/proc/{pid}/task").iterdir()
            for k in (task / "children").read_text().split()
        ]
        if kids:
            return kids
        time.sleep(0.1)
    return []


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")


def _path(recordings: Path, rid: str) -> Path:
    (path,) = recordings.glob(f"*/{rid}.rrd")
    return path


def _rss_mib() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS")


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_two_thousand_recordings_keep_threads_and_memory_flat(client):
    bodies = [
        ("cycle-time", JOB_BODY),
        ("plan", {"current_position": [0.0, 1.0], "target_position": [4.0, -2.0],
                  "max_velocity": 1.0, "max_acceleration": 0.5, "compare_n": [2, 3, 4]}),
        ("distance", {"a": {"shape": {"kind": "box", "half_extents": [0.5, 0.5, 0.5]},
                            "position": [0, 0, 0]},
                      "b": {"shape": {"kind": "convex",
                                      "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]},
                            "position": [2, 0, 0]}}),
    ]  # fmt: skip
    recorder = client.app.state.recorder
    worker = Worker(recorder.settings, store=recorder.store)  # one process draws them all

    def run(count: int) -> None:
        for k in range(count):
            endpoint, body = bodies[k % len(bodies)]
            r = client.post(f"/{endpoint}", json=body)
            assert r.status_code == 200 and r.json()["recording"] == "kept", r.text
            if k % 100 == 99:
                worker.drain()
        worker.drain()

    try:
        run(300)  # warm-up: layouts built, allocator and caches settled
        threads0, rss0 = len(os.listdir("/proc/self/task")), _rss_mib()
        run(2000)
        threads1, rss1 = len(os.listdir("/proc/self/task")), _rss_mib()
    finally:
        worker.close()
    assert recorder.store.stats()["kept"] == 2300
    assert threads1 <= threads0 + 1, (threads0, threads1)
    # send_blueprint per recording would add ~2 threads and ~0.5 MiB each (>1 GiB here)
    assert rss1 - rss0 < 60, (rss0, rss1)
    print(f"leak test: threads {threads0} -> {threads1}, RSS {rss0:.0f} -> {rss1:.0f} MiB")
