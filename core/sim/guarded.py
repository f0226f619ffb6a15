"""Guarded motion of a convex body toward a goal among convex obstacles (seed §5, Example 1).

A body translates from its position toward ``goal`` at ``speed``; every ``time_step`` a sample of
its position is returned. Obstacles are ``fixed`` or ``pushable``. On contact the body:

``stop``
    stops there (the result says it was blocked, and by which obstacle);
``slide``
    removes the part of its motion that points into the obstacle and slides along it (the
    circle meeting a wall "goes up", Fig 7);
``push``
    moves the pushable obstacles it touches along the contact normal, which may push others in
    turn (the sphere pushing two cubes, Fig 8); fixed obstacles, and pushables that are blocked,
    are slid along;
``detour``
    follows the obstacle's boundary to the left or to the right until the way to the goal is
    free, then heads for the goal again; both sides are simulated and the one that reaches the
    goal sooner is kept (the camera in the warehouse, Fig 9).

Motion is advanced conservatively. For a body translating along a unit direction ``u``, its
distance ``d(s)`` to a convex obstacle is a convex function of the travelled length ``s``
(the distance from a moving point to the convex Minkowski difference), so it stays above its
tangent: ``d(s) >= d(0) - s·(u·n)``, ``n`` the unit normal from the body to the obstacle. Moving
at most ``(d(0) - skin)/(u·n)`` (unbounded when ``u·n <= 0``) therefore never brings the two
closer than ``skin``; repeating the bound converges on the contact from outside. Hence the
guarantee of SPEC §7: at every returned sample, the moving body does not penetrate a fixed
obstacle (the distance is >= 0, up to the GJK tolerance).

``plane`` ("xy", "xz" or "yz") locks the third coordinate (the camera moves in x and y only):
the goal's locked coordinate is taken from the start, and all motion, including the pushes,
stays in the plane. ``detour`` needs a plane to tell left from right; without one it uses "xy"
(the floor plane, +z up).

Units and frames: see ``core.conventions``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from core.errors import InvalidInput
from core.geometry import Body, distance, scene_distance

OnContact = Literal["slide", "push", "detour", "stop"]
_PLANE_NORMALS = {"xy": (0.0, 0.0, 1.0), "xz": (0.0, 1.0, 0.0), "yz": (1.0, 0.0, 0.0)}
#: sub-steps of conservative advancement per time step before the step is carried over
_MAX_SUBSTEPS = 24
#: depth of a chain of pushed obstacles (body → cube → cube ...)
_MAX_PUSH_DEPTH = 8


@dataclass(frozen=True)
class Obstacle:
    """An obstacle body; a ``pushable`` one is moved by the body that pushes it."""

    body: Body
    pushable: bool = False


@dataclass(frozen=True)
class Contact:
    """The start of a contact: time [s], obstacle index, point on the obstacle [m] and the unit
    normal from the moving body to the obstacle."""

    time: float
    obstacle: int
    point: tuple[float, float, float]
    normal: tuple[float, float, float]


@dataclass(frozen=True)
class SimulationResult:
    """What happened.

    ``times`` [s] and ``positions`` [m] (shape (k, 3)) are the samples, every ``time_step`` from
    t = 0, plus the final instant; ``obstacle_positions`` the obstacles' final positions, in
    input order; ``reason`` is "reached", "blocked" (stopped by ``obstacle``), "stuck" (no way
    along or around) or "max_steps".
    """

    times: np.ndarray
    positions: np.ndarray
    contacts: tuple[Contact, ...]
    obstacle_positions: np.ndarray
    reached: bool
    reason: str
    blocking_obstacle: int | None = None
    detour_side: str | None = None
    min_clearance: float = math.inf
    obstacle_paths: np.ndarray | None = field(default=None, repr=False)


def _at(b: Body, position: np.ndarray) -> Body:
    """``b`` translated to ``position`` (same shape, orientation, linear map and margin)."""
    return Body(b.shape, position, b.quat_xyzw, b.linear, b.margin)


def _unit(v: np.ndarray) -> tuple[np.ndarray, float]:
    n = float(np.linalg.norm(v))
    return (v / n if n > 0 else v * 0.0), n


def _project_out(u: np.ndarray, normals: Sequence[np.ndarray]) -> np.ndarray:
    """``u`` without its components into the contact ``normals`` (the slide direction).

    With two contacts whose slides undo each other (a corner), the body slides along their
    crease; with no way out the result is zero.
    """
    out = u.copy()
    for _ in range(4):
        into = [n for n in normals if float(out @ n) > 1e-12]
        if not into:
            return out
        out = out - float(out @ into[0]) * into[0]
    into = [n for n in normals if float(out @ n) > 1e-9]
    if len(into) >= 2:
        crease, size = _unit(np.cross(into[0], into[1]))
        out = crease * float(u @ crease) if size > 1e-12 else out * 0.0
        if any(float(out @ n) > 1e-9 for n in normals):
            return out * 0.0
    return out


Gap = tuple[int, float, np.ndarray, np.ndarray]  # index, distance, normal body→it, point on it


class _World:
    """One run's state: the obstacles' current bodies and the advancement rules."""

    def __init__(self, obstacles: Sequence[Obstacle], tol: float) -> None:
        self.bodies = [o.body for o in obstacles]
        self.pushable = [o.pushable for o in obstacles]
        self.tol = tol
        #: [m] the gap kept between bodies that meet: contact without penetration
        self.skin = max(10.0 * tol, 1e-9)
        #: [m] bodies closer than this are in contact
        self.band = 4.0 * self.skin

    def positions(self) -> np.ndarray:
        """[m] the obstacles' current positions, shape (n, 3)."""
        return np.array([b.position for b in self.bodies], dtype=float).reshape(-1, 3)

    @staticmethod
    def moved(b: Body, delta: np.ndarray) -> Body:
        return _at(b, b.position + delta)

    def gaps(self, b: Body, others: Sequence[int], reach: float) -> list[Gap]:
        if not others:
            return []
        res = scene_distance(
            b,
            [self.bodies[i] for i in others],
            max_distance=reach,
            penetration=False,
            tolerance=self.tol,
        )
        return [
            (others[k], r.distance, np.asarray(r.normal, dtype=float), np.asarray(r.witness_b))
            for k, r in res.results
        ]

    def free_length(self, b: Body, u: np.ndarray, length: float, others: Sequence[int]) -> float:
        """How far ``b`` may translate along unit ``u`` (<= ``length``) and keep ``skin`` from
        ``others``: conservative advancement on the tangent bound of the module docstring."""
        done = 0.0
        for _ in range(_MAX_SUBSTEPS):
            left = length - done
            if left <= 1e-12 * max(1.0, length):
                return length
            probe = self.moved(b, u * done) if done > 0 else b
            bound = left
            for _i, d, n, _p in self.gaps(probe, others, left + self.skin):
                approach = float(u @ n)
                if approach > 1e-12:
                    bound = min(bound, max(d - self.skin, 0.0) / approach)
            if bound >= left:
                return length
            if bound <= 1e-12 * max(1.0, length):
                return done
            done += bound
        return done

    def push(self, i: int, delta: np.ndarray, depth: int, chain: frozenset[int]) -> float:
        """Translate pushable ``i`` by up to ``delta``, pushing what it meets; the fraction of
        ``delta`` achieved (0 when a fixed obstacle, or too long a chain, blocks it)."""
        length = float(np.linalg.norm(delta))
        if length == 0.0:
            return 1.0
        u = delta / length
        chain = chain | {i}
        others = [k for k in range(len(self.bodies)) if k not in chain]
        fraction = 1.0
        carried: list[int] = []
        for k, d, n, _p in self.gaps(self.bodies[i], others, self.band + length):
            approach = float(u @ n)
            if approach <= 1e-9 or d > self.band:
                continue
            if self.pushable[k] and depth < _MAX_PUSH_DEPTH:
                fraction = min(fraction, self.push(k, n * (approach * length), depth + 1, chain))
                carried.append(k)
            else:
                fraction = 0.0
        rest = [k for k in others if k not in carried]
        achieved = self.free_length(self.bodies[i], u, length * fraction, rest)
        self.bodies[i] = self.moved(self.bodies[i], u * achieved)
        return achieved / length


