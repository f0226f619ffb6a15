"""Rerun 2D component batches built straight from numpy (see :mod:`.components` for why).

The 2D views (the /cycle-time rack face and job bars, a planar /simulate) are orthographic and
fit their contents to the panel, which a 3D view with a fixed camera does not. Rerun's 2D space
has y down; the drawings put their scene under an entity scaled by ``(1, -1, 1)``
(:func:`y_up`) so that their data stay in the scene's own coordinates, y (or z) up.

Radii are in scene units when positive and in ui points when negative (Rerun's convention):
outlines and marks keep their on-screen size at any zoom.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

import numpy as np
import pyarrow as pa
import rerun as rr

from service.recording.render.components import (
    Color,
    Components,
    _components,
    _labels,
    _per_row,
    colors,
    floats,
    strings,
    vec3,
)

_F32 = pa.field("item", pa.float32(), nullable=False)
VEC2 = pa.list_(_F32, 2)
STRIP2 = pa.list_(pa.field("item", VEC2, nullable=False))


def vec2(points: Any) -> pa.Array:
    """Points or vectors, shape (n, 2), as float32 (Rerun's precision)."""
    flat = np.ascontiguousarray(points, dtype=np.float32).reshape(-1)
    return pa.FixedSizeListArray.from_arrays(pa.array(flat, type=pa.float32()), type=VEC2)


def strips2(lines: Sequence[Any]) -> pa.Array:
    """Line strips, each an (n_i, 2) array of points."""
    parts = [np.asarray(line, dtype=np.float32).reshape(-1, 2) for line in lines]
    offsets = np.zeros(len(parts) + 1, dtype=np.int32)
    np.cumsum([len(p) for p in parts], out=offsets[1:])
    points = vec2(np.concatenate(parts) if parts else np.zeros((0, 2)))
    return pa.ListArray.from_arrays(pa.array(offsets), points, type=STRIP2)


def _order(draw_order: float | None) -> pa.Array | None:
    return None if draw_order is None else floats([draw_order])


@functools.cache
def y_up() -> Components:
    """``rr.Transform3D(scale=[1, -1, 1])``: the scene below it is drawn with y up."""
    return _components(rr.Transform3D, scale=vec3([[1.0, -1.0, 1.0]]))


def points2d(
    positions: Any = None,
    *,
    radii=None,
    point_colors=None,
    labels=None,
    show_labels=None,
    draw_order: float | None = None,
) -> Components:
    return _components(
        rr.Points2D,
        positions=None if positions is None else vec2(positions),
        radii=None if radii is None else floats(radii),
        colors=None if point_colors is None else colors(point_colors),
        draw_order=_order(draw_order),
        **_labels(labels, show_labels),
    )


def line_strips2d(
    lines: Sequence[Any],
    *,
    radii=None,
    line_colors=None,
    labels=None,
    draw_order: float | None = None,
) -> Components:
    return _components(
        rr.LineStrips2D,
        strips=strips2(lines),
        radii=None if radii is None else floats(radii),
        colors=None if line_colors is None else colors(line_colors),
        labels=None if labels is None else strings(labels),
        draw_order=_order(draw_order),
    )


def boxes2d(
    half_sizes: Any, centers: Any, *, radii=None, box_colors=None, draw_order=None
) -> Components:
    return _components(
        rr.Boxes2D,
        half_sizes=vec2(half_sizes),
        centers=vec2(centers),
        radii=None if radii is None else floats(radii),
        colors=None if box_colors is None else colors(box_colors),
        draw_order=_order(draw_order),
    )


def arrows2d(
    origins: Any, vectors: Any, color: Color, radii=None, draw_order: float | None = None
) -> Components:
    return _components(
        rr.Arrows2D,
        origins=vec2(origins),
        vectors=vec2(vectors),
        colors=colors([color]),
        radii=None if radii is None else floats(radii),
        draw_order=_order(draw_order),
    )


def positions2d_column(points: np.ndarray) -> Components:
    """One ``Points2D`` position per sample, shape (k, 2)."""
    return _components(rr.Points2D, positions=_per_row(vec2(points), len(points)))
