"""``/plan``: the trajectory per axis, its limits and phases, the family, the path in axis space.

Entities, for each quantity ``q`` of position, velocity, acceleration (and jerk with
``max_jerk``), in the plot of ``/plan/q``:

- ``/plan/q/curve``: the planned profile, exact between its instants (:mod:`.plan_profile`:
  the boundaries, and densely where it curves), one line per axis, and the response's
  samples as rows of it with a marker (exactly their values; at most :data:`MAX_MARKED` of
  them, evenly picked, beyond that). The samples lie on the profile, so the line through
  all rows is the profile's; a marker size per row (0 off the samples) draws the points. As a
  second entity the samples cost a sixth of the recording's budget (two more log calls per
  plot). After the axes' series, the limits as dashed lines (:mod:`.plan_marks`: NaN off
  their dashes, the profile evaluated at the dashes' instants too). "curve" sorts before the
  marks: the legend lists the axes first;
- ``/plan/position/waypoints`` and ``/plan/velocity/waypoints``: each waypoint (diamonds) at
  its time, at its position and at the velocity chosen there; ``/plan/position/overshoot``:
  the extreme of an axis that overshoots (triangles);
- ``/plan/q/contact``: a crane move's first contact with the rack, a red vertical line;
- with ``sweep``, the carried body through its scene, its first contact and its clearance over
  time (:mod:`.plan_sweep`: ``/sweep``, ``/plan/clearance``, ``/plan/q/sweep_contact``).

``/phases/<axis>``: the phase lanes of a state-to-state plan. ``/family/q`` (series ``k`` is
member ``k // shown``, axis ``k % shown``, each in its own colour), ``/space`` (2 or 3 axes:
the path, its ends, the waypoints and a point moving along it), and for the crane's axes the
warehouse
(:mod:`.crane`) instead of the axis space. The curves and the animations use the dense grid,
so a plan asked with 5 samples moves as smoothly as one with 101.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from core.motion import trapezoid
from schemas.plan import PlanRequest, PlanResponse
from service.recording.render import components as c
from service.recording.render import crane, palette, plan_sweep
from service.recording.render import plan_marks as marks
from service.recording.render.documents import g
from service.recording.render.layouts import CRANE_AXES, plan_quantities
from service.recording.render.plan_profile import Curves, Motion
from service.recording.render.plan_summary import log_plan_summary
from service.recording.render.writer import Recording

#: Points of one curve of the compare_n family.
FAMILY_SAMPLES = 201
#: Axes shown in the compare_n family (the rest are in the response document).
FAMILY_AXES = 3
#: Most samples marked as points on the curves (more would be a solid band).
MAX_MARKED = 2000
#: Most instants of an animation (the point in axis space, the crane): ~30 per second of a
#: typical move; each instant is a row of every moving entity, the recording's bulk.
ANIMATION_FRAMES = 150


def draw(rec: Recording, job: Any, ctx: Any) -> None:
    """The curves with their marks, the phase lanes, the family, the axis space or crane."""
    plan: PlanResponse = job.response
    request: PlanRequest = job.request
    m = len(plan.axis_durations)
    labels = plan.axes if plan.axes and len(plan.axes) == m else [f"axis {i}" for i in range(m)]
    motion = Motion(plan, request)
    lim = marks.limits(plan, request, ctx.warehouse)
    bound = marks.binding(plan, lim)
    lines = {
        q: marks.limit_lines(q, lim, bound, labels) for q in plan_quantities(motion.jerk_limited)
    }
    # the dashes' instants of the limit lines: evaluated with the dense grid, in one call
    dashes = marks.dash_times(m, motion.end) if motion.end > 0 and any(lines.values()) else None
    dense, on_dashes = motion.dense(None if dashes is None else dashes[0])
    marked = _curves(rec, plan, motion, (dense, on_dashes, dashes), labels, lines)
    _waypoints(rec, plan)
    _overshoot(rec, plan, motion)
    if plan.phases is not None:  # an n-period plan's phases are its acceleration's steps
        marks.log_phases(rec, plan, motion, labels)
    if plan.alternatives:
        _family(rec, plan)
    if plan.axes == CRANE_AXES:
        pick = _frames(dense.time.size)
        crane.draw_crane(rec, ctx.warehouse, dense.time[pick], dense.position[:, pick])
        if plan.clearance is not None:
            crane.draw_clearance(rec, ctx.warehouse, plan.clearance, motion, dense)
    elif 2 <= m <= 3:
        _axis_space(rec, dense, plan)
    if plan.sweep is not None:
        plots = tuple(plan_quantities(motion.jerk_limited))
        plan_sweep.draw_sweep(rec, plan, request, motion, dense, _frames(dense.time.size), plots)
    log_plan_summary(rec, plan, labels, bound, marked)


def _curves(
    rec: Recording,
    plan: PlanResponse,
    motion: Motion,
    evaluated: tuple[Curves, Curves | None, tuple | None],
    labels: list[str],
    lines: dict[str, marks.LimitLines | None],
) -> tuple[int, int]:
    """Each quantity's entity: the profile's curves, the samples on them, the limit lines;
    ``evaluated`` is the motion on the dense grid, at the dashes' instants, and those instants
    with their slots. Returns (samples marked, samples)."""
    dense, on_dashes, dashes = evaluated
    m = len(labels)
    t = np.asarray(plan.samples.time, dtype=np.float64)
    pick = slice(None)
    if t.size > MAX_MARKED:
        pick = np.unique(np.linspace(0, t.size - 1, MAX_MARKED).round().astype(int))
    # markers small enough that a hundred of them leave the curve visible between them
    size = 3.5 if len(t[pick]) <= 30 else 2.0 if len(t[pick]) <= 150 else 1.2
    marked = t[pick]
    dash_t, dash_slot = dashes if dashes is not None else (np.zeros(0), np.zeros(0, int))
    grids: dict[tuple, tuple] = {}  # per (grid, with dashes): the rows' order and marks
    for quantity, unit in plan_quantities(dense.jerk is not None).items():
        linear = motion.piecewise_linear(quantity)
        limit = lines.get(quantity)
        tq, values = dense.drawn(quantity, linear)
        # the rows: the curve's instants, the dashes' (limit lines only: the profile there),
        # and the samples (they lie on the curve: one entity draws the line through every row
        # and a marker at the sample rows only, a marker size per row)
        used = np.isin(dash_slot, limit.slot) if limit is not None else None
        parts_t = [tq, dash_t[used], marked] if limit is not None else [tq, marked]
        key = (linear, limit.slot if limit is not None else None)
        if key not in grids:
            rows_t = np.concatenate(parts_t)
            order = np.argsort(rows_t, kind="stable")
            sizes = np.zeros(rows_t.size, dtype=np.float32)
            sizes[rows_t.size - marked.size :] = size
            grids[key] = (rows_t[order], order, sizes[order])
        rows_t, order, sizes = grids[key]
        samples = np.asarray(getattr(plan.samples, quantity), dtype=np.float64).reshape(m, -1)
        parts = [values, samples[:, pick]]
        if limit is not None:
            parts.insert(1, getattr(on_dashes, quantity)[:, used])
        rows = np.concatenate(parts, axis=1).T[order]
        per_series = np.broadcast_to(sizes[:, None], (sizes.size, m))
        if limit is not None:  # the limit lines: more series, NaN off their dashes
            dashes = marks.dashed(rows_t, limit.levels, limit.slot, m, motion.end)
            rows = np.concatenate([rows, dashes], axis=1)
            per_series = np.concatenate([per_series, np.zeros(dashes.shape, np.float32)], 1)
        rec.columns(
            f"plan/{quantity}/curve",
            rows_t,
            {**c.scalars_column(rows), **c.marker_sizes_column(per_series)},
            style=_style(tuple(f"{x} [{unit}]" for x in labels), limit),
        )
    return len(marked), len(t)


@functools.lru_cache(maxsize=64)
def _style(names: tuple[str, ...], limit: marks.LimitLines | None) -> c.Components:
    """The names, colours and widths of a quantity's curves and limit lines (the same few in
    every recording: built once). What is the same for every plan (no aggregation, round
    markers) is the plot's default in the blueprint (``layouts.CURVE_DEFAULTS``)."""
    m = len(names)
    colors = [palette.axis(i) for i in range(m)]
    widths = [2.0] * m
    if limit is not None:
        names, colors = (*names, *limit.names), [*colors, *limit.colors]
        widths += [1.5] * len(limit.names)
    return {**c.series_lines(names, colors, widths), **c.series_points(names, colors, None)}


