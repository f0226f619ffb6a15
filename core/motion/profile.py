"""One axis's state-to-state profile: consecutive phases of constant jerk, and their evaluation.

A profile is a list of phases; phase ``k`` starts at ``start[k]`` in the state
``(position[k], velocity[k], acceleration[k])`` and applies ``jerk[k]`` for ``duration[k]``::

    p(t) = p_k + v_k·τ + a_k·τ²/2 + j_k·τ³/6,   v(t) = v_k + a_k·τ + j_k·τ²/2,
    a(t) = a_k + j_k·τ,                          τ = t - start[k]

A second-order (acceleration-limited) profile has ``j = 0`` everywhere and an acceleration that
jumps between phases; a third-order (jerk-limited) one is continuous in acceleration. Position and
velocity are continuous in both. At a phase boundary the acceleration is that of the phase that
starts there (right-continuous); at the arrival itself it is the last phase's. Past its arrival
an axis goes on at its target velocity with no acceleration (an axis that arrives at rest holds
its target; ruckig would keep the target acceleration, which leaves the velocity limit sooner
or later). Units: see ``core.conventions``.

Each phase also carries its ``kind`` and the ``limit`` that binds in it:

=============  ============================================================================
kind           phase
=============  ============================================================================
brake          the start velocity is beyond the limit: decelerate at the limit first
accelerate     constant acceleration (no jerk), the speed |v| grows
decelerate     constant acceleration (no jerk), the speed |v| falls
cruise         constant velocity
jerk           the acceleration ramps (third order)
=============  ============================================================================

``limit`` is ``"velocity"`` (a cruise at the velocity limit), ``"acceleration"`` (at the
acceleration limit), ``"jerk"`` (ramping at the jerk limit), ``"synchronization"`` (below every
limit, because the axis was stretched to a common duration) or ``None``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = [
    "PHASE_KINDS",
    "Phase",
    "Profile",
    "concatenate",
    "evaluate_profiles",
    "profile_from_phases",
]

FloatArray = NDArray[np.float64]

PHASE_KINDS = ("brake", "accelerate", "decelerate", "cruise", "jerk")


@dataclass(frozen=True)
class Phase:
    """One phase of a profile, as reported: ``[start, end)`` with its kind and binding limit."""

    kind: str
    start: float
    end: float
    acceleration: float
    jerk: float
    limit: str | None


@dataclass(frozen=True, eq=False)
class Profile:
    """A profile of one axis (module docstring).

    Attributes
    ----------
    start, duration : ndarray, shape (k,), [s]
        Start and length of each phase; ``start[0] = 0``.
    position, velocity, acceleration : ndarray, shape (k,)
        State at the start of each phase, [m], [m/s], [m/s²].
    jerk : ndarray, shape (k,), [m/s³]
    kinds, limits : tuple of str, tuple of (str or None), length k
    end : ndarray, shape (3,)
        Position, velocity and acceleration at the arrival.
    total : float, [s]
        The arrival time: the duration the profile was solved for (the phases add up to it
        within rounding; evaluation switches to the end state from this instant exactly).
    """

    start: FloatArray
    duration: FloatArray
    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    jerk: FloatArray
    kinds: tuple[str, ...]
    limits: tuple[str | None, ...]
    end: FloatArray
    total: float

    def phases(self) -> list[Phase]:
        return [
            Phase(
                self.kinds[k],
                float(self.start[k]),
                float(self.start[k] + self.duration[k]),
                float(self.acceleration[k]),
                float(self.jerk[k]),
                self.limits[k],
            )
            for k in range(self.start.size)
        ]

    def scaled(self, factor: float, origin: float, limits: Sequence[str | None]) -> Profile:
        """The profile ``origin + factor·(p(t) - p(0))``: phase synchronization's copy."""
        s = float(factor)
        return Profile(
            self.start,
            self.duration,
            origin + s * (self.position - self.position[0]),
            s * self.velocity,
            s * self.acceleration,
            s * self.jerk,
            self.kinds,
            tuple(limits),
            np.array(
                [origin + s * (self.end[0] - self.position[0]), s * self.end[1], s * self.end[2]]
            ),
            self.total,
        )

    def peaks(self) -> tuple[float, float]:
        """The signed velocity and acceleration of largest magnitude over the profile (the
        first such): at phase boundaries, or where the acceleration crosses 0 inside a ramp."""
        v_best, a_best = float(self.end[1]), float(self.end[2])
        for k in range(self.start.size - 1, -1, -1):
            v, a, j = float(self.velocity[k]), float(self.acceleration[k]), float(self.jerk[k])
            a_end = a + j * float(self.duration[k])
            candidates = [v, v - 0.5 * a * a / j] if j != 0.0 and a * a_end < 0.0 else [v]
            for x in candidates:
                if abs(x) >= abs(v_best):
                    v_best = x
            if abs(a) >= abs(a_best):
                a_best = a
        return v_best + 0.0, a_best + 0.0

    def extrema(self, until: float | None = None) -> tuple[float, float, float, float]:
        """Least and greatest position and when: ``(p_min, t_min, p_max, t_max)``, [m] and [s].

        Over ``[0, until]`` (default: the arrival); past the arrival the axis goes on at its
        target velocity (module docstring). The candidates are the phase boundaries, both ends
        and every instant where the velocity is 0 inside a phase.
        """
        end = self.total if until is None else max(float(until), self.total)
        p_end, v_end = float(self.end[0]), float(self.end[1])
        # (time, position) candidates: the phase starts, the arrival, the end of the window
        best = [(0.0, float(self.position[0])), (self.total, p_end)]
        best.append((end, p_end + (end - self.total) * v_end))
        for k in range(self.start.size):
            p, v, a, j = (
                float(x[k]) for x in (self.position, self.velocity, self.acceleration, self.jerk)
            )
            best.append((float(self.start[k]), p))
            # v(τ) = v_k + a_k·τ + j_k·τ²/2 = 0 inside the phase
            for tau in _quadratic_roots(j / 2.0, a, v):
                if 0.0 < tau < self.duration[k]:
                    x = p + tau * (v + tau * (a / 2.0 + tau * j / 6.0))
                    best.append((float(self.start[k]) + tau, x))
        lo = min(best, key=lambda item: item[1])
        hi = max(best, key=lambda item: item[1])
        return lo[1], lo[0], hi[1], hi[0]


