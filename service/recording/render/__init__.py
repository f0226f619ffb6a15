"""The digital twin: one Rerun recording per request (SPEC §9), rendered by the writer thread.

Everything here runs in the recorder's single writer thread (``service.recorder``); nothing else
in the service imports Rerun. Each recording is an explicit ``rr.RecordingStream`` (never the
global one) with ``application_id`` "asrs-motion" and ``recording_id`` = the request id, logged
into an in-memory binary stream so that the recorder writes, fsyncs and renames the file itself.
After ``disconnect`` (which writes the footer), ``flush_and_cleanup_orphaned_recordings`` frees
the stream (NOTES.md: recordings are otherwise never freed).

What each recording holds (entity paths need no request id: one recording per request):

- ``/request``, ``/response``: the JSON bodies as Markdown text documents; ``/summary``: the result
  in a table. ``/error`` only when the endpoint's visuals raised (the recording is still saved).
- ``/cycle-time``: ``/rack/*`` the rack face (L × H in the x-z plane), the I/O point, the FEM 9.851
  points and dual-cycle path (``/rack/fem``), the job paths and their labelled first locations
  (``/rack/jobs``); ``/rack/crane`` (with its mast) and
  ``/crane/position`` (x and z) animated on the ``t`` timeline through the jobs (or the FEM
  no jobs); ``/crane/events`` when each leg and handling starts; ``/jobs/cycle_time`` a bar chart.
- ``/plan``: ``/plan/{position,velocity,acceleration}``, one series per axis on ``t`` (one
  ``send_columns`` each); ``/family/<quantity>`` the ``compare_n`` family (one series per
  alternative and axis);
  ``/space`` the path in axis space for 2 or 3 axes, with a point moving along it.
- ``/distance``: ``/distance/a``, ``/distance/b`` (or ``/distance/obstacles/*`` and
  ``/distance/nearest``) as 3D shapes, ``/distance/witnesses`` and ``/distance/segment`` between
  them (labelled with the distance), ``/distance/penetration`` when they overlap.
- ``/simulate``: ``/sim/body`` moving along the path on ``t`` (a translation per sample),
  ``/sim/fixed`` and ``/sim/pushable_{start,end}`` obstacles, ``/sim/path`` with the start and
  the goal, ``/sim/contacts`` (points and normals) and ``/sim/events``.

Conventions are converted here and only here (see ``core.conventions``): Rerun's capsule is
anchored at one end (we shift by ``-half_length`` along the local z), its quaternions are xyzw as
ours, boxes take half sizes as ours. Shapes Rerun has no primitive for (cones, hulls, polygons,
disks, rounded boxes and cylinders, anything under a ``linear`` map) become triangle meshes:
the convex hull (scipy) of points sampled on the shape and mapped to the world frame.

Blueprints are built and decoded once per layout and their chunks sent into each recording
(see :class:`_Layout`): ``rr.send_blueprint`` per recording leaks two threads and ~0.5 MiB each
(measured with rerun-sdk 0.41: +400 threads per 200 recordings), and logging the blueprint
file's bytes decoded it again every time.
"""

from __future__ import annotations

import contextlib
import functools
import json
import logging
import math
import os
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import RrdReader
from scipy.spatial import ConvexHull, QhullError

from core.asrs.cycle_time import AxisTravel
from core.motion import trapezoid

log = logging.getLogger("asrs_motion.recording")

APP_ID = "asrs-motion"
#: Largest JSON text kept in the request/response documents (the viewer chokes on huge text).
MAX_DOCUMENT_CHARS = 200_000
#: Samples of the whole crane animation of /cycle-time (split over the legs).
CRANE_SAMPLES = 4_000
#: Points of one curve of the compare_n family.
FAMILY_SAMPLES = 201
#: Axes shown in the compare_n family (the rest are in the response document).
FAMILY_AXES = 3
#: Labels are shown on the 3D entities when there are at most this many.
MAX_LABELS = 30
#: Job paths are labelled in the 3D view when there are at most this many.
MAX_JOB_LABELS = 6
#: Points on a circle of a mesh-rendered cylinder, cone or disk.
CIRCLE_POINTS = 48

_A_COLOR = (66, 133, 244)
_B_COLOR = (251, 140, 0)
_OBSTACLE_COLOR = (150, 150, 150)
_WITNESS_COLORS = ((220, 30, 30), (30, 170, 60))
_SEGMENT_COLOR = (230, 200, 0)
_AXIS_COLORS = (
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207),
)  # fmt: skip


def _ramp(j: int, count: int) -> tuple[int, int, int]:
    """Blue (first) to yellow (last): the compare_n family in the order asked."""
    f = j / max(count - 1, 1)
    return (int(40 + 215 * f), int(90 + 130 * f), int(230 - 200 * f))


def _axis_color(i: int) -> tuple[int, int, int]:
    return _AXIS_COLORS[i % len(_AXIS_COLORS)]


# ============================================================================ rendering


class Pending:
    """A recording logged but not yet finished (see :func:`begin` and :func:`finish`)."""

    def __init__(self, rec: rr.RecordingStream, stream: Any, visuals_error: str | None) -> None:
        self.rec = rec
        self.stream = stream
        self.visuals_error = visuals_error


def begin(
    endpoint: str,
    request_id: str,
    created_ns: int,
    request: dict[str, Any],
    response: dict[str, Any],
    note: str | None = None,
) -> Pending:
    """Log one request's recording into a new stream (not flushed yet).

    ``note`` (Markdown) heads the response document, e.g. when the response was recomputed.
    The endpoint's visuals are logged by ``log_<endpoint>``; if that raises, the recording is
    still produced with the documents and an ``/error`` document, and the error is kept in
    ``visuals_error``. Errors of Rerun itself propagate. Writer thread only.
    """
    rec = rr.RecordingStream(APP_ID, recording_id=request_id, send_properties=False)
    try:
        rec.set_log_time_enabled(False)
        rec.set_log_tick_enabled(False)
        stream = rr.binary_stream(rec)
        # a recomputed response says so in the viewer's recording list too
        rec.send_recording_name(f"{endpoint} {request_id}" + (" (recomputed)" if note else ""))
        rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        _log_documents(rec, endpoint, request_id, created_ns, request, response, note)
        visuals_error = None
        logger = LOGGERS.get(endpoint)
        if logger is not None:
            try:
                logger(rec, request, response)
            except Exception as exc:
                log.exception("visuals of %s recording %s failed", endpoint, request_id)
                visuals_error = f"{type(exc).__name__}: {exc}"
                rec.log(
                    "error",
                    rr.TextDocument(
                        f"# The visuals of this recording failed\n\n`{visuals_error}`\n\n"
                        "The request and the response are in the other documents.",
                        media_type=rr.MediaType.MARKDOWN,
                    ),
                    static=True,
                )
        _send_blueprint(rec, blueprint_key(endpoint, request, response))
    except BaseException:
        rec.disconnect()
        raise
    return Pending(rec, stream, visuals_error)


def finish(pending: Pending) -> tuple[bytes, str | None]:
    """Flush and close a recording: its complete ``.rrd`` bytes (footer included)."""
    rec = pending.rec
    try:
        rec.disconnect()  # flushes, and writes the footer
        data = pending.stream.read(flush=True) or b""
    finally:
        rec.disconnect()
        pending.rec = pending.stream = None
    return data, pending.visuals_error


