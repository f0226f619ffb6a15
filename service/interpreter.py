"""Answers from the kernels' Python source while numba compiles them: a server is useful in
seconds even with an empty numba cache.

With a stale or empty cache numba compiles the service's kernels for about a minute and a half
on 2 cores (docs/benchmarks.md, "First start"); ``service.app.Warmup`` does that in a child
process. Meanwhile every recorded endpoint is computed here: in one helper process started with
``NUMBA_DISABLE_JIT=1``, where each ``@njit`` function is the plain Python function it
decorates, so the same source runs interpreted on numpy arrays. The answers are the compiled
ones (tests/api/test_interpreted.py: every example of every endpoint and a 10,000-obstacle
scene, bit for bit); they take longer for loop-heavy requests (the README's examples take 2-50 ms,
a 10,000-obstacle scene ~0.3 s) and one request at a time, which is why this serves only
until the warm-up has loaded every kernel (``/ready`` says ``"interpreted": true`` meanwhile).

The helper is a ``concurrent.futures`` process pool of one process, spawned (a fork of a
threaded server is unsafe, and would inherit the compiling numba). Nothing numba-related is
imported before its initializer has disabled the JIT: this module imports only the standard
library, and the endpoints are imported inside the helper, after the switch.
"""

from __future__ import annotations

import asyncio
import multiprocessing.context
import os
import sys
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

__all__ = ["BrokenProcessPool", "Interpreter"]


class _Spawn(multiprocessing.context.SpawnContext):
    """The spawn context, keeping the processes it starts (to kill them at stop: an executor
    only waits for its running calls, and one may be a long request)."""

    def __init__(self) -> None:
        super().__init__()
        self.processes: list[multiprocessing.process.BaseProcess] = []

    def Process(self, *args: Any, **kwargs: Any):
        process = super().Process(*args, **kwargs)
        self.processes.append(process)
        return process


def _interpret(parent: int) -> None:
    """The helper's initializer: killed with its server, numba's JIT off, then the endpoints
    imported (interpreted)."""
    from service.recording.children import die_with

    die_with(parent)  # the server's thread that started it: its lifespan's (the main thread)
    if any(name == "numba" or name.startswith("numba.") for name in sys.modules):
        raise RuntimeError("numba was imported before its JIT could be disabled")
    os.environ["NUMBA_DISABLE_JIT"] = "1"
    import service.endpoints  # noqa: F401


def _compute(name: str, body: Any, warehouse: Any) -> Any:
    from service.endpoints import ENDPOINTS

    return ENDPOINTS[name].compute(body, warehouse)


def _loaded() -> bool:
    return "service.endpoints" in sys.modules


class Interpreter:
    """The helper process: :meth:`start`, :meth:`compute` each request, :meth:`stop`."""

    def __init__(self) -> None:
        self._context = _Spawn()
        self._executor = ProcessPoolExecutor(
            max_workers=1,
            mp_context=self._context,
            initializer=_interpret,
            initargs=(os.getpid(),),
        )
        self.started: Future | None = None

    def start(self) -> None:
        """Spawn the helper now (its imports take a second or two), from the calling thread,
        which must live as long as the helper (``die_with``); requests sent meanwhile wait."""
        self.started = self.call(_loaded)

    @property
    def processes(self) -> list[multiprocessing.process.BaseProcess]:
        """The helper processes started (one: a pool whose process died stays broken)."""
        return list(self._context.processes)

    @property
    def ready(self) -> bool:
        """Whether the helper is up and has imported the endpoints."""
        started = self.started
        return started is not None and started.done() and started.exception() is None

    def call(self, fn: Callable[..., Any], *args: Any) -> Future:
        """``fn(*args)`` in the helper (``fn`` importable by name, the arguments picklable);
        ``BrokenProcessPool`` when the helper died or was stopped."""
        try:
            return self._executor.submit(fn, *args)
        except RuntimeError as exc:  # after stop: "cannot schedule new futures after shutdown"
            raise BrokenProcessPool(str(exc)) from exc

    async def compute(self, name: str, body: Any, warehouse: Any) -> Any:
        """``ENDPOINTS[name].compute(body, warehouse)`` in the helper; raises what it raises,
        or ``BrokenProcessPool`` when the helper died or was stopped."""
        return await asyncio.wrap_future(self.call(_compute, name, body, warehouse))

    def stop(self, wait: bool) -> None:
        """Let the calls in flight and queued finish (``wait``), or kill the helper at once
        (the server is stopping): those calls then fail with ``BrokenProcessPool``."""
        self._executor.shutdown(wait=wait)
        for process in self._context.processes:
            if process.is_alive():
                process.kill()
                process.join()
