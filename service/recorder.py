"""The durable recorder: a spool the request path appends to, and writers that own Rerun.

How a recording travels (SPEC §9, NOTES.md "durable recorder"):

1. **Request thread**: when the body of a recorded request has arrived (:meth:`Recorder.open`,
   from the request-context middleware), it becomes the entry's *intent* line, appended to the
   active spool segment ``<recordings_dir>/.spool/<seq>.jsonl``, and the fsync helper process
   (``service.spool_sync``) is asked to ``fdatasync`` it while FastAPI validates and the route
   computes. At the end (``Ticket.finish``, from ``service.deps.record_and_respond``) the
   request and response, as JSON, become the *entry* line, and the request waits until the
   helper reports the intent durable (usually done by then; without the helper it fsyncs
   itself, concurrent requests sharing one sync). Only then does the response say ``"kept"``.
   From that moment the entry survives a SIGKILL (the entry line is in the page cache) and a
   power loss (the intent is on disk; should the entry line be lost, the writer recomputes the
   response from it, ``service.replay``, and the recording says so). A request that fails
   withdraws its intent with a *cancel* line. :meth:`Recorder.submit` spools a whole entry in
   one fsynced line (requests without a ticket). Nothing here touches Rerun. Past
   ``spool_max_bytes`` the answer is ``"dropped"``; a disk error or a faulted writer gives
   ``"failed"``. Each outcome has a counter; the request itself never fails.
2. **Writers** (the only code that calls Rerun, through :func:`service.recording.render`):
   ``recording_writers`` child processes by default (each its own interpreter: rendering costs
   the request threads neither the GIL nor their core, and the writers render side by side),
   or one thread (``recording_writer = "thread"``, for fault-injection tests). A feeder thread
   hands each job (spool file, offset, length) to the writer with the fewest unfinished jobs,
   at most ``_WINDOW`` in flight in all; the writer reads the entry back from the spool,
   renders it, writes ``.<id>.<pid>.tmp`` in the day directory, fsyncs, renames it to
   ``<YYYY-MM-DD UTC>/<id>.rrd``, appends a line to that day's ``index.jsonl`` (endpoint and
   creation time, for ``GET /recordings``; one short ``O_APPEND`` write, so writers never
   interleave) and reports back; one collector thread per writer applies the reports to the
   catalog and the metrics. A writer process that dies is restarted and given its unfinished
   jobs again.
3. **Compaction**: when every entry of a spool segment is rendered, the touched directories and
   indexes are fsynced and the segment is emptied: a retired one is deleted at once, the
   active one is truncated at the next maintenance tick (each second) or past
   ``_COMPACT_BYTES``, so the spool stays small whenever the writers keep up, and the disk
   sees two extra fsyncs a second rather than two per request.
4. **Recovery** (:meth:`Recorder.start`): stale temporary files are removed, the day
   directories are scanned into the catalog, and every spool entry without a finished ``.rrd``
   is queued again; an intent without entry or cancel line is recomputed (with the server's
   settings; the recording says so), which also records a request the server died computing:
   nobody was promised that one, and a replay that fails leaves a ``failed`` entry. A torn
   last line (a SIGKILL mid-append) does not parse and is skipped; such an entry was never
   acknowledged. New entries always go to a new segment.
5. **Faults**: a disk error while writing keeps the entry and retries with back-off (the spool
   still holds it), a Rerun error is retried a few times and then the entry is given up as
   ``failed``. While the writer is faulted, new requests are answered ``"failed"`` (no promise
   that cannot be kept), ``/ready`` says why, and a probe clears the fault once writing works.
6. **Retention**: the collector deletes the oldest recordings past ``retention_max_bytes`` and
   those older than ``retention_max_age_days``.

Threads of the server: the request threads (``open``/``finish``/``submit``, the catalog reads
of the routes), the feeder and the collectors; processes: the writers and the fsync helper.
``_lock`` guards the spool, the catalog has its own lock, and Rerun
is used by the writers only, each from one thread (``flush_and_cleanup_orphaned_recordings``
deadlocked when called from several threads).
"""

from __future__ import annotations

import bisect
import contextlib
import ctypes
import errno
import functools
import gc
import json
import logging
import os
import queue
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from datetime import UTC, datetime
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import orjson
import pydantic_core

from service import spool_sync
from service.metrics import Metrics
from service.replay import ReplayError
from service.settings import Settings

log = logging.getLogger("asrs_motion.recorder")

#: A recording id: the request id, 32 lowercase hex digits (``uuid4().hex``).
RECORDING_ID = re.compile(r"^[0-9a-f]{32}$")
_DAY = re.compile(r"^\d{4}-\d{2}-\d{2}$")
_ENDPOINT = re.compile(r"^[a-z][a-z0-9-]{0,31}$")
SPOOL_DIR = ".spool"
INDEX_FILE = "index.jsonl"
_SEGMENT = re.compile(r"^(\d{12})\.jsonl$")
#: Spool lines: an *intent* (``"body"``: the client's JSON, written when the request arrives),
#: an *entry* (``"request"`` and ``"response"``, written before the answer) or a *cancel*
#: (``"cancel": true``: the intent's request was not answered with a recording). Format 1 (an
#: older spool) has entry lines only; their layout is the same.
_SPOOL_FORMAT = 2

#: Largest spool segment before a new one is started (older ones are deleted once rendered).
_SEGMENT_MAX_BYTES = 64 * 1024 * 1024
#: Largest body spooled as an intent when it arrives (larger ones: in one line at the end).
_INTENT_MAX_BYTES = 256 * 1024
#: Rendered spool bytes that get the active segment emptied at once (else: each second).
_COMPACT_BYTES = 4 * 1024 * 1024
#: [s] back-off between retries of a faulted write, and the probe period while faulted.
_RETRY_DELAYS = (0.1, 0.25, 0.5, 1.0, 2.0)
#: Rerun (non-disk) errors on one entry before it is given up as failed.
_RENDER_ATTEMPTS = 3
#: [s] how often retention runs, and how often an idle writer checks its parent is alive.
_MAINTENANCE_PERIOD = 1.0
#: Jobs handed to the writer and not finished yet (the rest wait in the parent's queue).
_WINDOW = 64
#: Recordings the writer renders side by side (their flushes and encoding overlap).
_BATCH = 8
#: Scheduling niceness of the writer process (0 = as the server, 19 = only idle time).
_WRITER_NICE = 10
#: Recordings waiting for the live view (beyond: not streamed), and the helper's restart delay.
_LIVE_QUEUE = 32
_LIVE_RESTART = 10.0
#: [s] at shutdown, how long the live-view helper may take to flush to its viewer.
_LIVE_CLOSE = 3.0

_STOP = object()
#: The writer process's environment variable with the server's settings (JSON, no API key).
_REPLAY_SETTINGS = "ASRS_MOTION_REPLAY_SETTINGS"
#: The directory holding the ``service`` package, for the writer process's import path.
_PROJECT = str(Path(__file__).resolve().parent.parent)


_NS_PER_DAY = 86_400 * 10**9


def day_of(created_ns: int) -> str:
    """The UTC date directory name ``YYYY-MM-DD`` of a creation time [ns since the epoch]."""
    return _day_name(created_ns // _NS_PER_DAY)


@functools.lru_cache(maxsize=64)
def _day_name(day: int) -> str:
    # cached: the catalog asks for every entry's day, the request path included
    return datetime.fromtimestamp(day * 86_400, UTC).strftime("%Y-%m-%d")


def iso_utc(created_ns: int) -> str:
    return datetime.fromtimestamp(created_ns / 1e9, UTC).isoformat(timespec="milliseconds")


@dataclass
class Entry:
    """One recording the recorder knows: pending in the spool, kept on disk, or failed."""

    id: str
    endpoint: str
    created_ns: int
    status: str  # "pending" | "kept" | "failed"
    size: int | None = None
    error: str | None = None

    @property
    def day(self) -> str:
        return day_of(self.created_ns)

    def as_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "endpoint": self.endpoint,
            "created": iso_utc(self.created_ns),
            "size": self.size,
            "status": self.status,
        }


