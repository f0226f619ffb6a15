"""The blueprints: which views a recording opens on, encoded once per layout.

Each layout is a ``rrb.Blueprint`` saved once per renderer to a stream of its own
(``Blueprint.save``) and kept as bytes; :func:`service.recording.render.rrd.join` puts those
bytes in every recording of that layout. Encoding the blueprint's ~27 small chunks and their
manifest in each recording was ~2 ms of a ``/plan`` recording's ~6.5 ms (rerun-sdk 0.41);
``rr.send_blueprint`` per recording also leaked two threads and ~0.5 MiB each.

The blueprint is active and the default of the application: the viewer opens the recording on
it. Recordings of one renderer share each layout's blueprint store id (the viewer takes them as
the app's one blueprint, which they are).
"""

from __future__ import annotations

import functools
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rerun as rr
import rerun.blueprint as rrb

from service.recording.render import cycle_analytics, palette, rrd
from service.recording.render.writer import APP_ID

#: The crane's axis names in a /plan response (``axes``) when its axes were planned.
CRANE_AXES = ["travel", "lift", "fork"]
#: The documents-only layout: an endpoint without a drawing, or whose drawing failed.
DOCUMENTS = "documents"
PLAN_QUANTITIES = {"position": "m", "velocity": "m/s", "acceleration": "m/s²"}
JERK_UNIT = "m/s³"


def plan_quantities(jerk: bool) -> dict[str, str]:
    """The plotted quantities of a /plan and their units (jerk with ``max_jerk``)."""
    return {**PLAN_QUANTITIES, "jerk": JERK_UNIT} if jerk else PLAN_QUANTITIES


#: What every /plan curve entity shares, as the plots' defaults (not logged per recording):
#: no aggregation (the viewer averages the points within a pixel otherwise, and the instants
#: 1 ns apart at a step became one, drawn as a ramp), round markers at the samples.
CURVE_DEFAULTS = [
    rr.SeriesLines.from_fields(aggregation_policy="off"),
    rr.SeriesPoints.from_fields(markers="circle"),
]
#: The point moving along the path in axis space: red, of a fixed size on screen.
SPACE_POINT = rr.Points3D.from_fields(colors=[palette.NOW], radii=[-7.0])

