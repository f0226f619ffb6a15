"""Group commit: the rows of concurrent requests committed together.

On PostgreSQL, each event loop has an :class:`AsyncCommitter`: one connection of its own,
driven by the loop (psycopg's asyncio connection), and one ``COPY`` for the rows that came in
while the previous one was in flight. It replaced a committer thread, which handed the GIL to
and from the loop at every round trip, and whose batches each took a connection from the pool,
checked it with a query, and opened and committed a transaction around pipelined inserts:
batches of 8 rows cost 59 us of the client's CPU and 67 us of the server's per row that way,
33 and 47 us as one ``COPY`` (measured alone, one connection, PostgreSQL 15).

For SQLite with ``synchronous = FULL`` (its commit waits for the disk), a request hands its
row to the :class:`Committer` thread and awaits its future; the thread commits everything that
arrived while the previous transaction was in flight, in one transaction. Either way, under
load a few commits (round trips, log flushes) serve many requests; with one request at a time,
a batch is that one row.

An embedded store that does not wait for the disk (SQLite, ``synchronous = NORMAL``) commits on
the event loop instead (:class:`LoopCommitter`), tens of microseconds, less than a hop to a
thread: the rows that the loop's requests hand in during one of its iterations are committed
together at its end. While another process holds the database's write lock, the loop goes on
serving and the batch is tried again shortly (never SQLite's busy handler, which sleeps a
millisecond and more with the loop stalled).

Either way a failed transaction fails every request of its batch (each answers ``"failed"``),
none is half-kept, and no request is answered before its row is committed.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import logging
import threading
import time
from collections import deque
from collections.abc import Awaitable, Callable

from service.recording.rows import StoreError
from service.recording.store import Store

log = logging.getLogger("asrs_motion.committer")

#: Rows and body bytes of one transaction at most.
BATCH_ROWS = 256
BATCH_BYTES = 8 * 1024 * 1024

#: (id, endpoint, created_ns, request, response, correlation_id)
Row = tuple[str, str, int, bytes, bytes, str | None]


def _take(queue: deque) -> list:
    """The next batch of ``(row, future)`` items: at most :data:`BATCH_ROWS` and about
    :data:`BATCH_BYTES` of bodies."""
    batch, size = [], 0
    while queue and len(batch) < BATCH_ROWS and size < BATCH_BYTES:
        item = queue.popleft()
        batch.append(item)
        size += len(item[0][3]) + len(item[0][4])
    return batch


def _settle(batch: list[tuple[Row, asyncio.Future]], exc: BaseException | None) -> None:
    for _, future in batch:
        if future.done():  # its request was cancelled (the client left): the row stays
            continue
        if exc is None:
            future.set_result(None)
        else:
            future.set_exception(exc)


class AsyncCommitter:
    """Group commit on one event loop through an async ``insert(rows)`` (PostgreSQL's
    :class:`~service.recording.postgres.AsyncInserter`): :meth:`commit` returns when the row
    is committed, or raises the store's error. One batch is in flight at a time; the rows
    handed in meanwhile are the next batch."""

    def __init__(self, insert: Callable[[list[Row]], Awaitable[None]]) -> None:
        self._insert = insert
        self._batch: deque[tuple[Row, asyncio.Future]] = deque()
        self._task: asyncio.Task | None = None

    async def commit(self, row: Row) -> None:
        loop = asyncio.get_running_loop()
        future = loop.create_future()
        self._batch.append((row, future))
        if self._task is None:
            self._task = loop.create_task(self._run())
        await future

    async def _run(self) -> None:
        try:
            while self._batch:
                batch = _take(self._batch)
                try:
                    await self._insert([row for row, _ in batch])
                except asyncio.CancelledError:  # the loop is closing
                    _settle(batch, RuntimeError("the committer stopped"))
                    raise
                except Exception as exc:  # each request of the batch is answered "failed"
                    _settle(batch, exc)
                else:
                    _settle(batch, None)
        finally:
            self._task = None

    async def close(self) -> None:
        """Wait for the batch in flight and what is queued, then close the inserter's
        connection (if it has one)."""
        while self._task is not None:
            await asyncio.wait({self._task})
        close = getattr(self._insert, "close", None)
        if close is not None:
            await close()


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
            return _take(self._queue)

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


#: [s] the first and the longest wait between tries of a batch while the database is locked
LOCKED_RETRY_MIN, LOCKED_RETRY_MAX = 5e-5, 2e-3


class LoopCommitter:
    """Group commit on one event loop (module docstring): :meth:`commit` returns when the row
    is committed, or raises the store's error. ``locked_timeout`` [s]: how long a batch waits
    for another process's write lock before it fails."""

    def __init__(self, store: Store, locked_timeout: float) -> None:
        self.store = store
        self.locked_timeout = locked_timeout
        self._batch: deque[tuple[Row, asyncio.Future]] = deque()
        self._scheduled = False
        self._locked_since: float | None = None
        self._delay = LOCKED_RETRY_MIN

    async def commit(self, row: Row) -> None:
        loop = asyncio.get_running_loop()
        future = loop.create_future()
        self._batch.append((row, future))
        if not self._scheduled:
            # a callback, run after what the loop has ready now: the rows handed in by this
            # iteration's other requests join the batch
            self._scheduled = True
            loop.call_soon(self._flush, loop)
        await future

    def _flush(self, loop: asyncio.AbstractEventLoop) -> None:
        self._scheduled = False
        while self._batch:
            batch = _take(self._batch)
            try:
                committed = self.store.try_insert_many([row for row, _ in batch])
                if not committed and self._locked_too_long():
                    raise StoreError(f"the database stayed locked for {self.locked_timeout} s")
            except Exception as exc:  # each request of the batch is answered "failed"
                self._settle(batch, exc)
                continue
            if not committed:  # another process writes: serve the loop, try again shortly
                self._batch.extendleft(reversed(batch))
                self._scheduled = True
                loop.call_later(self._delay, self._flush, loop)
                self._delay = min(2.0 * self._delay, LOCKED_RETRY_MAX)
                return
            self._settle(batch, None)

    def _locked_too_long(self) -> bool:
        now = time.monotonic()
        if self._locked_since is None:
            self._locked_since = now
        return now - self._locked_since > self.locked_timeout

    def _settle(self, batch: list[tuple[Row, asyncio.Future]], exc: Exception | None) -> None:
        self._locked_since, self._delay = None, LOCKED_RETRY_MIN
        _settle(batch, exc)
