"""The n-period trapezoidal velocity profile of one axis, and its time-optimal timing.

Source: the seed paper, "Trajectory planning and collisions detector for robotic arms", §4,
eqs 15-35 (Figs 5-6). A rest-to-rest move of displacement ``D = target - current`` in time
``tf`` is split into ``n`` periods (any real ``n >= 2``):

==============================  ===================  ==========================================
phase                           time                 acceleration
==============================  ===================  ==========================================
acceleration (eqs 17, 24, 33)   ``[0, t1)``          ``+a``
cruise (eqs 19, 28, 34)         ``[t1, t2)``         ``0``
deceleration (eqs 22, 32, 35)   ``[t2, tf]``         ``-a``
hold                            ``t > tf``           ``0`` (position = target)
==============================  ===================  ==========================================

with ``t1 = tf/n``, ``t2 = (n-1)·tf/n``, peak velocity ``v = n/(n-1)·D/tf`` (eq 16) and
acceleration ``a = n²/(n-1)·D/tf²`` (eq 33). **Erratum:** the paper says the cruise lasts
``(n²-2)/n`` of the total time; it lasts ``(n-2)/n``. ``n = 2`` is the triangular profile,
``n = 3`` the common "1/3 blend" trapezoid. The paper starts at ``q = 0`` and moves forward;
here the move starts at ``current`` and ``D`` may have either sign or be zero (the axis then
stays put). The acceleration is taken right-continuous at ``t1`` and ``t2`` (at a phase
boundary it is the value of the phase that starts there) and equal to eq 35 at ``tf`` itself.

Evaluation is branchless: with ``tc = clip(t, 0, tf)``, ``u = min(tc, t1)`` and
``w = max(t1 - (tf - tc), 0)`` (the time spent accelerating and decelerating)::

    velocity = a·min(u, tf - tc)
    position = current + a·(u²/2 + t1·max(tc - t1, 0) - w²/2)

which is eqs 24/28/32 and 17/19/22 in one expression, vectorised over axes and times.

Time-optimal timing under a velocity limit ``vmax`` and an acceleration limit ``amax``: with
``A = |D|/vmax`` [s] and ``B² = |D|/amax`` [s²], a fixed ``n`` needs
``tf >= max(A·n/(n-1), B·n/sqrt(n-1))``; the first term falls with ``n``, the second rises, so
the minimum over ``n`` is at ``n* = max(2, 1 + A²/B²) = max(2, 1 + |D|·amax/vmax²)``, giving
``tf* = |D|/vmax + vmax/amax`` (trapezoid) or ``2·sqrt(|D|/amax)`` (triangle, ``n* = 2``).
Units: see ``core.conventions``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "acceleration_terms",
    "evaluate",
    "minimum_duration_for_n",
    "peak_acceleration",
    "peak_velocity",
    "phase_times",
    "smallest_n_for_duration",
    "time_optimal",
    "velocity_terms",
]

FloatArray = NDArray[np.float64]


def _f(x: ArrayLike) -> FloatArray:
    return np.asarray(x, dtype=np.float64)


def peak_velocity(displacement: ArrayLike, duration: ArrayLike, n: ArrayLike) -> FloatArray:
    """Signed cruise velocity ``n/(n-1)·D/tf`` (eq 16); 0 for a zero-length move.

    Parameters
    ----------
    displacement : array_like, [m]
        ``D = target - current`` per axis.
    duration : array_like, [s]
        ``tf`` per axis (``>= 0``; 0 only when ``D = 0``).
    n : array_like
        Number of periods, ``>= 2``.

    Returns
    -------
    ndarray, [m/s]
        Broadcast shape of the inputs.

    Examples
    --------
    >>> float(peak_velocity(6.0, 4.0, 3.0))  # the 1/3-blend trapezoid: 1.5·D/tf
    2.25
    """
    d, tf, n = _f(displacement), _f(duration), _f(n)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = n / (n - 1.0) * d / tf
    return np.where(d == 0.0, 0.0, v)


def peak_acceleration(displacement: ArrayLike, duration: ArrayLike, n: ArrayLike) -> FloatArray:
    """Signed acceleration of the first period ``n²/(n-1)·D/tf²`` (eq 33); 0 when ``D = 0``.

    Parameters and shapes as :func:`peak_velocity`; returns [m/s²]. The deceleration period
    has the opposite sign (eq 35).

    Examples
    --------
    >>> float(peak_acceleration(1.0, 2.0, 2.0))  # triangle: 4·D/tf²
    1.0
    """
    d, tf, n = _f(displacement), _f(duration), _f(n)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = n * n / (n - 1.0) * d / (tf * tf)
    return np.where(d == 0.0, 0.0, a)


def phase_times(duration: ArrayLike, n: ArrayLike) -> FloatArray:
    """End of acceleration and start of deceleration, ``[tf/n, (n-1)·tf/n]``.

    Returns
    -------
    ndarray, shape (..., 2), [s]
    """
    tf, n = _f(duration), _f(n)
    t1 = tf / n
    return np.stack(np.broadcast_arrays(t1, tf - t1), axis=-1)


def evaluate(
    current: ArrayLike,
    target: ArrayLike,
    duration: ArrayLike,
    n: ArrayLike,
    times: ArrayLike,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Position, velocity and acceleration of every axis at every time (eqs 17-35).

    Parameters
    ----------
    current : array_like, shape (m,), [m]
        Start position per axis.
    target : array_like, shape (m,), [m]
        Goal position per axis; ``D = target - current`` may have any sign or be 0.
    duration : array_like, shape (m,), [s]
        ``tf`` per axis; 0 only for an axis with ``D = 0``.
    n : array_like, shape (m,)
        Number of periods per axis, ``>= 2``.
    times : array_like, shape (k,), [s]
        Times from the start, ``>= 0``, any order. Past its ``tf`` an axis holds its target.

    Returns
    -------
    position, velocity, acceleration : ndarray, shape (m, k)
        [m], [m/s], [m/s²], axis-major. From ``tf`` on, the position equals ``target``
        exactly and the velocity is 0.
    """
    c = _f(current).reshape(-1, 1)
    g = _f(target).reshape(-1, 1)
    d = g - c
    tf = _f(duration).reshape(-1, 1)
    nn = _f(n).reshape(-1, 1)
    t = _f(times).reshape(1, -1)
    a = peak_acceleration(d, tf, nn)
    t1 = tf / nn
    t2 = tf - t1

    tc = np.minimum(t, tf)  # times are >= 0, so this is clip(t, 0, tf)
    u = np.minimum(tc, t1)  # time spent accelerating
    left = np.subtract(tf, tc)  # time to arrival

    # velocity = a·min(tc, t1, tf - tc): a·t, then a·t1, then a·(tf - t) (eqs 17, 19, 22); the
    # last form makes the velocity exactly 0 at and after the arrival.
    velocity = np.minimum(u, left)
    velocity *= a
    velocity += 0.0  # turns the -0.0 of a negative move at rest into 0.0 on the wire

    # position = c + a·(u²/2 + t1·max(tc - t1, 0) - w²/2) with w = max(t1 - (tf - tc), 0), the
    # time spent decelerating (eqs 24, 28, 32), built in place in a handful of passes.
    w = np.subtract(t1, left, out=left)
    np.maximum(w, 0.0, out=w)
    position = np.subtract(tc, t1, out=tc)
    np.maximum(position, 0.0, out=position)
    position *= t1
    u *= u
    u *= 0.5
    position += u
    w *= w
    w *= 0.5
    position -= w
    position *= a
    position += c
    np.copyto(position, g, where=t >= tf)

    # +a before t1, -a from t2 to tf inclusive, 0 elsewhere: a·([t < t1] - [t2 <= t <= tf]).
    sign = (t < t1).astype(np.float64)
    sign -= (t >= t2) & (t <= tf)
    sign *= a
    sign += 0.0
    acceleration = sign
    return position, velocity, acceleration


