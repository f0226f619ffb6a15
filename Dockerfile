# Production image of asrs-motion. Install steps mirror the Makefile's (pip install of the
# package from pyproject.toml, non-editable here); the service runs as a non-root user on
# 0.0.0.0:8000. The GJK kernels are compiled once at build time into NUMBA_CACHE_DIR, so a
# container is ready in about a second instead of compiling for ~30 s at its first start.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    ASRS_RECORDINGS_DIR=/data/recordings \
    NUMBA_CACHE_DIR=/tmp/numba-cache

WORKDIR /app
COPY pyproject.toml README.md ./
COPY core ./core
COPY schemas ./schemas
COPY service ./service
RUN python -m pip install --upgrade pip && python -m pip install . \
    && rerun analytics disable \
    && python -c "from core.geometry import warmup; warmup()" \
    && useradd --create-home --uid 10001 asrs \
    && mkdir -p /data/recordings /tmp/numba-cache \
    && chown -R asrs:asrs /data /tmp/numba-cache

USER asrs
RUN rerun analytics disable
VOLUME ["/data/recordings"]
EXPOSE 8000
HEALTHCHECK --interval=15s --timeout=3s --start-period=30s --retries=3 \
    CMD python -c "import urllib.request,sys; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/health', timeout=2).status == 200 else 1)"
CMD ["uvicorn", "--factory", "service.app:create_app", "--host", "0.0.0.0", "--port", "8000"]
