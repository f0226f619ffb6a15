"""``/simulate``: the body moving along its path on ``t``, the obstacles, the goal, the contacts.

A planar request (``plane``) is drawn in 2D, seen along its locked axis (:mod:`.sim2d`, under
``/sim2d``); otherwise in 3D: ``/sim/body`` (the body's shape at its own origin, moved by one
translation per sample), ``/sim/fixed`` (grey), ``/sim/pushable_start`` (green) and
``/sim/pushable_end`` (orange: the response has no intermediate positions), ``/sim/path``
with the start and the goal, ``/sim/contacts`` (points and normals). Both: ``/sim/events``
(a log of the contacts).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from schemas.simulate import SimulateRequest, SimulateResponse
from service.recording.render import components as c
from service.recording.render import palette, shapes, sim2d
from service.recording.render.documents import g, log_summary
from service.recording.render.writer import Recording


def draw(rec: Recording, job: Any, ctx: Any) -> None:
    """The guarded motion of ``job``: body, obstacles, path and contacts."""
    request: SimulateRequest = job.request
    out: SimulateResponse = job.response
    if request.plane is not None:
        sim2d.draw_plane(rec, request, out)
    else:
        _draw_3d(rec, request, out)
    if out.contacts:
        rec.columns(
            "sim/events",
            np.asarray([k.time for k in out.contacts]),
            c.text_log_column(
                [f"contact with obstacle #{k.obstacle} at {vec3(k.point)}" for k in out.contacts]
            ),
        )
    _summary(rec, request, out, len(out.path.time))


def vec3(p) -> str:
    return "(" + ", ".join(g(x, 4) for x in p) + ") m"


def _draw_3d(rec: Recording, request: SimulateRequest, out: SimulateResponse) -> None:
    """The 3D drawing (module docstring)."""
    obstacles = request.obstacles
    t = np.asarray(out.path.time, dtype=np.float64)
    p = np.asarray(out.path.position, dtype=np.float64).reshape(-1, 3)
    goal = [*request.goal, 0.0][:3]

    at_origin = request.body.model_copy(update={"position": [0.0, 0.0, 0.0]})
    shapes.draw_bodies(rec, "sim/body", [at_origin], ["body"], palette.A)
    rec.columns("sim/body", t, c.translation_column(p))
    size = shapes.scale(shapes.core_bodies([request.body, *obstacles], "sim"))
    fixed = [i for i, o in enumerate(obstacles) if not o.pushable]
    pushable = [i for i, o in enumerate(obstacles) if o.pushable]
    if fixed:
        shapes.draw_bodies(
            rec, "sim/fixed", [obstacles[i] for i in fixed], [f"#{i}" for i in fixed],
            palette.OBSTACLE,
        )  # fmt: skip
    if pushable:
        shapes.draw_bodies(
            rec, "sim/pushable_start", [obstacles[i] for i in pushable],
            [f"#{i} start" for i in pushable], palette.PUSHABLE_START,
        )  # fmt: skip
        ends = out.obstacle_positions
        moved = [
            obstacles[i].model_copy(update={"position": list(ends[i])})
            for i in pushable
            if i < len(ends)
        ]
        shapes.draw_bodies(
            rec, "sim/pushable_end", moved, [f"#{i} end" for i in pushable], palette.B
        )  # fmt: skip
    rec.static(
        "sim/path",
        c.line_strips3d([p], line_colors=[palette.SEGMENT], radii=[size * 0.003]),
        c.points3d([p[0], goal], labels=["start", "goal"], point_colors=[palette.LIGHT]),
    )
    if out.contacts:
        points = [k.point for k in out.contacts]
        rec.static(
            "sim/contacts",
            c.points3d(
                points,
                labels=[f"contact #{k.obstacle} at {g(k.time, 4)} s" for k in out.contacts],
                show_labels=len(out.contacts) <= shapes.MAX_LABELS,
                point_colors=[palette.CONTACT],
                radii=[size * 0.008],
            ),
            c.arrows3d(
                points,
                [size * 0.1 * np.asarray(k.normal, dtype=np.float64) for k in out.contacts],
                palette.NORMAL,
            ),
        )


def _summary(rec: Recording, request: SimulateRequest, out: SimulateResponse, samples: int):
    rows = [
        ("reached", str(out.reached)),
        ("reason", out.reason),
        ("blocking obstacle", str(out.blocking_obstacle)),
        ("detour side", str(out.detour_side)),
        ("duration [s]", g(out.duration)),
        ("distance travelled [m]", g(out.distance_travelled)),
        ("min clearance [m]", "none" if out.min_clearance is None else g(out.min_clearance)),
        ("contacts", str(len(out.contacts))),
        ("samples, time step [s]", f"{samples}, {g(out.time_step)}"),
    ]
    view = "the 3D view" if request.plane is None else f"the {request.plane} plane"
    log_summary(
        rec,
        f"Guarded motion ({request.on_contact})",
        rows,
        f"Play `t` to see the body (blue) move in {view}; fixed obstacles grey, pushable ones "
        "green where they started and orange where they ended; contacts red, normals magenta.",
        level=4,
    )