def velocity_terms(distance: ArrayLike, max_velocity: ArrayLike) -> FloatArray:
    """``A = |D|/vmax`` [s]: the duration bound from the velocity limit is ``A·n/(n-1)``."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.abs(_f(distance)) / _f(max_velocity)


def acceleration_terms(distance: ArrayLike, max_acceleration: ArrayLike) -> FloatArray:
    """``B² = |D|/amax`` [s²]: the bound from the acceleration limit is ``n·sqrt(B²/(n-1))``.

    Kept squared so that ``n* = 1 + A²/B²`` is computed without a square root's rounding.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.abs(_f(distance)) / _f(max_acceleration)


def minimum_duration_for_n(
    velocity_term: ArrayLike, acceleration_term: ArrayLike, n: ArrayLike
) -> FloatArray:
    """Shortest ``tf`` with ``n`` periods within the limits: ``max(A·n/(n-1), n·sqrt(B²/(n-1)))``.

    Parameters
    ----------
    velocity_term, acceleration_term : array_like, [s] and [s²]
        ``A`` and ``B²`` from :func:`velocity_terms` and :func:`acceleration_terms`
        (pass 0 for a limit that does not apply).
    n : array_like
        ``>= 2``.

    Examples
    --------
    >>> float(minimum_duration_for_n(2.0, 1.0, 3.0))  # A·3/2 = 3 vs 3·sqrt(1/2) = 2.12
    3.0
    """
    n = _f(n)
    return np.maximum(
        _f(velocity_term) * (n / (n - 1.0)), n * np.sqrt(_f(acceleration_term) / (n - 1.0))
    )


