"""Render workers: claim pending rows, draw their recordings, keep the files (SPEC §13).

A worker loops: claim up to ``BATCH`` pending rows with a lease (the store's locking makes the
claim exclusive), validate their bodies again with the endpoint registry's models, draw them
(``service.recording.render``, the only Rerun user), and mark them kept with their bytes, all in
one short transaction. A worker that dies holds its rows only until their lease expires; then
another claims them (the row's ``attempts`` counts the claims: a row claimed ``MAX_ATTEMPTS``
times without being finished is given up as failed, so a recording that kills its worker cannot
kill every worker in turn). A render that raises is retried by the next claim, and given up
after the last attempt. Rendering is deterministic, so a row drawn twice (a lease that expired
under a slow worker) gives the same file; only the lease holder saves it.

Run on its own, wherever the database is reachable::

    python -m service.recording.worker        # ASRS_* settings from the environment

It stops after its current batch on SIGTERM or SIGINT. The service starts its own workers as
children (``ASRS_RENDER_WORKERS``, see :mod:`service.recording.pool`): ``--child`` reads the
settings from its stdin's first line, runs only on CPU time the requests leave idle, and exits
when its stdin closes (the service stopped, or died).
"""

from __future__ import annotations

import argparse
import gc
import logging
import os
import signal
import socket
import sys
import threading
import time
import uuid
from pathlib import Path
from typing import Any

from service.endpoints import ENDPOINTS
from service.recording.rows import Done, Job, StoreError
from service.recording.store import MAX_ATTEMPTS, Store, open_store
from service.settings import Settings

log = logging.getLogger("asrs_motion.worker")

#: Rows claimed at once (one claim and one finishing transaction for all of them).
BATCH = 8
#: [s] how often an idle worker looks for new rows.
IDLE_POLL = 0.05
#: [s] how often a worker says it is alive, and looks for rows given up by dead workers.
HEARTBEAT = 2.0
#: [s] the longest a fetch waits for another worker drawing the same row (then draws its own
#: copy without keeping it: that worker may have died holding the lease)
ON_DEMAND_WAIT = 5.0
#: [s] back-off while the store cannot be reached (doubling up to the last).
RETRY_DELAYS = (0.2, 0.5, 1.0, 2.0, 5.0)
#: niceness of the service's own workers where the idle scheduling class is not available
CHILD_NICENESS = 19


