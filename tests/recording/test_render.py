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
    F32,
    close32,
    document_json,
    job_for,
    read,
    record,
    renderer,
    service,
)

# ---------------------------------------------------------------------------- /cycle-time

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


@pytest.mark.parametrize("accelerations", [True, False], ids=["acceleration", "constant-v"])
def test_cycle_time_recording(service, renderer, tmp_path, accelerations):
    body = dict(CYCLE)
    if not accelerations:
        body.pop("max_acceleration")
    out, rec = record(service, renderer, tmp_path, "cycle-time", body)

    for entity in ("/request", "/response", "/summary", "/rack/face", "/rack/io",
                   "/rack/fem", "/rack/jobs", "/rack/crane", "/rack/mast", "/crane/position",
                   "/crane/events", "/jobs/cycle_time"):  # fmt: skip
        assert entity in rec.entities, entity
    requested = document_json(rec, "/request")
    assert {k: requested[k] for k in body} == body
    response = document_json(rec, "/response")
    assert response["jobs_total_time"] == out["jobs_total_time"]
    assert "recording" not in response and "recording_id" not in response
    assert out["model"] in rec.text("/summary")

    L, H = out["rack"]["length"], out["rack"]["height"]
    face = rec.value("/rack/face", "Mesh3D:vertex_positions")
    assert close32(face, [[0, 0, 0], [L, 0, 0], [L, 0, H], [0, 0, H]])
    p1, p2 = out["fem_9851"]["p1"], out["fem_9851"]["p2"]
    assert close32(
        rec.value("/rack/fem", "Points3D:positions"), [[p1[0], 0, p1[1]], [p2[0], 0, p2[1]]]
    )
    strips = rec.value("/rack/jobs", "LineStrips3D:strips")
    assert len(strips) == len(out["jobs"])
    for strip, job in zip(strips, out["jobs"], strict=True):
        assert close32(strip, [[x, 0.0, z] for x, z in job["path"]])
    # each job's label on its first location, not on the I/O point where every path starts
    marks = rec.value("/rack/jobs", "Points3D:positions")
    assert close32(marks, [[job["path"][1][0], 0.0, job["path"][1][1]] for job in out["jobs"]])
    bars = rec.value("/jobs/cycle_time", "BarChart:values")[0]  # a tensor: shape + buffer
    assert bars["shape"] == [len(out["jobs"])]
    assert bars["buffer"] == [j["cycle_time"] for j in out["jobs"]]

    # The crane animation runs the jobs back to back: it ends when they end, it is at the I/O
    # point between jobs, and it stays on the rack face.
    t, xz = rec.scalars("/crane/position")
    x, z = xz[:, 0], xz[:, 1]
    assert np.all(np.diff(t) >= 0)
    assert t[0] == 0.0 and t[-1] == pytest.approx(out["jobs_total_time"], rel=1e-9)
    assert np.all((x >= -1e-9) & (x <= L + 1e-9) & (z >= -1e-9) & (z <= H + 1e-9))
    ends = np.cumsum([j["cycle_time"] for j in out["jobs"]])
    for end in ends:
        k = int(np.argmin(np.abs(t - end)))
        assert t[k] == pytest.approx(end, rel=1e-9)
        assert (x[k], z[k]) == (pytest.approx(0.0, abs=1e-9), pytest.approx(0.0, abs=1e-9))
    # The first job's deposit happens at its location, after pick-up and the first leg.
    t_crane, pos = rec.series("/rack/crane", "Points3D:positions")
    assert np.array_equal(t_crane, t)
    assert close32([p[0] for p in pos], np.c_[x, 0 * x, z])
    first_leg = out["jobs"][0]["travel_time"] / 2  # symmetric single cycle
    k = int(np.argmin(np.abs(t - (10.0 + first_leg))))
    assert (x[k], z[k]) == (pytest.approx(40.0, abs=1e-6), pytest.approx(12.0, abs=1e-6))


