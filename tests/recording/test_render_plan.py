# ruff: noqa: F401, F811 (the fixtures are imported from test_render_support)
"""/plan recordings, read back: curves drawn from the profile, the samples on them, limits,
phases, waypoints, overshoot, the family, the crane and its clearance (issues 14 and 18).

The oracle of a curve is the service itself: the same request asked again with ``at_times`` =
the instants the recording holds gives the planned motion there, which the curve must equal.
The timeline is in integer nanoseconds, so an instant read back may sit up to 1 ns before the
one drawn; where a quantity steps (the acceleration at a phase boundary), the instants within
2 ns of a boundary are left out of the comparison of that quantity.
"""

from __future__ import annotations

import numpy as np
import pytest

from service.recording.render import layouts
from service.recording.render.plan import ANIMATION_FRAMES
from service.recording.render.plan_marks import DASHES
from service.recording.render.plan_profile import DENSE_SAMPLES
from tests.recording.test_render_support import (
    answer,
    close32,
    document_json,
    job_for,
    record,
    renderer,
    service,
)

UNITS = {"position": "m", "velocity": "m/s", "acceleration": "m/s²", "jerk": "m/s³"}
BASE = {"current_position": [0, 0], "target_position": [10, 4], "max_velocity": [2, 1],
        "max_acceleration": [1, 1]}  # fmt: skip
JERK = {**BASE, "current_velocity": [1, 0], "max_jerk": 2}  # the examples
WAYPOINTS = {**BASE, "waypoints": [[5, 3]]}
PLAN_3 = {"current_position": [0.0, 5.0, -1.0], "target_position": [10.0, 1.0, 2.0],
          "max_velocity": [3.0, 1.0, 0.5], "max_acceleration": [0.5, 0.5, 0.5],
          "synchronization": "time", "sample_period": 0.25}  # fmt: skip
CRANE_MOVE = {"from_location": {"bay": 2, "level": 1}, "to_location": {"bay": 15, "level": 6},
              "synchronization": "time", "samples": 41}  # fmt: skip
FORK_IN_RACK = {"current_position": [7, 1.5, 1.4], "target_position": [18.2, 1.5, 1.4],
                "clearance": True}  # fmt: skip


def axes_of(rec, quantity: str) -> int:
    """The axis series of ``quantity``'s entity (the limit lines come after them): the ones
    named with the quantity's unit."""
    names = rec.value(f"/plan/{quantity}/curve", "SeriesLines:names")
    return sum(n.endswith(f"[{UNITS[quantity]}]") for n in names)


def sample_marks(rec, quantity: str) -> tuple[np.ndarray, np.ndarray]:
    """``(t, values (k, m))`` of the rows of ``quantity``'s curve that carry a marker."""
    t, values = rec.scalars(f"/plan/{quantity}/curve")
    _, sizes = rec.series(f"/plan/{quantity}/curve", "SeriesPoints:marker_sizes")
    marked = np.array([s[0] > 0 for s in sizes])
    return t[marked], values[marked][:, : axes_of(rec, quantity)]


def curve(rec, quantity: str) -> tuple[np.ndarray, np.ndarray]:
    """``(t (k,), values (k, m))`` of the axes' curves of ``quantity``, without the sample
    rows (the curve is drawn through both: the samples lie on it)."""
    t, values = rec.scalars(f"/plan/{quantity}/curve")
    _, sizes = rec.series(f"/plan/{quantity}/curve", "SeriesPoints:marker_sizes")
    profile = np.array([s[0] == 0 for s in sizes])
    return t[profile], values[profile][:, : axes_of(rec, quantity)]


def limit_lines(rec, quantity: str) -> tuple[list[str], np.ndarray]:
    """The names and values (k, L) of ``quantity``'s limit lines: its series after the axes'."""
    m = axes_of(rec, quantity)
    names = rec.value(f"/plan/{quantity}/curve", "SeriesLines:names")[m:]
    _, values = rec.scalars(f"/plan/{quantity}/curve")
    return names, values[:, m:]