def _quadratic_roots(a: float, b: float, c: float) -> list[float]:
    """Real roots of ``a·x² + b·x + c`` (a linear or constant one too), cancellation-free."""
    if a == 0.0:
        return [-c / b] if b != 0.0 else []
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return []
    q = -0.5 * (b + np.copysign(np.sqrt(disc), b))
    return [q / a, c / q] if q != 0.0 else [0.0]


def profile_from_phases(
    p0: float,
    v0: float,
    a0: float,
    phases: Sequence[tuple[float, float, float, str, str | None]],
    *,
    continuous_acceleration: bool,
    total: float | None = None,
) -> Profile:
    """Integrate phases ``(duration, acceleration, jerk, kind, limit)`` from ``(p0, v0, a0)``.

    With ``continuous_acceleration`` (third order) each phase starts at the acceleration the
    previous one ended with, and a phase's own ``acceleration`` entry is ignored; otherwise
    (second order) it is the phase's constant acceleration. Phases of zero duration are dropped
    (but a profile keeps at least one phase, so that a zero move has its start state).
    ``total`` is the duration solved for (default: the sum of the phases).
    """
    kept = [ph for ph in phases if ph[0] > 0.0] or [(0.0, 0.0, 0.0, "cruise", None)]
    k = len(kept)
    start = np.empty(k)
    duration = np.empty(k)
    pos, vel, acc, jerk = np.empty(k), np.empty(k), np.empty(k), np.empty(k)
    t, p, v, a = 0.0, float(p0), float(v0), float(a0)
    for i, (dt, acceleration, j, _, _) in enumerate(kept):
        if not continuous_acceleration:
            a = float(acceleration)
        start[i], duration[i], pos[i], vel[i], acc[i], jerk[i] = t, dt, p, v, a, j
        p += dt * (v + dt * (a / 2.0 + dt * j / 6.0))
        v += dt * (a + dt * j / 2.0)
        a += dt * j
        t += dt
    end_a = a if continuous_acceleration else 0.0
    return Profile(
        start,
        duration,
        pos,
        vel,
        acc,
        jerk,
        tuple(ph[3] for ph in kept),
        tuple(ph[4] for ph in kept),
        np.array([p, v, end_a]),
        t if total is None else float(total),
    )


