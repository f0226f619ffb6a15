"""The component batches of ``service.recording.render.components`` are Rerun's own.

Each builder is compared with the archetype rerun-sdk builds from the same arguments: the
same descriptors, Arrow types (nullability included) and values. A type that drifted would
be logged all the same and then not drawn by the viewer, so this is checked here, not seen.
"""

from __future__ import annotations

import numpy as np
import pytest
import rerun as rr

from service.recording.render import components as c
from service.recording.render import components2d as c2

RGB, RGBA = (1, 2, 3), (10, 20, 30, 255)
P = [[1.0, 2.0, 3.0], [4.0, 5.0, 6.5]]
Q = [[0.0, 0.0, 0.0, 1.0], [0.0, 0.3826834, 0.0, 0.9238795]]
P2 = [[1.0, 2.0], [4.0, 5.5]]
SOLID = rr.components.FillMode.Solid

STATIC = [
    ("text", c.text_document("# x"), rr.TextDocument("# x", media_type=rr.MediaType.MARKDOWN)),
    ("series", c.series_lines(["a", "b"], [RGB, RGBA], [2.0, 1.0]),
     rr.SeriesLines(names=["a", "b"], colors=[RGB, RGBA], widths=[2.0, 1.0])),
    ("points", c.points3d(P, radii=[0.5], point_colors=[RGB], labels=["a", "b"], show_labels=False),
     rr.Points3D(P, radii=[0.5], colors=[RGB], labels=["a", "b"], show_labels=False)),
    ("points style", c.points3d(radii=[0.5], point_colors=[RGB], labels=["now"]),
     rr.Points3D.from_fields(radii=[0.5], colors=[RGB], labels=["now"])),
    ("strips", c.line_strips3d([P, P[:1]], radii=[0.1], line_colors=[RGB], labels=["l", "m"]),
     rr.LineStrips3D([P, P[:1]], radii=[0.1], colors=[RGB], labels=["l", "m"])),
    ("boxes", c.boxes3d(P, centers=P, quats_xyzw=Q, box_colors=[RGBA], solid=True),
     rr.Boxes3D(half_sizes=P, centers=P, quaternions=Q, colors=[RGBA], fill_mode=SOLID)),
    ("ellipsoids", c.ellipsoids3d(P, P, Q, RGBA),
     rr.Ellipsoids3D(half_sizes=P, centers=P, quaternions=Q, colors=[RGBA], fill_mode=SOLID)),
    ("capsules", c.capsules3d([1.0, 2.0], [0.2, 0.3], P, Q, RGBA),
     rr.Capsules3D(lengths=[1.0, 2.0], radii=[0.2, 0.3], translations=P, quaternions=Q,
                   colors=[RGBA], fill_mode=SOLID)),
    ("cylinders", c.cylinders3d([1.0, 2.0], [0.2, 0.3], P, Q, RGBA),
     rr.Cylinders3D(lengths=[1.0, 2.0], radii=[0.2, 0.3], centers=P, quaternions=Q,
                    colors=[RGBA], fill_mode=SOLID)),
    ("mesh", c.mesh3d([*P, [0, 0, 1]], [[0, 1, 2]], normals=[[0, 0, 1]] * 3, albedo=RGBA),
     rr.Mesh3D(vertex_positions=[*P, [0, 0, 1]], triangle_indices=[[0, 1, 2]],
               vertex_normals=[[0, 0, 1]] * 3, albedo_factor=RGBA)),
    ("arrows", c.arrows3d(P, P, RGB, ["n", "m"]),
     rr.Arrows3D(origins=P, vectors=P, colors=[RGB], labels=["n", "m"])),
    ("transform", c.transform3d([1, 2, 3], 0.5), rr.Transform3D(translation=[1, 2, 3], scale=0.5)),
    ("bar chart", c.bar_chart([3.0, 1.5, 2.0]), rr.BarChart(np.array([3.0, 1.5, 2.0]))),
    ("series unaggregated", c.series_lines(["a"], [RGB], [1.5], aggregate=False),
     rr.SeriesLines(names=["a"], colors=[RGB], widths=[1.5], aggregation_policy="Off")),
    ("series points", c.series_points(["a", "b"], [RGB, RGBA], "diamond", 6.0),
     rr.SeriesPoints(names=["a", "b"], colors=[RGB, RGBA], markers=["diamond", "diamond"],
                     marker_sizes=[6.0, 6.0])),
    ("series points unsized", c.series_points(["a"], [RGB], "circle"),
     rr.SeriesPoints(names=["a"], colors=[RGB], markers=["circle"])),
    ("state configuration", c.state_configuration(["x", "y"], [RGB, RGBA]),
     rr.StateConfiguration(values=["x", "y"], colors=[RGB, RGBA])),
    ("y up", c2.y_up(), rr.Transform3D(scale=[1, -1, 1])),
    ("points 2d", c2.points2d(P2, radii=[-2.0], point_colors=[RGB], labels=["a", "b"],
                             show_labels=True, draw_order=5.0),
     rr.Points2D(P2, radii=[-2.0], colors=[RGB], labels=["a", "b"], show_labels=True,
                 draw_order=5.0)),
    ("strips 2d", c2.line_strips2d([P2, P2[:1]], radii=[0.1], line_colors=[RGB], labels=["l", "m"],
                                   draw_order=1.0),
     rr.LineStrips2D([P2, P2[:1]], radii=[0.1], colors=[RGB], labels=["l", "m"], draw_order=1.0)),
    ("boxes 2d", c2.boxes2d(P2, P2, radii=[-1.0], box_colors=[RGBA], draw_order=2.0),
     rr.Boxes2D(half_sizes=P2, centers=P2, radii=[-1.0], colors=[RGBA], draw_order=2.0)),
    ("arrows 2d", c2.arrows2d(P2, P2, RGB, radii=[-1.0]),
     rr.Arrows2D(origins=P2, vectors=P2, colors=[RGB], radii=[-1.0])),
]  # fmt: skip

