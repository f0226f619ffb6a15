"""``/cycle-time``'s planner answers (SPEC §16) in its recording: the storage classes on the
rack face, the cycle-time distribution with its percentiles, the queue's response curve.

- ``/rack/face/zones``: each class's zone (the response's ``classes[k].zone``: the band between
  two corner rectangles) filled with horizontal strokes (2D views have no filled shapes) and
  outlined in the class's colour, its name, shares and expected single cycle at its far corner;
- ``/analytics/distribution/chart``: the single-command cycle time ``S = 2R + 2 T_LU`` under the
  storage policy: the probability of each of :data:`BINS` bins from core's closed-form CDF of
  the one-way time ``R`` (``core.asrs.storage.Demand.cdf``), as bars; with ``percentiles``, a
  vertical line at each of the response's single- and dual-command percentiles (dual in the
  FEM colour: its distribution is not drawn, a double integral per point);
- ``/analytics/queue/chart``: with ``arrival_rate``, the response curve (mean response against the
  arrival rate, the response's 20 points to 0.95 ``max_rate``), the rate asked (a point, its
  mean response), ``doubling_rate`` and ``max_rate`` (vertical lines).

The charts are drawn in a box of :data:`CHART`, y up (the transform is on ``.../chart``: a
view ignores its origin's own), their axes' values as tick labels. :func:`summary` gives the
Summary's rows of these answers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from core.asrs.cycle_time import AxisTravel
from core.asrs.distributions import Face
from core.asrs.storage import Demand
from schemas.cycle_time import CycleTimeRequest, CycleTimeResponse
from service.mappers import storage_policy
from service.recording.render import components2d as c2
from service.recording.render import palette
from service.recording.render.components import Color
from service.recording.render.documents import g
from service.recording.render.writer import Recording

#: Bars of the distribution.
BINS = 40
#: [-] width and height of a chart's box (the panel's aspect, about).
CHART = (1.6, 1.0)
#: Tick labels per chart axis.
TICKS = 5
#: Strokes filling one zone (from its floor to its top).
ZONE_STROKES = 24


def shows(out: CycleTimeResponse) -> bool:
    """Whether the response has planner answers to draw (the layout with their charts)."""
    return out.storage != "random" or out.percentiles is not None or out.queue is not None


def draw(rec: Recording, request: CycleTimeRequest, out: CycleTimeResponse) -> None:
    if out.classes:
        draw_zones(rec, out)
    t, p = single_cycle_histogram(request, out)
    _distribution(rec, request, out, t, p)
    if out.queue is not None:
        _queue(rec, out)


def crane_axes(out: CycleTimeResponse) -> tuple[AxisTravel, AxisTravel]:
    """The crane's horizontal and vertical axes with the speeds and accelerations the response
    says were used (constant velocity without accelerations)."""
    acc = out.max_acceleration
    return (
        AxisTravel(out.max_velocity.horizontal, acc.horizontal if acc else math.inf),
        AxisTravel(out.max_velocity.vertical, acc.vertical if acc else math.inf),
    )


def single_cycle_histogram(
    request: CycleTimeRequest, out: CycleTimeResponse
) -> tuple[np.ndarray, np.ndarray]:
    """(bin edges [s] (BINS + 1), probabilities (BINS)) of the single-command cycle time, under
    the request's storage policy (a stored request: it was valid)."""
    face = Face(out.rack.length, out.rack.height, *crane_axes(out))
    demand = Demand(face, storage_policy(request))
    r = np.linspace(0.0, face.t_max, BINS + 1)
    cdf = demand.cdf(r)
    cdf[0], cdf[-1] = 0.0, 1.0  # every request is within [0, t_max]
    return 2.0 * r + 2.0 * out.load_unload_time, np.diff(cdf)


