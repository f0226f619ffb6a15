"""The two steps of a third-order profile: extremal profiles, and a profile of a given duration.

Notation of :mod:`core.motion.third_order`: an "up" profile is the phases
``+J·t0, hold x·t1, -J·tm (through an optional cruise at V), hold y·t5, +J·t6`` from
``(v0, a0)``, with ``x = a0 + J·t0`` the peak and ``y = x - J·tm`` the trough of the
acceleration, ``t1 > 0`` only at ``x = A`` and ``t5 > 0`` only at ``y = -A``. The end
acceleration is ``af`` when ``t6 = (af - y)/J``, and the end velocity is ``vf`` when
``x² - y² + J·(x·t1 + y·t5) = K``, ``K = J·(vf - v0) + (a0² - af²)/2``.

**Step 1: extremal profiles** (the target ``(pd, vf, af)`` reached at full jerk). One unknown per
case; the position condition multiplied out (computer algebra, checked against ruckig):

===========  =====================  ===================================================
case         unknown                polynomial (= 0)
===========  =====================  ===================================================
vel          none: cruise at V      ``(v0, a0) -> (V, 0)`` and ``(V, 0) -> (vf, af)`` in
                                    minimum time, the cruise ``t3`` from the position
none         ``u = x - y = J·tm``   ``3u⁴ + 12(2J·v0 + K - a0²)u² - 2·c1·u - 3K²``,
                                    ``x, y = (u ± K/u)/2`` ... (see :func:`_none`)
acc0         ``y`` (``x = A``)      quartic in ``y`` (:func:`_acc0`)
acc1         ``x`` (``y = -A``)     quartic in ``x`` (:func:`_acc1`)
acc0_acc1    ``t1``                 quadratic in ``t1``, ``t5 = t1 - K/(J·A)``
===========  =====================  ===================================================

**Step 2: a profile of duration T.** For a fixed ``T`` each case above has the duration as an
extra equation instead of the position, and is then in closed form: ``none`` has
``u = (J·T - af + a0)/2``; ``acc0`` has ``y = A - sqrt(A·(J·T + a0 - af) - K)``; ``acc1`` has
``x = -A + sqrt(A·(J·T + a0 - af) + K)``; ``acc0_acc1`` is linear; ``vel`` cruises for what is
left. These are the bang-bang profiles of duration ``T`` that end in ``(vf, af)``: the farthest
and the least far of them bound every admissible profile of duration ``T`` (Pontryagin: a
profile extremal in position switches its jerk at most twice between constraint arcs), and the
admissible profiles form a convex set (linear dynamics, convex limits). So ``T`` is feasible
exactly when ``pd`` lies between the two, and then the **convex combination** of their jerks,
``λ·j_far + (1 - λ)·j_near`` with ``λ`` set by the position, is an admissible profile that ends
exactly in ``(pd, vf, af)`` at ``T``: within every limit because each of the two is. ruckig's
second step instead solves a dozen more profile cases; this one is derived here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from core.motion.roots import real_roots

__all__ = ["Phases", "Problem", "extremal_profiles", "integrate", "profile_of_duration"]

Phases = list[tuple[float, float]]

#: Relative slack [-] on a limit, compared with ``value/limit - 1`` (ruckig allows 1e-12 too).
LIMIT_RTOL = 1e-12
#: The same for the velocity: a cruise after a ramp keeps the ramp's rounding-level end
#: acceleration (~1e-16 m/s²), which a cruise of 10^3 s turns into ~1e-13 m/s.
VELOCITY_RTOL = 1e-10
#: Relative error [-] allowed on the end state of a profile built from a root, against the scale
#: of the move: the roots are polished to a few ulp, their profiles integrate to ~1e-13.
END_RTOL = 1e-9


@dataclass(frozen=True)
class Problem:
    """A third-order problem after any brake: displacement, start and target, limits."""

    pd: float
    v0: float
    a0: float
    vf: float
    af: float
    V: float
    A: float
    J: float

    def mirrored(self) -> Problem:
        return Problem(-self.pd, -self.v0, -self.a0, -self.vf, -self.af, self.V, self.A, self.J)

    @property
    def K(self) -> float:
        return self.J * (self.vf - self.v0) + 0.5 * (self.a0 * self.a0 - self.af * self.af)


def integrate(v: float, a: float, phases: Phases) -> tuple[float, float, float]:
    """Displacement [m], velocity and acceleration after ``phases`` from ``(0, v, a)``."""
    p = 0.0
    for dt, j in phases:
        p += dt * (v + dt * (0.5 * a + dt * j / 6.0))
        v += dt * (a + 0.5 * dt * j)
        a += dt * j
    return p, v, a


def within_limits(v: float, a: float, phases: Phases, V: float, A: float) -> bool:
    """Every acceleration and velocity along ``phases`` (from ``(v, a)``) within the limits.

    The velocity of the first ramp and hold (phases 0 and 1) is not checked: after a brake
    (:func:`core.motion.third_order.brake_phases`) the velocity may still be on its inevitable
    way back from beyond the limit there, as in ruckig; from a start within the limits the
    velocity cannot leave them in those phases without a later check failing (it is monotone
    until the acceleration changes sign, and the brake rules out a dip at ``a0 < 0``).
    """
    vtol, atol = V * (1.0 + VELOCITY_RTOL), A * (1.0 + LIMIT_RTOL)
    for k, (dt, j) in enumerate(phases):
        if dt < 0.0:
            return False
        a_end = a + dt * j
        if abs(a_end) > atol:
            return False
        if k >= 2 and j != 0.0 and a * a_end < 0.0 and abs(v - 0.5 * a * a / j) > vtol:
            return False  # the velocity's extremum inside the phase, where a = 0
        v += dt * (a + 0.5 * dt * j)
        a = a_end
        if k >= 2 and abs(v) > vtol:
            return False
    return True


def _up(P: Problem, x: float, y: float, t1: float, t5: float) -> Phases:
    """The up phases for peak ``x``, trough ``y`` and holds ``t1``, ``t5`` (no cruise)."""
    J = P.J
    return [
        ((x - P.a0) / J, J),
        (t1, 0.0),
        ((x - y) / J, -J),
        (t5, 0.0),
        ((P.af - y) / J, J),
    ]


def _accept(P: Problem, phases: Phases, *, position: bool) -> Phases | None:
    """``phases`` with rounding-level negative durations set to 0, if it is admissible and ends
    in the target state (its position too when ``position``); else None."""
    scale_t = P.A / P.J + P.V / P.A
    fixed = []
    for dt, j in phases:
        if dt < 0.0:
            if dt < -1e-12 * scale_t:
                return None
            dt = 0.0
        fixed.append((dt, j))
    if not within_limits(P.v0, P.a0, fixed, P.V, P.A):
        return None
    p, v, a = integrate(P.v0, P.a0, fixed)
    total = sum(dt for dt, _ in fixed)
    if abs(v - P.vf) > END_RTOL * (P.V + abs(P.v0)) or abs(a - P.af) > END_RTOL * P.A:
        return None
    if position and abs(p - P.pd) > END_RTOL * (abs(P.pd) + P.V * total + P.V * P.V / P.A):
        return None
    return fixed


def _to_cruise(v0: float, a0: float, V: float, A: float, J: float) -> Phases | None:
    """From ``(v0, a0)`` to ``(V, 0)`` in minimum time: ``+J``, hold ``A`` if reached, ``-J``.

    The peak ``w`` satisfies ``(w² - a0²)/(2J) + w²/(2J) = V - v0``.
    """
    w2 = J * (V - v0) + 0.5 * a0 * a0
    if w2 < 0.0:
        return None
    w = math.sqrt(w2)
    if w > A:
        return [
            ((A - a0) / J, J),
            ((V - v0 - (2 * A * A - a0 * a0) / (2 * J)) / A, 0.0),
            (A / J, -J),
        ]
    return [((w - a0) / J, J), (0.0, 0.0), (w / J, -J)]


def _from_cruise(vf: float, af: float, V: float, A: float, J: float) -> Phases:
    """From ``(V, 0)`` to ``(vf, af)`` in minimum time: ``-J``, hold ``-A`` if reached, ``+J``."""
    w = math.sqrt(max(J * (V - vf) + 0.5 * af * af, 0.0))
    if w > A:
        return [
            (A / J, -J),
            ((V - vf - (2 * A * A - af * af) / (2 * J)) / A, 0.0),
            ((af + A) / J, J),
        ]
    return [(w / J, -J), (0.0, 0.0), ((af + w) / J, J)]


def _vel(P: Problem, T: float | None) -> list[Phases]:
    """Cruise at ``V`` between the two minimum-time velocity changes; for ``T`` or ``pd``."""
    rise = _to_cruise(P.v0, P.a0, P.V, P.A, P.J)
    if rise is None:
        return []
    fall = _from_cruise(P.vf, P.af, P.V, P.A, P.J)
    p1, _, _ = integrate(P.v0, P.a0, rise)
    p2, _, _ = integrate(P.V, 0.0, fall)
    if T is None:
        cruise = (P.pd - p1 - p2) / P.V
    else:
        cruise = T - sum(dt for dt, _ in rise) - sum(dt for dt, _ in fall)
    return [[*rise, (cruise, 0.0), *fall]]


def _none(P: Problem) -> list[Phases]:
    """No limit but the jerk: ``u = x - y`` solves the quartic in the module table, with
    ``c1 = 6J²·pd + 6J·(a0 - af)·v0 - 6K·af - 2a0³ + 3a0²·af - af³``."""
    J, K, a0, af, v0 = P.J, P.K, P.a0, P.af, P.v0
    c1 = (
        6 * J * J * P.pd
        + 6 * J * (a0 - af) * v0
        - 6 * K * af
        - 2 * a0**3
        + 3 * a0 * a0 * af
        - af**3
    )
    coefficients = [3.0, 0.0, 12.0 * (2 * J * v0 + K - a0 * a0), -2.0 * c1, -3.0 * K * K]
    out = []
    for u in real_roots(coefficients, 0.0, 2.0 * P.A * (1 + 1e-9)):
        if u > 0.0:
            x, y = 0.5 * (u + K / u), 0.5 * (K / u - u)
            out.append(_up(P, x, y, 0.0, 0.0))
    return out


def _c0(P: Problem) -> float:
    """The part shared by the constant terms of the acc0, acc1 and acc0_acc1 polynomials."""
    J, K, A, a0, af, v0 = P.J, P.K, P.A, P.a0, P.af, P.v0
    return (
        6 * A * A * J * v0
        + 3 * A * A * K
        - 3 * A * A * a0 * a0
        - 6 * A * J * J * P.pd
        - 6 * A * J * (a0 - af) * v0
        + 6 * A * K * af
        + 2 * A * a0**3
        - 3 * A * a0 * a0 * af
        + A * af**3
    )


def _acc0(P: Problem) -> list[Phases]:
    """``x = A``, ``t1 = (K - A² + y²)/(J·A)``: a quartic in the trough ``y``."""
    J, K, A, a0, v0 = P.J, P.K, P.A, P.a0, P.v0
    h = 2 * J * v0 + 2 * K - a0 * a0
    c = [
        3.0,
        -6 * A,
        3 * (A * A + h),
        -6 * A * h,
        _c0(P) + 6 * J * K * v0 + 3 * K * K - 3 * K * a0**2,
    ]
    return [
        _up(P, A, y, (K - A * A + y * y) / (J * A), 0.0)
        for y in real_roots(c, -A * (1 + 1e-9), A * (1 + 1e-9))
    ]


def _acc1(P: Problem) -> list[Phases]:
    """``y = -A``, ``t5 = (x² - A² - K)/(J·A)``: a quartic in the peak ``x``."""
    J, K, A, a0, v0 = P.J, P.K, P.A, P.a0, P.v0
    h = 2 * J * v0 - a0 * a0
    c = [
        3.0,
        6 * A,
        3 * (A * A + h),
        6 * A * h,
        _c0(P) - 6 * J * K * v0 - 3 * K * K + 3 * K * a0**2,
    ]
    return [
        _up(P, x, -A, 0.0, (x * x - A * A - K) / (J * A))
        for x in real_roots(c, -A * (1 + 1e-9), A * (1 + 1e-9))
    ]


def _acc0_acc1(P: Problem) -> list[Phases]:
    """``x = A``, ``y = -A``: a quadratic in ``t1``, and ``t5 = t1 - K/(J·A)``."""
    J, K, A, a0, v0 = P.J, P.K, P.A, P.a0, P.v0
    c = [
        6 * A * A * J * J,
        6 * A * J * (3 * A * A + 2 * J * v0 - a0 * a0),
        _c0(P)
        + 12 * A**4
        + 18 * A * A * J * v0
        - 9 * A * A * a0 * a0
        - 6 * J * K * v0
        - 3 * K * K
        + 3 * K * a0 * a0,
    ]
    return [_up(P, A, -A, t1, t1 - K / (J * A)) for t1 in real_roots(c, 0.0, math.inf)]


def _up_extremal(P: Problem) -> list[Phases]:
    # [] is the empty profile: the start is the target state already
    return [[], *_vel(P, None), *_none(P), *_acc0(P), *_acc1(P), *_acc0_acc1(P)]


def _up_of_duration(P: Problem, T: float) -> list[Phases]:
    """The up profiles of duration ``T`` ending in ``(vf, af)`` (module docstring)."""
    J, K, A, a0, af = P.J, P.K, P.A, P.a0, P.af
    out = _vel(P, T)
    u = 0.5 * (J * T - af + a0)
    if u > 0.0:
        out.append(_up(P, 0.5 * (u + K / u), 0.5 * (K / u - u), 0.0, 0.0))
    root = A * (J * T + a0 - af) - K
    if root >= 0.0:
        y = A - math.sqrt(root)
        out.append(_up(P, A, y, T - (2 * A - a0 + af - 2 * y) / J, 0.0))
    root = A * (J * T + a0 - af) + K
    if root >= 0.0:
        x = -A + math.sqrt(root)
        out.append(_up(P, x, -A, 0.0, T - (2 * x - a0 + af + 2 * A) / J))
    S = T - (4 * A - a0 + af) / J
    out.append(_up(P, A, -A, 0.5 * (S + K / (J * A)), 0.5 * (S - K / (J * A))))
    return out


def _both(P: Problem, shapes) -> list[Phases]:
    """Up shapes of ``P`` and of its mirror image (jerks negated back)."""
    down = [[(dt, -j) for dt, j in ph] for ph in shapes(P.mirrored())]
    return [*shapes(P), *down]


def extremal_profiles(P: Problem) -> list[tuple[float, Phases]]:
    """``(duration, phases)`` of every admissible extremal profile (step 1), unsorted."""
    out = []
    for phases in _both(P, _up_extremal):
        ok = _accept(P, phases, position=True)
        if ok is not None:
            out.append((sum(dt for dt, _ in ok), ok))
    return out


def _combine(far: Phases, near: Phases, lam: float) -> Phases:
    """The phases of the jerk ``lam·j_far + (1 - lam)·j_near`` (both of the same duration)."""
    out: Phases = []
    i = k = 0
    left_i = far[0][0] if far else 0.0
    left_k = near[0][0] if near else 0.0
    while i < len(far) and k < len(near):
        dt = min(left_i, left_k)
        if dt > 0.0:
            out.append((dt, lam * far[i][1] + (1.0 - lam) * near[k][1]))
        left_i -= dt
        left_k -= dt
        if left_i <= 0.0:
            i += 1
            left_i = far[i][0] if i < len(far) else 0.0
        if left_k <= 0.0:
            k += 1
            left_k = near[k][0] if k < len(near) else 0.0
    return out


def profile_of_duration(P: Problem, T: float) -> Phases | None:
    """Phases of an admissible profile that takes exactly ``T`` and ends in the target (step 2);
    None when ``T`` is infeasible (module docstring)."""
    candidates = []
    for phases in _both(P, lambda q: _up_of_duration(q, T)):
        ok = _accept(P, phases, position=False)
        if ok is not None and abs(sum(dt for dt, _ in ok) - T) <= 1e-12 * (T + P.A / P.J):
            candidates.append((integrate(P.v0, P.a0, ok)[0], ok))
    if not candidates:
        return None
    p_near, near = min(candidates, key=lambda c: c[0])
    p_far, far = max(candidates, key=lambda c: c[0])
    slack = END_RTOL * (abs(P.pd) + P.V * T + P.V * P.V / P.A)
    if P.pd > p_far + slack or P.pd < p_near - slack:
        return None
    if p_far - p_near <= slack:
        return far
    lam = min(max((P.pd - p_near) / (p_far - p_near), 0.0), 1.0)
    return _combine(far, near, lam)
