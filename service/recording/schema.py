"""The store's tables and indexes, the same on both databases, and how an older database
gains what was added since it was made.

There are no migrations beyond :data:`ADDED_COLUMNS`: every table is ``CREATE TABLE IF NOT
EXISTS``, and a column added to a table since the first release is added to an existing
database at its next start (``ALTER TABLE ... ADD COLUMN``, on SQLite and PostgreSQL alike; the
rows it holds get NULL), before the indexes, which may use it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

SCHEMA = (
    """CREATE TABLE IF NOT EXISTS recordings (
        id TEXT PRIMARY KEY,
        endpoint TEXT NOT NULL,
        created_ns BIGINT NOT NULL,
        request {blob} NOT NULL,
        response {blob} NOT NULL,
        body_bytes BIGINT NOT NULL,
        state TEXT NOT NULL DEFAULT 'pending',
        attempts INTEGER NOT NULL DEFAULT 0,
        lease_owner TEXT,
        lease_until_ns BIGINT,
        size BIGINT,
        rendered_ns BIGINT,
        error TEXT,
        correlation_id TEXT
    )""",
    """CREATE TABLE IF NOT EXISTS render_workers (
        owner TEXT PRIMARY KEY,
        seen_ns BIGINT NOT NULL
    )""",
    "CREATE TABLE IF NOT EXISTS store_probe (k INTEGER PRIMARY KEY, at_ns BIGINT NOT NULL)",
)
#: Columns added since the first release, ``(table, column, SQL type)``: a database made
#: before gains each at its next start (``ALTER TABLE ... ADD COLUMN``; the rows it holds get
#: NULL), before the indexes that may use it.
ADDED_COLUMNS = (("recordings", "correlation_id", "TEXT"),)
INDEXES = (
    "CREATE INDEX IF NOT EXISTS recordings_by_time ON recordings (created_ns, id)",
    # the claim's order and the backlog's size, read from the index alone (not the rows: they
    # hold the bodies)
    "CREATE INDEX IF NOT EXISTS recordings_pending ON recordings (state, created_ns, body_bytes)"
    " WHERE state = 'pending'",
    # a client's correlation id, searched in the listing (most rows have none)
    "CREATE INDEX IF NOT EXISTS recordings_by_correlation ON recordings"
    " (correlation_id, created_ns) WHERE correlation_id IS NOT NULL",
)


def create_schema(execute: Any, blob: str, columns: Callable[[str], set[str]]) -> None:
    """Tables, added columns and indexes, in the caller's write transaction (which serialises
    two processes starting at once: the second sees what the first made). ``blob`` is the SQL
    type of a byte string; ``columns(table)`` the names of a table's columns."""
    for statement in SCHEMA:
        execute(statement.format(blob=blob))
    for table, column, sql_type in ADDED_COLUMNS:
        if column not in columns(table):
            execute(f"ALTER TABLE {table} ADD COLUMN {column} {sql_type}")
    for statement in INDEXES:
        execute(statement)
