"""Group commit on the event loop (``service.recording.committer.LoopCommitter``) on a real
SQLite store: the rows of one loop iteration in one transaction, another writer's lock waited
out with the loop still serving, and a lock held too long failing the batch, nothing half-kept.
"""

from __future__ import annotations

import asyncio
import sqlite3
import time

import pytest

from service.recording.committer import LoopCommitter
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