def render(
    endpoint: str,
    request_id: str,
    created_ns: int,
    request: dict[str, Any],
    response: dict[str, Any],
    note: str | None = None,
) -> tuple[bytes, str | None]:
    """One recording, start to end: the ``.rrd`` bytes and the visuals error (or None).

    The writer renders several at once with :func:`begin` / :func:`finish` (their flushes
    overlap), then calls :func:`cleanup` once.
    """
    try:
        return finish(begin(endpoint, request_id, created_ns, request, response, note))
    finally:
        cleanup()


def cleanup() -> None:
    """Free disconnected recordings (writer thread only: concurrent calls deadlocked)."""
    rr.bindings.flush_and_cleanup_orphaned_recordings()


# ============================================================================ documents


def _json_text(obj: Any, depth: int = 0) -> str:
    """JSON with the first two levels of keys one per line and the values compact.

    As readable as ``indent=2`` for these bodies, and uses the C encoder (``indent`` falls
    back to the pure-Python one: ~2 ms per recording for a 100-sample plan).
    """
    compact = json.JSONEncoder(ensure_ascii=False, allow_nan=True, separators=(", ", ": "))
    if not isinstance(obj, dict) or not obj or depth >= 2:
        return compact.encode(obj)
    pad = "  " * (depth + 1)
    items = ",\n".join(
        f"{pad}{compact.encode(str(k))}: {_json_text(v, depth + 1)}" for k, v in obj.items()
    )
    return "{\n" + items + "\n" + "  " * depth + "}"


def _json_block(obj: Any) -> str:
    text = _json_text(obj)
    if len(text) > MAX_DOCUMENT_CHARS:
        cut = len(text) - MAX_DOCUMENT_CHARS
        text = text[:MAX_DOCUMENT_CHARS] + f"\n… ({cut:,} more characters not shown)"
    return f"```json\n{text}\n```\n"


def _log_documents(
    rec: rr.RecordingStream,
    endpoint: str,
    request_id: str,
    created_ns: int,
    request: dict[str, Any],
    response: dict[str, Any],
    note: str | None = None,
) -> None:
    created = datetime.fromtimestamp(created_ns / 1e9, UTC).isoformat(timespec="milliseconds")
    head = f"request id `{request_id}`, received {created}\n\n"
    notice = f"> {note}\n\n" if note else ""
    rec.log(
        "request",
        rr.TextDocument(
            f"# POST /{endpoint}: request\n\n{head}{_json_block(request)}",
            media_type=rr.MediaType.MARKDOWN,
        ),
        static=True,
    )
    rec.log(
        "response",
        rr.TextDocument(
            f"# POST /{endpoint}: response\n\n{head}{notice}{_json_block(response)}",
            media_type=rr.MediaType.MARKDOWN,
        ),
        static=True,
    )


def _summary(rec: rr.RecordingStream, title: str, rows: Sequence[tuple[str, str]], extra: str = ""):
    table = "| quantity | value |\n|---|---|\n" + "".join(f"| {k} | {v} |\n" for k, v in rows)
    rec.log(
        "summary",
        rr.TextDocument(f"# {title}\n\n{table}\n{extra}", media_type=rr.MediaType.MARKDOWN),
        static=True,
    )


def _g(x: float, digits: int = 6) -> str:
    return f"{x:.{digits}g}"


def _series(rec: rr.RecordingStream, path: str, t: np.ndarray, values: np.ndarray) -> None:
    rec.send_columns(
        path,
        indexes=[rr.TimeColumn("t", duration=t)],
        columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64)),
    )


# ============================================================================ /cycle-time


def _axis_motion(start: float, delta: float, axis: AxisTravel, t: np.ndarray) -> np.ndarray:
    """[m] one crane axis on its time-optimal rest-to-rest profile (the /plan profile, n*)."""
    if delta == 0.0:
        return np.full_like(t, start)
    if axis.constant_velocity:
        return start + math.copysign(1.0, delta) * np.minimum(axis.max_velocity * t, abs(delta))
    n, tf = trapezoid.time_optimal(
        trapezoid.velocity_terms(delta, axis.max_velocity),
        trapezoid.acceleration_terms(delta, axis.max_acceleration),
    )
    position, _, _ = trapezoid.evaluate([start], [start + delta], [float(tf)], [float(n)], t)
    return position[0]


def _crane_schedule(
    cycles: list[tuple[str, list[tuple[float, float]]]], tlu: float
) -> list[tuple[str, str, tuple[float, float], tuple[float, float], int]]:
    """Cycles → steps ``(kind, description, from, to, cycle)``, kind 'wait' or 'leg'.

    A handling (``tlu``) at every stop but the final I/O arrival of a single cycle: 2 per
    single cycle (pick at I/O, deposit), 4 per dual (pick, deposit, pick, deposit at I/O).
    """
    steps = []
    for c, (name, points) in enumerate(cycles):
        if len(points) == 3:  # single: I/O -> location -> I/O
            handlings = {0: "pick up at I/O", 1: "deposit in the rack"}
        else:  # dual: I/O -> store -> retrieve -> I/O
            handlings = {
                0: "pick up at I/O",
                1: "deposit (store)",
                2: "pick up (retrieve)",
                3: "deposit at I/O",
            }
        for k, p in enumerate(points):
            if k in handlings and tlu > 0:
                steps.append(("wait", f"{name}: {handlings[k]}", p, p, c))
            if k + 1 < len(points):
                steps.append(("leg", f"{name}: travel", p, points[k + 1], c))
    return steps


def _crane_axes(
    request: dict[str, Any], response: dict[str, Any]
) -> tuple[AxisTravel, AxisTravel, bool]:
    """The crane's travel (x) and lift (z) limits, and whether they are exact.

    From the request, or else from the response (``max_velocity``/``max_acceleration`` if it
    carries them; the speeds also follow from eq 8, ``v = L / t_horizontal``). With
    ``warehouse: true`` and no accelerations in the response, an acceleration-aware model can
    only be approximated: legs are then scaled to each job's ``travel_time``.
    """
    rack = response["rack"]
    speeds = request.get("max_velocity") or response.get("max_velocity")
    if speeds is None:
        speeds = {
            "horizontal": rack["length"] / response["t_horizontal"],
            "vertical": rack["height"] / response["t_vertical"],
        }
    accs = request.get("max_acceleration") or response.get("max_acceleration") or {}
    exact = bool(accs) or response["model"] == "constant-velocity"
    x = AxisTravel(float(speeds["horizontal"]), float(accs.get("horizontal", math.inf)))
    z = AxisTravel(float(speeds["vertical"]), float(accs.get("vertical", math.inf)))
    return x, z, exact


