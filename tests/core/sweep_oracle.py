"""The independent oracle of the sweep tests: coal's distances at densely sampled instants, and
random plans of every /plan profile.

Positions come from the planners' own evaluation (``at_times``), not from ``core.motion.path``;
distances from coal (tolerance 1e-10), one fresh ``DistanceResult`` per query (NOTES.md: a reused
one keeps min(old, new)). The nearest obstacle at an instant is found by branch and bound on
coal's own AABBs (``CollisionObject.computeAABB``): evaluate the obstacle whose AABB is nearest,
then every obstacle whose AABB gap is below the best distance so far; the rest cannot be nearer.
coal's broad-phase managers are not used: with the default distance callback (one
``DistanceResult`` reused over the pairs, the trap above) both ``NaiveCollisionManager`` and
``DynamicAABBTreeCollisionManager`` returned 1.11 m where the nearest pair is 0.78 m apart, on
one of the random scenes of ``test_sweep``.

Signed distances (negative when penetrating) are clamped at 0: the sweep's distances are unsigned.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np

from core.geometry import Body
from core.motion import plan_state_to_state, plan_trapezoid
from tests.core.test_gjk_coal import coal_geometries

PROFILES = ["paper", "phase", "time", "none", "state-to-state", "jerk-limited", "waypoints"]


def make_plan(kind: str, seed: int, times=None):
    """A random 3-axis plan of one profile type (``times``: the planner's own sampling)."""
    rng = np.random.default_rng(seed)
    c, g = rng.uniform(-5, 5, 3).tolist(), rng.uniform(-5, 5, 3).tolist()
    kw = {
        "current_position": c,
        "target_position": g,
        "max_velocity": rng.uniform(0.5, 3, 3).tolist(),
        "max_acceleration": rng.uniform(0.5, 2, 3).tolist(),
    }
    if times is not None:
        kw["at_times"] = list(times)
    if kind in ("phase", "time", "none"):
        return plan_trapezoid(synchronization=kind, **kw)
    if kind == "paper":
        return plan_trapezoid(
            current_position=c, target_position=g, duration=rng.uniform(2, 9), n=3.5,
            **({} if times is None else {"at_times": list(times)}),
        )  # fmt: skip
    velocities = rng.uniform(-0.5, 0.5, 3).tolist()
    if kind == "state-to-state":
        return plan_state_to_state(
            current_velocity=velocities, target_velocity=velocities[::-1], synchronization="time",
            **kw,
        )  # fmt: skip
    if kind == "jerk-limited":
        return plan_state_to_state(
            max_jerk=rng.uniform(1, 4), current_velocity=velocities, synchronization="none", **kw
        )
    if kind == "waypoints":
        via = [rng.uniform(-5, 5, 3).tolist(), rng.uniform(-5, 5, 3).tolist()]
        return plan_state_to_state(waypoints=via, max_jerk=3.0, synchronization="time", **kw)
    raise AssertionError(kind)


def _request() -> coal.DistanceRequest:
    req = coal.DistanceRequest()
    req.gjk_tolerance = 1e-10
    req.gjk_max_iterations = 5000
    return req


@dataclass
class CoalScene:
    """A moving body and fixed obstacles in coal, for distances at given displacements."""

    body: Body
    obstacles: list[Body]

    def __post_init__(self) -> None:
        (self._geometry,) = coal_geometries(self.body.shape)
        self._rotation, self._position = self.body.world_from_local()
        self._items = []
        lo, hi = [], []
        for b in self.obstacles:
            (g,) = coal_geometries(b.shape)
            rotation, position = b.world_from_local()
            transform = coal.Transform3s(rotation, position)
            obj = coal.CollisionObject(g, transform)
            obj.computeAABB()
            box = obj.getAABB()
            lo.append(np.array(box.min_))
            hi.append(np.array(box.max_))
            self._items.append((g, transform))
        self._lo, self._hi = np.array(lo), np.array(hi)
        obj = coal.CollisionObject(self._geometry, coal.Transform3s(self._rotation, self._position))
        obj.computeAABB()
        box = obj.getAABB()
        self._body_lo, self._body_hi = np.array(box.min_), np.array(box.max_)
        self._req = _request()

    def pair(self, displacement: np.ndarray, i: int) -> float:
        """coal's distance from the body translated by ``displacement`` to obstacle ``i``."""
        g, transform = self._items[i]
        moved = coal.Transform3s(self._rotation, self._position + displacement)
        d = coal.distance(self._geometry, moved, g, transform, self._req, coal.DistanceResult())
        return max(float(d), 0.0)

    def point_to_obstacle(self, point: np.ndarray, i: int) -> float:
        """coal's distance from ``point`` (a sphere of radius 0) to obstacle ``i``."""
        g, transform = self._items[i]
        here = coal.Transform3s(np.eye(3), np.asarray(point, dtype=np.float64))
        dot = coal.Sphere(0.0)
        return max(
            float(coal.distance(dot, here, g, transform, self._req, coal.DistanceResult())), 0.0
        )

    def point_to_body(self, point: np.ndarray, displacement: np.ndarray) -> float:
        """coal's distance from ``point`` to the body translated by ``displacement``."""
        here = coal.Transform3s(np.eye(3), np.asarray(point, dtype=np.float64))
        moved = coal.Transform3s(self._rotation, self._position + displacement)
        d = coal.distance(
            coal.Sphere(0.0), here, self._geometry, moved, self._req, coal.DistanceResult()
        )
        return max(float(d), 0.0)

    def nearest(self, displacement: np.ndarray) -> tuple[float, int]:
        """The least distance over all obstacles and its obstacle, exact (module docstring)."""
        gap = np.maximum(
            np.maximum(self._lo - (self._body_hi + displacement), 0.0),
            np.maximum((self._body_lo + displacement) - self._hi, 0.0),
        )
        gap = np.sqrt(np.einsum("ij,ij->i", gap, gap))
        first = int(np.argmin(gap))
        best, best_i = self.pair(displacement, first), first
        for i in np.flatnonzero(gap < best).tolist():
            if i != first:
                d = self.pair(displacement, i)
                if d < best:
                    best, best_i = d, i
        return best, best_i

    def clearance(self, displacements: np.ndarray) -> np.ndarray:
        """``nearest`` at each row of ``displacements`` (k, 3): distances (k,)."""
        return np.array([self.nearest(d)[0] for d in displacements])
