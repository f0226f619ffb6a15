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

import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rerun.blueprint as rrb

from service.recording.render import rrd
from service.recording.render.writer import APP_ID

#: The crane's axis names in a /plan response (``axes``) when its axes were planned.
CRANE_AXES = ["travel", "lift", "fork"]
#: The documents-only layout: an endpoint without a drawing, or whose drawing failed.
DOCUMENTS = "documents"
PLAN_QUANTITIES = {"position": "m", "velocity": "m/s", "acceleration": "m/s²"}

#: The blueprint and selection panels start collapsed: the views get the room.
_PANELS = (rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"))
#: Time-series plots show the whole motion, not a window around the time cursor.
_WHOLE_TIME = rrb.archetypes.TimeAxis(
    view_range=rrb.TimeRange(
        start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite()
    )
)


def key(endpoint: str, response: Any) -> str:
    """Which layout fits the recording of ``response`` (a validated response model)."""
    if endpoint == "cycle-time":
        return "cycle-time+jobs" if response.jobs else "cycle-time"
    if endpoint == "plan":
        name = "plan"
        if response.alternatives:
            name += "+family"
        if response.axes == CRANE_AXES:
            name += "+crane"
        elif 2 <= len(response.n) <= 3:
            name += "+space"
        return name
    if endpoint in ("distance", "simulate"):
        return endpoint
    return DOCUMENTS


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


def _cycle_time(jobs: bool) -> rrb.Blueprint:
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


def _plan(family: bool, space: bool, crane: bool = False) -> rrb.Blueprint:
    right: list[Any] = [_documents()]
    if crane:
        right.append(
            rrb.Spatial3DView(
                origin="/warehouse",
                name="Crane in the rack (play t)",
                line_grid=rrb.LineGrid3D(visible=False),
            )
        )
    if family:
        right.append(
            rrb.Tabs(
                *(
                    rrb.TimeSeriesView(origin=f"/family/{q}", name=f"compare_n: {q} [{u}]")
                    for q, u in PLAN_QUANTITIES.items()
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
                    for q, u in PLAN_QUANTITIES.items()
                )
            ),
            rrb.Vertical(*right),
            column_shares=[3, 2],
        ),
        *_PANELS,
        rrb.TimePanel(timeline="t"),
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


def _simulate() -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/sim", name="Body, obstacles, path, contacts"),
            rrb.Vertical(_documents(), rrb.TextLogView(origin="/sim/events", name="Contacts")),
            column_shares=[3, 1],
        ),
        *_PANELS,
        rrb.TimePanel(timeline="t"),
    )


def _documents_only() -> rrb.Blueprint:
    return rrb.Blueprint(_documents(rrb.TextDocumentView(origin="/error", name="Error")))


_BLUEPRINTS: dict[str, Callable[[], rrb.Blueprint]] = {
    "cycle-time": lambda: _cycle_time(jobs=False),
    "cycle-time+jobs": lambda: _cycle_time(jobs=True),
    "plan": lambda: _plan(family=False, space=False),
    "plan+family": lambda: _plan(family=True, space=False),
    "plan+space": lambda: _plan(family=False, space=True),
    "plan+family+space": lambda: _plan(family=True, space=True),
    "plan+crane": lambda: _plan(family=False, space=False, crane=True),
    "plan+family+crane": lambda: _plan(family=True, space=False, crane=True),
    "distance": _distance,
    "simulate": _simulate,
    DOCUMENTS: _documents_only,
}