def log_cycle_time(rec: rr.RecordingStream, request: dict[str, Any], response: dict[str, Any]):
    """The rack face, the I/O and FEM points, the job paths, and the crane doing the jobs."""
    L = float(response["rack"]["length"])
    H = float(response["rack"]["height"])
    x_axis, z_axis, exact = _crane_axes(request, response)
    tlu = float(response.get("load_unload_time", request.get("load_unload_time") or 0.0))
    size = max(L, H)
    jobs_out = response.get("jobs") or []
    io = tuple(jobs_out[0]["path"][0]) if jobs_out else (0.0, 0.0)

    def xyz(p: Sequence[float]) -> list[float]:
        return [float(p[0]), 0.0, float(p[1])]

    # The rack is drawn in a frame scaled to unit size and centred, so that the pre-built
    # blueprint's fixed camera (in front of the face, looking along +y) frames any rack.
    rec.log(
        "rack",
        rr.Transform3D(translation=[-L / (2 * size), 0.0, -H / (2 * size)], scale=1.0 / size),
        static=True,
    )
    corners = [[0, 0, 0], [L, 0, 0], [L, 0, H], [0, 0, H]]
    rec.log(
        "rack/face",
        rr.Mesh3D(
            vertex_positions=corners,
            triangle_indices=[[0, 1, 2], [0, 2, 3]],
            albedo_factor=[70, 74, 86, 255],
        ),
        rr.LineStrips3D([[*corners, corners[0]]], colors=[(90, 90, 100)], radii=[size * 0.002]),
        static=True,
    )
    rec.log(
        "rack/io",
        rr.Points3D([xyz(io)], labels=["I/O"], radii=[size * 0.008], colors=[(230, 230, 230)]),
        static=True,
    )
    fem = response["fem_9851"]
    p1, p2 = tuple(fem["p1"]), tuple(fem["p2"])
    rec.log(
        "rack/fem",
        rr.Points3D(
            [xyz(p1), xyz(p2)],
            labels=["P1 = (L/5, 2H/3)", "P2 = (2L/3, H/5)"],
            radii=[size * 0.007],
            colors=[(230, 60, 150)],
        ),
        rr.LineStrips3D(  # the FEM 9.851 dual cycle I/O -> P1 -> P2 -> I/O
            [[xyz(io), xyz(p1), xyz(p2), xyz(io)]], colors=[(230, 60, 150)], radii=[size * 0.002]
        ),
        static=True,
    )

    cycles = [(f"job {j['index']} ({j['kind']})", [tuple(p) for p in j["path"]]) for j in jobs_out]
    if cycles:
        colors = [_axis_color(i) for i in range(len(cycles))]
        # Each job's label sits on its first location (a strip's label would sit at the mean of
        # its vertices: every path starts and ends at the I/O point, so all of them would pile
        # up there, over the I/O and crane labels).
        rec.log(
            "rack/jobs",
            rr.LineStrips3D(
                [[xyz(p) for p in pts] for _, pts in cycles], colors=colors, radii=[size * 0.003]
            ),
            rr.Points3D(
                [xyz(pts[1] if len(pts) > 1 else pts[0]) for _, pts in cycles],
                colors=colors,
                radii=[size * 0.005],
                labels=[
                    f"{name}: {_g(j['cycle_time'], 4)} s"
                    for (name, _), j in zip(cycles, jobs_out, strict=True)
                ],
                show_labels=len(cycles) <= MAX_JOB_LABELS,
            ),
            static=True,
        )
        rec.log(
            "jobs/cycle_time",
            rr.BarChart(np.array([j["cycle_time"] for j in jobs_out], dtype=np.float64)),
            static=True,
        )
        schedule = cycles
        travel = [float(j["travel_time"]) for j in jobs_out]
    else:  # no jobs: the crane runs the FEM 9.851 reference cycles
        schedule = [
            ("FEM single cycle via P1", [io, p1, io]),
            ("FEM single cycle via P2", [io, p2, io]),
            ("FEM dual cycle", [io, p1, p2, io]),
        ]
        travel = None

    t, x, z, ev_t, ev_text = _crane_motion(schedule, tlu, x_axis, z_axis, None if exact else travel)
    index = [rr.TimeColumn("t", duration=t)]
    rec.log(
        "rack/crane",
        rr.Points3D.from_fields(radii=[size * 0.012], colors=[(255, 60, 60)], labels=["crane"]),
        static=True,
    )
    rec.send_columns(
        "rack/crane", indexes=index, columns=rr.Points3D.columns(positions=np.c_[x, 0 * x, z])
    )
    # The mast: a thin full-height box moving with the crane (one vectorised column).
    rec.log(
        "rack/mast",
        rr.Boxes3D.from_fields(
            half_sizes=[[size * 0.002, size * 0.002, H / 2]],
            colors=[(255, 60, 60)],
            fill_mode=rr.components.FillMode.Solid,
        ),
        static=True,
    )
    rec.send_columns(
        "rack/mast",
        indexes=index,
        columns=rr.Boxes3D.columns(centers=np.c_[x, 0 * x, np.full_like(x, H / 2)]),
    )
    rec.log(
        "crane/position",
        rr.SeriesLines(
            names=["x (travel) [m]", "z (lift) [m]"], colors=[_axis_color(0), _axis_color(1)]
        ),
        static=True,
    )
    _series(rec, "crane/position", t, np.c_[x, z])
    rec.send_columns(
        "crane/events",
        indexes=[rr.TimeColumn("t", duration=np.asarray(ev_t))],
        columns=rr.TextLog.columns(text=ev_text, level=["INFO"] * len(ev_text)),
    )

    thr = response["throughput_per_hour"]
    rows = [
        ("model", response["model"]),
        ("rack L × H [m]", f"{_g(L)} × {_g(H)}"),
        ("t_horizontal = L/v_x [s] (eq 8)", _g(response["t_horizontal"])),
        ("t_vertical = H/v_z [s] (eq 8)", _g(response["t_vertical"])),
        ("T [s], Q (eq 12)", f"{_g(response['T'])}, {_g(response['Q'])}"),
        ("expected one-way E [s]", _g(response["expected_one_way"])),
        ("single command [s]", _g(response["single_command"])),
        ("dual command [s]", _g(response["dual_command"])),
        ("travel between E(TB) [s]", _g(response["travel_between"])),
        ("throughput single / dual [1/h]", f"{_g(thr['single'])} / {_g(thr['dual'])}"),
        ("FEM 9.851 single / dual [s]", f"{_g(fem['single'])} / {_g(fem['dual'])}"),
        ("load/unload time T_LU [s]", _g(tlu)),
    ]
    if jobs_out:
        rows.append(("jobs, total time [s]", f"{len(jobs_out)}, {_g(response['jobs_total_time'])}"))
    extra = (
        "The 3D view shows the rack face from the aisle (x along the aisle, z up, I/O point at "
        "the lower left). Play the `t` timeline to see the crane "
        + ("do the jobs in order." if jobs_out else "run the FEM 9.851 reference cycles.")
    )
    if not exact:
        extra += (
            "\n\nThe crane's accelerations are not in the request or the response, so the "
            "animation scales each leg to the job's travel time (the times are exact, the "
            "positions between stops approximate)."
        )
    _summary(rec, "Stacker-crane cycle times", rows, extra)