class Worker:
    """Draws pending rows of one store; used from one thread (Rerun's rule, NOTES.md)."""

    def __init__(
        self,
        settings: Settings,
        store: Store | None = None,
        metrics: Any = None,
        owner: str | None = None,
    ) -> None:
        self.settings = settings
        self._owns_store = store is None
        self.store = store if store is not None else open_store(settings)
        self.metrics = metrics
        self.owner = owner or f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:8]}"
        self.lease = settings.render_lease_seconds
        self._renderer: Any = None
        self._live: Any = None
        if settings.rerun_url:
            from service.recording.live import LiveLink

            self._live = LiveLink(settings.rerun_url)

    # -- drawing ------------------------------------------------------------------------------

    @property
    def renderer(self) -> Any:
        """The renderer, made on first use (importing Rerun takes a second)."""
        if self._renderer is None:
            from service.recording.render import RenderContext, Renderer
            from service.warehouse import load_warehouse

            warehouse = load_warehouse(self.settings.warehouse_file)
            self._renderer = Renderer(RenderContext(warehouse=warehouse))
            gc.freeze()  # Rerun's ~10^5 long-lived objects: out of every later collection
        return self._renderer

    def _parse(self, job: Job) -> Any:
        """The row as a render job: its bodies validated again by the endpoint's models."""
        from service.recording.render import RenderJob

        endpoint = ENDPOINTS.get(job.endpoint)
        if endpoint is None:
            raise ValueError(f"no endpoint {job.endpoint!r} in the registry")
        return RenderJob(
            id=job.id,
            endpoint=job.endpoint,
            created_ns=job.created_ns,
            request=endpoint.parse_request(job.request),
            response=endpoint.parse_response(job.response),
        )

    def draw(self, jobs: list[Job]) -> list[Done]:
        """Draw claimed rows; a row that cannot be drawn is released (or given up) here."""
        parsed, done = [], []
        for job in jobs:
            try:
                parsed.append((job, self._parse(job)))
            except Exception as exc:  # a body the models no longer accept: nothing to retry
                self._give_up(job, f"its bodies do not validate: {exc}", final=True)
        if not parsed:
            return done
        started = time.perf_counter()
        try:
            results = self.renderer.render_many([p for _, p in parsed])
        except Exception:
            log.exception("rendering a batch failed; drawing its rows one by one")
            results = []
            for _, p in parsed:
                try:
                    results.append(self.renderer.render(p))
                except Exception as exc:
                    results.append(exc)
        seconds = (time.perf_counter() - started) / len(parsed)
        for (job, _), result in zip(parsed, results, strict=True):
            if isinstance(result, Exception):
                log.error("recording %s could not be drawn: %s", job.id, result)
                self._give_up(
                    job, f"{type(result).__name__}: {result}", job.attempts >= MAX_ATTEMPTS
                )
                continue
            done.append(Done(job.id, job.created_ns, result.rrd, result.visuals_error))
            if self.metrics is not None:
                self.metrics.rendered(job.endpoint, len(result.rrd), seconds, result.visuals_error)
        return done

    def _give_up(self, job: Job, error: str, final: bool) -> None:
        self.store.release(self.owner, job.id, error, final)
        if final and self.metrics is not None:
            self.metrics.given_up(job.endpoint)

    def run_once(self, limit: int = BATCH) -> int:
        """Claim, draw and keep up to ``limit`` rows; how many were claimed."""
        jobs = self.store.claim(self.owner, limit, self.lease)
        if not jobs:
            return 0
        done = self.draw(jobs)
        if done:
            kept = set(self.store.finish(self.owner, done))
            for d in done:
                if d.id in kept and self._live is not None:
                    self._live.send(d.rrd)
        return len(jobs)

    def drain(self) -> int:
        """Render until nothing is pending (tests, and a standalone ``--drain``); rows drawn."""
        total = 0
        while (n := self.run_once()) > 0:
            total += n
        return total

    def render_now(self, rid: str) -> bytes | Path | None:
        """A recording now (fetching a pending row): drawn and kept if nobody else holds the
        row; if another worker is drawing it, the file that worker keeps (waited for up to
        :data:`ON_DEMAND_WAIT`, then drawn here without keeping it); None if no such row.

        Serving a second drawing of its own would answer other bytes than the kept file (the
        chunks' ids differ from one drawing to the next): a ``HEAD`` or a later ``GET`` would
        then disagree with this answer's length.
        """
        deadline = time.monotonic() + min(ON_DEMAND_WAIT, self.lease)
        pause = 0.002
        while True:
            job = self.store.claim_one(self.owner, rid, self.lease)
            if job is not None:
                done = self.draw([job])
                if done:
                    self.store.finish(self.owner, done)
                    return done[0].rrd
                return None
            row = self.store.get(rid)
            if row is None or row.state == "failed":
                return None
            if row.state == "kept":
                data = self.store.rrd(row)
                if data is not None:
                    return data
                return self.redraw(rid)  # kept, but its file is gone
            if time.monotonic() >= deadline:
                break
            time.sleep(pause)  # the other worker is drawing it: milliseconds, usually
            pause = min(2 * pause, 0.05)
        job = self.store.job(rid)
        if job is None:
            return None
        return self.renderer.render(self._parse(job)).rrd

    def redraw(self, rid: str) -> bytes | None:
        """A kept row's bytes drawn again, and kept again (its file was lost)."""
        job = self.store.job(rid)
        if job is None:
            return None
        rendered = self.renderer.render(self._parse(job))
        self.store.restore(Done(job.id, job.created_ns, rendered.rrd, rendered.visuals_error))
        return rendered.rrd

    # -- the loop -----------------------------------------------------------------------------

    def run(self, stop: threading.Event) -> None:
        """Render until ``stop`` is set; store faults are waited out, never fatal."""
        faults = 0
        next_beat = 0.0
        while not stop.is_set():
            try:
                if time.monotonic() >= next_beat:
                    self.store.heartbeat(self.owner)
                    for rid in self.store.give_up_exhausted():
                        log.error("recording %s given up: its workers stopped drawing it", rid)
                    next_beat = time.monotonic() + HEARTBEAT
                claimed = self.run_once()
            except StoreError as exc:
                delay = RETRY_DELAYS[min(faults, len(RETRY_DELAYS) - 1)]
                if faults == 0:
                    log.warning("the store failed (%s); retrying every few seconds", exc)
                faults += 1
                stop.wait(delay)
                continue
            if faults:
                log.info("the store is back after %d failed attempts", faults)
                faults = 0
            if claimed == 0:
                stop.wait(IDLE_POLL)

    def close(self) -> None:
        if self._live is not None:
            self._live.close()
        if self._renderer is not None:
            self._renderer.close()
        if self._owns_store:
            self.store.close()


def _open_worker(settings: Settings, stop: threading.Event, metrics: Any) -> Worker | None:
    """A worker on the store, waiting (with back-off) while the store cannot be opened."""
    faults = 0
    while not stop.is_set():
        try:
            return Worker(settings, metrics=metrics)
        except StoreError as exc:
            if faults == 0:
                log.warning("cannot open the store (%s); retrying", exc)
            stop.wait(RETRY_DELAYS[min(faults, len(RETRY_DELAYS) - 1)])
            faults += 1
    return None


def _lowest_priority() -> None:
    """Run only on CPU the requests leave idle (Linux ``SCHED_IDLE``; elsewhere nice 19): under
    a burst the rows wait in the store, and they are drawn as soon as the load lets up."""
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    except (AttributeError, OSError):
        os.nice(CHILD_NICENESS)


def _watch_stdin(stop: threading.Event) -> None:
    """Set ``stop`` when stdin closes: the parent asked us to stop, or died."""
    try:
        while sys.stdin.buffer.read(4096):
            pass
    finally:
        stop.set()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m service.recording.worker",
        description="Draw the recordings of pending rows, wherever the store is reachable.",
    )
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--drain", action="store_true", help="render what is pending, then exit")
    args = parser.parse_args(argv)
    stop = threading.Event()
    if args.child:
        settings = Settings.model_validate_json(sys.stdin.buffer.readline())
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)  # the service stops us by closing stdin
        _lowest_priority()
        threading.Thread(target=_watch_stdin, args=(stop,), daemon=True).start()
    else:
        settings = Settings()
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop.set())
    logging.basicConfig(
        level=settings.log_level.upper(), format="%(levelname)s render-worker: %(message)s"
    )
    from service.metrics import RenderMetrics

    worker = _open_worker(settings, stop, RenderMetrics.for_worker())
    if worker is None:
        return 0
    try:
        if args.drain:
            worker.drain()
        else:
            worker.run(stop)
    finally:
        worker.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
