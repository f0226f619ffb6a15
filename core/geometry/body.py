"""A posed body: a shape, a pose, an optional linear map and a margin.

Units and frames: see ``core.conventions``. A point ``p`` of the shape (local frame) is at

    p_world = R @ (L @ p) + t

with ``R`` the rotation of ``quat_xyzw`` (normalised here), ``L`` the optional 3x3 ``linear``
map (the seed paper's "images under affine transformation"; identity when ``None``) and ``t``
the ``position``. ``margin`` inflates the mapped shape by a ball of that radius in the world
frame (a rounded shape: every point within ``margin`` of it belongs to the body).

The body is packed once, on construction, into the float64 row that the compiled kernels read
(``core.geometry._kernels``), so a query costs one compiled call from Python.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core import conventions as cv
from core.errors import InvalidInput
from core.geometry import _kernels as _k
from core.geometry.shapes import Shape

# writeable on purpose: numba compiles one signature per read-only flag combination
_IDENTITY_QUAT = np.array([0.0, 0.0, 0.0, 1.0])
_NO_VERTICES = np.zeros((0, 3))
_f64 = np.float64
_asc = np.ascontiguousarray
_empty = np.empty
_ROW = _k.ROW
_pack_rigid = _k.pack_rigid
_pack_full = _k.pack_full
_pack_vertices = _k.pack_vertices
_ndarray = np.ndarray
_F64 = np.dtype(np.float64)
_POSITION_SHAPES = ((3,), (2,))
_QUAT_SHAPES = ((4,),)


def _array(value: ArrayLike, name: str, shapes: tuple[tuple[int, ...], ...]) -> NDArray[_f64]:
    try:
        x = _asc(value, dtype=_f64)
    except (TypeError, ValueError):
        raise InvalidInput(f"{name} must be an array of numbers", loc=(name,)) from None
    if x.shape not in shapes:
        want = " or ".join(str(s) for s in shapes)
        raise InvalidInput(f"{name} must have shape {want}, got shape {x.shape}", loc=(name,))
    if not x.flags.writeable:  # the kernels are compiled for writeable arrays only
        x = x.copy()
    return x


def _canonical(position: ArrayLike, quat: ArrayLike, margin: object) -> tuple:
    """Convert the pose arguments to the kernels' types (C-contiguous float64, float)."""
    p = _array(position, "position", _POSITION_SHAPES)
    q = _array(quat, "quat_xyzw", _QUAT_SHAPES)
    try:
        m = float(margin)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidInput(
            f"margin must be a number [m], got {margin!r}", loc=("margin",)
        ) from None
    return p, q, m


def _pack_slow(row, verts, position, quat, linear, margin) -> tuple:
    """Convert the arguments to the kernels' types, then pack (the general path)."""
    position, quat, margin = _canonical(position, quat, margin)
    if linear is None:
        lin = None
        if verts is None:
            status = _pack_rigid(row, position, quat, margin)
        else:
            status = _pack_vertices(row, verts, position, quat, margin)
    else:
        lin = _array(linear, "linear", ((3, 3),)).copy()
        status = _pack_full(row, _NO_VERTICES if verts is None else verts, position, quat, lin,
                            True, margin)  # fmt: skip
    return position, quat, margin, lin, status


def _pack_error(code: int, position, quat, linear, margin) -> InvalidInput:
    """Turn the kernel's status code into a message naming the field, the value and the bound."""
    position, quat, margin = _canonical(position, quat, margin)  # raises for a wrong shape
    if code == 1:
        p = np.asarray(position, dtype=_f64)
        i = int(np.argmax(~(np.abs(p) <= cv.MAX_LENGTH)))
        return InvalidInput(
            f"position[{i}] must be finite with |x| <= {cv.MAX_LENGTH:g} m, got {float(p[i])!r}",
            loc=("position", i),
        )
    if code == 2:
        q = np.asarray(quat, dtype=_f64)
        return InvalidInput(
            "quat_xyzw must be finite with norm >= 1e-9 (it is normalised), got "
            f"{q.tolist()!r} (norm {float(np.sqrt(np.sum(q * q)))!r})",
            loc=("quat_xyzw",),
        )
    if code == 3:
        m = np.asarray(linear, dtype=_f64)
        if not np.all(np.abs(m) <= cv.MAX_LENGTH):
            i, j = (int(k) for k in np.argwhere(~(np.abs(m) <= cv.MAX_LENGTH))[0])
            return InvalidInput(
                f"linear[{i}][{j}] must be finite with |x| <= {cv.MAX_LENGTH:g}, "
                f"got {float(m[i, j])!r}",
                loc=("linear", i, j),
            )
        return InvalidInput(
            f"linear must be non-singular: |det| = {abs(float(np.linalg.det(m))):.3g} is below "
            "1e-12 times the product of its column norms",
            loc=("linear",),
        )
    if code == 4:
        return InvalidInput(
            f"margin must be finite, >= 0 and <= {cv.MAX_LENGTH:g} m, got {margin!r}",
            loc=("margin",),
        )
    return InvalidInput(
        f"the mapped shape must fit within {cv.MAX_LENGTH:g} m of its position", loc=("linear",)
    )


