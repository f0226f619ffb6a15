"""What the store holds and hands out: rows, render jobs, finished renders; times as text.

Times are integer nanoseconds since the epoch, UTC (``time.time_ns()``).
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import UTC, datetime, timedelta


class StoreError(Exception):
    """The database cannot be reached or written; the request is answered without a recording."""


@dataclass(frozen=True)
class Row:
    """What the listing shows of one request."""

    id: str
    endpoint: str
    created_ns: int
    state: str
    size: int | None
    error: str | None
    attempts: int = 0
    lease_owner: str | None = None
    #: the client's own id of the request (its ``X-Request-Id``), when it sent one
    correlation_id: str | None = None


@dataclass(frozen=True)
class Job:
    """A row to render: its bodies and how many times it has been claimed."""

    id: str
    endpoint: str
    created_ns: int
    request: bytes
    response: bytes
    attempts: int


@dataclass(frozen=True)
class Done:
    """A finished render: the file's bytes, and the drawing's error if it raised."""

    id: str
    created_ns: int
    rrd: bytes
    visuals_error: str | None = None


def day_of(created_ns: int) -> str:
    """The UTC day of a time, ``YYYY-MM-DD``: the folder its file lives in."""
    return datetime.fromtimestamp(created_ns // 1_000_000_000, UTC).strftime("%Y-%m-%d")


def iso_utc(created_ns: int) -> str:
    """ISO 8601 in UTC, ``+00:00``, to the microsecond, truncated (never later than the time:
    a listing filtered with ``since`` = this text includes the row)."""
    seconds, ns = divmod(created_ns, 1_000_000_000)
    when = datetime.fromtimestamp(seconds, UTC) + timedelta(microseconds=ns // 1000)
    return when.isoformat(timespec="microseconds")