def planned_at(service, body: dict, times: np.ndarray) -> dict:
    """The service's samples of ``body``'s plan at ``times``."""
    sampling = ("samples", "sample_period", "at_times")
    again = {k: v for k, v in body.items() if k not in sampling}
    return answer(service, "plan", {**again, "at_times": [float(t) for t in times]})["samples"]


def boundaries(out: dict) -> np.ndarray:
    if out.get("phases") is not None:
        edges = [p[k] for axis in out["phases"] for p in axis for k in ("start", "end")]
    else:
        edges = [t for axis in out["phase_times"] for t in axis] + out["axis_durations"]
    return np.unique(edges)


def assert_curves_are_the_plan(service, body: dict, out: dict, rec) -> None:
    """Every curve equals the plan at its instants; the samples are exactly the response's.

    The position is drawn densely; a quantity that is piecewise linear in time (the
    acceleration, and without a jerk limit the velocity; with one the jerk) only at the phase
    boundaries, either side of each, which draws it exactly with far fewer rows.
    """
    samples = out["samples"]
    jerk_limited = samples.get("jerk") is not None
    quantities = [q for q in UNITS if samples.get(q) is not None]
    m = len(out["axis_durations"])
    t, _ = curve(rec, "position")
    assert t.size >= DENSE_SAMPLES and t[0] == 0.0
    assert t[-1] == pytest.approx(max(out["duration"], max(samples["time"])), abs=1e-9)
    edges = boundaries(out)
    inside = edges[(edges > 0) & (edges < t[-1])]
    for quantity in quantities:
        tq, values = curve(rec, quantity)
        for b in inside:  # both sides of every boundary are drawn
            assert np.any((tq < b) & (tq > b - 3e-9)), (quantity, b)
            assert np.any((tq >= b - 1e-9) & (tq < b + 3e-9)), (quantity, b)
        linear = quantity in (
            ("acceleration", "jerk") if jerk_limited else ("velocity", "acceleration")
        )
        if linear:  # the boundaries, and the instants that shape the limits' dashes
            assert tq.size <= 3 * len(inside) + 4 + 3 * DASHES * m, quantity
        expected = np.asarray(planned_at(service, body, tq)[quantity]).T
        scale = 1.0 + np.abs(expected).max()
        away = np.min(np.abs(tq[:, None] - edges[None, :]), axis=1) > 2e-9
        keep = slice(None) if quantity in ("position", "velocity") else away
        assert np.allclose(values[keep], expected[keep], rtol=0, atol=1e-9 * scale), quantity
        names = rec.value(f"/plan/{quantity}/curve", "SeriesLines:names")
        assert names == rec.value(f"/plan/{quantity}/curve", "SeriesPoints:names")
        assert [n for n in names if n.endswith(f"[{UNITS[quantity]}]")] == names[:m]
        ts, marked = sample_marks(rec, quantity)
        order = np.argsort(samples["time"], kind="stable")  # Rerun keeps a chunk time-sorted
        assert np.allclose(ts, np.asarray(samples["time"])[order], rtol=0, atol=1e-9)
        assert np.array_equal(marked.T, np.asarray(samples[quantity])[:, order]), quantity


@pytest.mark.parametrize(
    "body",
    [{**BASE, "samples": 5}, PLAN_3, {**BASE, "at_times": [3.0, 0.5, 7.5, 1.0]}],
    ids=["samples-5", "3-axes-time-sync", "at-times-unsorted-past-arrival"],
)
def test_n_period_curves_are_the_profile_whatever_the_samples(service, renderer, tmp_path, body):
    out, rec = record(service, renderer, tmp_path, "plan", body)
    assert out.get("profile", "n-period") == "n-period"
    assert_curves_are_the_plan(service, body, out, rec)
    _, velocity = curve(rec, "velocity")
    _, acceleration = curve(rec, "acceleration")
    for i, (peak_v, peak_a) in enumerate(
        zip(out["peak_velocity"], out["peak_acceleration"], strict=True)
    ):
        # the cruise and the steps are drawn, whatever the samples caught of them
        assert np.max(np.abs(velocity[:, i])) == pytest.approx(abs(peak_v), rel=1e-12)
        assert set(np.round(acceleration[:, i] / (peak_a or 1.0), 12)) <= {1.0, 0.0, -1.0}
        # the cruise is drawn from t1 to t2, however few samples fall in it
        t, _ = curve(rec, "velocity")
        cruising = t[np.abs(velocity[:, i]) >= abs(peak_v) * (1 - 1e-12)]
        t1, t2 = out["phase_times"][i]
        assert cruising.min() == pytest.approx(t1, abs=2e-9)
        assert cruising.max() == pytest.approx(t2, abs=2e-9)


