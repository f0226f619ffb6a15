# Production image of asrs-motion. Install steps mirror the Makefile's (pip install of the
# package from pyproject.toml, non-editable here); the service runs as a non-root user on
# 0.0.0.0:8000, as `make serve` does: python -m service.serve, ASRS_WORKERS uvicorn workers and
# ASRS_RENDER_WORKERS render workers on one store (SQLite in the recordings volume by default;
# ASRS_DATABASE_URL=postgresql://... for several replicas). The GJK kernels are compiled once at
# build time into NUMBA_CACHE_DIR (in the image, not in /tmp, which a read-only or tmpfs /tmp
# would hide), so a container is ready in seconds instead of compiling at its first start.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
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
RUN python -m pip install --upgrade pip && python -m pip install '.[server]' \
    && rerun analytics disable \
    && python -c "from core.geometry import warmup; warmup()" \
    && useradd --create-home --uid 10001 asrs \
    && mkdir -p /data/recordings \
    && chown -R asrs:asrs /data /app/.numba-cache

USER asrs
RUN rerun analytics disable
VOLUME ["/data/recordings"]
EXPOSE 8000
HEALTHCHECK --interval=15s --timeout=3s --start-period=30s --retries=3 \
    CMD python -c "import urllib.request,sys; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/health', timeout=2).status == 200 else 1)"
CMD ["python", "-m", "service.serve"]
