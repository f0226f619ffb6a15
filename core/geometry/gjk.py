"""GJK distance and EPA penetration between two convex bodies.

Algorithms (compiled in ``core.geometry._kernels``):

- **GJK**, Gilbert, Johnson & Keerthi, "A fast procedure for computing the distance between
  complex objects in three-dimensional space", IEEE J. Robotics and Automation 4(2), 1988, on
  the Minkowski difference ``A - B`` of the two bodies' *cores*.
- Sub-algorithm: **signed volumes**, Montanari, Petrinic & Barbieri, "Improving the GJK
  algorithm for faster and more reliable distance queries between convex objects", ACM TOG
  36(3), 2017 (the scheme of openGJK): the closest point of a triangle or tetrahedron to the
  origin from signed areas/volumes projected where they are largest, falling back to the
  sub-faces whose sign differs. The 1-simplex (segment) step is the seed paper's closest
  point on a segment, §2 eqs (2)-(6): ``P = P1 + u (P2 - P1)`` with
  ``u = (|P1|² - P1·P2) / |P2 - P1|²`` clamped to ``[0, 1]``.
- **EPA**, van den Bergen, "Proximity queries and penetration depth computation on 3D game
  objects", GDC 2001, for the depth and direction of least translation when the cores overlap.
- **Core + radius**: spheres and capsules (under rotations and uniform scalings) are a point
  or a segment inflated by a radius, and ``margin`` adds to that radius. GJK/EPA run on the
  cores; the radius is added in closed form. So sphere/capsule pairs are exact (no slow GJK
  convergence on round support maps), and a pair whose cores are apart but whose radii
  overlap (near-concentric spheres, a capsule touching a box) gets an exact analytic depth.
- **Closed forms** short-cut sphere-sphere and sphere-box (boxes under a similarity).

Units and frames: see ``core.conventions`` (SI; world frame; ``normal`` from a to b).

What the result means
---------------------

===================  =====================  ======================  ===========================
regime               ``distance``           ``penetration_depth``   witnesses / ``normal``
===================  =====================  ======================  ===========================
apart                > 0, ``|wb - wa|``     0                       closest points on each
                                                                    surface; ``normal =
                                                                    (wb - wa) / distance``
touching             0, ``colliding``       0 (up to tolerance)     contact point on both;
                                                                    the contact normal
penetrating,         0, ``colliding``       > 0: translating b by   ``wa`` = deepest point of a
``penetration=True``                        ``depth * normal``      in b, ``wb`` of b in a,
                                            separates them (least   both on their surfaces,
                                            such translation)       ``wa - wb = depth * normal``
penetrating,         0, ``colliding``       0.0 (not computed)      ``wa = wb`` = a point common
``penetration=False``                                               to both (not on a surface);
                                                                    ``normal`` = unit vector
                                                                    from a's to b's position
                                                                    (+z if equal): a convention,
                                                                    not a contact normal
===================  =====================  ======================  ===========================

This is coal's convention (``coal::DistanceResult`` / ``Contact``): its ``normal`` points from
o1 to o2 and, in collision, ``nearest_points[0] - nearest_points[1] = depth * normal``.

Flat bodies (``Polygon``, ``Circle``, flat or degenerate hulls) have no interior: two
overlapping coplanar flat bodies touch along a patch, so their depth is 0 (plus any margins),
with the normal of their plane. Concentric spheres (identical point cores) have depth
``r_a + r_b`` in no preferred direction: ``normal`` is then +z (or -z, pointing from a to b's
side when the positions differ along z).

Tolerance
---------

``tolerance`` [m], absolute, is compared with the duality gap of each stage: GJK stops when
``|v| - v·w/|v| <= tolerance`` (``|v|`` the current distance estimate, an upper bound;
``v·w/|v|`` the lower bound from the support point ``w``); EPA stops when the support value
along the nearest face's normal exceeds that face's distance by ``<= tolerance`` (the depth
lies between the two). For polytope cores (boxes, hulls, polygons, points, segments) both
stages terminate on a repeated support point, exact to round-off (~1e-15 m for metre-sized
bodies) whatever the tolerance. Curved cores (cylinder rims, cones, circles, ellipsoids)
converge to the tolerance. The default, 1e-9 m, is a nanometre: far below any physical gap at
warehouse scale and far above round-off for coordinates up to 1e5 m (which is ~1e-11 m).

Statuses
--------

``"converged"``: the estimate meets the tolerance, is exact (polytope cores), or is as exact as
double precision allows (GJK's support point repeats or its estimate stops decreasing: in exact
arithmetic both mean optimality; what remains is round-off in the direction of ``v``, e.g. the
normal of a 1e-9 m gap between metre-sized faces is known to ~1e-7). ``"max_iterations"``: a
stage hit ``max_iterations``; the result is the best estimate so far (``distance`` an upper
bound, ``penetration_depth`` a lower bound). ``"degenerate"``: round-off stopped progress with
the gap still above the noise floor, or EPA's polytope lost its topology; the result is again
the best estimate. Non-convergence is never an exception.

Iterations and known limits
---------------------------

``iterations`` counts GJK plus EPA iterations; ``max_iterations`` caps each stage separately,
so a result never takes more than ``2 * max_iterations`` (0 for a closed form). GJK converges
in a few iterations on polytope and point/segment cores and in tens on curved cores at 1e-9.
EPA converges in a handful of iterations on polytopes and in tens on curved cores, except when
the directions of least penetration form a continuum (coaxial concentric curved bodies: a
sphere centred in a cylinder, two coincident cylinders): its lower bound then closes like
``(2 pi / N)² / 8`` after ``N`` iterations, so it stops at the cap with ``"max_iterations"``
and a depth within ~1e-3 (relative) below the truth. The direction of a converged result on a
curved surface is known to ~``sqrt(tolerance / radius)`` (3e-5 rad at the default for metre
radii), the distance itself to the tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidInput
from core.geometry import _kernels as _k
from core.geometry.body import Body

#: [m] absolute, compared with the duality gap of GJK and of EPA (see the module docstring).
DEFAULT_TOLERANCE: Final = 1e-9
#: Cap on the iterations of GJK and, separately, of EPA (coal's GJK default is 128).
DEFAULT_MAX_ITERATIONS: Final = 128
#: Accepted ranges (the same as the wire's).
MIN_TOLERANCE: Final = 1e-12
MAX_TOLERANCE: Final = 1.0
MAX_ITERATIONS: Final = 10_000

STATUSES: Final = ("converged", "max_iterations", "degenerate")


@dataclass(frozen=True, eq=False)
class DistanceResult:
    """Distance, penetration and closest points of two bodies (see the module docstring for
    each regime).

    Attributes
    ----------
    distance : float, [m]
        Euclidean distance ``>= 0``; 0 when touching or overlapping.
    colliding : bool
        ``distance == 0`` (touching counts).
    penetration_depth : float, [m]
        Length of the least translation of b that separates the bodies; 0 when apart, and 0.0
        (not computed) when ``penetration=False``.
    witness_a, witness_b : ndarray, shape (3,), [m]
        World points of a and b: the closest points when apart, the deepest points when
        penetrating (``witness_a - witness_b = depth * normal``), one common point when
        overlapping with ``penetration=False``.
    normal : ndarray, shape (3,)
        Unit vector from a to b: ``(witness_b - witness_a) / distance`` when apart; when
        penetrating, the direction in which translating b by ``penetration_depth`` separates
        the bodies (coal's convention).
    iterations : int
        GJK plus EPA iterations (0 for a closed form).
    status : str
        ``"converged"``, ``"max_iterations"`` or ``"degenerate"``.
    """

    distance: float
    colliding: bool
    penetration_depth: float
    witness_a: NDArray[np.float64]
    witness_b: NDArray[np.float64]
    normal: NDArray[np.float64]
    iterations: int
    status: str

    # Results from the kernels fill the instance ``__dict__`` directly (``_from_tuple``,
    # ``_results``): the
    # scalars at once, the three vectors (views of the kernel's output array) on first access.
    # That keeps the per-query overhead from Python small; to the reader it is a plain frozen
    # dataclass.
    def __getattr__(self, name: str) -> object:
        i = _ARRAY_FIELDS.get(name)
        d = self.__dict__
        if i is None:
            raise AttributeError(name)
        out = d.get("_out")
        if out is not None:  # row ``_i`` of the scene kernel's output table
            value = out[d["_i"], i : i + 3]
        else:
            w = d.get("_w")
            if w is None:
                raise AttributeError(name)
            value = _array(w[i + 3 : i + 6])  # the pair kernel's flat tuple
        d[name] = value
        return value

    def __getstate__(self) -> dict[str, object]:
        return {f: getattr(self, f) for f in _FIELDS}

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)


_FIELDS = tuple(DistanceResult.__dataclass_fields__)
_ARRAY_FIELDS = {"witness_a": 2, "witness_b": 5, "normal": 8}
_new = object.__new__
_array = np.array
_OUT = _k.OUT
_pair = _k.pair
_pair_nv = _k.pair_nv
_NO_VERTICES = np.zeros((0, 3))


def _results(out: NDArray[np.float64], keep: list[int]) -> list[tuple[int, DistanceResult]]:
    """``(i, DistanceResult)`` for the rows ``keep`` of a scene kernel's output table: scalars
    read column-wise in one go, the vectors left as views until accessed."""
    table = out if len(keep) == len(out) else out[keep]
    dist = table[:, _k.O_DIST].tolist()
    depth = table[:, _k.O_DEPTH].tolist()
    iters = table[:, _k.O_ITER].astype(np.int64).tolist()
    status = table[:, _k.O_STATUS].astype(np.int64).tolist()
    coll = (table[:, _k.O_COLL] != 0.0).tolist()
    results = []
    append = results.append
    for j, i in enumerate(keep):
        r = _new(DistanceResult)
        d = r.__dict__
        d["_out"] = table
        d["_i"] = j
        d["distance"] = dist[j]
        d["penetration_depth"] = depth[j]
        d["iterations"] = iters[j]
        d["status"] = STATUSES[status[j]]
        d["colliding"] = coll[j]
        append((i, r))
    return results


def _check_options(tolerance: float, max_iterations: int) -> None:
    if not (MIN_TOLERANCE <= tolerance <= MAX_TOLERANCE):  # NaN fails too
        raise InvalidInput(
            f"tolerance must be in [{MIN_TOLERANCE:g}, {MAX_TOLERANCE:g}] m, got {tolerance!r}",
            loc=("tolerance",),
        )
    if type(max_iterations) is not int or not (1 <= max_iterations <= MAX_ITERATIONS):
        if isinstance(max_iterations, bool) or not isinstance(max_iterations, int | np.integer):
            raise InvalidInput(
                f"max_iterations must be an integer, got {max_iterations!r}",
                loc=("max_iterations",),
            )
        if not (1 <= int(max_iterations) <= MAX_ITERATIONS):
            raise InvalidInput(
                f"max_iterations must be in [1, {MAX_ITERATIONS}], got {max_iterations!r}",
                loc=("max_iterations",),
            )


def distance(
    a: Body,
    b: Body,
    *,
    penetration: bool = True,
    tolerance: float = DEFAULT_TOLERANCE,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
) -> DistanceResult:
    """Distance between two convex bodies; penetration depth and direction when they overlap.

    Parameters
    ----------
    a, b : Body
        The two bodies (world frame).
    penetration : bool
        When the bodies overlap, run EPA for the depth and the direction of least translation
        (default). ``False``: report only ``colliding`` (depth 0.0, a common point).
    tolerance : float, [m]
        Absolute; compared with the duality gap of GJK and EPA (module docstring).
        ``1e-12 <= tolerance <= 1``.
    max_iterations : int
        Cap on GJK iterations and, separately, on EPA iterations; ``1..10,000``.

    Returns
    -------
    DistanceResult
        See the table "What the result means" in the module docstring.

    Raises
    ------
    InvalidInput
        ``tolerance`` or ``max_iterations`` out of range (``loc`` names it).
    """
    if tolerance is not DEFAULT_TOLERANCE or max_iterations is not DEFAULT_MAX_ITERATIONS:
        _check_options(tolerance, max_iterations)
        tolerance = float(tolerance)
        max_iterations = int(max_iterations)
    va = a._verts
    vb = b._verts
    if va is None and vb is None:
        w = _pair_nv(a._row, b._row, tolerance, max_iterations, 1 if penetration else 0)
    else:
        w = _pair(
            a._row,
            _NO_VERTICES if va is None else va,
            b._row,
            _NO_VERTICES if vb is None else vb,
            tolerance,
            max_iterations,
            1 if penetration else 0,
        )
    # ``_from_tuple(w)``, written out: the call costs ~0.025 µs, 2 % of a box-box query, on
    # the path benchmarked against coal (bench/bench_distance.py). Keep the two in step.
    r = _new(DistanceResult)
    d = r.__dict__
    d["_w"] = w
    d["distance"] = w[0]
    d["penetration_depth"] = w[1]
    d["iterations"] = w[2]
    d["status"] = STATUSES[w[3]]
    d["colliding"] = w[4]
    return r


def _from_tuple(w: tuple) -> DistanceResult:
    r = _new(DistanceResult)
    d = r.__dict__
    d["_w"] = w
    d["distance"] = w[0]
    d["penetration_depth"] = w[1]
    d["iterations"] = w[2]
    d["status"] = STATUSES[w[3]]
    d["colliding"] = w[4]
    return r


def _distance_general(
    a: Body,
    b: Body,
    *,
    penetration: bool = True,
    tolerance: float = DEFAULT_TOLERANCE,
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
) -> DistanceResult:
    """``distance`` without the closed-form short cuts (GJK/EPA always): for tests."""
    _check_options(tolerance, max_iterations)
    flags = (_k.F_PENETRATION if penetration else 0) | _k.F_NO_FAST_PATHS
    w = _pair(
        a._row,
        _NO_VERTICES if a._verts is None else a._verts,
        b._row,
        _NO_VERTICES if b._verts is None else b._verts,
        float(tolerance),
        int(max_iterations),
        flags,
    )
    return _from_tuple(w)