class _Chart:
    """A chart's box: data (x in [x0, x1], y in [0, y1]) to the box's coordinates."""

    def __init__(self, x0: float, x1: float, y1: float) -> None:
        self.x0, self.x1 = x0, x1 if x1 > x0 else x0 + 1.0
        self.y1 = y1 if y1 > 0 else 1.0

    def xy(self, x, y) -> np.ndarray:
        w, h = CHART
        return np.c_[
            (np.asarray(x, dtype=float) - self.x0) / (self.x1 - self.x0) * w,
            np.asarray(y, dtype=float) / self.y1 * h,
        ]

    def frame(self, rec: Recording, path: str, x_unit: str, y_unit: str, y_scale=1.0) -> None:
        """The axes and their tick labels (``y`` ticks shown times ``y_scale``)."""
        w, h = CHART
        xs = np.linspace(self.x0, self.x1, TICKS)
        ys = np.linspace(0.0, self.y1, TICKS)
        ticks = [*self.xy(xs, np.full(TICKS, -0.06 * self.y1)),
                 *self.xy(np.full(TICKS, self.x0 - 0.1 * (self.x1 - self.x0)), ys)]  # fmt: skip
        labels = [f"{x:.4g}" for x in xs] + [f"{y * y_scale:.3g}" for y in ys]
        labels[TICKS - 1] += f" {x_unit}"
        labels[-1] += f" {y_unit}"
        rec.static(path, c2.y_up())
        rec.static(
            f"{path}/axes",
            c2.line_strips2d([[[0, h], [0, 0], [w, 0]]], line_colors=[palette.RACK_EDGE],
                             radii=[-1.0], draw_order=1),
            c2.points2d(ticks, radii=[0.0], labels=labels, show_labels=True,
                        point_colors=[palette.RACK_LABEL]),
        )  # fmt: skip

    def vertical(self, x: float, color: Color) -> list[list[float]]:
        (a, _), (b, top) = self.xy([x, x], [0.0, self.y1])
        return [[a, 0.0], [b, top]]


def draw_zones(rec: Recording, out: CycleTimeResponse) -> None:
    """Each class's zone on the rack face: filled, outlined and labelled in its colour."""
    strokes, stroke_colors, outlines, colors, anchors, labels = [], [], [], [], [], []
    height = out.rack.height
    for k, cls in enumerate(out.classes):
        color = palette.axis(k)
        zone = cls.zone
        (xi, zi), (xo, zo) = zone.inner_corner, zone.outer_corner
        for z in (np.arange(ZONE_STROKES) + 0.5) / ZONE_STROKES * height:
            if z < zo:  # the band: outside the inner rectangle, inside the outer one
                strokes.append([[xi if z < zi else 0.0, z], [xo, z]])
                stroke_colors.append((*color, 70))
        outlines.append([*zone.outline, zone.outline[0]])
        colors.append(color)
        anchors.append((0.5 * (xi + xo) if zi > 0 else 0.5 * xo, 0.5 * (zi + zo)))
        labels.append(
            f"{cls.name}: {cls.space_share:.0%} space, {cls.request_share:.0%} requests, "
            f"SC {g(cls.single_command, 4)} s"
        )
    if strokes:
        rec.static(
            "rack/face/zones/fill",
            c2.line_strips2d(strokes, line_colors=stroke_colors, radii=[-2.5], draw_order=0.5),
        )
    rec.static(
        "rack/face/zones",
        c2.line_strips2d(outlines, line_colors=colors, radii=[-1.5], draw_order=1.5),
        c2.points2d(anchors, radii=[0.0], labels=labels, show_labels=True, point_colors=colors),
    )


def _distribution(
    rec: Recording,
    request: CycleTimeRequest,
    out: CycleTimeResponse,
    edges: np.ndarray,
    p: np.ndarray,
) -> None:
    """The single cycle's histogram and the percentiles as vertical lines."""
    dual = list(out.percentiles.dual) if out.percentiles is not None else []
    right = max([float(edges[-1]), *dual])
    chart = _Chart(float(edges[0]), right, float(p.max()) * 1.15)
    chart.frame(rec, "analytics/distribution/chart", "s", "%", y_scale=100.0)
    lo, hi = chart.xy(edges[:-1], p), chart.xy(edges[1:], p)
    rec.static(
        "analytics/distribution/chart/bars",
        c2.boxes2d(
            np.c_[(hi[:, 0] - lo[:, 0]) / 2, lo[:, 1] / 2],
            np.c_[(hi[:, 0] + lo[:, 0]) / 2, lo[:, 1] / 2],
            radii=[-1.0],
            box_colors=[palette.axis(0)],
            draw_order=2,
        ),
    )
    if out.percentiles is None:
        return
    lines, colors, labels, tops = [], [], [], []
    for kind, values, color in (("SC", out.percentiles.single, palette.NOW),
                                ("DC", dual, palette.FEM)):  # fmt: skip
        for level, value in zip(request.percentiles, values, strict=True):
            lines.append(chart.vertical(value, color))
            colors.append(color)
            labels.append(f"{kind} p{level:g} {g(value, 4)} s")
            tops.append(lines[-1][1])
    rec.static(
        "analytics/distribution/chart/percentiles",
        c2.line_strips2d(lines, line_colors=colors, radii=[-1.5], draw_order=3),
        c2.points2d(_staggered(tops), radii=[0.0], labels=labels, show_labels=True,
                    point_colors=colors),
    )  # fmt: skip


