"""``POST /<name>`` for every endpoint of the registry (``service.endpoints``), recorded.

Each route validates the body with the endpoint's request model, computes (on the event loop
when ``inline`` says it is cheap, else in the thread pool), commits the request's row and
answers with the same bytes (``service.deps.record_and_respond``). The OpenAPI operation takes
its summary, description (the compute function's docstring) and response model from the entry.
"""

# no ``from __future__ import annotations``: the handler's body annotation is evaluated here,
# from the registry entry, for FastAPI to read

import inspect

from fastapi import APIRouter, Request, Response
from starlette.concurrency import run_in_threadpool

from service.deps import RecorderDep, record_and_respond
from service.endpoints import ENDPOINTS, Endpoint

router = APIRouter()


def _route(endpoint: Endpoint) -> None:
    async def handler(body: endpoint.request, request: Request, recorder: RecorderDep) -> Response:
        warehouse = request.app.state.warehouse
        if endpoint.inline(body):
            out = endpoint.compute(body, warehouse)
            return await record_and_respond(request, recorder, endpoint.name, body, out)
        out = await run_in_threadpool(endpoint.compute, body, warehouse)
        return await record_and_respond(request, recorder, endpoint.name, body, out, offload=True)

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
    )


for _endpoint in ENDPOINTS.values():
    _route(_endpoint)