def test_cycle_time_without_jobs_animates_fem_cycles(service, renderer, tmp_path):
    body = {k: v for k, v in CYCLE.items() if k != "jobs"}
    out, rec = record(service, renderer, tmp_path, "cycle-time", body)
    assert "/rack/jobs" not in rec.entities and "/jobs/cycle_time" not in rec.entities
    t, _ = rec.scalars("/crane/position")
    # FEM single via P1, single via P2, dual: 2 + 2 + 4 handlings, and the FEM travel times.
    fem = out["fem_9851"]
    total = 2 * (fem["single"] - 2 * 10.0) + 8 * 10.0 + (fem["dual"] - 4 * 10.0)
    assert t[-1] == pytest.approx(total, rel=1e-9)


def test_cycle_time_of_the_configured_warehouse_uses_its_crane(service, renderer, tmp_path):
    body = {"warehouse": True, "jobs": [{"kind": "single", "location": {"bay": 5, "level": 3}}]}
    out, rec = record(service, renderer, tmp_path, "cycle-time", body)
    t, _ = rec.scalars("/crane/position")
    assert out["model"] == "acceleration-aware"
    assert t[-1] == pytest.approx(out["jobs_total_time"], rel=1e-9)


# ---------------------------------------------------------------------------- /plan (crane)

CRANE_MOVE = {"from_location": {"bay": 2, "level": 1}, "to_location": {"bay": 15, "level": 6},
              "synchronization": "time", "samples": 41}  # fmt: skip


def test_the_crane_is_drawn_in_the_warehouse_of_the_context(service, tmp_path):
    """The rack comes from ``RenderContext.warehouse``, not from the environment."""
    _, job = job_for(service, "plan", CRANE_MOVE)
    small = Warehouse(bays=16, levels=7)
    assert describe(small).structure != describe(load_warehouse(None)).structure
    own = Renderer(RenderContext(warehouse=small))
    try:
        rec = read(own.render(job).rrd, tmp_path)
    finally:
        own.close()
    centers = rec.value("/warehouse/rack", "Boxes3D:centers")
    assert close32(centers, [p.center for p in small.structure()])


# ---------------------------------------------------------------------------- /distance


def test_distance_pair_recording(service, renderer, tmp_path):
    body = {
        "a": {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0.0, 0.0, 0.0]},
        "b": {
            "shape": {"kind": "box", "half_extents": [0.5, 0.25, 0.75]},
            "position": [2.0, 0.3, 0.4],
            "quat_xyzw": [0.0, 0.0, 0.3826834, 0.9238795],
        },
    }
    out, rec = record(service, renderer, tmp_path, "distance", body)
    assert close32(rec.value("/distance/a/spheres", "Ellipsoids3D:half_sizes"), [[0.5] * 3])
    assert close32(rec.value("/distance/a/spheres", "Ellipsoids3D:centers"), [[0, 0, 0]])
    assert close32(rec.value("/distance/b/boxes", "Boxes3D:half_sizes"), [[0.5, 0.25, 0.75]])
    assert close32(rec.value("/distance/b/boxes", "Boxes3D:centers"), [[2.0, 0.3, 0.4]])
    q = np.array([0.0, 0.0, 0.3826834, 0.9238795])
    assert close32(rec.value("/distance/b/boxes", "Boxes3D:quaternions"), [q / np.linalg.norm(q)])
    witnesses = rec.value("/distance/witnesses", "Points3D:positions")
    assert close32(witnesses, [out["witness_a"], out["witness_b"]])
    segment = rec.value("/distance/segment", "LineStrips3D:strips")
    assert close32(segment, [[out["witness_a"], out["witness_b"]]])
    label = rec.value("/distance/segment", "LineStrips3D:labels")[0]
    assert f"{out['distance']:.6g}" in label
    assert f"{out['distance']:.9g}" in rec.text("/summary")


