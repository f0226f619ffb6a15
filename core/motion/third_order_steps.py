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

Everything here is compiled with numba (``cache=True``); a profile is a ``(7, 2)`` array of
``(duration, jerk)`` rows (unused rows are zero), the shapes above padded to seven phases.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from core.motion.roots import real_roots

__all__ = [
    "extremal",
    "feasible",
    "integrate",
    "of_duration",
    "sorted_extremal",
    "within_limits",
    "workspace",
]

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}

#: Relative slack [-] on a limit, compared with ``value/limit - 1`` (ruckig allows 1e-12 too).
LIMIT_RTOL = 1e-12
#: The same for the velocity: a cruise after a ramp keeps the ramp's rounding-level end
#: acceleration (~1e-16 m/s²), which a cruise of 10^3 s turns into ~1e-13 m/s.
VELOCITY_RTOL = 1e-10
#: Relative error [-] allowed on the end state of a profile built from a root, against the scale
#: of the move: the roots are polished to a few ulp, their profiles integrate to ~1e-13.
END_RTOL = 1e-9
#: Most candidate profiles of one problem: per direction the empty one, vel, and up to 4, 4,
#: 4 and 2 roots of none, acc0, acc1 and acc0_acc1.
MAX_CANDIDATES = 32


# ---- profiles as (7, 2) arrays ----------------------------------------------------------------


@njit(**_JIT)
def integrate(v, a, phases):
    """Displacement [m], velocity and acceleration after ``phases`` from ``(0, v, a)``."""
    p = 0.0
    for k in range(phases.shape[0]):
        dt, j = phases[k, 0], phases[k, 1]
        p += dt * (v + dt * (0.5 * a + dt * j / 6.0))
        v += dt * (a + 0.5 * dt * j)
        a += dt * j
    return p, v, a


@njit(**_JIT)
def within_limits(v, a, phases, V, A):
    """Every acceleration and velocity along ``phases`` (from ``(v, a)``) within the limits.

    The velocity of the first ramp and hold (phases 0 and 1) is not checked: after a brake
    the velocity may still be on its inevitable way back from beyond the limit there, as in
    ruckig; from a start within the limits the velocity cannot leave them in those phases
    without a later check failing (it is monotone until the acceleration changes sign, and the
    brake rules out a dip at ``a0 < 0``).
    """
    vtol, atol = V * (1.0 + VELOCITY_RTOL), A * (1.0 + LIMIT_RTOL)
    for k in range(phases.shape[0]):
        dt, j = phases[k, 0], phases[k, 1]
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


@njit(**_JIT)
def _up(out, a0, af, J, x, y, t1, t5):
    """The up phases for peak ``x``, trough ``y`` and holds ``t1``, ``t5`` (no cruise)."""
    out[:] = 0.0
    out[0] = (x - a0) / J, J
    out[1] = t1, 0.0
    out[2] = (x - y) / J, -J
    out[3] = t5, 0.0
    out[4] = (af - y) / J, J


@njit(**_JIT)
def _vel(out, v0, a0, vf, af, V, A, J, pd, T):
    """Cruise at ``V`` between the two minimum-time velocity changes, for ``T`` (or, when
    ``T`` is NaN, for the position ``pd``). False when ``(v0, a0)`` cannot rise to ``V``.

    Rise: the peak ``w`` of ``+J`` then ``-J`` to ``(V, 0)`` solves
    ``(w² - a0²)/(2J) + w²/(2J) = V - v0``; held at ``A`` when ``w > A``. Fall: the mirror
    image from ``(V, 0)`` to ``(vf, af)``.
    """
    w2 = J * (V - v0) + 0.5 * a0 * a0
    if w2 < 0.0:
        return False
    w = math.sqrt(w2)
    if w > A:
        out[0] = (A - a0) / J, J
        out[1] = (V - v0 - (2 * A * A - a0 * a0) / (2 * J)) / A, 0.0
        out[2] = A / J, -J
    else:
        out[0] = (w - a0) / J, J
        out[1] = 0.0, 0.0
        out[2] = w / J, -J
    w = math.sqrt(max(J * (V - vf) + 0.5 * af * af, 0.0))
    if w > A:
        out[4] = A / J, -J
        out[5] = (V - vf - (2 * A * A - af * af) / (2 * J)) / A, 0.0
        out[6] = (af + A) / J, J
    else:
        out[4] = w / J, -J
        out[5] = 0.0, 0.0
        out[6] = (af + w) / J, J
    if math.isnan(T):
        out[3] = 0.0, 0.0
        rise_fall, _, _ = integrate(v0, a0, out)
        out[3] = (pd - rise_fall) / V, 0.0
    else:
        out[3] = T - (out[0, 0] + out[1, 0] + out[2, 0] + out[4, 0] + out[5, 0] + out[6, 0]), 0.0
    return True