def _crane_motion(
    cycles: list[tuple[str, list[tuple[float, float]]]],
    tlu: float,
    x_axis: AxisTravel,
    z_axis: AxisTravel,
    travel_times: list[float] | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[float], list[str]]:
    """Sampled crane position through ``cycles``: times [s], x and z [m], and the events.

    ``travel_times`` (per cycle), when given, rescales each cycle's legs to that total.
    """
    steps = _crane_schedule(cycles, tlu)
    legs = sum(1 for s in steps if s[0] == "leg")
    per_leg = int(min(32, max(2, CRANE_SAMPLES // max(legs, 1))))
    nominal = {}
    for k, (kind, _, p, q, _) in enumerate(steps):
        if kind == "leg":
            nominal[k] = float(max(x_axis.time(q[0] - p[0]), z_axis.time(q[1] - p[1])))
    durations = dict(nominal)
    if travel_times is not None:
        for c, total in enumerate(travel_times):
            own = [k for k, s in enumerate(steps) if s[0] == "leg" and s[4] == c]
            planned = sum(nominal[k] for k in own)
            for k in own:
                durations[k] = nominal[k] * total / planned if planned > 0 else 0.0
    start = cycles[0][1][0] if cycles else (0.0, 0.0)
    times, xs, zs = [0.0], [float(start[0])], [float(start[1])]
    ev_t: list[float] = []
    ev_text: list[str] = []
    now = 0.0
    for k, (kind, what, p, q, _) in enumerate(steps):
        ev_t.append(now)
        if kind == "wait":
            ev_text.append(f"{what} ({_g(tlu, 4)} s)")
            now += tlu
            times.append(now)
            xs.append(p[0])
            zs.append(p[1])
            continue
        duration = durations[k]
        ev_text.append(
            f"{what} ({_g(p[0], 4)}, {_g(p[1], 4)}) → ({_g(q[0], 4)}, {_g(q[1], 4)}) m, "
            f"{_g(duration, 4)} s"
        )
        local = np.linspace(0.0, duration, per_leg)[1:]
        own = local * (nominal[k] / duration) if duration > 0 else local
        times.extend(now + local)
        xs.extend(_axis_motion(p[0], q[0] - p[0], x_axis, own))
        zs.extend(_axis_motion(p[1], q[1] - p[1], z_axis, own))
        now += duration
    ev_t.append(now)
    ev_text.append(f"done: {_g(now, 6)} s in all")
    return np.asarray(times), np.asarray(xs, float), np.asarray(zs, float), ev_t, ev_text


# ============================================================================ /plan


CRANE_AXES = ["travel", "lift", "fork"]
#: Most instants of a crane animation (a plan may have up to 10^6 samples).
CRANE_FRAMES = 2000
_CRANE_COLORS = {"mast": (200, 200, 60), "carriage": (230, 140, 40), "fork": (230, 70, 70),
                 "camera": (80, 200, 255)}  # fmt: skip


@functools.lru_cache(maxsize=1)
def _warehouse() -> Any:
    """The service's configured warehouse (the writer inherits the server's environment)."""
    from service.settings import Settings
    from service.warehouse import load_warehouse

    return load_warehouse(Settings().warehouse_file)


def _log_crane(rec: rr.RecordingStream, t: np.ndarray, position: np.ndarray) -> None:
    """The rack (static) and the crane moving along the plan by its direct kinematics (§8).

    ``position`` is (3, k): travel x, lift z, fork y. The parts' centres are affine in the axis
    positions, so four evaluations of the kinematics give them at every instant.
    """
    w = _warehouse()
    parts = w.structure()
    rec.log(
        "warehouse/rack",
        rr.Boxes3D(
            centers=[p.center for p in parts],
            half_sizes=[p.half_extents for p in parts],
            colors=[(110, 120, 140)],
        ),
        static=True,
    )
    k = position.shape[1]
    pick = np.unique(np.linspace(0, k - 1, min(k, CRANE_FRAMES)).round().astype(int))
    x, z, y = position[0, pick], position[1, pick], position[2, pick]
    base = np.array([p.center for p in w.crane_parts(0.0, 0.0, 0.0)])
    dx = np.array([p.center for p in w.crane_parts(1.0, 0.0, 0.0)]) - base
    dz = np.array([p.center for p in w.crane_parts(0.0, 1.0, 0.0)]) - base
    dy = np.array([p.center for p in w.crane_parts(0.0, 0.0, 1.0)]) - base
    times = rr.TimeColumn("t", duration=t[pick])
    for i, part in enumerate(w.crane_parts(0.0, 0.0, 0.0)):
        path = f"warehouse/crane/{part.name}"
        color = _CRANE_COLORS.get(part.name, (200, 200, 200))
        rec.log(path, rr.Boxes3D(half_sizes=[part.half_extents], colors=[color]), static=True)
        centers = base[i] + np.outer(x, dx[i]) + np.outer(z, dz[i]) + np.outer(y, dy[i])
        rec.send_columns(path, indexes=[times], columns=rr.Transform3D.columns(translation=centers))


def _plan_ends(request: dict[str, Any], response: dict[str, Any]) -> tuple[list, list]:
    """Start and goal per axis: the response's (resolved from warehouse locations too)."""
    return (
        response.get("current_position") or request["current_position"],
        response.get("target_position") or request["target_position"],
    )


def log_plan(rec: rr.RecordingStream, request: dict[str, Any], response: dict[str, Any]):
    """Position, velocity and acceleration per axis on ``t``; the compare_n family; axis space."""
    samples = response["samples"]
    t = np.asarray(samples["time"], dtype=np.float64)
    series = {q: np.asarray(samples[q], dtype=np.float64) for q in _PLAN_QUANTITIES}
    m = series["position"].shape[0]
    axes = response.get("axes")
    labels = list(axes) if axes and len(axes) == m else [f"axis {i}" for i in range(m)]
    # One entity per quantity, one scalar per axis in each row: a single chunk per plot.
    for quantity, unit in _PLAN_QUANTITIES.items():
        path = f"plan/{quantity}"
        rec.log(
            path,
            rr.SeriesLines(
                names=[f"{label} [{unit}]" for label in labels],
                colors=[_axis_color(i) for i in range(m)],
                widths=[2.0] * m,
            ),
            static=True,
        )
        _series(rec, path, t, series[quantity].reshape(m, -1).T)

    alternatives = response.get("alternatives") or []
    if alternatives:
        current = np.asarray(_plan_ends(request, response)[0], dtype=np.float64)
        target = np.asarray(_plan_ends(request, response)[1], dtype=np.float64)
        end = max(float(a["duration"]) for a in alternatives) or 1.0
        ft = np.linspace(0.0, end, FAMILY_SAMPLES)
        shown = min(m, FAMILY_AXES)
        count = len(alternatives)
        curves: dict[str, list[np.ndarray]] = {q: [] for q in _PLAN_QUANTITIES}
        names, colors = [], []
        for j, alt in enumerate(alternatives):
            pos, vel, acc = trapezoid.evaluate(
                current, target, alt["axis_durations"], float(alt["n"]), ft
            )
            name = f"n = {_g(alt['n'], 4)}" + ("" if alt.get("within_limits", True) else " (!)")
            for quantity, values in (("position", pos), ("velocity", vel), ("acceleration", acc)):
                curves[quantity].extend(values[:shown])
            names.extend(f"axis {i}, {name}" for i in range(shown))
            colors.extend(_ramp(j, count) for _ in range(shown))
        # Series k of /family/<quantity> is alternative k // shown, axis k % shown.
        for quantity, values in curves.items():
            path = f"family/{quantity}"
            rec.log(path, rr.SeriesLines(names=names, colors=colors), static=True)
            _series(rec, path, ft, np.stack(values, axis=1))

    if 2 <= m <= 3:
        p = series["position"].reshape(m, -1).T
        ends = np.array(_plan_ends(request, response), float)
        if m == 2:
            p = np.c_[p, np.zeros(len(p))]
            ends = np.c_[ends, np.zeros(2)]
        # Drawn in a frame scaled to unit size around the move's centre, so that the pre-built
        # blueprint's fixed camera frames any move.
        lo, hi = (
            np.minimum(p.min(axis=0), ends.min(axis=0)),
            np.maximum(p.max(axis=0), ends.max(axis=0)),
        )
        extent = float(np.max(hi - lo)) or 1.0
        rec.log(
            "space",
            rr.Transform3D(translation=-(lo + hi) / (2 * extent), scale=1.0 / extent),
            static=True,
        )
        order = np.argsort(t, kind="stable")
        rec.log(
            "space/path",
            rr.LineStrips3D([p[order]], colors=[(170, 170, 170)], radii=[extent * 0.004]),
            rr.Points3D(  # the two ends
                ends,
                labels=["current", "target"],
                colors=[(230, 230, 230)],
                radii=[extent * 0.012],
            ),
            static=True,
        )
        now = rr.Points3D.from_fields(colors=[(255, 60, 60)], labels=["now"], radii=[extent * 0.02])
        rec.log("space/point", now, static=True)
        rec.send_columns(
            "space/point",
            indexes=[rr.TimeColumn("t", duration=t)],
            columns=rr.Points3D.columns(positions=p),
        )

    if response.get("axes") == CRANE_AXES:
        _log_crane(rec, t, series["position"].reshape(m, -1))

    rows = [
        ("mode", response["mode"]),
        ("synchronization", response["synchronization"]),
        ("duration [s] (last arrival)", _g(response["duration"])),
        ("samples", str(len(t))),
    ]
    head = "| axis | current | target | n | arrival [s] | t1, t2 [s] | peak v | peak a |\n"
    head += "|---|---|---|---|---|---|---|---|\n"
    for i in range(m):
        t1, t2 = response["phase_times"][i]
        head += (
            f"| {i} | {_g(_plan_ends(request, response)[0][i])} "
            f"| {_g(_plan_ends(request, response)[1][i])} "
            f"| {_g(response['n'][i])} | {_g(response['axis_durations'][i])} "
            f"| {_g(t1)}, {_g(t2)} | {_g(response['peak_velocity'][i])} "
            f"| {_g(response['peak_acceleration'][i])} |\n"
        )
    extra = "## Per axis (SI units: m, m/s, m/s²)\n\n" + head
    if alternatives:
        extra += "\n## compare_n family\n\n| n | duration [s] | within limits |\n|---|---|---|\n"
        extra += "".join(
            f"| {_g(a['n'])} | {_g(a['duration'])} | {a.get('within_limits', True)} |\n"
            for a in alternatives
        )
        if m > FAMILY_AXES:
            extra += f"\nThe family plots show the first {FAMILY_AXES} of {m} axes.\n"
    _summary(rec, "n-period trajectory", rows, extra)


_PLAN_QUANTITIES = {"position": "m", "velocity": "m/s", "acceleration": "m/s²"}


# ============================================================================ /distance


def _quat_matrix(q: Sequence[float]) -> np.ndarray:
    x, y, z, w = (float(v) for v in q)
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _unit_quat(q: Sequence[float]) -> list[float]:
    v = np.asarray(q, dtype=np.float64)
    return list(v / np.linalg.norm(v))


def _circle(radius: float, z: float, count: int = CIRCLE_POINTS) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * math.pi, count, endpoint=False)
    return np.c_[radius * np.cos(a), radius * np.sin(a), np.full(count, z)]


def _sphere_directions(count: int) -> np.ndarray:
    """Nearly uniform unit vectors (Fibonacci lattice)."""
    i = np.arange(count) + 0.5
    phi = np.arccos(1.0 - 2.0 * i / count)
    theta = math.pi * (1.0 + 5.0**0.5) * i
    return np.c_[np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)]


def _local_points(shape: dict[str, Any]) -> np.ndarray:
    """Points whose convex hull is the shape (curved surfaces sampled), local frame [m]."""
    kind = shape["kind"]
    if kind == "sphere":
        return shape["radius"] * _sphere_directions(256)
    if kind == "box":
        h = np.asarray(shape["half_extents"], dtype=np.float64)
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return signs * h
    if kind == "cylinder":
        r, h = shape["radius"], shape["half_length"]
        return np.r_[_circle(r, -h), _circle(r, h)]
    if kind == "cone":
        r, h = shape["radius"], shape["half_length"]
        return np.r_[_circle(r, -h), [[0.0, 0.0, h]]]
    if kind == "capsule":
        r, h = shape["radius"], shape["half_length"]
        d = r * _sphere_directions(256)
        return np.r_[d + np.array([0.0, 0.0, -h]), d + np.array([0.0, 0.0, h])]
    if kind == "convex":
        return np.asarray(shape["vertices"], dtype=np.float64).reshape(-1, 3)
    if kind == "polygon":
        v = np.asarray(shape["vertices"], dtype=np.float64).reshape(-1, 2)
        return np.c_[v, np.zeros(len(v))]
    if kind == "circle":
        return _circle(shape["radius"], 0.0)
    raise ValueError(f"unknown shape kind {kind!r}")


def _hull_mesh(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | np.ndarray:
    """Triangles of the convex hull of ``points``: ``(vertices, normals, triangles)`` with one
    vertex per triangle corner (flat shading); a flat set gives a two-sided fan; a segment or a
    point gives the points themselves (an ``ndarray`` of shape (k, 3))."""
    pts = np.unique(np.round(points, 12), axis=0)
    if len(pts) >= 4:
        try:
            hull = ConvexHull(pts)
        except QhullError:
            hull = None
        if hull is not None:
            tri = pts[hull.simplices]  # (f, 3, 3)
            normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            flip = np.einsum("ij,ij->i", normal, hull.equations[:, :3]) < 0
            tri[flip] = tri[flip][:, ::-1]
            normal = hull.equations[:, :3]
            return _flat(tri, normal)
    if len(pts) >= 3:
        centre = pts.mean(axis=0)
        _, sv, vt = np.linalg.svd(pts - centre)
        if sv[1] > 1e-12 * max(sv[0], 1e-300):
            uv = (pts - centre) @ vt[:2].T
            try:
                ring = pts[ConvexHull(uv).vertices]
            except QhullError:
                ring = None
            if ring is not None:
                k = len(ring)
                tri = np.stack([np.repeat([centre], k, 0), ring, np.roll(ring, -1, 0)], axis=1)
                n = np.tile(vt[2], (k, 1))
                both = np.r_[tri, tri[:, ::-1]]
                return _flat(both, np.r_[n, -n])
    return pts


def _flat(tri: np.ndarray, normal: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    f = len(tri)
    vertices = tri.reshape(-1, 3)
    normals = np.repeat(normal / np.linalg.norm(normal, axis=1, keepdims=True), 3, axis=0)
    return vertices, normals, np.arange(3 * f, dtype=np.uint32).reshape(f, 3)


def _world_points(body: dict[str, Any]) -> np.ndarray:
    """Sampled points of the body in the world frame, margin included (Minkowski sum)."""
    shape = body["shape"]
    local = _local_points(shape)
    if len(local) > 64:
        with contextlib.suppress(QhullError, ValueError):
            local = local[ConvexHull(local).vertices]
    world_from_local = _quat_matrix(body.get("quat_xyzw") or (0, 0, 0, 1))
    if body.get("linear") is not None:
        world_from_local = world_from_local @ np.asarray(body["linear"], dtype=np.float64)
    pts = local @ world_from_local.T + _position(body)
    margin = float(shape.get("margin") or 0.0)
    if margin > 0:
        k = int(np.clip(40_000 // max(len(pts), 1), 26, 200))
        pts = (pts[:, None, :] + margin * _sphere_directions(k)[None, :, :]).reshape(-1, 3)
    return pts


def _position(body: dict[str, Any]) -> np.ndarray:
    p = [float(v) for v in body["position"]]
    return np.asarray(p + [0.0] * (3 - len(p)))


def _is_primitive(body: dict[str, Any]) -> bool:
    shape = body["shape"]
    margin = float(shape.get("margin") or 0.0)
    if body.get("linear") is not None:
        return False
    return shape["kind"] in ("sphere", "capsule") or (
        shape["kind"] in ("box", "cylinder") and margin == 0.0
    )


def _log_bodies(
    rec: rr.RecordingStream,
    path: str,
    bodies: Sequence[dict[str, Any]],
    labels: Sequence[str],
    color: tuple[int, ...],
) -> None:
    """Log bodies as Rerun primitives where Rerun has one, else as hull meshes, world frame.

    Entities under ``path``: ``spheres``, ``boxes``, ``capsules``, ``cylinders`` (batched, one
    instance per body), ``meshes`` (all mesh bodies in one mesh) and ``degenerate`` (a hull of a
    segment or a point), plus ``labels`` (a point at each body's position).
    """
    show = len(bodies) <= MAX_LABELS
    groups: dict[str, list[int]] = {}
    for i, body in enumerate(bodies):
        kind = body["shape"]["kind"] if _is_primitive(body) else "mesh"
        groups.setdefault(kind, []).append(i)
    fill = rr.components.FillMode.Solid
    rgba = [(*color[:3], 255)]
    for kind, idx in groups.items():
        sel = [bodies[i] for i in idx]
        centres = np.array([_position(b) for b in sel]).reshape(-1, 3)
        quats = [_unit_quat(b.get("quat_xyzw") or (0, 0, 0, 1)) for b in sel]
        margin = np.array([float(b["shape"].get("margin") or 0.0) for b in sel])
        if kind == "sphere":
            radius = np.array([b["shape"]["radius"] for b in sel]) + margin
            rec.log(
                f"{path}/spheres",
                rr.Ellipsoids3D(
                    half_sizes=np.repeat(radius[:, None], 3, axis=1),
                    centers=centres,
                    quaternions=quats,
                    colors=rgba,
                    fill_mode=fill,
                ),
                static=True,
            )
        elif kind == "box":
            rec.log(
                f"{path}/boxes",
                rr.Boxes3D(
                    half_sizes=[b["shape"]["half_extents"] for b in sel],
                    centers=centres,
                    quaternions=quats,
                    colors=rgba,
                    fill_mode=fill,
                ),
                static=True,
            )
        elif kind == "capsule":
            # Rerun's capsule starts at its origin and extends along +z: shift by -half_length.
            half = np.array([b["shape"]["half_length"] for b in sel])
            axis = np.array([_quat_matrix(b.get("quat_xyzw") or (0, 0, 0, 1))[:, 2] for b in sel])
            rec.log(
                f"{path}/capsules",
                rr.Capsules3D(
                    lengths=2.0 * half,
                    radii=np.array([b["shape"]["radius"] for b in sel]) + margin,
                    translations=centres - half[:, None] * axis.reshape(-1, 3),
                    quaternions=quats,
                    colors=rgba,
                    fill_mode=fill,
                ),
                static=True,
            )
        elif kind == "cylinder":
            rec.log(
                f"{path}/cylinders",
                rr.Cylinders3D(
                    lengths=[2.0 * b["shape"]["half_length"] for b in sel],
                    radii=[b["shape"]["radius"] for b in sel],
                    centers=centres,
                    quaternions=quats,
                    colors=rgba,
                    fill_mode=fill,
                ),
                static=True,
            )
        else:
            _log_meshes(rec, path, sel, color)
    if not any(labels):
        return
    rec.log(
        f"{path}/labels",
        rr.Points3D(
            np.array([_position(b) for b in bodies]).reshape(-1, 3),
            labels=list(labels),
            show_labels=show,
            radii=[0.0],
            colors=[(*color[:3], 255)],
        ),
        static=True,
    )


def _log_meshes(
    rec: rr.RecordingStream, path: str, bodies: Sequence[dict[str, Any]], color: tuple[int, ...]
) -> None:
    verts, norms, tris, loose = [], [], [], []
    offset = 0
    for body in bodies:
        mesh = _hull_mesh(_world_points(body))
        if isinstance(mesh, np.ndarray):
            loose.append(mesh)
            continue
        v, n, t = mesh
        verts.append(v)
        norms.append(n)
        tris.append(t + offset)
        offset += len(v)
    if verts:
        rec.log(
            f"{path}/meshes",
            rr.Mesh3D(
                vertex_positions=np.concatenate(verts),
                vertex_normals=np.concatenate(norms),
                triangle_indices=np.concatenate(tris),
                albedo_factor=(*color[:3], 255),
            ),
            static=True,
        )
    if loose:
        rec.log(
            f"{path}/degenerate",
            rr.LineStrips3D([p for p in loose if len(p) > 1], colors=[color[:3]]),
            static=True,
        )
        rec.log(
            f"{path}/degenerate_points",
            rr.Points3D(np.concatenate(loose), colors=[color[:3]]),
            static=True,
        )


def _shape_label(name: str, body: dict[str, Any]) -> str:
    return f"{name}: {body['shape']['kind']}"


def _log_witnesses(rec: rr.RecordingStream, path: str, result: dict[str, Any], scale: float):
    wa, wb = result["witness_a"], result["witness_b"]
    d = float(result["distance"])
    rec.log(
        f"{path}/witnesses",
        rr.Points3D(
            [wa, wb],
            labels=["witness a", "witness b"],
            colors=list(_WITNESS_COLORS),
            radii=[scale * 0.012],
        ),
        static=True,
    )
    label = (
        f"distance {_g(d)} m"
        if not result["colliding"]
        else f"colliding, depth {_g(result['penetration_depth'])} m"
    )
    rec.log(
        f"{path}/segment",
        rr.LineStrips3D([[wa, wb]], colors=[_SEGMENT_COLOR], radii=[scale * 0.004], labels=[label]),
        static=True,
    )
    depth = float(result.get("penetration_depth") or 0.0)
    if result["colliding"] and depth > 0:
        rec.log(
            f"{path}/penetration",
            rr.Arrows3D(
                origins=[wa],
                vectors=[list(depth * np.asarray(result["normal"], dtype=np.float64))],
                colors=[(200, 0, 200)],
                labels=[f"normal × depth {_g(depth)} m"],
            ),
            static=True,
        )


def _scale(bodies: Sequence[dict[str, Any]]) -> float:
    """[m] a size of the scene, for point and line radii."""
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for body in bodies:
        p = _position(body)
        lo, hi = np.minimum(lo, p), np.maximum(hi, p)
        extent = _extent(body["shape"])
        lo, hi = np.minimum(lo, p - extent), np.maximum(hi, p + extent)
    return float(max(np.max(hi - lo), 1e-6))


def _extent(shape: dict[str, Any]) -> float:
    kind = shape["kind"]
    m = float(shape.get("margin") or 0.0)
    if kind in ("sphere", "circle"):
        return shape["radius"] + m
    if kind == "box":
        return float(np.linalg.norm(shape["half_extents"])) + m
    if kind in ("cylinder", "cone", "capsule"):
        return shape["radius"] + shape["half_length"] + m
    v = np.asarray(shape["vertices"], dtype=np.float64)
    return float(np.max(np.linalg.norm(v, axis=1))) + m


def log_distance(rec: rr.RecordingStream, request: dict[str, Any], response: dict[str, Any]):
    """Bodies as 3D shapes, the witness points and the segment between them, the distance."""
    a = request["a"]
    if request.get("b") is not None:
        b = request["b"]
        scale = _scale([a, b])
        _log_bodies(rec, "distance/a", [a], [_shape_label("a", a)], _A_COLOR)
        _log_bodies(rec, "distance/b", [b], [_shape_label("b", b)], _B_COLOR)
        _log_witnesses(rec, "distance", response, scale)
        rows = [
            ("distance [m]", _g(response["distance"], 9)),
            ("colliding", str(response["colliding"])),
            ("penetration depth [m]", _g(response["penetration_depth"], 9)),
            ("witness a [m]", _vec(response["witness_a"])),
            ("witness b [m]", _vec(response["witness_b"])),
            ("normal a→b", _vec(response["normal"])),
            ("iterations, status", f"{response['iterations']}, {response['status']}"),
        ]
        _summary(rec, f"Distance: {a['shape']['kind']} vs {b['shape']['kind']}", rows)
        return

    obstacles = request["obstacles"]
    results = response["results"]
    nearest = int(response["nearest"])
    scale = _scale([a, *obstacles])
    by_index = {int(r["index"]): r for r in results}
    _log_bodies(rec, "distance/a", [a], [_shape_label("a", a)], _A_COLOR)
    labels = [
        f"#{i} {o['shape']['kind']}"
        + (f": {_g(by_index[i]['distance'], 4)} m" if i in by_index else "")
        + (" (nearest)" if i == nearest else "")
        for i, o in enumerate(obstacles)
    ]
    _log_bodies(rec, "distance/obstacles", obstacles, labels, _OBSTACLE_COLOR)
    _log_bodies(rec, "distance/nearest", [obstacles[nearest]], [""], _B_COLOR)
    others = [r for r in results if int(r["index"]) != nearest]
    if others:
        rec.log(
            "distance/all_segments",
            rr.LineStrips3D(
                [[r["witness_a"], r["witness_b"]] for r in others],
                colors=[(120, 120, 120)],
                radii=[scale * 0.0015],
            ),
            static=True,
        )
    if nearest in by_index:
        _log_witnesses(rec, "distance", by_index[nearest], scale)
    rows = [
        ("obstacles", str(len(obstacles))),
        ("nearest (index)", str(nearest)),
        ("min distance [m]", _g(response["min_distance"], 9)),
        ("listed results", str(len(results))),
        ("max_distance [m]", str(request.get("max_distance"))),
    ]
    closest = sorted(results, key=lambda r: (r["distance"], -r["penetration_depth"]))[:20]
    extra = "## Closest listed obstacles\n\n| index | kind | distance [m] | colliding | status |\n"
    extra += "|---|---|---|---|---|\n" + "".join(
        f"| {r['index']} | {obstacles[int(r['index'])]['shape']['kind']} | {_g(r['distance'])} "
        f"| {r['colliding']} | {r['status']} |\n"
        for r in closest
    )
    _summary(rec, f"Distance: {a['shape']['kind']} vs a scene of {len(obstacles)}", rows, extra)


def _maybe(x: float | None) -> str:
    return "none" if x is None else _g(float(x))


def _vec(v: Sequence[float]) -> str:
    return "(" + ", ".join(_g(float(x)) for x in v) + ")"


# ============================================================================ /simulate


def log_simulate(rec: rr.RecordingStream, request: dict[str, Any], response: dict[str, Any]):
    """The body moving along its path on ``t``, the obstacles, the goal and the contacts."""
    body = request["body"]
    obstacles = request.get("obstacles") or []
    path = response["path"]
    t = np.asarray(path["time"], dtype=np.float64)
    p = np.asarray(path["position"], dtype=np.float64).reshape(-1, 3)
    goal = [float(v) for v in request["goal"]] + [0.0] * (3 - len(request["goal"]))
    scale = _scale([body, *obstacles]) if obstacles else _scale([body])

    # The moving body: its shape in its own frame, placed by a translation per sample.
    local = {**body, "position": [0.0, 0.0, 0.0]}
    _log_bodies(rec, "sim/body", [local], ["body"], _A_COLOR)
    rec.send_columns(
        "sim/body",
        indexes=[rr.TimeColumn("t", duration=t)],
        columns=rr.Transform3D.columns(translation=p),
    )
    fixed = [i for i, o in enumerate(obstacles) if not o.get("pushable")]
    pushable = [i for i, o in enumerate(obstacles) if o.get("pushable")]
    if fixed:
        _log_bodies(
            rec, "sim/fixed", [obstacles[i] for i in fixed], [f"#{i}" for i in fixed],
            _OBSTACLE_COLOR,
        )  # fmt: skip
    if pushable:
        # Where the pushed obstacles started and where they ended (the response has no
        # intermediate positions).
        _log_bodies(
            rec, "sim/pushable_start", [obstacles[i] for i in pushable],
            [f"#{i} start" for i in pushable], (120, 170, 120),
        )  # fmt: skip
        ends = response.get("obstacle_positions") or []
        moved = [{**obstacles[i], "position": list(ends[i])} for i in pushable if i < len(ends)]
        _log_bodies(
            rec, "sim/pushable_end", moved, [f"#{i} end" for i in pushable], _B_COLOR
        )  # fmt: skip
    rec.log(
        "sim/path",
        rr.LineStrips3D([p], colors=[(230, 200, 0)], radii=[scale * 0.003]),
        rr.Points3D([p[0], goal], labels=["start", "goal"], colors=[(230, 230, 230)]),
        static=True,
    )
    contacts = response.get("contacts") or []
    if contacts:
        points = [c["point"] for c in contacts]
        rec.log(
            "sim/contacts",
            rr.Points3D(
                points,
                labels=[f"contact #{c['obstacle']} at {_g(c['time'], 4)} s" for c in contacts],
                show_labels=len(contacts) <= MAX_LABELS,
                colors=[(220, 30, 30)],
                radii=[scale * 0.008],
            ),
            rr.Arrows3D(
                origins=points,
                vectors=[list(scale * 0.1 * np.asarray(c["normal"], float)) for c in contacts],
                colors=[(200, 0, 200)],
            ),
            static=True,
        )
        rec.send_columns(
            "sim/events",
            indexes=[rr.TimeColumn("t", duration=np.asarray([c["time"] for c in contacts]))],
            columns=rr.TextLog.columns(
                text=[f"contact with obstacle #{c['obstacle']}" for c in contacts],
                level=["INFO"] * len(contacts),
            ),
        )
    rows = [
        ("reached", str(response["reached"])),
        ("reason", response["reason"]),
        ("blocking obstacle", str(response.get("blocking_obstacle"))),
        ("detour side", str(response.get("detour_side"))),
        ("duration [s]", _g(response["duration"])),
        ("distance travelled [m]", _g(response["distance_travelled"])),
        ("min clearance [m]", _maybe(response.get("min_clearance"))),
        ("contacts", str(len(contacts))),
        ("samples, time step [s]", f"{len(t)}, {_g(response['time_step'])}"),
    ]
    _summary(
        rec,
        f"Guarded motion ({request.get('on_contact', 'slide')})",
        rows,
        "Play the `t` timeline to see the body (blue) move; fixed obstacles are grey, pushable "
        "ones green where they started and orange where they ended.",
    )


# ============================================================================ blueprints

LOGGERS: dict[str, Callable[[rr.RecordingStream, dict[str, Any], dict[str, Any]], None]] = {
    "cycle-time": log_cycle_time,
    "plan": log_plan,
    "distance": log_distance,
    "simulate": log_simulate,
}


#: The blueprint and selection panels start collapsed: the views get the room.
_PANELS = (rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"))
#: Time-series plots show the whole motion, not a window around the time cursor.
_WHOLE_TIME = rrb.archetypes.TimeAxis(
    view_range=rrb.TimeRange(
        start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite()
    )
)


def _documents(*first: rrb.View) -> rrb.Tabs:
    return rrb.Tabs(
        *first,
        rrb.TextDocumentView(origin="/summary", name="Summary"),
        rrb.TextDocumentView(origin="/request", name="Request"),
        rrb.TextDocumentView(origin="/response", name="Response"),
    )


def _blueprint_cycle_time(jobs: bool) -> rrb.Blueprint:
    right: list[Any] = [_documents(), rrb.TextLogView(origin="/crane/events", name="Crane events")]
    if jobs:
        right.append(rrb.BarChartView(origin="/jobs/cycle_time", name="Job cycle times [s]"))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(
                    origin="/",
                    contents="/rack/**",
                    name="Rack face (x along the aisle, z up; I/O at 0, 0)",
                    eye_controls=rrb.EyeControls3D(
                        position=[0.0, -0.9, 0.03], look_target=[0.0, 0.0, 0.0], eye_up=[0, 0, 1]
                    ),
                    line_grid=rrb.LineGrid3D(visible=False),  # edge-on, it would cut the face
                ),
                rrb.TimeSeriesView(
                    origin="/crane", name="Crane position [m] over t", axis_x=_WHOLE_TIME
                ),
                row_shares=[3, 2],
            ),
            rrb.Vertical(*right),
            column_shares=[3, 2],
        ),
        *_PANELS,
        rrb.TimePanel(timeline="t"),
    )


def _blueprint_plan(family: bool, space: bool, crane: bool = False) -> rrb.Blueprint:
    right: list[Any] = [_documents()]
    if crane:
        right.append(
            rrb.Spatial3DView(
                origin="/warehouse", name="Crane in the rack (play t)",
                line_grid=rrb.LineGrid3D(visible=False),
            )
        )  # fmt: skip
    if family:
        right.append(
            rrb.Tabs(
                *(
                    rrb.TimeSeriesView(origin=f"/family/{q}", name=f"compare_n: {q} [{u}]")
                    for q, u in _PLAN_QUANTITIES.items()
                )
            )
        )
    if space:
        right.append(
            rrb.Spatial3DView(
                origin="/",
                contents="/space/**",
                name="Path in axis space (axis 0 → x, 1 → y, 2 → z)",
                eye_controls=rrb.EyeControls3D(
                    position=[0.3, -0.55, 0.38], look_target=[0, 0, 0], eye_up=[0, 0, 1]
                ),
                line_grid=rrb.LineGrid3D(visible=False),
            )
        )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                *(
                    rrb.TimeSeriesView(
                        origin=f"/plan/{q}", name=f"{q.capitalize()} [{u}]", axis_x=_WHOLE_TIME
                    )
                    for q, u in _PLAN_QUANTITIES.items()
                )
            ),
            rrb.Vertical(*right),
            column_shares=[3, 2],
        ),
        *_PANELS,
        rrb.TimePanel(timeline="t"),
    )


