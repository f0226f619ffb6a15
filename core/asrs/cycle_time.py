"""Stacker-crane (transelevator) cycle times under random storage.

Model
-----
Bozer & White (1984), "Travel-time models for automated storage/retrieval systems",
IIE Transactions 16(4):329-338, as used by the seed paper (its refs [5, 29], §3, eqs 7-14):

* a rack face of length ``L`` (x, travel along the aisle) and height ``H`` (z, lift), the
  input/output (I/O) point at its lower corner (x = 0, z = 0);
* random storage: each location is uniform over the face;
* both axes move at once, so a leg lasts ``max(t_x, t_z)`` (Chebyshev travel).

With constant velocities (the paper's model) ``t_X = L/v_x``, ``t_Z = H/v_z`` (eq 8),
``T = max(t_X, t_Z)`` and ``Q = min(t_X/t_Z, t_Z/t_X)`` (eq 12):

* expected one-way travel ``E = T (1/2 + Q²/6)`` (eq 13),
* single command ``T_SC = 2E + 2 T_LU`` (eqs 7, 14),
* expected travel between two random locations ``E(TB) = T (1/3 + Q²/6 - Q³/30)``,
* dual command ``E(DC) = T/30 (40 + 15 Q² - Q³) + 4 T_LU`` (= 2E + E(TB) + 4 T_LU).

Acceleration-aware model (beyond the paper)
-------------------------------------------
With a finite acceleration ``a`` an axis covers a distance ``d`` on the rest-to-rest time-optimal
profile (the ``/plan`` profile with ``n* = max(2, 1 + d a / v²)``): ``τ(d) = d/v + v/a`` when
``d >= v²/a`` (trapezoid), else ``2 sqrt(d/a)`` (triangle). The expectations are then computed
exactly from the per-axis travel-time distributions,

    E[max(U, V)] = ∫₀^∞ (1 - F_U(t) F_V(t)) dt,

where ``F_U(t) = P(τ_x(X) <= t)``. The distance ``d`` is uniform on ``[0, L]`` for a one-way leg
from the I/O point and triangular (``P(|X₁ - X₂| <= d) = 1 - (1 - d/L)²``) between two random
locations. Since ``τ⁻¹`` is quadratic (triangle) or linear (trapezoid) in ``t``, the integrand is a
polynomial of degree <= 8 between breakpoints, and Gauss-Legendre quadrature with 5 nodes per
piece integrates it exactly (to rounding). No Monte Carlo, no constant-velocity approximation.

FEM 9.851 reference cycles
--------------------------
FEM 9.851 (Fédération Européenne de la Manutention, "Performance data of S/R machines - cycle
times", 1978/2003): points ``P1 = (L/5, 2H/3)`` and ``P2 = (2L/3, H/5)``; the single cycle is the
mean of the round trips I/O→P1→I/O and I/O→P2→I/O, plus 2 T_LU; the dual cycle is
I/O→P1→P2→I/O, plus 4 T_LU. Each leg uses the same travel model as the rest of the result.

Units and frames: see ``core.conventions`` (rack face in the x-z plane, SI units).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from core import conventions as cv
from core.errors import InvalidInput
from core.motion.trapezoid import acceleration_terms, time_optimal, velocity_terms

# 5-point Gauss-Legendre integrates polynomials of degree <= 9 exactly on each piece.
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(5)


@dataclass(frozen=True)
class AxisTravel:
    """Rest-to-rest travel of one crane axis.

    Parameters
    ----------
    max_velocity : float, [m/s]
        Cruise speed, > 0.
    max_acceleration : float, [m/s²]
        Acceleration and deceleration, > 0; ``math.inf`` gives the constant-velocity model.
    """

    max_velocity: float
    max_acceleration: float = math.inf

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_velocity) and self.max_velocity > 0):
            raise InvalidInput(f"max_velocity must be > 0 and finite, got {self.max_velocity}")
        if not (self.max_acceleration > 0):
            raise InvalidInput(f"max_acceleration must be > 0, got {self.max_acceleration}")

    @property
    def constant_velocity(self) -> bool:
        return math.isinf(self.max_acceleration)

    def time(self, distance: np.ndarray | float) -> np.ndarray:
        """[s] time-optimal rest-to-rest travel time over ``distance`` [m] (any sign).

        The ``/plan`` profile with ``n*`` (``core.motion.trapezoid.time_optimal``).
        """
        d = np.abs(np.asarray(distance, dtype=float))
        v, a = self.max_velocity, self.max_acceleration
        if self.constant_velocity:
            return d / v
        return time_optimal(velocity_terms(d, v), acceleration_terms(d, a))[1]

    def distance_within(self, t: np.ndarray) -> np.ndarray:
        """[m] the longest distance covered in time ``t`` [s] (the inverse of ``time``)."""
        t = np.maximum(np.asarray(t, dtype=float), 0.0)
        v, a = self.max_velocity, self.max_acceleration
        if self.constant_velocity:
            return v * t
        t_switch = 2.0 * v / a
        return np.where(t <= t_switch, a * t * t / 4.0, v * (t - v / a))

    def breakpoints(self) -> list[float]:
        """[s] where ``distance_within`` changes formula."""
        return [] if self.constant_velocity else [2.0 * self.max_velocity / self.max_acceleration]


@dataclass(frozen=True)
class SingleJob:
    """A single-command cycle: I/O → ``location`` → I/O. ``location`` = (x, z) [m]."""

    location: tuple[float, float]


@dataclass(frozen=True)
class DualJob:
    """A dual-command cycle: I/O → ``store`` → ``retrieve`` → I/O. Points are (x, z) [m]."""

    store: tuple[float, float]
    retrieve: tuple[float, float]


@dataclass(frozen=True)
class JobTime:
    """[s] ``travel_time`` is the legs only; ``cycle_time`` adds 2 or 4 handling times.

    ``path`` is the cycle's (x, z) waypoints [m], from the I/O point back to it.
    """

    kind: str
    travel_time: float
    cycle_time: float
    path: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class CycleTimes:
    """Cycle-time figures of one rack face and crane, all in seconds (throughput per hour).

    ``t_horizontal``, ``t_vertical``, ``T`` and ``Q`` are always the constant-velocity
    quantities of the paper's eqs 8 and 12; every other figure uses the travel model
    named by ``model``.
    """

    t_horizontal: float
    t_vertical: float
    T: float
    Q: float
    expected_one_way: float
    single_command: float
    dual_command: float
    travel_between: float
    throughput_single: float
    throughput_dual: float
    fem_single: float
    fem_dual: float
    model: str
    fem_points: tuple[tuple[float, float], tuple[float, float]]
    jobs: tuple[JobTime, ...] = field(default=())

    @property
    def jobs_total_time(self) -> float:
        return float(sum(j.cycle_time for j in self.jobs))


def bozer_white_constants(t_horizontal: float, t_vertical: float) -> tuple[float, float]:
    """``(T, Q)`` of eq 12: the longer full-travel time and the shape factor in [0, 1]."""
    T = max(t_horizontal, t_vertical)
    Q = min(t_horizontal, t_vertical) / T
    return T, Q


def expected_one_way_constant_velocity(T: float, Q: float) -> float:
    """[s] eq 13: E = T (1/2 + Q²/6), the expected I/O → random location travel."""
    return T * (0.5 + Q * Q / 6.0)


def travel_between_constant_velocity(T: float, Q: float) -> float:
    """[s] Bozer & White: E(TB) = T (1/3 + Q²/6 - Q³/30), between two random locations."""
    return T * (1.0 / 3.0 + Q * Q / 6.0 - Q**3 / 30.0)


def dual_command_constant_velocity(T: float, Q: float) -> float:
    """[s] Bozer & White: E(DC) = T/30 (40 + 15 Q² - Q³), travel only (no handling)."""
    return T / 30.0 * (40.0 + 15.0 * Q * Q - Q**3)


def _expected_max(cdf_x, cdf_z, t_end: float, breaks: Sequence[float]) -> float:
    """∫₀^t_end (1 - F_x(t) F_z(t)) dt, exact for piecewise polynomials with these breaks."""
    knots = sorted({0.0, t_end, *(b for b in breaks if 0.0 < b < t_end)})
    lo = np.asarray(knots[:-1])
    hi = np.asarray(knots[1:])
    half = 0.5 * (hi - lo)
    t = (0.5 * (hi + lo))[:, None] + half[:, None] * _GL_NODES[None, :]
    integrand = 1.0 - cdf_x(t) * cdf_z(t)
    return float(np.sum(half * (integrand @ _GL_WEIGHTS)))


def expected_one_way(length: float, height: float, x: AxisTravel, z: AxisTravel) -> float:
    """[s] E[max(τ_x(X), τ_z(Z))] with X ~ U(0, L), Z ~ U(0, H): I/O → random location."""

    def cdf_x(t):
        return np.minimum(x.distance_within(t) / length, 1.0)

    def cdf_z(t):
        return np.minimum(z.distance_within(t) / height, 1.0)

    t_x, t_z = float(x.time(length)), float(z.time(height))
    breaks = [t_x, t_z, *x.breakpoints(), *z.breakpoints()]
    return _expected_max(cdf_x, cdf_z, max(t_x, t_z), breaks)


def expected_travel_between(length: float, height: float, x: AxisTravel, z: AxisTravel) -> float:
    """[s] expected leg between two independent random locations (|X₁ - X₂| triangular)."""

    def cdf_x(t):
        u = np.minimum(x.distance_within(t) / length, 1.0)
        return 1.0 - (1.0 - u) ** 2

    def cdf_z(t):
        u = np.minimum(z.distance_within(t) / height, 1.0)
        return 1.0 - (1.0 - u) ** 2

    t_x, t_z = float(x.time(length)), float(z.time(height))
    breaks = [t_x, t_z, *x.breakpoints(), *z.breakpoints()]
    return _expected_max(cdf_x, cdf_z, max(t_x, t_z), breaks)


def leg_time(p: Sequence[float], q: Sequence[float], x: AxisTravel, z: AxisTravel) -> float:
    """[s] Chebyshev leg from ``p`` to ``q`` (x, z): both axes move at once."""
    return float(max(x.time(q[0] - p[0]), z.time(q[1] - p[1])))


def fem_9851_points(length: float, height: float) -> tuple[tuple[float, float], ...]:
    """FEM 9.851 reference points P1 = (L/5, 2H/3), P2 = (2L/3, H/5), as (x, z) [m]."""
    return ((length / 5.0, 2.0 * height / 3.0), (2.0 * length / 3.0, height / 5.0))


def _check_location(point: Sequence[float], length: float, height: float, loc: tuple) -> None:
    for axis, (value, bound) in enumerate(((point[0], length), (point[1], height))):
        name = "x" if axis == 0 else "z"
        side = "rack.length" if axis == 0 else "rack.height"
        if not (0.0 <= value <= bound):
            raise InvalidInput(
                f"job location {name} = {value} m is outside the rack face "
                f"[0, {bound}] m ({side} = {bound} m)",
                loc=(*loc, axis),
            )


def job_times(
    jobs: Sequence[SingleJob | DualJob],
    *,
    length: float,
    height: float,
    horizontal: AxisTravel,
    vertical: AxisTravel,
    load_unload_time: float = 0.0,
) -> tuple[JobTime, ...]:
    """Travel and cycle times of concrete jobs, in the order given.

    Raises
    ------
    InvalidInput
        A location outside the rack face; ``loc`` = ``("jobs", i, field, axis)``.
    """
    io = (0.0, 0.0)
    out = []
    for i, job in enumerate(jobs):
        if isinstance(job, SingleJob):
            _check_location(job.location, length, height, ("jobs", i, "location"))
            kind, stops, handling = "single", (job.location,), 2.0
        else:
            _check_location(job.store, length, height, ("jobs", i, "store"))
            _check_location(job.retrieve, length, height, ("jobs", i, "retrieve"))
            kind, stops, handling = "dual", (job.store, job.retrieve), 4.0
        path = (io, *(tuple(map(float, p)) for p in stops), io)
        travel = sum(leg_time(p, q, horizontal, vertical) for p, q in itertools.pairwise(path))
        out.append(JobTime(kind, travel, travel + handling * load_unload_time, path))
    return tuple(out)


def cycle_times(
    *,
    length: float,
    height: float,
    horizontal: AxisTravel,
    vertical: AxisTravel,
    load_unload_time: float = 0.0,
    jobs: Sequence[SingleJob | DualJob] = (),
) -> CycleTimes:
    """Expected single and dual command cycle times, FEM 9.851 cycles and job times.

    Parameters
    ----------
    length, height : float, [m]
        Rack face length (x, along the aisle) and height (z), > 0.
    horizontal, vertical : AxisTravel
        Travel (x) and lift (z) axes; both with infinite acceleration gives the paper's
        constant-velocity model (closed forms), otherwise the exact acceleration-aware model.
    load_unload_time : float, [s]
        ``T_LU``: time of one pick or one deposit (2 per single, 4 per dual cycle).
    jobs : sequence of SingleJob or DualJob
        Concrete cycles to time, returned in the same order.

    Returns
    -------
    CycleTimes

    Raises
    ------
    InvalidInput
        Non-positive sizes, or a job location outside the rack face.
    """
    for name, value in (("length", length), ("height", height)):
        if not (math.isfinite(value) and 0.0 < value <= cv.MAX_LENGTH):
            raise InvalidInput(
                f"rack.{name} must be in (0, {cv.MAX_LENGTH}] m, got {value}", loc=("rack", name)
            )
    with np.errstate(all="ignore"):  # overflow is caught below and reported as such
        return _cycle_times(length, height, horizontal, vertical, load_unload_time, jobs)


def _cycle_times(length, height, horizontal, vertical, load_unload_time, jobs) -> CycleTimes:
    t_h = length / horizontal.max_velocity
    t_v = height / vertical.max_velocity
    T, Q = bozer_white_constants(t_h, t_v)
    cv_model = horizontal.constant_velocity and vertical.constant_velocity
    if cv_model:
        e1 = expected_one_way_constant_velocity(T, Q)
        tb = travel_between_constant_velocity(T, Q)
    else:
        e1 = expected_one_way(length, height, horizontal, vertical)
        tb = expected_travel_between(length, height, horizontal, vertical)
    tlu = load_unload_time
    sc = 2.0 * e1 + 2.0 * tlu
    dc = 2.0 * e1 + tb + 4.0 * tlu
    p1, p2 = fem_9851_points(length, height)
    io = (0.0, 0.0)
    fem_sc = (
        leg_time(io, p1, horizontal, vertical) + leg_time(io, p2, horizontal, vertical)
    ) + 2.0 * tlu
    fem_dc = (
        leg_time(io, p1, horizontal, vertical)
        + leg_time(p1, p2, horizontal, vertical)
        + leg_time(p2, io, horizontal, vertical)
        + 4.0 * tlu
    )
    figures = (t_h, t_v, e1, tb, sc, dc, fem_sc, fem_dc, cv.SECONDS_PER_HOUR / sc)
    if not all(math.isfinite(f) and f <= cv.MAX_CYCLE_FIGURE for f in figures):
        raise InvalidInput(
            f"these limits give cycle figures beyond {cv.MAX_CYCLE_FIGURE:g} (s or cycles per "
            f"hour): rack {length} x {height} m, max_velocity {horizontal.max_velocity} / "
            f"{vertical.max_velocity} m/s"
            + (
                ""
                if cv_model
                else f", max_acceleration {horizontal.max_acceleration} / "
                f"{vertical.max_acceleration} m/s²"
            )
            + "; check their units"
        )
    timed = job_times(
        jobs,
        length=length,
        height=height,
        horizontal=horizontal,
        vertical=vertical,
        load_unload_time=tlu,
    )
    return CycleTimes(
        t_horizontal=t_h,
        t_vertical=t_v,
        T=T,
        Q=Q,
        expected_one_way=e1,
        single_command=sc,
        dual_command=dc,
        travel_between=tb,
        throughput_single=cv.SECONDS_PER_HOUR / sc,
        throughput_dual=cv.SECONDS_PER_HOUR / dc,
        fem_single=fem_sc,
        fem_dual=fem_dc,
        model="constant-velocity" if cv_model else "acceleration-aware",
        fem_points=(p1, p2),
        jobs=timed,
    )
