"""``/cycle-time``: the rack face, the I/O and FEM 9.851 points, the jobs, the crane doing them.

Entities: ``/rack/face/...`` (a 2D view of the face, :mod:`.rack_face`: outline, bays and
levels or a metric grid, I/O, P1, P2 and the FEM dual cycle, the jobs' paths, the crane and its
mast moving on ``t``); ``/crane/position`` (x and z over ``t``), ``/crane/events`` (each leg
and handling as it starts), ``/jobs/chart`` (the jobs' cycle times as labelled bars in the
colours of their paths, :mod:`.bars`); with a storage policy, percentiles or an arrival rate,
the classes' zones on the face, the cycle-time distribution and the response curve
(:mod:`.cycle_analytics`).

The crane runs the jobs back to back (or, without jobs, the FEM single cycles through P1 and
P2 and then the dual cycle), both axes at once on their time-optimal profiles with the limits
the response says were used, pausing ``load_unload_time`` for each pick-up and deposit. With
``warehouse: true`` the face shows the configured warehouse's bays and levels
(``RenderContext.warehouse``, whose face the response's rack is).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from core.asrs.cycle_time import AxisTravel
from core.motion import trapezoid
from schemas.cycle_time import CycleTimeResponse
from service.recording.render import components as c
from service.recording.render import cycle_analytics, palette, rack_face
from service.recording.render.bars import draw_bars
from service.recording.render.documents import g, log_summary
from service.recording.render.writer import Recording

#: Samples of the whole crane animation (split over the legs).
CRANE_SAMPLES = 4_000

Point = tuple[float, float]
Cycle = tuple[str, list[Point]]  # a name and its stops: I/O, location(s), I/O


def draw(rec: Recording, job: Any, ctx: Any) -> None:
    """The rack face, its points and jobs, the crane animated through the cycles, the bars."""
    out: CycleTimeResponse = job.response
    L, H = out.rack.length, out.rack.height
    io = tuple(out.jobs[0].path[0]) if out.jobs else (0.0, 0.0)
    p1, p2 = tuple(out.fem_9851.p1), tuple(out.fem_9851.p2)
    warehouse = ctx.warehouse if job.request.warehouse else None
    rack_face.draw_face(rec, L, H, io, (p1, p2), warehouse)
    if out.jobs:
        cycles = [(f"job {j.index} ({j.kind})", [tuple(p) for p in j.path]) for j in out.jobs]
        rack_face.draw_jobs(rec, [stops for _, stops in cycles])
        draw_bars(
            rec,
            "jobs/chart",
            [j.cycle_time for j in out.jobs],
            [f"job {j.index} ({j.kind})" for j in out.jobs],
            [palette.axis(i) for i in range(len(out.jobs))],
            "s",
        )
    else:
        cycles = [
            ("FEM single cycle via P1", [io, p1, io]),
            ("FEM single cycle via P2", [io, p2, io]),
            ("FEM dual cycle", [io, p1, p2, io]),
        ]
    _draw_crane(rec, out, cycles)
    if cycle_analytics.shows(out):
        cycle_analytics.draw(rec, job.request, out)
    _summary(rec, out)


def _draw_crane(rec: Recording, out: CycleTimeResponse, cycles: list[Cycle]) -> None:
    """The crane (a point on its mast) through ``cycles``, its x and z, and its events."""
    x_axis, z_axis = cycle_analytics.crane_axes(out)
    t, x, z, ev_t, ev_text = _crane_motion(cycles, out.load_unload_time, x_axis, z_axis)
    rack_face.draw_crane(rec, t, x, z, out.rack.height)
    rec.columns(
        "crane/position",
        t,
        c.scalars_column(np.c_[x, z]),
        style=c.series_lines(
            ["x (travel) [m]", "z (lift) [m]"], [palette.axis(0), palette.axis(1)]
        ),
    )
    rec.columns("crane/events", np.asarray(ev_t), c.text_log_column(ev_text))


def _axis_motion(
    start: np.ndarray, delta: np.ndarray, axis: AxisTravel, t: np.ndarray
) -> np.ndarray:
    """[m] one crane axis on its time-optimal rest-to-rest profile (the /plan profile, n*).

    Leg ``i`` moves by ``delta[i]`` from ``start[i]``, sampled at its own times ``t[i]``
    (shape (legs, k), [s] from the start of the leg): one evaluation for all legs.
    """
    if axis.constant_velocity:
        travelled = np.minimum(axis.max_velocity * t, np.abs(delta)[:, None])
        return start[:, None] + np.sign(delta)[:, None] * travelled
    n, tf = trapezoid.time_optimal(
        trapezoid.velocity_terms(delta, axis.max_velocity),
        trapezoid.acceleration_terms(delta, axis.max_acceleration),
    )
    legs, k = t.shape
    # every leg at every leg's times, then each leg at its own (the diagonal blocks)
    position, _, _ = trapezoid.evaluate(start, start + delta, tf, n, t.reshape(-1))
    return position.reshape(legs, legs, k)[np.arange(legs), np.arange(legs)]


def _schedule(cycles: list[Cycle], tlu: float) -> list[tuple[str, str, Point, Point]]:
    """Cycles -> steps ``(kind, description, from, to)``, kind ``"wait"`` or ``"leg"``.

    A handling (``tlu``) at every stop but the final I/O arrival of a single cycle: 2 per
    single cycle (pick at I/O, deposit), 4 per dual (pick, deposit, pick, deposit at I/O).
    """
    steps = []
    for name, stops in cycles:
        if len(stops) == 3:  # single: I/O -> location -> I/O
            handlings = {0: "pick up at I/O", 1: "deposit in the rack"}
        else:  # dual: I/O -> store -> retrieve -> I/O
            handlings = {
                0: "pick up at I/O",
                1: "deposit (store)",
                2: "pick up (retrieve)",
                3: "deposit at I/O",
            }
        for k, p in enumerate(stops):
            if k in handlings and tlu > 0:
                steps.append(("wait", f"{name}: {handlings[k]}", p, p))
            if k + 1 < len(stops):
                steps.append(("leg", f"{name}: travel", p, stops[k + 1]))
    return steps


def _crane_motion(
    cycles: list[Cycle], tlu: float, x_axis: AxisTravel, z_axis: AxisTravel
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[float], list[str]]:
    """Sampled crane position through ``cycles``: times [s], x and z [m], and the events.

    Each leg takes ``max(t_x, t_z)`` (both axes start together, Chebyshev travel: the model of
    ``core.asrs.cycle_time``), each handling ``tlu`` [s].
    """
    steps = _schedule(cycles, tlu)
    legs = [(p, q) for kind, _, p, q in steps if kind == "leg"]
    per_leg = int(min(32, max(2, CRANE_SAMPLES // max(len(legs), 1))))
    start = np.array([p for p, _ in legs], dtype=np.float64).reshape(-1, 2)
    delta = np.array([q for _, q in legs], dtype=np.float64).reshape(-1, 2) - start
    durations = np.maximum(x_axis.time(delta[:, 0]), z_axis.time(delta[:, 1]))
    local = durations[:, None] * np.linspace(0.0, 1.0, per_leg)[1:]  # [s] in each leg
    xs = _axis_motion(start[:, 0], delta[:, 0], x_axis, local)
    zs = _axis_motion(start[:, 1], delta[:, 1], z_axis, local)
    first = cycles[0][1][0] if cycles else (0.0, 0.0)
    times, x, z = [np.zeros(1)], [np.array([first[0]])], [np.array([first[1]])]
    ev_t: list[float] = []
    ev_text: list[str] = []
    now, leg = 0.0, 0
    for kind, what, p, q in steps:
        ev_t.append(now)
        if kind == "wait":
            ev_text.append(f"{what} ({g(tlu, 4)} s)")
            now += tlu
            times.append(np.array([now]))
            x.append(np.array([p[0]]))
            z.append(np.array([p[1]]))
            continue
        duration = float(durations[leg])
        ev_text.append(
            f"{what} ({g(p[0], 4)}, {g(p[1], 4)}) → ({g(q[0], 4)}, {g(q[1], 4)}) m, "
            f"{g(duration, 4)} s"
        )
        times.append(now + local[leg])
        x.append(xs[leg])
        z.append(zs[leg])
        now += duration
        leg += 1
    ev_t.append(now)
    ev_text.append(f"done: {g(now, 6)} s in all")
    return np.concatenate(times), np.concatenate(x), np.concatenate(z), ev_t, ev_text


def _summary(rec: Recording, out: CycleTimeResponse) -> None:
    """The results first (single and dual command, throughput, FEM), then the model's terms:
    ten rows, which fit the panel."""
    thr, fem = out.throughput_per_hour, out.fem_9851
    rows = [
        ("single / dual command [s]", f"**{g(out.single_command)} / {g(out.dual_command)}**"),
        ("throughput single / dual [1/h]", f"{g(thr.single)} / {g(thr.dual)}"),
        ("FEM 9.851 single / dual [s]", f"{g(fem.single)} / {g(fem.dual)}"),
        ("model", out.model),
        ("rack L × H [m]", f"{g(out.rack.length)} × {g(out.rack.height)}"),
        ("t_x = L/v_x, t_z = H/v_z [s] (eq 8)", f"{g(out.t_horizontal)}, {g(out.t_vertical)}"),
        ("T [s], Q (eq 12)", f"{g(out.T)}, {g(out.Q)}"),
        ("E, E(TB) [s]", f"{g(out.expected_one_way)}, {g(out.travel_between)}"),
        ("load/unload time T_LU [s]", g(out.load_unload_time)),
    ]
    if out.jobs:
        rows.append(("jobs, total time [s]", f"{len(out.jobs)}, **{g(out.jobs_total_time)}**"))
    if cycle_analytics.shows(out):  # the planner's answers after the results, before the terms
        rows[3:3] = cycle_analytics.summary(out)
    log_summary(rec, "Stacker-crane cycle times", rows, level=4)
