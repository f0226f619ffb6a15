"""Deployment settings, from ``ASRS_*`` environment variables (pydantic-settings).

Only deployment knobs live here; algorithm defaults stay in ``core``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    """Service settings; each field is read from ``ASRS_<FIELD>`` (e.g. ``ASRS_API_KEY``)."""

    model_config = SettingsConfigDict(env_prefix="ASRS_", extra="ignore")

    recordings_dir: Path = Field(Path("./recordings"), description="Where .rrd files are kept.")
    recording_enabled: bool = Field(True, description="Write a Rerun recording per request.")
    api_key: SecretStr | None = Field(
        None,
        description="When set, every endpoint needs this key but the probes (/health, /ready) "
        "and the documentation (/docs, /openapi.json); never logged, never passed to the "
        "render workers.",
    )
    metrics_open: bool = Field(
        False, description="Serve /metrics without a key even when api_key is set."
    )
    metrics_key: SecretStr | None = Field(
        None, description="The key of /metrics (a scraper's own), instead of api_key."
    )
    max_body_bytes: int = Field(8 * 1024 * 1024, gt=0, description="Larger bodies get 413.")
    max_header_bytes: int = Field(
        16 * 1024,
        ge=1024,
        le=1024 * 1024,
        description="[bytes] request line and headers of one request; larger gets 431.",
    )
    header_timeout_seconds: float = Field(
        10.0,
        gt=0,
        le=600,
        description="[s] from a connection's first byte (or a request's) to its complete "
        "headers; later: 408 and the connection closed. Also closes a connection that sends "
        "nothing.",
    )
    body_timeout_seconds: float = Field(
        30.0, gt=0, le=3600, description="[s] to receive a whole request body; later: 408."
    )
    keep_alive_seconds: float = Field(
        5.0, gt=0, le=600, description="[s] an idle keep-alive connection is closed after it."
    )
    limit_concurrency: int = Field(
        1000,
        ge=1,
        description="Connections and requests in flight per uvicorn worker; past it: 503.",
    )
    shutdown_timeout_seconds: float = Field(
        3.0,
        gt=0,
        le=600,
        description="[s] a stop waits this long for the requests in flight, then closes them "
        "(with the render workers' 5 s at most, within docker stop's 10 s grace).",
    )
    warehouse_file: Path | None = Field(
        None, description="JSON warehouse model replacing the built-in demo warehouse."
    )
    database_url: str | None = Field(
        None,
        description="postgresql://... puts the record of every request, and the rendered files, "
        "on PostgreSQL (any number of replicas share it); unset: SQLite in recordings_dir.",
    )
    sqlite_synchronous: Literal["NORMAL", "FULL"] = Field(
        "NORMAL",
        description="SQLite's synchronous level: NORMAL (a committed row survives a SIGKILL of "
        "the service; a power loss may take the last ones) or FULL (it also survives a power "
        "loss; each request then waits for a flush of the write-ahead log).",
    )
    pending_max_bytes: int = Field(
        512 * 1024 * 1024,
        gt=0,
        description="[bytes] request and response bodies of rows waiting to be rendered; past "
        "it new recordings are 'dropped' (the only reason for 'dropped').",
    )
    render_workers: int = Field(
        2,
        ge=0,
        le=64,
        description="Render worker processes this service starts (low priority); 0: none "
        "(standalone workers, or rendering on demand when a recording is fetched).",
    )
    render_lease_seconds: float = Field(
        60.0,
        gt=0,
        le=3600,
        description="[s] how long a render job stays claimed by a worker; a dead worker's job "
        "goes to another after it.",
    )
    workers: int = Field(
        1, ge=1, le=64, description="uvicorn worker processes of `make serve` (one store)."
    )
    retention_max_bytes: int = Field(
        10 * 1024**3, gt=0, description="Total size of kept recordings; oldest removed first."
    )
    retention_max_age_days: float = Field(
        30.0, gt=0, description="Recordings older than this are removed."
    )
    rerun_url: str | None = Field(
        None, description="Also stream recordings to this running Rerun viewer (gRPC URL)."
    )
    warmup: bool = Field(
        True,
        description="Compile or load every kernel at start (/ready waits for the GJK ones).",
    )
    log_level: str = Field("info")
    access_log: bool = Field(
        True, description="One log line per request, with its request and correlation ids."
    )
