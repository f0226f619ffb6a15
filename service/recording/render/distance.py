"""``/distance``: the bodies, the witness points, the segment between them, the distance.

Entities: ``/distance/a`` and ``/distance/b`` (a pair), or ``/distance/a``,
``/distance/obstacles`` (grey, labelled with index and distance), ``/distance/nearest``
(orange) and ``/distance/all_segments`` (grey, to the other listed obstacles) for a scene;
``/distance/witnesses`` and ``/distance/segment`` (labelled with the distance) of the pair or
of the nearest obstacle, and ``/distance/penetration`` (normal × depth) when they overlap.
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
        ("witness a [m]", vec(out.witness_a)),
        ("witness b [m]", vec(out.witness_b)),
        ("normal a→b", vec(out.normal)),
        ("iterations, status", f"{out.iterations}, {out.status}"),
    ]
    log_summary(rec, f"Distance: {a.shape.kind} vs {b.shape.kind}", rows)


def _scene(rec: Recording, request: DistanceRequest, out: DistanceSceneResponse) -> None:
    a, obstacles = request.a, request.obstacles or []
    nearest = out.nearest
    by_index = {r.index: r for r in out.results}
    posed = shapes.draw_bodies(rec, "distance/a", [a], [_label("a", a)], palette.A)
    labels = [
        f"#{i} {o.shape.kind}"
        + (f": {g(by_index[i].distance, 4)} m" if i in by_index else "")
        + (" (nearest)" if i == nearest else "")
        for i, o in enumerate(obstacles)
    ]
    posed += shapes.draw_bodies(rec, "distance/obstacles", obstacles, labels, palette.OBSTACLE)
    shapes.draw_bodies(rec, "distance/nearest", [obstacles[nearest]], [""], palette.B)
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
        ("nearest (index)", str(nearest)),
        ("min distance [m]", g(out.min_distance, 9)),
        ("listed results", str(len(out.results))),
        ("max_distance [m]", str(request.max_distance)),
    ]
    closest = sorted(out.results, key=lambda r: (r.distance, -r.penetration_depth))
    extra = "## Closest listed obstacles\n\n| index | kind | distance [m] | colliding | status |\n"
    extra += "|---|---|---|---|---|\n" + "".join(
        f"| {r.index} | {obstacles[r.index].shape.kind} | {g(r.distance)} "
        f"| {r.colliding} | {r.status} |\n"
        for r in closest[:SUMMARY_OBSTACLES]
    )
    log_summary(rec, f"Distance: {a.shape.kind} vs a scene of {len(obstacles)}", rows, extra)


def _witnesses(rec: Recording, result: PairResult, size: float) -> None:
    """The witness points, the segment between them and, when overlapping, normal × depth."""
    wa, wb = result.witness_a, result.witness_b
    rec.static(
        "distance/witnesses",
        c.points3d(
            [wa, wb],
            labels=["witness a", "witness b"],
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
                palette.NORMAL,
                labels=[f"normal × depth {g(depth)} m"],
            ),
        )