def _blueprint_distance() -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/distance", name="Bodies, witness points, distance"),
            _documents(),
            column_shares=[3, 1],
        ),
        *_PANELS,
        rrb.TimePanel(state="collapsed"),
    )


def _blueprint_simulate() -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/sim", name="Body, obstacles, path, contacts"),
            rrb.Vertical(_documents(), rrb.TextLogView(origin="/sim/events", name="Contacts")),
            column_shares=[3, 1],
        ),
        *_PANELS,
        rrb.TimePanel(timeline="t"),
    )


def _blueprint_other() -> rrb.Blueprint:
    return rrb.Blueprint(_documents(rrb.TextDocumentView(origin="/error", name="Error")))


_BLUEPRINTS: dict[str, Callable[[], rrb.Blueprint]] = {
    "cycle-time": lambda: _blueprint_cycle_time(jobs=False),
    "cycle-time+jobs": lambda: _blueprint_cycle_time(jobs=True),
    "plan": lambda: _blueprint_plan(family=False, space=False),
    "plan+family": lambda: _blueprint_plan(family=True, space=False),
    "plan+space": lambda: _blueprint_plan(family=False, space=True),
    "plan+family+space": lambda: _blueprint_plan(family=True, space=True),
    "plan+crane": lambda: _blueprint_plan(family=False, space=False, crane=True),
    "plan+family+crane": lambda: _blueprint_plan(family=True, space=False, crane=True),
    "distance": _blueprint_distance,
    "simulate": _blueprint_simulate,
    "other": _blueprint_other,
}


