"""``make serve``: the service on ``$HOST:$PORT`` with ``ASRS_WORKERS`` uvicorn workers on one
store, and its render workers.

``python -m service.serve [--host H] [--port P] [--workers N]`` (defaults: ``HOST``, ``PORT`` from
the environment, else 127.0.0.1:8000; ``ASRS_WORKERS``, else 1). The render workers
(``ASRS_RENDER_WORKERS``) are started here, once for the whole service, not by each uvicorn
worker. All processes write their Prometheus counters into one multiprocess folder, so any
worker's ``/metrics`` reports the whole service. SIGTERM or SIGINT stops it: uvicorn finishes the
requests in flight, the render workers their batch (what is pending stays in the store for the
next start), and the process exits with status 0.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import sys
import tempfile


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

    from service.recording.pool import WorkerPool
    from service.settings import Settings

    settings = Settings()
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
        )
    finally:
        if pool is not None:
            pool.stop()
        shutil.rmtree(metrics_dir, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
