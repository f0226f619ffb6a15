"""The record of requests on both databases: rows, claims and leases, files, retention.

Every test runs on SQLite (the embedded default) and on a real PostgreSQL server started from
the machine's binaries (``tests/pg.py``).
"""

from __future__ import annotations

import threading
import time

import pytest

from service.recording.postgres import PostgresStore
from service.recording.rows import Done, StoreError
from service.recording.sqlite import SqliteStore
from service.recording.store import MAX_ATTEMPTS

DAY_NS = 86_400 * 10**9


@pytest.fixture(params=["sqlite", "postgres"])
def store(request, tmp_path):
    if request.param == "sqlite":
        s = SqliteStore(tmp_path / "rec")
    else:
        s = PostgresStore(request.getfixturevalue("postgres").url)
    try:
        yield s
    finally:
        s.close()


def rid(k: int) -> str:
    return f"{k:032x}"


def add(store, k: int, created_ns: int | None = None, endpoint: str = "plan", size: int = 10):
    store.insert(rid(k), endpoint, created_ns or time.time_ns(), b'{"k":%d}' % k, b"x" * size)


def kept_bytes(store, row) -> bytes:
    data = store.rrd(row)
    return data if isinstance(data, bytes) else data.read_bytes()


def test_rows_are_listed_newest_first_with_filters_count_and_cursor(store):
    base = 1_700_000_000 * 10**9
    for k in range(7):
        add(store, k, base + k * 10**6, endpoint="plan" if k % 3 == 0 else "cycle-time")
    rows, count, nxt = store.page(limit=100)
    assert [r.id for r in rows] == [rid(k) for k in reversed(range(7))]
    assert count == 7 and nxt is None
    assert all(r.state == "pending" and r.size is None for r in rows)

    plans, count, _ = store.page(endpoint="plan")
    assert [r.id for r in plans] == [rid(6), rid(3), rid(0)] and count == 3

    seen, cursor = [], None
    while True:
        rows, count, cursor = store.page(limit=2, cursor=cursor)
        seen += [r.id for r in rows]
        assert count == 7
        if cursor is None:
            break
    assert seen == [rid(k) for k in reversed(range(7))]

    since, _, _ = store.page(since_ns=base + 4 * 10**6)
    until, _, _ = store.page(until_ns=base + 4 * 10**6)
    assert [r.id for r in since] == [rid(6), rid(5), rid(4)]
    assert [r.id for r in until] == [rid(3), rid(2), rid(1), rid(0)]
    assert store.pending() == (7, sum(len(b'{"k":%d}' % k) + 10 for k in range(7)))


def test_an_id_is_recorded_once(store):
    add(store, 1)
    with pytest.raises(StoreError):
        add(store, 1)
    assert store.page()[1] == 1