def test_distance_capsule_is_shifted_to_rerun_end_anchor(service, renderer, tmp_path):
    """Our capsule is centred; Rerun's starts at its translation and extends along local +z."""
    quat = [0.0, np.sin(np.pi / 8), 0.0, np.cos(np.pi / 8)]  # 45° about y
    body = {
        "a": {
            "shape": {"kind": "capsule", "radius": 0.2, "half_length": 0.5},
            "position": [1.0, 2.0, 3.0],
            "quat_xyzw": quat,
        },
        "b": {"shape": {"kind": "sphere", "radius": 0.1}, "position": [4.0, 2.0, 3.0]},
    }
    out, rec = record(service, renderer, tmp_path, "distance", body)
    assert None not in out["witness_a"], out
    axis = np.array([np.sin(np.pi / 4), 0.0, np.cos(np.pi / 4)])  # local +z after the rotation
    start = np.array([1.0, 2.0, 3.0]) - 0.5 * axis
    assert close32(rec.value("/distance/a/capsules", "Capsules3D:translations"), [start])
    assert close32(rec.value("/distance/a/capsules", "Capsules3D:lengths"), [1.0])
    assert close32(rec.value("/distance/a/capsules", "Capsules3D:radii"), [0.2])
    # the witness on a lies on the capsule surface: 0.2 from its segment
    w = np.asarray(out["witness_a"])
    s = np.clip(np.dot(w - start, axis), 0.0, 1.0)
    assert np.linalg.norm(w - (start + s * axis)) == pytest.approx(0.2, abs=1e-5)


def test_distance_hull_is_a_mesh_of_the_hull(service, renderer, tmp_path):
    vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0.2, 0.2, 0.2], [0, 0, 0]]
    body = {
        "a": {"shape": {"kind": "convex", "vertices": vertices}, "position": [0.0, 0.0, 0.0]},
        "b": {"shape": {"kind": "cone", "radius": 0.5, "half_length": 0.5}, "position": [3, 0, 0]},
    }
    _, rec = record(service, renderer, tmp_path, "distance", body)
    mesh = np.asarray(rec.value("/distance/a/meshes", "Mesh3D:vertex_positions"))
    triangles = rec.value("/distance/a/meshes", "Mesh3D:triangle_indices")
    assert len(triangles) == 4  # a tetrahedron: the interior and duplicate points are dropped
    corners = {tuple(np.round(p, 6)) for p in mesh}
    assert corners == {(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)}
    cone = np.asarray(rec.value("/distance/b/meshes", "Mesh3D:vertex_positions"))
    assert cone[:, 2].max() == pytest.approx(0.5, abs=F32) and cone[:, 2].min() == pytest.approx(
        -0.5, abs=F32
    )
    radial = np.hypot(cone[:, 0] - 3.0, cone[:, 1])
    assert radial.max() == pytest.approx(0.5, abs=1e-5)


def test_distance_rounded_and_mapped_bodies_are_meshes_of_core_support_points(
    service, renderer, tmp_path
):
    """A margin and a ``linear`` map reach the mesh through core's body (its support points)."""
    body = {
        "a": {
            "shape": {"kind": "box", "half_extents": [1.0, 1.0, 1.0], "margin": 0.25},
            "position": [0.0, 0.0, 0.0],
        },
        "b": {
            "shape": {"kind": "sphere", "radius": 1.0},
            "position": [5.0, 0.0, 0.0],
            "linear": [[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.5]],
        },
    }
    _, rec = record(service, renderer, tmp_path, "distance", body)
    rounded = np.asarray(rec.value("/distance/a/meshes", "Mesh3D:vertex_positions"))
    assert np.abs(rounded).max() == pytest.approx(1.25, abs=1e-5)  # face + margin
    assert np.linalg.norm(rounded, axis=1).max() <= np.sqrt(3) + 0.25 + 1e-5
    ellipsoid = np.asarray(rec.value("/distance/b/meshes", "Mesh3D:vertex_positions"))
    q = (ellipsoid - [5.0, 0.0, 0.0]) / [2.0, 1.0, 0.5]  # back to the unit sphere
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-5)
    assert np.ptp(ellipsoid[:, 0]) == pytest.approx(4.0, rel=1e-2)


