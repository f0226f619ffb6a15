"""The service's side of the record: commit a row per request, serve recordings, keep it tidy.

On the request path (:meth:`Recorder.record`), the request and response bodies become a
pending row, committed before the answer (on the event loop, rows of concurrent requests
together; through a group-commit thread for SQLite with ``synchronous = FULL``: see
:mod:`service.recording.committer`): from then on the answer's ``"kept"`` is a promise the
store keeps through a SIGKILL (SPEC §13). The commit is the request's only cost: the row is
drawn later by a render worker (:mod:`service.recording.worker`), never by the request.
``"dropped"`` is answered only when the pending rows' bodies are over ``pending_max_bytes``
(the workers are far behind); ``"failed"`` when the store cannot be written: the request is
answered all the same, and while the store is faulted no commit is tried (each would wait for
a dead database): a probe each second clears the fault when the store is back.

``fetch`` serves a recording: a kept row's bytes, or, for a row not drawn yet, a drawing made
on demand in this process (one thread owns Rerun here, as in a worker). Maintenance (each
second, in a thread): probe a faulted store, refresh the pending estimate, and apply retention
(by age and by total size, oldest first). The service's own render workers are child
processes (:class:`service.recording.pool.WorkerPool`), ``render_workers`` of them.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import logging
import shutil
import tempfile
import threading
import time
import weakref
from pathlib import Path
from typing import Any

from service.metrics import Metrics, StoreCollector, multiprocess
from service.recording.committer import AsyncCommitter, Committer, LoopCommitter
from service.recording.pool import WorkerPool
from service.recording.rows import Row, StoreError
from service.recording.store import Store, open_store
from service.settings import Settings

log = logging.getLogger("asrs_motion.recorder")

#: [s] maintenance period: fault probe and pending estimate.
MAINTENANCE_PERIOD = 1.0
#: [s] retention period.
RETENTION_PERIOD = 10.0
#: [s] a render worker that has not said it is alive for this long is not counted.
WORKER_SEEN = 10.0


class Recorder:
    """One serving process's recorder; see the module docstring."""

    def __init__(self, settings: Settings, metrics: Metrics | None = None) -> None:
        self.settings = settings
        self.enabled = settings.recording_enabled
        self.metrics = metrics
        self.store: Store | None = None
        self.fault: str | None = None
        self.pool: WorkerPool | None = None
        self._pending_bytes = 0
        self._pending_rows = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._maintenance: threading.Thread | None = None
        self._last_retention = 0.0
        self._next_refresh = 0.0
        self._metrics_dir: str | None = None
        self._on_demand: concurrent.futures.ThreadPoolExecutor | None = None
        self._on_demand_worker: Any = None
        self._committer: Committer | None = None
        self._loop_committers: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        if metrics is not None:
            metrics.add_collector(StoreCollector(self._scrape))

    # -- life ---------------------------------------------------------------------------------

    def start(self) -> None:
        if not self.enabled:
            return
        self._open()
        count = self.settings.render_workers
        if count > 0:
            if not multiprocess():
                self._metrics_dir = tempfile.mkdtemp(prefix="asrs-render-metrics-")
                if self.metrics is not None:
                    self.metrics.read_children(self._metrics_dir)
            self.pool = WorkerPool(self.settings, count, self._metrics_dir)
            self.pool.start()
        self._maintenance = threading.Thread(
            target=self._maintain, name="recorder-maintenance", daemon=True
        )
        self._maintenance.start()

    def stop(self) -> None:
        self._stop.set()
        if self.pool is not None:
            self.pool.stop()
        if self._maintenance is not None:
            self._maintenance.join(5.0)
        if self._committer is not None:
            self._committer.stop()
        if self._on_demand is not None:
            self._on_demand.submit(self._close_on_demand).result(10.0)
            self._on_demand.shutdown(wait=True)
        if self.store is not None:
            self.store.close()
        if self._metrics_dir is not None:
            shutil.rmtree(self._metrics_dir, ignore_errors=True)

    def _open(self) -> None:
        try:
            self.store = open_store(self.settings, request_path=True)
        except StoreError as exc:
            self._set_fault(f"cannot open the store: {exc}")
        else:
            if self.store.blocking and self.store.async_inserter() is None:
                self._committer = Committer(self.store)
            self._refresh()

    def _set_fault(self, reason: str) -> None:
        if self.fault is None:
            log.error("recordings are not kept until the store is back: %s", reason)
        self.fault = reason

    # -- the request path ---------------------------------------------------------------------

    async def record(
        self,
        endpoint: str,
        rid: str,
        request: bytes,
        response: bytes,
        correlation_id: str | None = None,
    ) -> str:
        """Commit the row of an answered request; what the answer says of its recording.

        ``correlation_id`` is the client's own id of the request, kept with the row.

        An embedded store commits on the event loop, the rows of one loop iteration together
        (tens of microseconds: less than a hop to a thread); PostgreSQL from the loop too, on
        a connection of the loop's own, the rows that came in during the previous batch
        together; SQLite with ``synchronous = FULL`` through the committer thread
        (``service.recording.committer``).
        """
        refused = self._refuse(endpoint, len(request) + len(response))
        if refused is not None:
            return refused
        row = (rid, endpoint, time.time_ns(), request, response, correlation_id)
        try:
            if self._committer is not None:
                await asyncio.wrap_future(self._committer.submit(row))
            else:
                await self._loop_committer().commit(row)
        except (StoreError, RuntimeError) as exc:
            return self._failed(endpoint, len(request) + len(response), exc)
        if self.metrics is not None:
            self.metrics.recordings_kept.labels(endpoint).inc()
        return "kept"

    def _loop_committer(self) -> LoopCommitter | AsyncCommitter:
        """The running loop's group commit (one per loop: a test client runs several)."""
        loop = asyncio.get_running_loop()
        committer = self._loop_committers.get(loop)
        if committer is None:
            store = self._require()
            inserter = store.async_inserter()
            if inserter is not None:
                committer = AsyncCommitter(inserter)
            else:
                committer = LoopCommitter(store, store.locked_timeout)
            self._loop_committers[loop] = committer
        return committer

    async def close_loop(self) -> None:
        """Close what the running loop's group commit holds (its connection): at shutdown,
        from the loop, before :meth:`stop`."""
        committer = self._loop_committers.pop(asyncio.get_running_loop(), None)
        if isinstance(committer, AsyncCommitter):
            await committer.close()

    def opt_out(self, endpoint: str) -> str:
        """A request whose client asked for no recording (``X-Record: false``): counted, no row."""
        if self.metrics is not None:
            self.metrics.recordings_opted_out.labels(endpoint).inc()
        return "disabled"

    def _refuse(self, endpoint: str, size: int) -> str | None:
        """Why this request's row is not even tried (disabled, faulted, over the cap), or None
        (then its size is counted as pending)."""
        if not self.enabled:
            return "disabled"
        m = self.metrics
        if self.fault is not None or self.store is None:
            if m is not None:
                m.recordings_failed.labels(endpoint, "recorder").inc()
            return "failed"
        with self._lock:
            if self._pending_bytes + size > self.settings.pending_max_bytes:
                if m is not None:
                    m.recordings_dropped.labels(endpoint).inc()
                return "dropped"
            self._pending_bytes += size
            self._pending_rows += 1
        return None

    def _failed(self, endpoint: str, size: int, exc: Exception) -> str:
        with self._lock:
            self._pending_bytes -= size
            self._pending_rows -= 1
        self._set_fault(str(exc))
        if self.metrics is not None:
            self.metrics.recordings_failed.labels(endpoint, "store").inc()
        return "failed"

    # -- reading ------------------------------------------------------------------------------

    def _require(self) -> Store:
        if self.store is None:
            raise StoreError(self.fault or "recording is disabled")
        return self.store

    def page(self, **filters: Any) -> tuple[list[Row], int, tuple[int, str] | None]:
        """A page of the listing (nothing is recorded while recording is disabled)."""
        if not self.enabled:
            return [], 0, None
        return self._require().page(**filters)

    def get(self, rid: str) -> Row | None:
        if not self.enabled:
            return None
        return self._require().get(rid)

    async def fetch(self, rid: str) -> tuple[Row | None, bytes | Path | None]:
        """A row and its recording (bytes, or the path of its file): drawn now if it is pending,
        or if a kept row's file is gone. ``(None, None)`` for an unknown id."""
        row = await asyncio.to_thread(self.get, rid)
        if row is None or row.state == "failed":
            return row, None
        if row.state == "kept":
            data = await asyncio.to_thread(self._require().rrd, row)
            if data is not None:
                return row, data
        data = await asyncio.wrap_future(self._on_demand_pool().submit(self._draw_now, row))
        return (await asyncio.to_thread(self.get, rid)) or row, data

    def _on_demand_pool(self) -> concurrent.futures.ThreadPoolExecutor:
        with self._lock:
            if self._on_demand is None:
                self._on_demand = concurrent.futures.ThreadPoolExecutor(
                    1, thread_name_prefix="render-on-demand"
                )
            return self._on_demand

    def _draw_now(self, row: Row) -> bytes | Path | None:
        """Draw ``row`` in this process's one Rerun thread."""
        if self._on_demand_worker is None:
            from service.recording.worker import Worker

            self._on_demand_worker = Worker(self.settings, store=self._require())
        worker = self._on_demand_worker
        data = worker.render_now(row.id) if row.state == "pending" else worker.redraw(row.id)
        if data is not None and self.metrics is not None:
            self.metrics.recordings_on_demand.labels(row.endpoint).inc()
        return data

    def _close_on_demand(self) -> None:
        if self._on_demand_worker is not None:
            self._on_demand_worker.close()

    # -- health -------------------------------------------------------------------------------

    def ready(self) -> tuple[bool, dict[str, Any]]:
        """Whether requests are recorded now, and the recorder's state for ``/ready``."""
        if not self.enabled:
            return True, {"state": "disabled"}
        state: dict[str, Any] = {
            "state": "faulted" if self.fault else "ok",
            "store": self.store.url if self.store is not None else None,
            "fault": self.fault,
            "pending": self._pending_rows,
            "pending_bytes": self._pending_bytes,
            "render_workers_started": self.pool.alive() if self.pool is not None else 0,
        }
        return self.fault is None, state

    def _scrape(self) -> dict[str, Any] | None:
        if not self.enabled:
            return None
        out: dict[str, Any] = {"healthy": self.fault is None}
        if self.store is not None and self.fault is None:
            with contextlib.suppress(StoreError):
                out["stats"] = self.store.stats()
                out["workers"] = self.store.workers(WORKER_SEEN)
        return out

    def wait_idle(self, timeout: float = 30.0) -> bool:
        """Wait until no row is pending (tests); False at ``timeout``."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with contextlib.suppress(StoreError):
                if self._require().pending()[0] == 0:
                    return True
            time.sleep(0.02)
        return False

    # -- maintenance --------------------------------------------------------------------------

    def _maintain(self) -> None:
        while not self._stop.wait(MAINTENANCE_PERIOD):
            try:
                self._maintain_once()
            except Exception:  # maintenance must outlive anything it meets
                log.exception("recorder maintenance failed")

    def _maintain_once(self) -> None:
        if self.store is None:
            self._open()
            if self.store is None:
                return
        if self.fault is not None:
            try:
                self.store.probe()
            except StoreError:
                return
            log.info("the store is writable again: recordings are kept")
            self.fault = None
        if time.monotonic() >= self._next_refresh:
            started = time.monotonic()
            self._refresh()
            # a backlog of 10^5 rows takes tens of milliseconds to count: at most 2 % of a core
            self._next_refresh = started + max(
                MAINTENANCE_PERIOD, 50 * (time.monotonic() - started)
            )
        self.store.checkpoint()
        if time.monotonic() - self._last_retention >= RETENTION_PERIOD:
            self._last_retention = time.monotonic()
            self.retention()

    def _refresh(self) -> None:
        """The pending estimate from the store (commits update it between refreshes)."""
        try:
            rows, size = self._require().pending()
        except StoreError as exc:
            self._set_fault(str(exc))
            return
        with self._lock:
            self._pending_rows, self._pending_bytes = rows, size

    def retention(self) -> None:
        """Remove rows older than the age limit, then the oldest beyond the size limit."""
        store = self._require()
        max_age_ns = int(self.settings.retention_max_age_days * 86_400e9)
        by_age = store.remove_older_than(time.time_ns() - max_age_ns)
        by_bytes = store.remove_oldest_beyond(self.settings.retention_max_bytes)
        if self.metrics is not None:
            self.metrics.recordings_removed.labels("age").inc(len(by_age))
            self.metrics.recordings_removed.labels("bytes").inc(len(by_bytes))
        if by_age or by_bytes:
            log.info("retention removed %d old and %d over-size", len(by_age), len(by_bytes))
