"""The record of every request: one row per request in a database (SPEC §13).

A row holds the request and response bodies (JSON, as answered), the endpoint, when it was
answered, and where its recording is in its life (``state``):

- ``pending``: committed before the answer; a render worker will draw the ``.rrd`` from it.
  A worker *claims* pending rows with a lease (``lease_owner``, ``lease_until_ns``): the
  database's own locking makes a claim exclusive, and a lease that expires (its worker died)
  makes the row claimable again. ``attempts`` counts the claims; a row claimed
  ``MAX_ATTEMPTS`` times without being finished is given up.
- ``kept``: rendered; ``size`` is the ``.rrd``'s length. Where the bytes live is the store's
  business (SQLite: a file per recording in the recordings dir; PostgreSQL: a table, so that
  every replica serves every recording).
- ``failed``: the drawing could not be made (Rerun raised, or workers died on it).

The SQL is shared by both databases (``?`` placeholders, ``ON CONFLICT``, ``RETURNING``); the
two subclasses differ in how they connect, how a write transaction starts, how a claim locks
(SQLite: one writer at a time; PostgreSQL: ``FOR UPDATE SKIP LOCKED``) and where rendered
bytes go. Times are integer nanoseconds since the epoch, UTC (``time.time_ns()``).
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from service.recording.rows import Done, Job, Row
from service.recording.schema import create_schema

#: Claims of one row before it is given up as failed (a worker that dies on it counts too).
MAX_ATTEMPTS = 3
#: Rows removed by retention per transaction (keeps each write transaction short).
RETENTION_BATCH = 500

_ROW = "id, endpoint, created_ns, state, size, error, attempts, lease_owner, correlation_id"
_JOB = "id, endpoint, created_ns, request, response, attempts"


class Store:
    """Rows and rendered bytes on one database; subclasses connect (see the module docstring).

    Every method may raise :class:`StoreError` when the database fails; nothing else escapes.
    Safe to use from several threads and processes at once.
    """

    #: the SQL type of a byte string
    BLOB = "BLOB"
    #: True when a commit may wait for the disk or the network: the request path then commits
    #: from a worker thread instead of the event loop.
    blocking = False
    #: [s] how long a write waits for another process's lock before it fails
    locked_timeout = 10.0
    #: what ``describe`` says the store is, e.g. "sqlite:/data/recordings/recordings.db"
    url = ""

    # -- to implement -------------------------------------------------------------------------

    @contextlib.contextmanager
    def _tx(self, write: bool) -> Iterator[Any]:
        """A transaction (``write``: one that will write); yields ``execute(sql, params)``."""
        raise NotImplementedError
        yield

    def _claim_sql(self) -> str:
        """The UPDATE ... RETURNING that claims up to ``?`` pending rows."""
        raise NotImplementedError

    def _stage_rrd(self, done: Done) -> Any:
        """Prepare to keep ``done.rrd``, before the finishing transaction (e.g. write a file)."""
        return None

    def _save_rrd(self, execute: Any, done: Done, staged: Any) -> None:
        """Keep ``done.rrd``, inside the finishing transaction, the row being still ours."""
        raise NotImplementedError

    def _discard_rrd(self, staged: Any) -> None:
        """Undo ``_stage_rrd`` for a row this worker no longer held."""

    def rrd(self, row: Row) -> bytes | Path | None:
        """The rendered bytes of a kept row (or the path of its file); None when missing."""
        raise NotImplementedError

    def _forget_rrd(self, removed: Sequence[tuple[str, int]]) -> None:
        """Delete the rendered bytes of removed rows, ``(id, created_ns)``, outside the database."""

    def close(self) -> None:
        """Release connections."""

    def checkpoint(self) -> None:
        """Move committed work to its final place, where the database needs it (SQLite)."""

    # -- schema -------------------------------------------------------------------------------

    def _columns(self, execute: Any, table: str) -> set[str]:
        """The column names of ``table``."""
        raise NotImplementedError

    def _create(self) -> None:
        with self._tx(write=True) as execute:
            self._create_in(execute)

    def _create_in(self, execute: Any) -> None:
        create_schema(execute, self.BLOB, lambda table: self._columns(execute, table))

    # -- the request path ---------------------------------------------------------------------

    def insert(
        self,
        rid: str,
        endpoint: str,
        created_ns: int,
        request: bytes,
        response: bytes,
        correlation_id: str | None = None,
    ) -> None:
        """Commit a pending row; when this returns, the row survives the service being killed."""
        self.insert_many([(rid, endpoint, created_ns, request, response, correlation_id)])

    def insert_many(self, rows: Sequence[tuple]) -> None:
        """Commit pending rows ``(id, endpoint, created_ns, request, response[,
        correlation_id])``, in one transaction: all of them or none."""
        with self._tx(write=True) as execute:
            self._insert_in(execute, rows)

    def _insert_in(self, execute: Any, rows: Sequence[tuple]) -> None:
        for params in insert_params(rows):
            execute(INSERT_ROW, params)

    def async_inserter(self) -> Any:
        """An ``async (rows) -> None`` committing rows from one event loop without blocking
        it, for a store that has one (PostgreSQL); None: the loop commits through
        :meth:`try_insert_many`, or through the committer thread if the store is ``blocking``."""
        return None

    def try_insert_many(self, rows: Sequence[tuple]) -> bool:
        """:meth:`insert_many` without waiting for another writer's lock: ``False`` (nothing
        written) while one holds it. Here it waits, as :meth:`insert_many` does: a ``blocking``
        store commits through the committer thread, never on the event loop."""
        self.insert_many(rows)
        return True

    def pending(self) -> tuple[int, int]:
        """``(rows, bytes of their bodies)`` waiting to be rendered."""
        with self._tx(write=False) as execute:
            ((rows, size),) = execute(
                "SELECT count(*), coalesce(sum(body_bytes), 0) FROM recordings"
                " WHERE state = 'pending'"
            )
        return int(rows), int(size)

    # -- reading ------------------------------------------------------------------------------

    def get(self, rid: str) -> Row | None:
        with self._tx(write=False) as execute:
            found = execute(f"SELECT {_ROW} FROM recordings WHERE id = ?", (rid,))
        return Row(*found[0]) if found else None

    def page(
        self,
        *,
        endpoint: str | None = None,
        state: str | None = None,
        correlation_id: str | None = None,
        since_ns: int | None = None,
        until_ns: int | None = None,
        limit: int = 100,
        cursor: tuple[int, str] | None = None,
    ) -> tuple[list[Row], int, tuple[int, str] | None]:
        """Newest first: a page of rows, the count over all pages, and the next page's cursor.

        ``since_ns`` is inclusive, ``until_ns`` exclusive; ``cursor`` is the (created_ns, id)
        of the last row of the previous page.
        """
        where, params = [], []
        for clause, value in (
            ("endpoint = ?", endpoint),
            ("state = ?", state),
            ("correlation_id = ?", correlation_id),
            ("created_ns >= ?", since_ns),
            ("created_ns < ?", until_ns),
        ):
            if value is not None:
                where.append(clause)
                params.append(value)
        filters = " AND ".join(where) or "1 = 1"
        after = ""
        page_params = list(params)
        if cursor is not None:
            after = " AND (created_ns < ? OR (created_ns = ? AND id < ?))"
            page_params += [cursor[0], cursor[0], cursor[1]]
        with self._tx(write=False) as execute:
            ((count,),) = execute(f"SELECT count(*) FROM recordings WHERE {filters}", params)
            found = execute(
                f"SELECT {_ROW} FROM recordings WHERE {filters}{after}"
                " ORDER BY created_ns DESC, id DESC LIMIT ?",
                [*page_params, limit + 1],
            )
        rows = [Row(*r) for r in found[:limit]]
        nxt = (rows[-1].created_ns, rows[-1].id) if len(found) > limit else None
        return rows, int(count), nxt

    def responses(self, ids: Sequence[str], max_bytes: int) -> dict[str, bytes]:
        """The response bodies of these rows, those not over ``max_bytes`` (for summaries)."""
        if not ids:
            return {}
        marks = ", ".join("?" for _ in ids)
        with self._tx(write=False) as execute:
            found = execute(
                f"SELECT id, response FROM recordings WHERE id IN ({marks})"
                " AND length(response) <= ?",
                [*ids, max_bytes],
            )
        return {rid: _bytes(body) for rid, body in found}

    def stats(self) -> dict[str, int]:
        """Rows per state, and the bytes of the kept recordings (what retention bounds)."""
        with self._tx(write=False) as execute:
            found = execute(
                "SELECT state, count(*), coalesce(sum(size), 0) FROM recordings GROUP BY state"
            )
        out = {"pending": 0, "kept": 0, "failed": 0, "stored_bytes": 0}
        for state, count, size in found:
            out[state] = int(count)
            if state == "kept":
                out["stored_bytes"] = int(size)
        return out

    # -- the render workers -------------------------------------------------------------------

    def claim(self, owner: str, limit: int, lease_seconds: float) -> list[Job]:
        """Claim up to ``limit`` pending rows, oldest first, until ``lease_seconds`` from now."""
        now = time.time_ns()
        with self._tx(write=True) as execute:
            found = execute(
                self._claim_sql(),
                (owner, now + int(lease_seconds * 1e9), now, MAX_ATTEMPTS, limit),
            )
        return sorted((Job(*(_bytes(v) for v in r)) for r in found), key=lambda j: j.created_ns)

    def claim_one(self, owner: str, rid: str, lease_seconds: float) -> Job | None:
        """Claim the row ``rid`` if it is pending and nobody holds it (rendering on demand)."""
        now = time.time_ns()
        with self._tx(write=True) as execute:
            found = execute(
                "UPDATE recordings SET lease_owner = ?, lease_until_ns = ?,"
                " attempts = attempts + 1 WHERE id = ? AND state = 'pending'"
                " AND (lease_until_ns IS NULL OR lease_until_ns < ?)"
                f" RETURNING {_JOB}",
                (owner, now + int(lease_seconds * 1e9), rid, now),
            )
        return Job(*(_bytes(v) for v in found[0])) if found else None

    def job(self, rid: str) -> Job | None:
        """A row's bodies without claiming it."""
        with self._tx(write=False) as execute:
            found = execute(f"SELECT {_JOB} FROM recordings WHERE id = ?", (rid,))
        return Job(*(_bytes(v) for v in found[0])) if found else None

    def finish(self, owner: str, done: Sequence[Done]) -> list[str]:
        """Mark rendered rows kept and keep their bytes; the ids this owner still held.

        A row whose lease ``owner`` lost (it expired and another worker claimed it) is left to
        that worker: its bytes are not saved twice.
        """
        staged = [self._stage_rrd(d) for d in done]
        kept: list[str] = []
        now = time.time_ns()
        try:
            with self._tx(write=True) as execute:
                for d, token in zip(done, staged, strict=True):
                    found = execute(
                        "UPDATE recordings SET state = 'kept', size = ?, rendered_ns = ?,"
                        " error = ?, lease_owner = NULL, lease_until_ns = NULL"
                        " WHERE id = ? AND lease_owner = ? AND state = 'pending' RETURNING id",
                        (len(d.rrd), now, d.visuals_error, d.id, owner),
                    )
                    if found:
                        self._save_rrd(execute, d, token)
                        kept.append(d.id)
        finally:
            for d, token in zip(done, staged, strict=True):
                if d.id not in kept:
                    self._discard_rrd(token)
        return kept

    def release(self, owner: str, rid: str, error: str, final: bool) -> None:
        """A render that raised: give the row up (``final``) or let it be claimed again."""
        with self._tx(write=True) as execute:
            execute(
                "UPDATE recordings SET state = ?, error = ?, lease_owner = NULL,"
                " lease_until_ns = NULL WHERE id = ? AND lease_owner = ? AND state = 'pending'",
                ("failed" if final else "pending", error, rid, owner),
            )

    def give_up_exhausted(self) -> list[str]:
        """Rows claimed ``MAX_ATTEMPTS`` times whose last lease expired: failed."""
        with self._tx(write=True) as execute:
            found = execute(
                "UPDATE recordings SET state = 'failed', lease_owner = NULL,"
                " error = coalesce(error, 'the render worker stopped while drawing it')"
                " WHERE state = 'pending' AND attempts >= ? AND lease_until_ns < ? RETURNING id",
                (MAX_ATTEMPTS, time.time_ns()),
            )
        return [r[0] for r in found]

    def restore(self, done: Done) -> None:
        """Keep the bytes of a kept row again (its file was lost)."""
        staged = self._stage_rrd(done)
        with self._tx(write=True) as execute:
            self._save_rrd(execute, done, staged)

    def probe(self) -> None:
        """Raise :class:`StoreError` unless the store takes a write (one row of its own)."""
        with self._tx(write=True) as execute:
            execute(
                "INSERT INTO store_probe (k, at_ns) VALUES (1, ?)"
                " ON CONFLICT (k) DO UPDATE SET at_ns = excluded.at_ns",
                (time.time_ns(),),
            )

    def heartbeat(self, owner: str) -> None:
        """Say ``owner`` is alive (a write: it also probes that the store takes writes)."""
        with self._tx(write=True) as execute:
            execute(
                "INSERT INTO render_workers (owner, seen_ns) VALUES (?, ?)"
                " ON CONFLICT (owner) DO UPDATE SET seen_ns = excluded.seen_ns",
                (owner, time.time_ns()),
            )

    def workers(self, within_seconds: float) -> list[str]:
        """Render workers seen within the last ``within_seconds``; older entries are removed."""
        since = time.time_ns() - int(within_seconds * 1e9)
        with self._tx(write=True) as execute:
            execute("DELETE FROM render_workers WHERE seen_ns < ?", (since - 3_600 * 10**9,))
            found = execute("SELECT owner FROM render_workers WHERE seen_ns >= ?", (since,))
        return sorted(r[0] for r in found)

    # -- retention ----------------------------------------------------------------------------

    def remove_older_than(self, cutoff_ns: int) -> list[tuple[str, int]]:
        """Delete rows created before ``cutoff_ns`` (any state); ``(id, created_ns)`` removed."""
        removed: list[tuple[str, int]] = []
        while True:
            with self._tx(write=True) as execute:
                found = execute(
                    "DELETE FROM recordings WHERE id IN (SELECT id FROM recordings"
                    " WHERE created_ns < ? ORDER BY created_ns LIMIT ?) RETURNING id, created_ns",
                    (cutoff_ns, RETENTION_BATCH),
                )
            batch = [(r[0], int(r[1])) for r in found]
            self._forget_rrd(batch)
            removed += batch
            if len(batch) < RETENTION_BATCH:
                return removed

    def remove_oldest_beyond(self, max_bytes: int) -> list[tuple[str, int]]:
        """Delete the oldest kept rows until the kept recordings total at most ``max_bytes``."""
        removed: list[tuple[str, int]] = []
        while True:
            with self._tx(write=True) as execute:
                ((total,),) = execute(
                    "SELECT coalesce(sum(size), 0) FROM recordings WHERE state = 'kept'"
                )
                excess = int(total) - max_bytes
                if excess <= 0:
                    return removed
                oldest = execute(
                    "SELECT id, created_ns, size FROM recordings WHERE state = 'kept'"
                    " ORDER BY created_ns, id LIMIT ?",
                    (RETENTION_BATCH,),
                )
                batch = []
                for rid, created_ns, size in oldest:
                    batch.append((rid, int(created_ns)))
                    excess -= int(size)
                    if excess <= 0:
                        break
                for rid, _ in batch:
                    execute("DELETE FROM recordings WHERE id = ?", (rid,))
            self._forget_rrd(batch)
            removed += batch


