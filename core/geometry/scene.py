"""One body against a scene of obstacles: GJK/EPA per obstacle behind an AABB broad phase.

Units and frames: see ``core.conventions``.

Broad phase. Every body carries its exact world AABB (six support queries, ``Body.aabb``). The
gap between two AABBs is a lower bound of the distance between the bodies. The compiled loop
(``core.geometry._kernels.scene``) runs exact GJK/EPA only where that bound cannot settle the
answer:

- ``max_distance=None``: every obstacle is evaluated exactly (all are reported), in one
  compiled loop.
- ``max_distance=d``: the obstacles whose AABB gap is ``<= d`` are evaluated exactly (only they
  can be within ``d``). If none is within ``d``, the remaining obstacles are visited in
  increasing order of their lower bound (a binary heap) until the bound exceeds the best
  distance found: branch and bound. ``nearest`` and ``min_distance`` are therefore exact over
  *all* obstacles, while most obstacles cost one AABB test.

Among colliding obstacles (distance 0, touching included) ``nearest`` is the deepest (largest
``penetration_depth``; with ``penetration=False`` all depths are 0 and the first colliding one
in input order is reported).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from core import conventions as cv
from core.errors import InvalidInput
from core.geometry import _kernels as _k
from core.geometry.body import Body
from core.geometry.gjk import (
    DEFAULT_MAX_ITERATIONS,
    DEFAULT_TOLERANCE,
    STATUSES,
    DistanceResult,
    _check_options,
    _results,
)


class SceneColumns(NamedTuple):
    """The results of a scene query as columns (row ``j`` is obstacle ``index[j]``).

    The fields of :class:`~core.geometry.gjk.DistanceResult`, one array each: ``distance``,
    ``penetration_depth`` [m] and ``iterations`` (k,), ``colliding`` (k,) bool, ``witness_a``,
    ``witness_b`` [m] and ``normal`` (k, 3), ``status`` (k,) str; views of the kernel's output
    where the type allows (read them, do not write them).
    """

    index: NDArray[np.int64]
    distance: NDArray[np.float64]
    colliding: NDArray[np.bool_]
    penetration_depth: NDArray[np.float64]
    witness_a: NDArray[np.float64]
    witness_b: NDArray[np.float64]
    normal: NDArray[np.float64]
    iterations: NDArray[np.int64]
    status: NDArray[np.str_]


class SceneResult:
    """Result of :func:`scene_distance` (read-only).

    Attributes
    ----------
    results : list of (int, DistanceResult)
        ``(obstacle index, result)`` in input order: every obstacle when ``max_distance`` is
        None, else those with ``distance <= max_distance``. Built on first access; the same
        results as columns, without an object per obstacle: :meth:`columns`.
    nearest : int or None
        Index of the nearest obstacle (the deepest among colliding ones); None when there are
        no obstacles.
    min_distance : float, [m]
        Exact minimum distance over all obstacles (0 when any collides; ``inf`` when none).
    evaluated : int
        How many obstacles needed an exact GJK/EPA query (the rest were settled by the AABB
        bound): the broad phase's effect, for benchmarks and tests.
    """

    __slots__ = ("_index", "_results", "_table", "evaluated", "min_distance", "nearest")

    def __init__(
        self,
        table: NDArray[np.float64],
        index: NDArray[np.int64],
        nearest: int | None,
        min_distance: float,
        evaluated: int,
    ) -> None:
        self._table = table  # kernel output rows of the reported obstacles, in ``index`` order
        self._index = index
        self._results: list[tuple[int, DistanceResult]] | None = None
        self.nearest = nearest
        self.min_distance = min_distance
        self.evaluated = evaluated

    @property
    def results(self) -> list[tuple[int, DistanceResult]]:
        if self._results is None:
            self._results = _results(self._table, self._index.tolist())
        return self._results

    def columns(self) -> SceneColumns:
        """The reported results as arrays (see :class:`SceneColumns`)."""
        t = self._table
        return SceneColumns(
            index=self._index,
            distance=t[:, _k.O_DIST],
            colliding=t[:, _k.O_COLL] != 0.0,
            penetration_depth=t[:, _k.O_DEPTH],
            witness_a=t[:, _k.O_WA : _k.O_WA + 3],
            witness_b=t[:, _k.O_WB : _k.O_WB + 3],
            normal=t[:, _k.O_N : _k.O_N + 3],
            iterations=t[:, _k.O_ITER].astype(np.int64),
            status=_STATUS_NAMES[t[:, _k.O_STATUS].astype(np.int64)],
        )

    def __repr__(self) -> str:
        return (
            f"SceneResult(results=<{len(self._index)}>, nearest={self.nearest}, "
            f"min_distance={self.min_distance}, evaluated={self.evaluated})"
        )


_STATUS_NAMES = np.array(STATUSES)


def _pack_obstacles(
    obstacles: Sequence[Body],
) -> tuple[np.ndarray, np.ndarray]:
    """Stack the obstacles' packed rows; concatenate hull vertices and set their offsets."""
    try:
        rows_list = [o._row for o in obstacles]
    except AttributeError:
        for i, o in enumerate(obstacles):
            if not isinstance(o, Body):
                raise InvalidInput(
                    f"obstacles[{i}] must be a Body, got {type(o).__name__}", loc=("obstacles", i)
                ) from None
        raise
    rows = np.array(rows_list) if rows_list else np.empty((0, _k.ROW))
    hulls = np.flatnonzero(rows[:, _k.NV] > 0) if len(rows) else np.empty(0, dtype=np.int64)
    if len(hulls) == 0:
        return rows, np.zeros((0, 3))
    offset = 0
    parts = []
    for i in hulls.tolist():
        v = obstacles[i]._verts
        rows[i, _k.VOFF] = offset
        offset += v.shape[0]
        parts.append(v)
    return rows, np.ascontiguousarray(np.concatenate(parts))