class Catalog:
    """Every known recording, ordered by creation time, for listing and retention."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._by_id: dict[str, Entry] = {}
        self._order: list[tuple[int, str]] = []  # (created_ns, id), ascending
        self._per_day: dict[str, int] = {}
        self.kept_bytes = 0

    def __len__(self) -> int:
        return len(self._by_id)

    def get(self, rid: str) -> Entry | None:
        with self._lock:
            return self._by_id.get(rid)

    def put(self, entry: Entry) -> None:
        with self._lock:
            old = self._by_id.get(entry.id)
            if old is not None:
                self._forget(old)
            self._by_id[entry.id] = entry
            bisect.insort(self._order, (entry.created_ns, entry.id))
            self._per_day[entry.day] = self._per_day.get(entry.day, 0) + 1
            if entry.status == "kept":
                self.kept_bytes += entry.size or 0

    def update(self, rid: str, **changes: Any) -> None:
        with self._lock:
            entry = self._by_id[rid]
            if entry.status == "kept":
                self.kept_bytes -= entry.size or 0
            for k, v in changes.items():
                setattr(entry, k, v)
            if entry.status == "kept":
                self.kept_bytes += entry.size or 0

    def remove(self, rid: str) -> int:
        """Forget ``rid``; returns how many entries are left in its day."""
        with self._lock:
            entry = self._by_id.pop(rid)
            return self._forget(entry)

    def _forget(self, entry: Entry) -> int:
        key = (entry.created_ns, entry.id)
        i = bisect.bisect_left(self._order, key)
        if i < len(self._order) and self._order[i] == key:
            del self._order[i]
        if entry.status == "kept":
            self.kept_bytes -= entry.size or 0
        left = self._per_day[entry.day] - 1
        if left:
            self._per_day[entry.day] = left
        else:
            del self._per_day[entry.day]
        return left

    def oldest(self) -> Iterator[Entry]:
        """A snapshot of the entries, oldest first."""
        with self._lock:
            snapshot = [self._by_id[rid] for _, rid in self._order]
        return iter(snapshot)

    def page(
        self,
        *,
        endpoint: str | None = None,
        status: str | None = None,
        since_ns: int | None = None,
        until_ns: int | None = None,
        limit: int = 100,
        cursor: tuple[int, str] | None = None,
    ) -> tuple[list[Entry], int, tuple[int, str] | None]:
        """Newest first; ``since_ns <= created < until_ns``; strictly older than ``cursor``.

        Returns the page, the number of matches in all, and the cursor of the next page.
        """
        with self._lock:
            hi = len(self._order)
            if until_ns is not None:
                hi = bisect.bisect_left(self._order, (until_ns, ""))
            lo = 0 if since_ns is None else bisect.bisect_left(self._order, (since_ns, ""))
            start = (
                hi if cursor is None else max(lo, min(hi, bisect.bisect_left(self._order, cursor)))
            )
            unfiltered = endpoint is None and status is None
            # Unfiltered, the count is the slice length and only the page is visited.
            matches = max(0, hi - lo)
            first = start if unfiltered else hi
            if not unfiltered:
                matches = 0
            items: list[Entry] = []
            more = False
            for i in range(first - 1, lo - 1, -1):
                entry = self._by_id[self._order[i][1]]
                if endpoint is not None and entry.endpoint != endpoint:
                    continue
                if status is not None and entry.status != status:
                    continue
                if not unfiltered:
                    matches += 1
                if i < start:
                    if len(items) < limit:
                        items.append(entry)
                    else:
                        more = True
                        if unfiltered:
                            break
            next_cursor = (items[-1].created_ns, items[-1].id) if more and items else None
            return items, matches, next_cursor


@dataclass(eq=False)
class _Segment:
    """One spool file. ``pending`` counts what still needs it: its entries not yet rendered,
    and its intents whose request is open or whose entry is not rendered yet; ``inflight`` the
    appends whose request has not finished with it (its descriptor stays open for them)."""

    path: Path
    fd: int | None = None
    size: int = 0
    pending: int = 0
    inflight: int = 0
    closed: bool = False
    written: int = 0
    synced: int = 0
    sync_lock: threading.Lock = field(default_factory=threading.Lock)
    #: An fsync of it failed: after an I/O error the kernel may have dropped dirty pages and
    #: a later fsync can return 0 all the same, so nothing not synced before counts as durable.
    broken: bool = False
    #: Its cancel lines that withdraw lines of older segments, with those segments: while one
    #: of them is in the spool, the cancel line must be too, or a restart would render (or
    #: recompute) what it withdrew. Emptying this segment copies them to the active one.
    cancels: list[tuple[bytes, tuple[_Segment, ...]]] = field(default_factory=list)

    @property
    def number(self) -> int:
        return int(self.path.name[:12])


@dataclass(frozen=True, eq=False)
class _Job:
    """One recording to render: where its spool line is (an entry line; an intent line when
    the entry line was lost and the response must be recomputed), and the segments of other
    lines it keeps (its intent's) until it is rendered."""

    id: str
    endpoint: str
    created_ns: int
    segment: _Segment
    offset: int
    length: int
    pins: tuple[_Segment, ...] = ()

    def wire(self) -> tuple:
        """What the writer needs, as plain data (it may live in another process)."""
        return (self.id, self.endpoint, self.created_ns, str(self.segment.path), self.offset,
                self.length)  # fmt: skip


class Ticket:
    """A request's recording, opened when its body arrives (:meth:`Recorder.open`).

    The intent line is in the spool and being fsynced by the helper while the route works.
    :meth:`finish` writes the entry line and returns the state for the response once the intent
    is durable. :meth:`done`, after the answer, hands a kept entry to the writers (waking them
    is not the client's wait) or withdraws an unfinished one (the route failed or never ran).
    No lock: ``finish`` (maybe in a pool thread) returns before the middleware calls ``done``.
    """

    __slots__ = (
        "created_ns", "endpoint", "id", "job", "recorder", "segment", "seq", "state", "token",
    )  # fmt: skip

    def __init__(
        self,
        recorder: Recorder | None,
        endpoint: str,
        rid: str,
        state: str,
        created_ns: int = 0,
        segment: _Segment | None = None,
        seq: int = 0,
        token: int = 0,
    ) -> None:
        self.recorder = recorder
        self.endpoint = endpoint
        self.id = rid
        self.state = state  # "open" until finished: then "kept", "dropped", "failed", ...
        self.created_ns = created_ns
        self.segment = segment  # the intent line's
        self.seq = seq  # the intent line's number in its segment (for a local fsync)
        self.token = token  # the fsync helper's token for it (0: none)
        self.job: _Job | None = None  # kept, not handed to the writers yet

    def finish(self, request: dict[str, Any] | bytes, response: dict[str, Any] | bytes) -> str:
        """Spool the request and response; the recording state for the response."""
        if self.state == "open":
            assert self.recorder is not None
            self.state = self.recorder._close(self, request, response)
        return self.state

    def done(self) -> None:
        """After the answer: a kept entry goes to the writers, an unfinished one is withdrawn
        (no-op the second time)."""
        if self.state == "open":
            assert self.recorder is not None
            self.state = "cancelled"
            self.recorder._cancel(self)
        elif self.job is not None:
            assert self.recorder is not None
            job, self.job = self.job, None
            self.recorder._dispatch(job)


class _Lane:
    """One writer, the jobs handed to it and not finished yet, and the thread listening to it."""

    def __init__(self, index: int, handle: _WriterHandle) -> None:
        self.index = index
        self.handle = handle
        self.outstanding: dict[str, _Job] = {}  # guarded by the recorder's _lock
        self.fault: str | None = None  # reported by this writer
        self.ready = False  # it has started (imported Rerun) and said so
        self.collector: threading.Thread | None = None


class Recorder:
    """Hands each request's data to the recording writers, durably.

    ``open(...).finish(...)`` and ``submit`` give the recording state for the response:
    ``"kept"``, ``"dropped"``, ``"failed"`` or ``"disabled"``.

    Parameters
    ----------
    settings : Settings
        ``recordings_dir``, ``recording_enabled``, ``spool_max_bytes``, ``retention_*``,
        ``rerun_url``, ``recording_drain_seconds``, ``recording_writer``,
        ``recording_writers``.
    metrics : Metrics, optional
        Where the counters go; a private :class:`Metrics` when omitted (``self.metrics``).
    """

    def __init__(self, settings: Settings, metrics: Metrics | None = None) -> None:
        self.settings = settings
        self.metrics = metrics if metrics is not None else Metrics()
        self.root = Path(settings.recordings_dir)
        self.spool_dir = self.root / SPOOL_DIR
        self.catalog = Catalog()
        self.enabled = settings.recording_enabled
        self.mode = settings.recording_writer
        self._lock = threading.Lock()
        self._queue: queue.Queue[Any] = queue.Queue()
        self._segments: list[_Segment] = []
        self._active: _Segment | None = None
        self._next_seq = 1
        self._spool_bytes = 0
        self._dir_fault: str | None = None  # the recordings dir is unusable (parent side)
        self._recovered = False
        self._started = False
        self._stopping = False
        self._stopped = False
        self._sent: dict[str, _Lane] = {}  # handed to a writer, not finished yet
        self._window = threading.Semaphore(_WINDOW)
        #: The writers: processes side by side (rendering is CPU-bound and each has its own
        #: GIL), or one thread. Each renders its own jobs; Rerun stays one thread per process.
        self._lanes: list[_Lane] = []
        self._feeder: threading.Thread | None = None
        self._lanes_running = 0
        self._exited = threading.Event()
        self._maintenance = threading.Lock()
        self._days_lock = threading.Lock()
        self._dirty_days: set[str] = set()
        self._last_maintenance = 0.0
        self._backlog = 0  # entries kept and not rendered yet (guarded by _lock)
        self._fsync: _FsyncLink | None = None
        self.metrics.recorder_healthy.set(0)

    @property
    def _fault(self) -> str | None:
        if self._dir_fault is not None:
            return self._dir_fault
        return next((lane.fault for lane in self._lanes if lane.fault is not None), None)

    @property
    def writers(self) -> int:
        """How many writers render: ``recording_writers`` processes, or one thread."""
        return 1 if self.mode == "thread" else self.settings.recording_writers

    # ------------------------------------------------------------------ lifecycle

    def start(self) -> None:
        """Recover the spool and the catalog, then start the writers, the feeder and one
        collector thread per writer."""
        if self._started:
            return
        self._started = True
        try:
            self._recover()
        except OSError as exc:
            self._dir_fault = f"recordings dir {self.root} is not usable: {exc}"
            log.error("recorder faulted: %s", self._dir_fault)
        if not self.enabled:
            return
        self._lanes = [
            _Lane(k, _WriterHandle.start(self.mode, self.root, self.settings))
            for k in range(self.writers)
        ]
        self._lanes_running = len(self._lanes)
        try:
            self._fsync = _FsyncLink.start(self.spool_dir)
        except OSError as exc:  # the request threads fsync themselves
            log.warning("spool fsync helper did not start (%s); fsyncing in the requests", exc)
        self._feeder = threading.Thread(target=self._feed, name="recording-feeder", daemon=True)
        self._feeder.start()
        for lane in self._lanes:
            lane.collector = threading.Thread(
                target=self._collect, args=(lane,), name=f"recording-collector-{lane.index}",
                daemon=True,
            )  # fmt: skip
            lane.collector.start()
        self._update_health()

    def stop(self, timeout: float | None = None) -> None:
        """Drain: render what is queued, for at most ``recording_drain_seconds``.

        What is not rendered by then stays in the spool and is rendered at the next start.
        """
        if self._stopped:
            return
        self._stopped = True
        if self._lanes:
            wait = self.settings.recording_drain_seconds if timeout is None else timeout
            self._stopping = True
            self._queue.put(_STOP)
            # A writer still starting (importing Rerun: about a second) with nothing to
            # render is stopped at once, not waited for: a short-lived app (a test, a
            # restart loop) would otherwise stop as slowly as its writers start.
            with self._lock:
                idle = self._backlog == 0
                starting = [lane for lane in self._lanes if not lane.ready and not lane.outstanding]
            if idle:
                for lane in starting:
                    lane.handle.abort()
            if not self._exited.wait(wait):
                log.warning(
                    "recording writers did not drain within %.1f s; rest stays in spool", wait
                )
                for lane in self._lanes:
                    lane.handle.abort()
            self._exited.wait(10.0)
            for lane in self._lanes:
                lane.handle.close()
            for thread in (self._feeder, *(lane.collector for lane in self._lanes)):
                if thread is not None:
                    thread.join(5.0)
        if self._fsync is not None:
            self._fsync.close()
        with self._lock:
            for seg in self._segments:
                seg.closed = True
                if seg.fd is not None and seg.inflight == 0:
                    os.close(seg.fd)
                    seg.fd = None
            self._active = None
        self.metrics.recorder_healthy.set(0)

    def ready(self) -> tuple[bool, str]:
        """``(ok, state)`` for ``/ready``: can a new request's recording be kept?"""
        if not self.enabled:
            return True, "disabled"
        if not self._started:
            return False, "not started"
        if self._fault is not None:
            return False, f"faulted: {self._fault}"
        if self._stopped or self._exited.is_set():
            return False, "writer stopped"
        return True, f"ok (backlog {self.backlog()})"

    def backlog(self) -> int:
        """Entries accepted but not rendered yet."""
        return self._backlog

    def idle(self) -> bool:
        """True when every accepted entry is rendered (or given up)."""
        return self.backlog() == 0

    def wait_idle(self, timeout: float = 30.0) -> bool:
        """Block until :meth:`idle` (tests, benchmarks); False on timeout."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.idle():
                return True
            time.sleep(0.01)
        return self.idle()

    # ------------------------------------------------------------------ request path

    def _refuse(self, endpoint: str, request_id: str) -> str | None:
        """The state when no entry can be spooled for this request, or None when it can."""
        if not self.enabled:
            return "disabled"
        label = endpoint if _ENDPOINT.match(endpoint) else "invalid"
        if self._fault is not None or not self._started or self._stopped:
            self.metrics.recordings_failed.labels(label, "recorder").inc()
            return "failed"
        if not RECORDING_ID.match(request_id) or label == "invalid":
            log.error(
                "refusing to record %r / %r: bad request id or endpoint", endpoint, request_id
            )
            self.metrics.recordings_failed.labels(label, "spool").inc()
            return "failed"
        return None

    def submit(
        self,
        endpoint: str,
        request_id: str,
        request: dict[str, Any] | bytes,
        response: dict[str, Any] | bytes,
    ) -> str:
        """Append the entry to the spool durably, in one line; never raises, never touches
        Rerun (the path of a request that has no :class:`Ticket`).

        ``request`` and ``response`` are JSON-ready dicts, or their JSON text already encoded
        (one line, as the route sends it: the spool then reuses those bytes as they are).
        """
        refused = self._refuse(endpoint, request_id)
        if refused is not None:
            return refused
        created_ns = time.time_ns()
        try:
            line = self._encode(endpoint, request_id, created_ns, request, response)
        except (TypeError, ValueError, pydantic_core.PydanticSerializationError) as exc:
            log.error("recording %s: request/response not JSON-encodable: %s", request_id, exc)
            self.metrics.recordings_failed.labels(endpoint, "spool").inc()
            return "failed"
        try:
            seg, offset, seq = self._append(line)
        except _Dropped:
            self.metrics.recordings_dropped.labels(endpoint).inc()
            return "dropped"
        except OSError as exc:
            log.error("recording %s: spool append failed: %s", request_id, exc)
            self.metrics.recordings_failed.labels(endpoint, "spool").inc()
            return "failed"
        try:
            self._sync(seg, seq)
        except OSError as exc:
            log.error("recording %s: spool fsync failed: %s", request_id, exc)
            with self._lock:
                seg.pending -= 1
                self._retire(seg)
                self._release(seg)
            self.metrics.recordings_failed.labels(endpoint, "spool").inc()
            return "failed"
        job = _Job(request_id, endpoint, created_ns, seg, offset, len(line))
        self._accept(job)
        self._dispatch(job)
        with self._lock:
            self._release(seg)
        return "kept"

    def open(self, endpoint: str, request_id: str, body: bytes) -> Ticket | None:
        """Start a request's recording when its body arrives, before the route computes.

        The body (the client's JSON) becomes the entry's intent line, and the fsync helper is
        asked to make it durable while the route works; ``Ticket.finish`` later waits for
        that, usually done by then. The request then waits for no fsync of its own: on this
        kind of virtual disk one is 0.4-0.7 ms, about a tenth of a typical request. Never
        raises, never touches Rerun. None when the body is not one JSON object (the route
        rejects it; should it not, ``submit`` records it the one-line way), and for a body past
        ``_INTENT_MAX_BYTES``: its validation and work dwarf an fsync, and a large body that
        fails validation should not cost a spooled copy and an fsync first.
        """
        if len(body) > _INTENT_MAX_BYTES:
            return None
        refused = self._refuse(endpoint, request_id)
        if refused is not None:
            return Ticket(None, endpoint, request_id, refused)
        try:
            if not isinstance(orjson.loads(body), dict):
                return None
        except orjson.JSONDecodeError:
            return None
        created_ns = time.time_ns()
        # A JSON text holds CR and LF only as whitespace (inside strings they are escaped), so
        # blanking them keeps the body's meaning and the line one line. Id and endpoint are
        # checked above; a valid JSON value cannot reach outside its "body" key.
        line = b'{"v":%d,"id":"%s","endpoint":"%s","created_ns":%d,"body":%s}\n' % (
            _SPOOL_FORMAT,
            request_id.encode(),
            endpoint.encode(),
            created_ns,
            body.replace(b"\n", b" ").replace(b"\r", b" "),
        )
        try:
            seg, _, seq = self._append(line)
        except _Dropped:
            self.metrics.recordings_dropped.labels(endpoint).inc()
            return Ticket(None, endpoint, request_id, "dropped")
        except OSError as exc:
            log.error("recording %s: spool append failed: %s", request_id, exc)
            self.metrics.recordings_failed.labels(endpoint, "spool").inc()
            return Ticket(None, endpoint, request_id, "failed")
        token = self._fsync.send(seg.number) if self._fsync is not None else 0
        return Ticket(self, endpoint, request_id, "open", created_ns, seg, seq, token)

    def _close(
        self, ticket: Ticket, request: dict[str, Any] | bytes, response: dict[str, Any] | bytes
    ) -> str:
        """``Ticket.finish``: the entry line, the intent's fsync, then the writers."""
        intent = ticket.segment
        assert intent is not None
        endpoint, rid = ticket.endpoint, ticket.id
        try:
            line = self._encode(endpoint, rid, ticket.created_ns, request, response)
            seg, offset, _ = self._append(line, cap=False)  # the intent was let in
        except (TypeError, ValueError, pydantic_core.PydanticSerializationError, OSError) as exc:
            log.error("recording %s: spooling the response failed: %s", rid, exc)
            self.metrics.recordings_failed.labels(endpoint, "spool").inc()
            self._cancel(ticket)
            return "failed"
        try:
            if self._fsync is None or not self._fsync.wait(ticket.token):
                self._sync(intent, ticket.seq)  # no helper to vouch for it: ourselves
        except OSError as exc:
            log.error("recording %s: spool fsync failed: %s", rid, exc)
            with self._lock:
                seg.pending -= 1
                self._retire(intent)
                self._release(seg)
            # a recovery must not render what the client was told failed
            self._cancel(ticket, also=seg)
            self.metrics.recordings_failed.labels(endpoint, "spool").inc()
            return "failed"
        pins = (intent,)  # the intent stays until the entry is rendered: a power loss may
        # take the entry line (not fsynced by this request), never the intent
        ticket.job = _Job(rid, endpoint, ticket.created_ns, seg, offset, len(line), pins)
        self._accept(ticket.job)
        with self._lock:
            self._release(seg)
            self._release(intent)
        return "kept"

    def _cancel(self, ticket: Ticket, also: _Segment | None = None) -> None:
        """No recording for an opened request: a cancel line, and the intent is let go.

        ``also``: the segment of its entry line, if one was written. The cancel line stays
        in the spool as long as the lines it withdraws (``_Segment.cancels``).
        """
        intent = ticket.segment
        assert intent is not None
        line = _cancel_line(ticket.id)
        with self._lock:
            try:
                seg, _, _ = self._append_locked(line, cap=False, entry=False)
            except OSError:
                pass  # then a recovery recomputes it: a recording (or a failure) not promised
            else:
                self._note_cancel(seg, line, intent, also)
                self._release(seg)
            intent.pending -= 1
            self._release(intent)

    @staticmethod
    def _note_cancel(seg: _Segment, line: bytes, *withdrawn: _Segment | None) -> None:
        """Remember that the cancel ``line`` in ``seg`` withdraws lines of ``withdrawn``
        (caller holds ``_lock``, or owns the segments)."""
        older = tuple({w for w in withdrawn if w is not None and w is not seg})
        if older:
            seg.cancels.append((line, older))

    def _live_cancels(self, seg: _Segment) -> list[tuple[bytes, tuple[_Segment, ...]]]:
        """The cancel lines of ``seg`` still needed: a segment they withdraw from is still in
        the spool (caller holds ``_lock``)."""
        return [c for c in seg.cancels if any(w in self._segments for w in c[1])]

    def _accept(self, job: _Job) -> None:
        """A durably spooled entry: pending in the catalog (``GET /recordings/{id}`` says so as
        soon as the client has the id) and in the backlog."""
        self.catalog.put(Entry(job.id, job.endpoint, job.created_ns, "pending"))
        with self._lock:
            self._backlog += 1

    def _dispatch(self, job: _Job) -> None:
        """An accepted entry, queued for the writers, and counted."""
        self._queue.put(job)
        self.metrics.recordings_kept.labels(job.endpoint).inc()
        self.metrics.recording_backlog.inc()

    @staticmethod
    def _encode(
        endpoint: str,
        rid: str,
        created_ns: int,
        request: dict[str, Any] | bytes,
        response: dict[str, Any] | bytes,
    ) -> bytes:
        head = {"v": _SPOOL_FORMAT, "id": rid, "endpoint": endpoint, "created_ns": created_ns}

        # pydantic-core's serializer: ~5x faster than json.dumps on float-heavy bodies, and this
        # runs on the request path. NaN/inf (never in a response) would be written as JSON5-style
        # constants, which json.loads reads back. Bytes the route already encoded are spliced
        # in as they are: a large /plan response is encoded once, for the client and the spool.
        def text(part: dict[str, Any] | bytes) -> bytes:
            if isinstance(part, bytes | bytearray | memoryview):
                raw = bytes(part)
                if b"\n" in raw or not raw.startswith(b"{"):
                    raise ValueError("pre-encoded JSON must be one object on one line")
                return raw
            return pydantic_core.to_json(part, inf_nan_mode="constants")

        return b"".join(
            (
                pydantic_core.to_json(head)[:-1],
                b',"request":',
                text(request),
                b',"response":',
                text(response),
                b"}\n",
            )
        )

    def _append(self, line: bytes, cap: bool = True) -> tuple[_Segment, int, int]:
        with self._lock:
            return self._append_locked(line, cap)

    def _append_locked(
        self, line: bytes, cap: bool = True, entry: bool = True
    ) -> tuple[_Segment, int, int]:
        """Write one line to the active segment (caller holds ``_lock``): the segment, the
        line's offset and its number there. The append is in flight until the caller releases
        it; an ``entry`` line (or intent) also counts as pending in its segment."""
        if cap and self._spool_bytes + len(line) > self.settings.spool_max_bytes:
            raise _Dropped
        seg = self._active
        if seg is None or seg.fd is None:
            seg = self._new_segment()
        offset = seg.size
        try:
            _write_all(seg.fd, line)
        except OSError:
            # A partial line would swallow the next one: cut it off, or retire the segment.
            try:
                os.ftruncate(seg.fd, offset)
            except OSError:
                self._retire(seg)
            raise
        seg.size += len(line)
        self._spool_bytes += len(line)
        seg.pending += entry
        seg.inflight += 1
        seg.written += 1
        seq = seg.written
        if seg.size >= _SEGMENT_MAX_BYTES:
            self._retire(seg)
        self.metrics.spool_bytes.set(self._spool_bytes)
        return seg, offset, seq

    @staticmethod
    def _sync(seg: _Segment, seq: int) -> None:
        """Group commit: one ``fdatasync`` covers every line written before it started."""
        with seg.sync_lock:
            if seg.synced >= seq:
                return
            if seg.broken:
                raise OSError(errno.EIO, f"an earlier fsync of {seg.path} failed")
            target = seg.written  # lines 1..target are fully written (both under _lock)
            assert seg.fd is not None  # not closed while inflight > 0
            try:
                os.fdatasync(seg.fd)
            except OSError:
                seg.broken = True
                raise
            seg.synced = target

    def _new_segment(self) -> _Segment:
        """Open a fresh spool file (caller holds ``_lock``)."""
        path = self.spool_dir / f"{self._next_seq:012d}.jsonl"
        self._next_seq += 1
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_APPEND, 0o644)
        try:
            _fsync_dir(self.spool_dir)
        except OSError:
            os.close(fd)
            with contextlib.suppress(OSError):
                path.unlink()
            raise
        seg = _Segment(path, fd)
        self._segments.append(seg)
        self._active = seg
        return seg

    def _retire(self, seg: _Segment) -> None:
        """No more appends to ``seg`` (caller holds ``_lock``)."""
        seg.closed = True
        if self._active is seg:
            self._active = None

    def _release(self, seg: _Segment) -> None:
        """One in-flight append finished (caller holds ``_lock``)."""
        seg.inflight -= 1
        if seg.closed and seg.inflight == 0 and seg.fd is not None:
            os.close(seg.fd)
            seg.fd = None

    def _compact(self, force: bool = False) -> None:
        """Empty the spool segments whose entries are all rendered (caller must not hold
        ``_lock``).

        The renames and index lines of those entries are made durable first (the day indexes
        and directories are fsynced, outside ``_lock``: requests keep appending meanwhile); a
        segment that took new lines in between waits for the next round. Retired segments and
        ones past ``_COMPACT_BYTES`` go at once, the active one only when ``force`` (each
        maintenance tick): emptying it whenever the writers catch up, i.e. after nearly every
        request at a moderate load, cost two fsyncs and a truncate per request, under the lock
        the request path appends with, and competing with its fsync on the disk.
        """
        with self._lock:
            todo = [
                (seg, seg.written)
                for seg in self._segments
                if (seg.size or seg.closed) and not seg.pending and not seg.inflight
                and (force or seg.closed or seg.size >= _COMPACT_BYTES)
                and (seg.closed or not self._live_cancels(seg))
            ]  # fmt: skip
        if not todo:
            return
        try:
            with self._days_lock:
                self._sync_dirty_days()
        except OSError as exc:
            log.error("cannot sync the recordings' indexes (%s); the spool keeps them", exc)
            return
        with self._lock:
            for seg, written in todo:  # oldest first: what a cancel withdraws goes before it
                if not seg.pending and not seg.inflight and seg.written == written:
                    self._empty(seg)
            self.metrics.spool_bytes.set(self._spool_bytes)

    def _empty(self, seg: _Segment) -> None:
        """Delete a retired segment, truncate the active one (caller holds ``_lock``)."""
        if seg not in self._segments:
            return  # emptied already, by a concurrent compaction
        if seg.closed:
            # Its cancel lines still needed move on to the active segment first (which is not
            # truncated while they are needed): so one pinned segment pins its own lines,
            # never the segments after it. Written before the unlink, they survive a kill in
            # between; like every cancel line, they are not fsynced.
            for line, withdrawn in self._live_cancels(seg):
                try:
                    moved, _, _ = self._append_locked(line, cap=False, entry=False)
                except OSError:
                    continue  # then a restart recomputes that request: a recording not promised
                self._note_cancel(moved, line, *withdrawn)
                self._release(moved)
            if seg.fd is not None:
                os.close(seg.fd)
                seg.fd = None
            with contextlib.suppress(OSError):
                seg.path.unlink()
            self._spool_bytes -= seg.size
            self._segments.remove(seg)
        elif seg.size:
            try:
                os.ftruncate(seg.fd, 0)
            except OSError:
                self._retire(seg)
                return
            self._spool_bytes -= seg.size
            seg.size = 0
        seg.cancels.clear()

    def _sync_dirty_days(self) -> None:
        for day in list(self._dirty_days):
            day_dir = self.root / day
            with contextlib.suppress(FileNotFoundError):
                fd = os.open(day_dir / INDEX_FILE, os.O_RDONLY)
                try:
                    os.fsync(fd)
                finally:
                    os.close(fd)
                _fsync_dir(day_dir)
            self._dirty_days.discard(day)

    # ------------------------------------------------------------------ recovery

    def _recover(self) -> None:
        """Scan the day directories and the spool (at start, or when a fault clears)."""
        self.root.mkdir(parents=True, exist_ok=True)
        if self.enabled:
            self.spool_dir.mkdir(exist_ok=True)
            _probe(self.root)
        for day_dir in sorted(p for p in self.root.iterdir() if _DAY.match(p.name)):
            if day_dir.is_dir():
                self._scan_day(day_dir)
        if self.enabled:
            self._recover_spool()
        self.metrics.stored_bytes.set(self.catalog.kept_bytes)
        self._recovered = True

    def _scan_day(self, day_dir: Path) -> None:
        meta = _read_index(day_dir / INDEX_FILE)
        for item in os.scandir(day_dir):
            name = item.name
            if name.startswith(".") and name.endswith(".tmp"):
                with contextlib.suppress(OSError):
                    os.unlink(item.path)  # a render cut short by a kill
                continue
            if not name.endswith(".rrd") or not RECORDING_ID.match(name[:-4]):
                continue
            rid = name[:-4]
            if self.catalog.get(rid) is not None:
                continue
            stat = item.stat()
            endpoint, created_ns, _ = meta.pop(rid, ("unknown", stat.st_mtime_ns, "kept"))
            self.catalog.put(Entry(rid, endpoint, created_ns, "kept", size=stat.st_size))
        for rid, (endpoint, created_ns, status) in meta.items():
            if status == "failed" and self.catalog.get(rid) is None:
                self.catalog.put(Entry(rid, endpoint, created_ns, "failed"))

    def _recover_spool(self) -> None:
        """Queue every spooled entry without a finished file, across all segments.

        An entry line is rendered as it is, unless a cancel line withdrew it. An intent without
        an entry line and without a cancel line is queued too, its response to be recomputed
        (``service.replay``): a power loss took its entry line after the answer, or the server
        died before it answered. The recording of the latter is one nobody was promised; it is
        kept all the same, marked as recomputed (the two cases cannot be told apart), and a
        replay that fails leaves a ``failed`` entry. The segments are read and fsynced first
        (the entry lines found no longer need their intents), and only then taken over: a
        failure part-way leaves nothing half-recovered for the retry to skip.
        """
        names = sorted(p.name for p in self.spool_dir.iterdir() if _SEGMENT.match(p.name))
        known = {seg.path.name for seg in self._segments}
        found: list[tuple[_Segment, bytes]] = []
        for name in names:
            if name in known:
                continue
            path = self.spool_dir / name
            data = path.read_bytes()
            if data:
                fd = os.open(path, os.O_RDONLY)
                try:
                    os.fdatasync(fd)
                finally:
                    os.close(fd)
            found.append((_Segment(path, None, size=len(data), closed=True), data))
        entries: dict[str, _Job] = {}
        intents: dict[str, _Job] = {}
        cancelled: dict[str, _Segment] = {}
        for seg, data in found:
            offset = 0
            for raw in data.splitlines(keepends=True):
                parsed = self._parse_spooled(raw, seg, offset)
                offset += len(raw)
                if parsed is None:
                    continue
                kind, job = parsed
                if kind == "cancel":
                    cancelled[job.id] = seg
                else:
                    (entries if kind == "entry" else intents)[job.id] = job
        jobs = {rid: job for rid, job in intents.items() if rid not in cancelled}
        jobs.update((rid, job) for rid, job in entries.items() if rid not in cancelled)
        for name in names:
            self._next_seq = max(self._next_seq, int(name[:12]) + 1)
        with self._lock:
            for seg, data in found:
                self._segments.append(seg)
                self._spool_bytes += len(data)
            for rid, seg in cancelled.items():
                withdrawn = (intents.get(rid), entries.get(rid))
                self._note_cancel(
                    seg, _cancel_line(rid), *(job.segment for job in withdrawn if job)
                )
            for job in jobs.values():
                job.segment.pending += 1
                self._backlog += 1
        for job in jobs.values():
            self.catalog.put(Entry(job.id, job.endpoint, job.created_ns, "pending"))
            self._queue.put(job)
        self._compact(force=True)
        pending = self.backlog()
        self.metrics.recording_backlog.set(pending)
        self.metrics.spool_bytes.set(self._spool_bytes)
        if pending:
            log.info("recovered %d spooled recording(s) to render", pending)

    def _parse_spooled(self, raw: bytes, seg: _Segment, offset: int) -> tuple[str, _Job] | None:
        """A spool line as ``(kind, job)``: kind ``entry``, ``intent`` or ``cancel`` (whose
        job carries only the id); None for a line to skip."""
        if not raw.endswith(b"\n"):
            return None  # torn last line: it was never fsynced, so never acknowledged
        try:
            entry = _loads(raw)
            rid = entry["id"]
            if entry.get("cancel") is True:
                endpoint, created_ns = "", 0
            else:
                endpoint, created_ns = entry["endpoint"], int(entry["created_ns"])
        except (ValueError, KeyError, TypeError, AttributeError, RecursionError):
            log.warning("skipping an unreadable spool line in %s at byte %d", seg.path, offset)
            return None
        if not (isinstance(rid, str) and RECORDING_ID.match(rid)):
            return None
        job = _Job(rid, endpoint, created_ns, seg, offset, len(raw))
        if not endpoint:
            return "cancel", job
        if not (isinstance(endpoint, str) and _ENDPOINT.match(endpoint)):
            return None
        known = self.catalog.get(rid)
        if known is not None:
            if known.endpoint == "unknown":  # killed between rename and index line
                self.catalog.update(rid, endpoint=endpoint, created_ns=created_ns)
                _append_index(self.root, known.day, rid, endpoint, created_ns, "kept", known.size)
                self._dirty_days.add(known.day)
            return "cancel", job  # rendered already
        return ("intent" if "body" in entry else "entry"), job

    # ------------------------------------------------------------------ parent threads

    def _feed(self) -> None:
        """Hand queued jobs to the least busy writer, at most ``_WINDOW`` outstanding in all."""
        while True:
            job = self._queue.get()
            if job is _STOP:
                for lane in self._lanes:
                    with contextlib.suppress(OSError, ValueError):
                        lane.handle.send(None)
                return
            self._window.acquire()
            with self._lock:
                lane = min(self._lanes, key=lambda lane: len(lane.outstanding))
                lane.outstanding[job.id] = job
                self._sent[job.id] = lane
                handle = lane.handle
            try:
                handle.send(job.wire())
            except (OSError, ValueError):  # that writer is gone: its collector restarts it
                pass

    def _collect(self, lane: _Lane) -> None:
        """Apply what one writer reports; restart it if it dies; run retention."""
        while True:
            try:
                event = lane.handle.recv(_MAINTENANCE_PERIOD)
            except EOFError:
                if self._stopping:
                    break
                self._restart_writer(lane)
                continue
            if event is not None:
                if event[0] == "exit":
                    break
                self._apply(lane, event)
            if time.monotonic() - self._last_maintenance >= _MAINTENANCE_PERIOD:
                self._maintain()
        with self._lock:
            self._lanes_running -= 1
            last = self._lanes_running == 0
        if last:
            self._maintain(wait=True)
            self._exited.set()
        self._update_health()

    def _restart_writer(self, lane: _Lane) -> None:
        log.error("recording writer %d died; restarting it", lane.index)
        lane.fault = "writer died; restarting"
        self._update_health()
        lane.handle.close()
        time.sleep(_RETRY_DELAYS[0])
        handle = _WriterHandle.start(self.mode, self.root, self.settings)
        with self._lock:
            lane.handle = handle
            lane.ready = False
            outstanding = list(lane.outstanding.values())
        for job in outstanding:
            handle.send(job.wire())

    def _apply(self, lane: _Lane, event: tuple) -> None:
        kind = event[0]
        if kind == "ready":
            lane.ready = True
            if lane.fault == "writer died; restarting":
                lane.fault = None
        elif kind == "fault":
            if lane.fault != event[1]:
                log.error("recorder faulted: %s", event[1])
            lane.fault = event[1]
        elif kind == "ok":
            if lane.fault is not None:
                log.warning("recorder recovered from: %s", lane.fault)
            lane.fault = None
        elif kind == "done":
            _, rid, size, seconds, visuals_error, day = event
            self._dirty_days.add(day)  # before the spool entry can be compacted away

            def written(job: _Job) -> None:
                self.metrics.recordings_written.labels(job.endpoint).inc()
                self.metrics.recording_bytes.inc(size)
                self.metrics.recording_render_seconds.observe(seconds)
                if visuals_error is not None:
                    self.metrics.recording_render_errors.labels(job.endpoint).inc()

            self._finish(rid, written, status="kept", size=size)
        elif kind == "failed":
            _, rid, reason, day = event
            self._dirty_days.add(day)
            self._finish(
                rid,
                lambda job: self.metrics.recordings_failed.labels(job.endpoint, "render").inc(),
                status="failed",
                error=reason,
            )
        self._update_health()

    def _finish(self, rid: str, count: Callable[[_Job], None], **changes: Any) -> _Job | None:
        """Settle a reported job: catalog, ``count`` its metrics, then the backlog and spool
        (in that order: whoever sees the backlog empty sees the counters too)."""
        with self._lock:
            lane = self._sent.pop(rid, None)
            job = lane.outstanding.pop(rid) if lane is not None else None
        if job is None:
            return None  # a duplicate report (after a writer restart)
        self._window.release()
        if self.catalog.get(rid) is not None:
            self.catalog.update(rid, **changes)
        self.metrics.stored_bytes.set(self.catalog.kept_bytes)
        count(job)
        self.metrics.recording_backlog.dec()
        with self._lock:
            self._backlog -= 1
            job.segment.pending -= 1
            for seg in job.pins:
                seg.pending -= 1
        self._compact()
        return job

    def _update_health(self) -> None:
        ok = self.enabled and self._fault is None and not self._exited.is_set()
        self.metrics.recorder_healthy.set(1 if ok else 0)

    # ------------------------------------------------------------------ retention

    def _maintain(self, wait: bool = False) -> None:
        """Recovery after a directory fault, and retention (one collector at a time)."""
        if not self._maintenance.acquire(blocking=wait):
            return
        try:
            self._maintain_locked()
        finally:
            self._maintenance.release()

    def _maintain_locked(self) -> None:
        self._last_maintenance = time.monotonic()
        if not self._recovered and not self._stopping:
            try:
                self._recover()
            except OSError as exc:
                self._dir_fault = f"recordings dir {self.root} is not usable: {exc}"
                return
            log.warning("recordings dir usable again: %s", self.root)
            self._dir_fault = None
            self._update_health()
        self._compact(force=True)
        try:
            self._retention()
        except Exception:
            log.exception("retention failed")

    def _retention(self) -> None:
        cutoff = time.time_ns() - int(self.settings.retention_max_age_days * 86400e9)
        budget = self.settings.retention_max_bytes
        emptied: set[str] = set()
        for entry in self.catalog.oldest():
            if entry.status == "pending":
                continue
            too_old = entry.created_ns < cutoff
            if not too_old and self.catalog.kept_bytes <= budget:
                break
            if entry.status == "kept" and not too_old:
                reason = "bytes"
            elif too_old:
                reason = "age"
            else:
                continue  # a failed entry costs no bytes
            if entry.status == "kept":
                with contextlib.suppress(FileNotFoundError):
                    (self.root / entry.day / f"{entry.id}.rrd").unlink()
                self.metrics.recordings_removed.labels(reason).inc()
            if self.catalog.remove(entry.id) == 0:
                emptied.add(entry.day)
        today = day_of(time.time_ns())
        for day in emptied - {today}:
            day_dir = self.root / day
            with contextlib.suppress(OSError):
                (day_dir / INDEX_FILE).unlink(missing_ok=True)
                day_dir.rmdir()
            self._dirty_days.discard(day)
        self.metrics.stored_bytes.set(self.catalog.kept_bytes)

    # ------------------------------------------------------------------ reads (routes)

    def lookup(self, rid: str) -> tuple[Entry | None, Path | None]:
        """The catalog entry of a validated id and, when kept, the path of its file."""
        if not RECORDING_ID.match(rid):
            return None, None
        entry = self.catalog.get(rid)
        if entry is None or entry.status != "kept":
            return entry, None
        path = self.root / entry.day / f"{rid}.rrd"
        return entry, path if path.is_file() else None


# ====================================================================== the fsync helper


def _sched_getcpu() -> Callable[[], int] | None:
    try:
        return ctypes.CDLL(None, use_errno=True).sched_getcpu
    except (OSError, AttributeError):  # not glibc / not Linux: no placement, still correct
        return None


class _FsyncLink:
    """The recorder's end of the spool fsync helper process (see ``service.spool_sync``).

    ``send`` costs the request thread one small pipe write; ``wait`` blocks (GIL released)
    until the helper reports the token durable. One waiter at a time reads the replies and
    wakes the others. ``wait`` is False when the helper cannot vouch for the token (it died,
    or an fsync failed there): the caller then fsyncs itself, from then on always.

    Placement: the kernel tends to wake the helper on the waker's CPU (on the 2-vCPU VM of
    ``make bench``, 87 % of wakes, as an idle vCPU counts as preempted), where it waits for the
    request thread to block, so its fsync would not overlap the route's work at all. So the
    helper may run on every allowed CPU but the request thread's current one (updated when that
    changes; one ``sched_setaffinity``); with a single CPU allowed it is left alone.
    """

    def __init__(self, proc: subprocess.Popen, to_helper: int, from_helper: int) -> None:
        self.proc = proc
        self._to = to_helper
        self._from = from_helper
        self._send_lock = threading.Lock()
        self._replies = threading.Condition()
        self._next = 0
        self._durable = 0
        self._reading = False
        self._buffer = b""
        self.usable = True
        self._closed = False
        self._cpus = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else set()
        self._getcpu = _sched_getcpu() if len(self._cpus) > 1 else None
        self._avoided = -1  # the CPU the helper is kept off

    @classmethod
    def start(cls, spool_dir: Path) -> _FsyncLink:
        to_r, to_w = os.pipe()
        from_r, from_w = os.pipe()
        try:
            proc = subprocess.Popen(
                [sys.executable, "-m", "service.spool_sync", str(to_r), str(from_w),
                 str(spool_dir.resolve())],
                pass_fds=(to_r, from_w), env=_child_env(), stdin=subprocess.DEVNULL,
            )  # fmt: skip
        except OSError:
            for fd in (to_r, to_w, from_r, from_w):
                os.close(fd)
            raise
        os.close(to_r)
        os.close(from_w)
        os.set_blocking(to_w, False)  # a helper that lags never blocks a request
        return cls(proc, to_w, from_r)

    def send(self, segment: int) -> int:
        """A token covering everything written to ``segment`` so far (0: no helper)."""
        if not self.usable:
            return 0
        with self._send_lock:
            if self._getcpu is not None:
                cpu = self._getcpu()
                if cpu != self._avoided and cpu in self._cpus:
                    with contextlib.suppress(OSError):
                        os.sched_setaffinity(self.proc.pid, self._cpus - {cpu})
                    self._avoided = cpu
            try:
                os.write(self._to, spool_sync.REQUEST.pack(segment, self._next + 1))
            except BlockingIOError:
                return 0  # its pipe is full: this request fsyncs itself
            except OSError:
                self.usable = False
                return 0
            self._next += 1
            return self._next

    def wait(self, token: int) -> bool:
        """True once ``token`` is durable; False if the helper cannot say (then the caller
        fsyncs itself, and after a failed fsync in the helper its own descriptor reports the
        error too). Nothing after a failed reply is believed."""
        if token == 0:
            return False
        with self._replies:
            while self._durable < token:
                if not self.usable or self._closed:
                    return False
                if self._reading:
                    self._replies.wait()
                    continue
                self._reading = True
                self._replies.release()
                try:
                    data = os.read(self._from, 4096)
                except OSError:
                    data = b""
                finally:
                    self._replies.acquire()
                    self._reading = False
                if not data:
                    if not self._closed:
                        log.warning("spool fsync helper is gone; fsyncing in the requests")
                    self.usable = False
                self._buffer += data
                size = spool_sync.REPLY.size
                while self.usable and len(self._buffer) >= size:
                    covered, ok = spool_sync.REPLY.unpack_from(self._buffer)
                    self._buffer = self._buffer[size:]
                    if ok:
                        self._durable = max(self._durable, covered)
                    else:  # _durable stays at the last token known good
                        log.error("spool fsync failed in the helper; fsyncing in the requests")
                        self.usable = False
                        self._buffer = b""
                self._replies.notify_all()
                if self._closed:
                    self._close_replies()
            return True

    def close(self) -> None:
        self.usable = False
        with contextlib.suppress(OSError):
            os.close(self._to)
        try:
            self.proc.wait(5.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(5.0)
        with self._replies:
            self._closed = True
            if not self._reading:  # else the reader closes it when its read returns
                self._close_replies()

    def _close_replies(self) -> None:
        if self._from >= 0:
            with contextlib.suppress(OSError):
                os.close(self._from)
            self._from = -1


def _child_env() -> dict[str, str]:
    """The environment of a child ``python -m service...``: the project on its import path."""
    path = os.environ.get("PYTHONPATH")
    return {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [_PROJECT, path]))}


