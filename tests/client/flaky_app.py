"""A real service that answers every POST 503, 503, then as usual (and again): for the
client's retry test (``uvicorn --factory tests.client.flaky_app:create``)."""

from __future__ import annotations

import itertools

from starlette.responses import JSONResponse
from starlette.types import ASGIApp, Receive, Scope, Send

from service.app import create_app


class Flaky:
    """Two of every three POSTs get 503 with ``Retry-After: 0``."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app
        self.count = itertools.count()

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http" and scope["method"] == "POST" and next(self.count) % 3 != 2:
            body = {"detail": [{"type": "unavailable", "loc": [], "msg": "try again"}]}
            response = JSONResponse(body, status_code=503, headers={"retry-after": "0"})
            await response(scope, receive, send)
            return
        await self.app(scope, receive, send)


def create():
    app = create_app()
    app.add_middleware(Flaky)
    return app
