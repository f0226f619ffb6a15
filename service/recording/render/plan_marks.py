"""What a /plan's plots mark besides its curves: the limits, the phases, vertical markers.

- **Limits** (series of ``/plan/<quantity>/curve`` after the axes'): the limits that bind
  (``max_velocity``, ``max_acceleration``, ``max_jerk`` at ±value on an axis where a phase's
  ``limit`` is it, or for an n-period plan where a peak is at it) and ``position_limits`` (at
  min and max), as dashed lines in the axis's colour. The limits that do not bind are in the
  Request and the Summary's "binds" column: drawn dim they doubled the lines and the rows.
  rerun-sdk 0.41's ``SeriesLines`` has no dash style: a line's NaN breaks it (checked with the
  viewer), so a limit is its level on its dashes and NaN elsewhere, at every instant of the
  curve's entity; :func:`dash_times` adds the instants that shape the dashes (the profile is
  evaluated there too). In an entity of their own the limits cost a sixth of a small
  recording (0.5 ms: two more entities to log and encode). The dashes of different axes are
  staggered (one slot per axis in each period), so that equal limits of two axes show both
  colours. The + and - lines of a limit share one name: the viewer's legend lists them once.
- **Phases** (``/phases/<axis>``, state-to-state plans): one lane per axis in a state timeline,
  a state per phase (its kind and, in brackets, the limit that binds in it:
  :data:`LIMIT_TEXT`), then "arrived" (or "hold" for an axis that does not move); colours by
  kind. An n-period plan has no ``phases``: its acceleration's steps show them, and a lane
  more per axis would cost a tenth of its recording.
- **Vertical markers** (:func:`vertical`): an instant across a plot (two points at the same
  time, aggregation off so that the viewer keeps both).
"""

from __future__ import annotations

import functools
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from core.asrs.warehouse import Warehouse
from schemas.plan import PlanRequest, PlanResponse
from service.recording.render import components as c
from service.recording.render import palette
from service.recording.render.documents import g
from service.recording.render.layouts import CRANE_AXES
from service.recording.render.plan_profile import Motion
from service.recording.render.writer import Recording

#: Dashes of a limit line over the whole plot.
DASHES = 12
#: Relative slack [-] of "the peak is at the limit" for an n-period plan (its peaks are
#: computed in closed form and may fall short of the limit by rounding).
AT_LIMIT_RTOL = 1e-9

#: How a phase lane names the limit that binds in the phase (short: lanes can be narrow).
LIMIT_TEXT = {"velocity": "v", "acceleration": "a", "jerk": "j", "synchronization": "sync"}


@dataclass(frozen=True)
class Limits:
    """The limits the plan was made under, per axis (None where not set)."""

    velocity: np.ndarray | None
    acceleration: np.ndarray | None
    jerk: np.ndarray | None
    position: tuple[np.ndarray, np.ndarray] | None

    def of(self, quantity: str) -> np.ndarray | None:
        return getattr(self, quantity) if quantity != "position" else None


def _axis_values(value: float | list[float] | None, m: int) -> np.ndarray | None:
    if value is None:
        return None
    return np.broadcast_to(np.asarray(value, dtype=np.float64), (m,)).copy()


def limits(plan: PlanResponse, request: PlanRequest, warehouse: Warehouse) -> Limits:
    """The request's limits, or the crane's for crane axes planned without any (the rule of
    ``service.routes.plan``: the response does not echo the limits used)."""
    m = len(plan.axis_durations)
    v, a = request.max_velocity, request.max_acceleration
    if plan.axes == CRANE_AXES and v is None and a is None:
        axes = (warehouse.crane.travel, warehouse.crane.lift, warehouse.crane.fork)
        v = [x.max_velocity for x in axes]
        a = [x.max_acceleration for x in axes]
    box = request.position_limits
    return Limits(
        _axis_values(v, m),
        _axis_values(a, m),
        _axis_values(request.max_jerk, m),
        None if box is None else (np.asarray(box.min, float), np.asarray(box.max, float)),
    )


def binding(plan: PlanResponse, lim: Limits) -> list[set[str]]:
    """Per axis, the limits that bind: its phases' ``limit`` (state to state), or for an
    n-period plan the peaks that reach their limit."""
    if plan.phases is not None:
        return [{p.limit for p in phases if p.limit} for phases in plan.phases]
    out: list[set[str]] = []
    for i in range(len(plan.axis_durations)):
        bound = set()
        for name, peak, limit in (
            ("velocity", plan.peak_velocity[i], lim.velocity),
            ("acceleration", plan.peak_acceleration[i], lim.acceleration),
        ):
            if limit is not None and abs(peak) >= limit[i] * (1.0 - AT_LIMIT_RTOL):
                bound.add(name)
        out.append(bound)
    return out


def dash_times(slots: int, end: float) -> tuple[np.ndarray, np.ndarray]:
    """[s] the instants that shape the dashes: per period and slot, the dash's start and end and
    an instant in the gap after it (module docstring), in time order, all before ``end``; and
    the slot of each."""
    frac = np.array([0.0, 0.5, 0.75]) / slots  # dash start, dash end, in the gap
    t = np.arange(DASHES)[:, None, None] + np.arange(slots)[None, :, None] / slots + frac
    slot = np.broadcast_to(np.arange(slots)[None, :, None], t.shape)
    return (t * (end / DASHES)).reshape(-1), slot.reshape(-1)