# ====================================================================== the writer


class _WriterHandle:
    """The parent's end of the writer: a child process (default) or a thread (tests).

    The process has its own interpreter, so rendering neither holds the request threads' GIL
    nor shares their core. Messages: jobs as tuples (``None`` = drain and stop) one way,
    events (``ready``, ``done``, ``failed``, ``fault``, ``ok``, ``exit``) the other.
    """

    def __init__(self, mode: str, conn: Any, worker: Any, abort: Any) -> None:
        self.mode = mode
        self.conn = conn
        self.worker = worker
        self.abort_event = abort

    @classmethod
    def start(cls, mode: str, root: Path, settings: Settings) -> _WriterHandle:
        rerun_url = settings.rerun_url
        # the server's own settings, for recomputing a response as the server would have
        replay_settings = settings.model_dump_json(exclude={"api_key"})
        if mode == "process":
            # A fresh interpreter (``python -m service.recorder``), not multiprocessing's
            # spawn: that re-imports the parent's main script, which a server cannot promise.
            ours, theirs = socket.socketpair()
            cmd = [sys.executable, "-m", "service.recorder", "--writer", str(theirs.fileno()),
                   str(root), *([rerun_url] if rerun_url else [])]  # fmt: skip
            env = {**_child_env(), _REPLAY_SETTINGS: replay_settings}
            proc = subprocess.Popen(
                cmd, pass_fds=[theirs.fileno()], env=env, stdin=subprocess.DEVNULL
            )
            theirs.close()
            return cls(mode, Connection(ours.detach()), proc, None)
        parent_end, child_end = _QueueChannel.pair()
        abort = threading.Event()
        thread = threading.Thread(
            target=writer_main,
            args=(child_end, str(root), rerun_url, abort, replay_settings),
            name="recording-writer",
            daemon=True,
        )
        thread.start()
        return cls(mode, parent_end, thread, abort)

    def alive(self) -> bool:
        if self.mode == "process":
            return self.worker.poll() is None
        return self.worker.is_alive()

    def send(self, message: Any) -> None:
        self.conn.send(message)

    def recv(self, timeout: float) -> Any:
        """The next event, or None after ``timeout``; EOFError when the writer is gone."""
        try:
            if self.conn.poll(timeout):
                return self.conn.recv()
        except OSError as exc:
            raise EOFError from exc
        if not self.alive():
            raise EOFError
        return None

    def abort(self) -> None:
        """Stop now (the drain took too long): the unfinished jobs stay in the spool."""
        if self.mode == "process":
            self.worker.terminate()
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.worker.wait(5.0)
        else:
            self.abort_event.set()
            self.worker.join(5.0)
        if self.mode == "thread":
            self.conn.send_to_self(("exit",))  # the collector stops waiting

    def close(self) -> None:
        if self.mode == "process":
            try:
                self.worker.wait(5.0)
            except subprocess.TimeoutExpired:
                self.worker.kill()
                self.worker.wait(5.0)
            with contextlib.suppress(OSError):
                self.conn.close()
        else:
            self.worker.join(5.0)