def test_jerk_limited_plan_shows_jerk_limits_phases_and_summary(service, renderer, tmp_path):
    out, rec = record(service, renderer, tmp_path, "plan", JERK)
    assert out["profile"] == "jerk-limited" and out["n"] == [None, None]
    assert_curves_are_the_plan(service, JERK, out, rec)
    _, jerk = sample_marks(rec, "jerk")
    assert np.array_equal(jerk.T, out["samples"]["jerk"])
    # limits: dashed lines at ±limit for each axis where the limit binds (NaN between the
    # dashes), the two named once; none for an axis it does not bind
    for quantity, limit in (("velocity", [2, 1]), ("acceleration", [1, 1]), ("jerk", [2, 2])):
        binding = [i for i in range(2) if quantity in {p["limit"] for p in out["phases"][i]}]
        assert binding, quantity  # the example binds each limit on axis 0 at least
        names, lines = limit_lines(rec, quantity)
        assert lines.shape[1] == len(names) == 2 * len(binding)
        assert np.isnan(lines).any()
        for k, i in enumerate(binding):
            assert np.nanmax(lines[:, 2 * k]) == limit[i] == np.nanmin(lines[:, 2 * k])
            assert np.nanmax(lines[:, 2 * k + 1]) == -limit[i]
            assert names[2 * k] == names[2 * k + 1] == f"axis {i} limit ±{limit[i]} binds"
    # phases: one lane per axis, a state per phase from its start, then nothing after arrival
    for i, phases in enumerate(out["phases"]):
        t, states = rec.series(f"/phases/{i}", "StateChange:state")
        assert np.allclose(t, [p["start"] for p in phases], atol=1e-9)
        assert [s[0].split(" ")[0] for s in states] == [p["kind"] for p in phases]
        assert [("(" in s[0]) for s in states] == [p["limit"] is not None for p in phases]
    summary = rec.text("/summary")
    assert "jerk-limited" in summary
    assert out["synchronization_fallback"] in summary
    assert rec.value("/plan/jerk/curve", "SeriesLines:names")[:2] == [
        "axis 0 [m/s³]",
        "axis 1 [m/s³]",
    ]


def test_waypoints_are_marked_at_their_times_and_positions(service, renderer, tmp_path):
    out, rec = record(service, renderer, tmp_path, "plan", WAYPOINTS)
    assert_curves_are_the_plan(service, WAYPOINTS, out, rec)
    waypoints = out["waypoints"]
    assert len(waypoints) == 1
    for quantity, key in (("position", "position"), ("velocity", "velocity")):
        t, values = rec.scalars(f"/plan/{quantity}/waypoints")
        assert np.array_equal(t, [w["time"] for w in waypoints])
        assert np.array_equal(values, [w[key] for w in waypoints])
    # the curve passes through each waypoint at its time (a phase boundary: on the grid)
    t, position = curve(rec, "position")
    for w in waypoints:
        k = int(np.argmin(np.abs(t - w["time"])))
        assert abs(t[k] - w["time"]) < 2e-9
        assert np.allclose(position[k], w["position"], atol=1e-9)
    space = np.asarray(rec.value("/space/waypoints", "Points3D:positions"))
    assert close32(space[:, :2], [w["position"] for w in waypoints])
    assert rec.value("/space/waypoints", "Points3D:labels") == ["w0 3.5 s"]
    assert "Waypoints" in rec.text("/summary")


