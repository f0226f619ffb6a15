"""Certified sweep (/plan ``sweep``, SPEC §15) against coal sampled at 10^4 instants.

Scenes:
- the crane: a rack of ``4·(bays + 1 + levels)`` uprights and beams (``core.asrs.warehouse``,
  1,000 to 10,000 boxes), a 20 s crane move (travel and lift, time synchronization), the camera
  on the carriage: centred in the aisle (clear, 0.74 m), and reaching 0.7 m toward the left rack
  with a 5 cm margin (a first contact at the third upright);
- clutter: 1,000 and 10,000 random boxes, spheres, capsules and hulls around a random move
  (``tests/core/test_sweep.py``'s generator): one that threads through, one that hits.

Ours: ``plan_path`` + ``sweep`` in-process on a prepacked ``Obstacles`` (the rack is static),
best of several runs; also the route's whole ``compute`` (1,000 wire bodies mapped, the sweep,
the 201-point clearance curve). coal: the distance to the nearest obstacle at 10^4 evenly spaced
instants, nearest found by branch and bound on coal's AABBs (``tests/core/sweep_oracle.py``:
the cheapest correct way to sample with coal that we have; coal's broad-phase managers with
the default callback return wrong minima, see there), and coal's ``DynamicAABBTreeCollisionManager``
with the default callback, timed only. Sampling certifies nothing: it is the naive alternative.

Prints a Markdown section (see bench/run.py).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import coal

from core.asrs.clearance import _structure, carried_parts
from core.asrs.warehouse import Warehouse
from core.geometry import Body, Obstacles, warmup
from core.geometry.sweep import sweep, warm_sweep
from core.motion import plan_trapezoid
from core.motion.path import plan_path
from tests.core.sweep_oracle import CoalScene
from tests.core.test_gjk_coal import coal_geometries

SAMPLES = 10_000
REPEATS = 7
TARGET_MS = 50.0
TARGET_RATIO = 0.1


def best_of(fn, repeats: int = REPEATS) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def crane_scene(bays: int, reach: float):
    w = Warehouse(bays=bays, levels=9)
    structure, names = _structure(w)
    cam = next(p for p in carried_parts(w) if p.name == "camera")
    body = Body(cam.body.shape, cam.body.position + np.array([0.0, reach, 0.0]))
    x0, z0, _ = w.location(3, 1)
    x1, z1, _ = w.location(18, 7)
    move = {
        "current_position": [x0, z0, 0.0],
        "target_position": [x1, z1, 0.0],
        "max_velocity": [3.0, 1.0, 0.6],
        "max_acceleration": [0.5, 0.5, 0.6],
        "synchronization": "time",
    }
    return move, cam.axes_to_xyz, body, structure, names


def displacements(move: dict, axes, times: np.ndarray) -> np.ndarray:
    q = plan_trapezoid(**move, at_times=times.tolist()).position
    out = np.zeros((times.size, 3))
    for c, axis in enumerate(axes):
        if axis is not None:
            out[:, c] = q[axis]
    return out


def coal_tree_seconds(body: Body, obstacles, disp: np.ndarray) -> float:
    """coal's DynamicAABBTree manager, default distance callback, at every displacement."""
    manager = coal.DynamicAABBTreeCollisionManager()
    keep = []
    for b in obstacles:
        (g,) = coal_geometries(b.shape)
        rotation, position = b.world_from_local()
        obj = coal.CollisionObject(g, coal.Transform3s(rotation, position))
        obj.computeAABB()
        keep.append(obj)
        manager.registerObject(obj)
    manager.setup()
    (g,) = coal_geometries(body.shape)
    rotation, position = body.world_from_local()
    moving = coal.CollisionObject(g, coal.Transform3s(rotation, position))
    t0 = time.perf_counter()
    for d in disp:
        moving.setTransform(coal.Transform3s(rotation, position + d))
        moving.computeAABB()
        callback = coal.DistanceCallBackDefault()
        manager.distance(moving, callback)
    return time.perf_counter() - t0


def crane_rows() -> list[str]:
    rows = []
    for bays in (240, 740, 2490):
        for reach, margin in ((0.0, 0.0), (0.7, 0.05)):
            move, axes, body, structure, names = crane_scene(bays, reach)
            plan = plan_trapezoid(**move)

            def ours(plan=plan, axes=axes, body=body, structure=structure, margin=margin):
                return sweep(body, structure, plan_path(plan, axes), margin=margin)

            seconds, r = best_of(ours)
            coal_s = coal_tree = float("nan")
            if bays == 240:
                times = np.linspace(0.0, plan.duration, SAMPLES)
                disp = displacements(move, axes, times)
                scene = CoalScene(body, list(structure))
                t0 = time.perf_counter()
                sampled = scene.clearance(disp)
                coal_s = time.perf_counter() - t0
                coal_tree = coal_tree_seconds(body, list(structure), disp)
                assert sampled.min() >= r.min_clearance_lower_bound - 1e-9
            contact = "none" if r.first_contact_time is None else (
                f"{r.first_contact_time:.4f} s, {names[r.first_contact_obstacle]}"
            )  # fmt: skip
            target = "met" if seconds * 1e3 <= TARGET_MS else "**not met**"
            ratio = seconds / coal_s if coal_s == coal_s else float("nan")
            rows.append(
                f"| {len(structure):,} | {'reaching, 5 cm margin' if reach else 'centred'} "
                f"| {plan.duration:.2f} | {contact} | {r.min_clearance:.4f} "
                f"| {r.evaluations} | {seconds * 1e3:.2f} | {target} "
                + (
                    f"| {coal_s * 1e3:.0f} | **{ratio:.4f}** | {coal_tree * 1e3:.0f} |"
                    if coal_s == coal_s
                    else "| | | |"
                )
            )
    return rows