class _QueueChannel:
    """A ``multiprocessing.Connection``-like pair over two queues (the thread writer)."""

    def __init__(self, inbox: queue.Queue, outbox: queue.Queue) -> None:
        self.inbox = inbox
        self.outbox = outbox
        self._peeked: list[Any] = []

    @classmethod
    def pair(cls) -> tuple[_QueueChannel, _QueueChannel]:
        a, b = queue.Queue(), queue.Queue()
        return cls(a, b), cls(b, a)

    def send(self, message: Any) -> None:
        self.outbox.put(message)

    def send_to_self(self, message: Any) -> None:
        self.inbox.put(message)

    def poll(self, timeout: float = 0.0) -> bool:
        if self._peeked:
            return True
        try:
            self._peeked.append(
                self.inbox.get(timeout=timeout) if timeout else self.inbox.get_nowait()
            )
        except queue.Empty:
            return False
        return True

    def recv(self) -> Any:
        if self._peeked:
            return self._peeked.pop()
        return self.inbox.get()

    def close(self) -> None:
        pass


def writer_main(
    conn: Any, root: str, rerun_url: str | None, abort: Any, replay_settings: str | None = None
) -> None:
    """The writer's loop (child process or thread): render, write, report. Owns Rerun."""
    if replay_settings is not None:
        from service import replay

        replay.configure(replay_settings)
    _Writer(conn, Path(root), rerun_url, abort).run()