#: The blueprint and selection panels start collapsed: the views get the room.
_PANELS = (rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"))
#: Time-series plots show the whole motion, not a window around the time cursor.
_WHOLE_TIME = rrb.archetypes.TimeAxis(
    view_range=rrb.TimeRange(
        start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite()
    )
)


def key(endpoint: str, response: Any, request: Any = None) -> str:
    """Which layout fits the recording of ``response`` (a validated response model) to
    ``request`` (a planar /simulate is drawn in 2D: its plane is the request's)."""
    if endpoint == "cycle-time":
        analytics = cycle_analytics.shows(response)
        return "cycle-time" + "+jobs" * bool(response.jobs) + "+analytics" * analytics
    if endpoint == "plan":
        where = ""
        if response.axes == CRANE_AXES:
            where = "crane"
        elif 2 <= len(response.axis_durations) <= 3:
            where = "space"
        kind = "jerk" if response.samples.jerk is not None else ""
        kind = kind or ("phases" if response.phases is not None else "")
        sweep = response.sweep is not None
        return _plan_key(kind, bool(response.alternatives), where, sweep)
    if endpoint == "simulate" and getattr(request, "plane", None):
        return f"simulate+{request.plane}"
    if endpoint in ("distance", "simulate"):
        return endpoint
    return DOCUMENTS


def _plan_key(kind: str, family: bool, where: str, sweep: bool = False) -> str:
    """``plan[+phases|+jerk][+family][+space|+crane][+sweep]``: the plots of a /plan (a
    state-to-state plan's phase lanes, and a jerk plot with them), the views beside them, and
    a sweep's scene and clearance plot."""
    return (
        "plan"
        + (f"+{kind}" if kind else "")
        + "+family" * family
        + (f"+{where}" if where else "")
        + "+sweep" * sweep
    )


def names() -> tuple[str, ...]:
    """Every layout :func:`key` can choose."""
    return tuple(_BLUEPRINTS)


def encode(name: str) -> rrd.Stream:
    """The layout ``name`` as a complete stream of its own (its blueprint store only)."""
    with tempfile.TemporaryDirectory(prefix="asrs-layout-") as tmp:
        path = Path(tmp) / "layout.rbl"
        _BLUEPRINTS[name]().save(APP_ID, path)
        return rrd.Stream.parse(path.read_bytes())


def _documents(*first: rrb.View) -> rrb.Tabs:
    return rrb.Tabs(
        *first,
        rrb.TextDocumentView(origin="/summary", name="Summary"),
        rrb.TextDocumentView(origin="/request", name="Request"),
        rrb.TextDocumentView(origin="/response", name="Response"),
    )


def _cycle_time(jobs: bool, analytics: bool = False) -> rrb.Blueprint:
    """Left: the rack face (2D, fitted to its panel) over the crane's x and z; right: the
    documents, the crane's events, the job bars and the planner's charts (the cycle-time
    distribution, the response curve) in tabs."""
    right: list[Any] = [_documents(), rrb.TextLogView(origin="/crane/events", name="Crane events")]
    shares = [5.0, 2.5]
    bars = rrb.Spatial2DView(origin="/jobs", name="Job cycle times [s]")
    if analytics:  # the charts in tabs (the jobs' bars first), the Summary's rows more
        charts = [
            rrb.Spatial2DView(
                origin="/analytics/distribution",
                name="Single-command cycle time: share of requests per bin, percentiles",
            ),
            rrb.Spatial2DView(
                origin="/analytics/queue", name="Mean response [s] against arrival rate [1/h]"
            ),
        ]
        right.append(rrb.Tabs(*([bars] if jobs else []), *charts))
        shares = [6.5, 1.5, 4.0]
    elif jobs:
        right.append(bars)
        shares.append(3.5)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(
                    origin="/rack",
                    name="Rack face from the aisle (x →, z ↑), bays and levels or metres on "
                    "the top and right edges; crane red (play t)",
                ),
                rrb.TimeSeriesView(
                    origin="/crane", name="Crane position [m] over t", axis_x=_WHOLE_TIME
                ),
                row_shares=[3, 2],
            ),
            rrb.Vertical(*right, row_shares=shares),
            column_shares=[3, 2],
        ),
        *_PANELS,
        rrb.TimePanel(timeline="t", state="collapsed"),
    )


def _plan(kind: str, family: bool, where: str, sweep: bool = False) -> rrb.Blueprint:
    """Left: one plot per quantity, the clearance of a sweep and the phase lanes; right: the
    documents, then the crane, the family and the axis space, a sweep's scene first in a tab
    beside them. The Summary gets the largest share on the right: it holds the per-axis table
    without scrolling."""
    right: list[Any] = [_documents()]
    shares = [6.0]
    if where == "crane":
        right.append(
            rrb.Spatial3DView(
                origin="/warehouse",
                name="Crane (play t): mast yellow, carriage orange, fork red, camera cyan",
                line_grid=rrb.LineGrid3D(visible=False),
                # Following the carriage, the eye keeps the offset position - look_target
                # from it (checked with the viewer): ahead of the crane, on the aisle's right
                # side, above it, so that the camera (on the carriage's +x face), the fork and
                # the left rack it reaches into face the eye.
                eye_controls=rrb.EyeControls3D(
                    position=[5.5, -2.8, 3.3],
                    look_target=[0.0, 0.0, 0.0],
                    eye_up=[0, 0, 1],
                    tracking_entity="/warehouse/crane/carriage",
                ),
            )
        )
        shares = [7.0, 5.0]
    space = rrb.Spatial3DView(
        origin="/space",
        name="Path in axis space (axis 0 → x, 1 → y, 2 → z)",
        eye_controls=rrb.EyeControls3D(eye_up=[0, 0, 1]),
        overrides={"/space/point": SPACE_POINT},
        line_grid=rrb.LineGrid3D(visible=False),
    )
    if family:  # the family's plots, the axis space as one more tab: the Summary keeps room
        family_tabs: list[Any] = [
            rrb.TimeSeriesView(origin=f"/family/{q}", name=f"compare_n: {q} [{u}]")
            for q, u in PLAN_QUANTITIES.items()
        ]
        right.append(rrb.Tabs(*family_tabs, *([space] if where == "space" else [])))
        shares.append(4.0)
    elif where == "space":
        right.append(space)
        shares.append(3.0)
    if sweep:  # the scene first, with the crane or the axis space as a tab beside it
        scene = rrb.Spatial3DView(
            origin="/sweep",
            name="Sweep (play t): body blue, obstacles grey, the one it meets orange, "
            "first contact red",
            line_grid=rrb.LineGrid3D(visible=False),
        )
        if len(right) > 1:
            right[-1] = rrb.Tabs(scene, right[-1])
            shares[-1] = max(shares[-1], 5.0)
        else:
            right.append(scene)
            shares.append(5.0)
    plots: list[Any] = [
        rrb.TimeSeriesView(
            origin=f"/plan/{q}",
            name=f"{q.capitalize()} [{u}]",
            axis_x=_WHOLE_TIME,
            defaults=CURVE_DEFAULTS,
        )
        for q, u in plan_quantities(kind == "jerk").items()
    ]
    plot_shares = [3.0] * len(plots)
    if sweep:
        plots.append(
            rrb.TimeSeriesView(
                origin="/plan/clearance",
                name="Clearance to the nearest obstacle [m]",
                axis_x=_WHOLE_TIME,
            )
        )
        plot_shares.append(3.0)
    if kind:
        plots.append(
            rrb.StateTimelineView(origin="/phases", name="Phases per axis", time_view=_WHOLE_TIME)
        )
        plot_shares.append(2.2)
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(*plots, row_shares=plot_shares),
            rrb.Vertical(*right, row_shares=shares),
            column_shares=[3, 2],
        ),
        *_PANELS,
        rrb.TimePanel(timeline="t", state="collapsed"),
    )


