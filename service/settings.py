"""Deployment settings, from ``ASRS_*`` environment variables (pydantic-settings).

Only deployment knobs live here; algorithm defaults stay in ``core``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    """Service settings; each field is read from ``ASRS_<FIELD>`` (e.g. ``ASRS_API_KEY``)."""

    model_config = SettingsConfigDict(env_prefix="ASRS_", extra="ignore")

    recordings_dir: Path = Field(Path("./recordings"), description="Where .rrd files are kept.")
    recording_enabled: bool = Field(True, description="Write a Rerun recording per request.")
    api_key: str | None = Field(
        None, description="When set, every endpoint but /health needs this key."
    )
    max_body_bytes: int = Field(8 * 1024 * 1024, gt=0, description="Larger bodies get 413.")
    warehouse_file: Path | None = Field(
        None, description="JSON warehouse model replacing the built-in demo warehouse."
    )
    spool_max_bytes: int = Field(
        512 * 1024 * 1024, gt=0, description="Cap of the recording spool; past it: 'dropped'."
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
    warmup: bool = Field(True, description="Compile the GJK kernels at start (/ready waits).")
    log_level: str = Field("info")
    recording_drain_seconds: float = Field(
        30.0,
        gt=0,
        description="[s] at shutdown, how long the recording writer may drain its backlog; "
        "what is left stays in the spool and is rendered at the next start.",
    )
    recording_writer: Literal["process", "thread"] = Field(
        "process",
        description="Where recordings are rendered: a child process (its own core and GIL) or a "
        "thread of the server (used by tests that inject faults).",
    )
    recording_writers: int = Field(
        2,
        ge=1,
        le=16,
        description="Writer processes rendering recordings side by side (rendering is CPU-bound; "
        "one per core keeps up with the most). The thread writer is always one.",
    )
