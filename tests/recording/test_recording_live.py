"""Optional live view (``ASRS_RERUN_URL``): recordings also reach a running Rerun viewer, and a
viewer that is not there costs the render worker nothing."""

from __future__ import annotations

import signal
import socket
import subprocess
import time
import warnings
from pathlib import Path

import pytest
import rerun_cli
from fastapi.testclient import TestClient
from rerun.chunk import RrdReader

from service.app import create_app
from service.recording.worker import Worker
from service.settings import Settings
from tests.recording import rrd

RERUN = Path(rerun_cli.__file__).parent / "rerun"


PLAN = {"current_position": [0.0], "target_position": [1.0], "duration": 1.0, "n": 3.0}


def recorded(settings: Settings, count: int) -> list[str]:
    """``count`` answered requests, not drawn yet (the app starts no render workers)."""
    with TestClient(create_app(settings.model_copy(update={"rerun_url": None}))) as client:
        return [client.post("/plan", json=PLAN).json()["recording_id"] for _ in range(count)]


def drawn(settings: Settings) -> tuple[list, Worker]:
    """Draw what is pending with a worker of ``settings`` (its live link included)."""
    worker = Worker(settings)
    worker.drain()
    rows = [worker.store.get(r.id) for r in worker.store.page(limit=1000)[0]]
    return rows, worker


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_recordings_are_streamed_to_a_running_viewer(tmp_path):
    """A `rerun --save` receiver stands in for the viewer: what it receives is saved."""
    port = free_port()
    received = tmp_path / "received.rrd"
    viewer = subprocess.Popen(
        [str(RERUN), "--bind", "127.0.0.1", "--port", str(port), "--save", str(received)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.1)
        settings = Settings(
            recordings_dir=tmp_path / "rec",
            warmup=False,
            render_workers=0,
            rerun_url=f"rerun+http://127.0.0.1:{port}/proxy",
        )
        ids = recorded(settings, 3)
        rows, worker = drawn(settings)
        worker.close()  # closes the live link: the helper flushes and exits
        assert {r.id for r in rows if r.state == "kept"} == set(ids)
    finally:
        viewer.send_signal(signal.SIGINT)
        try:
            viewer.wait(15)
        except subprocess.TimeoutExpired:
            viewer.kill()
            viewer.wait(5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a receiver stopped by a signal may leave no footer
        streamed = {s.recording_id for s in RrdReader(received).recordings()}
    assert set(ids) <= streamed


@pytest.mark.timeout(120)
def test_an_unreachable_viewer_does_not_fault_the_recorder(tmp_path):
    settings = Settings(
        recordings_dir=tmp_path / "rec",
        warmup=False,
        render_workers=0,
        rerun_url=f"rerun+http://127.0.0.1:{free_port()}/proxy",  # nobody listens
    )
    ids = recorded(settings, 60)
    started = time.monotonic()
    rows, worker = drawn(settings)
    elapsed = time.monotonic() - started
    try:
        assert sorted(r.id for r in rows if r.state == "kept") == sorted(ids)
        assert all(rrd.is_complete(worker.store.rrd(r)) for r in rows)
    finally:
        worker.close()
    print(f"60 recordings with an unreachable live viewer: {elapsed:.1f} s")
