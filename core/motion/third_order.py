"""Time-optimal jerk-limited (S-curve) profiles of one axis from any state to any state.

The axis moves from ``(p0, v0, a0)`` to ``(pf, vf, af)`` with ``|v| <= V``, ``|a| <= A`` and
``|j| <= J``. Own derivation (the polynomials below were derived with a computer algebra system
from the phase integrals and are checked case by case against ruckig in the tests); the
structure follows ruckig's (Berscheid & Kröger 2021, RSS): a brake pre-trajectory, extremal
profiles of two shapes and their blocked durations. The second step (a profile of a given
duration) is not ruckig's: see :mod:`core.motion.third_order_steps`. Units: see
``core.conventions``.

**Brake** (:func:`brake_phases`). A start the limits cannot hold, ``|a0| > A`` or a velocity that
is or will be beyond ``V`` (``v0 + a0·|a0|/(2J)`` past it), is first brought back: the
acceleration is ramped at full jerk toward the other sign until the velocity is back at the
limit, holding ``∓A`` if it gets there first (ruckig's rules, reformulated).

**Shapes.** "Up" profiles ramp the acceleration at ``+J`` to a peak ``x``, hold it (only at
``x = A``), ramp at ``-J`` through a cruise at ``V`` (only when reached) to a trough ``y``, hold
it (only at ``y = -A``) and ramp at ``+J`` to ``af``; "down" profiles are the mirror image
(negate every input and the jerk). With ``K = J·(vf - v0) + (a0² - af²)/2`` the velocity
condition is ``x² - y² + J·(x·t1 + y·t5) = K``, and the position condition gives, per case,
one polynomial in one unknown (:mod:`core.motion.third_order_steps`). The brake and the batch of
step 1 over many axes (:func:`timings`) are compiled with numba, like the steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from operator import attrgetter

import numpy as np
from numba import njit

from core.motion import third_order_steps as steps
from core.motion.profile import Profile, profile_from_phases
from core.motion.third_order_steps import LIMIT_RTOL

__all__ = ["ThirdOrderAxis", "brake_phases", "timings"]

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}


# ---- brake pre-trajectory (module docstring) ------------------------------------------------


@njit(**_JIT)
def _v_after(v, a, j, t):
    return v + t * (a + 0.5 * j * t)


@njit(**_JIT)
def _velocity_brake(v0, a0, V, A, J):
    """Ramp the acceleration down at ``-J`` until ``v`` is back at ``V`` (hold ``-A`` if hit).

    ``v(t) = v0 + a0·t - J·t²/2`` reaches ``V`` at ``(a0 + sqrt(a0² + 2J(v0 - V)))/J``; a
    switch to ``+J`` at ``(a0 + sqrt(a0²/2 + J(v0 + V)))/J`` would end at rest on ``-V``
    instead, so the earlier of the two ends the ramp. If ``a`` reaches ``-A`` before
    (``(a0 + A)/J``), ``-A`` is held until ``V`` (or the point from which a ``+J`` ramp ends on
    ``-V``). Returns ``(t_ramp, t_hold)``.
    """
    to_a = (a0 + A) / J
    to_v = (a0 + math.sqrt(max(a0 * a0 + 2.0 * J * (v0 - V), 0.0))) / J
    to_v_other = (a0 + math.sqrt(max(0.5 * a0 * a0 + J * (v0 + V), 0.0))) / J
    ramp = min(to_v, to_v_other)
    if to_a < ramp:
        v_a = _v_after(v0, a0, -J, to_a)
        hold = min((v_a - V) / A, (v_a + V) / A - A / (2.0 * J))
        return max(to_a, 0.0), max(hold, 0.0)
    return max(ramp, 0.0), 0.0


@njit(**_JIT)
def _acceleration_brake(v0, a0, V, A, J):
    """``a0 > A``: ramp down at ``-J`` to ``A``, or on to a velocity brake when ``v`` would
    pass ``V`` before ``a`` is 0. Returns ``(t_ramp, t_hold)``."""
    to_a = (a0 - A) / J
    if _v_after(v0, a0, -J, a0 / J) > V:
        return _velocity_brake(v0, a0, V, A, J)
    v_a = _v_after(v0, a0, -J, to_a)
    if v_a < -V:
        # still below -V at a = A: hold A until v is back (or a -J ramp ends on V)
        return to_a, max(min((-V - v_a) / A, (V - v_a) / A - A / (2.0 * J)), 0.0)
    return to_a, 0.0


@njit(**_JIT)
def brake(v0, a0, V, A, J):
    """The brake pre-trajectory: ``(t_ramp, t_hold, jerk)``, a ramp at ``jerk`` and a hold;
    zero durations when the start is within the limits."""
    if a0 > A:
        t, h = _acceleration_brake(v0, a0, V, A, J)
        return t, h, -J
    if a0 < -A:
        t, h = _acceleration_brake(-v0, -a0, V, A, J)
        return t, h, J
    if (v0 > V and v0 - a0 * a0 / (2.0 * J) > -V) or (a0 > 0.0 and v0 + a0 * a0 / (2 * J) > V):
        t, h = _velocity_brake(v0, a0, V, A, J)
        return t, h, -J
    if (v0 < -V and v0 + a0 * a0 / (2.0 * J) < V) or (a0 < 0.0 and v0 - a0 * a0 / (2 * J) < -V):
        t, h = _velocity_brake(-v0, -a0, V, A, J)
        return t, h, J
    return 0.0, 0.0, 0.0


# ---- step 1 of many axes: minimum duration and blocked intervals ----------------------------


@njit(**_JIT)
def timings(rows, durations, counts, blocked):
    """For each row ``(p0, v0, a0, pf, vf, af, V, A, J)`` its sorted distinct extremal
    durations (the brake included) into ``durations[i, :counts[i]]`` and, for each gap between
    two of them, whether it is blocked (``blocked[i, k]``)."""
    cand, roots, found, kept = steps.workspace()
    head = np.empty((2, 2))
    for i in range(rows.shape[0]):
        p0, v0, a0, pf, vf, af, V, A, J = rows[i]
        t_ramp, t_hold, jb = brake(v0, a0, V, A, J)
        head[0] = t_ramp, jb
        head[1] = t_hold, 0.0
        dp, v1, a1 = steps.integrate(v0, a0, head)
        tb = t_ramp + t_hold
        pd = pf - p0 - dp
        n = steps.sorted_extremal(pd, v1, a1, vf, af, V, A, J, cand, roots, found, kept)
        counts[i] = min(n, durations.shape[1])
        for k in range(counts[i]):
            durations[i, k] = found[k] + tb
        for k in range(counts[i] - 1):
            mid = 0.5 * (found[k] + found[k + 1])
            blocked[i, k] = not steps.feasible(mid, pd, v1, a1, vf, af, V, A, J, cand)


def brake_phases(v0: float, a0: float, V: float, A: float, J: float) -> list[tuple[float, float]]:
    """``(duration, jerk)`` of the brake pre-trajectory; ``[]`` when the start is within limits."""
    t_ramp, t_hold, jerk = brake(v0, a0, V, A, J)
    return [(t, j) for t, j in ((t_ramp, jerk), (t_hold, 0.0)) if t > 0.0]


def _rows(phases: np.ndarray, count: int) -> list[tuple[float, float]]:
    return [(float(dt), float(j)) for dt, j in phases[:count] if dt > 0.0]


@dataclass(frozen=True)
class ThirdOrderAxis:
    """One axis's third-order problem: extremal durations and its profile of any duration.

    Attributes
    ----------
    p0, v0, a0, pf, vf, af : float
        Start and target state [m], [m/s], [m/s²].
    vmax, amax, jmax : float
        Limits [m/s], [m/s²], [m/s³].
    """

    p0: float
    v0: float
    a0: float
    pf: float
    vf: float
    af: float
    vmax: float
    amax: float
    jmax: float

    def _problem(self) -> tuple[list[tuple[float, float]], float, tuple[float, ...]]:
        """Brake phases, their duration, and the arguments of the steps after the brake."""
        head = brake_phases(self.v0, self.a0, self.vmax, self.amax, self.jmax)
        dp, v, a = steps.integrate(self.v0, self.a0, np.array(head).reshape(-1, 2))
        limits = (self.vmax, self.amax, self.jmax)
        return (
            head,
            sum(dt for dt, _ in head),
            (self.pf - self.p0 - dp, v, a, self.vf, self.af, *limits),
        )

    def extremal(self) -> list[tuple[float, list[tuple[float, float]]]]:
        """Sorted ``(duration, phases)`` of the extremal profiles, the brake included."""
        head, tb, args = self._problem()
        durations, profiles, n = steps.extremal(*args)
        return [(tb + float(durations[k]), head + _rows(profiles[k], 7)) for k in range(n)]

    @staticmethod
    def timings(axes: list[ThirdOrderAxis]) -> list[tuple[float, list] | None]:
        """Each axis's minimum duration and blocked intervals ``(left, right)``, open, [s], in
        one compiled call; None for an axis without an extremal profile."""
        rows = np.array([_state(a) for a in axes], dtype=np.float64)
        n = rows.shape[0]
        durations = np.empty((n, steps.MAX_CANDIDATES))
        counts = np.zeros(n, dtype=np.int64)
        blocked = np.zeros((n, steps.MAX_CANDIDATES), dtype=np.bool_)
        timings(rows, durations, counts, blocked)
        out: list[tuple[float, list] | None] = []
        for i, c in enumerate(counts.tolist()):
            d = durations[i, :c].tolist()
            gaps = [(d[k], d[k + 1]) for k in np.flatnonzero(blocked[i, : c - 1]).tolist()]
            out.append((d[0], gaps) if c else None)
        return out

    def profile(self, T: float, *, optimal: bool) -> Profile:
        """The profile of duration ``T`` [s] (feasible); an extremal one when ``optimal``."""
        head, tb, args = self._problem()
        phases = None
        if optimal:
            best = min(self.extremal(), key=lambda item: abs(item[0] - T))
            if abs(best[0] - T) <= 1e-9 * max(T, 1.0):
                phases = best[1][len(head) :]
        if phases is None:
            found, count = steps.of_duration(T - tb, *args)
            if count < 0:
                raise AssertionError(f"duration {T} s is not feasible for {self}")
            phases = _rows(found, count)
        return self._report(head, phases, T, optimal)

    def _report(self, head: list, phases: list, T: float, optimal: bool) -> Profile:
        V, A, J = self.vmax, self.amax, self.jmax
        rows = []
        v, a = self.v0, self.a0
        for k, (dt, j) in enumerate(head + phases):
            if k < len(head):
                kind, limit = "brake", "jerk" if j != 0.0 else "acceleration"
            elif j != 0.0:
                kind = "jerk"
                limit = "jerk" if abs(abs(j) - J) <= LIMIT_RTOL * J else "synchronization"
            elif a != 0.0:
                kind = "accelerate" if a * v >= 0.0 else "decelerate"
                at = abs(abs(a) - A) <= 1e-9 * A
                limit = "acceleration" if at else "synchronization"
            else:
                kind = "cruise"
                at = abs(abs(v) - V) <= 1e-9 * V
                limit = "velocity" if at else (None if optimal else "synchronization")
            rows.append((dt, 0.0, j, kind, limit))
            v += dt * (a + 0.5 * dt * j)
            a += dt * j
        return profile_from_phases(
            self.p0, self.v0, self.a0, rows, continuous_acceleration=True, total=T
        )


#: ``ThirdOrderAxis`` as the row ``(p0, v0, a0, pf, vf, af, V, A, J)`` of :func:`timings`
_state = attrgetter(*(f.name for f in fields(ThirdOrderAxis)))
