"""What the renderer's tests share (no tests here): real responses made into jobs, read back.

The responses come from the service itself (recording disabled); they are validated by the
endpoint registry as a stored row would be, rendered by a :class:`Renderer`, and the bytes are
read back with ``tests/recording/rrd.py``. The test modules import the fixtures by name.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from service.endpoints import ENDPOINTS
from service.recording.render import RenderContext, Renderer, RenderJob
from service.settings import Settings
from service.warehouse import load_warehouse
from tests.recording import rrd

F32 = 1e-6  # Rerun stores positions and sizes as float32
CREATED_NS = 1_765_000_000_123_000_000


@pytest.fixture(scope="module")
def renderer():
    r = Renderer(RenderContext(warehouse=load_warehouse(None)))
    yield r
    r.close()


@pytest.fixture
def service(make_client, tmp_path):
    settings = Settings(recordings_dir=tmp_path / "recordings", warmup=False, api_key=None,
                        recording_enabled=False)  # fmt: skip
    with make_client(settings) as client:
        yield client


def answer(service, endpoint: str, body: dict) -> dict:
    """The service's response body to ``body`` (asserting a 200)."""
    r = service.post(f"/{endpoint}", json=body)
    assert r.status_code == 200, r.text
    return r.json()


def job_for(service, endpoint: str, body: dict, rid: str = "5" * 32) -> tuple[dict, RenderJob]:
    """The service's answer to ``body`` and the job a stored row of it would be."""
    out = answer(service, endpoint, body)
    assert out["recording"] == "disabled"
    stored = {k: v for k, v in out.items() if k not in ("recording", "recording_id")}
    entry = ENDPOINTS[endpoint]
    job = RenderJob(
        id=rid,
        endpoint=endpoint,
        created_ns=CREATED_NS,
        request=entry.parse_request(json.dumps(body).encode()),
        response=entry.parse_response(json.dumps(stored).encode()),
    )
    return out, job


def read(data: bytes, tmp_path: Path, name: str = "r.rrd") -> rrd.Recording:
    path = tmp_path / name
    path.write_bytes(data)
    return rrd.read(path)


def record(service, renderer, tmp_path, endpoint: str, body: dict) -> tuple[dict, rrd.Recording]:
    """Answer, render and read back ``body``; the recording is complete and drew no error."""
    out, job = job_for(service, endpoint, body)
    rendered = renderer.render(job)
    assert rendered.visuals_error is None
    rec = read(rendered.rrd, tmp_path)
    assert rec.complete, "footer missing"
    assert rec.application_id == "asrs-motion"
    assert rec.recording_id == job.id
    assert rec.blueprints == 1
    assert "/error" not in rec.entities
    return out, rec


def document_json(rec: rrd.Recording, entity: str) -> dict:
    text = rec.text(entity)
    return json.loads(text.split("```json\n", 1)[1].rsplit("\n```", 1)[0])


def close32(a, b) -> bool:
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and np.allclose(a, b, rtol=F32, atol=F32 * max(1.0, np.abs(b).max()))