def _run(
    body: Body,
    goal: np.ndarray,
    obstacles: Sequence[Obstacle],
    *,
    speed: float,
    time_step: float,
    max_steps: int,
    on_contact: OnContact,
    plane_normal: np.ndarray | None,
    tol: float,
    side: float,
) -> SimulationResult:
    world = _World(obstacles, tol)
    everyone = list(range(len(obstacles)))
    pos = np.asarray(body.position, dtype=float).copy()
    times, positions = [0.0], [pos.copy()]
    obstacle_paths = [world.positions()]
    contacts: list[Contact] = []
    touching: set[int] = set()
    min_clearance = math.inf
    goal_tol = 1e-9 * max(1.0, float(np.linalg.norm(goal)))

    def flat(v: np.ndarray) -> np.ndarray:
        return v - plane_normal * float(v @ plane_normal) if plane_normal is not None else v

    # a contact begins within ``band`` and lasts until the gap exceeds half a step (hysteresis:
    # a pushed obstacle that runs a few micrometres ahead is still the same contact)
    release = world.band + 0.5 * speed * time_step

    def observe(t: float, gaps: list[Gap]) -> None:
        nonlocal min_clearance, touching
        now = set()
        for i, d, n, p in gaps:
            if not world.pushable[i]:
                min_clearance = min(min_clearance, d)
            if d <= world.band and i not in touching:
                contacts.append(Contact(t, i, tuple(map(float, p)), tuple(map(float, n))))
            if d <= world.band or (i in touching and d <= release):
                now.add(i)
        touching = now

    t = 0.0
    reason, blocker, following, idle = "max_steps", None, None, 0
    for _ in range(max_steps):
        to_goal = flat(goal - pos)
        remaining = float(np.linalg.norm(to_goal))
        if remaining <= goal_tol:
            reason = "reached"
            break
        want = to_goal / remaining
        cur = _at(body, pos)
        gaps = world.gaps(cur, everyone, world.band + speed * time_step)
        observe(t, gaps)
        blocking = [(i, n) for i, d, n, _ in gaps if d <= world.band and float(want @ n) > 1e-9]
        length = min(speed * time_step, remaining)
        direction, pushed = want, []
        if blocking and on_contact == "stop":
            reason, blocker = "blocked", blocking[0][0]
            break
        if blocking and on_contact == "push":
            rigid = [n for i, n in blocking if not world.pushable[i]]
            direction = _project_out(want, rigid)
            pushed = [(i, n) for i, n in blocking if world.pushable[i] and direction @ n > 1e-9]
            fraction = 1.0
            for i, n in pushed:
                fraction = min(
                    fraction, world.push(i, n * float(direction @ n) * length, 0, frozenset())
                )
            if fraction <= 1e-9:  # the pushed chain is blocked: slide along it instead
                direction, pushed = _project_out(want, [n for _, n in blocking]), []
            else:
                length *= fraction
        elif blocking and on_contact == "detour":
            if following not in {i for i, _ in blocking}:
                following = blocking[0][0]
            n = next(n for i, n in blocking if i == following)
            tangent, size = _unit(np.cross(plane_normal, n) * side)
            direction = _project_out(tangent, [m for _, m in blocking]) if size > 0 else want * 0
            length = speed * time_step
        elif blocking:
            direction = _project_out(want, [n for _, n in blocking])
        else:
            following = None
        direction, size = _unit(flat(direction))
        if not (blocking and on_contact == "detour"):
            # never overshoot the point of the slide line nearest the goal (else it dithers)
            length = min(length, max(float(to_goal @ direction), 0.0))
        if size < 1e-9 or length <= goal_tol:
            reason = "blocked" if on_contact == "slide" else "stuck"
            blocker = blocking[0][0] if blocking else None
            break
        carried = {i for i, _ in pushed}
        others = [k for k in everyone if k not in carried]
        travelled = world.free_length(cur, direction, length, others)
        idle = idle + 1 if travelled <= 1e-12 * max(1.0, length) else 0
        if idle >= 3:
            reason, blocker = "stuck", blocking[0][0] if blocking else None
            break
        pos = pos + direction * travelled
        t += length / speed
        times.append(t)
        positions.append(pos.copy())
        obstacle_paths.append(world.positions())
    else:
        if float(np.linalg.norm(flat(goal - pos))) <= goal_tol:
            reason = "reached"
    observe(t, world.gaps(_at(body, pos), everyone, world.band))
    return SimulationResult(
        times=np.asarray(times),
        positions=np.asarray(positions),
        contacts=tuple(contacts),
        obstacle_positions=obstacle_paths[-1],
        reached=reason == "reached",
        reason=reason,
        blocking_obstacle=blocker,
        min_clearance=min_clearance,
        obstacle_paths=np.asarray(obstacle_paths),
    )


