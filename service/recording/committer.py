"""Group commit: the rows of concurrent requests committed together, by one thread.

For a store whose commit waits for the disk or the network (PostgreSQL; SQLite with
``synchronous = FULL``), a request hands its row to the committer and awaits its future; the
committer thread commits everything that arrived while the previous transaction was in flight,
in one transaction. Under load, a few commits (round trips, log flushes) serve many requests;
with one request at a time, a batch is that one row. A failed transaction fails every request
of its batch (each answers ``"failed"``), none is half-kept.
"""

from __future__ import annotations

import concurrent.futures
import logging
import threading
from collections import deque

from service.recording.store import Store

log = logging.getLogger("asrs_motion.committer")

#: Rows and body bytes of one transaction at most.
BATCH_ROWS = 256
BATCH_BYTES = 8 * 1024 * 1024

#: (id, endpoint, created_ns, request, response, correlation_id)
Row = tuple[str, str, int, bytes, bytes, str | None]


class Committer:
    """One thread committing the rows handed to :meth:`submit`, in batches."""

    def __init__(self, store: Store) -> None:
        self.store = store
        self._queue: deque[tuple[Row, concurrent.futures.Future]] = deque()
        self._ready = threading.Condition()
        self._stopped = False
        self._thread = threading.Thread(target=self._run, name="committer", daemon=True)
        self._thread.start()

    def submit(self, row: Row) -> concurrent.futures.Future:
        """The row's future: done when committed (or raising the store's error)."""
        future: concurrent.futures.Future = concurrent.futures.Future()
        with self._ready:
            if self._stopped:
                raise RuntimeError("the committer is stopped")
            self._queue.append((row, future))
            self._ready.notify()
        return future

    def _take(self) -> list[tuple[Row, concurrent.futures.Future]]:
        with self._ready:
            while not self._queue and not self._stopped:
                self._ready.wait()
            batch, size = [], 0
            while self._queue and len(batch) < BATCH_ROWS and size < BATCH_BYTES:
                item = self._queue.popleft()
                batch.append(item)
                size += len(item[0][3]) + len(item[0][4])
            return batch

    def _run(self) -> None:
        while batch := self._take():
            try:
                self.store.insert_many([row for row, _ in batch])
            except Exception as exc:  # each request of the batch is answered "failed"
                for _, future in batch:
                    future.set_exception(exc)
            else:
                for _, future in batch:
                    future.set_result(None)

    def stop(self) -> None:
        """Commit what was handed in, then stop the thread."""
        with self._ready:
            self._stopped = True
            self._ready.notify()
        self._thread.join(30.0)