def _waypoints(rec: Recording, plan: PlanResponse) -> None:
    """Diamonds at each waypoint's time: its position, and the velocity chosen there."""
    if not plan.waypoints:
        return
    m = len(plan.axis_durations)
    t = np.array([w.time for w in plan.waypoints])
    for quantity, values in (
        ("position", [w.position for w in plan.waypoints]),
        ("velocity", [w.velocity for w in plan.waypoints]),
    ):
        rec.columns(
            f"plan/{quantity}/waypoints",
            t,
            c.scalars_column(np.asarray(values, dtype=np.float64)),
            style=c.series_points(["waypoints"] * m, [palette.LIGHT] * m, "diamond", 6.0),
        )


def _overshoot(rec: Recording, plan: PlanResponse, motion: Motion) -> None:
    """A triangle at the extreme of each axis that overshoots (``Profile.extrema``)."""
    if not plan.overshoot or not any(plan.overshoot):
        return
    m = len(plan.overshoot)
    rows_t, rows = [], []
    for i, over in enumerate(plan.overshoot):
        ext = motion.extrema(i) if over else None
        if ext is None:
            continue
        lo, t_lo, hi, t_hi = ext
        c0, c1 = sorted((plan.current_position[i], plan.target_position[i]))
        for value, when, outside in ((lo, t_lo, lo < c0), (hi, t_hi, hi > c1)):
            if outside:
                row = np.full(m, np.nan)
                row[i] = value
                rows_t.append(when)
                rows.append(row)
    if rows:
        order = np.argsort(rows_t, kind="stable")
        rec.columns(
            "plan/position/overshoot",
            np.array(rows_t)[order],
            c.scalars_column(np.array(rows)[order]),
            style=c.series_points(["overshoot"] * m, [palette.NOW] * m, "down", 7.0),
        )