# ---- step 1: extremal profiles ------------------------------------------------------------


@njit(**_JIT)
def _c0(pd, v0, a0, af, A, J, K):
    """The part shared by the constant terms of the acc0, acc1 and acc0_acc1 polynomials."""
    return (
        6 * A * A * J * v0
        + 3 * A * A * K
        - 3 * A * A * a0 * a0
        - 6 * A * J * J * pd
        - 6 * A * J * (a0 - af) * v0
        + 6 * A * K * af
        + 2 * A * a0**3
        - 3 * A * a0 * a0 * af
        + A * af**3
    )


@njit(**_JIT)
def _up_extremal(pd, v0, a0, vf, af, V, A, J, cand, n, roots):
    """Append the up candidates of every step-1 case to ``cand[n:]``; the new count.
    ``roots``: ``real_roots``' workspace (12)."""
    K = J * (vf - v0) + 0.5 * (a0 * a0 - af * af)
    cand[n] = 0.0  # the empty profile: the start is the target state already
    n += 1
    if _vel(cand[n], v0, a0, vf, af, V, A, J, pd, math.nan):
        n += 1
    # none: u = x - y = J·tm solves 3u⁴ + 12(2J·v0 + K - a0²)u² - 2·c1·u - 3K², with
    # c1 = 6J²·pd + 6J·(a0 - af)·v0 - 6K·af - 2a0³ + 3a0²·af - af³, and x, y = (u ± K/u)/2
    c1 = 6 * J * J * pd + 6 * J * (a0 - af) * v0 - 6 * K * af - 2 * a0**3
    c1 += 3 * a0 * a0 * af - af**3
    c = (3.0, 0.0, 12.0 * (2 * J * v0 + K - a0 * a0), -2.0 * c1, -3.0 * K * K)
    for k in range(real_roots(c, 0.0, 2.0 * A * (1 + 1e-9), roots)):
        u = roots[8 + k]
        if u > 0.0:
            _up(cand[n], a0, af, J, 0.5 * (u + K / u), 0.5 * (K / u - u), 0.0, 0.0)
            n += 1
    c0 = _c0(pd, v0, a0, af, A, J, K)
    # acc0: x = A, t1 = (K - A² + y²)/(J·A), a quartic in the trough y
    h = 2 * J * v0 + 2 * K - a0 * a0
    c = (3.0, -6 * A, 3 * (A * A + h), -6 * A * h, c0 + 6 * J * K * v0 + 3 * K * (K - a0 * a0))
    for k in range(real_roots(c, -A * (1 + 1e-9), A * (1 + 1e-9), roots)):
        y = roots[8 + k]
        _up(cand[n], a0, af, J, A, y, (K - A * A + y * y) / (J * A), 0.0)
        n += 1
    # acc1: y = -A, t5 = (x² - A² - K)/(J·A), a quartic in the peak x
    h = 2 * J * v0 - a0 * a0
    c = (3.0, 6 * A, 3 * (A * A + h), 6 * A * h, c0 - 6 * J * K * v0 - 3 * K * (K - a0 * a0))
    for k in range(real_roots(c, -A * (1 + 1e-9), A * (1 + 1e-9), roots)):
        x = roots[8 + k]
        _up(cand[n], a0, af, J, x, -A, 0.0, (x * x - A * A - K) / (J * A))
        n += 1
    # acc0_acc1: x = A, y = -A, a quadratic in t1 and t5 = t1 - K/(J·A)
    q0 = c0 + 12 * A**4 + 18 * A * A * J * v0 - 9 * A * A * a0 * a0
    q0 += -6 * J * K * v0 - 3 * K * K + 3 * K * a0 * a0
    c = (0.0, 0.0, 6 * A * A * J * J, 6 * A * J * (3 * A * A + 2 * J * v0 - a0 * a0), q0)
    for k in range(real_roots(c, 0.0, 4.0 * V / A, roots)):  # A·t1 <= 2V, with room
        t1 = roots[8 + k]
        _up(cand[n], a0, af, J, A, -A, t1, t1 - K / (J * A))
        n += 1
    return n


