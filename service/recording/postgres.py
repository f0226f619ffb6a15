"""The shared store: PostgreSQL (``ASRS_DATABASE_URL=postgresql://...``), for several replicas.

The same tables as SQLite, plus ``recording_files`` (id, the ``.rrd`` bytes): every replica
behind a load balancer serves every recording, and render workers run wherever the database is
reachable. Render workers claim rows with ``SELECT ... FOR UPDATE SKIP LOCKED`` (the standard
work queue: concurrent claims skip each other's rows instead of waiting). Connections come from
a pool (psycopg 3); a connection the server dropped is replaced by the pool's check, so the store
recovers by itself when the database is back. The request path does not use the pool: each
event loop commits its batches with ``COPY`` on a connection of its own (:class:`AsyncInserter`,
driven by :class:`~service.recording.committer.AsyncCommitter`). The files and the bodies are
compressed with lz4 (:data:`_COMPRESSED`).
"""

from __future__ import annotations

import asyncio
import contextlib
import re
from collections.abc import Iterator, Sequence
from typing import Any

import psycopg
import psycopg_pool

from service.recording.rows import Done, Row, StoreError
from service.recording.store import INSERT_COLUMNS, INSERT_ROW, Store, insert_params

#: [s] to open a connection, and the longest a statement may take: a database that does not
#: answer fails the request's recording, not the request.
CONNECT_TIMEOUT = 3
STATEMENT_TIMEOUT_MS = 5_000
POOL_MAX = 8

#: [s] the longest a batch of the request path may take, the server's own timeout included
#: (past it the connection is closed: a server that stopped answering fails its requests'
#: recordings instead of holding their answers)
INSERT_TIMEOUT = STATEMENT_TIMEOUT_MS / 1000 + 1.0
#: The request path's batch: one ``COPY`` (one statement, so one implicit transaction: all of
#: its rows or none), binary, types as :data:`~service.recording.schema.SCHEMA`'s.
COPY_ROWS = f"COPY recordings ({INSERT_COLUMNS}) FROM STDIN (FORMAT BINARY)"
_COPY_TYPES = ("text", "text", "int8", "bytea", "bytea", "int8", "text")

_PLACEHOLDER = re.compile(r"\?")
#: an arbitrary advisory lock key that serialises schema creation across replicas
_SCHEMA_LOCK = 0x6173_7273  # "asrs"
_FILES = (
    "CREATE TABLE IF NOT EXISTS recording_files (id TEXT PRIMARY KEY"
    " REFERENCES recordings (id) ON DELETE CASCADE, rrd BYTEA NOT NULL)"
)
#: The columns PostgreSQL compresses when a value is over ~2 kB: the rendered files (100-200
#: kB) and the bodies (a /plan's response). Its default method, pglz, took 4.0 ms of the
#: server's CPU per /plan recording (173 kB to 104 kB), more than drawing it, at the priority
#: of the requests; lz4 took 0.5 ms (to 80 kB). Without lz4 in the server (PostgreSQL < 14, or
#: built without it) the files are stored uncompressed (0.8 ms, 181 kB) and the bodies keep
#: pglz.
_COMPRESSED = (("recording_files", "rrd"), ("recordings", "request"), ("recordings", "response"))


