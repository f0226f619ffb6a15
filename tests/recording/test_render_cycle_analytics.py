# ruff: noqa: F401, F811 (the fixtures are imported from test_render_support)
"""/cycle-time's planner answers in its recording (SPEC §16, issue 16 item 5), read back: the
classes' zones on the rack face, the cycle-time distribution with the percentiles, the queue's
response curve.

The oracle of the distribution is a Monte Carlo of the single command under random storage
with constant velocities: a location uniform on the face, ``S = 2 max(x/v_x, z/v_z) + 2 T_LU``.
"""

from __future__ import annotations

import numpy as np

from service.recording.render import layouts, palette
from service.recording.render.cycle_analytics import BINS, CHART
from tests.recording.test_render_support import close32, job_for, record, renderer, service

RACK = {"rack": {"length": 100.0, "height": 30.0},
        "max_velocity": {"horizontal": 3.0, "vertical": 1.0}, "load_unload_time": 10.0}  # fmt: skip
CLASSES = [{"name": "A", "space_share": 0.2, "request_share": 0.8},
           {"name": "B", "space_share": 0.3, "request_share": 0.15},
           {"name": "C", "space_share": 0.5, "request_share": 0.05}]  # fmt: skip


def bars(rec) -> tuple[np.ndarray, np.ndarray]:
    """(left edges, heights) of the distribution's bars, in the chart's units, left to right."""
    half = np.asarray(rec.value("/analytics/distribution/chart/bars", "Boxes2D:half_sizes"))
    centre = np.asarray(rec.value("/analytics/distribution/chart/bars", "Boxes2D:centers"))
    order = np.argsort(centre[:, 0])
    return (centre[:, 0] - half[:, 0])[order], (2 * half[:, 1])[order]


def test_the_distribution_is_the_monte_carlo_one_and_the_percentiles_sit_on_it(
    service, renderer, tmp_path
):
    body = {**RACK, "percentiles": [50, 95]}
    out, rec = record(service, renderer, tmp_path, "cycle-time", body)
    assert layouts.key("cycle-time", job_for(service, "cycle-time", body)[1].response) == (
        "cycle-time+analytics"
    )
    left, heights = bars(rec)
    assert left.size == BINS
    p = heights / heights.sum()  # the bars' probabilities (their sum is 1)
    rng = np.random.default_rng(7)
    x, z = rng.uniform(0, 100.0, 10**6), rng.uniform(0, 30.0, 10**6)
    s = 2 * np.maximum(x / 3.0, z / 1.0) + 2 * 10.0
    t_max = max(100.0 / 3.0, 30.0)
    edges = np.linspace(20.0, 20.0 + 2 * t_max, BINS + 1)
    mc = np.histogram(s, edges)[0] / s.size
    assert np.abs(p - mc).max() < 0.002  # 4 sigma of a bin's binomial error is < 0.0015
    # each percentile's line: the drawn mass left of it is its level (within the bin it cuts)
    lines = rec.value("/analytics/distribution/chart/percentiles", "LineStrips2D:strips")
    labels = rec.value("/analytics/distribution/chart/percentiles", "Points2D:labels")
    assert labels[:2] == [f"SC p50 {out['percentiles']['single'][0]:.4g} s",
                          f"SC p95 {out['percentiles']['single'][1]:.4g} s"]  # fmt: skip
    assert labels[2].startswith("DC p50") and len(lines) == 4
    width = left[1] - left[0]
    for line, level in zip(lines[:2], (0.5, 0.95), strict=True):
        x_line = np.asarray(line)[0, 0]
        k = int((x_line - left[0]) // width)
        below = p[:k].sum() + p[k] * ((x_line - left[k]) / width)
        assert abs(below - level) < 0.01
    # and the response's percentiles are the Monte Carlo's quantiles
    assert np.allclose(out["percentiles"]["single"], np.quantile(s, [0.5, 0.95]), atol=0.1)


def test_classes_colour_their_zones_on_the_face(service, renderer, tmp_path):
    body = {**RACK, "storage": "class", "classes": CLASSES}
    out, rec = record(service, renderer, tmp_path, "cycle-time", body)
    outlines = rec.value("/rack/face/zones", "LineStrips2D:strips")
    assert len(outlines) == 3
    for drawn, cls in zip(outlines, out["classes"], strict=True):
        assert close32(np.asarray(drawn)[:-1], cls["zone"]["outline"])
    colors = rec.value("/rack/face/zones", "LineStrips2D:colors")
    assert len(set(colors)) == 3
    labels = rec.value("/rack/face/zones", "Points2D:labels")
    assert labels[0].startswith("A: 20% space, 80% requests, SC ")
    assert "| storage | class |" in rec.text("/summary")
    # the fill: strokes inside each zone's band (outside its inner rectangle), in its colour
    strokes = rec.value("/rack/face/zones/fill", "LineStrips2D:strips")
    stroke_colors = rec.value("/rack/face/zones/fill", "LineStrips2D:colors")
    assert len(strokes) > 3 and len(set(stroke_colors)) == 3
    for stroke, color in zip(strokes, stroke_colors, strict=True):
        (x0, z), (x1, _) = np.asarray(stroke)
        k = colors.index(color | 0xFF)  # the class of that colour, drawn translucent
        zone = out["classes"][k]["zone"]
        (xi, zi), (xo, zo) = zone["inner_corner"], zone["outer_corner"]
        assert z < zo and abs(x1 - xo) < 1e-4  # within the band, to its outer edge
        assert abs(x0 - (xi if z < zi else 0.0)) < 1e-4  # from the inner rectangle's edge
    # class-based storage concentrates the requests near the I/O point: more short cycles
    _, random_rec = record(service, renderer, tmp_path, "cycle-time", {**RACK, "percentiles": [50]})
    p_class = bars(rec)[1] / bars(rec)[1].sum()
    p_random = bars(random_rec)[1] / bars(random_rec)[1].sum()
    assert p_class[: BINS // 4].sum() > p_random[: BINS // 4].sum() + 0.2


def test_the_response_curve_marks_the_rate_asked_and_the_limits(service, renderer, tmp_path):
    body = {**RACK, "arrival_rate": 40.0}
    out, rec = record(service, renderer, tmp_path, "cycle-time", body)
    q = out["queue"]
    curve, *verticals = rec.value("/analytics/queue/chart/curve", "LineStrips2D:strips")
    curve = np.asarray(curve)
    rate = np.array([pt["rate"] for pt in q["response_curve"]])
    response = np.array([pt["mean_response"] for pt in q["response_curve"]])
    # the drawn curve is the response's, scaled to the chart: same shape, x by max_rate
    assert close32(curve[:, 0], rate / q["max_rate"] * CHART[0])
    assert close32(curve[:, 1] / curve[-1, 1], response / response[-1])
    assert np.all(np.diff(curve[:, 1]) > 0)
    assert len(verticals) == 2  # the doubling rate, the max rate (at the chart's right edge)
    assert close32(np.asarray(verticals[1])[:, 0], [CHART[0], CHART[0]])
    labels = rec.value("/analytics/queue/chart/curve", "Points2D:labels")
    assert labels[0] == f"response ×2 {q['doubling_rate']:.4g} /h"
    assert labels[-1].startswith(f"asked 40 /h: {q['mean_response']:.4g} s")
    summary = rec.text("/summary")
    assert f"| max rate, response ×2 at [1/h] | {q['max_rate']:.4g}, " in summary
    colors = rec.value("/analytics/queue/chart/curve", "Points2D:colors")
    r, g, b = palette.NOW
    assert colors[-1] == (r << 24) | (g << 16) | (b << 8) | 0xFF