def test_overshoot_and_position_limits(service, renderer, tmp_path):
    body = {"current_position": [0.0], "target_position": [0.0], "current_velocity": [1.0],
            "max_velocity": 1.0, "max_acceleration": 1.0,
            "position_limits": {"min": [-1], "max": [0.6]}}  # fmt: skip
    out, rec = record(service, renderer, tmp_path, "plan", body)
    assert out["overshoot"] == [True] and out["position_extrema"] == [[0.0, 0.5]]
    assert_curves_are_the_plan(service, body, out, rec)
    _, limits = limit_lines(rec, "position")
    assert np.nanmin(limits, axis=0).tolist() == [-1.0, 0.6]
    assert np.nanmax(limits, axis=0).tolist() == [-1.0, 0.6]
    t, extreme = rec.scalars("/plan/position/overshoot")
    assert t.tolist() == [pytest.approx(1.0, abs=1e-9)]  # v0²/2a away, after v0/a
    assert extreme.tolist() == [[pytest.approx(0.5, abs=1e-12)]]
    assert "overshoot" in rec.text("/summary")


def test_plan_between_locations_shows_the_crane_moving_in_the_rack(service, renderer, tmp_path):
    _, rec = record(service, renderer, tmp_path, "plan", CRANE_MOVE)
    structure = service.get("/warehouse").json()["structure"]
    centers = rec.value("/warehouse/rack", "Boxes3D:centers")
    assert close32(centers, [b["position"] for b in structure])
    t, travel = curve(rec, "position")
    tm, translations = rec.series("/warehouse/crane/mast", "Transform3D:translation")
    # the crane moves on instants of the dense curve (not the 41 samples), to the arrival
    assert ANIMATION_FRAMES // 2 < tm.size <= ANIMATION_FRAMES and tm[-1] == t[-1]
    rows = np.searchsorted(t, tm)
    assert np.array_equal(t[rows], tm)
    assert close32([v[0][0] for v in translations], travel[rows, 0])  # the mast: travel
    _, carriage = rec.series("/warehouse/crane/carriage", "Transform3D:translation")
    z = np.array([v[0][2] for v in carriage])
    lift = travel[rows, 1]
    assert np.allclose(z - lift, z[0] - lift[0], atol=1e-5)  # and the carriage the lift
    assert rec.value("/plan/position/curve", "SeriesLines:names") == [
        "travel [m]",
        "lift [m]",
        "fork [m]",
    ]  # fmt: skip (no position limits: no more series)
    for part in ("mast", "carriage", "fork", "camera"):  # solid, each its own colour
        assert rec.value(f"/warehouse/crane/{part}", "Boxes3D:fill_mode") == [3]
    colors = {rec.value(f"/warehouse/crane/{p}", "Boxes3D:colors")[0] for p in
              ("mast", "carriage", "fork", "camera")}  # fmt: skip
    assert len(colors) == 4
    assert "/warehouse/crane/camera/marker" in rec.entities
    assert not any(e.startswith("/space") for e in rec.entities)  # no view shows it


def test_crane_first_contact_is_marked_in_3d_on_the_time_axis_and_in_the_summary(
    service, renderer, tmp_path
):
    out, rec = record(service, renderer, tmp_path, "plan", FORK_IN_RACK)
    cl = out["clearance"]
    assert (cl["first_contact_part"], cl["first_contact_structure"]) == (
        "fork", "left/upright_3_front"
    )  # fmt: skip
    when = cl["first_contact_time"]
    structure = {b["name"]: b for b in service.get("/warehouse").json()["structure"]}
    upright = structure["left/upright_3_front"]
    assert close32(
        rec.value("/warehouse/contact/structure", "Boxes3D:centers"), [upright["position"]]
    )
    label = rec.value("/warehouse/contact/part", "Points3D:labels")[0]
    assert "fork" in label and "left/upright_3_front" in label and f"{when:.3g}" in label
    # the fork's box at that instant: the crane's kinematics at the planned position
    at = planned_at(service, FORK_IN_RACK, np.array([when]))["position"]
    fork = np.asarray(rec.value("/warehouse/contact/part", "Boxes3D:centers"))[0]
    assert fork[0] == pytest.approx(at[0][0], abs=1e-5) and fork[1] == pytest.approx(1.4, abs=1e-5)
    for quantity in ("position", "velocity", "acceleration"):
        t, line = rec.scalars(f"/plan/{quantity}/contact")
        assert np.allclose(t[:2], when, atol=1e-9) and np.isnan(line[2, 0])
    summary = rec.text("/summary")
    assert "clearance: first contact" in summary and "fork × left/upright_3_front" in summary


