"""Dependencies shared by the routes, and the one way a route finishes a recorded request."""

from __future__ import annotations

from typing import Annotated, TypeVar

from fastapi import Depends, Request, Response
from pydantic import BaseModel

from schemas.common import RecordedResponse
from service.recorder import Recorder

R = TypeVar("R", bound=RecordedResponse)


def get_recorder(request: Request) -> Recorder:
    return request.app.state.recorder


RecorderDep = Annotated[Recorder, Depends(get_recorder)]


def request_id(request: Request) -> str:
    """The request id (32 hex digits) set by the request-id middleware."""
    return request.scope["state"]["request_id"]


def record_and_respond(
    request: Request,
    response: Response,
    recorder: Recorder,
    endpoint: str,
    body: BaseModel,
    result: R,
) -> R:
    """Hand the request and its result to the recorder, then stamp the recording fields.

    The recorder only observes: it gets JSON-ready copies. When the recording is kept, the
    response carries ``recording_id`` (= the request id) and the ``X-Recording-Id`` header.
    """
    rid = request_id(request)
    payload = result.model_dump(mode="json", exclude={"recording_id", "recording"})
    state = recorder.submit(endpoint, rid, body.model_dump(mode="json"), payload)
    if state == "kept":
        response.headers["X-Recording-Id"] = rid
        return result.model_copy(update={"recording_id": rid, "recording": state})
    return result.model_copy(update={"recording_id": None, "recording": state})
