"""``/plan``: the n-period trajectory per axis, the ``compare_n`` family, the path in axis space.

Entities: ``/plan/{position,velocity,acceleration}`` (one series per axis on ``t``, exactly the
response's samples), ``/family/<quantity>`` (series ``k`` is alternative ``k // shown``, axis
``k % shown``), ``/space`` (2 or 3 axes: the path, its ends and a point moving along it), and
for the crane's axes the warehouse (:mod:`.crane`) instead of the axis space.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from core.motion import trapezoid
from schemas.plan import PlanResponse
from service.recording.render import components as c
from service.recording.render import crane, palette
from service.recording.render.documents import g, log_summary
from service.recording.render.layouts import CRANE_AXES, PLAN_QUANTITIES
from service.recording.render.writer import Recording

#: Points of one curve of the compare_n family.
FAMILY_SAMPLES = 201
#: Axes shown in the compare_n family (the rest are in the response document).
FAMILY_AXES = 3


def draw(rec: Recording, job: Any, ctx: Any) -> None:
    """Position, velocity and acceleration per axis on ``t``; the family; the axis space."""
    plan: PlanResponse = job.response
    t = np.asarray(plan.samples.time, dtype=np.float64)
    m = len(plan.n)
    labels = plan.axes if plan.axes and len(plan.axes) == m else [f"axis {i}" for i in range(m)]
    colors = [palette.axis(i) for i in range(m)]
    position = np.asarray(plan.samples.position, dtype=np.float64).reshape(m, -1)
    # One entity per quantity, one scalar per axis in each row: a single chunk per plot.
    for quantity, unit in PLAN_QUANTITIES.items():
        values = position if quantity == "position" else getattr(plan.samples, quantity)
        path = f"plan/{quantity}"
        rec.static(path, c.series_lines([f"{x} [{unit}]" for x in labels], colors, [2.0] * m))
        rec.columns(
            path, t, c.scalars_column(np.asarray(values, dtype=np.float64).reshape(m, -1).T)
        )
    if plan.alternatives:
        _family(rec, plan)
    if plan.axes == CRANE_AXES:
        crane.draw_crane(rec, ctx.warehouse, t, position)
    elif 2 <= m <= 3:
        _axis_space(rec, t, position, plan)
    _summary(rec, plan, len(t))


def _family(rec: Recording, plan: PlanResponse) -> None:
    """The ``compare_n`` family on a common time grid, evaluated by core's profile."""
    alternatives = plan.alternatives or []
    m = len(plan.n)
    shown = min(m, FAMILY_AXES)
    end = max(a.duration for a in alternatives) or 1.0
    ft = np.linspace(0.0, end, FAMILY_SAMPLES)
    curves: dict[str, list[np.ndarray]] = {q: [] for q in PLAN_QUANTITIES}
    names, colors = [], []
    for j, alt in enumerate(alternatives):
        pos, vel, acc = trapezoid.evaluate(
            plan.current_position, plan.target_position, alt.axis_durations, alt.n, ft
        )
        for quantity, values in (("position", pos), ("velocity", vel), ("acceleration", acc)):
            curves[quantity].extend(values[:shown])
        name = f"n = {g(alt.n, 4)}" + ("" if alt.within_limits else " (!)")
        names.extend(f"axis {i}, {name}" for i in range(shown))
        colors.extend(palette.ramp(j, len(alternatives)) for _ in range(shown))
    for quantity, values in curves.items():
        path = f"family/{quantity}"
        rec.static(path, c.series_lines(names, colors))
        rec.columns(path, ft, c.scalars_column(np.stack(values, axis=1)))


def _axis_space(rec: Recording, t: np.ndarray, position: np.ndarray, plan: PlanResponse) -> None:
    """The path of 2 or 3 axes as a curve in 3D (axis i on x, y, z), a point moving along it.

    Drawn in a frame scaled to unit size around the move's centre, so that the pre-built
    blueprint's fixed camera frames any move.
    """
    m = position.shape[0]
    p = np.zeros((position.shape[1], 3))
    p[:, :m] = position.T
    ends = np.zeros((2, 3))
    ends[:, :m] = [plan.current_position, plan.target_position]
    lo = np.minimum(p.min(axis=0), ends.min(axis=0))
    hi = np.maximum(p.max(axis=0), ends.max(axis=0))
    extent = float(np.max(hi - lo)) or 1.0
    rec.static("/", c.view_coordinates_z_up())
    rec.static("space", c.transform3d(-(lo + hi) / (2 * extent), scale=1.0 / extent))
    order = np.argsort(t, kind="stable")  # at_times may come in any order
    rec.static(
        "space/path",
        c.line_strips3d([p[order]], line_colors=[palette.PATH], radii=[extent * 0.004]),
        c.points3d(
            ends, labels=["current", "target"], point_colors=[palette.LIGHT], radii=[extent * 0.012]
        ),
    )
    rec.static(
        "space/point",
        c.points3d(point_colors=[palette.NOW], labels=["now"], radii=[extent * 0.02]),
    )
    rec.columns("space/point", t, c.positions_column(p))


def _summary(rec: Recording, plan: PlanResponse, samples: int) -> None:
    rows = [
        ("mode", plan.mode),
        ("synchronization", plan.synchronization),
        ("duration [s] (last arrival)", g(plan.duration)),
        ("samples", str(samples)),
    ]
    table = "| axis | current | target | n | arrival [s] | t1, t2 [s] | peak v | peak a |\n"
    table += "|---|---|---|---|---|---|---|---|\n"
    for i, (t1, t2) in enumerate(plan.phase_times):
        table += (
            f"| {i} | {g(plan.current_position[i])} | {g(plan.target_position[i])} "
            f"| {g(plan.n[i])} | {g(plan.axis_durations[i])} | {g(t1)}, {g(t2)} "
            f"| {g(plan.peak_velocity[i])} | {g(plan.peak_acceleration[i])} |\n"
        )
    extra = "## Per axis (SI units: m, m/s, m/s²)\n\n" + table
    if plan.alternatives:
        extra += "\n## compare_n family\n\n| n | duration [s] | within limits |\n|---|---|---|\n"
        extra += "".join(
            f"| {g(a.n)} | {g(a.duration)} | {a.within_limits} |\n" for a in plan.alternatives
        )
        if len(plan.n) > FAMILY_AXES:
            extra += f"\nThe family plots show the first {FAMILY_AXES} of {len(plan.n)} axes.\n"
    log_summary(rec, "n-period trajectory", rows, extra)