def test_concurrent_claims_never_hand_a_row_to_two_workers(store):
    for k in range(200):
        add(store, k)
    claimed: dict[str, list[str]] = {}
    rounds = threading.Barrier(4)  # the four claim together, round after round

    def work(owner: str) -> None:
        mine = claimed.setdefault(owner, [])
        while True:
            rounds.wait(30)
            jobs = store.claim(owner, 7, lease_seconds=60)
            mine += [j.id for j in jobs]
            rounds.wait(30)  # after it, every thread sees the same total
            if sum(len(ids) for ids in claimed.values()) >= 200:
                break

    threads = [threading.Thread(target=work, args=(f"w{i}",)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    everything = [i for ids in claimed.values() for i in ids]
    assert sorted(everything) == sorted(rid(k) for k in range(200))  # each exactly once
    assert all(claimed.values())  # every worker got rows: the claims really interleaved


def test_a_lease_that_expires_passes_the_row_to_another_worker(store):
    add(store, 1)
    (first,) = store.claim("dead", 5, lease_seconds=1e-6)
    assert first.attempts == 1
    (second,) = store.claim("alive", 5, lease_seconds=60)
    assert second.id == first.id and second.attempts == 2
    assert store.claim("third", 5, lease_seconds=60) == []  # held
    # the first worker comes back late: its result is not kept, the holder's is
    assert store.finish("dead", [Done(first.id, first.created_ns, b"late")]) == []
    assert store.finish("alive", [Done(first.id, first.created_ns, b"RRD!")]) == [first.id]
    row = store.get(first.id)
    assert row.state == "kept" and row.size == 4
    assert kept_bytes(store, row) == b"RRD!"
    assert store.pending() == (0, 0)


def test_a_row_claimed_max_attempts_times_is_given_up(store):
    add(store, 1)
    for attempt in range(1, MAX_ATTEMPTS + 1):
        (job,) = store.claim(f"w{attempt}", 5, lease_seconds=1e-6)
        assert job.attempts == attempt
    assert store.claim("w", 5, lease_seconds=60) == []
    assert store.give_up_exhausted() == [rid(1)]
    row = store.get(rid(1))
    assert row.state == "failed" and "stopped while drawing" in row.error


def test_a_released_row_is_claimed_again_or_given_up(store):
    add(store, 1)
    (job,) = store.claim("w", 5, 60)
    store.release("w", job.id, "RuntimeError: boom", final=False)
    (again,) = store.claim("w", 5, 60)
    assert again.attempts == 2
    store.release("w", job.id, "RuntimeError: boom", final=True)
    row = store.get(job.id)
    assert row.state == "failed" and row.error == "RuntimeError: boom"


def test_claim_one_takes_a_free_pending_row_only(store):
    add(store, 1)
    add(store, 2)
    assert store.claim_one("web", rid(1), 60).id == rid(1)
    assert store.claim_one("other", rid(1), 60) is None  # held
    assert store.job(rid(1)).request == b'{"k":1}'  # still readable
    assert store.claim_one("web", "f" * 32, 60) is None


def test_retention_removes_old_rows_then_the_oldest_beyond_the_size(store):
    now = time.time_ns()
    for k in range(6):
        add(store, k, now - (10 - k) * DAY_NS)
    jobs = store.claim("w", 10, 60)
    store.finish("w", [Done(j.id, j.created_ns, b"r" * 100) for j in jobs])
    removed = store.remove_older_than(now - 7 * DAY_NS)  # k = 0, 1, 2 are 8-10 days old
    assert sorted(i for i, _ in removed) == [rid(0), rid(1), rid(2)]
    assert store.stats()["stored_bytes"] == 300
    removed = store.remove_oldest_beyond(150)
    assert [i for i, _ in removed] == [rid(3), rid(4)]
    rows, count, _ = store.page()
    assert [r.id for r in rows] == [rid(5)] and count == 1
    assert kept_bytes(store, rows[0]) == b"r" * 100
    assert store.remove_oldest_beyond(150) == []


def test_heartbeats_tell_which_workers_are_alive(store):
    store.heartbeat("host:1:a")
    store.heartbeat("host:2:b")
    store.heartbeat("host:1:a")
    assert store.workers(within_seconds=60) == ["host:1:a", "host:2:b"]
    store.probe()


def test_sqlite_files_are_renamed_into_place_and_removed_with_their_row(tmp_path):
    store = SqliteStore(tmp_path / "rec")
    add(store, 1)
    (job,) = store.claim("w", 1, 60)
    store.finish("w", [Done(job.id, job.created_ns, b"complete")])
    row = store.get(job.id)
    path = store.rrd(row)
    assert path == store.file_path(row.id, row.created_ns) and path.read_bytes() == b"complete"
    assert list(path.parent.glob(".*.tmp")) == []
    store.remove_oldest_beyond(0)
    assert not path.exists() and not path.parent.exists()


def test_a_closed_postgres_server_fails_calls_with_store_errors(postgres):
    store = PostgresStore(postgres.url)
    try:
        add(store, 1)
        postgres.stop()
        with pytest.raises(StoreError):
            add(store, 2)
        with pytest.raises(StoreError):
            store.probe()
        postgres.start()
        deadline = time.monotonic() + 30
        while True:  # the pool replaces its dead connections
            try:
                store.probe()
                break
            except StoreError:
                assert time.monotonic() < deadline, "the store did not reconnect"
        add(store, 3)
        assert [r.id for r in store.page()[0]] == [rid(3), rid(1)]
    finally:
        store.close()
