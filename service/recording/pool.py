"""The service's own render workers: child processes, started, watched and stopped here.

Each child is ``python -m service.recording.worker --child`` (see that module): it gets the
service's settings (not the environment's: the worker draws with the warehouse the service
serves) on its stdin, and stdin stays open as its lifeline. To stop the children the pool closes
their stdin; they finish their batch and exit. They ignore SIGTERM and SIGINT, so a signal to
the whole process group (systemd, ``docker stop``, Ctrl-C) leaves the shutdown to the service.
A child that exits on its own (killed, crashed) is replaced, at most every ``RESTART_DELAY``
seconds; what it held is claimed again when its lease expires.
"""

from __future__ import annotations

import contextlib
import logging
import subprocess
import threading
import time

from service.metrics import MULTIPROC_ENV
from service.recording.children import child_env, spawn
from service.settings import Settings

log = logging.getLogger("asrs_motion.pool")

#: [s] how often the pool looks for children that exited.
WATCH_PERIOD = 0.5
#: [s] the least time between two starts of one worker slot.
RESTART_DELAY = 2.0
#: [s] at stop, how long children may take to finish their batch before they are killed. Short:
#: a server stops within 2 s of its SIGTERM at any time (a worker still starting, at idle
#: priority behind a compiling numba, took 3 s to finish a batch), and a killed worker loses
#: nothing (the rows it held are claimed again when their lease expires, or drawn on demand).
STOP_TIMEOUT = 1.0


class WorkerPool:
    """``count`` render worker processes for one store."""

    def __init__(self, settings: Settings, count: int, metrics_dir: str | None = None) -> None:
        self.settings = settings
        self.count = count
        extra = {MULTIPROC_ENV: metrics_dir} if metrics_dir else {}
        self.env = child_env(**extra)
        self.procs: list[subprocess.Popen | None] = [None] * count
        self.started = [0.0] * count
        self.restarts = 0
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._watcher: threading.Thread | None = None

    def start(self) -> None:
        for slot in range(self.count):
            self._start(slot)
        self._watcher = threading.Thread(target=self._watch, name="render-pool", daemon=True)
        self._watcher.start()

    def _start(self, slot: int) -> None:
        self.started[slot] = time.monotonic()
        try:
            proc = spawn("service.recording.worker", "--child", env=self.env)
            proc.stdin.write(
                self.settings.model_dump_json(exclude={"api_key", "metrics_key"}).encode() + b"\n"
            )
            proc.stdin.flush()
        except OSError:
            log.exception("cannot start a render worker")
            return
        self.procs[slot] = proc

    def _watch(self) -> None:
        while not self._stop.wait(WATCH_PERIOD):
            with self._lock:
                if self._stop.is_set():
                    return
                for slot, proc in enumerate(self.procs):
                    if proc is not None and proc.poll() is None:
                        continue
                    if time.monotonic() - self.started[slot] < RESTART_DELAY:
                        continue
                    if proc is not None:
                        log.warning(
                            "render worker %d exited (code %s); starting another",
                            proc.pid,
                            proc.returncode,
                        )
                        self.restarts += 1
                    self._start(slot)

    def alive(self) -> int:
        return sum(1 for p in self.procs if p is not None and p.poll() is None)

    def pids(self) -> list[int]:
        return [p.pid for p in self.procs if p is not None and p.poll() is None]

    def stop(self, timeout: float = STOP_TIMEOUT) -> None:
        """Ask every child to stop (stdin closed), then kill those still running at ``timeout``."""
        with self._lock:
            self._stop.set()
        if self._watcher is not None:
            self._watcher.join(WATCH_PERIOD * 4)
        for proc in self.procs:
            if proc is not None:
                with contextlib.suppress(OSError, ValueError):
                    proc.stdin.close()
        deadline = time.monotonic() + timeout
        for proc in self.procs:
            if proc is None:
                continue
            try:
                proc.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                log.warning(
                    "render worker %d did not stop in %.1f s; killing it", proc.pid, timeout
                )
                proc.kill()
                proc.wait(5.0)
