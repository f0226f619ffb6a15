"""``pack_bodies``: a scene from columns packs the rows ``Body`` packs, and fails as it fails."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidInput
from core.geometry import Body, Obstacles, pack_bodies, scene_distance
from core.geometry import shapes as sh
from core.geometry.packing import shape_of

N = 3_000


def columns(n: int, seed: int) -> dict[str, np.ndarray]:
    """Random bodies of every kind, a fifth with a linear map, a third with a margin."""
    rng = np.random.default_rng(seed)
    codes = rng.integers(0, 8, size=n)
    codes[:8] = np.arange(8)
    counts = np.where(np.isin(codes, [sh.S_HULL, sh.S_POLYGON]), rng.integers(1, 12, size=n), 0)
    vertices = rng.uniform(-1, 1, size=(int(counts.sum()), 3))
    linear = np.eye(3) + 0.4 * rng.normal(size=(n, 3, 3))
    return {
        "codes": codes,
        "params": rng.uniform(0.05, 1.0, size=(n, 4)),
        "positions": rng.uniform(-6, 6, size=(n, 3)),
        "quats_xyzw": rng.normal(size=(n, 4)),
        "linear": linear,
        "has_linear": rng.random(n) < 0.2,
        "margins": np.where(rng.random(n) < 0.3, rng.uniform(0, 0.2, size=n), 0.0),
        "vertices": vertices,
        "vertex_counts": counts,
    }


def bodies_one_by_one(c: dict[str, np.ndarray]) -> list[Body]:
    counts = c["vertex_counts"]
    offsets = np.cumsum(counts) - counts
    out = []
    for i in range(len(c["codes"])):
        verts = c["vertices"][offsets[i] : offsets[i] + counts[i]]
        shape = shape_of(int(c["codes"][i]), c["params"][i], verts)
        lin = c["linear"][i] if c["has_linear"][i] else None
        out.append(Body(shape, c["positions"][i], c["quats_xyzw"][i], lin, c["margins"][i]))
    return out


def test_rows_equal_those_of_bodies_built_one_by_one() -> None:
    c = columns(N, seed=1)
    packed = pack_bodies(**c)
    reference = Obstacles(bodies_one_by_one(c))
    np.testing.assert_array_equal(packed._rows, reference._rows)
    np.testing.assert_array_equal(packed._verts, reference._verts)


def test_two_column_positions_mean_z_zero_and_polygons_ignore_z() -> None:
    c = columns(500, seed=2)
    flat = {**c, "positions": c["positions"][:, :2]}
    on_plane = {**c, "positions": np.concatenate([c["positions"][:, :2], np.zeros((500, 1))], 1)}
    np.testing.assert_array_equal(pack_bodies(**flat)._rows, pack_bodies(**on_plane)._rows)
    points = [[0, 0, 5], [1, 0, 5], [0, 1, 5]]
    polygon = pack_bodies(
        [sh.S_POLYGON], [[0] * 4], [[0, 0, 0]], vertices=points, vertex_counts=[3]
    )
    assert polygon._verts[:, 2].tolist() == [0.0, 0.0, 0.0]
    np.testing.assert_array_equal(
        polygon._rows, Obstacles([Body(sh.Polygon([[0, 0], [1, 0], [0, 1]]), [0, 0, 0])])._rows
    )


def test_defaults_are_identity_no_map_no_margin() -> None:
    packed = pack_bodies([sh.S_BOX, sh.S_SPHERE], [[1, 2, 3, 9], [0.5, 9, 9, 9]], [[0, 0, 0]] * 2)
    want = Obstacles([Body(sh.Box([1, 2, 3]), np.zeros(3)), Body(sh.Sphere(0.5), np.zeros(3))])
    np.testing.assert_array_equal(packed._rows, want._rows)  # unused parameter slots ignored


def test_bodies_are_built_when_indexed() -> None:
    c = columns(200, seed=3)
    packed = pack_bodies(**c)
    assert len(packed) == 200
    for i in (0, 7, 199, -1):
        np.testing.assert_array_equal(packed[i]._row, packed._rows[i])
    assert [b._row.tolist() for b in packed[3:6]] == packed._rows[3:6].tolist()
    assert sum(1 for _ in packed) == 200
    with pytest.raises(IndexError):
        packed[200]


def test_scene_columns_equal_the_results() -> None:
    c = columns(N, seed=4)
    packed = pack_bodies(**c)
    a = Body(sh.Capsule(0.4, 1.0), np.array([0.3, 0.0, 0.2]), np.array([0.3, 0.1, 0.0, 1.0]))
    for md in (None, 0.0, 1.0):
        res = scene_distance(a, packed, max_distance=md)
        col = res.columns()
        assert col.index.tolist() == [i for i, _ in res.results]
        for j, (_, r) in enumerate(res.results):
            assert col.distance[j] == r.distance and col.colliding[j] == r.colliding
            assert col.penetration_depth[j] == r.penetration_depth
            assert col.iterations[j] == r.iterations and col.status[j] == r.status
            for name in ("witness_a", "witness_b", "normal"):
                np.testing.assert_array_equal(getattr(col, name)[j], getattr(r, name))
        assert scene_distance(a, bodies_one_by_one(c), max_distance=md).nearest == res.nearest


BAD_SHAPES = [
    (sh.S_SPHERE, [0.0, 0, 0, 0], "radius"),
    (sh.S_BOX, [1.0, -1.0, 1.0, 0], "half_extents"),
    (sh.S_CYLINDER, [1.0, 0.0, 0, 0], "half_length"),
    (sh.S_CONE, [np.nan, 1.0, 0, 0], "radius"),
    (sh.S_CAPSULE, [1.0, -0.1, 0, 0], "half_length"),
    (sh.S_CIRCLE, [2e6, 0, 0, 0], "radius"),
]


@pytest.mark.parametrize(("code", "params", "field"), BAD_SHAPES)
def test_a_bad_size_raises_the_shape_class_error_at_its_index(code, params, field) -> None:
    c = columns(40, seed=5)
    c["codes"][17] = code
    c["params"][17] = params
    c["vertex_counts"][17] = 0
    c["vertices"] = c["vertices"][: int(c["vertex_counts"].sum())]
    with pytest.raises(InvalidInput) as caught:
        pack_bodies(**c)
    with pytest.raises(InvalidInput) as direct:
        shape_of(code, np.array(params, dtype=float), np.zeros((0, 3)))
    assert caught.value.loc == (17, "shape", *direct.value.loc) and field in caught.value.loc
    assert caught.value.message == f"[17].shape: {direct.value.message}"


def test_a_zero_length_capsule_is_a_sphere_not_an_error() -> None:
    pack_bodies([sh.S_CAPSULE], [[0.5, 0.0, 0, 0]], [[0, 0, 0]])


@pytest.mark.parametrize(
    ("vertices", "loc"),
    [
        ([[0, 0, np.inf]], (0, "shape", "vertices", 0, 2)),
        ([[0, 0, 2e6]], (0, "shape", "vertices", 0, 2)),
    ],
)
def test_bad_vertices(vertices, loc) -> None:
    with pytest.raises(InvalidInput) as caught:
        pack_bodies([sh.S_HULL], [[0, 0, 0, 0]], [[0, 0, 0]], vertices=vertices, vertex_counts=[1])
    assert caught.value.loc == loc


def test_vertex_counts_must_match_the_kinds() -> None:
    with pytest.raises(InvalidInput) as caught:  # a hull needs at least one point
        pack_bodies([sh.S_SPHERE, sh.S_HULL], [[1, 0, 0, 0]] * 2, [[0, 0, 0]] * 2,
                    vertices=np.zeros((0, 3)), vertex_counts=[0, 0])  # fmt: skip
    assert caught.value.loc[:3] == (1, "shape", "vertices")
    with pytest.raises(InvalidInput) as caught:  # a sphere has none
        pack_bodies([sh.S_SPHERE], [[1, 0, 0, 0]], [[0, 0, 0]], vertices=[[0, 0, 0]],
                    vertex_counts=[1])  # fmt: skip
    assert caught.value.loc == (0, "vertex_counts")
    with pytest.raises(InvalidInput) as caught:
        pack_bodies([sh.S_HULL], [[0] * 4], [[0, 0, 0]], vertices=[[0, 0, 0]], vertex_counts=[2])
    assert caught.value.loc == ("vertex_counts",)
    with pytest.raises(InvalidInput) as caught:
        pack_bodies([9], [[0] * 4], [[0, 0, 0]])
    assert caught.value.loc == (0, "shape")


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("positions", [np.nan, 0.0, 0.0]),
        ("quats_xyzw", [0.0, 0.0, 0.0, 0.0]),
        ("margins", -0.5),
        ("linear", [[1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
    ],
)
def test_a_bad_pose_raises_the_body_error_at_its_index(field, value) -> None:
    c = columns(30, seed=6)
    c[field][21] = value
    c["has_linear"][21] = True
    with pytest.raises(InvalidInput) as caught:
        pack_bodies(**c)
    with pytest.raises(InvalidInput) as direct:
        bodies_one_by_one(c)
    assert caught.value.loc == (21, *direct.value.loc)
    assert caught.value.message == f"[21]: {direct.value.message}"


def test_argument_shapes_and_the_obstacle_cap() -> None:
    with pytest.raises(InvalidInput) as caught:
        pack_bodies([0, 0], [[1, 0, 0, 0]], [[0, 0, 0]] * 2)
    assert caught.value.loc == ("params",)
    with pytest.raises(InvalidInput) as caught:
        pack_bodies([0], [[1, 0, 0, 0]], [[0, 0, 0, 0]])
    assert caught.value.loc == ("positions",)
    with pytest.raises(InvalidInput) as caught:
        pack_bodies(np.zeros(10_001, dtype=int), np.ones((10_001, 4)), np.zeros((10_001, 3)))
    assert caught.value.loc == ("obstacles",)
    assert len(pack_bodies([], np.zeros((0, 4)), np.zeros((0, 3)))) == 0
