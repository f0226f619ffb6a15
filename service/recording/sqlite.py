"""The embedded store: SQLite in write-ahead-log mode in the recordings dir (the default).

``<recordings_dir>/recordings.db`` holds the rows; each rendered recording is a file,
``<recordings_dir>/<YYYY-MM-DD, UTC>/<id>.rrd`` (SPEC §9), so that an operator can run
``rerun <file>`` on the host. A file is written under a temporary name and renamed into place
inside the transaction that marks its row kept, so a file at its final name is always complete.
It is not fsynced: the row is the durable record and the file is derived from it; a file lost
to a power loss is drawn again when it is fetched.

The request path commits without checkpointing (a checkpoint flushes the database file to the
disk: a millisecond or more, every few hundred commits); the service's maintenance thread
checkpoints each second instead, and render workers as SQLite does by default.

Durability: in WAL mode a committed transaction survives a SIGKILL of the process at any
``synchronous`` level; ``NORMAL`` (the default) does not flush the log at each commit, so a
power loss or an OS crash may take the last commits; ``FULL`` flushes it at each commit
(``ASRS_SQLITE_SYNCHRONOUS``). Several processes share the file (uvicorn workers, render
workers): one writer at a time, each write transaction short and begun ``IMMEDIATE`` (so that a
writer waits for the lock, ``busy_timeout``, instead of failing with "database is locked" when
a read transaction tries to become a write one), readers never blocked. The request path alone
does not wait in SQLite: its commits, on the event loop, give up at once when the lock is taken
and are tried again while the loop serves (``try_insert_many``, ``committer.LoopCommitter``).
"""

from __future__ import annotations

import contextlib
import logging
import os
import sqlite3
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from service.recording.rows import Done, Row, StoreError, day_of
from service.recording.store import Store

log = logging.getLogger("asrs_motion.store")

DATABASE_FILE = "recordings.db"
#: [ms] how long a writer waits for another's transaction before giving up.
BUSY_TIMEOUT_MS = 10_000
#: [s] temporary files older than this are left over by a killed worker and removed.
STALE_TEMPORARY_SECONDS = 600


class _Busy(Exception):
    """Another connection holds the write lock (a transaction begun without waiting)."""


def _switch_to_wal(conn: sqlite3.Connection) -> None:
    """``PRAGMA journal_mode = WAL``, again while another connection switches too.

    On a database still in rollback mode (one an older release made) the switch takes an
    exclusive lock from a shared one; when two connections do it at once, SQLite answers the
    second "database is locked" at once, without its busy handler, to break the deadlock
    (two processes starting together: 5 of 200 runs of 4 threads, before). Once the first has
    switched, the second's switch is a no-op; tried again for up to the busy timeout.
    """
    deadline = time.monotonic() + BUSY_TIMEOUT_MS / 1000
    pause = 0.0005
    while True:
        try:
            conn.execute("PRAGMA journal_mode = WAL")
            return
        except sqlite3.OperationalError as exc:
            if not _busy(exc) or time.monotonic() > deadline:
                raise
        time.sleep(pause)
        pause = min(2 * pause, 0.05)


def _busy(exc: sqlite3.Error) -> bool:
    """SQLITE_BUSY, or one of its extended codes (e.g. SQLITE_BUSY_RECOVERY)."""
    return (getattr(exc, "sqlite_errorcode", 0) & 0xFF) == sqlite3.SQLITE_BUSY