#: (seed, obstacles) of ``tests/core/test_sweep.random_case``: clear moves through clutter, the
#: same scene's generator at 10,000, and a move that hits
CLUTTER = ((39, 1000), (138, 1000), (39, 10_000), (4, 1000))


def clutter_rows() -> list[str]:
    from tests.core.test_sweep import PROFILES, random_case
    from tests.core.test_sweep import displacements as clutter_displacements

    rows = []
    for seed, count in CLUTTER:
        profile = PROFILES[seed % len(PROFILES)]
        plan, axes, offset, body, obstacles, margin = random_case(seed, profile, count)
        packed = Obstacles(obstacles)

        def ours(plan=plan, axes=axes, offset=offset, body=body, packed=packed, margin=margin):
            return sweep(body, packed, plan_path(plan, axes, offset), margin=margin)

        seconds, r = best_of(ours)
        times = np.linspace(0.0, plan.duration, SAMPLES)
        disp = clutter_displacements(profile, seed, axes, offset, times)
        t0 = time.perf_counter()
        sampled = CoalScene(body, obstacles).clearance(disp)
        coal_s = time.perf_counter() - t0
        assert sampled.min() >= r.min_clearance_lower_bound - 1e-8
        contact = "none" if r.first_contact_time is None else f"{r.first_contact_time:.4f} s"
        rows.append(
            f"| {count:,} ({profile}) | {plan.duration:.2f} | {contact} "
            f"| {r.min_clearance:.4f} | {r.evaluations} | {seconds * 1e3:.2f} "
            f"| {coal_s * 1e3:.0f} | **{seconds / coal_s:.4f}** |"
        )
    return rows


def route_row() -> str:
    """The route's ``compute``: 1,000 wire bodies mapped, the sweep, the clearance curve."""
    from schemas.plan import PlanRequest
    from service.routes.plan import compute

    move, axes, body, _, _ = crane_scene(240, 0.7)
    w = Warehouse(bays=240, levels=9)
    obstacles = [
        {"shape": {"kind": "box", "half_extents": list(p.half_extents)}, "position": list(p.center)}
        for p in w.structure()
    ]
    request = PlanRequest.model_validate(
        {
            **move,
            "samples": 101,
            "sweep": {
                "body": {
                    "shape": {"kind": "box", "half_extents": body.shape.half_extents.tolist()},
                    "position": body.position.tolist(),
                },
                "axes_to_xyz": list(axes),
                "obstacles": obstacles,
                "margin": 0.05,
            },
        }
    )
    seconds, _ = best_of(lambda: compute(request, w), 5)
    plain = PlanRequest.model_validate({**move, "samples": 101})
    base, _ = best_of(lambda: compute(plain, w), 5)
    return f"| {seconds * 1e3:.1f} | {base * 1e3:.2f} |"


def main() -> None:
    warmup_s = warmup()
    compile_s = warm_sweep()
    print("## Certified sweep (/plan sweep) against coal sampled at 10^4 instants\n")
    print(
        "Ours certifies every instant (first contact and least clearance within 1e-6 m); coal "
        f"samples {SAMPLES:,} instants and certifies none (a 1 mm plate between two samples "
        "goes unseen). Best of several runs, in-process, prepacked scene; shared 2-core machine, "
        "so the ratio (same run, side by side) is the figure, the milliseconds are context.\n"
    )
    print(
        f"Warm-up: GJK kernels {warmup_s:.2f} s, sweep kernels (compiled or loaded) "
        f"{compile_s:.2f} s.\n"
    )
    print("### The crane: camera against the rack, 20 s move (travel + lift)\n")
    print(
        "| obstacles | camera | move [s] | first contact | min clearance [m] | GJK queries "
        f"| ours [ms] | target ≤ {TARGET_MS:.0f} ms | coal, 10^4 instants [ms] "
        f"| **ours / coal** (target ≤ {TARGET_RATIO}) | coal tree manager [ms] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for row in crane_rows():
        print(row)
    print(
        "\nThe camera's faces are parallel to the rack's: the support plane's bound certifies a "
        "whole pass along a face in one query, so the work hardly grows with the rack (the broad "
        "phase's one AABB test per obstacle is most of it at 10,000).\n"
    )
    print("### Clutter: random boxes, spheres, capsules and hulls around a random move\n")
    print(
        "| obstacles | move [s] | first contact | min clearance [m] | GJK queries | ours [ms] "
        "| coal, 10^4 instants [ms] | **ours / coal** |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for row in clutter_rows():
        print(row)
    print("\n### The route's compute, crane scene with 1,000 wire bodies\n")
    print("| /plan compute with sweep [ms] | the same plan without sweep [ms] |")
    print("|---|---|")
    print(route_row())
    print(
        "\nWith the sweep, most of the route's time is mapping 1,000 wire bodies to core bodies "
        "and the 201-point clearance curve (one exact scene query per point), not the sweep."
    )


if __name__ == "__main__":
    main()
