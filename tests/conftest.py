"""Shared fixtures: hypothesis profiles, isolated apps and clients, a temporary recordings dir.

The client import lives here only (Starlette's TestClient prefers the ``httpx2`` package).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck
from hypothesis import settings as hsettings

from service.app import create_app
from service.settings import Settings

hsettings.register_profile(
    "ci",
    derandomize=True,
    deadline=None,
    max_examples=60,
    suppress_health_check=[HealthCheck.too_slow],
)
hsettings.register_profile("dev", deadline=None, max_examples=60)
# ``make test`` is the same suite for everyone, CI or not: derandomized. ``HYPOTHESIS_PROFILE=dev``
# explores new random examples (and replays failures kept in .hypothesis/).
hsettings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture
def recordings_dir(tmp_path: Path) -> Path:
    return tmp_path / "recordings"


@pytest.fixture
def settings(recordings_dir: Path) -> Settings:
    """Settings for an isolated app: recordings in a temporary dir, no warm-up thread."""
    return Settings(recordings_dir=recordings_dir, warmup=False, api_key=None)


@pytest.fixture
def app(settings: Settings):
    return create_app(settings)


@pytest.fixture
def client(app) -> Iterator[TestClient]:
    """A client with the lifespan running (recorder started, drained on exit)."""
    with TestClient(app, raise_server_exceptions=False) as c:
        yield c


@pytest.fixture
def make_client():
    """Build a client for custom settings: ``with make_client(settings) as c: ...``."""

    def make(settings: Settings) -> TestClient:
        return TestClient(create_app(settings), raise_server_exceptions=False)

    return make
