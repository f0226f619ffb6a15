"""What a /plan's plots mark besides its curves: the limits, the phases, vertical markers.

- **Limits** (``/plan/<quantity>/limits``): each limit the request set (``max_velocity``,
  ``max_acceleration``, ``max_jerk`` at ±value, ``position_limits`` at min and max) as a dashed
  line in its axis's colour, full when the limit binds on that axis (a phase's ``limit``, or
  for an n-period plan a peak at the limit), dimmed when it does not. rerun-sdk 0.41's
  ``SeriesLines`` has no dash style: a dash is two points and a NaN breaks the line after it
  (checked with the viewer). The dashes of different axes are staggered, so that equal limits
  of two axes show both colours. The + and - lines of a limit share one name: the viewer's
  legend lists them once.
- **Phases** (``/phases/<axis>``): one lane per axis in a state timeline, a state per phase
  (its kind and, in brackets, the limit that binds in it: :data:`LIMIT_TEXT`), then
  "arrived" (or "hold" for an axis that does not move); colours by kind.
- **Vertical markers** (:func:`vertical`): an instant across a plot (two points at the same
  time, aggregation off so that the viewer keeps both).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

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
DASHES = 24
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


def dashes(levels: Sequence[np.ndarray], end: float) -> tuple[np.ndarray, np.ndarray]:
    """Rows of dashed horizontal lines: ``levels[i]`` are the values of slot ``i``'s series
    (an axis's limit lines). Returns ``(t (r,), values (r, S))``, NaN off the dashes; the slots'
    dashes take turns within each period."""
    slots = len(levels)
    sizes = [len(v) for v in levels]
    width = sum(sizes)
    period = end / DASHES
    k = np.arange(DASHES)[:, None]
    rows_t, rows_v = [], []
    col = 0
    for i, values in enumerate(levels):
        a = k * period + i * period / slots
        b = np.minimum(a + 0.5 * period / slots, end)
        after = b + 0.25 * period / slots  # breaks the line before the next slot's dash
        t = np.concatenate([a, b, after], axis=1).reshape(-1)
        v = np.full((t.size, width), np.nan)
        on = np.tile([True, True, False], DASHES)
        v[np.ix_(on, range(col, col + sizes[i]))] = values
        rows_t.append(t)
        rows_v.append(v)
        col += sizes[i]
    t = np.concatenate(rows_t)
    order = np.argsort(t, kind="stable")
    return t[order], np.concatenate(rows_v)[order]


def log_limits(
    rec: Recording,
    quantity: str,
    lim: Limits,
    bound: list[set[str]],
    labels: Sequence[str],
    end: float,
) -> None:
    """The dashed limit lines of ``quantity``'s plot (module docstring), if any limit is set."""
    names, colors, levels = [], [], []
    if quantity == "position":
        if lim.position is None:
            return
        lo, hi = lim.position
        for i, label in enumerate(labels):
            name = f"{label} limits [{g(lo[i], 4)}, {g(hi[i], 4)}]"
            names += [name, name]
            colors += [palette.axis(i)] * 2
            levels.append(np.array([lo[i], hi[i]]))
    else:
        value = lim.of(quantity)
        if value is None or end <= 0.0:
            return
        for i, label in enumerate(labels):
            binds = quantity in bound[i]
            name = f"{label} limit ±{g(value[i], 4)}" + (" binds" if binds else "")
            names += [name, name]
            colors += [palette.axis(i) if binds else palette.dim(palette.axis(i))] * 2
            levels.append(np.array([value[i], -value[i]]))
    if not levels or end <= 0.0:
        return
    t, v = dashes(levels, end)
    path = f"plan/{quantity}/limits"
    rec.static(path, c.series_lines(names, colors, [1.5] * len(names)))
    rec.columns(path, t, c.scalars_column(v))


def vertical(
    rec: Recording, path: str, t: float, lo: float, hi: float, name: str, color: c.Color
) -> None:
    """A vertical line across a plot at ``t`` [s] from ``lo`` to ``hi``."""
    rec.static(path, c.series_lines([name], [color], [1.5], aggregate=False))
    rec.columns(
        path, np.array([t, t, t + 2e-9]), c.scalars_column(np.array([[lo], [hi], [np.nan]]))
    )


def lane_name(i: int, label: str) -> str:
    """The entity name of axis ``i``'s lane: its index first (the view sorts lanes by name),
    then its label without spaces (entity paths want none)."""
    name = re.sub(r"[^0-9A-Za-z_-]+", "_", label).strip("_")
    return str(i) if name in ("", f"axis_{i}") else f"{i}_{name}"


def phase_lanes(plan: PlanResponse, motion: Motion, bound: list[set[str]]) -> list[list]:
    """Per axis, ``(start [s], state)`` in order: its phases, then "arrived"."""
    lanes = []
    for i, tf in enumerate(plan.axis_durations):
        if plan.phases is not None:
            states = [
                (p.start, p.kind + (f" ({LIMIT_TEXT[p.limit]})" if p.limit else ""))
                for p in plan.phases[i]
            ]
        elif tf > 0.0 and plan.peak_velocity[i] != 0.0:
            t1, t2 = plan.phase_times[i]
            by_a = " (a)" if "acceleration" in bound[i] else ""
            cruise = " (v)" if "velocity" in bound[i] else ""
            states = [(0.0, "accelerate" + by_a)]
            states += [(t1, "cruise" + cruise)] if t2 > t1 else []
            states += [(t2, "decelerate" + by_a)]
        else:
            states = []
        if not states:
            states.append((0.0, "hold"))  # an axis that does not move
        elif tf < motion.end:
            states.append((tf, "arrived"))
        lanes.append(states)
    return lanes


def log_phases(
    rec: Recording, plan: PlanResponse, motion: Motion, bound: list[set[str]], labels: list[str]
) -> None:
    """``/phases/<axis>``: each axis's phases as the states of a lane (module docstring)."""
    for i, states in enumerate(phase_lanes(plan, motion, bound)):
        path = f"phases/{lane_name(i, labels[i])}"
        values = list(dict.fromkeys(s for _, s in states))
        rec.static(
            path, c.state_configuration(values, [palette.phase(v.split(" ")[0]) for v in values])
        )
        rec.columns(
            path, np.array([t for t, _ in states]), c.state_change_column([s for _, s in states])
        )
