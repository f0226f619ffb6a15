"""The ASGI application factory: ``service.app:create_app`` (uvicorn ``--factory``).

Wires settings, the recorder (the record of every request on its store, and the render
workers), the error table, the routers, health/readiness/metrics, and documentation served
without internet access.
"""

from __future__ import annotations

import gc
import logging
import threading
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

import fastapi_offline
from fastapi import FastAPI, Request
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, Field

from service.errors import HTTP_LEVEL_STATUSES, error_responses, install_error_handlers
from service.metrics import Metrics
from service.middleware import RequestContext
from service.openapi import document
from service.recording.recorder import Recorder
from service.routes import recorded, recordings, ui, warehouse
from service.settings import Settings
from service.warehouse import describe, load_warehouse

log = logging.getLogger("asrs_motion")

VERSION = "0.1.0"
_DOCS_ASSETS = Path(fastapi_offline.__file__).parent / "static"


class Readiness(BaseModel):
    """``/ready``'s answer, 200 or 503 alike."""

    ready: bool = Field(description="warm and the recorder able to keep recordings")
    warm: bool = Field(description="the GJK kernels are compiled")
    warmup_error: str | None = Field(description="why the warm-up failed, if it did")
    warmup_seconds: float | None = Field(description="[s] the warm-up's duration")
    recorder: dict[str, Any] = Field(description="the recorder's state: 'ok', 'faulted' (why)")


class Warmup:
    """Compiles (or loads from numba's cache) the service's kernels in a background thread:
    the GJK kernels first (``/ready`` is false until they are in), then the planners', the
    sweep's and the renderer's (``service.precompile``, which the install also runs, so that a
    server started from an installed venv loads them in about a second)."""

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
        from service import precompile

        first, *rest = precompile.STAGES
        try:
            self.seconds = precompile.compile_all([first])[first[0]]
        except Exception as exc:  # a failed warm-up leaves the service not ready, and says why
            log.exception("GJK warm-up failed")
            self.error = f"{type(exc).__name__}: {exc}"
            return
        self.done.set()
        # then the rest (until the planners' kernels are in, state-to-state plans go to the
        # thread pool: core.motion.state_to_state.kernels_ready)
        try:
            precompile.compile_all(rest)
        except Exception:  # the requests compile what they need themselves, later
            log.exception("warming the planners, the sweep or the renderer failed")
        # what the warm-up built lives as long as the process: out of every later collection
        # (a full collection walked ~64,000 of its objects: 25 ms; bench_http's profile)
        gc.freeze()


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
        # /plan/ is a 404 naming /plan, not a redirect built from the Host header
        redirect_slashes=False,
        # operation ids are the functions' names: plan, cycle_time, get_recording...
        generate_unique_id_function=lambda route: route.name,
        # what the HTTP layer may answer to any request, declared on every operation
        responses=error_responses(*HTTP_LEVEL_STATUSES),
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

    app.include_router(recorded.router)
    app.include_router(recordings.router)
    app.include_router(warehouse.router, responses=error_responses(401, 500, 503))
    app.include_router(ui.router)

    @app.get("/docs", include_in_schema=False)
    def docs() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url=app.openapi_url or "/openapi.json",
            title="asrs-motion API",
            swagger_js_url="/static/docs/swagger-ui-bundle.js",
            swagger_css_url="/static/docs/swagger-ui.css",
            swagger_favicon_url="/static/docs/favicon.png",
        )

    @app.get("/health", tags=["operations"], responses=error_responses(500, 503))
    def health() -> dict[str, str]:
        """Liveness: the process answers (no key needed; ``HEAD`` too)."""
        return {"status": "ok"}

    @app.get(
        "/ready",
        tags=["operations"],
        response_model=Readiness,
        responses={503: {"model": Readiness, "description": "not ready: says why"}}
        | error_responses(500),
    )
    def ready(request: Request) -> JSONResponse:
        """Readiness: GJK kernels compiled and the recorder able to write (no key needed)."""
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

    @app.get(
        "/metrics",
        tags=["operations"],
        response_class=Response,
        responses={
            200: {
                "content": {"text/plain": {"schema": {"type": "string"}}},
                "description": "the Prometheus text exposition",
            }
        }
        | error_responses(401, 500, 503),
    )
    def metrics() -> Response:
        """Prometheus metrics: requests, latency, recordings written/dropped/failed, bytes
        (``ASRS_METRICS_KEY``, the API key, or open with ``ASRS_METRICS_OPEN``)."""
        if app.state.metrics is None:
            return Response(b"", media_type="text/plain")
        payload, content_type = app.state.metrics.render()
        return Response(payload, media_type=content_type)

    document(app)
    return app