class _Layout:
    """A pre-built blueprint: its chunks, decoded once, and the blueprint stream they go through.

    Per recording, the chunks are sent through the layout's one blueprint stream into a fresh
    in-memory sink, and its messages are then handed to the recording (``send_blueprint``
    binding). Logging the ``.rbl`` bytes with ``log_file_from_contents`` instead decoded the
    whole file again for every recording: this saves about 0.8 ms of the blueprint's ~2.7 ms
    in a ``/plan`` recording (rerun-sdk 0.41, in-process); the rest is encoding its 27 small
    chunks. ``rr.send_blueprint`` would build a new blueprint stream each time (two threads and
    ~0.5 MiB never freed, per recording). The recordings of one writer process share the
    blueprint's store id: the viewer takes them as the one blueprint of the app, which it is.
    """

    def __init__(self, blueprint: rrb.Blueprint) -> None:
        fd, tmp = tempfile.mkstemp(suffix=".rbl", prefix="asrs-blueprint-")
        os.close(fd)
        try:
            blueprint.save(APP_ID, tmp)
            reader = RrdReader(tmp)
            (store,) = reader.blueprints()
            self.chunks = list(reader.stream(store=store))
        finally:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        self.stream = rr.RecordingStream._from_native(
            rr.bindings.new_blueprint(
                application_id=APP_ID,
                make_default=False,
                make_thread_default=False,
                default_enabled=True,
            )
        )

    def send(self, rec: rr.RecordingStream) -> None:
        storage = rr.bindings.memory_recording(self.stream.to_native())
        rr.send_chunks(self.chunks, recording=self.stream)
        rr.bindings.send_blueprint(storage, True, True, recording=rec.to_native())