@njit(**_JIT)
def _accept(phases, pd, v0, a0, vf, af, V, A, J, position):
    """Whether ``phases`` (rounding-level negative durations set to 0 in place) is admissible
    and ends in the target state (its position too when ``position``)."""
    scale_t = A / J + V / A
    total = 0.0
    for k in range(phases.shape[0]):
        if phases[k, 0] < 0.0:
            if phases[k, 0] < -1e-12 * scale_t:
                return False
            phases[k, 0] = 0.0
        total += phases[k, 0]
    if not within_limits(v0, a0, phases, V, A):
        return False
    p, v, a = integrate(v0, a0, phases)
    if abs(v - vf) > END_RTOL * (V + abs(v0)) or abs(a - af) > END_RTOL * A:
        return False
    return not position or abs(p - pd) <= END_RTOL * (abs(pd) + V * total + V * V / A)


@njit(**_JIT)
def _mirror(cand, start, stop):
    for k in range(start, stop):
        cand[k, :, 1] = -cand[k, :, 1]


@njit(**_JIT)
def extremal(pd, v0, a0, vf, af, V, A, J):
    """Step 1 (after any brake): the admissible extremal profiles, sorted by duration with
    equal durations merged. Returns ``(durations, profiles, count)``."""
    cand, roots, durations, kept = workspace()
    count = sorted_extremal(pd, v0, a0, vf, af, V, A, J, cand, roots, durations, kept)
    out_p = np.empty((count, 7, 2))
    for k in range(count):
        out_p[k] = cand[kept[k]]
    return durations[:count].copy(), out_p, count


@njit(**_JIT)
def workspace():
    """The buffers of :func:`sorted_extremal`, to be reused from one problem to the next."""
    return (np.zeros((MAX_CANDIDATES, 7, 2)), np.empty(12), np.empty(MAX_CANDIDATES),
            np.empty(MAX_CANDIDATES, dtype=np.int64))  # fmt: skip


@njit(**_JIT)
def sorted_extremal(pd, v0, a0, vf, af, V, A, J, cand, roots, durations, kept):
    """Step 1 into the buffers of :func:`workspace`: the admissible extremal profiles' distinct
    durations, sorted, in ``durations[:count]``, the profile of each in ``cand[kept[k]]``;
    returns ``count``. Durations within 1e-12 (relative) of the one before are merged."""
    n = _up_extremal(pd, v0, a0, vf, af, V, A, J, cand, 0, roots)
    m = _up_extremal(-pd, -v0, -a0, -vf, -af, V, A, J, cand, n, roots)
    _mirror(cand, n, m)
    # insertion sort of the admissible ones (stable: equal durations keep their order)
    count = 0
    for k in range(m):
        if not _accept(cand[k], pd, v0, a0, vf, af, V, A, J, True):
            continue
        T = cand[k, :, 0].sum()
        i = count
        while i > 0 and durations[i - 1] > T:
            durations[i], kept[i] = durations[i - 1], kept[i - 1]
            i -= 1
        durations[i], kept[i] = T, k
        count += 1
    distinct = 0
    for k in range(count):
        T = durations[k]
        if distinct == 0 or T - durations[distinct - 1] > 1e-12 * max(T, 1.0):
            durations[distinct], kept[distinct] = T, kept[k]
            distinct += 1
    return distinct


# ---- step 2: a profile of a given duration ---------------------------------------------------