def dashed(
    times: np.ndarray, levels: np.ndarray, slot: np.ndarray, slots: int, end: float
) -> np.ndarray:
    """The values at ``times`` of dashed lines at ``levels`` (shape (L,)): ``levels[j]`` where
    ``times`` is on a dash of ``slot[j]``'s, NaN elsewhere. Returns shape (k, L)."""
    x = np.asarray(times) * (DASHES * slots / end) if end > 0.0 else np.zeros(len(times))
    index = np.floor(x + 1e-9)  # the slot window a time is in (1e-9: a dash's own start)
    on = x - index <= 0.5 + 1e-9
    mine = (index.astype(np.int64) % slots)[:, None] == np.asarray(slot)[None, :]
    return np.where(mine & on[:, None], np.asarray(levels)[None, :], np.nan)


@dataclass(frozen=True)
class LimitLines:
    """The limit lines of one plot: per line its name, colour, level and slot (axis). Tuples:
    hashable, so that the style built from them is cached."""

    names: tuple[str, ...]
    colors: tuple
    levels: tuple[float, ...]
    slot: tuple[int, ...]


def limit_lines(
    quantity: str, lim: Limits, bound: list[set[str]], labels: Sequence[str]
) -> LimitLines | None:
    """The dashed limit lines of ``quantity``'s plot (module docstring): the position limits,
    and a velocity, acceleration or jerk limit where it binds; None without any."""
    names, colors, levels, slot = [], [], [], []
    if quantity == "position":
        if lim.position is None:
            return None
        lo, hi = lim.position
        for i, label in enumerate(labels):
            name = f"{label} limits [{g(lo[i], 4)}, {g(hi[i], 4)}]"
            names += [name, name]
            colors += [palette.axis(i)] * 2
            levels += [lo[i], hi[i]]
            slot += [i, i]
    else:
        value = lim.of(quantity)
        if value is None:
            return None
        for i, label in enumerate(labels):
            if quantity in bound[i]:
                name = f"{label} limit ±{g(value[i], 4)} binds"
                names += [name, name]
                colors += [palette.axis(i)] * 2
                levels += [value[i], -value[i]]
                slot += [i, i]
    if not names:
        return None
    return LimitLines(tuple(names), tuple(colors), tuple(float(x) for x in levels), tuple(slot))


def vertical(
    rec: Recording, path: str, t: float, lo: float, hi: float, name: str, color: c.Color
) -> None:
    """A vertical line across a plot at ``t`` [s] from ``lo`` to ``hi``."""
    rec.columns(
        path,
        np.array([t, t, t + 2e-9]),
        c.scalars_column(np.array([[lo], [hi], [np.nan]])),
        style=c.series_lines([name], [color], [1.5], aggregate=False),
    )


def instant(
    rec: Recording,
    curves: Any,
    quantities: Sequence[str],
    name: str,
    t: float,
    label: str,
    color: c.Color,
) -> None:
    """A vertical line at ``t`` across the plot of each of ``quantities``, from its curves'
    least to greatest value (``curves``: the dense ``Curves``), as ``/plan/<q>/<name>``."""
    for quantity in quantities:
        values = getattr(curves, quantity)
        lo, hi = float(values.min()), float(values.max())
        if hi == lo:
            lo, hi = lo - 0.5, hi + 0.5
        vertical(rec, f"plan/{quantity}/{name}", t, lo, hi, label, color)


@functools.lru_cache(maxsize=128)
def _lane_style(values: tuple[str, ...]) -> c.Components:
    """A lane's colours by phase kind (built once per set of states)."""
    return c.state_configuration(values, [palette.phase(v.split(" ")[0]) for v in values])


def lane_name(i: int, label: str) -> str:
    """The entity name of axis ``i``'s lane: its index first (the view sorts lanes by name),
    then its label without spaces (entity paths want none)."""
    name = re.sub(r"[^0-9A-Za-z_-]+", "_", label).strip("_")
    return str(i) if name in ("", f"axis_{i}") else f"{i}_{name}"


def phase_lanes(plan: PlanResponse, motion: Motion) -> list[list]:
    """Per axis of a state-to-state plan, ``(start [s], state)`` in order: its phases, then
    "arrived" (or "hold" for an axis that does not move)."""
    lanes = []
    for i, tf in enumerate(plan.axis_durations):
        states = [
            (p.start, p.kind + (f" ({LIMIT_TEXT[p.limit]})" if p.limit else ""))
            for p in (plan.phases or [])[i]
        ]
        if not states or tf == 0.0:
            states = [(0.0, "hold")]
        elif tf < motion.end:
            states.append((tf, "arrived"))
        lanes.append(states)
    return lanes


def log_phases(rec: Recording, plan: PlanResponse, motion: Motion, labels: list[str]) -> None:
    """``/phases/<axis>``: each axis's phases as the states of a lane (module docstring)."""
    for i, states in enumerate(phase_lanes(plan, motion)):
        path = f"phases/{lane_name(i, labels[i])}"
        rec.columns(
            path,
            np.array([t for t, _ in states]),
            c.state_change_column([s for _, s in states]),
            style=_lane_style(tuple(dict.fromkeys(s for _, s in states))),
        )
