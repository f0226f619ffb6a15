"""The ``asrs-motion`` console script: ``check`` on a good and a broken setup, ``export``."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from service.app import create_app
from service.settings import Settings
from tests.recording import rrd
from tests.servers import ROOT

PLAN = {"current_position": [0.0], "target_position": [2.0], "duration": 2.0, "n": 3.0}
SCRIPT = Path(sys.executable).parent / "asrs-motion"


def run(*args: str, **env: str) -> subprocess.CompletedProcess:
    full = {k: v for k, v in os.environ.items() if not k.startswith("ASRS_")}
    full.update(env)
    return subprocess.run([str(SCRIPT), *args], cwd=ROOT, env=full, capture_output=True,
                          text=True, timeout=120)  # fmt: skip


def test_the_console_script_is_installed():
    assert SCRIPT.exists(), "pip install -e '.[server]' installs asrs-motion next to python"
    out = run("--help")
    assert out.returncode == 0
    for command in ("serve", "render-worker", "export", "check"):
        assert command in out.stdout


def test_check_passes_on_a_good_setup_and_masks_the_key(tmp_path):
    out = run("check", ASRS_RECORDINGS_DIR=str(tmp_path / "rec"), ASRS_API_KEY="s3cret")
    assert out.returncode == 0, out.stdout + out.stderr
    lines = out.stdout.splitlines()
    assert [line.split()[0] for line in lines] == ["ok"] * 5
    assert "store: sqlite:" in out.stdout and "writable" in out.stdout
    assert "api_key=***" in out.stdout and "s3cret" not in out.stdout + out.stderr


def test_check_fails_on_a_broken_setup_and_says_what(tmp_path):
    blocker = tmp_path / "not-a-dir"
    blocker.write_text("x")
    out = run("check", ASRS_RECORDINGS_DIR=str(blocker / "rec"),
              ASRS_WAREHOUSE_FILE=str(tmp_path / "missing.json"))  # fmt: skip
    assert out.returncode == 1
    failed = [line for line in out.stdout.splitlines() if line.startswith("FAIL")]
    assert len(failed) == 2
    assert "store: cannot open it" in failed[0] and "not-a-dir" in failed[0]
    assert "warehouse" in failed[1] and "missing.json" in failed[1]


def test_check_says_when_rows_wait_and_no_worker_draws_them(tmp_path):
    settings = Settings(recordings_dir=tmp_path / "rec", warmup=False, render_workers=0)
    with TestClient(create_app(settings)) as client:
        assert client.post("/plan", json=PLAN).json()["recording"] == "kept"
    out = run("check", ASRS_RECORDINGS_DIR=str(tmp_path / "rec"))
    assert out.returncode == 1
    assert "FAIL  render workers: 0 seen" in out.stdout and "1 rows wait" in out.stdout


@pytest.mark.slow
def test_export_writes_the_recordings_a_reader_reads_back(tmp_path):
    settings = Settings(recordings_dir=tmp_path / "rec", warmup=False, render_workers=0)
    with TestClient(create_app(settings)) as client:
        ids = [client.post("/plan", json=PLAN).json()["recording_id"] for _ in range(3)]
        cycle = {"rack": {"length": 60.0, "height": 20.0},
                 "max_velocity": {"horizontal": 2.0, "vertical": 0.8}}  # fmt: skip
        other = client.post("/cycle-time", json=cycle).json()["recording_id"]
    out = run("export", "--endpoint", "plan", str(tmp_path / "out"),
              ASRS_RECORDINGS_DIR=str(tmp_path / "rec"))  # fmt: skip
    assert out.returncode == 0, out.stderr
    written = sorted(p.stem for p in (tmp_path / "out").glob("*.rrd"))
    assert written == sorted(ids) and other not in written  # pending ones were drawn for it
    assert all(rrd.read(tmp_path / "out" / f"{i}.rrd").complete for i in ids)
    out = run("export", "--limit", "1", str(tmp_path / "one"),
              ASRS_RECORDINGS_DIR=str(tmp_path / "rec"))  # fmt: skip
    assert [p.stem for p in (tmp_path / "one").glob("*.rrd")] == [other]  # the newest
