"""Many posed bodies from arrays: the packed rows of a scene in one compiled call.

Units and frames: see ``core.conventions``. :func:`pack_bodies` gives what
``Obstacles([Body(shape_i, position_i, quat_i, linear_i, margin_i) for i in ...])`` gives, the
same packed rows bit for bit, without a Python object per body: the bodies arrive as columns
(one row per body), the shapes' sizes are checked with numpy, and one kernel call writes every
row with the very function ``Body`` uses (``_kernels._pack_core``), so every scene result is the
one the per-body path gives. The ``Body`` objects themselves are built only if someone indexes
the returned :class:`~core.geometry.scene.Obstacles`.

Shapes are a code (``core.geometry.shapes.S_*``) and up to four parameters per body, the fields
of the shape's class in their order (bodies of one kind share one layout; unused slots are
ignored):

===========================  ===========================  =====================================
code                         ``params[i]``                vertices (``vertex_counts[i]`` rows)
===========================  ===========================  =====================================
``S_SPHERE``, ``S_CIRCLE``   ``radius``                   none
``S_BOX``                    ``half_extents`` (3)         none
``S_CYLINDER``, ``S_CONE``,  ``radius, half_length``      none
``S_CAPSULE``
``S_HULL``                   none                         1 to 10,000 points ``[x, y, z]``
``S_POLYGON``                none                         1 to 10,000 points ``[x, y, (z)]``, in
                                                          the local z = 0 plane (z is ignored)
===========================  ===========================  =====================================
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from core import conventions as cv
from core.errors import InvalidInput
from core.geometry import _kernels as _k
from core.geometry import shapes as sh
from core.geometry.body import Body, _pack_error
from core.geometry.scene import Obstacles

_f64 = np.float64
#: Parameters per shape code (``S_*`` order) and the classes that take them.
_NPARAMS = np.array([1, 3, 2, 2, 2, 0, 0, 1])
_HAS_VERTICES = np.array([False, False, False, False, False, True, True, False])
_CLASSES = (sh.Sphere, sh.Box, sh.Cylinder, sh.Cone, sh.Capsule, sh.ConvexHull, sh.Polygon,
            sh.Circle)  # fmt: skip


@njit(cache=True, nogil=True, error_model="numpy", boundscheck=False)
def pack_many(rows, verts, positions, quats, linears, has_linear, margins, status):
    """Complete every packed row in place (``_pack_core`` per row); ``status[i]`` its code.

    On entry ``rows[i]`` is body i's shape template (``KIND`` = shape code, ``P0..P3``, ``NV``)
    with ``VOFF`` = the offset of its vertices in ``verts``. Returns the first failing row, or
    -1 when every row packed.
    """
    first = -1
    for i in range(rows.shape[0]):
        off = int(rows[i, _k.VOFF])
        nv = int(rows[i, _k.NV])
        code = _k._pack_core(
            rows[i], verts[off : off + nv], positions[i], quats[i], linears[i], has_linear[i],
            margins[i],
        )  # fmt: skip
        rows[i, _k.VOFF] = off  # _pack_core resets it for a lone body
        status[i] = code
        if code != 0 and first < 0:
            first = i
    return first


def _floats(value: ArrayLike, name: str, shape: tuple[int, ...]) -> NDArray[_f64]:
    """A fresh C-contiguous, writeable float64 array of ``shape`` (-1: any length)."""
    try:
        x = np.array(value, dtype=_f64, order="C")
    except (TypeError, ValueError):
        raise InvalidInput(f"{name} must be an array of numbers", loc=(name,)) from None
    if x.ndim != len(shape) or any(s not in (-1, t) for s, t in zip(shape, x.shape, strict=True)):
        want = "(" + ", ".join("N" if s == -1 else str(s) for s in shape) + ")"
        raise InvalidInput(f"{name} must have shape {want}, got shape {x.shape}", loc=(name,))
    return x


def shape_of(code: int, params: NDArray[_f64], vertices: NDArray[_f64]) -> sh.Shape:
    """The core shape of one body of :func:`pack_bodies` (raises its own ``InvalidInput``)."""
    cls = _CLASSES[code]
    if code == sh.S_HULL:
        return cls(vertices)
    if code == sh.S_POLYGON:
        return cls(vertices[:, :2])
    if code == sh.S_BOX:
        return cls(params[:3])
    return cls(*params[: _NPARAMS[code]].tolist())


def pack_bodies(
    codes: ArrayLike,
    params: ArrayLike,
    positions: ArrayLike,
    quats_xyzw: ArrayLike | None = None,
    *,
    linear: ArrayLike | None = None,
    has_linear: ArrayLike | None = None,
    margins: ArrayLike | None = None,
    vertices: ArrayLike | None = None,
    vertex_counts: ArrayLike | None = None,
) -> Obstacles:
    """Pack ``n`` bodies given as columns into an :class:`Obstacles` for scene queries.

    Parameters
    ----------
    codes : ndarray, shape (n,), int
        Shape code of each body (``core.geometry.shapes.S_*``).
    params : ndarray, shape (n, 4), [m]
        Shape parameters (module table); slots a kind does not use are ignored.
    positions : ndarray, shape (n, 3) or (n, 2), [m]
        A 2-column array means z = 0 for every body.
    quats_xyzw : ndarray, shape (n, 4), optional
        Orientations, scalar last, normalised here (default identity).
    linear : ndarray, shape (n, 3, 3), optional
        Linear maps applied in the local frame before the rotation, for the bodies where
        ``has_linear`` is true (default: all of them when ``linear`` is given).
    has_linear : ndarray, shape (n,), bool, optional
    margins : ndarray, shape (n,), [m], optional
        Default 0.
    vertices : ndarray, shape (N, 3) or (N, 2), [m], optional
        The hull and polygon vertices, body after body in input order (local frames).
    vertex_counts : ndarray, shape (n,), int, optional
        Vertices of each body in ``vertices`` (0 for the kinds without vertices).

    Returns
    -------
    Obstacles
        Packed once: ``scene_distance(a, obstacles)`` queries it without packing again.

    Raises
    ------
    InvalidInput
        As ``Body(...)`` and the shape classes raise for the first bad body ``i``, with ``loc``
        ``(i, "position", j)``, ``(i, "shape", "radius")`` and so on, and the message starting
        ``[i]: `` or ``[i].shape: ``; or naming the argument whose shape is wrong.
    """
    code = np.array(codes, copy=True)
    if code.ndim != 1 or (code.size and code.dtype.kind not in "iu"):
        raise InvalidInput("codes must be a 1-D array of integers", loc=("codes",))
    n = code.shape[0]
    if n > cv.MAX_OBSTACLES:
        raise InvalidInput(
            f"obstacles must hold at most {cv.MAX_OBSTACLES} bodies, got {n}", loc=("obstacles",)
        )
    code = code.astype(np.int64)
    bad_code = np.flatnonzero((code < 0) | (code > sh.S_CIRCLE))
    if bad_code.size:
        i = int(bad_code[0])
        raise InvalidInput(f"[{i}]: shape code must be 0..7, got {int(code[i])}", loc=(i, "shape"))
    p = _floats(params, "params", (n, 4))
    p_given = p.copy()  # for the error message of a bad body
    pos = _floats(positions, "positions", (n, -1))
    if pos.shape[1] == 2:
        pos = np.concatenate([pos, np.zeros((n, 1))], axis=1)
    elif pos.shape[1] != 3:
        raise InvalidInput(
            f"positions must have shape (n, 3) or (n, 2), got shape {pos.shape}",
            loc=("positions",),
        )
    q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    if quats_xyzw is not None:
        q = _floats(quats_xyzw, "quats_xyzw", (n, 4))
    lin = np.zeros((n, 3, 3))
    has = np.zeros(n, dtype=np.bool_)
    if linear is not None:
        lin = _floats(linear, "linear", (n, 3, 3))
        has = np.ones(n, dtype=np.bool_)
        if has_linear is not None:
            has = np.array(has_linear, dtype=np.bool_).reshape(n)
    m = np.zeros(n) if margins is None else _floats(margins, "margins", (n,))
    counts = np.zeros(n, dtype=np.int64)
    if vertex_counts is not None:
        counts = np.array(vertex_counts, dtype=np.int64).reshape(n)
        if (counts < 0).any():
            i = int(np.flatnonzero(counts < 0)[0])
            raise InvalidInput(
                f"[{i}]: vertex count must be >= 0, got {int(counts[i])}", loc=(i, "vertex_counts")
            )
    v = np.zeros((0, 3))
    if vertices is not None:
        v = _floats(vertices, "vertices", (-1, -1))
        if v.shape[1] == 2:
            v = np.concatenate([v, np.zeros((v.shape[0], 1))], axis=1)
        elif v.shape[1] != 3:
            raise InvalidInput(
                f"vertices must have shape (N, 3) or (N, 2), got shape {v.shape}",
                loc=("vertices",),
            )
    if int(counts.sum()) != v.shape[0]:
        raise InvalidInput(
            f"vertex_counts add up to {int(counts.sum())}, but vertices has {v.shape[0]} rows",
            loc=("vertex_counts",),
        )
    offsets = np.cumsum(counts) - counts
    # a polygon lies in its local z = 0 plane
    v[np.repeat(code == sh.S_POLYGON, counts), 2] = 0.0

    # sizes, checked as the shape classes check them (column by column: a reduction over
    # rows of four is slow in numpy); the first bad body raises the class's own error
    need = _NPARAMS[code]
    capsule = code == sh.S_CAPSULE
    bad = np.zeros(n, dtype=np.bool_)
    for j in range(4):
        x = p[:, j]
        positive = (x > 0.0) | (capsule & (x == 0.0)) if j == 1 else x > 0.0  # h may be 0
        used = need > j
        bad |= used & ~(positive & (x <= cv.MAX_LENGTH))  # NaN fails both
        x[~used] = 0.0  # unused slots read as the shape classes leave them
    with_vertices = _HAS_VERTICES[code]
    ok_counts = np.where(with_vertices, (counts >= 1) & (counts <= cv.MAX_VERTICES), counts == 0)
    bad |= ~ok_counts
    filled = np.flatnonzero(counts > 0)
    if filled.size:  # every vertex finite and bounded (NaN fails), one reduction per body
        row_ok = (np.abs(v) <= cv.MAX_LENGTH).all(axis=1)
        bad[filled] |= ~np.logical_and.reduceat(row_ok, offsets[filled])
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        if not ok_counts[i] and not with_vertices[i]:
            raise InvalidInput(
                f"[{i}]: a {_CLASSES[code[i]].__name__} has no vertices, got {int(counts[i])}",
                loc=(i, "vertex_counts"),
            )
        _raise_shape_error(i, int(code[i]), p_given[i], v[offsets[i] : offsets[i] + counts[i]])

    rows = np.zeros((n, _k.ROW))
    rows[:, _k.KIND] = code
    rows[:, _k.P0 : _k.P3 + 1] = p
    rows[:, _k.NV] = counts
    rows[:, _k.VOFF] = np.where(counts > 0, offsets, 0)  # as Obstacles packs them
    status = np.zeros(n, dtype=np.int64)
    first = pack_many(rows, v, pos, q, lin, has, m, status) if n else -1
    if first >= 0:
        i = int(first)
        err = _pack_error(int(status[i]), pos[i], q[i], lin[i] if has[i] else None, float(m[i]))
        raise InvalidInput(f"[{i}]: {err.message}", loc=(i, *err.loc))

    def body_at(i: int) -> Body:
        verts = v[offsets[i] : offsets[i] + counts[i]]
        shape = shape_of(int(code[i]), p[i], verts)
        return Body(shape, pos[i].copy(), q[i].copy(), lin[i].copy() if has[i] else None,
                    float(m[i]))  # fmt: skip

    return Obstacles._from_rows(rows, v, body_at)


def _raise_shape_error(i: int, code: int, params: NDArray[_f64], verts: NDArray[_f64]) -> None:
    """Raise the error the shape class raises for body ``i``, its ``loc`` under ``(i, "shape")``."""
    try:
        shape_of(code, params, verts)
    except InvalidInput as err:
        raise InvalidInput(f"[{i}].shape: {err.message}", loc=(i, "shape", *err.loc)) from None
    raise AssertionError(f"body {i}: the vectorised size check and the shape class disagree")


#: What :func:`pack_bodies` returns builds bodies lazily with a function of this type.
BodyAt = Callable[[int], Body]
