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


# ---------------------------------------------------------------------------- request bodies

CYCLE = {
    "rack": {"length": 100.0, "height": 30.0},
    "max_velocity": {"horizontal": 3.0, "vertical": 1.0},
    "max_acceleration": {"horizontal": 0.5, "vertical": 0.5},
    "load_unload_time": 10.0,
    "jobs": [
        {"kind": "single", "location": [40.0, 12.0]},
        {"kind": "dual", "store": [20.0, 20.0], "retrieve": [66.0, 6.0]},
        {"kind": "single", "location": [100.0, 0.0]},
    ],
}
#: The README's warehouse example (two jobs between locations of the configured warehouse).
CYCLE_WAREHOUSE = {
    "warehouse": True,
    "jobs": [
        {"kind": "single", "location": {"bay": 12, "level": 5, "side": "left"}},
        {"kind": "dual", "store": {"bay": 3, "level": 1, "side": "right"},
         "retrieve": {"bay": 17, "level": 6, "side": "left"}},
    ],
}  # fmt: skip
#: The README's scene: a capsule among a box, a cylinder, a floor triangle and a ball it overlaps.
SCENE = {
    "a": {"shape": {"kind": "capsule", "radius": 0.2, "half_length": 0.5}, "position": [0, 0, 1]},
    "obstacles": [
        {"shape": {"kind": "box", "half_extents": [1, 1, 1]}, "position": [3, 0, 1]},
        {"shape": {"kind": "cylinder", "radius": 0.3, "half_length": 1}, "position": [0, 2, 1]},
        {"shape": {"kind": "polygon", "vertices": [[0, 0], [4, 0], [0, 4]]}, "position": [-2, -2]},
        {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0.5, 0, 1]},
    ],
    "max_distance": 1.6,
}
#: The README's /simulate: the ball slides up the wall (the paper's Fig 7), in the xy plane.
FIG_7 = {
    "body": {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0, 0]},
    "goal": [6, 3], "speed": 1.0, "time_step": 0.05, "plane": "xy", "on_contact": "slide",
    "obstacles": [{"shape": {"kind": "box", "half_extents": [0.1, 5, 1]}, "position": [3, 0]}],
}  # fmt: skip
