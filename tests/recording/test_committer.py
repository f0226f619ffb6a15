"""Group commit on the event loop, on real stores: on SQLite (``LoopCommitter``) the rows of
one loop iteration in one transaction, another writer's lock waited out with the loop still
serving, and a lock held too long failing the batch, nothing half-kept; on PostgreSQL
(``AsyncCommitter``, one ``COPY`` a batch on the loop's own connection) the rows handed in while
a batch is in flight in the next one, a refused batch failing all of its requests and no other,
a restarted server written again by the next batch, and lz4 on the large columns.
"""

from __future__ import annotations

import asyncio
import sqlite3
import time

import pytest

from service.recording.committer import AsyncCommitter, LoopCommitter
from service.recording.rows import StoreError
from service.recording.sqlite import SqliteStore


class CountingStore(SqliteStore):
    """The real store, counting the transactions the request path tries."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.tries, self.committed = 0, 0

    def try_insert_many(self, rows) -> bool:
        self.tries += 1
        done = super().try_insert_many(rows)
        self.committed += done
        return done


@pytest.fixture
def store(tmp_path):
    s = CountingStore(tmp_path / "rec", autocheckpoint=False)
    try:
        yield s
    finally:
        s.close()


def row(k: int) -> tuple:
    return (f"{k:032x}", "plan", time.time_ns(), b'{"k":%d}' % k, b"{}", None)


def test_the_rows_of_one_loop_iteration_are_committed_in_one_transaction(store):
    committer = LoopCommitter(store, locked_timeout=10.0)

    async def main():
        await asyncio.gather(*(committer.commit(row(k)) for k in range(50)))
        await committer.commit(row(50))  # alone: a batch of its own

    asyncio.run(main())
    assert (store.tries, store.committed) == (2, 2)
    assert store.page(limit=100)[1] == 51


def test_another_writers_lock_is_waited_out_while_the_loop_serves(store):
    committer = LoopCommitter(store, locked_timeout=30.0)
    other = sqlite3.connect(store.path, isolation_level=None)
    other.execute("BEGIN IMMEDIATE")  # another writer holds the lock

    async def main():
        commits = [asyncio.ensure_future(committer.commit(row(k))) for k in range(5)]
        ticks = 0
        while store.tries < 3 or ticks < 100:  # retried, and the loop kept turning meanwhile
            await asyncio.sleep(0)
            ticks += 1
        assert not any(c.done() for c in commits) and store.committed == 0
        other.execute("COMMIT")
        await asyncio.gather(*commits)

    try:
        asyncio.run(main())
    finally:
        other.close()
    assert store.committed == 1 and store.page()[1] == 5


def test_a_lock_held_past_the_timeout_fails_the_whole_batch(store):
    committer = LoopCommitter(store, locked_timeout=0.05)
    other = sqlite3.connect(store.path, isolation_level=None)
    other.execute("BEGIN IMMEDIATE")

    async def main():
        return await asyncio.gather(
            *(committer.commit(row(k)) for k in range(3)), return_exceptions=True
        )

    try:
        outcomes = asyncio.run(main())
    finally:
        other.execute("COMMIT")
        other.close()
    assert all(isinstance(o, StoreError) and "stayed locked" in str(o) for o in outcomes)
    assert store.committed == 0 and store.page()[1] == 0
    asyncio.run(committer.commit(row(9)))  # the lock gone, the next row goes in
    assert store.page()[1] == 1


# -- PostgreSQL ------------------------------------------------------------------------------


class CountingInserter:
    """The store's real inserter, counting the batches it is handed (one ``COPY`` each)."""

    def __init__(self, inner) -> None:
        self.inner, self.batches = inner, []

    async def __call__(self, rows) -> None:
        self.batches.append(len(rows))
        await self.inner(rows)

    async def close(self) -> None:
        await self.inner.close()


@pytest.fixture
def pg_store(postgres):
    from service.recording.postgres import PostgresStore

    s = PostgresStore(postgres.url)
    try:
        yield s
    finally:
        s.close()


def test_postgres_rows_handed_in_during_a_batch_are_the_next_batch(pg_store):
    inserter = CountingInserter(pg_store.async_inserter())
    committer = AsyncCommitter(inserter)

    async def main():
        first = asyncio.ensure_future(committer.commit(row(0)))
        await asyncio.sleep(0)  # the first batch (one row) is in flight
        rest = [asyncio.ensure_future(committer.commit(row(k))) for k in range(1, 40)]
        await asyncio.gather(first, *rest)
        await committer.close()

    asyncio.run(main())
    assert inserter.batches == [1, 39]
    rows, total, _ = pg_store.page(limit=100)
    assert total == 40 and {r.id for r in rows} == {row(k)[0] for k in range(40)}
    assert all(r.state == "pending" for r in rows)


def test_postgres_a_refused_batch_fails_its_requests_only_and_keeps_none_of_it(pg_store):
    committer = AsyncCommitter(pg_store.async_inserter())
    pg_store.insert(*row(7)[:5])  # a row with id 7 exists: a batch holding id 7 is refused

    async def main():
        doomed = [asyncio.ensure_future(committer.commit(row(k))) for k in range(5, 10)]
        outcomes = await asyncio.gather(*doomed, return_exceptions=True)
        await committer.commit(row(11))  # the next batch: a new connection, written
        await committer.close()
        return outcomes

    outcomes = asyncio.run(main())
    assert all(isinstance(o, StoreError) and "UniqueViolation" in str(o) for o in outcomes)
    assert {r.id for r in pg_store.page(limit=100)[0]} == {row(7)[0], row(11)[0]}


def test_postgres_a_restarted_server_is_written_again_by_the_next_batch(postgres, pg_store):
    committer = AsyncCommitter(pg_store.async_inserter())

    async def commit(k):
        await committer.commit(row(k))

    loop = asyncio.new_event_loop()
    try:
        loop.run_until_complete(commit(1))
        postgres.stop()
        with pytest.raises(StoreError):
            loop.run_until_complete(commit(2))
        postgres.start()
        loop.run_until_complete(commit(3))
        loop.run_until_complete(committer.close())
    finally:
        loop.close()
    assert {r.id for r in pg_store.page(limit=10)[0]} == {row(1)[0], row(3)[0]}


def test_postgres_compresses_files_and_bodies_with_lz4(pg_store, postgres):
    import psycopg

    with psycopg.connect(postgres.url) as conn:
        found = conn.execute(
            "SELECT attrelid::regclass::text, attname, attcompression FROM pg_attribute"
            " WHERE attrelid IN ('recordings'::regclass, 'recording_files'::regclass)"
            " AND attname IN ('rrd', 'request', 'response')"
        ).fetchall()
    assert sorted(found) == [
        ("recording_files", "rrd", "l"),
        ("recordings", "request", "l"),
        ("recordings", "response", "l"),
    ]
