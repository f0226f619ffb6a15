"""``make serve``: the service on ``$HOST:$PORT`` with ``ASRS_WORKERS`` uvicorn workers on one
store, and its render workers.

``python -m service.serve [--host H] [--port P] [--workers N]`` (defaults: ``HOST``, ``PORT`` from
the environment, else 127.0.0.1:8000; ``ASRS_WORKERS``, else 1). The render workers
(``ASRS_RENDER_WORKERS``) are started here, once for the whole service, not by each uvicorn
worker. All processes write their Prometheus counters into one multiprocess folder, so any
worker's ``/metrics`` reports the whole service.

HTTP limits, from the settings: header size and time and a JSON 503 past
``ASRS_LIMIT_CONCURRENCY`` (:mod:`service.http`), ``ASRS_KEEP_ALIVE_SECONDS``, and the body's
size and time (:mod:`service.middleware`); no ``server`` header; one access-log line per
request with its ids (``asrs_motion.access``, instead of uvicorn's). Bound beyond loopback
without ``ASRS_API_KEY``, it says at start that anyone who reaches it can read every request.

The event loop is asyncio's, not uvloop (uvicorn's choice when it is installed): under load,
uvloop took in one new connection per turn of the loop, after serving every connection it
already had, so the 32nd connection of a client opened against a busy worker had its first
answer seconds late (wrk, 32 connections, /cycle-time with 100 jobs: its first request 1.8 s
after the first connection's; p99 14x p50). asyncio accepts them all at once; requests/s were
the same within the noise, p99 came down to 1.3-1.7x p50 (docs/benchmarks.md "HTTP").

SIGTERM or SIGINT stops it, sent to this process or to its whole group (systemd, ``docker
stop`` of a shell, Ctrl-C): the render workers ignore them and are stopped from here; uvicorn
finishes the requests in flight (at most ``ASRS_SHUTDOWN_TIMEOUT_SECONDS``), the render workers
their batch (what is pending stays in the store for the next start), and the process exits with
status 0 (not uvicorn's 128 + the signal).
"""

from __future__ import annotations

import argparse
import copy
import ipaddress
import logging
import logging.config
import os
import shutil
import signal
import sys
import tempfile
from typing import Any

log = logging.getLogger("asrs_motion")


def loopback(host: str) -> bool:
    """Whether ``host`` is reachable only from this machine."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def log_config(level: str) -> dict[str, Any]:
    """uvicorn's logging, plus the service's loggers on the same handler."""
    from uvicorn.config import LOGGING_CONFIG

    config = copy.deepcopy(LOGGING_CONFIG)
    config["loggers"]["asrs_motion"] = {
        "handlers": ["default"],
        "level": level.upper(),
        "propagate": False,
    }
    return config


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m service.serve", description=__doc__)
    parser.add_argument("--host", default=os.environ.get("HOST", "127.0.0.1"))
    parser.add_argument("--port", type=int, default=int(os.environ.get("PORT", "8000")))
    parser.add_argument("--workers", type=int, default=None, help="uvicorn workers")
    args = parser.parse_args(argv)

    # before prometheus_client is imported anywhere: every process counts into this folder
    metrics_dir = tempfile.mkdtemp(prefix="asrs-metrics-")
    os.environ["PROMETHEUS_MULTIPROC_DIR"] = metrics_dir
    import uvicorn

    from service.http import BoundedHttpToolsProtocol
    from service.recording.pool import WorkerPool
    from service.settings import Settings

    settings = Settings()
    logging_setup = log_config(settings.log_level)
    logging.config.dictConfig(logging_setup)
    if settings.api_key is None and not loopback(args.host):
        log.warning(
            "listening on %s without ASRS_API_KEY: anyone who reaches this port can read every "
            "client's recorded requests and responses (GET /recordings); set ASRS_API_KEY",
            args.host,
        )
    workers = args.workers or settings.workers
    pool = None
    if settings.recording_enabled and settings.render_workers > 0:
        pool = WorkerPool(settings, settings.render_workers, metrics_dir)
    # the uvicorn workers start none of their own
    os.environ["ASRS_RENDER_WORKERS"] = "0"
    # uvicorn re-raises the signal that stopped it; with this handler in place that ends here
    # instead of killing the process before the render workers are stopped
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: None)
    try:
        if pool is not None:
            pool.start()
        uvicorn.run(
            "service.app:create_app",
            factory=True,
            host=args.host,
            port=args.port,
            workers=workers,
            log_level=settings.log_level,
            log_config=logging_setup,
            access_log=False,  # the service's own, with the request's ids
            http=BoundedHttpToolsProtocol,
            loop="asyncio",  # not uvloop: it starved new connections under load (docstring)
            timeout_keep_alive=settings.keep_alive_seconds,  # type: ignore[arg-type]
            limit_concurrency=settings.limit_concurrency,
            timeout_graceful_shutdown=settings.shutdown_timeout_seconds,  # type: ignore[arg-type]
            server_header=False,
        )
    finally:
        if pool is not None:
            pool.stop()
        shutil.rmtree(metrics_dir, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