@njit(**_JIT)
def _up_of_duration(T, v0, a0, vf, af, V, A, J, cand, n):
    """Append the up profiles of duration ``T`` ending in ``(vf, af)`` (module docstring)."""
    K = J * (vf - v0) + 0.5 * (a0 * a0 - af * af)
    if _vel(cand[n], v0, a0, vf, af, V, A, J, 0.0, T):
        n += 1
    u = 0.5 * (J * T - af + a0)
    if u > 0.0:
        _up(cand[n], a0, af, J, 0.5 * (u + K / u), 0.5 * (K / u - u), 0.0, 0.0)
        n += 1
    root = A * (J * T + a0 - af) - K
    if root >= 0.0:
        y = A - math.sqrt(root)
        _up(cand[n], a0, af, J, A, y, T - (2 * A - a0 + af - 2 * y) / J, 0.0)
        n += 1
    root = A * (J * T + a0 - af) + K
    if root >= 0.0:
        x = -A + math.sqrt(root)
        _up(cand[n], a0, af, J, x, -A, 0.0, T - (2 * x - a0 + af + 2 * A) / J)
        n += 1
    S = T - (4 * A - a0 + af) / J
    _up(cand[n], a0, af, J, A, -A, 0.5 * (S + K / (J * A)), 0.5 * (S - K / (J * A)))
    return n + 1


@njit(**_JIT)
def _combine(far, near, lam, out):
    """The phases of the jerk ``lam·j_far + (1 - lam)·j_near`` (both of the same duration) into
    ``out`` (14 rows); their count."""
    i = k = n = 0
    left_i, left_k = far[0, 0], near[0, 0]
    while i < 7 and k < 7:
        dt = min(left_i, left_k)
        if dt > 0.0:
            out[n] = dt, lam * far[i, 1] + (1.0 - lam) * near[k, 1]
            n += 1
        left_i -= dt
        left_k -= dt
        if left_i <= 0.0:
            i += 1
            left_i = far[i, 0] if i < 7 else 0.0
        if left_k <= 0.0:
            k += 1
            left_k = near[k, 0] if k < 7 else 0.0
    return n


@njit(**_JIT)
def _farthest_and_nearest(T, pd, v0, a0, vf, af, V, A, J, cand):
    """The bang-bang profiles of duration ``T`` into ``cand`` (12 rows): the indices of the
    farthest and the least far admissible one (-1: none) and their displacements."""
    n = _up_of_duration(T, v0, a0, vf, af, V, A, J, cand, 0)
    m = _up_of_duration(T, -v0, -a0, -vf, -af, V, A, J, cand, n)
    _mirror(cand, n, m)
    far = near = -1
    p_far, p_near = -math.inf, math.inf
    for k in range(m):
        if not _accept(cand[k], pd, v0, a0, vf, af, V, A, J, False):
            continue
        if abs(cand[k, :, 0].sum() - T) > 1e-12 * (T + A / J):
            continue
        p = integrate(v0, a0, cand[k])[0]
        if p > p_far:
            p_far, far = p, k
        if p < p_near:
            p_near, near = p, k
    return far, near, p_far, p_near


@njit(**_JIT)
def _reachable(far, p_far, p_near, pd, T, V, A):
    """Whether ``pd`` lies between the least far and the farthest profile of duration ``T``
    (``far`` -1: there is none), within the end state's tolerance; and that tolerance."""
    slack = END_RTOL * (abs(pd) + V * T + V * V / A)
    return far >= 0 and p_near - slack <= pd <= p_far + slack, slack


@njit(**_JIT)
def feasible(T, pd, v0, a0, vf, af, V, A, J, cand):
    """Whether a profile of exactly ``T`` ends in the target (``cand``: a (12, 7, 2) buffer)."""
    far, _, p_far, p_near = _farthest_and_nearest(T, pd, v0, a0, vf, af, V, A, J, cand)
    return _reachable(far, p_far, p_near, pd, T, V, A)[0]


@njit(**_JIT)
def of_duration(T, pd, v0, a0, vf, af, V, A, J):
    """Step 2 (after any brake): an admissible profile that takes exactly ``T`` and ends in the
    target, as ``(phases (14, 2), count)``; count -1 when ``T`` is infeasible."""
    cand = np.zeros((12, 7, 2))
    out = np.zeros((14, 2))
    far, near, p_far, p_near = _farthest_and_nearest(T, pd, v0, a0, vf, af, V, A, J, cand)
    ok, slack = _reachable(far, p_far, p_near, pd, T, V, A)
    if not ok:
        return out, -1
    if p_far - p_near <= slack:
        out[:7] = cand[far]
        return out, 7
    lam = min(max((pd - p_near) / (p_far - p_near), 0.0), 1.0)
    return out, _combine(cand[far], cand[near], lam, out)