def time_optimal(
    velocity_term: ArrayLike, acceleration_term: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """The time-optimal ``n*`` and ``tf*`` for the given ``A`` and ``B²`` (module docstring).

    For one axis this is ``n* = max(2, 1 + |D|·amax/vmax²)`` and ``tf* = |D|/vmax + vmax/amax``
    or ``2·sqrt(|D|/amax)``. Passing the largest ``A`` and the largest ``B²`` over several axes
    gives the best shared ``(n, tf)`` for all of them (phase synchronization), because
    ``max_i max(A_i·g(n), B_i·h(n)) = max(max_i A_i·g(n), max_i B_i·h(n))``.
    A zero move (``A = B² = 0``) gives ``n = 2``, ``tf = 0``; an unbounded acceleration
    (``B² = 0 < A``) gives ``n = inf``, ``tf = A`` (the constant-velocity limit).

    Returns
    -------
    n, duration : ndarray
        Broadcast shape of the inputs; ``duration`` in [s].

    Examples
    --------
    >>> n, tf = time_optimal(10.0 / 2.0, 10.0 / 1.0)  # D = 10, v = 2, a = 1
    >>> float(n), float(tf)  # 1 + 10·1/4, 10/2 + 2/1
    (3.5, 7.0)
    """
    A, B2 = np.broadcast_arrays(_f(velocity_term), _f(acceleration_term))
    with np.errstate(divide="ignore", invalid="ignore"):
        n = np.maximum(2.0, 1.0 + np.where(B2 > 0.0, A * A / B2, np.where(A > 0.0, np.inf, 0.0)))
        trapezoid = A + np.where(A > 0.0, B2 / A, 0.0)  # A·n*/(n*-1) with n* = 1 + A²/B²
    return n, np.where(n > 2.0, trapezoid, 2.0 * np.sqrt(B2))


def smallest_n_for_duration(velocity_term: ArrayLike, duration: ArrayLike) -> FloatArray:
    """Smallest ``n >= 2`` whose velocity bound fits ``duration``: ``max(2, T/(T - A))``.

    The acceleration bound ``n·sqrt(B²/(n-1))`` rises with ``n``, so this ``n`` also meets it
    whenever any ``n`` does, i.e. whenever ``duration`` is at least the time-optimal ``tf*``;
    the caller checks that. It is the gentlest choice: ``n²/(n-1)`` rises with ``n``, so the
    smallest ``n`` needs the least acceleration. ``T <= A`` (too short) gives ``inf``.

    Examples
    --------
    >>> float(smallest_n_for_duration(5.0, 7.0))  # 7/(7-5)
    3.5
    """
    A, T = _f(velocity_term), _f(duration)
    with np.errstate(divide="ignore", invalid="ignore"):
        n = np.where(T > A, T / (T - A), np.inf)
    return np.maximum(2.0, np.where(A > 0.0, n, 2.0))