def test_distance_scene_recording(service, renderer, tmp_path):
    obstacles = [
        {"shape": {"kind": "box", "half_extents": [1, 1, 1]}, "position": [3, 0, 1]},
        {"shape": {"kind": "cylinder", "radius": 0.3, "half_length": 1}, "position": [0, 2, 1]},
        {"shape": {"kind": "polygon", "vertices": [[0, 0], [4, 0], [0, 4]]}, "position": [-2, -2]},
        {"shape": {"kind": "sphere", "radius": 0.4, "margin": 0.1}, "position": [-3, 0, 1]},
    ]
    body = {
        "a": {
            "shape": {"kind": "capsule", "radius": 0.2, "half_length": 0.5},
            "position": [0, 0, 1],
        },
        "obstacles": obstacles,
    }
    out, rec = record(service, renderer, tmp_path, "distance", body)
    nearest = out["nearest"]
    result = next(r for r in out["results"] if r["index"] == nearest)
    assert close32(
        rec.value("/distance/witnesses", "Points3D:positions"),
        [result["witness_a"], result["witness_b"]],
    )
    assert close32(rec.value("/distance/obstacles/boxes", "Boxes3D:half_sizes"), [[1, 1, 1]])
    assert close32(rec.value("/distance/obstacles/spheres", "Ellipsoids3D:half_sizes"), [[0.5] * 3])
    assert "/distance/obstacles/cylinders" in rec.entities
    polygon = np.asarray(rec.value("/distance/obstacles/meshes", "Mesh3D:vertex_positions"))
    corners = {(-2.0, -2.0, 0.0), (2.0, -2.0, 0.0), (-2.0, 2.0, 0.0)}  # a fan around its centre
    assert {tuple(np.round(p, 6)) for p in polygon} == corners | {(-0.666667, -0.666667, 0.0)}
    assert any(e.startswith("/distance/nearest/") for e in rec.entities)
    segments = rec.value("/distance/all_segments", "LineStrips3D:strips")
    assert len(segments) == len(out["results"]) - 1
    assert f"| {nearest} |" in rec.text("/summary")


# ---------------------------------------------------------------------------- /simulate


def test_simulate_recording_animates_the_path(service, renderer, tmp_path):
    wall = {"shape": {"kind": "box", "half_extents": [0.1, 5.0, 1.0]}, "position": [3, 0, 0]}
    cube = {
        "shape": {"kind": "box", "half_extents": [0.25, 0.25, 0.25]},
        "position": [1.5, -3],
        "pushable": True,
    }
    body = {
        "body": {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0, 0]},
        "goal": [6, 3],
        "speed": 1.0,
        "time_step": 0.05,
        "obstacles": [wall, cube],
        "plane": "xy",
    }
    out, rec = record(service, renderer, tmp_path, "simulate", body)
    # the body's shape sits at its own origin; a translation per sample moves it along the path
    assert close32(rec.value("/sim/body/spheres", "Ellipsoids3D:centers"), [[0, 0, 0]])
    t, translations = rec.series("/sim/body", "Transform3D:translation")
    assert np.allclose(t, out["path"]["time"], rtol=0, atol=1e-9)
    assert close32([v[0] for v in translations], out["path"]["position"])
    strip = rec.value("/sim/path", "LineStrips3D:strips")[0]
    assert close32(strip, out["path"]["position"])
    assert close32(rec.value("/sim/fixed/boxes", "Boxes3D:centers"), [[3, 0, 0]])
    ends = rec.value("/sim/pushable_end/boxes", "Boxes3D:centers")
    assert close32(ends, [out["obstacle_positions"][1]])
    contacts = rec.value("/sim/contacts", "Points3D:positions")
    assert close32(contacts, [c["point"] for c in out["contacts"]])
    assert out["reason"] in rec.text("/summary")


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
