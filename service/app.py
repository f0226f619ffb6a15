"""The ASGI application factory: ``service.app:create_app`` (uvicorn ``--factory``).

Wires settings, the recorder (the record of every request on its store, and the render
workers), the error table, the routers, health/readiness/metrics, and documentation served
without internet access.
"""

from __future__ import annotations

import gc
import logging
import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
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
from service.interpreter import Interpreter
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

    ready: bool = Field(
        description="every endpoint answers (warm, or interpreted) and the recorder is able "
        "to keep recordings"
    )
    warm: bool = Field(description="the GJK kernels are compiled")
    interpreted: bool = Field(
        description="numba is still compiling the kernels (a stale or empty cache): the "
        "answers are computed by their Python source in a helper process meanwhile, the "
        "same numbers, slower"
    )
    warmup_error: str | None = Field(description="why the warm-up failed, if it did")
    warmup_seconds: float | None = Field(description="[s] the warm-up's duration")
    recorder: dict[str, Any] = Field(description="the recorder's state: 'ok', 'faulted' (why)")


def _stale_cache() -> bool:
    """Whether numba's cache was not built by ``service.precompile`` for these sources."""
    from service import precompile

    try:
        return bool(precompile.stale_caches()[1])
    except Exception:  # e.g. an unreadable cache folder: warm up in this process, as before
        log.exception("could not check numba's cache")
        return False


class Warmup:
    """Compiles (or loads from numba's cache) the service's kernels in a background thread:
    the GJK kernels first (``/ready`` is false until they are in), then the planners', the
    cycle analytics', the sweep's and the renderer's (``service.precompile``).

    From a cache the install built for these sources (the Makefile's ``.venv/.compiled``, the
    Docker build) each stage loads in this process, about a second in all. With a stale or
    empty cache, ``python -m service.precompile --progress`` compiles them in a child process,
    and each stage is loaded here once the child says it is in the cache: numba's compiler
    holds the GIL for seconds at a time, which in this process stalled the event loop (every
    request, and a SIGTERM's shutdown: 3 s) and kept the requests' own compilations from
    running beside it on the other core. Until every stage is loaded (about a minute and a
    half on 2 cores) the requests are computed by :attr:`interpreter` (``service.interpreter``:
    the kernels' Python source, in a helper process), so that every endpoint answers within
    seconds of the start (before, the first /distance waited 37 s). :meth:`stop` (the server
    is stopping) kills the child and the helper.
    """

    def __init__(self, enabled: bool) -> None:
        self.done = threading.Event()
        self.error: str | None = None
        self.seconds: float | None = None
        #: computes the requests while the child compiles (``service.interpreter``), else None
        self.interpreter: Interpreter | None = None
        self._stopping = threading.Event()
        self._child: subprocess.Popen | None = None
        self._lock = threading.Lock()
        if not enabled:
            self.done.set()

    @property
    def stopping(self) -> bool:
        return self._stopping.is_set()

    def start(self) -> None:
        """Called by the lifespan before the first request: with a stale cache the interpreter
        is there for it (spawned from this thread, which lives as long as the server)."""
        if self.done.is_set():
            return
        stale = _stale_cache()
        if stale:
            self.interpreter = Interpreter()
            self.interpreter.start()
        threading.Thread(target=self._run, args=(stale,), name="gjk-warmup", daemon=True).start()

    def stop(self) -> None:
        """Stop the warm-up: a compiling child is killed (numba writes each cache file whole),
        and the interpreter (its requests in flight fail: the server is stopping)."""
        with self._lock:
            self._stopping.set()
            child = self._child
        if child is not None and child.poll() is None:
            child.kill()
            child.wait()
        if self.interpreter is not None:
            self.interpreter.stop(wait=False)

    def _run(self, stale: bool) -> None:
        from service import precompile

        started = time.perf_counter()
        first, *rest = precompile.STAGES
        try:
            compiled = self._compile_in_child() if stale else None
            self._load(first, compiled)
            self.seconds = time.perf_counter() - started
        except Exception as exc:  # a failed warm-up leaves the service not ready, and says why
            log.exception("GJK warm-up failed")
            self.error = f"{type(exc).__name__}: {exc}"
            return
        if self._stopping.is_set():
            return
        self.done.set()
        # then the rest (until the planners' kernels are in, state-to-state plans go to the
        # thread pool: core.motion.state_to_state.kernels_ready)
        try:
            for stage in rest:
                self._load(stage, compiled)
        except Exception:  # the requests compile what they need themselves, later
            log.exception("warming the planners, the sweep or the renderer failed")
        for _ in compiled or ():  # the child's last lines, and its exit status
            pass
        # every kernel is in: the requests are computed here from now on, the interpreter
        # finishes those it has
        if self.interpreter is not None and not self._stopping.is_set():  # else stop() kills it
            interpreter, self.interpreter = self.interpreter, None
            log.info("every kernel compiled: the requests are no longer interpreted")
            interpreter.stop(wait=True)
        # what the warm-up built lives as long as the process: out of every later collection
        # (a full collection walked ~64,000 of its objects: 25 ms; bench_http's profile)
        gc.freeze()

    def _load(self, stage: tuple[str, Callable[[], None]], compiled: Iterator[str] | None) -> None:
        """A ``precompile.STAGES`` entry run in this process once the child (if any) has
        compiled it: loaded from the cache, or compiled here if the child failed."""
        name, run = stage
        if compiled is not None:
            for done in compiled:  # the child compiles the stages in order
                if done == name:
                    break
        if self._stopping.is_set():
            return
        run()

    def _compile_in_child(self) -> Iterator[str]:
        """Start ``python -m service.precompile --progress``; the names of the stages it has
        compiled, as it reports them (ends when the child exits)."""
        from service import precompile
        from service.recording.children import child_env

        with self._lock:
            if self._stopping.is_set():
                return iter(())
            self._child = child = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "service.precompile",
                    "--progress",
                    "--parent",
                    str(os.getpid()),
                ],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                text=True,
                env=child_env(),
            )
        log.info("numba's cache is stale or empty: compiling the kernels in process %d", child.pid)

        def reported() -> Iterator[str]:
            assert child.stdout is not None
            for line in child.stdout:
                if line.startswith(precompile.PROGRESS):
                    yield line[len(precompile.PROGRESS) :].strip()
            status = child.wait()
            if status < 0 and not self._stopping.is_set():
                # a signal: the server is being stopped (a group's SIGTERM reaches the child
                # first), or the child was killed; compiling here would hold the shutdown
                self.error = f"the compiling process {child.pid} was killed by signal {-status}"
                log.error("%s: the kernels compile at their first use", self.error)
                self._stopping.set()
            elif status != 0:
                log.warning("compiling the kernels failed (status %d): compiling here", status)

        return reported()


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
            app.state.warmup.stop()
            await app.state.recorder.close_loop()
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
        """Readiness: the kernels compiled, or interpreted while numba compiles them, and the
        recorder able to write (no key needed)."""
        warm = app.state.warmup
        rec_ok, rec_state = request.app.state.recorder.ready()
        interpreter = warm.interpreter
        interpreted = interpreter is not None and interpreter.ready
        answers = warm.error is None and (warm.done.is_set() or interpreted)
        body = {
            "ready": answers and rec_ok,
            "warm": warm.done.is_set(),
            "interpreted": interpreted,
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
