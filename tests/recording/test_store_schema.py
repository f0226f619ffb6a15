"""A database made by an older release gains the columns added since (``correlation_id``) at
its next start, on SQLite and on a real PostgreSQL server, while its rows stay readable; several
processes starting at once on it do not trip over each other."""

from __future__ import annotations

import sqlite3
import threading
import time

import psycopg
import pytest

from service.recording.postgres import PostgresStore
from service.recording.sqlite import DATABASE_FILE, SqliteStore

#: the recordings table and indexes as the first release made them (no correlation_id)
OLD_SCHEMA = (
    """CREATE TABLE recordings (
        id TEXT PRIMARY KEY, endpoint TEXT NOT NULL, created_ns BIGINT NOT NULL,
        request {blob} NOT NULL, response {blob} NOT NULL, body_bytes BIGINT NOT NULL,
        state TEXT NOT NULL DEFAULT 'pending', attempts INTEGER NOT NULL DEFAULT 0,
        lease_owner TEXT, lease_until_ns BIGINT, size BIGINT, rendered_ns BIGINT, error TEXT
    )""",
    "CREATE INDEX recordings_by_time ON recordings (created_ns, id)",
    "CREATE INDEX recordings_pending ON recordings (state, created_ns, body_bytes)"
    " WHERE state = 'pending'",
    "INSERT INTO recordings (id, endpoint, created_ns, request, response, body_bytes)"
    " VALUES ('{old}', 'plan', 1700000000000000000, {req}, {resp}, 4)",
)
OLD_ID = "0" * 31 + "1"


def old_database(database: str, where) -> None:
    if database == "sqlite":
        where.mkdir(parents=True, exist_ok=True)
        with sqlite3.connect(where / DATABASE_FILE) as conn:
            for sql in OLD_SCHEMA:
                conn.execute(sql.format(blob="BLOB", old=OLD_ID, req="x'7b7d'", resp="x'7b7d'"))
    else:
        with psycopg.connect(where, autocommit=True) as conn:
            for sql in OLD_SCHEMA:
                conn.execute(
                    sql.format(blob="BYTEA", old=OLD_ID, req="'\\x7b7d'", resp="'\\x7b7d'")
                )


@pytest.fixture(params=["sqlite", "postgres"])
def old(request, tmp_path):
    """(how to open a store, the database's location) of a database the first release made."""
    if request.param == "sqlite":
        where = tmp_path / "rec"
        old_database("sqlite", where)
        return SqliteStore, where
    url = request.getfixturevalue("postgres").url
    old_database("postgres", url)
    return PostgresStore, url


def test_an_older_database_gains_the_correlation_id_and_keeps_its_rows(old):
    open_store, where = old
    store = open_store(where)
    try:
        row = store.get(OLD_ID)
        assert row is not None and row.endpoint == "plan" and row.correlation_id is None
        store.insert("a" * 32, "plan", time.time_ns(), b"{}", b"{}", "wms-order-4711")
        store.insert("b" * 32, "plan", time.time_ns(), b"{}", b"{}")
        found, count, _ = store.page(correlation_id="wms-order-4711")
        assert [r.id for r in found] == ["a" * 32] and count == 1
        assert found[0].correlation_id == "wms-order-4711"
        assert store.page()[1] == 3
    finally:
        store.close()
    again = open_store(where)  # a second start: nothing left to add
    try:
        assert again.get("a" * 32).correlation_id == "wms-order-4711"
    finally:
        again.close()


def test_processes_starting_together_on_an_older_database_add_the_column_once(old):
    open_store, where = old
    stores, errors = [], []
    gate = threading.Barrier(4)

    def start() -> None:
        gate.wait()
        try:
            stores.append(open_store(where))
        except Exception as exc:  # an ALTER that raced another would show here
            errors.append(exc)

    threads = [threading.Thread(target=start) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    try:
        assert errors == [] and len(stores) == 4
        stores[0].insert("c" * 32, "plan", time.time_ns(), b"{}", b"{}", "x-1")
        assert all(s.get("c" * 32).correlation_id == "x-1" for s in stores)
    finally:
        for s in stores:
            s.close()