class PostgresStore(Store):
    """Rows and rendered bytes on a PostgreSQL database."""

    BLOB = "BYTEA"
    blocking = True

    def __init__(self, url: str) -> None:
        self.url = _redact(url)
        self._dsn = url
        self._sql: dict[str, str] = {}
        self.pool = psycopg_pool.ConnectionPool(
            url,
            min_size=1,
            max_size=POOL_MAX,
            open=False,
            check=psycopg_pool.ConnectionPool.check_connection,
            kwargs={
                "connect_timeout": CONNECT_TIMEOUT,
                "options": f"-c statement_timeout={STATEMENT_TIMEOUT_MS}",
                "application_name": "asrs-motion",
            },
            timeout=CONNECT_TIMEOUT,
        )
        self.pool.open(wait=False)
        try:
            self._create()
        except StoreError as exc:
            self.pool.close()
            if isinstance(exc.__cause__, psycopg_pool.PoolTimeout):
                raise StoreError(f"{self.url}: {_why_not(url)}") from exc
            raise

    def _q(self, sql: str) -> str:
        """The statement with psycopg's ``%s`` placeholders (cached)."""
        out = self._sql.get(sql)
        if out is None:
            out = self._sql[sql] = _PLACEHOLDER.sub("%s", sql)
        return out

    @contextlib.contextmanager
    def _tx(self, write: bool) -> Iterator[Any]:
        try:
            with self.pool.connection() as conn, conn.transaction(), conn.cursor() as cur:

                def execute(sql: str, params: Sequence[Any] = ()) -> list[tuple]:
                    cur.execute(self._q(sql), params, prepare=True)
                    return cur.fetchall() if cur.description is not None else []

                yield execute
        except (psycopg.Error, psycopg_pool.PoolTimeout) as exc:
            raise StoreError(f"{self.url}: {type(exc).__name__}: {exc}".strip()) from exc

    def insert_many(self, rows: Sequence[tuple]) -> None:
        """One transaction, its inserts pipelined (``executemany``): one round trip for the
        batch of the committer thread, not one per row."""
        try:
            with self.pool.connection() as conn, conn.transaction(), conn.cursor() as cur:
                cur.executemany(self._q(INSERT_ROW), insert_params(rows))
        except (psycopg.Error, psycopg_pool.PoolTimeout) as exc:
            raise StoreError(f"{self.url}: {type(exc).__name__}: {exc}".strip()) from exc

    def async_inserter(self) -> AsyncInserter:
        """The request path's inserter for the running event loop (one connection each)."""
        return AsyncInserter(self._dsn, self.url)

    def _create(self) -> None:
        # replicas starting together would race on the catalog: one creates, the others wait
        with self._tx(write=True) as execute:
            execute("SELECT pg_advisory_xact_lock(?)", (_SCHEMA_LOCK,))
            self._create_in(execute)
            execute(_FILES)
            self._compress(execute)

    def _compress(self, execute: Any) -> None:
        """lz4 on :data:`_COMPRESSED` (altered only where not yet: an ALTER TABLE waits for,
        and then blocks, the other replicas' transactions on the table)."""
        lz4 = execute(
            "SELECT 1 FROM pg_settings WHERE name = 'default_toast_compression'"
            " AND 'lz4' = ANY (enumvals)"
        )
        for table, column in _COMPRESSED:
            if not lz4 and table != "recording_files":
                continue
            # attcompression exists from PostgreSQL 14 on, as lz4 does
            what = "attcompression" if lz4 else "attstorage"
            ((value,),) = execute(
                f"SELECT {what} FROM pg_attribute WHERE attrelid = ?::regclass AND attname = ?",
                (table, column),
            )
            if lz4 and value != "l":
                execute(f"ALTER TABLE {table} ALTER COLUMN {column} SET COMPRESSION lz4")
            elif not lz4 and value != "e":
                execute(f"ALTER TABLE {table} ALTER COLUMN {column} SET STORAGE EXTERNAL")

    def _columns(self, execute: Any, table: str) -> set[str]:
        found = execute(
            "SELECT column_name FROM information_schema.columns"
            " WHERE table_schema = current_schema() AND table_name = ?",
            (table,),
        )
        return {r[0] for r in found}

    def close(self) -> None:
        self.pool.close()

    def _claim_sql(self) -> str:
        return (
            "UPDATE recordings SET lease_owner = ?, lease_until_ns = ?, attempts = attempts + 1"
            " WHERE id IN (SELECT id FROM recordings WHERE state = 'pending'"
            " AND (lease_until_ns IS NULL OR lease_until_ns < ?) AND attempts < ?"
            " ORDER BY created_ns LIMIT ? FOR UPDATE SKIP LOCKED)"
            " RETURNING id, endpoint, created_ns, request, response, attempts"
        )

    def _save_rrd(self, execute: Any, done: Done, staged: Any) -> None:
        execute(
            "INSERT INTO recording_files (id, rrd) VALUES (?, ?) ON CONFLICT (id) DO NOTHING",
            (done.id, done.rrd),
        )

    def rrd(self, row: Row) -> bytes | None:
        with self._tx(write=False) as execute:
            found = execute("SELECT rrd FROM recording_files WHERE id = ?", (row.id,))
        return bytes(found[0][0]) if found else None


class AsyncInserter:
    """Commits batches of rows with ``COPY`` on a connection of its own, driven by one event
    loop (:class:`~service.recording.committer.AsyncCommitter`). The connection is opened at
    the first batch and again after one failed (the server restarted, or a row was refused):
    a database that comes back is written again by the next batch."""

    def __init__(self, dsn: str, redacted: str) -> None:
        self._dsn = dsn
        self.url = redacted
        self._conn: psycopg.AsyncConnection | None = None

    async def __call__(self, rows: Sequence[tuple]) -> None:
        try:
            async with asyncio.timeout(INSERT_TIMEOUT):
                if self._conn is None:
                    self._conn = await psycopg.AsyncConnection.connect(
                        self._dsn,
                        autocommit=True,
                        connect_timeout=CONNECT_TIMEOUT,
                        options=f"-c statement_timeout={STATEMENT_TIMEOUT_MS}",
                        application_name="asrs-motion",
                    )
                async with self._conn.cursor() as cur, cur.copy(COPY_ROWS) as copy:
                    copy.set_types(_COPY_TYPES)
                    for params in insert_params(rows):
                        await copy.write_row(params)
        except (psycopg.Error, TimeoutError) as exc:
            await self.close()
            why = "no answer in time" if isinstance(exc, TimeoutError) else exc
            raise StoreError(f"{self.url}: {type(exc).__name__}: {why}".strip()) from exc

    async def close(self) -> None:
        conn, self._conn = self._conn, None
        if conn is not None:
            with contextlib.suppress(psycopg.Error, OSError):
                await conn.close()


def _why_not(url: str) -> str:
    """Why a connection cannot be made (the pool only says it timed out)."""
    try:
        psycopg.connect(url, connect_timeout=CONNECT_TIMEOUT).close()
    except psycopg.Error as exc:
        return str(exc).strip().splitlines()[0]
    return "the database did not answer in time"


def _redact(url: str) -> str:
    """The URL without its password, for logs and ``/ready``."""
    return re.sub(r"(://[^:/@]+):[^@]*@", r"\1:***@", url)
