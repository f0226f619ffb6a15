"""``GET /recordings`` and ``GET /recordings/{recording_id}``: find and fetch recordings.

The listing is a query on the record of requests (SPEC §13): by endpoint (one of the
registry's, a 422 listing them otherwise), status, creation time, and the client's correlation
id (its ``X-Request-Id``). ``HEAD /recordings/{id}`` answers the headers a GET would (download
tools ask it first; the middleware answers every GET route's HEAD). Ids are validated against
``^[0-9a-f]{32}$`` before anything else (422 otherwise) and looked up in the store: a file's
path is built by the store from the row, never from client text, so no client input reaches
the filesystem. A row not drawn yet is drawn on demand, so a kept id always gets its file.
"""

from __future__ import annotations

from datetime import UTC, datetime, timedelta
from typing import Annotated, Literal

from fastapi import APIRouter, Path, Query
from fastapi.responses import FileResponse, JSONResponse, Response

from schemas.recordings import RecordingInfo, RecordingList, RecordingStatus, RecordingStatusBody
from service.deps import RecorderDep
from service.endpoints import ENDPOINTS
from service.errors import ErrorBody, error_body, error_responses
from service.recording.rows import Row, StoreError, iso_utc

router = APIRouter(tags=["recordings"])

ID_PATTERN = r"^[0-9a-f]{32}$"
CURSOR_PATTERN = r"^[0-9]{1,20}-[0-9a-f]{32}$"
MAX_PAGE = 1000

#: the registry's endpoints: a misspelt one is a 422 that lists them
EndpointName = Literal[tuple(ENDPOINTS)]  # type: ignore[valid-type]
#: a client's correlation id, as the middleware accepts it
CORRELATION_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9._:/+=@-]{0,127}$"


def _info(row: Row) -> RecordingInfo:
    return RecordingInfo(
        id=row.id,
        endpoint=row.endpoint,
        correlation_id=row.correlation_id,
        created=iso_utc(row.created_ns),
        size=row.size,
        status=row.state,
        url=f"/recordings/{row.id}",
    )


def _unavailable(exc: StoreError) -> JSONResponse:
    return JSONResponse(
        error_body("store_unavailable", [], f"the record of requests cannot be read: {exc}"),
        status_code=503,
    )


#: ISO 8601 date or date-time, optional fraction and offset (``Z`` or ``±hh:mm``).
TIME_PATTERN = r"^\d{4}-\d{2}-\d{2}([T ]\d{2}:\d{2}(:\d{2}(\.\d{1,9})?)?)?(Z|[+-]\d{2}(:?\d{2})?)?$"


_EPOCH = datetime(1970, 1, 1, tzinfo=UTC)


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
    # exact: a float timestamp would round a microsecond-precise time off by up to 1 µs
    return (parsed - _EPOCH) // timedelta(microseconds=1) * 1000


@router.get(
    "/recordings",
    response_model=RecordingList,
    responses=error_responses(401, 422, 500)
    | {503: {"model": ErrorBody, "description": "the store cannot be read, or overloaded"}},
)
def list_recordings(
    recorder: RecorderDep,
    endpoint: Annotated[
        EndpointName | None, Query(description="only this endpoint, e.g. 'plan'")
    ] = None,
    status: Annotated[RecordingStatus | None, Query(description="only this status")] = None,
    correlation_id: Annotated[
        str | None,
        Query(
            pattern=CORRELATION_PATTERN,
            description="only the requests sent with this X-Request-Id (e.g. 'wms-order-4711')",
        ),
    ] = None,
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
    try:
        items, count, nxt = recorder.page(
            endpoint=endpoint,
            state=status,
            correlation_id=correlation_id,
            since_ns=since_ns,
            until_ns=until_ns,
            limit=limit,
            cursor=after,
        )
    except StoreError as exc:
        return _unavailable(exc)
    return RecordingList(
        items=[_info(row) for row in items],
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
        404: {
            "model": ErrorBody,
            "description": "no recording with this id (never recorded, or removed)",
        },
        410: {"model": RecordingStatusBody, "description": "the recording could not be drawn"},
        503: {"model": ErrorBody, "description": "the store cannot be read, or overloaded"},
    }
    | error_responses(401, 422, 500),
)
# the same with the extension the web viewer needs to recognise a file (registered first:
# the route above would take "<id>.rrd" as an id, and refuse it)
@router.get("/recordings/{recording_id}.rrd", include_in_schema=False)
async def get_recording(
    recorder: RecorderDep,
    recording_id: Annotated[
        str, Path(pattern=ID_PATTERN, description="the recording id (32 hex digits)")
    ],
):
    """The ``.rrd`` file (``application/octet-stream``), drawn now if it was not yet. ``HEAD``
    answers the same headers (``content-length`` included) without the file."""
    try:
        row, data = await recorder.fetch(recording_id)
    except StoreError as exc:
        return _unavailable(exc)
    if row is None:
        return JSONResponse(
            error_body(
                "not_found",
                ["path", "recording_id"],
                f"no recording with id {recording_id} (never recorded, or removed by retention)",
            ),
            status_code=404,
        )
    if data is None:
        body = RecordingStatusBody(
            id=row.id,
            status="failed",
            endpoint=row.endpoint,
            created=iso_utc(row.created_ns),
            detail=f"the recording could not be drawn: {row.error or 'see the service log'}",
        )
        return JSONResponse(body.model_dump(), status_code=410)
    disposition = {"content-disposition": f'attachment; filename="{recording_id}.rrd"'}
    if isinstance(data, bytes):
        return Response(data, media_type="application/octet-stream", headers=disposition)
    return FileResponse(data, media_type="application/octet-stream", filename=f"{recording_id}.rrd")