def test_compare_n_family_colours_every_axis_and_n_apart(service, renderer, tmp_path):
    body = {"current_position": [0, 0], "target_position": [1, 2], "duration": 1.0, "n": 2.0,
            "compare_n": [2, 3]}  # fmt: skip
    _, rec = record(service, renderer, tmp_path, "plan", body)
    for quantity in ("position", "velocity", "acceleration"):
        names = rec.value(f"/family/{quantity}", "SeriesLines:names")
        colors = rec.value(f"/family/{quantity}", "SeriesLines:colors")
        assert names == ["axis 0, n = 2", "axis 1, n = 2", "axis 0, n = 3", "axis 1, n = 3"]
        assert len(set(colors)) == len(colors) == 4
    one = dict(body, current_position=[0], target_position=[1], compare_n=[2])
    _, rec = record(service, renderer, tmp_path, "plan", one)
    assert rec.value("/family/position", "SeriesLines:colors") != rec.value(
        "/plan/position/curve", "SeriesLines:colors"
    )  # the family's one member is not mistaken for the plan


def test_plan_recording_compare_n_family(service, renderer, tmp_path):
    body = {"current_position": [0.0], "target_position": [1.0], "duration": 1.0, "n": 2.0,
            "compare_n": [2, 3, 4, 5, 6, 7, 8, 9, 10]}  # fmt: skip
    out, rec = record(service, renderer, tmp_path, "plan", body)
    alternatives = out["alternatives"]
    _, positions = rec.scalars("/family/position")
    _, velocities = rec.scalars("/family/velocity")
    _, accelerations = rec.scalars("/family/acceleration")
    names = rec.value("/family/position", "SeriesLines:names")
    assert positions.shape[1] == len(names) == len(alternatives) == 9
    for j, alt in enumerate(alternatives):
        pos, vel, acc = positions[:, j], velocities[:, j], accelerations[:, j]
        assert names[j] == f"axis 0, n = {alt['n']:.4g}"
        assert pos[0] == 0.0 and pos[-1] == pytest.approx(1.0, abs=1e-12)
        assert vel.max() == pytest.approx(alt["peak_velocity"][0], rel=1e-9)  # eq 16
        assert acc.max() == pytest.approx(alt["peak_acceleration"][0], rel=1e-9)  # eq 33
    assert "/space/path" not in rec.entities  # one axis: no axis-space view
    assert "compare_n family" in rec.text("/summary")


@pytest.mark.parametrize(
    ("body", "layout"),
    [(BASE, "plan+space"), (JERK, "plan+jerk+space"), (CRANE_MOVE, "plan+crane"),
     ({"current_position": [0], "target_position": [1], "duration": 1, "n": 2,
       "compare_n": [2, 3]}, "plan+family")],
)  # fmt: skip
def test_plan_layouts_follow_the_response(service, body, layout):
    _, job = job_for(service, "plan", body)
    assert layouts.key("plan", job.response) == layout
    assert layout in layouts.names()


def test_request_document_is_the_body(service, renderer, tmp_path):
    _, rec = record(service, renderer, tmp_path, "plan", PLAN_3)
    assert document_json(rec, "/request") == {**document_json(rec, "/request"), **PLAN_3}


def _gantry(extra: dict) -> dict:
    """The README's gantry: a capsule tool 12 cm above the table, over a post and a clamp."""
    tool = {
        "shape": {"kind": "capsule", "radius": 0.01, "half_length": 0.03},
        "position": [0, 0, 0],
    }
    post = {"shape": {"kind": "cylinder", "radius": 0.03, "half_length": 0.1},
            "position": [0.5, 0.25, 0.1]}  # fmt: skip
    clamp = {"shape": {"kind": "box", "half_extents": [0.05, 0.1, 0.05]},
             "position": [1.0, 0.15, 0.05]}  # fmt: skip
    sweep = {"body": tool, "axes_to_xyz": [0, 1, None], "offset": [0, 0, 0.12],
             "obstacles": [post, clamp]}  # fmt: skip
    move = {"current_position": [0.0, 0.0], "target_position": [1.0, 0.5], "max_velocity": 1.0,
            "max_acceleration": 4.0, "max_jerk": 40.0, "samples": 3}  # fmt: skip
    return {**move, "sweep": sweep, **extra}


