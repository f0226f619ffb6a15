"""``POST /<name>`` for every endpoint of the registry (``service.endpoints``), recorded.

Each route reads its body itself (:class:`RecordedRoute`): it must be JSON (415 otherwise),
it is parsed and validated in one step by the endpoint's request model (``model_validate_json``:
malformed JSON, invalid UTF-8, a 100,000-digit number or nesting 1,000 deep is a 422 like any
other violation, never FastAPI's 400), on the event loop when small and in the thread pool when
large (a few at a time: a body of 10^6 bad numbers costs a second of validation), and its errors
are reported as the first ``MAX_ERRORS`` and a count. Then it computes (on the event loop when
``inline`` says it is cheap, else in the thread pool; in the interpreter while numba compiles
the kernels: ``service.interpreter``), commits the request's row and answers
with the same bytes (``service.deps.record_and_respond``).

Headers: ``X-Record: false`` answers without keeping a row (``"recording": "disabled"``,
counted in ``asrs_recordings_opted_out_total``); a client's ``X-Request-Id`` is kept with the
row as its correlation id (``service.middleware``). The OpenAPI operation takes its summary,
description (the compute function's docstring), examples and response model from the entry.
"""

# no ``from __future__ import annotations``: the handler's body annotation is evaluated here,
# from the registry entry, for FastAPI to read

import asyncio
import inspect
from collections.abc import Callable, Coroutine
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Body, Header, Request, Response
from fastapi.routing import APIRoute
from pydantic import BaseModel, ValidationError
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException

from service.deps import record_and_respond
from service.endpoints import ENDPOINTS, Endpoint
from service.errors import RequestInvalid, error_responses, first_errors, validation_detail
from service.interpreter import BrokenProcessPool

#: [bytes] bodies larger than this are validated in the thread pool
LARGE_BODY = 64 * 1024
#: large bodies validated at once (each may take a second and hundreds of megabytes)
LARGE_BODY_SLOTS = 2

REQUEST_ID_DOC = (
    "Your own id for this request (correlation id), e.g. `wms-order-4711`: 1 to 128 letters, "
    "digits and `._:/+=@-`. It is echoed in the response's `X-Request-Id`, logged, and kept "
    "with the recording (`GET /recordings?correlation_id=...`); the recording id stays the "
    "service's own. An id outside those bounds is replaced by the service's."
)
RECORD_DOC = (
    "`false`: answer without keeping a recording (`recording`: `disabled`); default `true`."
)


def is_json(content_type: str | None) -> bool:
    """A JSON media type (``application/json``, ``application/*+json``), or none given (read as
    JSON, as FastAPI does)."""
    if not content_type:
        return True
    media = content_type.split(";", 1)[0].strip().lower()
    return media == "application/json" or (
        media.startswith("application/") and media.endswith("+json")
    )


def wants_record(request: Request) -> bool:
    """What ``X-Record`` asks (true when absent); 422 naming the header otherwise."""
    value = request.headers.get("x-record")
    if value is None or value == "true":
        return True
    if value == "false":
        return False
    raise RequestInvalid(
        validation_detail(
            [
                {
                    "type": "literal_error",
                    "loc": ("header", "x-record"),
                    "msg": "X-Record should be 'true' or 'false'",
                    "input": value,
                }
            ]
        )
    )


def parse_body(model: type[BaseModel], raw: bytes) -> BaseModel:
    """The body as ``model``, or :class:`RequestInvalid` with the answer's entries."""
    if not raw.strip():
        raise RequestInvalid(
            [{"type": "missing", "loc": ["body"], "msg": "body: a JSON object is required"}]
        )
    try:
        return model.model_validate_json(raw)
    except ValidationError as exc:
        errors = first_errors(exc)
        raise RequestInvalid(validation_detail(errors, model, exc.error_count())) from None