def _family(rec: Recording, plan: PlanResponse) -> None:
    """The ``compare_n`` family on a common time grid, evaluated by core's profile; every
    (member, axis) in its own colour: one axis blue to yellow, several axes each a shade
    of its own colour from dark (first n) to light (last)."""
    alternatives = plan.alternatives or []
    m = len(plan.axis_durations)
    shown = min(m, FAMILY_AXES)
    end = max(a.duration for a in alternatives) or 1.0
    ft = np.linspace(0.0, end, FAMILY_SAMPLES)
    curves: dict[str, list[np.ndarray]] = {q: [] for q in plan_quantities(False)}
    names, colors = [], []
    count = len(alternatives)
    for j, alt in enumerate(alternatives):
        pos, vel, acc = trapezoid.evaluate(
            plan.current_position, plan.target_position, alt.axis_durations, alt.n, ft
        )
        for quantity, values in (("position", pos), ("velocity", vel), ("acceleration", acc)):
            curves[quantity].extend(values[:shown])
        name = f"n = {g(alt.n, 4)}" + ("" if alt.within_limits else " (!)")
        names.extend(f"axis {i}, {name}" for i in range(shown))
        colors.extend(
            palette.ramp(j, count) if shown == 1 else palette.shade(i, j, count)
            for i in range(shown)
        )
    for quantity, values in curves.items():
        path = f"family/{quantity}"
        rec.static(path, c.series_lines(names, colors))
        rec.columns(path, ft, c.scalars_column(np.stack(values, axis=1)))


def _axis_space(rec: Recording, dense: Curves, plan: PlanResponse) -> None:
    """The path of 2 or 3 axes as a curve in 3D (axis i on x, y, z), a point moving along it,
    the waypoints labelled with their time.

    Drawn in a frame scaled to unit size around the move's centre, so that the pre-built
    blueprint's fixed camera frames any move.
    """
    position = dense.position
    m = position.shape[0]
    p = np.zeros((position.shape[1], 3))
    p[:, :m] = position.T
    ends = np.zeros((2, 3))
    ends[:, :m] = [plan.current_position, plan.target_position]
    lo = np.minimum(p.min(axis=0), ends.min(axis=0))
    hi = np.maximum(p.max(axis=0), ends.max(axis=0))
    extent = float(np.max(hi - lo)) or 1.0
    pick = _frames(len(p))  # the path through the animation's instants: smooth enough
    rec.static(
        "space/path",
        c.line_strips3d([p[pick]], line_colors=[palette.PATH], radii=[extent * 0.004]),
        c.points3d(
            ends, labels=["current", "target"], point_colors=[palette.LIGHT], radii=[extent * 0.012]
        ),
    )
    if plan.waypoints:
        w = np.zeros((len(plan.waypoints), 3))
        w[:, :m] = [x.position for x in plan.waypoints]
        rec.static(
            "space/waypoints",
            c.points3d(
                w,
                labels=[f"w{k} {g(x.time, 3)} s" for k, x in enumerate(plan.waypoints)],
                show_labels=len(w) <= 12,
                point_colors=[palette.LIGHT],
                radii=[extent * 0.01],
            ),
        )
    # its colour and size are the view's (``layouts``): no static chunk of its own
    rec.columns("space/point", dense.time[pick], c.positions_column(p[pick]))


@functools.lru_cache(maxsize=64)
def _frames(k: int) -> np.ndarray:
    """Rows of the dense grid an animation shows: at most :data:`ANIMATION_FRAMES`, evenly
    picked, the last included (the point ends on the target); cached, read-only."""
    rows = np.linspace(0, k - 1, min(k, ANIMATION_FRAMES)).round().astype(int)
    rows.flags.writeable = False
    return rows  # strictly increasing: the step is at least 1