class _Writer:
    def __init__(self, conn: Any, root: Path, rerun_url: str | None, abort: Any) -> None:
        self.conn = conn
        self.root = root
        self.rerun_url = rerun_url
        self.abort = abort
        self.fault: str | None = None
        self.pid = os.getpid()
        self.parent = os.getppid()

    def emit(self, *event: Any) -> None:
        with contextlib.suppress(OSError, ValueError):
            self.conn.send(event)

    def run(self) -> None:
        from service.recording import render as recording  # Rerun is imported by the writer only

        self.recording = recording
        if threading.current_thread() is threading.main_thread():  # a process of its own
            # What is alive now (Rerun, numpy, pyarrow: ~10^5 objects) lives as long as the
            # process: the cyclic collector no longer traverses it at each full collection
            # (perf: the collector fell from ~4.7 % to ~1.3 % of a writer's CPU). A writer
            # thread (tests) shares the server's heap, which is left alone.
            gc.freeze()
        live = LiveLink(self.rerun_url) if self.rerun_url else None
        self.emit("ready")
        try:
            while not self.abort.is_set():
                if not self.conn.poll(_RETRY_DELAYS[-1] if self.fault else _MAINTENANCE_PERIOD):
                    if self.fault is not None:
                        self.probe()
                    if os.getppid() != self.parent:
                        return  # the server died (SIGKILL): it will restart and recover
                    continue
                batch, stop = self.take_batch()
                for rrd in self.process_batch(batch):
                    if live is not None:
                        live.send(rrd)
                if stop:
                    break
        finally:
            if live is not None:
                live.close()
            with contextlib.suppress(Exception):
                recording.cleanup()
            self.emit("exit")

    def take_batch(self) -> tuple[list[tuple], bool]:
        """The jobs already waiting, up to ``_BATCH``; True when the parent said stop."""
        batch: list[tuple] = []
        while len(batch) < _BATCH:
            try:
                job = self.conn.recv()
            except (EOFError, OSError):
                return batch, True
            if job is None:
                return batch, True
            batch.append(job)
            if os.getppid() != self.parent or not self.conn.poll(0):
                break
        return batch, False

    def process_batch(self, jobs: list[tuple]) -> list[bytes]:
        """Render ``jobs`` side by side (their flushes overlap); failures take the slow path."""
        if os.getppid() != self.parent:
            return []  # the server died (SIGKILL): it will restart and recover these
        if len(jobs) == 1 or self.fault is not None:
            return [rrd for rrd in map(self.process, jobs) if rrd is not None]
        started: dict[int, tuple[Any, float]] = {}
        given_up: set[int] = set()
        for k, job in enumerate(jobs):
            try:
                entry = self.load(job)
                t0 = time.perf_counter()
                started[k] = (self.recording.begin(job[1], job[0], job[2], *entry), t0)
            except ReplayError as exc:
                self.give_up(job, f"{type(exc).__name__}: {exc}")
                given_up.add(k)
            except Exception:
                log.debug("batched render of %s failed; retrying alone", job[0], exc_info=True)
        done = []
        for k, job in enumerate(jobs):
            rrd = None
            if k in started:
                pending, t0 = started[k]
                try:
                    rrd, visuals_error = self.recording.finish(pending)
                    self.write(job, rrd, visuals_error, t0)
                except Exception:
                    log.debug("batched render of %s failed; retrying alone", job[0], exc_info=True)
                    rrd = None
            if rrd is None and k not in given_up:
                rrd = self.process(job)
            if rrd is not None:
                done.append(rrd)
        self.recording.cleanup()
        return done

    def set_fault(self, reason: str) -> None:
        if self.fault != reason:
            self.emit("fault", reason)
        self.fault = reason

    def clear_fault(self) -> None:
        if self.fault is not None:
            self.emit("ok")
        self.fault = None

    def process(self, job: tuple) -> bytes | None:
        rid = job[0]
        attempts = 0
        retry = 0
        while True:
            try:
                rrd = self.render(job)
            except ReplayError as exc:  # not a fault of the writer: no retries
                self.give_up(job, f"{type(exc).__name__}: {exc}")
                return None
            except OSError as exc:
                # Disk trouble: the spool keeps the entry; retry until it can be written.
                self.set_fault(f"cannot write recordings in {self.root}: {exc}")
            except Exception as exc:
                attempts += 1
                log.exception("rendering recording %s failed (attempt %d)", rid, attempts)
                self.set_fault(f"rendering failed: {type(exc).__name__}: {exc}")
                if attempts >= _RENDER_ATTEMPTS:
                    self.give_up(job, f"{type(exc).__name__}: {exc}")
                    return None
            else:
                self.clear_fault()
                return rrd
            delay = _RETRY_DELAYS[min(retry, len(_RETRY_DELAYS) - 1)]
            retry += 1
            if self.abort.wait(delay) or os.getppid() != self.parent:
                return None  # shutting down: the entry stays in the spool

    def give_up(self, job: tuple, reason: str) -> None:
        """No recording for ``job``: a ``failed`` index line, and the report."""
        rid, endpoint, created_ns = job[0], job[1], job[2]
        day = day_of(created_ns)
        with contextlib.suppress(OSError):
            _append_index(self.root, day, rid, endpoint, created_ns, "failed", None)
        self.emit("failed", rid, reason, day)

    @staticmethod
    def load(job: tuple) -> tuple[dict, dict, str | None]:
        """The request and response of a job, read back from its spool line, and a note for
        the recording: an intent line's response is recomputed (``service.replay``)."""
        rid, endpoint, _, seg_path, offset, length = job
        with open(seg_path, "rb") as f:
            f.seek(offset)
            raw = f.read(length)
        entry = _loads(raw)
        if entry.get("id") != rid:
            raise ValueError(f"spool entry at {seg_path}:{offset} is not {rid}")
        if "body" not in entry:
            return entry["request"], entry["response"], None
        from service import replay

        try:
            body = json.dumps(entry["body"]).encode()
        except RecursionError as exc:  # as deep as orjson lets in: no route would take it
            raise ReplayError("the spooled body is nested too deep to replay") from exc
        request, response = replay.recompute(endpoint, body)
        note = (
            "The response shown was recomputed from the request when the recording was made: "
            "the spooled answer was lost (a power loss after the request was answered)."
        )
        return request, response, note

    def render(self, job: tuple) -> bytes:
        request, response, note = self.load(job)
        started = time.perf_counter()
        rrd, visuals_error = self.recording.render(job[1], job[0], job[2], request, response, note)
        self.write(job, rrd, visuals_error, started)
        return rrd

    def write(self, job: tuple, rrd: bytes, visuals_error: str | None, started: float) -> None:
        """``rrd`` to ``<day>/<id>.rrd``: temporary file, fsync, rename; index line; report."""
        rid, endpoint, created_ns = job[0], job[1], job[2]
        day = day_of(created_ns)
        day_dir = self.root / day
        day_dir.mkdir(exist_ok=True)
        final = day_dir / f"{rid}.rrd"
        tmp = day_dir / f".{rid}.{self.pid}.tmp"  # per process: a restarted writer never collides
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            try:
                _write_all(fd, rrd)
                os.fsync(fd)
            finally:
                os.close(fd)
            os.replace(tmp, final)
        except OSError:
            with contextlib.suppress(OSError):
                tmp.unlink()
            raise
        _append_index(self.root, day, rid, endpoint, created_ns, "kept", len(rrd))
        self.emit("done", rid, len(rrd), time.perf_counter() - started, visuals_error, day)

    def probe(self) -> None:
        """While faulted with nothing to retry: can we write and render again?"""
        try:
            _probe(self.root)
            self.recording.render("probe", "0" * 32, time.time_ns(), {}, {})
        except Exception as exc:
            log.debug("probe failed: %s", exc)
        else:
            self.clear_fault()


