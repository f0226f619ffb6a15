"""Every example in README.md runs verbatim against a real server (uvicorn on loopback).

The examples address ``127.0.0.1:8000`` (what ``make serve`` listens on); the test serves on a
free port and rewrites only that address. Shell blocks run with ``curl`` made to fail on HTTP
errors; a Python block's trailing ``# ...`` comment lines, when present after a ``print``, are
the expected output.
"""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
BLOCK = re.compile(r"```(sh|bash|python)\n(.*?)```", re.S)
NOT_RUN = ("make ", "docker ", "rerun ", ".venv/bin/rerun", "PORT=", "pip ")


def examples() -> list[tuple[str, str]]:
    found = []
    for lang, code in BLOCK.findall(README):
        if lang == "python":
            if "127.0.0.1:8000" in code:
                found.append((lang, code))
        elif "127.0.0.1:8000" in code and not code.lstrip().startswith(NOT_RUN):
            found.append(("sh", code))
    return found


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    port = free_port()
    env = {**os.environ, "ASRS_RECORDINGS_DIR": str(tmp_path_factory.mktemp("rec"))}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "uvicorn",
            "--factory",
            "service.app:create_app",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
        ],
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                if httpx.get(base + "/ready", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            time.sleep(0.2)
        else:
            pytest.fail("server did not become ready within 60 s")
        yield f"127.0.0.1:{port}"
    finally:
        proc.terminate()
        proc.wait(timeout=20)


def expected_output(code: str) -> str | None:
    lines = code.rstrip("\n").splitlines()
    tail = []
    while lines and lines[-1].startswith("# "):
        tail.insert(0, lines.pop()[2:])
    if tail and lines and lines[-1].lstrip().startswith("print("):
        return "\n".join(tail)
    return None


CASES = examples()


def test_readme_has_examples_for_every_endpoint():
    text = "\n".join(code for _, code in CASES)
    for path in ("/cycle-time", "/plan", "/distance", "/recordings"):
        assert path in text, f"README has no runnable example for {path}"


@pytest.mark.slow
@pytest.mark.parametrize("lang, code", CASES, ids=[f"{i}-{l}" for i, (l, _) in enumerate(CASES)])
def test_readme_example_runs_verbatim(server, tmp_path, lang, code):
    code = code.replace("127.0.0.1:8000", server)
    if lang == "sh":
        # curl fails on HTTP errors, unless the example asks for the status code itself
        script = (
            'curl() { case " $* " in *" -w "*|*" -f"*|*" -sf"*) command curl "$@";; '
            '*) command curl --fail-with-body "$@";; esac; }\nset -eo pipefail\n' + code
        )
        proc = subprocess.run(
            ["bash", "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=60
        )
    else:
        proc = subprocess.run(
            [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=60
        )
    assert proc.returncode == 0, f"stdout:\n{proc.stdout[-2000:]}\nstderr:\n{proc.stderr[-2000:]}"
    want = expected_output(code) if lang == "python" else None
    if want is not None:
        assert proc.stdout.strip() == want.strip()
