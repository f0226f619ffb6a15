"""The recordings' listing and status bodies (``GET /recordings``, ``GET /recordings/{id}``)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from schemas.common import ResponseModel

RecordingStatus = Literal["pending", "kept", "failed"]


class RecordingInfo(ResponseModel):
    """One recording: where it is in its life, and how to fetch it."""

    id: str = Field(description="recording id = request id (32 hex digits)")
    endpoint: str = Field(description="the endpoint that was called, e.g. 'plan'")
    correlation_id: str | None = Field(
        default=None, description="the client's own id of the request (its X-Request-Id)"
    )
    created: str = Field(description="when the request was answered, ISO 8601 UTC")
    size: int | None = Field(description="[bytes] size of the .rrd; null until kept")
    status: RecordingStatus = Field(
        description="'pending': recorded, not drawn yet (fetching it draws it now); 'kept': "
        "drawn, the .rrd is complete; 'failed': it could not be drawn"
    )
    url: str = Field(description="where to GET the .rrd")


class RecordingList(ResponseModel):
    """A page of recordings, newest first."""

    items: list[RecordingInfo]
    count: int = Field(description="recordings matching the filters, over all pages")
    next_cursor: str | None = Field(
        description="pass as 'cursor' for the next (older) page; null on the last page"
    )


class RecordingStatusBody(ResponseModel):
    """Returned instead of the file when it cannot be drawn."""

    id: str
    status: RecordingStatus
    endpoint: str
    created: str
    detail: str