class Body:
    """A convex shape placed in the world frame (immutable).

    Parameters
    ----------
    shape : Shape
        One of ``core.geometry.shapes``.
    position : ndarray, shape (3,) or (2,), [m]
        Where the local origin is; a 2-vector means ``z = 0``.
    quat_xyzw : ndarray, shape (4,), optional
        Orientation, scalar last (see ``core.conventions``); normalised here. Default identity.
    linear : ndarray, shape (3, 3), optional
        Linear map applied in the local frame before the rotation (scaling, shear, ...).
    margin : float, [m]
        Inflate the (mapped) shape by this radius; default 0.

    Raises
    ------
    InvalidInput
        ``loc`` names the argument: ``("position", i)``, ``("quat_xyzw",)`` (zero, below 1e-9
        or non-finite), ``("linear",)`` (singular: ``|det L| <= 1e-12 prod |L e_j|``) or
        ``("linear", i, j)`` (non-finite), ``("margin",)``.
    """

    __slots__ = ("_linear", "_margin", "_row", "_shape", "_verts")

    def __init__(
        self,
        shape: Shape,
        position: ArrayLike,
        quat_xyzw: ArrayLike | None = None,
        linear: ArrayLike | None = None,
        margin: float = 0.0,
    ) -> None:
        try:
            template, verts = shape._pk  # type: ignore[union-attr]
        except AttributeError:
            raise InvalidInput(
                f"shape must be a core.geometry shape, got {type(shape).__name__}", loc=("shape",)
            ) from None
        row = template.copy()
        q = _IDENTITY_QUAT if quat_xyzw is None else quat_xyzw
        lin = None
        if (
            linear is None
            and type(position) is _ndarray
            and type(q) is _ndarray
            and type(margin) is float
            and position.dtype is _F64
            and q.dtype is _F64
        ):
            # hot path: arrays of the compiled signature go straight to the kernel
            try:
                if verts is None:
                    status = _pack_rigid(row, position, q, margin)
                else:
                    status = _pack_vertices(row, verts, position, q, margin)
            except (TypeError, ValueError):
                # other array layouts (read-only, strided, 2-D): numba refuses them once
                # warm-up froze the kernels; convert and retry
                position, q, margin, lin, status = _pack_slow(
                    row, verts, position, q, linear, margin
                )
        else:
            # Anything else (lists and tuples from the wire, ints, a linear map) is converted
            # first. Never hand such arguments to a frozen kernel to see whether it takes them:
            # numba then types every argument, searches conversions and formats the mismatch
            # before raising, ~100 µs a call, 10x the conversion itself.
            position, q, margin, lin, status = _pack_slow(row, verts, position, q, linear, margin)
        if status:
            raise _pack_error(status, position, q, lin, margin)
        self._shape = shape
        self._row = row
        # None for shapes without vertices: ``distance`` then calls the kernel with fewer arrays
        self._verts = verts
        self._linear = lin
        self._margin = margin

    # -- read-only views -----------------------------------------------------------------------
    @property
    def shape(self) -> Shape:
        return self._shape

    @property
    def position(self) -> NDArray[_f64]:
        """[m], shape (3,)."""
        return self._row[_k.T : _k.T + 3].copy()

    @property
    def quat_xyzw(self) -> NDArray[_f64]:
        """Normalised quaternion, scalar last, shape (4,)."""
        return self._row[_k.Q : _k.Q + 4].copy()

    @property
    def linear(self) -> NDArray[_f64] | None:
        return None if self._linear is None else self._linear.copy()

    @property
    def margin(self) -> float:
        return self._margin

    def world_from_local(self) -> tuple[NDArray[_f64], NDArray[_f64]]:
        """``(A, t)`` with ``p_world = A @ p_local + t``; ``A = R @ L`` (3, 3), ``t`` (3,) [m]."""
        return self._row[_k.M : _k.M + 9].reshape(3, 3).copy(), self.position

    def aabb(self) -> tuple[NDArray[_f64], NDArray[_f64]]:
        """World axis-aligned bounding box ``(lo, hi)`` of the inflated body [m], each (3,).

        Exact (from six support queries), then widened by a few ulps of its coordinates so that
        it is a safe bound for pruning.
        """
        return self._row[_k.LO : _k.LO + 3].copy(), self._row[_k.HI : _k.HI + 3].copy()

    def support(self, direction: ArrayLike) -> NDArray[_f64]:
        """Support point of the body in the world frame: ``argmax_{p in body} p·direction``.

        Parameters
        ----------
        direction : ndarray, shape (3,)
            Non-zero; world frame; its length does not matter.

        Returns
        -------
        ndarray, shape (3,), [m]
        """
        d = _asc(direction, dtype=_f64)
        if d.shape != (3,) or not np.all(np.isfinite(d)) or not np.any(d != 0.0):
            raise InvalidInput(
                f"direction must be a finite non-zero 3-vector, got {d.tolist()!r}",
                loc=("direction",),
            )
        return _k.body_support(self._row, self._shape._verts, d)

    def __repr__(self) -> str:
        extra = "" if self._linear is None else f", linear={self._linear.tolist()}"
        if self._margin:
            extra += f", margin={self._margin}"
        return (
            f"Body({self._shape!r}, position={self.position.tolist()}, "
            f"quat_xyzw={self.quat_xyzw.tolist()}{extra})"
        )