def _distance() -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/distance", name="Bodies, witness points, distance"),
            _documents(),
            column_shares=[3, 1],
        ),
        *_PANELS,
        rrb.TimePanel(state="collapsed"),
    )


def _simulate(plane: str | None = None) -> rrb.Blueprint:
    """The scene (3D, or for a planar request 2D seen along the locked axis) beside the
    documents and the contacts."""
    if plane is None:
        scene: Any = rrb.Spatial3DView(origin="/sim", name="Body, obstacles, path, contacts")
    else:
        a, b = sim2d_axes(plane)
        along = ({"x", "y", "z"} - {a, b}).pop()
        scene = rrb.Spatial2DView(
            origin="/sim2d", name=f"Seen along {along} (play t): {a} →, {b} ↑; contacts red"
        )
    return rrb.Blueprint(
        rrb.Horizontal(
            scene,
            rrb.Vertical(
                _documents(),
                rrb.TextLogView(origin="/sim/events", name="Contacts"),
                row_shares=[3, 1],
            ),
            column_shares=[3, 1],
        ),
        *_PANELS,
        rrb.TimePanel(timeline="t", state="collapsed"),
    )


def sim2d_axes(plane: str) -> tuple[str, str]:
    """The two free axes of ``plane`` ("xy" → x, y), as the 2D view shows them."""
    return plane[0], plane[1]


def _documents_only() -> rrb.Blueprint:
    return rrb.Blueprint(_documents(rrb.TextDocumentView(origin="/error", name="Error")))


_BLUEPRINTS: dict[str, Callable[[], rrb.Blueprint]] = {
    **{
        "cycle-time" + "+jobs" * jobs + "+analytics" * analytics: functools.partial(
            _cycle_time, jobs, analytics
        )
        for jobs in (False, True)
        for analytics in (False, True)
    },
    **{
        _plan_key(kind, family, where, sweep): functools.partial(_plan, kind, family, where, sweep)
        for kind in ("", "phases", "jerk")
        for family in (False, True)
        for where in ("", "space", "crane")
        for sweep in (False, True)
        if not (kind and family)  # compare_n is the n-period family's, phases are not
    },
    "distance": _distance,
    "simulate": _simulate,
    **{f"simulate+{p}": functools.partial(_simulate, p) for p in ("xy", "xz", "yz")},
    DOCUMENTS: _documents_only,
}
