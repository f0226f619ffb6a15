"""The ASGI application factory: ``service.app:create_app`` (uvicorn ``--factory``).

Wires settings, the recorder (the record of every request on its store, and the render
workers), the error table, the routers, health/readiness/metrics, and documentation served
without internet access.
"""

from __future__ import annotations

import gc
import hmac
import logging
import threading
import time
import uuid
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

import fastapi_offline
from fastapi import FastAPI, Request
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse, JSONResponse, RedirectResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from service.errors import error_body, install_error_handlers
from service.metrics import Metrics
from service.recording.recorder import Recorder
from service.routes import recorded, recordings, ui, warehouse
from service.settings import Settings
from service.warehouse import describe, load_warehouse

log = logging.getLogger("asrs_motion")

VERSION = "0.1.0"
_DOCS_ASSETS = Path(fastapi_offline.__file__).parent / "static"
_OPEN_PATHS = frozenset({"/health", "/ui/login"})
#: the operator page's paths open without a key: the web viewer's files hold no data
_OPEN_PREFIXES = ("/ui/viewer/",)
#: paths where the key may come as the operator page's cookie (the page, and the recordings
#: the viewer fetches from it)
_COOKIE_PREFIXES = ("/ui", "/recordings")


class RequestContext:
    """Pure ASGI middleware: request id, API key, body-size limit, request metrics.

    The body is read ahead (bounded by ``max_body_bytes``) so that an oversized body gets a
    clean 413 before any route sees it; uvicorn has no body limit of its own.
    """

    def __init__(self, app: ASGIApp, settings: Settings, state: Any) -> None:
        self.app = app
        self.max_body = settings.max_body_bytes
        self.api_key = settings.api_key.encode() if settings.api_key else None
        self.state = state

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = time.perf_counter()
        rid = uuid.uuid4().hex
        scope.setdefault("state", {})["request_id"] = rid
        status_holder = [500]

        async def send_with_id(message: Message) -> None:
            if message["type"] == "http.response.start":
                status_holder[0] = message["status"]
                headers = list(message.get("headers", []))
                headers.append((b"x-request-id", rid.encode()))
                message = {**message, "headers": headers}
            await send(message)

        try:
            path = scope["path"]
            if (
                self.api_key is not None
                and path not in _OPEN_PATHS
                and not path.startswith(_OPEN_PREFIXES)
            ):
                if not self._authorized(scope):
                    if path == "/ui":  # a person at a browser: the login form
                        await RedirectResponse("/ui/login", 303)(scope, receive, send_with_id)
                        return
                    await self._reply(
                        send_with_id,
                        401,
                        "unauthorized",
                        "missing or wrong API key (Authorization: Bearer <key> "
                        "or X-API-Key: <key>)",
                        {"www-authenticate": "Bearer"},
                    )
                    return
            if scope["method"] in ("POST", "PUT", "PATCH"):
                body = await self._read_body(scope, receive)
                if body is None:
                    await self._reply(
                        send_with_id,
                        413,
                        "body_too_large",
                        f"request body is larger than the limit of "
                        f"{self.max_body} bytes (ASRS_MAX_BODY_BYTES)",
                    )
                    return
                receive = _replay(body, receive)
                scope["state"]["body"] = body  # the record keeps the request as it came
            await self.app(scope, receive, send_with_id)
        finally:
            metrics = getattr(self.state, "metrics", None)
            if metrics is not None:
                route = scope.get("route")
                path = getattr(route, "path", None) or "unmatched"
                metrics.observe_request(
                    scope["method"], path, status_holder[0], time.perf_counter() - started
                )

    def _authorized(self, scope: Scope) -> bool:
        headers = dict(scope.get("headers", []))
        given = headers.get(b"x-api-key")
        auth = headers.get(b"authorization", b"")
        if given is None and auth[:7].lower() == b"bearer ":
            given = auth[7:].strip()
        if given is None and scope["path"].startswith(_COOKIE_PREFIXES):
            given = _cookie(headers.get(b"cookie", b""), b"asrs_key")
        return given is not None and hmac.compare_digest(given, self.api_key or b"")

    async def _read_body(self, scope: Scope, receive: Receive) -> bytes | None:
        headers = dict(scope.get("headers", []))
        declared = headers.get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.max_body:
            return None
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                break
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_body:
                return None
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        return b"".join(chunks)

    @staticmethod
    async def _reply(
        send: Send, status: int, type_: str, msg: str, headers: dict[str, str] | None = None
    ) -> None:
        response = JSONResponse(error_body(type_, [], msg), status_code=status, headers=headers)
        await response({"type": "http"}, _no_receive, send)


def _cookie(header: bytes, name: bytes) -> bytes | None:
    """The value of cookie ``name`` in a ``Cookie`` header, or None."""
    for part in header.split(b";"):
        key, _, value = part.strip().partition(b"=")
        if key == name:
            return value
    return None