class LiveLink:
    """The writer's pipe to the live-view helper process (see ``recording.LiveViewer``).

    ``send`` never blocks: recordings wait in a small queue for a sender thread and are
    dropped (for the live view only; the files are unaffected) when the helper lags. A helper
    that dies is restarted, at most every ``_LIVE_RESTART`` seconds.
    """

    def __init__(self, url: str) -> None:
        self.url = url
        self.queue: queue.Queue[bytes | None] = queue.Queue(maxsize=_LIVE_QUEUE)
        self.proc: subprocess.Popen | None = None
        self.started = 0.0
        self.dropped = 0
        self.deadline: float | None = None
        self.thread = threading.Thread(target=self._run, name="live-view-sender", daemon=True)
        self.thread.start()

    def send(self, rrd: bytes) -> None:
        try:
            self.queue.put_nowait(rrd)
        except queue.Full:
            self.dropped += 1
            if self.dropped in (1, 10, 100) or self.dropped % 1000 == 0:
                log.warning("live view is lagging: %d recordings not streamed", self.dropped)

    def _helper(self) -> subprocess.Popen | None:
        if self.proc is not None and self.proc.poll() is None:
            return self.proc
        if time.monotonic() - self.started < _LIVE_RESTART:
            return None
        self.started = time.monotonic()
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "service.recording.live", self.url],
                stdin=subprocess.PIPE,
                env=_child_env(),
            )
        except OSError:
            log.exception("cannot start the live-view helper")
            self.proc = None
        return self.proc

    def _run(self) -> None:
        while True:
            rrd = self.queue.get()
            if rrd is None:
                break
            if self.deadline is not None and time.monotonic() > self.deadline:
                continue  # shutting down, out of time: the viewer will not get the rest
            proc = self._helper()
            if proc is None:
                continue
            try:
                proc.stdin.write(len(rrd).to_bytes(8, "little") + rrd)
                proc.stdin.flush()
            except (OSError, ValueError):
                log.warning("live-view helper exited; restarting it")
        if self.proc is not None:
            with contextlib.suppress(OSError, ValueError):
                self.proc.stdin.close()  # the helper flushes what it has and exits
            try:
                self.proc.wait(_LIVE_CLOSE)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5.0)

    def close(self) -> None:
        """Deliver what is queued for at most ``_LIVE_CLOSE`` seconds, then stop the helper."""
        self.deadline = time.monotonic() + _LIVE_CLOSE
        while True:
            try:
                self.queue.put(None, timeout=1.0)
                break
            except queue.Full:
                with contextlib.suppress(queue.Empty):
                    self.queue.get_nowait()
        self.thread.join(_LIVE_CLOSE + 1.0)
        if self.thread.is_alive() and self.proc is not None:
            self.proc.kill()  # stuck writing to a helper that waits for its viewer
            self.thread.join(5.0)


