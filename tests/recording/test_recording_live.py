"""Optional live view (``ASRS_RERUN_URL``): recordings also reach a running Rerun viewer, and a
viewer that is not there costs the recorder nothing."""

from __future__ import annotations

import signal
import socket
import subprocess
import time
import uuid
import warnings
from pathlib import Path

import pytest
import rerun_cli
from rerun.chunk import RrdReader

from service.recorder import Recorder
from service.settings import Settings
from tests.recording import rrd
from tests.recording.test_recording_recorder import REQ, RESP, rrd_path

RERUN = Path(rerun_cli.__file__).parent / "rerun"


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
            rerun_url=f"rerun+http://127.0.0.1:{port}/proxy",
        )
        r = Recorder(settings)
        r.start()
        ids = [uuid.uuid4().hex for _ in range(3)]
        try:
            assert [r.submit("echo", i, REQ, RESP) for i in ids] == ["kept"] * 3
            assert r.wait_idle(60)
        finally:
            r.stop()  # drains, then closes the live link (the helper flushes and exits)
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
    assert all(rrd.read(rrd_path(r, i)).complete for i in ids)


@pytest.mark.timeout(120)
def test_an_unreachable_viewer_does_not_fault_the_recorder(tmp_path):
    settings = Settings(
        recordings_dir=tmp_path / "rec",
        warmup=False,
        rerun_url=f"rerun+http://127.0.0.1:{free_port()}/proxy",  # nobody listens
    )
    r = Recorder(settings)
    r.start()
    try:
        ids = [uuid.uuid4().hex for _ in range(60)]
        started = time.monotonic()
        assert [r.submit("echo", i, REQ, RESP) for i in ids] == ["kept"] * 60
        assert r.wait_idle(60)
        elapsed = time.monotonic() - started
        assert r.ready()[0], r.ready()
        assert all(rrd.is_complete(rrd_path(r, i)) for i in ids)
    finally:
        r.stop()
    print(f"60 recordings with an unreachable live viewer: {elapsed:.1f} s")