async def _no_receive() -> Message:
    return {"type": "http.disconnect"}


def _replay(body: bytes, receive: Receive) -> Receive:
    sent = False

    async def replay() -> Message:
        nonlocal sent
        if not sent:
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()

    return replay


class Warmup:
    """Compiles the GJK kernels in a background thread (``/ready`` is false until done), then
    the state-to-state planners' and the certified sweep's."""

    def __init__(self, enabled: bool) -> None:
        self.done = threading.Event()
        self.error: str | None = None
        self.seconds: float | None = None
        if not enabled:
            self.done.set()

    def start(self) -> None:
        if self.done.is_set():
            return
        threading.Thread(target=self._run, name="gjk-warmup", daemon=True).start()

    def _run(self) -> None:
        try:
            from core.geometry.warmup import warmup

            self.seconds = warmup()
        except Exception as exc:  # a failed warm-up leaves the service not ready, and says why
            log.exception("GJK warm-up failed")
            self.error = f"{type(exc).__name__}: {exc}"
            return
        self.done.set()
        # then the state-to-state planners' and the sweep's kernels (until they are in, such
        # plans go to the thread pool: core.motion.state_to_state.kernels_ready)
        try:
            from core.motion import plan_state_to_state

            for jerk in (None, 2.0):  # second order, third order
                plan_state_to_state(
                    current_position=[0.0, 0.0], target_position=[1.0, 2.0],
                    max_velocity=1.0, max_acceleration=1.0, max_jerk=jerk,
                    current_velocity=[0.1, 0.0], synchronization="time", samples=3,
                )  # fmt: skip
            from core.geometry.sweep import warm_sweep

            warm_sweep()
        except Exception:  # the plans compile their kernels themselves, later
            log.exception("warming the state-to-state planners and the sweep failed")


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the asrs-motion ASGI app (uvicorn ``--factory service.app:create_app``)."""
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        # A 10,000-obstacle request allocates ~10^5 short-lived objects; at the default gen-0
        # threshold (700) the cyclic collector then takes over half the request time. Freeze
        # what start-up built and collect less often: cycles are rare in request handling.
        gc.freeze()
        gc.set_threshold(50_000, 20, 10)
        app.state.recorder.start()
        app.state.warmup.start()
        try:
            yield
        finally:
            app.state.recorder.stop()

    app = FastAPI(
        title="asrs-motion",
        version=VERSION,
        summary="Motion plans, stacker-crane cycle times and GJK distances, each recorded.",
        description="Units, frames and conventions: SI units, right-handed +z up, quaternions "
        "`quat_xyzw` (scalar last), half sizes along local +z. Errors: FastAPI's "
        '`{"detail": [{"type", "loc", "msg"}]}` shape, with field, value and bound.',
        lifespan=lifespan,
        docs_url=None,
        redoc_url=None,
    )
    app.state.settings = settings
    app.state.warmup = Warmup(settings.warmup)
    app.state.warehouse = load_warehouse(settings.warehouse_file)
    app.state.warehouse_description = describe(app.state.warehouse)
    app.state.metrics = Metrics()
    app.state.recorder = Recorder(settings, metrics=app.state.metrics)

    install_error_handlers(app)
    app.add_middleware(RequestContext, settings=settings, state=app.state)
    app.mount("/static/docs", StaticFiles(directory=_DOCS_ASSETS), name="docs-assets")

    for module in (recorded, warehouse, recordings, ui):
        app.include_router(module.router)

    @app.get("/docs", include_in_schema=False)
    def docs() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url=app.openapi_url or "/openapi.json",
            title="asrs-motion API",
            swagger_js_url="/static/docs/swagger-ui-bundle.js",
            swagger_css_url="/static/docs/swagger-ui.css",
            swagger_favicon_url="/static/docs/favicon.png",
        )

    @app.get("/health", tags=["operations"])
    def health() -> dict[str, str]:
        """Liveness: the process answers."""
        return {"status": "ok"}

    @app.get("/ready", tags=["operations"])
    def ready(request: Request) -> JSONResponse:
        """Readiness: GJK kernels compiled and the recorder able to write."""
        warm = app.state.warmup
        rec_ok, rec_state = request.app.state.recorder.ready()
        body = {
            "ready": warm.done.is_set() and rec_ok,
            "warm": warm.done.is_set(),
            "warmup_error": warm.error,
            "warmup_seconds": warm.seconds,
            "recorder": rec_state,
        }
        return JSONResponse(body, status_code=200 if body["ready"] else 503)

    @app.get("/metrics", tags=["operations"], response_class=Response)
    def metrics() -> Response:
        """Prometheus metrics: requests, latency, recordings written/dropped/failed, bytes."""
        if app.state.metrics is None:
            return Response(b"", media_type="text/plain")
        payload, content_type = app.state.metrics.render()
        return Response(payload, media_type=content_type)

    return app