def _bytes(value: Any) -> Any:
    """A BLOB as ``bytes`` (PostgreSQL gives ``memoryview``)."""
    return bytes(value) if isinstance(value, memoryview) else value


INSERT_COLUMNS = "id, endpoint, created_ns, request, response, body_bytes, correlation_id"
INSERT_ROW = f"INSERT INTO recordings ({INSERT_COLUMNS}) VALUES (?, ?, ?, ?, ?, ?, ?)"


def insert_params(rows: Sequence[tuple]) -> list[tuple]:
    """The parameters of :data:`INSERT_ROW` for rows ``(id, endpoint, created_ns, request,
    response[, correlation_id])``."""
    return [
        (rid, endpoint, created_ns, request, response, len(request) + len(response),
         more[0] if more else None)
        for rid, endpoint, created_ns, request, response, *more in rows
    ]  # fmt: skip


def open_store(settings: Any, request_path: bool = False) -> Store:
    """The store the settings name: PostgreSQL for ``database_url``, else SQLite.

    ``request_path``: the serving process's store, which leaves SQLite's checkpoints to its
    maintenance thread (see :mod:`service.recording.sqlite`).
    """
    if settings.database_url:
        from service.recording.postgres import PostgresStore

        return PostgresStore(settings.database_url)
    from service.recording.sqlite import SqliteStore

    return SqliteStore(
        Path(settings.recordings_dir), settings.sqlite_synchronous, autocheckpoint=not request_path
    )
