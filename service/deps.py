"""Dependencies shared by the routes, and the one way a route answers a recorded request."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any

import orjson
from fastapi import Depends, Request, Response
from pydantic import BaseModel
from starlette.concurrency import run_in_threadpool

from service.recording.recorder import Recorder

_RECORDING_FIELDS = {"recording_id", "recording"}


async def get_recorder(request: Request) -> Recorder:
    # async: FastAPI would run a plain-def dependency in its thread pool, a hop per request
    return request.app.state.recorder


RecorderDep = Annotated[Recorder, Depends(get_recorder)]


def request_id(request: Request) -> str:
    """The request id (32 hex digits) set by the middleware: the recording's id."""
    return request.scope["state"]["request_id"]


def correlation_id(request: Request) -> str | None:
    """The client's own id of the request (its ``X-Request-Id``, when safe), or None."""
    return request.scope["state"].get("correlation_id")


def encode_result(result: BaseModel | Mapping[str, Any]) -> bytes:
    """The result's JSON object, without the recording fields, encoded once.

    A pydantic model is encoded by pydantic-core; a mapping (a route's fast path for large
    numeric bodies, e.g. /plan samples as numpy arrays) by orjson, which writes float64 arrays
    directly, about 3x faster than converting them to lists first. Both write floats as the
    shortest repr that round-trips.
    """
    if isinstance(result, BaseModel):
        return result.__pydantic_serializer__.to_json(result, exclude=_RECORDING_FIELDS)
    return orjson.dumps(
        {k: v for k, v in result.items() if k not in _RECORDING_FIELDS},
        option=orjson.OPT_SERIALIZE_NUMPY,
    )


def _encode(
    raw: bytes | None, body: BaseModel, result: BaseModel | Mapping[str, Any]
) -> tuple[bytes, bytes]:
    """The request as it came (it validated: it is the model's JSON), and the result's."""
    request = raw if raw is not None else body.__pydantic_serializer__.to_json(body)
    return request, encode_result(result)


async def record_and_respond(
    request: Request,
    recorder: Recorder,
    endpoint: str,
    body: BaseModel,
    result: BaseModel | Mapping[str, Any],
    *,
    offload: bool = False,
    record: bool = True,
) -> Response:
    """Commit the request's row and answer with the same bytes.

    The row keeps the request body as the client sent it (it validated against the model), and
    the result encoded once (in the thread pool when ``offload``: large bodies); those bytes
    become the row (``Recorder.record``) and, with the recording fields put in front, the
    response. When the row is committed, the response
    carries ``recording_id`` (= the request id) and the ``X-Recording-Id`` header; otherwise
    ``recording_id`` is null and ``recording`` says why (SPEC §9; ``"disabled"`` also when
    the client asked for no recording, ``record`` false: no row is written). The route's
    ``response_model`` still documents the body in OpenAPI; the fuzzer checks the two agree.
    """
    rid = request_id(request)
    raw = request.scope["state"].get("body")
    if offload:
        request_json, payload = await run_in_threadpool(_encode, raw, body, result)
    else:
        request_json, payload = _encode(raw, body, result)
    if record:
        state = await recorder.record(
            endpoint, rid, request_json, payload, correlation_id=correlation_id(request)
        )
    else:
        state = recorder.opt_out(endpoint)
    kept = state == "kept"
    head = b'{"recording_id":%s,"recording":"%s"' % (
        b'"%s"' % rid.encode() if kept else b"null",
        state.encode(),
    )
    # one copy of a body that may be megabytes: join reads the payload through a view
    tail = (b",", memoryview(payload)[1:]) if payload != b"{}" else (b"}",)
    content = b"".join((head, *tail))
    headers = {"X-Recording-Id": rid} if kept else None
    return Response(content=content, media_type="application/json", headers=headers)
