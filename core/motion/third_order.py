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
one polynomial in one unknown (:mod:`core.motion.third_order_steps`).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

from core.motion import third_order_steps as steps
from core.motion.profile import Profile, profile_from_phases
from core.motion.third_order_steps import LIMIT_RTOL, Phases, integrate

__all__ = ["ThirdOrderAxis", "brake_phases"]


def _v_after(v: float, a: float, j: float, t: float) -> float:
    return v + t * (a + 0.5 * j * t)


def _velocity_brake(v0: float, a0: float, V: float, A: float, J: float) -> Phases:
    """Ramp the acceleration down at ``-J`` until ``v`` is back at ``V`` (hold ``-A`` if hit).

    ``v(t) = v0 + a0·t - J·t²/2`` reaches ``V`` at ``(a0 + sqrt(a0² + 2J(v0 - V)))/J``; a
    switch to ``+J`` at ``(a0 + sqrt(a0²/2 + J(v0 + V)))/J`` would end at rest on ``-V``
    instead, so the earlier of the two ends the ramp. If ``a`` reaches ``-A`` before
    (``(a0 + A)/J``), ``-A`` is held until ``V`` (or the point from which a ``+J`` ramp ends on
    ``-V``).
    """
    to_a = (a0 + A) / J
    to_v = (a0 + math.sqrt(max(a0 * a0 + 2.0 * J * (v0 - V), 0.0))) / J
    to_v_other = (a0 + math.sqrt(max(0.5 * a0 * a0 + J * (v0 + V), 0.0))) / J
    ramp = min(to_v, to_v_other)
    if to_a < ramp:
        v_a = _v_after(v0, a0, -J, to_a)
        hold = min((v_a - V) / A, (v_a + V) / A - A / (2.0 * J))
        return [(max(to_a, 0.0), -J), (max(hold, 0.0), 0.0)]
    return [(max(ramp, 0.0), -J)]


def _acceleration_brake(v0: float, a0: float, V: float, A: float, J: float) -> Phases:
    """``a0 > A``: ramp down at ``-J`` to ``A``, or on to a velocity brake when ``v`` would
    pass ``V`` before ``a`` is 0."""
    to_a = (a0 - A) / J
    if _v_after(v0, a0, -J, a0 / J) > V:
        return _velocity_brake(v0, a0, V, A, J)
    v_a = _v_after(v0, a0, -J, to_a)
    if v_a < -V:
        # still below -V at a = A: hold A until v is back (or a -J ramp ends on V)
        hold = min((-V - v_a) / A, (V - v_a) / A - A / (2.0 * J))
        return [(to_a, -J), (max(hold, 0.0), 0.0)]
    return [(to_a, -J)]


def brake_phases(v0: float, a0: float, V: float, A: float, J: float) -> Phases:
    """``(duration, jerk)`` of the brake pre-trajectory; ``[]`` when the start is within limits."""

    def mirrored(phases: Phases) -> Phases:
        return [(dt, -j) for dt, j in phases]

    if a0 > A:
        return _acceleration_brake(v0, a0, V, A, J)
    if a0 < -A:
        return mirrored(_acceleration_brake(-v0, -a0, V, A, J))
    if (v0 > V and v0 - a0 * a0 / (2.0 * J) > -V) or (a0 > 0.0 and v0 + a0 * a0 / (2 * J) > V):
        return _velocity_brake(v0, a0, V, A, J)
    if (v0 < -V and v0 + a0 * a0 / (2.0 * J) < V) or (a0 < 0.0 and v0 - a0 * a0 / (2 * J) < -V):
        return mirrored(_velocity_brake(-v0, -a0, V, A, J))
    return []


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

    def _start(self) -> tuple[Phases, float, float, float, float]:
        """Brake phases, their duration, and the state after them (position, velocity, accel)."""
        brake = brake_phases(self.v0, self.a0, self.vmax, self.amax, self.jmax)
        dp, v, a = integrate(self.v0, self.a0, brake)
        return brake, sum(dt for dt, _ in brake), self.p0 + dp, v, a

    def _problem(self) -> tuple[Phases, float, steps.Problem]:
        brake, tb, p1, v1, a1 = self._start()
        problem = steps.Problem(
            self.pf - p1, v1, a1, self.vf, self.af, self.vmax, self.amax, self.jmax
        )
        return brake, tb, problem

    def extremal(self) -> list[tuple[float, Phases]]:
        """Sorted ``(duration, phases)`` of the extremal profiles, the brake included."""
        brake, tb, problem = self._problem()
        found = sorted(steps.extremal_profiles(problem), key=lambda item: item[0])
        out: list[tuple[float, Phases]] = []
        for T, phases in found:
            if not out or T - out[-1][0] > 1e-12 * max(T, 1.0):
                out.append((T, phases))
        return [(tb + T, brake + phases) for T, phases in out]

    def feasible(self, T: float) -> bool:
        _, tb, problem = self._problem()
        return T >= tb and steps.profile_of_duration(problem, T - tb) is not None

    def timing(self) -> tuple[float, list[tuple[float, float]]] | None:
        """The minimum duration and the blocked intervals ``(left, right)``, open, [s]; None
        without an extremal profile (numbers beyond double precision)."""
        durations = [T for T, _ in self.extremal()]
        if not durations:
            return None
        blocked = [
            (a, b) for a, b in itertools.pairwise(durations) if not self.feasible(0.5 * (a + b))
        ]
        return durations[0], blocked

    @staticmethod
    def timings(axes: list[ThirdOrderAxis]) -> list[tuple[float, list] | None]:
        """:meth:`timing` of each axis."""
        return [axis.timing() for axis in axes]

    def profile(self, T: float, *, optimal: bool) -> Profile:
        """The profile of duration ``T`` [s] (feasible); an extremal one when ``optimal``."""
        brake, tb, problem = self._problem()
        phases = None
        if optimal:
            best = min(self.extremal(), key=lambda item: abs(item[0] - T))
            if abs(best[0] - T) <= 1e-9 * max(T, 1.0):
                phases = best[1][len(brake) :]
        if phases is None:
            phases = steps.profile_of_duration(problem, T - tb)
            if phases is None:
                raise AssertionError(f"duration {T} s is not feasible for {self}")
        return self._report(brake, phases, T, optimal)

    def _report(self, brake: Phases, phases: Phases, T: float, optimal: bool) -> Profile:
        V, A, J = self.vmax, self.amax, self.jmax
        rows = []
        v, a = self.v0, self.a0
        for k, (dt, j) in enumerate(brake + phases):
            if k < len(brake):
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
