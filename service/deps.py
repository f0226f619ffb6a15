"""Dependencies shared by the routes, and the one way a route finishes a recorded request."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any

import orjson
from fastapi import Depends, Request, Response
from pydantic import BaseModel

from schemas.cycle_time import CycleTimeRequest
from schemas.distance import DistanceRequest
from schemas.plan import PlanRequest
from schemas.simulate import SimulateRequest
from service.recorder import Recorder

_RECORDING_FIELDS = {"recording_id", "recording"}
#: The recorded endpoints and their request bodies: the request-context middleware opens their
#: recordings (``Recorder.open``) as soon as the body is in, their routes finish them here,
#: and ``service.replay`` validates a spooled body with the same model.
RECORDED: dict[str, type[BaseModel]] = {
    "cycle-time": CycleTimeRequest,
    "distance": DistanceRequest,
    "plan": PlanRequest,
    "simulate": SimulateRequest,
}
RECORDED_PATHS = {f"/{name}": name for name in RECORDED}


async def get_recorder(request: Request) -> Recorder:
    # async: FastAPI would run a plain-def dependency in its thread pool, a hop per request
    return request.app.state.recorder


RecorderDep = Annotated[Recorder, Depends(get_recorder)]


def request_id(request: Request) -> str:
    """The request id (32 hex digits) set by the request-id middleware."""
    return request.scope["state"]["request_id"]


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


def record_and_respond(
    request: Request,
    recorder: Recorder,
    endpoint: str,
    body: BaseModel,
    result: BaseModel | Mapping[str, Any],
) -> Response:
    """Hand the request and its result to the recorder and answer with the same bytes.

    The result is encoded once: those bytes go to the recorder's spool and, with the recording
    fields put in front, to the client. When the recording is kept, the response carries
    ``recording_id`` (= the request id) and the ``X-Recording-Id`` header; otherwise
    ``recording_id`` is null and ``recording`` says why (SPEC §9). The route's
    ``response_model`` still documents the body in OpenAPI; the fuzzer checks the two agree.

    The recording was opened by the middleware when the body arrived (its intent line is
    fsynced meanwhile); without that ticket (a path not in ``RECORDED_PATHS``) the entry is
    spooled in one go, ``Recorder.submit``.
    """
    rid = request_id(request)
    payload = encode_result(result)
    spooled = body.__pydantic_serializer__.to_json(body)
    ticket = request.scope["state"].get("recording")
    if ticket is not None and ticket.endpoint == endpoint:
        state = ticket.finish(spooled, payload)
    elif getattr(recorder, "enabled", True):
        state = recorder.submit(endpoint, rid, spooled, payload)
    else:
        state = "disabled"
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