def _append_index(
    root: Path, day: str, rid: str, endpoint: str, created_ns: int, status: str, size: int | None
) -> None:
    line = json.dumps(
        {"id": rid, "endpoint": endpoint, "created_ns": created_ns, "status": status, "size": size},
        separators=(",", ":"),
    )
    (root / day).mkdir(exist_ok=True)
    # One write() of one short line with O_APPEND: concurrent writers never interleave.
    fd = os.open(root / day / INDEX_FILE, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    try:
        _write_all(fd, (line + "\n").encode())
    finally:
        os.close(fd)


class _Dropped(Exception):
    pass


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        n = os.write(fd, view)
        view = view[n:]


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _probe(root: Path) -> None:
    """Raise ``OSError`` unless a file can be created, synced and removed in ``root``."""
    path = root / f".probe-{os.getpid()}-{threading.get_ident()}"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    try:
        os.write(fd, b"probe")
        os.fsync(fd)
    finally:
        os.close(fd)
        with contextlib.suppress(OSError):
            path.unlink()


def _cancel_line(rid: str) -> bytes:
    """The spool line that withdraws request ``rid``'s intent (and entry, if any)."""
    return b'{"v":%d,"id":"%s","cancel":true}\n' % (_SPOOL_FORMAT, rid.encode())


def _loads(raw: bytes) -> Any:
    """A spool line's JSON: orjson (the parser ``Recorder.open`` checks bodies with, so a body
    it let in parses here too), or the standard parser for the NaN/inf constants a response
    may hold. ``ValueError`` or ``RecursionError`` when it is not readable."""
    try:
        return orjson.loads(raw)
    except orjson.JSONDecodeError:
        return json.loads(raw)


def _read_index(path: Path) -> dict[str, tuple[str, int, str]]:
    """``id -> (endpoint, created_ns, status)`` from a day's index (last line per id wins)."""
    meta: dict[str, tuple[str, int, str]] = {}
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return meta
    for raw in data.splitlines():
        try:
            item = json.loads(raw)
            meta[item["id"]] = (str(item["endpoint"]), int(item["created_ns"]), item["status"])
        except (ValueError, KeyError, TypeError):
            continue
    return meta


def _writer_process(argv: list[str]) -> None:
    """``python -m service.recorder --writer FD ROOT [RERUN_URL]``: the writer process."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s recording-writer: %(message)s")
    fd, root = int(argv[1]), argv[2]
    rerun_url = argv[3] if len(argv) > 3 else None
    # Ctrl-C reaches the whole process group: the server decides when the writer stops (it
    # drains it first), and a writer whose server is gone exits by itself.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # Background work: when the writer and the request threads want the same core, the
    # requests win; the writer takes the idle time, and a backlog waits durably in the spool.
    with contextlib.suppress(OSError):
        os.nice(_WRITER_NICE)
    replay_settings = os.environ.pop(_REPLAY_SETTINGS, None)
    writer_main(Connection(fd), root, rerun_url, threading.Event(), replay_settings)


if __name__ == "__main__" and sys.argv[1:2] == ["--writer"]:
    _writer_process(sys.argv[1:])
