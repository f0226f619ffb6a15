"""A real service for tests: ``python -m service.serve`` on a free loopback port, its own
process group, its output in a log file; raw-socket helpers for HTTP-level tests."""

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


class Server:
    """The service with ``ASRS_*`` settings ``env`` (no warm-up, no render workers unless
    given), started and waited for (``/health``)."""

    def __init__(self, log: Path, host: str = "127.0.0.1", **env: str) -> None:
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.log = log
        full = {k: v for k, v in os.environ.items() if not k.startswith("ASRS_")}
        full.update(
            ASRS_WARMUP="false",
            ASRS_RENDER_WORKERS="0",
            ASRS_RECORDINGS_DIR=str(log.parent / f"rec-{self.port}"),
            HOST=host,
            PORT=str(self.port),
        )
        full.update(env)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "service.serve"],
            cwd=ROOT,
            env=full,
            stdout=log.open("ab"),
            stderr=subprocess.STDOUT,
            start_new_session=True,  # its own process group: a test can signal all of it
        )
        wait_for(self.healthy, 90, f"the service on port {self.port}")

    def healthy(self) -> bool:
        if self.proc.poll() is not None:
            raise AssertionError(f"service exited: {self.log.read_text()[-3000:]}")
        try:
            return httpx.get(self.base + "/health", timeout=1).status_code == 200
        except httpx.HTTPError:
            return False

    def connect(self, timeout: float = 10.0) -> socket.socket:
        s = socket.create_connection(("127.0.0.1", self.port), timeout=timeout)
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        return s

    def stop(self, timeout: float = 30.0) -> int:
        """SIGTERM to the server process (SIGKILL to the group if it does not stop)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(10)
        return self.proc.returncode


def read_reply(sock: socket.socket, limit: int = 1 << 20) -> bytes:
    """Everything the server sends until it closes the connection or ``limit`` bytes; raises
    ``TimeoutError`` when nothing comes within the socket's timeout."""
    out = b""
    while len(out) < limit:
        chunk = sock.recv(65536)
        if not chunk:
            break
        out += chunk
    return out


def read_one(sock: socket.socket) -> bytes:
    """One whole response (headers and a ``content-length`` body), leaving the connection open."""
    out = b""
    while b"\r\n\r\n" not in out:
        chunk = sock.recv(65536)
        if not chunk:
            return out
        out += chunk
    head, body = out.split(b"\r\n\r\n", 1)
    length = next(
        int(line.split(b":", 1)[1])
        for line in head.split(b"\r\n")
        if line.lower().startswith(b"content-length:")
    )
    while len(body) < length:
        body += sock.recv(65536)
    return head + b"\r\n\r\n" + body


def status_of(reply: bytes) -> int:
    """The status code of a raw HTTP reply (0 when there is none: the connection was closed)."""
    if not reply.startswith(b"HTTP/1."):
        return 0
    return int(reply.split(b" ", 2)[1])


def body_of(reply: bytes) -> bytes:
    return reply.split(b"\r\n\r\n", 1)[1] if b"\r\n\r\n" in reply else b""