T = np.array([[0.0, 1.0], [2.0, 3.0], [4.0, 5.0]])
COLUMNS = [
    ("scalars", c.scalars_column(T), rr.Scalars.columns(scalars=T)),
    ("positions", c.positions_column(np.c_[T, T[:, :1]]),
     rr.Points3D.columns(positions=np.c_[T, T[:, :1]])),
    ("box centers", c.box_centers_column(np.c_[T, T[:, :1]]),
     rr.Boxes3D.columns(centers=np.c_[T, T[:, :1]])),
    ("translations", c.translation_column(np.c_[T, T[:, :1]]),
     rr.Transform3D.columns(translation=np.c_[T, T[:, :1]])),
    ("text log", c.text_log_column(["a", "b", "c"]),
     rr.TextLog.columns(text=["a", "b", "c"], level=["INFO"] * 3)),
    ("marker sizes", c.marker_sizes_column(T), rr.SeriesPoints.columns(marker_sizes=T.reshape(-1)
                                                                       ).partition([2] * 3)),
    ("state change", c.state_change_column(["a", "b", "c"]),
     rr.StateChange.columns(state=["a", "b", "c"])),
    ("positions 2d", c2.positions2d_column(T), rr.Points2D.columns(positions=T)),
]  # fmt: skip


def as_table(batches) -> dict:
    return {str(d): (a.type, a.to_pylist()) for d, a in batches}


@pytest.mark.parametrize(("name", "ours", "theirs"), STATIC, ids=[s[0] for s in STATIC])
def test_static_batches_equal_rerun_archetypes(name, ours, theirs):
    want = as_table(
        (b.component_descriptor(), b.as_arrow_array()) for b in theirs.as_component_batches()
    )
    assert as_table(ours.items()) == want


@pytest.mark.parametrize(("name", "ours", "theirs"), COLUMNS, ids=[s[0] for s in COLUMNS])
def test_columns_equal_rerun_columns(name, ours, theirs):
    want = as_table((col.component_descriptor(), col.as_arrow_array()) for col in theirs)
    assert as_table(ours.items()) == want


def test_colours_pack_as_rgba():
    assert c.colors([(1, 2, 3), (255, 0, 0, 128)]).to_pylist() == [0x010203FF, 0xFF000080]