def test_a_sweep_shows_the_body_its_first_contact_and_its_clearance(service, renderer, tmp_path):
    body = _gantry({})
    out, rec = record(service, renderer, tmp_path, "plan", body)
    s = out["sweep"]
    assert s["first_contact_obstacle"] == 0 and s["first_contact_time"] > 0  # the post
    assert (
        layouts.key("plan", job_for(service, "plan", body)[1].response) == "plan+jerk+space+sweep"
    )
    # the post drawn once, in the touched colour; the clamp with the others
    assert close32(rec.value("/sweep/touched/cylinders", "Cylinders3D:centers"), [[0.5, 0.25, 0.1]])
    assert close32(rec.value("/sweep/obstacles/boxes", "Boxes3D:centers"), [[1.0, 0.15, 0.05]])
    # the body carried along the plan: x, y the axes, z the offset, at the planned positions
    t, moved = rec.series("/sweep/body", "Transform3D:translation")
    assert 10 < t.size <= ANIMATION_FRAMES and t[0] == 0.0
    planned = np.asarray(planned_at(service, body, t)["position"])
    assert close32([v[0] for v in moved], np.c_[planned[0], planned[1], np.full(t.size, 0.12)])
    # the body where it first comes within the margin, labelled with the time and the post
    start = np.asarray(rec.value("/sweep/contact/body/capsules", "Capsules3D:translations"))[0]
    at = np.asarray(planned_at(service, body, np.array([s["first_contact_time"]]))["position"])
    assert close32(start, [at[0][0], at[1][0], 0.12 - 0.03])  # the capsule's lower end
    assert close32(start[:2], s["first_contact_position"][:2])
    label = rec.value("/sweep/contact/body/labels", "Points3D:labels")[0]
    assert "first contact" in label and "#0" in label and f"{s['first_contact_time']:.4g}" in label
    assert close32(
        rec.value("/sweep/contact/point", "Points3D:positions"), [s["first_contact_point"]]
    )
    # the clearance over time: the response's exact distances, the margin, the contact line
    tc, clearance = rec.scalars("/plan/clearance/curve")
    assert np.allclose(tc, s["samples"]["time"], rtol=0, atol=2e-9)
    assert close32(clearance[:, 0], s["samples"]["clearance"]) and not clearance[:, 1].any()
    for quantity in ("position", "velocity", "acceleration", "jerk", "clearance"):
        entity = (
            "/plan/clearance/contact"
            if quantity == "clearance"
            else f"/plan/{quantity}/sweep_contact"
        )
        tl, line = rec.scalars(entity)
        assert np.allclose(tl[:2], s["first_contact_time"], atol=2e-9) and np.isnan(line[2, 0])
    summary = rec.text("/summary")
    assert (
        "sweep: first contact" in summary
        and f"**#0 at {s['first_contact_time']:.6g} s**" in summary
    )


def test_a_clear_sweep_shows_where_the_body_comes_nearest(service, renderer, tmp_path):
    body = _gantry({"waypoints": [[0.5, 0.0]]})
    out, rec = record(service, renderer, tmp_path, "plan", body)
    s = out["sweep"]
    assert s["first_contact_time"] is None and s["min_clearance_obstacle"] == 1  # the clamp
    assert close32(rec.value("/sweep/touched/boxes", "Boxes3D:centers"), [[1.0, 0.15, 0.05]])
    label = rec.value("/sweep/contact/body/labels", "Points3D:labels")[0]
    assert label.startswith("clear") and f"{s['min_clearance']:.3g}" in label
    assert "/plan/position/sweep_contact" not in rec.entities
    assert "/plan/clearance/contact" not in rec.entities
    assert "none: the body keeps the margin" in rec.text("/summary")