def simulate(
    body: Body,
    goal: Sequence[float],
    obstacles: Sequence[Obstacle],
    *,
    speed: float,
    time_step: float,
    max_steps: int,
    on_contact: OnContact = "slide",
    plane: str | None = None,
    tolerance: float = 1e-6,
) -> SimulationResult:
    """Move ``body`` toward ``goal`` among ``obstacles`` (module docstring).

    Parameters
    ----------
    body : Body
        The moving body; it translates, its orientation stays.
    goal : sequence of 3 floats, [m]
        Where the body's origin should go.
    obstacles : sequence of Obstacle
    speed : float, [m/s]
    time_step : float, [s]
        Sampling period; each step moves at most ``speed · time_step``.
    max_steps : int
        Bound on the number of steps (the run ends with reason "max_steps").
    on_contact : {"slide", "push", "detour", "stop"}
    plane : {"xy", "xz", "yz"} or None
        Locks the third coordinate.
    tolerance : float, [m]
        GJK tolerance; bodies that meet keep a gap of ``10 · tolerance`` (the skin).

    Raises
    ------
    InvalidInput
        The body starts inside a fixed obstacle (deeper than ``tolerance``), ``loc`` names it.
    """
    if plane is not None and plane not in _PLANE_NORMALS:
        raise InvalidInput(
            f"plane must be one of {sorted(_PLANE_NORMALS)}, got {plane!r}", loc=("plane",)
        )
    normal = None
    if plane is not None or on_contact == "detour":
        normal = np.asarray(_PLANE_NORMALS[plane or "xy"])
    start = np.asarray(body.position, dtype=float)
    target = np.asarray(goal, dtype=float).copy()
    if normal is not None:
        target = target - normal * float((target - start) @ normal)
    for i, ob in enumerate(obstacles):
        if ob.pushable:
            continue
        r = distance(body, ob.body, penetration=True, tolerance=tolerance)
        if r.colliding and r.penetration_depth > tolerance:
            raise InvalidInput(
                f"the body starts inside fixed obstacle {i} (penetration "
                f"{r.penetration_depth:.6g} m > tolerance {tolerance:g} m)",
                loc=("obstacles", i),
            )
    run = dict(
        speed=speed,
        time_step=time_step,
        max_steps=max_steps,
        on_contact=on_contact,
        plane_normal=normal,
        tol=tolerance,
    )
    if on_contact != "detour":
        return _run(body, target, obstacles, side=1.0, **run)
    left = _run(body, target, obstacles, side=1.0, **run)
    right = _run(body, target, obstacles, side=-1.0, **run)

    def rank(r: SimulationResult) -> tuple[bool, float]:
        return (
            not r.reached,
            float(r.times[-1]) if r.reached else float(np.linalg.norm(target - r.positions[-1])),
        )

    best, name = min(((left, "left"), (right, "right")), key=lambda rn: rank(rn[0]))
    used_detour = bool(best.contacts)
    return replace(best, detour_side=name if used_detour else None)