_LAYOUTS: dict[str, _Layout] = {}


def blueprint_key(endpoint: str, request: dict[str, Any], response: dict[str, Any]) -> str:
    """Which pre-built layout fits this recording."""
    if endpoint == "cycle-time":
        return "cycle-time+jobs" if response.get("jobs") else "cycle-time"
    if endpoint == "plan":
        m = len(response.get("n") or ())
        key = "plan"
        if response.get("alternatives"):
            key += "+family"
        if response.get("axes") == CRANE_AXES:
            key += "+crane"
        elif 2 <= m <= 3:
            key += "+space"
        return key
    if endpoint in ("distance", "simulate"):
        return endpoint
    return "other"


def _send_blueprint(rec: rr.RecordingStream, key: str) -> None:
    """Embed the layout ``key`` in ``rec``, made active and default (writer thread only)."""
    layout = _LAYOUTS.get(key)
    if layout is None:
        layout = _LAYOUTS[key] = _Layout(_BLUEPRINTS[key]())
    layout.send(rec)


# ============================================================================ the worker's API


@dataclass(frozen=True)
class RenderContext:
    """What a drawing needs besides the request: the service's configured warehouse."""

    warehouse: Any


@dataclass(frozen=True)
class RenderJob:
    """One row to draw: ids, time, and the bodies as their validated wire models."""

    id: str
    endpoint: str
    created_ns: int
    request: Any
    response: Any


@dataclass(frozen=True)
class Rendered:
    """A drawn recording: the complete ``.rrd`` and the drawing's error, if it raised."""

    rrd: bytes
    visuals_error: str | None


class Renderer:
    """Draws recordings; owns Rerun for the one thread that calls it."""

    def __init__(self, context: RenderContext) -> None:
        self.context = context

    def render(self, job: RenderJob) -> Rendered:
        rrd, error = render(
            job.endpoint,
            job.id,
            job.created_ns,
            job.request.model_dump(mode="json", exclude_defaults=True),
            job.response.model_dump(mode="json"),
        )
        return Rendered(rrd, error)

    def render_many(self, jobs: Sequence[RenderJob]) -> list[Rendered]:
        return [self.render(j) for j in jobs]

    def close(self) -> None:
        cleanup()
