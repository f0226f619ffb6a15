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

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from core import conventions as cv
from core.errors import InvalidInput
from core.geometry import _kernels as _k
from core.geometry.body import Body
from core.geometry.gjk import (
    DEFAULT_MAX_ITERATIONS,
    DEFAULT_TOLERANCE,
    DistanceResult,
    _check_options,
    _results,
)


@dataclass(frozen=True, eq=False)
class SceneResult:
    """Result of :func:`scene_distance`.

    Attributes
    ----------
    results : list of (int, DistanceResult)
        ``(obstacle index, result)`` in input order: every obstacle when ``max_distance`` is
        None, else those with ``distance <= max_distance``.
    nearest : int or None
        Index of the nearest obstacle (the deepest among colliding ones); None when there are
        no obstacles.
    min_distance : float, [m]
        Exact minimum distance over all obstacles (0 when any collides; ``inf`` when none).
    evaluated : int
        How many obstacles needed an exact GJK/EPA query (the rest were settled by the AABB
        bound): the broad phase's effect, for benchmarks and tests.
    """

    results: list[tuple[int, DistanceResult]]
    nearest: int | None
    min_distance: float
    evaluated: int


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
    times (a moving body against a static warehouse).

    Parameters
    ----------
    bodies : iterable of Body
    """

    __slots__ = ("_bodies", "_rows", "_verts")

    def __init__(self, bodies: Sequence[Body]) -> None:
        self._bodies = tuple(bodies)
        if len(self._bodies) > cv.MAX_OBSTACLES:
            raise InvalidInput(
                f"obstacles must hold at most {cv.MAX_OBSTACLES} bodies, got {len(self._bodies)}",
                loc=("obstacles",),
            )
        self._rows, self._verts = _pack_obstacles(self._bodies)

    def __len__(self) -> int:
        return len(self._bodies)

    def __getitem__(self, i):  # type: ignore[override]
        return self._bodies[i]

    def __iter__(self):
        return iter(self._bodies)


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
        return SceneResult(results=[], nearest=None, min_distance=float("inf"), evaluated=0)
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
        keep = range(n)
    else:
        keep = np.flatnonzero((done != 0) & (out[:, _k.O_DIST] <= md)).tolist()
    results = _results(out, keep)
    return SceneResult(
        results=results,
        nearest=int(nearest) if nearest >= 0 else None,
        min_distance=float(min_distance),
        evaluated=int(evaluated),
    )
