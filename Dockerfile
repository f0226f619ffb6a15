# Production image of asrs-motion. Install steps mirror the Makefile's (pip install of the
# package from pyproject.toml, non-editable here); the service runs as a non-root user on
# 0.0.0.0:8000, as `make serve` does: python -m service.serve, ASRS_WORKERS uvicorn workers and
# ASRS_RENDER_WORKERS render workers on one store (SQLite in the recordings volume by default;
# ASRS_DATABASE_URL=postgresql://... for several replicas).
#
# - The base is pinned to a patch release (pin its digest too where your registry allows).
# - Every numba kernel is compiled once at build time (python -m service.precompile, ~60 s on 2 cores)
#   into NUMBA_CACHE_DIR, in the image (not /tmp, which a read-only or tmpfs /tmp would hide),
#   so a container loads them in about a second and is ready in a few.
# - The rerun viewer binary (rerun_cli, ~280 MB of the wheel) is removed once it has written
#   the service user's `rerun analytics disable`: the service draws with the SDK's library
#   and never starts a viewer (open recordings with your own `rerun`).
# - Stop: SIGTERM to PID 1 or to the whole group; the requests in flight get
#   ASRS_SHUTDOWN_TIMEOUT_SECONDS (3), the render workers at most 5 s for their batch, within
#   `docker stop`'s default 10 s grace. Rows not drawn yet stay in the store for the next start.
# tests/test_dockerfile.py runs these steps in a clean venv from a source copy.
FROM python:3.11.11-slim-bookworm

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    ASRS_RECORDINGS_DIR=/data/recordings \
    NUMBA_CACHE_DIR=/app/.numba-cache \
    HOST=0.0.0.0 \
    PORT=8000

WORKDIR /app
COPY pyproject.toml README.md ./
COPY core ./core
COPY schemas ./schemas
COPY service ./service
COPY client ./client
RUN useradd --create-home --uid 10001 asrs \
    && python -m pip install '.[server]' \
    && HOME=/home/asrs rerun analytics disable \
    && rm "$(python -c 'import pathlib, rerun_cli; print(pathlib.Path(rerun_cli.__file__).parent / "rerun")')" \
    && python -m service.precompile \
    && mkdir -p /data/recordings \
    && chown -R asrs:asrs /data /app/.numba-cache /home/asrs

USER asrs
VOLUME ["/data/recordings"]
EXPOSE 8000
HEALTHCHECK --interval=15s --timeout=3s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import os, sys, urllib.request as u; sys.exit(0 if u.urlopen(f\"http://127.0.0.1:{os.environ.get('PORT', '8000')}/ready\", timeout=2).status == 200 else 1)"]
CMD ["python", "-m", "service.serve"]