async def read_body(request: Request, model: type[BaseModel]) -> BaseModel:
    content_type = request.headers.get("content-type")
    if not is_json(content_type):
        raise HTTPException(
            415,
            detail=[
                {
                    "type": "unsupported_media_type",
                    "loc": ["header", "content-type"],
                    "msg": f"the body must be JSON sent with 'content-type: application/json'"
                    f" (got {content_type[:100]!r})",
                }
            ],
        )
    raw = await request.body()
    if len(raw) <= LARGE_BODY:
        return parse_body(model, raw)
    state = request.app.state
    slots = getattr(state, "large_body_slots", None)
    if slots is None:
        slots = state.large_body_slots = asyncio.Semaphore(LARGE_BODY_SLOTS)
    async with slots:
        return await run_in_threadpool(parse_body, model, raw)


class RecordedRoute(APIRoute):
    """A route that reads its body as described in the module docstring, then calls its
    endpoint function with it. FastAPI still reads the function's signature for OpenAPI."""

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        endpoint: Endpoint = self.endpoint.registry_entry  # type: ignore[attr-defined]
        call = self.endpoint

        async def handle(request: Request) -> Response:
            body = await read_body(request, endpoint.request)
            return await call(body, request)

        return handle


router = APIRouter(route_class=RecordedRoute)


def compute(endpoint: Endpoint, body: Any, warehouse: Any) -> Any:
    """``endpoint.compute``, once more when numba refused to compile because the warm-up had
    just finished: a request that waited for numba's compiler lock while the warm-up compiled
    a kernel it needs finds compilation disabled (numba checks that before it looks for the
    now compiled kernel) and gets ``RuntimeError``; the second call uses the kernel."""
    try:
        return endpoint.compute(body, warehouse)
    except RuntimeError as exc:
        if str(exc) != "compilation disabled":
            raise
        return endpoint.compute(body, warehouse)


async def interpreted(request: Request, endpoint: Endpoint, body: Any, warehouse: Any) -> Any:
    """The answer computed by the interpreter while numba compiles the kernels (``Warmup``,
    ``service.interpreter``), or None when there is none (the usual case): the helper is gone
    because every kernel is in, or it died; then the caller computes here. A 503 when the
    server is stopping (the helper is killed with the warm-up)."""
    warmup = request.app.state.warmup
    interpreter = warmup.interpreter
    if interpreter is None:
        return None
    try:
        out = await interpreter.compute(endpoint.name, body, warehouse)
    except BrokenProcessPool:
        if warmup.stopping:
            raise HTTPException(503, "the server is stopping: send the request again") from None
        return None
    except Exception:  # a domain error raised there: the answer is its computation's too
        _count_interpreted(request, endpoint)
        raise
    _count_interpreted(request, endpoint)
    return out


def _count_interpreted(request: Request, endpoint: Endpoint) -> None:
    if (metrics := request.app.state.metrics) is not None:
        metrics.interpreted.labels(endpoint.name).inc()


def _route(endpoint: Endpoint) -> None:
    async def handler(
        body: Annotated[endpoint.request, Body(openapi_examples=endpoint.examples)],
        request: Request,
        x_request_id: Annotated[str | None, Header(description=REQUEST_ID_DOC)] = None,
        x_record: Annotated[Literal["true", "false"] | None, Header(description=RECORD_DOC)] = None,
    ) -> Response:
        record = wants_record(request)
        recorder = request.app.state.recorder
        warehouse = request.app.state.warehouse
        if (out := await interpreted(request, endpoint, body, warehouse)) is not None:
            return await record_and_respond(
                request, recorder, endpoint.name, body, out, offload=True, record=record
            )
        if endpoint.inline(body):
            out = compute(endpoint, body, warehouse)
            return await record_and_respond(
                request, recorder, endpoint.name, body, out, record=record
            )
        out = await run_in_threadpool(compute, endpoint, body, warehouse)
        return await record_and_respond(
            request, recorder, endpoint.name, body, out, offload=True, record=record
        )

    handler.registry_entry = endpoint  # type: ignore[attr-defined]
    router.add_api_route(
        endpoint.path,
        handler,
        methods=["POST"],
        response_model=endpoint.response_model,
        summary=endpoint.summary,
        description=inspect.getdoc(endpoint.compute),
        tags=[endpoint.name],
        name=endpoint.name.replace("-", "_"),
        operation_id=endpoint.name.replace("-", "_"),
        responses=error_responses(401, 408, 413, 415, 422, 500, 503),
    )


for _endpoint in ENDPOINTS.values():
    _route(_endpoint)