class Obstacles(Sequence[Body]):
    """An immutable sequence of obstacles packed once, for repeated scene queries.

    ``scene_distance(a, obstacles)`` packs a plain list of bodies on every call (about 0.1 µs
    per obstacle, ~1 ms for 10,000); an ``Obstacles`` is packed here, once, and queried many
    times (a moving body against a static warehouse). ``core.geometry.pack_bodies`` builds
    one from arrays, without a ``Body`` per obstacle (those are built when indexed).

    Parameters
    ----------
    bodies : iterable of Body
    """

    __slots__ = ("_bodies", "_body_at", "_rows", "_verts")

    def __init__(self, bodies: Sequence[Body]) -> None:
        self._bodies: tuple[Body, ...] | None = tuple(bodies)
        if len(self._bodies) > cv.MAX_OBSTACLES:
            raise InvalidInput(
                f"obstacles must hold at most {cv.MAX_OBSTACLES} bodies, got {len(self._bodies)}",
                loc=("obstacles",),
            )
        self._rows, self._verts = _pack_obstacles(self._bodies)
        self._body_at: Callable[[int], Body] | None = None

    @classmethod
    def _from_rows(
        cls, rows: np.ndarray, verts: np.ndarray, body_at: Callable[[int], Body]
    ) -> Obstacles:
        """Obstacles already packed (``rows``, ``verts``); ``body_at(i)`` builds body ``i``."""
        self = cls.__new__(cls)
        self._bodies = None
        self._rows = rows
        self._verts = np.ascontiguousarray(verts)
        self._body_at = body_at
        return self

    def __len__(self) -> int:
        return len(self._rows)

    def __getitem__(self, i):  # type: ignore[override]
        if self._bodies is not None:
            return self._bodies[i]
        if isinstance(i, slice):
            return tuple(self[k] for k in range(*i.indices(len(self))))
        k = range(len(self))[i]  # IndexError and negative indices as for a tuple
        return self._body_at(k)  # type: ignore[misc]

    def __iter__(self):
        if self._bodies is not None:
            return iter(self._bodies)
        return (self[k] for k in range(len(self)))


def scene_distance(
    a: Body,
    obstacles: Sequence[Body],
    *,
    max_distance: float | None = None,
    penetration: bool = True,
    tolerance: float = DEFAULT_TOLERANCE,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
) -> SceneResult:
    """Distances from body ``a`` to every obstacle (or those within ``max_distance``).

    Parameters
    ----------
    a : Body
        The query body.
    obstacles : sequence of Body
        Up to ``MAX_OBSTACLES`` bodies; an :class:`Obstacles` skips the packing step.
    max_distance : float or None, [m]
        None: report every obstacle. Else report only the obstacles at ``distance <=
        max_distance`` (``0``: only colliding ones); ``nearest`` and ``min_distance`` stay
        exact over all obstacles.
    penetration, tolerance, max_iterations
        As in :func:`core.geometry.gjk.distance`, for each pair.

    Returns
    -------
    SceneResult

    Raises
    ------
    InvalidInput
        ``max_distance`` not finite or negative, too many obstacles, bad options.
    """
    _check_options(tolerance, max_iterations)
    n = len(obstacles)
    if n > cv.MAX_OBSTACLES:
        raise InvalidInput(
            f"obstacles must hold at most {cv.MAX_OBSTACLES} bodies, got {n}", loc=("obstacles",)
        )
    if max_distance is None:
        md = -1.0
    else:
        md = float(max_distance)
        if not (0.0 <= md <= cv.MAX_LENGTH):
            raise InvalidInput(
                f"max_distance must be finite, >= 0 and <= {cv.MAX_LENGTH:g} m, got "
                f"{max_distance!r}",
                loc=("max_distance",),
            )
    if n == 0:
        return SceneResult(np.empty((0, _k.OUT)), np.empty(0, dtype=np.int64), None, np.inf, 0)
    if isinstance(obstacles, Obstacles):
        rows, verts = obstacles._rows, obstacles._verts
    else:
        rows, verts = _pack_obstacles(obstacles)
    out = np.empty((n, _k.OUT))
    done = np.zeros(n, dtype=np.uint8)
    flags = _k.F_PENETRATION if penetration else 0
    nearest, min_distance, evaluated = _k.scene(
        a._row,
        a._shape._verts,
        rows,
        verts,
        float(tolerance),
        int(max_iterations),
        flags,
        md,
        out,
        done,
    )
    if md < 0.0:
        index = np.arange(n)
        table = out
    else:
        index = np.flatnonzero((done != 0) & (out[:, _k.O_DIST] <= md))
        table = out[index]
    return SceneResult(
        table,
        index,
        int(nearest) if nearest >= 0 else None,
        float(min_distance),
        int(evaluated),
    )
