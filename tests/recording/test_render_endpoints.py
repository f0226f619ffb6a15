# ruff: noqa: F401, F811 (the fixtures are imported from test_render_support)
"""/cycle-time, /distance and /simulate recordings, read back: what the views draw, where.

Besides the values, the places of the labels: no two labels may sit on each other, checked as
a least distance between their anchors in the scene's units.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from core.asrs.warehouse import Warehouse
from service.recording.render import RenderContext, Renderer, components, palette
from service.recording.render.bars import WIDTH
from service.warehouse import describe, load_warehouse
from tests.recording.test_render_support import (
    CYCLE,
    CYCLE_WAREHOUSE,
    F32,
    FIG_7,
    SCENE,
    close32,
    document_json,
    job_for,
    read,
    record,
    renderer,
    service,
)


def assert_apart(points, least: float) -> None:
    """No two of ``points`` closer than ``least`` (labels anchored there would overlap)."""
    p = np.asarray(points, dtype=np.float64)
    for a, b in itertools.combinations(range(len(p)), 2):
        assert np.linalg.norm(p[a] - p[b]) >= least, (p[a], p[b])


# ---------------------------------------------------------------------------- /cycle-time


def face_labels(rec) -> tuple[np.ndarray, list[str]]:
    """Every label anchor on the rack face and its text (unlabelled points left out)."""
    points, texts = [], []
    for entity in ("labels", "fem"):
        for p, text in zip(
            rec.value(f"/rack/face/{entity}", "Points2D:positions"),
            rec.value(f"/rack/face/{entity}", "Points2D:labels"),
            strict=True,
        ):
            if text:
                points.append(p)
                texts.append(text)
    return np.asarray(points), texts  # fmt: skip


@pytest.mark.parametrize("accelerations", [True, False], ids=["acceleration", "constant-v"])
def test_cycle_time_recording(service, renderer, tmp_path, accelerations):
    body = dict(CYCLE)
    if not accelerations:
        body.pop("max_acceleration")
    out, rec = record(service, renderer, tmp_path, "cycle-time", body)

    for entity in ("/request", "/response", "/summary", "/rack/face/lines", "/rack/face/labels",
                   "/rack/face/fem", "/rack/face/jobs", "/rack/face/crane", "/rack/face/mast",
                   "/crane/position", "/crane/events", "/jobs/chart/bars",
                   "/jobs/chart/fill"):  # fmt: skip
        assert entity in rec.entities, entity
    requested = document_json(rec, "/request")
    assert {k: requested[k] for k in body} == body
    response = document_json(rec, "/response")
    assert response["jobs_total_time"] == out["jobs_total_time"]
    assert "recording" not in response and "recording_id" not in response
    assert out["model"] in rec.text("/summary")

    # the face in its own (x, z), turned z-up for Rerun's y-down 2D view
    assert rec.value("/rack/face", "Transform3D:scale") == [[1.0, -1.0, 1.0]]
    L, H = out["rack"]["length"], out["rack"]["height"]
    outline = rec.value("/rack/face/lines", "LineStrips2D:strips")[0]
    assert close32(outline, [[0, 0], [L, 0], [L, H], [0, H], [0, 0]])
    p1, p2 = out["fem_9851"]["p1"], out["fem_9851"]["p2"]
    assert close32(rec.value("/rack/face/fem", "Points2D:positions"), [[0, 0], p1, p2])
    assert rec.value("/rack/face/fem", "Points2D:labels") == ["", "P1", "P2"]
    strips = rec.value("/rack/face/jobs", "LineStrips2D:strips")
    assert len(strips) == len(out["jobs"])
    for strip, job in zip(strips, out["jobs"], strict=True):
        assert close32(strip, job["path"])
    # each job's mark on its first location, unlabelled: its name is on its bar
    marks = rec.value("/rack/face/jobs", "Points2D:positions")
    assert close32(marks, [job["path"][1] for job in out["jobs"]])
    assert "Points2D:labels" not in rec.static["/rack/face/jobs"]
    assert "Points2D:labels" not in rec.static["/rack/face/crane"]
    # a metric grid (no warehouse): 10 m squares, their metres on the top and right edges
    points, texts = face_labels(rec)
    assert texts == [f"{x:g}" for x in range(0, 101, 10)] + [
        "0",
        "10",
        "20",
        "30",
        "I/O",
        "P1",
        "P2",
    ]
    assert_apart(points, 0.02 * max(L, H))
    # the bars: one per job, heights in proportion, in the colours of the paths, labelled
    half = np.asarray(rec.value("/jobs/chart/bars", "Boxes2D:half_sizes"))
    cycle = np.array([j["cycle_time"] for j in out["jobs"]])
    assert np.allclose(half[:, 0], WIDTH / 2)
    assert np.allclose(half[:, 1] / half[:, 1].max(), cycle / cycle.max(), rtol=F32)
    assert rec.value("/jobs/chart/bars", "Boxes2D:colors") == rec.value(
        "/rack/face/jobs", "LineStrips2D:colors"
    )
    labels = rec.value("/jobs/chart/bars", "Points2D:labels")
    for label, job in zip(labels, out["jobs"], strict=True):
        assert label == f"job {job['index']} ({job['kind']})\n{job['cycle_time']:.4g} s"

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
    t_crane, pos = rec.series("/rack/face/crane", "Points2D:positions")
    assert np.array_equal(t_crane, t)
    assert close32([p[0] for p in pos], np.c_[x, z])
    _, mast = rec.series("/rack/face/mast", "Transform3D:translation")
    assert close32([m[0][0] for m in mast], x)
    first_leg = out["jobs"][0]["travel_time"] / 2  # symmetric single cycle
    k = int(np.argmin(np.abs(t - (10.0 + first_leg))))
    assert (x[k], z[k]) == (pytest.approx(40.0, abs=1e-6), pytest.approx(12.0, abs=1e-6))


def test_cycle_time_without_jobs_animates_fem_cycles(service, renderer, tmp_path):
    body = {k: v for k, v in CYCLE.items() if k != "jobs"}
    out, rec = record(service, renderer, tmp_path, "cycle-time", body)
    assert "/rack/face/jobs" not in rec.entities
    assert not any(e.startswith("/jobs") for e in rec.entities)
    t, _ = rec.scalars("/crane/position")
    # FEM single via P1, single via P2, dual: 2 + 2 + 4 handlings, and the FEM travel times.
    fem = out["fem_9851"]
    total = 2 * (fem["single"] - 2 * 10.0) + 8 * 10.0 + (fem["dual"] - 4 * 10.0)
    assert t[-1] == pytest.approx(total, rel=1e-9)


def test_cycle_time_of_the_warehouse_shows_its_bays_and_levels(service, renderer, tmp_path):
    out, rec = record(service, renderer, tmp_path, "cycle-time", CYCLE_WAREHOUSE)
    wh = load_warehouse(None)
    t, _ = rec.scalars("/crane/position")
    assert out["model"] == "acceleration-aware"
    assert t[-1] == pytest.approx(out["jobs_total_time"], rel=1e-9)
    grid = rec.value("/rack/face/lines", "LineStrips2D:strips")[1:]  # after the outline
    verticals = sorted({round(s[0][0], 6) for s in grid if s[0][0] == s[1][0]})
    horizontals = sorted({round(s[0][1], 6) for s in grid if s[0][1] == s[1][1]})
    assert np.allclose(verticals, np.arange(wh.bays + 1) * wh.bay_width, atol=1e-5)
    assert np.allclose(horizontals, np.arange(wh.levels + 1) * wh.level_height, atol=1e-5)
    texts = rec.value("/rack/face/labels", "Points2D:labels")
    bays = [str(i) for i in range(wh.bays)]
    levels = [str(k) for k in range(wh.levels)]
    assert texts == [*bays, *levels, "I/O"]
    points, _ = face_labels(rec)
    assert_apart(points, 0.02 * out["rack"]["length"])
    # shown although more than 30: the viewer would hide them all otherwise
    assert rec.value("/rack/face/labels", "Points2D:show_labels") == [True]


# ---------------------------------------------------------------------------- /simulate


def test_planar_simulate_is_drawn_in_2d_seen_along_the_locked_axis(service, renderer, tmp_path):
    cube = {"shape": {"kind": "box", "half_extents": [0.25, 0.25, 0.25]}, "position": [1.5, -3],
            "pushable": True}  # fmt: skip
    body = {**FIG_7, "obstacles": [*FIG_7["obstacles"], cube]}
    out, rec = record(service, renderer, tmp_path, "simulate", body)
    assert not any(e.startswith("/sim/") and e != "/sim/events" for e in rec.entities)
    assert rec.value("/sim2d/scene", "Transform3D:scale") == [[1.0, -1.0, 1.0]]
    # the body: its outline at its own origin (a circle of its radius), moved along the path
    ring = np.asarray(rec.value("/sim2d/scene/body", "LineStrips2D:strips")[0])
    assert np.allclose(np.linalg.norm(ring, axis=1), 0.5, atol=1e-5)
    t, translations = rec.series("/sim2d/scene/body", "Transform3D:translation")
    assert np.allclose(t, out["path"]["time"], rtol=0, atol=1e-9)
    path = np.asarray(out["path"]["position"])
    assert close32([v[0] for v in translations], np.c_[path[:, :2], 0 * path[:, 0]])
    assert close32(rec.value("/sim2d/scene/path", "LineStrips2D:strips")[0], path[:, :2])
    # the wall: the outline of its projection, exactly its corners (core's support points)
    wall = np.asarray(rec.value("/sim2d/scene/fixed", "LineStrips2D:strips")[0])
    assert {tuple(np.round(p, 5)) for p in wall} == {(2.9, -5), (3.1, -5), (3.1, 5), (2.9, 5)}
    end = np.asarray(rec.value("/sim2d/scene/pushable_end", "LineStrips2D:strips")[0])
    assert close32(end[:-1].mean(axis=0), out["obstacle_positions"][1][:2])
    # the contact: the point on the wall, the surface normal out of it, where the slide began
    marks = rec.value("/sim2d/scene/marks", "Points2D:positions")
    labels = rec.value("/sim2d/scene/marks", "Points2D:labels")
    assert labels[:3] == ["start", "goal", "contact #0 at 2.7 s"]
    assert close32(marks[:2], [path[0, :2], FIG_7["goal"]])
    assert close32(marks[3:], [c["point"][:2] for c in out["contacts"]])  # unlabelled, red
    normal = np.asarray(rec.value("/sim2d/scene/normals", "Arrows2D:vectors"))[0]
    assert normal[0] < 0 and abs(normal[1]) < 1e-6  # out of the wall, toward the ball
    # where the slide began: the body's outline at the first contact, touching the wall
    ghost = np.asarray(rec.value("/sim2d/scene/path", "LineStrips2D:strips")[1])
    assert ghost[:, 0].max() == pytest.approx(out["contacts"][0]["point"][0], abs=0.02)
    assert_apart(np.asarray(marks)[:3], 0.1)
    assert out["reason"] in rec.text("/summary")


def test_simulate_in_3d_animates_the_path(service, renderer, tmp_path):
    wall = {"shape": {"kind": "box", "half_extents": [0.1, 5.0, 1.0]}, "position": [3, 0, 0]}
    cube = {"shape": {"kind": "box", "half_extents": [0.25, 0.25, 0.25]}, "position": [1.5, -3],
            "pushable": True}  # fmt: skip
    body = {"body": {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0, 0, 0]},
            "goal": [6, 3, 0], "speed": 1.0, "time_step": 0.05,
            "obstacles": [wall, cube]}  # fmt: skip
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
    assert not any(e.startswith("/sim2d") for e in rec.entities)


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
    assert nearest == 2  # the floor triangle, 0.3 below the capsule
    result = next(r for r in out["results"] if r["index"] == nearest)
    assert close32(
        rec.value("/distance/witnesses", "Points3D:positions"),
        [result["witness_a"], result["witness_b"]],
    )
    assert close32(rec.value("/distance/obstacles/boxes", "Boxes3D:half_sizes"), [[1, 1, 1]])
    assert close32(rec.value("/distance/obstacles/spheres", "Ellipsoids3D:half_sizes"), [[0.5] * 3])
    assert "/distance/obstacles/cylinders" in rec.entities
    # the nearest (the polygon) is drawn once, orange, and not among the grey obstacles
    assert "/distance/obstacles/meshes" not in rec.entities
    polygon = np.asarray(rec.value("/distance/nearest/meshes", "Mesh3D:vertex_positions"))
    corners = {(-2.0, -2.0, 0.0), (2.0, -2.0, 0.0), (-2.0, 2.0, 0.0)}  # a fan around its centre
    assert {tuple(np.round(p, 6)) for p in polygon} == corners | {(-0.666667, -0.666667, 0.0)}
    orange = components.colors([palette.B]).to_pylist()
    assert rec.value("/distance/nearest/meshes", "Mesh3D:albedo_factor") == orange
    segments = rec.value("/distance/all_segments", "LineStrips3D:strips")
    assert len(segments) == len(out["results"]) - 1
    assert f"| {nearest} |" in rec.text("/summary")
    # few, short labels, none on another
    assert rec.value("/distance/obstacles/labels", "Points3D:labels") == ["#0", "#1", "#3"]
    assert rec.value("/distance/nearest/labels", "Points3D:labels") == ["#2 nearest"]
    assert rec.value("/distance/a/labels", "Points3D:labels") == ["a"]
    assert "Points3D:labels" not in rec.static["/distance/witnesses"]
    anchors = np.concatenate(
        [rec.value(f"/distance/{e}/labels", "Points3D:positions") for e in ("a", "obstacles",
                                                                             "nearest")]
    )  # fmt: skip
    assert_apart(anchors, 0.2)


def test_distance_readme_scene_nearest_is_the_ball_once(service, renderer, tmp_path):
    out, rec = record(service, renderer, tmp_path, "distance", SCENE)
    assert out["nearest"] == 3
    assert "/distance/obstacles/spheres" not in rec.entities  # its grey copy hid the orange
    assert close32(rec.value("/distance/nearest/spheres", "Ellipsoids3D:centers"), [[0.5, 0, 1]])