def _staggered(tops: Sequence[Sequence[float]]) -> list[tuple[float, float]]:
    """Label anchors at the lines' tops, every other one lower (neighbours apart)."""
    h = CHART[1]
    return [(x, y - (0.08 * h if i % 2 else 0.0)) for i, (x, y) in enumerate(tops)]


def _queue(rec: Recording, out: CycleTimeResponse) -> None:
    """The response curve, the rate asked, the doubling and the maximum rates."""
    q = out.queue
    assert q is not None
    rate = np.array([pt.rate for pt in q.response_curve])
    response = np.array([pt.mean_response for pt in q.response_curve])
    top = max(float(response.max()) if response.size else 1.0, q.mean_response or 0.0)
    chart = _Chart(0.0, q.max_rate, top * 1.1)
    chart.frame(rec, "analytics/queue/chart", "/h", "s")
    curve = chart.xy(np.r_[0.0, rate], np.r_[response[0] if response.size else 0.0, response])
    lines, colors = [curve[1:]], [palette.axis(0)]
    marks, labels, mark_colors = [], [], []
    for x, name, color in ((q.doubling_rate, "response ×2", palette.SEGMENT),
                           (q.max_rate, "max rate", palette.CONTACT)):  # fmt: skip
        if x is not None:
            lines.append(chart.vertical(x, color))
            colors.append(color)
            marks.append(lines[-1][1])
            labels.append(f"{name} {g(x, 4)} /h")
            mark_colors.append(color)
    if q.mean_response is not None:
        marks.append(tuple(chart.xy([q.arrival_rate], [q.mean_response])[0]))
        labels.append(f"asked {g(q.arrival_rate, 4)} /h: {g(q.mean_response, 4)} s, "
                      f"ρ {g(q.utilisation, 3)}")  # fmt: skip
        mark_colors.append(palette.NOW)
    rec.static(
        "analytics/queue/chart/curve",
        c2.line_strips2d(lines, line_colors=colors, radii=[-1.5], draw_order=2),
        c2.points2d(_staggered(marks), radii=[-4.0], labels=labels, show_labels=True,
                    point_colors=mark_colors, draw_order=3),
    )  # fmt: skip


def summary(out: CycleTimeResponse) -> list[tuple[str, str]]:
    """The Summary's rows of these answers: storage, percentiles, dwell point, queue (the
    classes' figures are on the face)."""
    rows = [("storage", out.storage)]
    if out.percentiles is not None and out.percentiles.single:
        sc = ", ".join(g(v, 4) for v in out.percentiles.single)
        dc = ", ".join(g(v, 4) for v in out.percentiles.dual)
        rows.append(("percentiles SC / DC [s]", f"**{sc} / {dc}**"))
    if out.dwell is not None and out.dwell.dwell_point != "io":
        rows.append((f"dwell {out.dwell.dwell_point}: retrieval [s]",
                     g(out.dwell.retrieval_response, 4)))  # fmt: skip
    q = out.queue
    if q is not None:
        response = "saturated" if q.mean_response is None else f"{g(q.mean_response, 4)} s"
        rows.append((f"at {g(q.arrival_rate, 4)} /h: ρ, mean response",
                     f"{g(q.utilisation, 3)}, **{response}**"))  # fmt: skip
        doubling = "—" if q.doubling_rate is None else g(q.doubling_rate, 4)
        rows.append(("max rate, response ×2 at [1/h]", f"{g(q.max_rate, 4)}, {doubling}"))
    return rows
