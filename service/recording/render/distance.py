"""``/distance``: the bodies, the witness points, the segment between them, the distance.

Entities: ``/distance/a`` and ``/distance/b`` (a pair), or ``/distance/a``,
``/distance/obstacles`` (grey: every obstacle but the nearest), ``/distance/nearest`` (the
nearest, orange, drawn once: a grey copy at the same place hid it) and
``/distance/all_segments`` (grey, to the other listed obstacles) for a scene;
``/distance/witnesses`` and ``/distance/segment`` (labelled with the distance) of the pair or
of the nearest obstacle, and ``/distance/penetration`` (normal × depth) when they overlap.

Labels are few and short, above each body (``shapes.label_points``): "a", "#i" for obstacle
``i``; its kind and distance are in the Summary's table, the witnesses' colours in the README.
Five long labels at the bodies' centres piled up where the bodies touch.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from schemas.distance import (
    Body,
    DistancePairResponse,
    DistanceRequest,
    DistanceSceneResponse,
    PairResult,
)
from service.recording.render import components as c
from service.recording.render import palette, shapes
from service.recording.render.documents import g, log_summary, vec
from service.recording.render.writer import Recording

#: Closest obstacles listed in a scene's summary.
SUMMARY_OBSTACLES = 20


def draw(rec: Recording, job: Any, ctx: Any) -> None:
    """A pair (``b``) or a scene (``obstacles``), with the witnesses of the result that matters."""
    request: DistanceRequest = job.request
    if request.b is not None:
        _pair(rec, request.a, request.b, job.response)
    else:
        _scene(rec, request, job.response)


def _label(name: str, body: Body) -> str:
    return f"{name}: {body.shape.kind}"


def _pair(rec: Recording, a: Body, b: Body, out: DistancePairResponse) -> None:
    posed = shapes.draw_bodies(rec, "distance/a", [a], [_label("a", a)], palette.A)
    posed += shapes.draw_bodies(rec, "distance/b", [b], [_label("b", b)], palette.B)
    _witnesses(rec, out, shapes.scale(posed))
    rows = [
        ("distance [m]", g(out.distance, 9)),
        ("colliding", str(out.colliding)),
        ("penetration depth [m]", g(out.penetration_depth, 9)),
        ("witness a [m] (red)", vec(out.witness_a)),
        ("witness b [m] (green)", vec(out.witness_b)),
        ("normal a→b", vec(out.normal)),
        ("iterations, status", f"{out.iterations}, {out.status}"),
    ]
    log_summary(rec, f"Distance: {a.shape.kind} vs {b.shape.kind}", rows, level=4)


def _scene(rec: Recording, request: DistanceRequest, out: DistanceSceneResponse) -> None:
    a, obstacles = request.a, request.obstacles or []
    nearest = out.nearest
    by_index = {r.index: r for r in out.results}
    posed = shapes.draw_bodies(rec, "distance/a", [a], ["a"], palette.A)
    rest = [i for i in range(len(obstacles)) if i != nearest]
    if rest:
        posed += shapes.draw_bodies(
            rec, "distance/obstacles", [obstacles[i] for i in rest], [f"#{i}" for i in rest],
            palette.OBSTACLE,
        )  # fmt: skip
    posed += shapes.draw_bodies(
        rec, "distance/nearest", [obstacles[nearest]], [f"#{nearest} nearest"], palette.B
    )
    size = shapes.scale(posed)
    others = [r for r in out.results if r.index != nearest]
    if others:
        rec.static(
            "distance/all_segments",
            c.line_strips3d(
                [[r.witness_a, r.witness_b] for r in others],
                line_colors=[palette.OTHER_SEGMENTS],
                radii=[size * 0.0015],
            ),
        )
    if nearest in by_index:
        _witnesses(rec, by_index[nearest], size)
    rows = [
        ("obstacles", str(len(obstacles))),
        ("nearest (index), orange", f"#{nearest}: witnesses red on a, green on it"),
        ("min distance [m]", g(out.min_distance, 9)),
        ("listed results", str(len(out.results))),
        ("max_distance [m]", str(request.max_distance)),
    ]
    closest = sorted(out.results, key=lambda r: (r.distance, -r.penetration_depth))
    extra = "**Closest listed obstacles** (labelled #index in 3D)\n\n"
    extra += "| index | kind | distance [m] | colliding | status |\n"
    extra += "|---|---|---|---|---|\n" + "".join(
        f"| {r.index} | {obstacles[r.index].shape.kind} | {g(r.distance)} "
        f"| {r.colliding} | {r.status} |\n"
        for r in closest[:SUMMARY_OBSTACLES]
    )
    log_summary(
        rec, f"Distance: {a.shape.kind} vs a scene of {len(obstacles)}", rows, extra, level=4
    )


def _witnesses(rec: Recording, result: PairResult, size: float) -> None:
    """The witness points, the segment between them and, when overlapping, normal × depth."""
    wa, wb = result.witness_a, result.witness_b
    rec.static(
        "distance/witnesses",
        c.points3d(
            [wa, wb],
            point_colors=list(palette.WITNESSES),
            radii=[size * 0.012],
        ),
    )
    label = (
        f"distance {g(result.distance)} m"
        if not result.colliding
        else f"colliding, depth {g(result.penetration_depth)} m"
    )
    rec.static(
        "distance/segment",
        c.line_strips3d(
            [[wa, wb]], line_colors=[palette.SEGMENT], radii=[size * 0.004], labels=[label]
        ),
    )
    depth = result.penetration_depth
    if result.colliding and depth > 0:
        rec.static(
            "distance/penetration",
            c.arrows3d(
                [wa],
                [depth * np.asarray(result.normal, dtype=np.float64)],
                palette.NORMAL,  # unlabelled: the segment's label gives the depth
            ),
        )
