"""``POST /simulate``: guarded motion among obstacles (SPEC §7, seed §5 Example 1).

``compute`` and ``inline`` are this endpoint's entries in the registry (``service.endpoints``),
which serves the route.
"""

from __future__ import annotations

import math

import numpy as np

from core import conventions as cv
from core.errors import InvalidInput
from core.sim import Obstacle, simulate
from schemas.simulate import ContactOut, Sample, SimulateRequest, SimulateResponse
from service.mappers import distance_body_to_core

DEFAULT_STEPS = 200


def inline(body: SimulateRequest) -> bool:
    """Never: a simulation steps through up to its ``max_steps`` (in the thread pool)."""
    return False


def compute(body: SimulateRequest, warehouse: object = None) -> SimulateResponse:
    """Move a body toward a goal: slide, push, detour or stop on contact."""
    moving = distance_body_to_core(body.body, ("body",))
    obstacles = [
        Obstacle(distance_body_to_core(o, ("obstacles", i)), pushable=o.pushable)
        for i, o in enumerate(body.obstacles)
    ]
    goal = np.zeros(3)
    goal[: len(body.goal)] = body.goal
    time_step = body.time_step
    if time_step is None:
        straight = float(np.linalg.norm(goal - np.asarray(moving.position))) / body.speed
        if not straight <= cv.MAX_DURATION:  # inf too (a speed of 5e-324 m/s)
            raise InvalidInput(
                f"speed = {body.speed!r} m/s: the straight move to the goal would take "
                f"{straight:g} s, over the {cv.MAX_DURATION:g} s bound on durations",
                loc=("speed",),
            )
        time_step = max(straight / (body.steps or DEFAULT_STEPS), 1e-9)
    try:
        result = simulate(
            moving,
            goal,
            obstacles,
            speed=body.speed,
            time_step=time_step,
            max_steps=body.max_steps,
            on_contact=body.on_contact,
            plane=body.plane,
            tolerance=body.tolerance,
        )
    except InvalidInput as exc:
        if exc.loc != ("max_distance",):
            raise
        # core's scene query refused the reach of one step: a bound on fields the client sent
        given = "time_step" if body.time_step is not None else "steps"
        raise InvalidInput(
            f"one step, speed × time_step = {body.speed:g} m/s × {time_step:g} s = "
            f"{body.speed * time_step:g} m, is longer than the {cv.MAX_LENGTH:g} m the service "
            f"computes distances over; use a time_step below "
            f"{cv.MAX_LENGTH / body.speed:g} s",
            loc=(given,),
        ) from None
    steps = np.diff(result.positions, axis=0)
    out = SimulateResponse(
        reached=result.reached,
        reason=result.reason,
        blocking_obstacle=result.blocking_obstacle,
        detour_side=result.detour_side,
        duration=float(result.times[-1]),
        distance_travelled=float(np.linalg.norm(steps, axis=1).sum()),
        min_clearance=None if math.isinf(result.min_clearance) else result.min_clearance,
        time_step=time_step,
        path=Sample(time=result.times.tolist(), position=result.positions.tolist()),
        contacts=[
            ContactOut(time=c.time, obstacle=c.obstacle, point=c.point, normal=c.normal)
            for c in result.contacts
        ],
        obstacle_positions=result.obstacle_positions.tolist(),
    )
    return out