def concatenate(parts: Sequence[Profile]) -> Profile:
    """One profile of ``parts`` played one after the other (each starts where the last ends)."""
    offsets = np.cumsum([0.0] + [p.total for p in parts[:-1]])
    return Profile(
        np.concatenate([p.start + t for p, t in zip(parts, offsets, strict=True)]),
        np.concatenate([p.duration for p in parts]),
        np.concatenate([p.position for p in parts]),
        np.concatenate([p.velocity for p in parts]),
        np.concatenate([p.acceleration for p in parts]),
        np.concatenate([p.jerk for p in parts]),
        tuple(k for p in parts for k in p.kinds),
        tuple(x for p in parts for x in p.limits),
        parts[-1].end,
        float(offsets[-1] + parts[-1].total),
    )


def evaluate_profiles(
    profiles: Sequence[Profile], times: FloatArray, *, ends: FloatArray | None = None
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Position, velocity, acceleration and jerk of every axis at every time.

    Parameters
    ----------
    profiles : sequence of Profile, length m
    times : ndarray, shape (k,), [s]
        Any order, ``>= 0``.
    ends : ndarray, shape (m, 3), optional
        The exact end state per axis (target position, velocity, acceleration), used at and
        after the arrival instead of the integrated one, so that the last sample equals the
        target bit for bit.

    Returns
    -------
    position, velocity, acceleration, jerk : ndarray, shape (m, k)
    """
    m = len(profiles)
    width = max(p.start.size for p in profiles)
    start = np.full((m, width), np.inf)
    table = np.zeros((m, width, 4))
    total = np.empty(m)
    count = np.empty(m, dtype=np.int64)
    for i, prof in enumerate(profiles):
        n = count[i] = prof.start.size
        start[i, :n] = prof.start
        table[i, :n, 0] = prof.position
        table[i, :n, 1] = prof.velocity
        table[i, :n, 2] = prof.acceleration
        table[i, :n, 3] = prof.jerk
        total[i] = prof.total
    end = np.array([p.end for p in profiles]) if ends is None else np.asarray(ends, float)
    t = np.ascontiguousarray(times, dtype=np.float64)
    position, velocity, acceleration, jerk = _evaluate(start, count, table, total, end, t)
    return position, velocity, acceleration, jerk


@njit(cache=True, nogil=True, error_model="numpy", boundscheck=False)
def _evaluate(start, count, table, total, end, times):
    """The compiled loop of :func:`evaluate_profiles`: per (axis, time) a binary search for the
    phase, then the cubic; at and after the arrival the exact end state (module docstring)."""
    m, k = start.shape[0], times.size
    out = np.empty((4, m, k))
    for i in range(m):
        n, T = count[i], total[i]
        pe, ve = end[i, 0], end[i, 1]
        for s in range(k):
            t = times[s]
            # the last phase whose start is <= t (phase 0 for t = 0)
            lo, hi = 0, n - 1
            while lo < hi:
                mid = (lo + hi + 1) // 2
                if start[i, mid] <= t:
                    lo = mid
                else:
                    hi = mid - 1
            tau = t - start[i, lo]
            p0, v0, a0, j = table[i, lo, 0], table[i, lo, 1], table[i, lo, 2], table[i, lo, 3]
            if t < T:
                out[0, i, s] = p0 + tau * (v0 + tau * (0.5 * a0 + tau * j / 6.0))
                out[1, i, s] = v0 + tau * (a0 + 0.5 * tau * j)
                out[2, i, s] = a0 + tau * j
                out[3, i, s] = j
            else:
                out[0, i, s] = pe + (t - T) * ve
                out[1, i, s] = ve
                out[2, i, s] = (a0 + tau * j) if t == T else 0.0
                out[3, i, s] = j if t == T else 0.0
    out += 0.0  # no -0.0 on the wire
    return out
