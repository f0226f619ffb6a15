"""Real servers for tests: the service as ``make serve`` runs it, on a free loopback port."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import httpx

from tests.pg import wait_for

ROOT = Path(__file__).resolve().parent.parent


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Service:
    """``python -m service.serve`` (or ``uvicorn --factory FACTORY``) on a free port, its output
    in ``log``, in a process group of its own (so that a test can signal all of it)."""

    def __init__(self, log: Path, workers: int = 1, factory: str | None = None, **env: str) -> None:
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.log = log
        full = {k: v for k, v in os.environ.items() if not k.startswith("ASRS_")}
        full.update(ASRS_WARMUP="false", PORT=str(self.port), ASRS_WORKERS=str(workers), **env)
        cmd = [sys.executable, "-m", "service.serve"]
        if factory is not None:
            cmd = [sys.executable, "-m", "uvicorn", "--factory", factory,
                   "--host", "127.0.0.1", "--port", str(self.port)]  # fmt: skip
        self.proc = subprocess.Popen(
            cmd, cwd=ROOT, env=full, stdout=log.open("ab"), stderr=subprocess.STDOUT,
            start_new_session=True,
        )  # fmt: skip
        wait_for(self.healthy, 90, f"the service on port {self.port}")

    def healthy(self) -> bool:
        if self.proc.poll() is not None:
            raise AssertionError(f"service exited: {self.log.read_text()[-3000:]}")
        try:
            return httpx.get(self.base + "/health", timeout=1).status_code == 200
        except httpx.HTTPError:
            return False

    def kill(self) -> None:
        """SIGKILL the whole service: the server process and every worker it started."""
        os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait(10)

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(30)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(10)
        return self.proc.returncode
