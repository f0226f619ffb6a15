"""Each endpoint's recording, read back with the pinned rerun-sdk, shows what the response says."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from service.recording.store import day_of
from tests.conftest import drain
from tests.recording import rrd

F32 = 1e-6  # Rerun stores positions and sizes as float32


def record(client, endpoint: str, body: dict) -> tuple[dict, rrd.Recording]:
    r = client.post(f"/{endpoint}", json=body)
    assert r.status_code == 200, r.text
    out = r.json()
    assert out["recording"] == "kept"
    assert re.fullmatch(r"[0-9a-f]{32}", out["recording_id"])
    assert r.headers["x-recording-id"] == out["recording_id"] == r.headers["x-request-id"]
    recorder = client.app.state.recorder
    assert drain(client) == 1
    row = recorder.get(out["recording_id"])
    assert row.state == "kept" and row.endpoint == endpoint
    path = recorder.store.rrd(row)
    assert path.parent.name == day_of(row.created_ns) and path.name == f"{out['recording_id']}.rrd"
    assert path.stat().st_size == row.size
    rec = rrd.read(path)
    assert rec.complete, "footer missing"
    assert rec.application_id == "asrs-motion"
    assert rec.recording_id == out["recording_id"]
    assert rec.blueprints == 1
    return out, rec


def document_json(rec: rrd.Recording, entity: str) -> dict:
    text = rec.text(entity)
    return json.loads(text.split("```json\n", 1)[1].rsplit("\n```", 1)[0])


def close32(a, b) -> bool:
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and np.allclose(a, b, rtol=F32, atol=F32 * max(1.0, np.abs(b).max()))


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
def test_cycle_time_recording(client, accelerations):
    body = dict(CYCLE)
    if not accelerations:
        body.pop("max_acceleration")
    out, rec = record(client, "cycle-time", body)

    for entity in ("/request", "/response", "/summary", "/rack/face", "/rack/io",
                   "/rack/fem", "/rack/jobs", "/rack/crane", "/rack/mast", "/crane/position",
                   "/crane/events", "/jobs/cycle_time"):  # fmt: skip
        assert entity in rec.entities, entity
    requested = document_json(rec, "/request")
    assert {k: requested[k] for k in body} == body
    assert document_json(rec, "/response")["jobs_total_time"] == out["jobs_total_time"]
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


def test_cycle_time_without_jobs_animates_fem_cycles(client):
    body = {k: v for k, v in CYCLE.items() if k != "jobs"}
    out, rec = record(client, "cycle-time", body)
    assert "/rack/jobs" not in rec.entities and "/jobs/cycle_time" not in rec.entities
    t, _ = rec.scalars("/crane/position")
    # FEM single via P1, single via P2, dual: 2 + 2 + 4 handlings, and the FEM travel times.
    fem = out["fem_9851"]
    total = 2 * (fem["single"] - 2 * 10.0) + 8 * 10.0 + (fem["dual"] - 4 * 10.0)
    assert t[-1] == pytest.approx(total, rel=1e-9)


# ---------------------------------------------------------------------------- /plan

PLAN = {
    "current_position": [0.0, 5.0, -1.0],
    "target_position": [10.0, 1.0, 2.0],
    "max_velocity": [3.0, 1.0, 0.5],
    "max_acceleration": [0.5, 0.5, 0.5],
    "synchronization": "time",
    "sample_period": 0.25,
}


UNITS = {"position": "m", "velocity": "m/s", "acceleration": "m/s²"}


def test_plan_recording_series_equal_the_samples(client):
    out, rec = record(client, "plan", PLAN)
    samples = out["samples"]
    for quantity in ("position", "velocity", "acceleration"):
        t, v = rec.scalars(f"/plan/{quantity}")
        assert np.allclose(t, samples["time"], rtol=0, atol=1e-9)
        assert np.array_equal(v.T, samples[quantity]), quantity  # float64, exact
        names = rec.value(f"/plan/{quantity}", "SeriesLines:names")
        assert names == [f"axis {i} [{u}]" for i, u in enumerate([UNITS[quantity]] * 3)]
    assert "/space/path" in rec.entities  # 3 axes: the path in axis space
    assert not any(e.startswith("/family") for e in rec.entities)
    assert document_json(rec, "/request") == {**document_json(rec, "/request"), **PLAN}


def test_plan_between_locations_shows_the_crane_moving_in_the_rack(client):
    body = {"from_location": {"bay": 2, "level": 1}, "to_location": {"bay": 15, "level": 6},
            "synchronization": "time", "samples": 41}  # fmt: skip
    out, rec = record(client, "plan", body)
    structure = client.get("/warehouse").json()["structure"]
    centers = rec.value("/warehouse/rack", "Boxes3D:centers")
    assert close32(centers, [b["position"] for b in structure])
    t, translations = rec.series("/warehouse/crane/mast", "Transform3D:translation")
    assert close32(t, out["samples"]["time"])
    x = np.array([v[0][0] for v in translations])
    assert close32(x, out["samples"]["position"][0])  # the mast follows the travel axis
    t, carriage = rec.series("/warehouse/crane/carriage", "Transform3D:translation")
    z = np.array([v[0][2] for v in carriage])
    lift = np.array(out["samples"]["position"][1])
    assert np.allclose(z - lift, z[0] - lift[0], atol=1e-5)  # and the carriage the lift axis
    names = rec.value("/plan/position", "SeriesLines:names")
    assert names == ["travel [m]", "lift [m]", "fork [m]"]


def test_plan_recording_compare_n_family(client):
    body = {
        "current_position": [0.0],
        "target_position": [1.0],
        "duration": 1.0,
        "n": 2.0,
        "compare_n": [2, 3, 4, 5, 6, 7, 8, 9, 10],
    }
    out, rec = record(client, "plan", body)
    alternatives = out["alternatives"]
    assert len(alternatives) == 9
    _, positions = rec.scalars("/family/position")
    _, velocities = rec.scalars("/family/velocity")
    _, accelerations = rec.scalars("/family/acceleration")
    names = rec.value("/family/position", "SeriesLines:names")
    assert positions.shape[1] == len(names) == len(alternatives)  # one axis: one series per n
    for j, alt in enumerate(alternatives):
        pos, vel, acc = positions[:, j], velocities[:, j], accelerations[:, j]
        assert names[j] == f"axis 0, n = {alt['n']:.4g}"
        assert pos[0] == 0.0 and pos[-1] == pytest.approx(1.0, abs=1e-12)
        # eq 16 and eq 33 as reported in the response: the curve's peaks
        assert vel.max() == pytest.approx(alt["peak_velocity"][0], rel=1e-9)
        assert acc.max() == pytest.approx(alt["peak_acceleration"][0], rel=1e-9)
        n = alt["n"]
        assert alt["peak_velocity"][0] == pytest.approx(n / (n - 1), rel=1e-12)
    assert "/space/path" not in rec.entities  # one axis: no axis-space view


# ---------------------------------------------------------------------------- /distance


def test_distance_pair_recording(client):
    body = {
        "a": {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0.0, 0.0, 0.0]},
        "b": {
            "shape": {"kind": "box", "half_extents": [0.5, 0.25, 0.75]},
            "position": [2.0, 0.3, 0.4],
            "quat_xyzw": [0.0, 0.0, 0.3826834, 0.9238795],
        },
    }
    out, rec = record(client, "distance", body)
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


def test_distance_capsule_is_shifted_to_rerun_end_anchor(client):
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
    out, rec = record(client, "distance", body)
    assert None not in out["witness_a"], out  # (once seen flaky: NaN witnesses from core?)
    axis = np.array([np.sin(np.pi / 4), 0.0, np.cos(np.pi / 4)])  # local +z after the rotation
    start = np.array([1.0, 2.0, 3.0]) - 0.5 * axis
    assert close32(rec.value("/distance/a/capsules", "Capsules3D:translations"), [start])
    assert close32(rec.value("/distance/a/capsules", "Capsules3D:lengths"), [1.0])
    assert close32(rec.value("/distance/a/capsules", "Capsules3D:radii"), [0.2])
    # the witness on a lies on the capsule surface: 0.2 from its segment
    w = np.asarray(out["witness_a"])
    s = np.clip(np.dot(w - start, axis), 0.0, 1.0)
    assert np.linalg.norm(w - (start + s * axis)) == pytest.approx(0.2, abs=1e-5)


def test_distance_hull_is_a_mesh_of_the_hull(client):
    vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0.2, 0.2, 0.2], [0, 0, 0]]
    body = {
        "a": {"shape": {"kind": "convex", "vertices": vertices}, "position": [0.0, 0.0, 0.0]},
        "b": {"shape": {"kind": "cone", "radius": 0.5, "half_length": 0.5}, "position": [3, 0, 0]},
    }
    _, rec = record(client, "distance", body)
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


def test_distance_scene_recording(client):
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
    out, rec = record(client, "distance", body)
    nearest = out["nearest"]
    result = next(r for r in out["results"] if r["index"] == nearest)
    assert close32(
        rec.value("/distance/witnesses", "Points3D:positions"),
        [result["witness_a"], result["witness_b"]],
    )
    assert close32(rec.value("/distance/obstacles/boxes", "Boxes3D:half_sizes"), [[1, 1, 1]])
    assert close32(rec.value("/distance/obstacles/spheres", "Ellipsoids3D:half_sizes"), [[0.5] * 3])
    assert "/distance/obstacles/cylinders" in rec.entities
    assert "/distance/obstacles/meshes" in rec.entities  # the polygon
    assert any(e.startswith("/distance/nearest/") for e in rec.entities)
    segments = rec.value("/distance/all_segments", "LineStrips3D:strips")
    assert len(segments) == len(out["results"]) - 1
    assert f"| {nearest} |" in rec.text("/summary")


# ---------------------------------------------------------------------------- /simulate


def test_simulate_recording_animates_the_path(client):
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
    out, rec = record(client, "simulate", body)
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
