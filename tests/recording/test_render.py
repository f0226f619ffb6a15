# ruff: noqa: F401, F811 (the fixtures are imported from test_render_support)
"""Each endpoint's recording, rendered from a real response and read back with the pinned
rerun-sdk, shows what the response says; the renderer's own behaviour (failures, ids, threads,
layouts). /plan has its own module (``test_render_plan.py``).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np
import pytest
from pydantic import BaseModel

from core.asrs.warehouse import Warehouse
from service.recording.render import (
    RenderContext,
    Renderer,
    RenderJob,
    cleanup,
    components,
    layouts,
)
from service.recording.render import plan as plan_drawing
from service.recording.render import rrd as frames
from service.recording.render.writer import PLACEHOLDER_ID, Writer
from service.warehouse import describe, load_warehouse
from tests.recording import rrd
from tests.recording.test_render_support import (
    CREATED_NS,
    CYCLE,
    F32,
    close32,
    document_json,
    job_for,
    read,
    record,
    renderer,
    service,
)

# ---------------------------------------------------------------------------- the renderer

PLAN_101 = {"current_position": [0, 0], "target_position": [10, 4], "max_velocity": [2, 1],
            "max_acceleration": [1, 1]}  # fmt: skip


def content(rec: rrd.Recording) -> tuple:
    """What a recording holds, without its chunk and row ids: static values, temporal series."""
    temporal = {}
    for entity, batches in rec.temporal.items():
        rows = []
        for b in batches:
            b = b.drop_columns(["rerun.controls.RowId"])
            rows.append(b.set_column(b.schema.get_field_index("t"), "t", b["t"].cast("int64")))
        temporal[entity] = _nan_free([r.to_pylist() for r in rows])
    return rec.application_id, rec.recording_id, rec.blueprints, rec.static, temporal


def _nan_free(value):
    """``value`` with every NaN as the string "NaN" (NaN != NaN; the limit lines hold NaNs)."""
    if isinstance(value, float) and value != value:
        return "NaN"
    if isinstance(value, list):
        return [_nan_free(v) for v in value]
    if isinstance(value, dict):
        return {k: _nan_free(v) for k, v in value.items()}
    return value


def test_a_failing_drawing_keeps_the_documents_and_says_why(
    service, renderer, tmp_path, monkeypatch
):
    _, job = job_for(service, "plan", PLAN_101)

    def broken(rec, job, ctx):
        rec.static("plan/partial", components.text_document("drawn before the failure"))
        raise RuntimeError("no visuals today")

    monkeypatch.setattr(plan_drawing, "draw", broken)
    rendered = renderer.render(job)
    assert rendered.visuals_error == "RuntimeError: no visuals today"
    rec = read(rendered.rrd, tmp_path)
    assert rec.complete and rec.blueprints == 1 and rec.recording_id == job.id
    assert {"/request", "/response", "/error", "/plan/partial"} <= rec.entities
    assert "no visuals today" in rec.text("/error")
    assert document_json(rec, "/response")["duration"] == job.response.duration
    monkeypatch.undo()
    # the renderer goes on as before
    again = read(renderer.render(job).rrd, tmp_path, "again.rrd")
    assert "/error" not in again.entities and "/plan/position/curve" in again.entities


def test_an_endpoint_without_a_drawing_gets_the_documents(renderer, tmp_path):
    class Echo(BaseModel):
        text: str

    job = RenderJob("e" * 32, "echo", CREATED_NS, Echo(text="hello"), Echo(text="back"))
    rendered = renderer.render(job)
    assert rendered.visuals_error is None
    rec = read(rendered.rrd, tmp_path)
    assert rec.complete and rec.blueprints == 1
    assert rec.entities == {"/request", "/response", "/__properties"}
    assert document_json(rec, "/request") == {"text": "hello"}
    assert "POST /echo" in rec.text("/response")


def test_render_many_equals_render_one_by_one(service, renderer, tmp_path):
    jobs = [job_for(service, "plan", PLAN_101, rid=f"{k:032x}")[1] for k in range(3)] + [
        job_for(service, "cycle-time", CYCLE, rid="c" * 32)[1]
    ]
    many = renderer.render_many(jobs)
    assert len(many) == len(jobs)
    for k, (job, rendered) in enumerate(zip(jobs, many, strict=True)):
        alone = renderer.render(job)
        assert rendered.visuals_error is alone.visuals_error is None
        got = content(read(rendered.rrd, tmp_path, f"many{k}.rrd"))
        want = content(read(alone.rrd, tmp_path, f"alone{k}.rrd"))
        assert got == want
        assert got[1] == job.id


def test_the_same_job_renders_the_same_recording(service, renderer, tmp_path):
    """Same content, byte for byte but for the chunk and row ids Rerun mints (time-based)."""
    _, job = job_for(service, "plan", PLAN_101)
    first, second = renderer.render(job), renderer.render(job)
    assert content(read(first.rrd, tmp_path, "1.rrd")) == content(
        read(second.rrd, tmp_path, "2.rrd")
    )
    assert abs(len(first.rrd) - len(second.rrd)) < 0.01 * len(first.rrd)


def test_ids_are_checked_and_a_closed_renderer_starts_again(service, tmp_path):
    _, job = job_for(service, "plan", PLAN_101)
    own = Renderer(RenderContext(warehouse=load_warehouse(None)))
    with pytest.raises(ValueError, match="32 lowercase hex"):
        own.render(dataclasses.replace(job, id="../../etc/passwd"))
    first = read(own.render(job).rrd, tmp_path, "1.rrd")
    own.close()
    second = read(own.render(dataclasses.replace(job, id="f" * 32)).rrd, tmp_path, "2.rrd")
    own.close()
    assert first.recording_id == job.id and second.recording_id == "f" * 32
    drawn = [e for e in first.static if e.startswith(("/plan", "/space"))]
    assert drawn and all(first.static[e] == second.static[e] for e in drawn)


def _threads() -> int:
    return len(os.listdir("/proc/self/task"))


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="counts threads in /proc")
def test_rendering_leaks_no_threads(service, tmp_path):
    """A stream per recording cost two threads each until cleaned up (NOTES.md); a renderer
    keeps one stream, and closing it frees its threads."""
    _, job = job_for(service, "plan", PLAN_101)
    before = _threads()
    own = Renderer(RenderContext(warehouse=load_warehouse(None)))
    own.render(job)
    during = _threads()
    for _ in range(50):
        own.render(job)
    assert _threads() <= during
    own.close()
    assert _threads() <= before + 1  # Rerun may keep a global worker of its own


def test_every_layout_opens_on_one_blueprint(tmp_path):
    writer = Writer()
    try:
        writer.begin("layouts").static("request", components.text_document("# a request"))
        recording = writer.finish().with_recording_id(PLACEHOLDER_ID, "a" * 32)
    finally:
        writer.close()
        cleanup()
    for name in layouts.names():
        rec = read(frames.join(layouts.encode(name), recording), tmp_path, f"{name}.rrd")
        assert rec.complete and rec.blueprints == 1 and rec.recording_id == "a" * 32, name
        assert rec.entities == {"/request", "/__properties"}
    cleanup()
