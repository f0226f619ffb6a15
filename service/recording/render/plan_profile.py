"""A /plan's motion evaluated by core at any time: the curves are drawn from the profile.

The response's ``samples`` are wherever the client asked (``samples: 5`` is five instants):
drawn as lines between them, an acceleration step reads as a ramp and a cruise as a peak
(issue 18). The drawing therefore evaluates the planned profile itself and marks the requested
samples as points on those curves. Each curve is drawn exactly by a line through its instants:

- a quantity that is piecewise linear in time (constant or ramping between phase boundaries:
  the acceleration of an acceleration-limited plan and its velocity, the jerk and the
  acceleration of a jerk-limited one) on the **boundary grid**: 0, the end, and every phase
  boundary with the instants :data:`STEP` either side of it (the timeline is in nanoseconds:
  a step is drawn vertical);
- the others (the position; the velocity of a jerk-limited plan) on the **dense grid**: the
  boundary grid and :data:`DENSE_SAMPLES` instants evenly spread over the move.

The boundary grid is a subset of the dense one: everything is evaluated once, on the dense
grid. Drawing every quantity densely cost the /plan recording of 2 axes x 101 samples about
1 ms more (rows of float64 and their row ids, encoded by Rerun), a third of its budget.

What is evaluated is core's, never re-derived here:

- an n-period plan (``profile`` "n-period", no ``phases``): ``core.motion.trapezoid.evaluate``
  of each axis's ``n`` and arrival time (eqs 17-35);
- a state-to-state plan: each axis's ``phases`` (start, end, the acceleration at its start,
  its jerk) integrated from the start state by ``core.motion.profile.profile_from_phases`` and
  evaluated by ``evaluate_profiles`` with the exact target state, as the planner samples it.
  The phases are the response's, so the curves are the profile the client was given; their
  values agree with the samples to rounding (the phase times went through JSON, exact for
  float64).

The start and target velocities and accelerations are the request's (default 0); positions are
the response's (a crane move between locations has them only there).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from core.motion import trapezoid
from core.motion.profile import Profile, evaluate_profiles, profile_from_phases
from schemas.plan import PlanRequest, PlanResponse

FloatArray = NDArray[np.float64]

#: Instants of the dense curves, evenly spread over the move (phase boundaries come on top):
#: a quadratic or cubic between them is smooth at 3 px a step on a full-width plot; 500 cost
#: more to encode and looked the same.
DENSE_SAMPLES = 300
#: [s] the dense grid has each phase boundary and the instants this far either side of it: the
#: timeline is in nanoseconds, so a step of the acceleration is drawn as a vertical line.
STEP = 1e-9


@dataclass(frozen=True)
class Curves:
    """The motion at ``time``: arrays of shape (m, k), axis-major (``jerk`` None without a jerk
    limit); ``sparse`` the rows of the boundary grid (None: all rows, evaluated elsewhere)."""

    time: FloatArray
    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    jerk: FloatArray | None
    sparse: np.ndarray | None = None

    def drawn(self, quantity: str, piecewise_linear: bool) -> tuple[FloatArray, FloatArray]:
        """``(t (k,), values (m, k))`` of ``quantity`` on the grid that draws it exactly."""
        rows = self.sparse if piecewise_linear and self.sparse is not None else slice(None)
        return self.time[rows], getattr(self, quantity)[:, rows]


def _per_axis(values: list[float] | None, m: int) -> FloatArray:
    return np.zeros(m) if values is None else np.asarray(values, dtype=np.float64)


class Motion:
    """The planned motion of every axis of ``plan``, evaluated by core."""

    def __init__(self, plan: PlanResponse, request: PlanRequest) -> None:
        self.plan = plan
        m = len(plan.axis_durations)
        self.axes = m
        self.profiles: list[Profile] | None = None
        if plan.phases is not None:
            v0 = _per_axis(request.current_velocity, m)
            vf = _per_axis(request.target_velocity, m)
            af = _per_axis(request.target_acceleration, m)
            self.profiles = [
                profile_from_phases(
                    plan.current_position[i],
                    v0[i],
                    0.0,  # each phase carries its own start acceleration
                    [(p.end - p.start, p.acceleration, p.jerk, p.kind, p.limit) for p in phases],
                    continuous_acceleration=False,
                    total=plan.axis_durations[i],
                )
                for i, phases in enumerate(plan.phases)
            ]
            self._ends = np.c_[plan.target_position, vf, af]
        self.end = max(plan.duration, max(plan.samples.time, default=0.0))

    @property
    def jerk_limited(self) -> bool:
        return self.plan.samples.jerk is not None

    def boundaries(self) -> list[FloatArray]:
        """[s] per axis, the instants where its motion changes law: phase boundaries and its
        arrival."""
        plan = self.plan
        if self.profiles is not None:
            return [np.append(p.start, p.total) for p in self.profiles]
        return [
            np.array([*times, tf])
            for times, tf in zip(plan.phase_times, plan.axis_durations, strict=True)
        ]

    def at(self, times: FloatArray) -> Curves:
        """The motion at ``times`` [s] (any order, >= 0)."""
        t = np.asarray(times, dtype=np.float64)
        if self.profiles is not None:
            p, v, a, j = evaluate_profiles(self.profiles, t, ends=self._ends)
            return Curves(t, p, v, a, j if self.jerk_limited else None)
        plan = self.plan
        p, v, a = trapezoid.evaluate(
            plan.current_position, plan.target_position, plan.axis_durations, plan.n, t
        )
        return Curves(t, p, v, a, None)

    def piecewise_linear(self, quantity: str) -> bool:
        """Whether ``quantity`` is linear in time between phase boundaries (module docstring)."""
        if self.jerk_limited:
            return quantity in ("acceleration", "jerk")
        return quantity in ("velocity", "acceleration")

    def _grids(self) -> tuple[FloatArray, FloatArray]:
        """[s] the boundary grid and the dense grid (module docstring)."""
        edges = np.concatenate(self.boundaries()) if self.axes else np.zeros(0)
        edges = edges[(edges > 0.0) & (edges <= self.end)]
        near = np.concatenate([[0.0, self.end], edges - STEP, edges, edges + STEP])
        sparse = np.unique(near[(near >= 0.0) & (near <= self.end)])
        grid = np.linspace(0.0, self.end, DENSE_SAMPLES) if self.end > 0.0 else np.zeros(1)
        return sparse, np.unique(np.concatenate([grid, sparse]))

    def dense_times(self) -> FloatArray:
        return self._grids()[1]

    def dense(self, extra: FloatArray | None = None) -> tuple[Curves, Curves | None]:
        """The motion on the dense grid, with the rows of the boundary grid; and at ``extra``
        instants [s] if given (one evaluation for both: each costs ~50 µs of numpy)."""
        sparse, dense = self._grids()
        k = dense.size
        both = self.at(dense if extra is None else np.concatenate([dense, extra]))
        rows = np.searchsorted(dense, sparse)  # exact: the boundary grid is in the dense one
        fields = ("position", "velocity", "acceleration", "jerk")

        def part(cols: slice) -> list:
            return [None if getattr(both, f) is None else getattr(both, f)[:, cols] for f in fields]

        curves = Curves(dense, *part(slice(None, k)), rows)
        if extra is None:
            return curves, None
        return curves, Curves(np.asarray(extra), *part(slice(k, None)))

    def extrema(self, i: int) -> tuple[float, float, float, float] | None:
        """Least and greatest position of axis ``i`` and when (``Profile.extrema``), for a
        state-to-state plan; None for an n-period one (it never leaves its segment)."""
        if self.profiles is None:
            return None
        return self.profiles[i].extrema()
