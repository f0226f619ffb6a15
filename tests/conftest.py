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
    """Settings for an isolated app: recordings in a temporary dir, no warm-up thread, and no
    render worker processes (a test draws pending rows with :func:`drain`, in-process)."""
    return Settings(recordings_dir=recordings_dir, warmup=False, api_key=None, render_workers=0)


@pytest.fixture
def app(settings: Settings):
    return create_app(settings)


@pytest.fixture
def client(app) -> Iterator[TestClient]:
    """A client with the lifespan running (recorder started, drained on exit)."""
    with TestClient(app, raise_server_exceptions=False) as c:
        yield c


def drain(client: TestClient) -> int:
    """Draw every pending row of the client's app now, in this process; rows drawn."""
    from service.recording.worker import Worker

    recorder = client.app.state.recorder
    worker = Worker(recorder.settings, store=recorder.store)
    try:
        return worker.drain()
    finally:
        worker.close()


@pytest.fixture
def make_client():
    """Build a client for custom settings: ``with make_client(settings) as c: ...``."""

    def make(settings: Settings) -> TestClient:
        return TestClient(create_app(settings), raise_server_exceptions=False)

    return make


@pytest.fixture(scope="session")
def postgres_cluster():
    """One PostgreSQL server for the session (started from the machine's binaries)."""
    from tests.pg import PostgresCluster

    cluster = PostgresCluster()
    cluster.start()
    try:
        yield cluster
    finally:
        cluster.remove()


@pytest.fixture
def postgres(postgres_cluster):
    """The session's server, running, with the service's tables dropped."""
    if not postgres_cluster.running():
        postgres_cluster.start()
    postgres_cluster.reset()
    return postgres_cluster
