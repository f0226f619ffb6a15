"""``GET /recordings`` and ``GET /recordings/{recording_id}``: find and fetch recordings (SPEC §9).

Ids are validated against ``^[0-9a-f]{32}$`` before anything else (422 otherwise) and looked up
in the recorder's catalog: the path on disk is built by the recorder from the catalog entry,
never from client text, so no client input reaches the filesystem.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated, Literal

from fastapi import APIRouter, Path, Query
from fastapi.responses import FileResponse, JSONResponse
from pydantic import Field

from schemas.common import ResponseModel
from service.deps import RecorderDep
from service.errors import error_body

router = APIRouter(tags=["recordings"])

ID_PATTERN = r"^[0-9a-f]{32}$"
CURSOR_PATTERN = r"^[0-9]{1,20}-[0-9a-f]{32}$"
MAX_PAGE = 1000

RecordingStatus = Literal["pending", "kept", "failed"]


class RecordingInfo(ResponseModel):
    """One recording: where it is in its life, and how to fetch it."""

    id: str = Field(description="recording id = request id (32 hex digits)")
    endpoint: str = Field(description="the endpoint that was called, e.g. 'plan'")
    created: str = Field(description="when the request was answered, ISO 8601 UTC")
    size: int | None = Field(description="[bytes] size of the .rrd; null until kept")
    status: RecordingStatus = Field(
        description="'pending': accepted, being written; 'kept': the .rrd is complete; "
        "'failed': given up after errors"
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
    """Returned instead of the file while it is not available."""

    id: str
    status: RecordingStatus
    endpoint: str
    created: str
    detail: str


def _info(entry_dict: dict) -> RecordingInfo:
    return RecordingInfo(**entry_dict, url=f"/recordings/{entry_dict['id']}")


#: ISO 8601 date or date-time, optional fraction and offset (``Z`` or ``±hh:mm``).
TIME_PATTERN = r"^\d{4}-\d{2}-\d{2}([T ]\d{2}:\d{2}(:\d{2}(\.\d{1,9})?)?)?(Z|[+-]\d{2}(:?\d{2})?)?$"


class _BadTime(ValueError):
    def __init__(self, field: str, value: str, why: str) -> None:
        super().__init__(f"{field} = {value!r} is not an ISO 8601 date-time: {why}")
        self.field = field


def _ns(field: str, value: str | None) -> int | None:
    """[ns since the epoch] of an ISO 8601 text; naive times are UTC, like the day folders."""
    if value is None:
        return None
    try:
        parsed = datetime.fromisoformat(value)
    except ValueError as exc:
        raise _BadTime(field, value, str(exc)) from None
    if parsed.tzinfo is None:
        parsed = parsed.replace(tzinfo=UTC)
    return int(parsed.timestamp() * 1e9)


@router.get(
    "/recordings",
    response_model=RecordingList,
    responses={422: {"description": "a filter is malformed (names the field and the value)"}},
)
def list_recordings(
    recorder: RecorderDep,
    endpoint: Annotated[
        str | None,
        Query(pattern=r"^[a-z][a-z0-9-]{0,31}$", description="only this endpoint, e.g. 'plan'"),
    ] = None,
    status: Annotated[RecordingStatus | None, Query(description="only this status")] = None,
    since: Annotated[
        str | None,
        Query(
            pattern=TIME_PATTERN,
            description="created at or after, ISO 8601 (2026-03-01T08:00:00Z; no offset: UTC)",
        ),
    ] = None,
    until: Annotated[
        str | None,
        Query(pattern=TIME_PATTERN, description="created before, ISO 8601 (no offset = UTC)"),
    ] = None,
    limit: Annotated[int, Query(ge=1, le=MAX_PAGE, description="page size")] = 100,
    cursor: Annotated[
        str | None, Query(pattern=CURSOR_PATTERN, description="'next_cursor' of the last page")
    ] = None,
) -> RecordingList | JSONResponse:
    """Recordings newest first, filtered by endpoint, status and creation time, paginated."""
    after = None
    if cursor is not None:
        created, rid = cursor.split("-")
        after = (int(created), rid)
    try:
        since_ns, until_ns = _ns("since", since), _ns("until", until)
    except _BadTime as exc:
        return JSONResponse(error_body("value_error", ["query", exc.field], str(exc)), 422)
    items, count, nxt = recorder.catalog.page(
        endpoint=endpoint,
        status=status,
        since_ns=since_ns,
        until_ns=until_ns,
        limit=limit,
        cursor=after,
    )
    return RecordingList(
        items=[_info(e.as_dict()) for e in items],
        count=count,
        next_cursor=None if nxt is None else f"{nxt[0]}-{nxt[1]}",
    )


@router.get(
    "/recordings/{recording_id}",
    response_class=FileResponse,
    responses={
        200: {
            "content": {"application/octet-stream": {}},
            "description": "the complete .rrd (open it with `rerun <file>.rrd`)",
        },
        202: {"model": RecordingStatusBody, "description": "accepted, still being written"},
        404: {"description": "no recording with this id (never recorded, or removed)"},
        410: {"model": RecordingStatusBody, "description": "the recording failed"},
    },
)
def get_recording(
    recorder: RecorderDep,
    recording_id: Annotated[
        str, Path(pattern=ID_PATTERN, description="the recording id (32 hex digits)")
    ],
):
    """The ``.rrd`` file (``application/octet-stream``); 202 while pending, 404 if unknown."""
    entry, path = recorder.lookup(recording_id)
    if entry is None or (entry.status == "kept" and path is None):
        return JSONResponse(
            error_body(
                "not_found",
                ["path", "recording_id"],
                f"no recording with id {recording_id} (never recorded, or removed by retention)",
            ),
            status_code=404,
        )
    if entry.status == "kept":
        return FileResponse(
            path, media_type="application/octet-stream", filename=f"{recording_id}.rrd"
        )
    body = RecordingStatusBody(
        id=entry.id,
        status=entry.status,
        endpoint=entry.endpoint,
        created=entry.as_dict()["created"],
        detail="being written; retry shortly"
        if entry.status == "pending"
        else f"the recording could not be written: {entry.error or 'see the service log'}",
    )
    return JSONResponse(body.model_dump(), status_code=202 if entry.status == "pending" else 410)
