"""A labelled bar chart in a 2D view: the /cycle-time jobs' cycle times.

rerun-sdk 0.41's bar chart names neither its bars nor their values (its legend is the entity
path), and one entity per bar puts escaped paths in the legend. So the bars are drawn in a
2D view under ``<path>`` (y up, :func:`.components2d.y_up`): ``<path>/bars`` (an outline per
bar in its job's colour, the colour of the job's path on the rack face, and its name and
value above it), ``<path>/fill`` (the baseline, and the bars' inside: 2D views have no filled
shapes, so a few vertical strokes, shortened by their radius so that their round caps stay
inside the outline). Heights are scaled to the chart (the values are in the
labels); at most :data:`MAX_BARS` bars, and labels only while they fit side by side.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from service.recording.render import components2d as c2
from service.recording.render import palette
from service.recording.render.components import Color
from service.recording.render.writer import Recording

#: Most bars drawn (the rest are in the Summary and the Response).
MAX_BARS = 40
#: Bars whose labels are drawn (beyond, the bars are too narrow for them).
MAX_LABELLED = 12
#: Strokes filling one bar.
FILL_STROKES = 6
WIDTH = 0.7  # of a bar's slot (1 unit)


def draw_bars(
    rec: Recording,
    path: str,
    values: Sequence[float],
    names: Sequence[str],
    colors: Sequence[Color],
    unit: str,
) -> None:
    """Bars of ``values`` (>= 0) named ``names``, in ``colors``, values in ``unit``."""
    v = np.asarray(values[:MAX_BARS], dtype=np.float64)
    n = v.size
    if n == 0:
        return
    height = max(1.5, 0.5 * n)  # about the panel's aspect, whatever the count
    top = float(v.max()) or 1.0
    h = v / top * height
    x = np.arange(n, dtype=np.float64)
    rec.static(path, c2.y_up())
    r = WIDTH / (2 * FILL_STROKES)
    offsets = (np.arange(FILL_STROKES) + 0.5) * 2 * r - WIDTH / 2
    strokes, stroke_colors, radii = [[[-0.6, 0.0], [n - 0.4, 0.0]]], [palette.RACK_EDGE], [-1.0]
    for k in range(n):
        if h[k] > 2 * r:
            for dx in offsets:
                strokes.append([[x[k] + dx, r], [x[k] + dx, h[k] - r]])
                stroke_colors.append((*colors[k][:3], 110))
                radii.append(r)
    rec.static(
        f"{path}/fill",  # the baseline, then the strokes that fill the bars
        c2.line_strips2d(strokes, radii=radii, line_colors=stroke_colors, draw_order=2),
    )
    rec.static(
        f"{path}/bars",  # the outlines, and the labels above them
        c2.boxes2d(
            np.c_[np.full(n, WIDTH / 2), h / 2],
            np.c_[x, h / 2],
            radii=[-1.5],
            box_colors=list(colors[:n]),
            draw_order=3,
        ),
        c2.points2d(
            np.c_[x, h + 0.3 * height],  # a label hangs below its point
            radii=[0.0],
            labels=[f"{name}\n{value:.4g} {unit}" for name, value in zip(names, v, strict=False)],
            show_labels=n <= MAX_LABELLED,
            point_colors=list(colors[:n]),
        ),
    )
