"""Rerun component batches built straight from numpy: what the drawings log.

Each function mirrors the archetype of the same name (``rr.Points3D(...)`` ...) with the
arguments the drawings use, and returns ``{descriptor: pyarrow array}``, the form that
``rr.log`` and ``rr.send_columns`` hand to the native layer (see :mod:`.writer`). Building the
arrays directly skips the archetypes' Python conversions (attrs converters, per-field
validation): about 50-70 µs per archetype with rerun-sdk 0.41, most of a small recording's
Python time. The Arrow types are Rerun's own (``tests/recording/test_render_components.py``
checks each against the archetype's).

Static batches hold the instances of one row; ``*_column`` functions build one row per sample
(``rr.<Archetype>.columns(...)``), for :meth:`.writer.Recording.columns`.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

import numpy as np
import pyarrow as pa
import rerun as rr

Components = dict[Any, pa.Array]
"""``{rerun ComponentDescriptor: pyarrow array}``: the components of one entity."""

Color = tuple[int, int, int] | tuple[int, int, int, int]

_F32 = pa.field("item", pa.float32(), nullable=False)
VEC3 = pa.list_(_F32, 3)
VEC4 = pa.list_(_F32, 4)
TRIANGLE = pa.list_(pa.field("item", pa.uint32(), nullable=False), 3)
STRIP = pa.list_(pa.field("item", VEC3, nullable=False))
#: ``rr.components.FillMode.Solid`` as Rerun stores it (uint8).
SOLID = 3


@functools.cache
def _descriptor(archetype: type, field: str) -> Any:
    return getattr(archetype, f"descriptor_{field}")()


def _components(archetype: type, **fields: pa.Array | None) -> Components:
    return {_descriptor(archetype, k): v for k, v in fields.items() if v is not None}


# ============================================================================ arrays


def vec3(points: Any) -> pa.Array:
    """[m] points or vectors, shape (n, 3), as float32 (Rerun's precision)."""
    flat = np.ascontiguousarray(points, dtype=np.float32).reshape(-1)
    return pa.FixedSizeListArray.from_arrays(pa.array(flat, type=pa.float32()), type=VEC3)


def quaternions(quats_xyzw: Any) -> pa.Array:
    """Quaternions, shape (n, 4), scalar last (Rerun's order too)."""
    flat = np.ascontiguousarray(quats_xyzw, dtype=np.float32).reshape(-1)
    return pa.FixedSizeListArray.from_arrays(pa.array(flat, type=pa.float32()), type=VEC4)


def floats(values: Any) -> pa.Array:
    return pa.array(np.asarray(values, dtype=np.float32).reshape(-1), type=pa.float32())


def strings(values: Sequence[str]) -> pa.Array:
    return pa.array(values, type=pa.utf8())


def colors(values: Sequence[Color]) -> pa.Array:
    """RGB or RGBA (0-255) per instance, packed as Rerun's ``0xRRGGBBAA`` uint32."""
    return _colors(tuple(tuple(v) for v in values))


@functools.lru_cache(maxsize=256)
def _colors(values: tuple[Color, ...]) -> pa.Array:
    # a few palettes recur in every recording: their arrays are built once (they are immutable)
    packed = [r << 24 | g << 16 | b << 8 | (rest[0] if rest else 255) for r, g, b, *rest in values]
    return pa.array(packed, type=pa.uint32())


def strips(lines: Sequence[Any]) -> pa.Array:
    """Line strips, each an (n_i, 3) array of points."""
    parts = [np.asarray(line, dtype=np.float32).reshape(-1, 3) for line in lines]
    offsets = np.zeros(len(parts) + 1, dtype=np.int32)
    np.cumsum([len(p) for p in parts], out=offsets[1:])
    points = vec3(np.concatenate(parts) if parts else np.zeros((0, 3)))
    return pa.ListArray.from_arrays(pa.array(offsets), points, type=STRIP)


def _per_row(values: pa.Array, rows: int) -> pa.Array:
    """``values`` (``rows * k`` instances) as ``rows`` rows of ``k`` instances each."""
    k = len(values) // rows if rows else 0
    return pa.ListArray.from_arrays(_offsets(rows, k), values)


@functools.lru_cache(maxsize=256)
def _offsets(rows: int, k: int) -> pa.Array:
    """``[0, k, 2k, ...]``: the offsets of ``rows`` rows of ``k`` (few shapes recur)."""
    return pa.array(np.arange(rows + 1, dtype=np.int32) * k)


# ============================================================================ archetypes


def text_document(text: str) -> Components:
    """A Markdown ``rr.TextDocument``."""
    return _components(rr.TextDocument, text=strings([text]), media_type=strings(["text/markdown"]))


def series_lines(
    names: Sequence[str], line_colors: Sequence[Color], widths=None, *, aggregate: bool = True
) -> Components:
    """``rr.SeriesLines``; ``aggregate=False`` (policy ``Off``) keeps every point of a line
    whose points share a time (a vertical line: the default policy averages them)."""
    return _components(
        rr.SeriesLines,
        names=strings(names),
        colors=colors(line_colors),
        widths=None if widths is None else floats(widths),
        aggregation_policy=None if aggregate else pa.array([_AGGREGATION_OFF], type=pa.uint8()),
    )


#: ``rr.components.AggregationPolicy.Off`` as Rerun stores it (uint8).
_AGGREGATION_OFF = 1
#: ``rr.components.MarkerShape`` values by name, as Rerun stores them (uint8).
MARKERS = {"circle": 1, "diamond": 2, "square": 3, "cross": 4, "plus": 5, "up": 6, "down": 7}


def series_points(
    names: Sequence[str],
    point_colors: Sequence[Color],
    marker: str | None,
    size: float | None = None,
) -> Components:
    """``rr.SeriesPoints``: one marker shape (none: the view's default) and size [ui points]
    for every series. Without ``size``, a per-row :func:`marker_sizes_column` sizes them (a
    static size would win over it)."""
    return _components(
        rr.SeriesPoints,
        names=strings(names),
        colors=colors(point_colors),
        markers=None if marker is None else pa.array([MARKERS[marker]] * len(names), pa.uint8()),
        marker_sizes=None if size is None else floats([size] * len(names)),
    )


def state_configuration(values: Sequence[str], state_colors: Sequence[Color]) -> Components:
    """``rr.StateConfiguration``: the colour of each state value of a state timeline lane."""
    return _components(rr.StateConfiguration, values=strings(values), colors=colors(state_colors))


def points3d(
    positions: Any = None, *, radii=None, point_colors=None, labels=None, show_labels=None
) -> Components:
    return _components(
        rr.Points3D,
        positions=None if positions is None else vec3(positions),
        radii=None if radii is None else floats(radii),
        colors=None if point_colors is None else colors(point_colors),
        **_labels(labels, show_labels),
    )


def line_strips3d(lines: Sequence[Any], *, radii=None, line_colors=None, labels=None) -> Components:
    return _components(
        rr.LineStrips3D,
        strips=strips(lines),
        radii=None if radii is None else floats(radii),
        colors=None if line_colors is None else colors(line_colors),
        labels=None if labels is None else strings(labels),
    )


def _labels(labels: Sequence[str] | None, show: bool | None) -> dict[str, pa.Array | None]:
    return {
        "labels": None if labels is None else strings(labels),
        "show_labels": None if show is None else pa.array(np.array([bool(show)])),
    }


def boxes3d(
    half_sizes: Any, *, centers=None, quats_xyzw=None, box_colors=None, solid=False
) -> Components:
    return _components(
        rr.Boxes3D,
        half_sizes=vec3(half_sizes),
        centers=None if centers is None else vec3(centers),
        quaternions=None if quats_xyzw is None else quaternions(quats_xyzw),
        colors=None if box_colors is None else colors(box_colors),
        fill_mode=pa.array([SOLID], type=pa.uint8()) if solid else None,
    )


def ellipsoids3d(half_sizes: Any, centers: Any, quats_xyzw: Any, color: Color) -> Components:
    return _components(
        rr.Ellipsoids3D,
        half_sizes=vec3(half_sizes),
        centers=vec3(centers),
        quaternions=quaternions(quats_xyzw),
        colors=colors([color]),
        fill_mode=pa.array([SOLID], type=pa.uint8()),
    )


def capsules3d(lengths, radii, translations, quats_xyzw, color: Color) -> Components:
    return _components(
        rr.Capsules3D,
        lengths=floats(lengths),
        radii=floats(radii),
        translations=vec3(translations),
        quaternions=quaternions(quats_xyzw),
        colors=colors([color]),
        fill_mode=pa.array([SOLID], type=pa.uint8()),
    )


def cylinders3d(lengths, radii, centers, quats_xyzw, color: Color) -> Components:
    return _components(
        rr.Cylinders3D,
        lengths=floats(lengths),
        radii=floats(radii),
        centers=vec3(centers),
        quaternions=quaternions(quats_xyzw),
        colors=colors([color]),
        fill_mode=pa.array([SOLID], type=pa.uint8()),
    )


def mesh3d(vertices: Any, triangles: Any, *, normals=None, albedo: Color) -> Components:
    flat = np.ascontiguousarray(triangles, dtype=np.uint32).reshape(-1)
    return _components(
        rr.Mesh3D,
        vertex_positions=vec3(vertices),
        triangle_indices=pa.FixedSizeListArray.from_arrays(pa.array(flat), type=TRIANGLE),
        vertex_normals=None if normals is None else vec3(normals),
        albedo_factor=colors([albedo]),
    )


def arrows3d(origins: Any, vectors: Any, color: Color, labels=None) -> Components:
    return _components(
        rr.Arrows3D,
        origins=vec3(origins),
        vectors=vec3(vectors),
        colors=colors([color]),
        labels=None if labels is None else strings(labels),
    )


def transform3d(translation: Any, scale: float | None = None) -> Components:
    return _components(
        rr.Transform3D,
        translation=vec3([translation]),
        scale=None if scale is None else vec3([[scale] * 3]),
    )


def bar_chart(values: Any) -> Components:
    """``rr.BarChart`` of float64 ``values``: a 1-D tensor (shape, no names, an F64 buffer)."""
    v = np.ascontiguousarray(values, dtype=np.float64).reshape(-1)
    descriptor, tensor, empty = _tensor()
    shape = pa.ListArray.from_arrays(
        pa.array([0, 1], pa.int32()), pa.array([len(v)], pa.uint64()), type=tensor.field(0).type
    )
    union = tensor.field("buffer").type
    f64 = [f.name for f in union].index("F64")
    children = list(empty)
    children[f64] = pa.ListArray.from_arrays(
        pa.array([0, len(v)], pa.int32()), pa.array(v), type=union.field(f64).type
    )
    buffers = [None, pa.py_buffer(np.array([union.type_codes[f64]], dtype=np.int8))]
    buffers.append(pa.py_buffer(np.zeros(1, dtype=np.int32)))  # dense: offset 0 in F64
    buffer = pa.Array.from_buffers(union, 1, buffers, children=children)
    names = pa.nulls(1, tensor.field("names").type)
    return {descriptor: pa.StructArray.from_arrays([shape, names, buffer], fields=list(tensor))}


@functools.cache
def _tensor() -> tuple[Any, pa.DataType, tuple[pa.Array, ...]]:
    """``BarChart:values``: its descriptor, Rerun's tensor type, and an empty array of each of
    its buffer's union members. From one conversion by rerun-sdk: its per-call conversion
    (~0.35 ms) looks for optional array libraries every time."""
    (batch,) = rr.BarChart(np.zeros(1)).as_component_batches()
    tensor = batch.as_arrow_array().type
    empty = tuple(pa.array([], type=f.type) for f in tensor.field("buffer").type)
    return batch.component_descriptor(), tensor, empty


# ============================================================================ columns


def scalars_column(values: np.ndarray) -> Components:
    """``values[k, i]``: series ``i`` at sample ``k`` (float64, exact)."""
    v = np.ascontiguousarray(values, dtype=np.float64)
    rows = v.shape[0]
    return _components(rr.Scalars, scalars=_per_row(pa.array(v.reshape(-1)), rows))


def positions_column(points: np.ndarray) -> Components:
    """One ``Points3D`` position per sample, shape (k, 3)."""
    return _components(rr.Points3D, positions=_per_row(vec3(points), len(points)))


def box_centers_column(centers: np.ndarray) -> Components:
    return _components(rr.Boxes3D, centers=_per_row(vec3(centers), len(centers)))


def translation_column(translations: np.ndarray) -> Components:
    """One ``Transform3D`` translation per sample, shape (k, 3)."""
    return _components(rr.Transform3D, translation=_per_row(vec3(translations), len(translations)))


def marker_sizes_column(sizes: np.ndarray) -> Components:
    """``sizes[k, i]``: the marker size [ui points] of series ``i`` at row ``k`` (0: none)."""
    v = np.ascontiguousarray(sizes, dtype=np.float32)
    return _components(rr.SeriesPoints, marker_sizes=_per_row(floats(v), v.shape[0]))


def state_change_column(states: Sequence[str]) -> Components:
    """One ``StateChange`` per sample: the lane is in ``states[k]`` from sample ``k`` on."""
    return _components(rr.StateChange, state=_per_row(strings(states), len(states)))


def text_log_column(texts: Sequence[str]) -> Components:
    """One INFO ``TextLog`` line per sample."""
    n = len(texts)
    return _components(
        rr.TextLog,
        text=_per_row(strings(texts), n),
        level=_per_row(strings(["INFO"] * n), n),
    )
