"""Time-optimal acceleration-limited profiles of one axis from any state to any state.

The axis moves from ``(p0, v0)`` to ``(pf, vf)`` with ``|v| <= V`` and ``|a| <= A`` (the
acceleration is the control; it may jump). Own derivation; the structure (extremal profiles, blocked
durations, a brake pre-trajectory) follows ruckig's (Berscheid & Kröger 2021, "Jerk-limited
Real-time Trajectory Generation with Arbitrary Target States", RSS), the equations and the
second step do not. Units: see ``core.conventions``.

**Brake.** A start speed beyond the limit, ``|v0| > V``, is first brought back to ``±V`` at
full deceleration, for ``(|v0| - V)/A`` (as ruckig does); everything below starts from there.

**The family of a given duration** ``T`` (:func:`cruise_velocity`). Every profile considered is
"full acceleration from ``v0`` to a cruise velocity ``c``, cruise, full acceleration from ``c``
to ``vf``". It takes ``tA = |c - v0|/A``, ``tB = |vf - c|/A`` and cruises for
``tc = T - tA - tB >= 0``, so ``c`` ranges over ``|c - v0| + |c - vf| <= A·T``, ``|c| <= V``,
an interval ``[lo, hi]``. Integrating the three phases, the distance covered is::

    P(c) = c·T - ((c - v0)·|c - v0| + (c - vf)·|c - vf|) / (2A)

whose derivative is ``T - (tA + tB) = tc >= 0``: **P is non-decreasing**, piecewise quadratic with
breaks at ``v0`` and ``vf``. ``P(hi)`` is the farthest any admissible profile of duration ``T``
can go (it accelerates as long as it can, then decelerates as late as it can) and ``P(lo)``
the least far; every admissible profile lies between (the reachable set of a linear system under
convex limits is convex). So a duration ``T`` is feasible exactly when
``P(lo) <= D <= P(hi)`` (``D = pf - p0``), and then ``c`` solves one quadratic. This is the
second step (time synchronization) in closed form, and the feasibility test of a duration.

**Extremal profiles** (:func:`extremal_durations`, the first step). At the shortest duration, and
at either end of a blocked interval, ``D`` is ``P(lo)`` or ``P(hi)``: the profile has no cruise
below the limit. "Up" profiles accelerate at ``+A`` to a peak ``w >= max(v0, vf)`` and
decelerate at ``-A``::

    D = (w² - v0²)/(2A) + (w² - vf²)/(2A)   =>   w² = A·D + (v0² + vf²)/2

with both signs of ``w``; a peak above ``V`` is replaced by a cruise at ``V`` for
``(D - (2V² - v0² - vf²)/(2A))/V``. "Down" profiles are the mirror image (negate ``D``, ``v0``,
``vf``). The shortest valid one is the time-optimal profile; the durations between two others
are blocked when their midpoint fails the feasibility test above (with ``vf = 0`` nothing is).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from core.motion.profile import Profile, profile_from_phases

__all__ = ["SecondOrderAxis", "cruise_velocity", "extremal_durations"]

#: Relative slack [-] on a distance or duration compared with its bound: |x - bound| <= this
#: times the scale of the move is rounding of the closed forms, not an infeasible request.
RTOL = 1e-12


_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}


@njit(**_JIT)
def _brake(v0: float, vmax: float, amax: float) -> tuple[float, float]:
    """Duration and acceleration of the brake from ``|v0| > V`` back to ``±V``; (0, 0) if none."""
    if v0 > vmax:
        return (v0 - vmax) / amax, -amax
    if v0 < -vmax:
        return (-vmax - v0) / amax, amax
    return 0.0, 0.0


@njit(**_JIT)
def _distance(c: float, T: float, v0: float, vf: float, amax: float) -> float:
    """``P(c)`` of the module docstring [m]."""
    return c * T - ((c - v0) * abs(c - v0) + (c - vf) * abs(c - vf)) / (2.0 * amax)


@njit(**_JIT)
def cruise_velocity(
    distance: float, T: float, v0: float, vf: float, vmax: float, amax: float
) -> float:
    """The cruise velocity ``c`` of the profile of duration ``T`` covering ``distance`` [m/s].

    NaN when no admissible profile of duration ``T`` covers it (``T`` is blocked or too short).
    """
    # [lo, hi]: the cruise velocities possible within T
    half, mid = 0.5 * amax * T, 0.5 * (v0 + vf)
    lo, hi = max(mid - half, -vmax), min(mid + half, vmax)
    if lo > hi:
        # |v0 - vf| > A·T: even the direct ramp takes longer (or rounding at equality)
        if lo - hi > RTOL * (abs(v0) + abs(vf) + vmax):
            return math.nan
        lo = hi = 0.5 * (lo + hi)
    p_lo, p_hi = _distance(lo, T, v0, vf, amax), _distance(hi, T, v0, vf, amax)
    # relative to the move and to the axis's own length unit V²/A (a move of 1e-320 m is 0)
    slack = RTOL * (abs(distance) + abs(p_lo) + abs(p_hi) + vmax * T + vmax * vmax / amax)
    if distance < p_lo - slack or distance > p_hi + slack:
        return math.nan
    if distance <= p_lo:
        return lo
    if distance >= p_hi:
        return hi
    # the piece of P (between the breaks v0, vf) that holds the root
    a, b = lo, hi
    for brk in (min(v0, vf), max(v0, vf)):
        if a < brk < b:
            if _distance(brk, T, v0, vf, amax) >= distance:
                b = brk
            else:
                a = brk
    # on (a, b) the signs s0 = sign(c - v0), sf = sign(c - vf) are fixed:
    # P(c) = c·T - (s0·(c - v0)² + sf·(c - vf)²)/(2A), a quadratic q2·c² + q1·c + q0
    mid = 0.5 * (a + b)
    s0 = 1.0 if mid > v0 else -1.0
    sf = 1.0 if mid > vf else -1.0
    q2 = -(s0 + sf) / (2.0 * amax)
    q1 = T + (s0 * v0 + sf * vf) / amax
    q0 = -(s0 * v0 * v0 + sf * vf * vf) / (2.0 * amax) - distance
    if q2 == 0.0:
        c = -q0 / q1
    else:
        q = -0.5 * (q1 + math.copysign(math.sqrt(max(q1 * q1 - 4.0 * q2 * q0, 0.0)), q1))
        c = q / q2
        if q != 0.0:
            other = q0 / q  # the root nearer the piece
            if max(a - other, other - b, 0.0) < max(a - c, c - b, 0.0):
                c = other
    return min(max(c, a), b)


@njit(**_JIT)
def extremal_durations(distance: float, v0: float, vf: float, vmax: float, amax: float):
    """Durations [s] of the valid extremal profiles (module docstring), unsorted.

    Parameters
    ----------
    distance : float, [m]
        ``D = pf - p0`` (after any brake).
    v0, vf : float, [m/s]
        Within ``[-V, V]``.
    vmax, amax : float
        ``V > 0``, ``A > 0``.

    Returns
    -------
    tuple of 4 float
        NaN where a candidate is not valid.
    """
    found = [math.nan, math.nan, math.nan, math.nan]
    count = 0
    for sign in (1.0, -1.0):
        d, u0, uf = sign * distance, sign * v0, sign * vf
        w2 = amax * d + 0.5 * (u0 * u0 + uf * uf)
        if w2 < 0.0:
            continue
        root = math.sqrt(w2)
        for w in (root, -root):
            if w < max(u0, uf) - RTOL * (abs(u0) + abs(uf) + vmax):
                continue
            if w > vmax:
                cruise = (d - (2.0 * vmax * vmax - u0 * u0 - uf * uf) / (2.0 * amax)) / vmax
                found[count] = (2.0 * vmax - u0 - uf) / amax + max(cruise, 0.0)
            else:
                found[count] = max(2.0 * w - u0 - uf, 0.0) / amax
            count += 1
    return found[0], found[1], found[2], found[3]


@njit(**_JIT)
def _after_brake(p0: float, v0: float, vmax: float, amax: float):
    tb, ab = _brake(v0, vmax, amax)
    return tb, p0 + tb * (v0 + 0.5 * ab * tb), (v0 + ab * tb) if tb > 0.0 else v0


@njit(**_JIT)
def _feasible(T: float, p0: float, v0: float, pf: float, vf: float, vmax: float, amax: float):
    tb, p1, v1 = _after_brake(p0, v0, vmax, amax)
    return T >= tb and not math.isnan(cruise_velocity(pf - p1, T - tb, v1, vf, vmax, amax))


@njit(**_JIT)
def timings(rows, durations, counts, blocked):
    """Step 1 of many axes at once: for each row ``(p0, v0, pf, vf, V, A)``, its sorted
    distinct extremal durations (brake included) into ``durations[i, :counts[i]]``, and for
    each gap between two of them whether it is blocked (``blocked[i, k]``).

    Parameters
    ----------
    rows : ndarray, shape (n, 6)
    durations : ndarray, shape (n, 4), out
    counts : ndarray of int64, shape (n,), out
    blocked : ndarray of bool, shape (n, 3), out
    """
    for i in range(rows.shape[0]):
        p0, v0, pf, vf, vmax, amax = rows[i]
        tb, p1, v1 = _after_brake(p0, v0, vmax, amax)
        n = 0
        for T in extremal_durations(pf - p1, v1, vf, vmax, amax):
            if math.isnan(T):
                continue
            T += tb
            k = n  # insertion sort of at most 4
            while k > 0 and durations[i, k - 1] > T:
                durations[i, k] = durations[i, k - 1]
                k -= 1
            durations[i, k] = T
            n += 1
        m = 0  # drop durations equal to the previous one within rounding
        for k in range(n):
            T = durations[i, k]
            if m == 0 or T - durations[i, m - 1] > 8 * 2.2e-16 * max(T, 1.0):
                durations[i, m] = T
                m += 1
        counts[i] = m
        for k in range(m - 1):
            mid = 0.5 * (durations[i, k] + durations[i, k + 1])
            blocked[i, k] = not _feasible(mid, p0, v0, pf, vf, vmax, amax)


def timing_of_rows(rows: np.ndarray) -> list[tuple[float, list[tuple[float, float]]] | None]:
    """:func:`timings` for rows ``(p0, v0, pf, vf, V, A)``: ``(minimum, blocked intervals)`` per
    row, None for a row without an extremal profile (numbers beyond double precision)."""
    n = rows.shape[0]
    durations = np.empty((n, 4))
    counts = np.zeros(n, dtype=np.int64)
    blocked = np.zeros((n, 3), dtype=np.bool_)
    timings(np.ascontiguousarray(rows, dtype=np.float64), durations, counts, blocked)
    out: list[tuple[float, list[tuple[float, float]]] | None] = []
    for i in range(n):
        c, d = int(counts[i]), durations[i].tolist()
        gaps = [(d[k], d[k + 1]) for k in range(c - 1) if blocked[i, k]]
        out.append((d[0], gaps) if c else None)
    return out


@dataclass(frozen=True)
class SecondOrderAxis:
    """One axis's second-order problem: its extremal durations and its profile for any duration.

    Attributes
    ----------
    p0, v0, pf, vf : float
        Start and target state [m], [m/s].
    vmax, amax : float
        Limits [m/s], [m/s²].
    """

    p0: float
    v0: float
    pf: float
    vf: float
    vmax: float
    amax: float

    @property
    def brake(self) -> tuple[float, float]:
        """Duration [s] and acceleration [m/s²] of the brake pre-trajectory."""
        return _brake(self.v0, self.vmax, self.amax)

    def _args(self) -> tuple[float, ...]:
        return self.p0, self.v0, self.pf, self.vf, self.vmax, self.amax

    def feasible(self, T: float) -> bool:
        """Whether some admissible profile arrives in exactly ``T`` [s] (the brake included)."""
        return bool(_feasible(float(T), *self._args()))

    @staticmethod
    def timings(axes: list[SecondOrderAxis]) -> list[tuple[float, list] | None]:
        """Each axis's minimum duration and blocked intervals ``(left, right)``, open, [s], in
        one compiled call; None for an axis without an extremal profile."""
        return timing_of_rows(np.array([axis._args() for axis in axes]))

    def profile(self, T: float, *, optimal: bool) -> Profile:
        """The profile of duration ``T`` [s] (which must be feasible).

        ``optimal`` says that ``T`` is this axis's own minimum (or an end of its blocked
        interval), so a cruise below the limit is reported as bound by nothing rather than by
        synchronization.
        """
        tb, p1, v1 = _after_brake(self.p0, self.v0, self.vmax, self.amax)
        A, V = self.amax, self.vmax
        c = cruise_velocity(self.pf - p1, T - tb, v1, self.vf, V, A)
        if math.isnan(c):
            raise AssertionError(f"duration {T} s is not feasible for {self}")
        ta, tf = abs(c - v1) / A, abs(self.vf - c) / A
        tc = max(T - tb - ta - tf, 0.0)
        at_limit = abs(abs(c) - V) <= RTOL * V
        cruise_limit = "velocity" if at_limit else (None if optimal else "synchronization")
        phases = [
            (tb, self.brake[1], 0.0, "brake", "acceleration"),
            (ta, math.copysign(A, c - v1), 0.0, _kind(v1, c), "acceleration"),
            (tc, 0.0, 0.0, "cruise", cruise_limit),
            (tf, math.copysign(A, self.vf - c), 0.0, _kind(c, self.vf), "acceleration"),
        ]
        return profile_from_phases(
            self.p0, self.v0, 0.0, phases, continuous_acceleration=False, total=T
        )


def _kind(v_start: float, v_end: float) -> str:
    return "accelerate" if abs(v_end) > abs(v_start) else "decelerate"
