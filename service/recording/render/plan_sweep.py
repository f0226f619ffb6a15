"""A ``/plan`` with ``sweep`` (SPEC §15): the carried body through its scene, its certified first
contact and its clearance over time.

In the 3D view of ``/sweep`` (world frame, metres):

- ``/sweep/obstacles`` (grey) and ``/sweep/touched`` (orange): the obstacle of the first
  contact, or with no contact the one nearest at the least clearance, drawn once, in orange;
- ``/sweep/path``: the body's origin over the whole move (the profile on the dense grid, not
  the requested samples);
- ``/sweep/body`` (blue): the body moving along ``t`` (its parent's translation per instant:
  the plan's axis values placed on x, y, z by ``axes_to_xyz``, plus ``offset``);
- ``/sweep/contact/body`` (red) and ``/sweep/contact/point``: the body where it first comes
  within ``margin`` of an obstacle (``first_contact_position``) and that obstacle's nearest
  point, labelled with the time and the obstacle; with no contact, the body at the least
  clearance, in yellow, labelled "clear".

On the time axis: ``/plan/clearance/curve``, the distance to the nearest obstacle at the
response's ``sweep.samples`` (exact distances at evenly spaced instants with the first contact
and the minimum inserted; the guarantee does not rest on them), and ``margin`` as a line;
``/plan/<quantity>/sweep_contact``, a red vertical line at the first contact in every plot.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from schemas.plan import PlanRequest, PlanResponse
from service.recording.render import components as c
from service.recording.render import palette, shapes
from service.recording.render.documents import g
from service.recording.render.plan_marks import instant, vertical
from service.recording.render.plan_profile import Curves, Motion
from service.recording.render.writer import Recording


def carried(sweep: Any, position: np.ndarray) -> np.ndarray:
    """[m] (k, 3): the body's translation when the plan's axes are at ``position`` (m, k):
    ``offset`` plus the axis named by each entry of ``axes_to_xyz`` (none: fixed)."""
    k = position.shape[1]
    out = np.tile(np.asarray(sweep.offset, dtype=np.float64), (k, 1))
    for j, axis in enumerate(sweep.axes_to_xyz):
        if axis is not None:
            out[:, j] += position[axis]
    return out


def draw_sweep(
    rec: Recording,
    plan: PlanResponse,
    request: PlanRequest,
    motion: Motion,
    dense: Curves,
    frames: np.ndarray,
    plots: tuple[str, ...],
) -> None:
    """The sweep's 3D view and its marks on the plots (``plots``: the plotted quantities);
    ``dense`` is ``motion`` on the dense grid, ``frames`` the rows of it an animation shows."""
    out, asked = plan.sweep, request.sweep
    assert out is not None and asked is not None
    contact = out.first_contact_time is not None
    hit = out.first_contact_obstacle if contact else out.min_clearance_obstacle
    obstacles = asked.obstacles
    rest = [i for i in range(len(obstacles)) if i != hit]
    posed = []
    if rest:
        posed += shapes.draw_bodies(
            rec, "sweep/obstacles", [obstacles[i] for i in rest], [f"#{i}" for i in rest],
            palette.OBSTACLE,
        )  # fmt: skip
    posed += shapes.draw_bodies(rec, "sweep/touched", [obstacles[hit]], [f"#{hit}"], palette.B)
    # the body as given, under a parent that carries it along the plan
    posed += shapes.draw_bodies(rec, "sweep/body", [asked.body], [""], palette.A)
    shift = carried(asked, dense.position)
    origin = np.asarray(posed[-1].position, dtype=np.float64)
    size = max(shapes.scale(posed), float(np.ptp(shift, axis=0).max()))
    rec.static(
        "sweep/path",
        c.line_strips3d([origin + shift], radii=[size * 0.002], line_colors=[palette.PATH]),
    )
    rec.columns("sweep/body", dense.time[frames], c.translation_column(shift[frames]))
    when = out.first_contact_time if contact else out.min_clearance_time
    where = out.first_contact_position
    if where is None:  # no contact: the body where it is nearest (the plan evaluated then)
        where = tuple(origin + carried(asked, motion.at(np.array([when])).position).reshape(3))
    color = palette.CONTACT if contact else palette.SEGMENT
    text = (
        f"first contact at {g(when, 4)} s with #{hit}"
        if contact
        else f"clear: least {g(out.min_clearance, 3)} m at {g(when, 4)} s (#{hit})"
    )
    shapes.draw_bodies(
        rec, "sweep/contact/body", [asked.body.model_copy(update={"position": list(where)})],
        [text], color,
    )  # fmt: skip
    if out.first_contact_point is not None:
        rec.static(
            "sweep/contact/point",
            c.points3d([out.first_contact_point], radii=[size * 0.006], point_colors=[color]),
        )
    _clearance_plot(rec, out, asked.margin)
    if contact:
        short = f"first contact {g(when, 4)} s"
        instant(rec, dense, plots, "sweep_contact", when, short, color)


def _clearance_plot(rec: Recording, out: Any, margin: float) -> None:
    """``/plan/clearance/curve``: the clearance at the response's instants, the margin, and the
    first contact as a vertical line."""
    t = np.asarray(out.samples.time, dtype=np.float64)
    d = np.asarray(out.samples.clearance, dtype=np.float64)
    rec.columns(
        "plan/clearance/curve",
        t,
        c.scalars_column(np.c_[d, np.full_like(d, margin)]),
        style=c.series_lines(
            ["clearance [m]", f"margin {g(margin, 3)} m"], [palette.A, palette.dim(palette.PATH)]
        ),
    )
    if out.first_contact_time is not None:
        top = float(d.max()) if d.size and d.max() > 0 else 1.0
        vertical(
            rec, "plan/clearance/contact", out.first_contact_time, 0.0, top,
            f"first contact {g(out.first_contact_time, 4)} s", palette.CONTACT,
        )  # fmt: skip


def summary_rows(plan: PlanResponse) -> list[tuple[str, str]]:
    """The sweep's rows of the Summary's first table: first contact (bold), least clearance,
    the certificate."""
    s = plan.sweep
    assert s is not None
    if s.first_contact_time is None:
        contact = "none: the body keeps the margin over the whole move"
    else:
        point = ", ".join(g(x, 4) for x in s.first_contact_point or ())
        contact = (
            f"**#{s.first_contact_obstacle} at {g(s.first_contact_time, 6)} s** (point {point})"
        )
    certified = "yes" if s.certified else f"until {g(s.certified_until, 6)} s"
    least = f"{g(s.min_clearance, 6)} at {g(s.min_clearance_time, 5)} s"
    return [
        ("sweep: first contact", contact),
        ("least clearance [m], when", f"{least}, #{s.min_clearance_obstacle}"),
        ("never closer than [m]", g(s.min_clearance_lower_bound, 6)),
        ("certified, GJK queries", f"{certified}, {s.evaluations}"),
    ]