class SqliteStore(Store):
    """Rows in ``recordings.db``, rendered files in day folders beside it."""

    locked_timeout = BUSY_TIMEOUT_MS / 1000

    def __init__(
        self, root: Path, synchronous: str = "NORMAL", autocheckpoint: bool = True
    ) -> None:
        self.root = Path(root)
        self.path = self.root / DATABASE_FILE
        self.url = f"sqlite:{self.path}"
        self.synchronous = synchronous
        self.blocking = synchronous != "NORMAL"
        self.autocheckpoint = autocheckpoint
        self._local = threading.local()
        self._connections: list[sqlite3.Connection] = []
        self._lock = threading.Lock()
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            self._create()
        except OSError as exc:
            raise StoreError(f"{self.root}: {exc}") from exc

    def _connect(self, wait: bool = True) -> sqlite3.Connection:
        """This thread's connection; ``wait=False``: its second one, whose ``busy_timeout`` is 0
        (a write fails at once while another process holds the lock)."""
        slot = "conn" if wait else "nowait"
        conn = getattr(self._local, slot, None)
        if conn is None:
            busy_ms = BUSY_TIMEOUT_MS if wait else 0
            conn = sqlite3.connect(
                self.path, timeout=busy_ms / 1000, isolation_level=None,
                check_same_thread=False,
            )  # fmt: skip
            _switch_to_wal(conn)
            conn.execute(f"PRAGMA synchronous = {self.synchronous}")
            conn.execute(f"PRAGMA busy_timeout = {busy_ms}")
            if not self.autocheckpoint:
                conn.execute("PRAGMA wal_autocheckpoint = 0")
            setattr(self._local, slot, conn)
            with self._lock:
                self._connections.append(conn)
        return conn

    @contextlib.contextmanager
    def _tx(self, write: bool, wait: bool = True) -> Iterator[Any]:
        try:
            conn = self._connect(wait)
            conn.execute("BEGIN IMMEDIATE" if write else "BEGIN")
        except sqlite3.Error as exc:
            if not wait and _busy(exc):
                raise _Busy from exc
            self._drop_connection()
            raise StoreError(f"{self.path}: {exc}") from exc

        def execute(sql: str, params: Sequence[Any] = ()) -> list[tuple]:
            return conn.execute(sql, params).fetchall()

        try:
            yield execute
            conn.execute("COMMIT")
        except sqlite3.Error as exc:
            with contextlib.suppress(sqlite3.Error):
                conn.execute("ROLLBACK")
            if not wait and _busy(exc):  # a lock met past BEGIN: nothing written, try again
                raise _Busy from exc
            raise StoreError(f"{self.path}: {exc}") from exc
        except BaseException:
            with contextlib.suppress(sqlite3.Error):
                conn.execute("ROLLBACK")
            raise

    def _drop_connection(self) -> None:
        """Forget this thread's connections (new ones are opened next time: the file may be
        back)."""
        for slot in ("conn", "nowait"):
            conn = getattr(self._local, slot, None)
            setattr(self._local, slot, None)
            if conn is not None:
                with self._lock:
                    if conn in self._connections:
                        self._connections.remove(conn)
                with contextlib.suppress(sqlite3.Error):
                    conn.close()

    def try_insert_many(self, rows: Sequence[tuple]) -> bool:
        """The request path's commit on the event loop: when another process (a uvicorn or
        render worker) holds the write lock, give up at once instead of sleeping in SQLite's
        busy handler (1 ms and more per try, the loop stalled); the recorder yields to the
        other requests and tries again (``committer.LoopCommitter``)."""
        try:
            with self._tx(write=True, wait=False) as execute:
                self._insert_in(execute, rows)
        except _Busy:
            return False
        return True

    def checkpoint(self) -> None:
        """Copy the write-ahead log into the database (passive: it waits for nobody)."""
        try:
            self._connect().execute("PRAGMA wal_checkpoint(PASSIVE)")
        except sqlite3.Error as exc:
            raise StoreError(f"{self.path}: {exc}") from exc

    def close(self) -> None:
        with self._lock:
            connections, self._connections = self._connections, []
        for conn in connections:
            with contextlib.suppress(sqlite3.Error):
                conn.close()
        self._local = threading.local()

    def _columns(self, execute: Any, table: str) -> set[str]:
        return {r[0] for r in execute("SELECT name FROM pragma_table_info(?)", (table,))}

    # -- claims: SQLite has one writer at a time, the claim is exclusive as it is --------------

    def _claim_sql(self) -> str:
        return (
            "UPDATE recordings SET lease_owner = ?, lease_until_ns = ?, attempts = attempts + 1"
            " WHERE id IN (SELECT id FROM recordings WHERE state = 'pending'"
            " AND (lease_until_ns IS NULL OR lease_until_ns < ?) AND attempts < ?"
            " ORDER BY created_ns LIMIT ?)"
            " RETURNING id, endpoint, created_ns, request, response, attempts"
        )

    # -- rendered files ------------------------------------------------------------------------

    def file_path(self, rid: str, created_ns: int) -> Path:
        """Where the file of a recording is (built from the row, never from client text)."""
        return self.root / day_of(created_ns) / f"{rid}.rrd"

    def _stage_rrd(self, done: Done) -> Path:
        final = self.file_path(done.id, done.created_ns)
        tmp = final.with_name(f".{done.id}.{os.getpid()}.tmp")
        try:
            final.parent.mkdir(parents=True, exist_ok=True)
            with open(tmp, "wb") as f:
                f.write(done.rrd)
        except OSError as exc:
            with contextlib.suppress(OSError):
                tmp.unlink()
            raise StoreError(f"{tmp}: {exc}") from exc
        return tmp

    def _save_rrd(self, execute: Any, done: Done, staged: Path) -> None:
        try:
            os.replace(staged, self.file_path(done.id, done.created_ns))
        except OSError as exc:
            raise StoreError(f"{staged}: {exc}") from exc

    def _discard_rrd(self, staged: Path) -> None:
        with contextlib.suppress(OSError):
            staged.unlink()

    def rrd(self, row: Row) -> Path | None:
        path = self.file_path(row.id, row.created_ns)
        return path if path.is_file() else None

    def _forget_rrd(self, removed: Sequence[tuple[str, int]]) -> None:
        for rid, created_ns in removed:
            path = self.file_path(rid, created_ns)
            with contextlib.suppress(OSError):
                path.unlink()
            with contextlib.suppress(OSError):
                path.parent.rmdir()  # only when the day is empty

    def remove_stale_temporaries(self) -> int:
        """Remove temporary files a killed worker left (older than a lease could be)."""
        removed = 0
        cutoff = time.time() - STALE_TEMPORARY_SECONDS
        for tmp in self.root.glob("????-??-??/.*.tmp"):
            with contextlib.suppress(OSError):
                if tmp.stat().st_mtime < cutoff:
                    tmp.unlink()
                    removed += 1
        return removed
