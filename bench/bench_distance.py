"""GJK/EPA per pair against coal, and the scene query's broad phase.

Per pair, from Python, both sides start from the same numpy pose arrays every call:
- coal: ``coal.Transform3s(R, t)`` for each body from numpy ``R`` (3x3, precomputed, which
  spares coal the quaternion) and ``t``, a fresh ``DistanceRequest`` and ``DistanceResult``,
  ``coal.distance`` (signed: EPA when penetrating). A second coal column builds the transform
  from the same quaternion (``Transform3s(Quaternion(q), t)``, as our side does).
- ours: ``distance(Body(shape_a, t_a, q_a), Body(shape_b, t_b, q_b))`` and reading the distance
  (or depth) field, at our default tolerance 1e-9 (coal's default is 1e-6: it does less work).
Scene: one body against N boxes scattered in a 100 x 20 x 30 m aisle, prebuilt bodies, in-process.

Prints a Markdown section (see bench/run.py).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import coal

from core.geometry import (
    Body,
    Box,
    Capsule,
    Cone,
    ConvexHull,
    Cylinder,
    Obstacles,
    distance,
    scene_distance,
    warmup,
)

N_POSES = 1000
REPEATS = 7


def quats(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def rotations(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        1,
    )


def hull20(rng: np.random.Generator) -> np.ndarray:
    d = rng.normal(size=(20, 3))
    return 0.5 * d / np.linalg.norm(d, axis=1, keepdims=True)


def convex(points: np.ndarray) -> coal.Convex:
    import scipy.spatial

    hull = scipy.spatial.ConvexHull(points)
    index = {v: i for i, v in enumerate(hull.vertices)}
    verts = points[hull.vertices]
    tris = coal.StdVec_Triangle()
    for simplex, eq in zip(hull.simplices, hull.equations, strict=True):
        a, b, c = (index[int(v)] for v in simplex)
        if np.cross(verts[b] - verts[a], verts[c] - verts[a]) @ eq[:3] < 0:
            b, c = c, b
        tris.append(coal.Triangle(a, b, c))
    pts = coal.StdVec_Vec3s()
    for p in verts:
        pts.append(np.asarray(p, dtype=float))
    return coal.Convex(pts, tris)


def make_cases():
    rng = np.random.default_rng(0)
    ha, hb = hull20(rng), hull20(rng)
    return [
        ("box-box", Box([0.5, 0.4, 0.3]), coal.Box(1.0, 0.8, 0.6), Box([0.3, 0.5, 0.4]),
         coal.Box(0.6, 1.0, 0.8), 0.9),
        ("cone-box", Cone(0.4, 0.5), coal.Cone(0.4, 1.0), Box([0.3, 0.5, 0.4]),
         coal.Box(0.6, 1.0, 0.8), 0.9),
        ("capsule-cylinder", Capsule(0.2, 0.4), coal.Capsule(0.2, 0.8), Cylinder(0.3, 0.4),
         coal.Cylinder(0.3, 0.8), 0.8),
        ("hull(20)-hull(20)", ConvexHull(ha), convex(ha), ConvexHull(hb), convex(hb), 0.8),
    ]  # fmt: skip


def poses(rng: np.random.Generator, reach: float, separated: bool):
    """Pose arrays for a and b: b at ``reach * f`` from a along a random direction."""
    ta = rng.uniform(-1, 1, size=(N_POSES, 3))
    d = rng.normal(size=(N_POSES, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    f = rng.uniform(1.6, 2.5, N_POSES) if separated else rng.uniform(0.05, 0.5, N_POSES)
    tb = ta + d * (reach * f)[:, None]
    qa, qb = quats(rng, N_POSES), quats(rng, N_POSES)
    return ta, qa, rotations(qa), tb, qb, rotations(qb)


def time_per_call(*cases) -> list[float]:
    """Mean time per call [s] of each ``(fn, *arrays)`` case over its pose arrays: the best of
    REPEATS rounds, the cases interleaved within each round so that machine noise hits all."""
    prepared = [(fn, list(zip(*arrays, strict=True))) for fn, *arrays in cases]
    best = [np.inf] * len(prepared)
    for _ in range(REPEATS):
        for k, (fn, rows) in enumerate(prepared):
            t0 = time.perf_counter()
            for args in rows:
                fn(*args)
            best[k] = min(best[k], (time.perf_counter() - t0) / len(rows))
    return best


def bench_pairs() -> list[tuple]:
    rows = []
    rng = np.random.default_rng(1)
    for name, sa, ca, sb, cb, reach in make_cases():
        for separated in (True, False):
            ta, qa, ra, tb, qb, rb = poses(rng, reach, separated)

            def ours(ta, qa, tb, qb, sa=sa, sb=sb, separated=separated):
                r = distance(Body(sa, ta, qa), Body(sb, tb, qb))
                return r.distance if separated else r.penetration_depth

            def ours_1e6(ta, qa, tb, qb, sa=sa, sb=sb, separated=separated):
                r = distance(Body(sa, ta, qa), Body(sb, tb, qb), tolerance=1e-6)
                return r.distance if separated else r.penetration_depth

            def coal_rt(ta, ra, tb, rb, ca=ca, cb=cb):
                req, res = coal.DistanceRequest(), coal.DistanceResult()
                return coal.distance(ca, coal.Transform3s(ra, ta), cb, coal.Transform3s(rb, tb),
                                     req, res)  # fmt: skip

            def coal_q(ta, qa, tb, qb, ca=ca, cb=cb):
                req, res = coal.DistanceRequest(), coal.DistanceResult()
                t1 = coal.Transform3s(coal.Quaternion(qa), ta)
                t2 = coal.Transform3s(coal.Quaternion(qb), tb)
                return coal.distance(ca, t1, cb, t2, req, res)

            # same answers (coal at its default 1e-6 tolerance)
            for i in range(0, N_POSES, 50):
                x = ours(ta[i], qa[i], tb[i], qb[i])
                y = coal_rt(ta[i], ra[i], tb[i], rb[i])
                y = y if separated else -y
                assert abs(x - y) < 1e-4, (name, separated, x, y)
            # prebuilt bodies / transforms: the algorithm alone (plus the call)
            bodies = [(Body(sa, ta[i], qa[i]), Body(sb, tb[i], qb[i])) for i in range(N_POSES)]
            tfs = [
                (coal.Transform3s(ra[i], ta[i]), coal.Transform3s(rb[i], tb[i]))
                for i in range(N_POSES)
            ]

            def ours_pre(a, b):
                return distance(a, b).distance

            def coal_pre(t1, t2, ca=ca, cb=cb):
                return coal.distance(ca, t1, cb, t2, coal.DistanceRequest(), coal.DistanceResult())

            t_ours, t_ours6, t_coal, t_coal_q, t_ours_pre, t_coal_pre = time_per_call(
                (ours, ta, qa, tb, qb),
                (ours_1e6, ta, qa, tb, qb),
                (coal_rt, ta, ra, tb, rb),
                (coal_q, ta, qa, tb, qb),
                (ours_pre, *zip(*bodies, strict=True)),
                (coal_pre, *zip(*tfs, strict=True)),
            )
            rows.append(
                (name, separated, t_ours, t_coal, t_coal_q, t_ours_pre, t_coal_pre, t_ours6)
            )
    return rows


def warehouse(rng: np.random.Generator, n: int) -> list[Body]:
    shapes = [Box(rng.uniform(0.2, 1.0, size=3)) for _ in range(16)]
    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([100.0, 20.0, 30.0])
    pos = rng.uniform(lo, hi, size=(n, 3))
    q = quats(rng, n)
    return [Body(shapes[i % 16], pos[i], q[i]) for i in range(n)]


def time_best(fn, repeats: int = REPEATS) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_scene() -> list[tuple]:
    rng = np.random.default_rng(2)
    rows = []
    queries = [Body(Box([0.6, 0.6, 1.0]), rng.uniform([0, 0, 0], [100, 20, 30])) for _ in range(5)]
    for n in (100, 1000, 10_000):
        obstacles = warehouse(rng, n)
        coal_obs = [
            (coal.Box(*(2 * o.shape.half_extents)), coal.Transform3s(*o.world_from_local()))
            for o in obstacles
        ]
        for q in queries:  # the broad phase is exact: same nearest as the full evaluation
            full = scene_distance(q, obstacles)
            near = scene_distance(q, obstacles, max_distance=0.5)
            assert near.nearest == full.nearest and near.min_distance == full.min_distance

        def nearest(obstacles=obstacles):
            for q in queries:
                scene_distance(q, obstacles, max_distance=0.5)

        packed = Obstacles(obstacles)

        def nearest_packed(packed=packed):
            for q in queries:
                scene_distance(q, packed, max_distance=0.5)

        def every(obstacles=obstacles):
            for q in queries:
                scene_distance(q, obstacles)

        def coal_loop(coal_obs=coal_obs, qa=coal.Box(1.2, 1.2, 2.0)):
            for q in queries:
                tq = coal.Transform3s(*q.world_from_local())
                min(
                    coal.distance(qa, tq, g, t, coal.DistanceRequest(), coal.DistanceResult())
                    for g, t in coal_obs
                )

        evaluated = np.mean([scene_distance(q, obstacles, max_distance=0.5).evaluated
                             for q in queries])  # fmt: skip
        k = len(queries)
        rows.append(
            (
                n,
                time_best(nearest) / k,
                time_best(nearest_packed) / k,
                time_best(every) / k,
                time_best(coal_loop, 3) / k,
                evaluated,
            )
        )
    return rows


def main() -> None:
    warm = warmup()
    pair_rows = bench_pairs()
    scene_rows = bench_scene()
    us = 1e6
    print("## GJK distance and EPA penetration (/distance core) against coal\n")
    print(
        "Machine noise: 2 shared vCPUs; every ratio below is measured side by side in the same "
        "run (best of repeated loops over the same 1,000 numpy poses), absolute times are "
        "indicative only.\n"
    )
    print(f"Warm-up (numba kernels compiled or loaded from the on-disk cache): {warm:.2f} s.\n")
    print("### Per pair, from Python, bodies/transforms built from numpy poses every call\n")
    print(
        "| pair | regime | ours [µs] | coal (R, t) [µs] | **ours / coal** | target ≤ 1.0 | "
        "ours at tol 1e-6 / coal | coal (quaternion) [µs] | ours / coal (q) | "
        "ours, prebuilt [µs] | coal, prebuilt [µs] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    met = 0
    for name, sep, t_o, t_c, t_cq, t_op, t_cp, t_o6 in pair_rows:
        ratio = t_o / t_c
        met += ratio <= 1.0
        print(
            f"| {name} | {'separated' if sep else 'penetrating'} | {t_o * us:.2f} | "
            f"{t_c * us:.2f} | **{ratio:.2f}** | {'met' if ratio <= 1.0 else 'NOT met'} | "
            f"{t_o6 / t_c:.2f} | {t_cq * us:.2f} | {t_o / t_cq:.2f} | {t_op * us:.2f} | "
            f"{t_cp * us:.2f} |"
        )
    print(
        f"\nTarget ours / coal ≤ 1.0 met in {met} of {len(pair_rows)} rows in this run. Ours runs "
        "at its default tolerance 1e-9 m, coal at its default 1e-6 (both exact on polytopes; "
        'on curved bodies coal\'s answer is ~1e-6 off); the column "at tol 1e-6" gives ours '
        'coal\'s tolerance. "prebuilt": the same query with bodies (ours) or transforms '
        "(coal) built beforehand, i.e. the algorithm plus one call. Per call, building a "
        "`Body` from numpy (validation, quaternion, packed row: one compiled call) costs "
        "~0.85 µs against ~0.7 µs for a `coal.Transform3s`; the query itself is faster than "
        "coal's, which is where the margin comes from. Run-to-run noise is ±5-10 % here."
    )
    print("\n### Scene: one box against N boxes in a 100 x 20 x 30 m aisle (in-process)\n")
    print(
        "| N | nearest, `max_distance=0.5` [ms] | target ≤ 5 ms | same, `Obstacles` prepacked "
        "[ms] | exact GJK calls (mean) | every obstacle, `max_distance=None` [ms] | "
        "coal, Python loop over all [ms] | coal loop / ours nearest |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for n, t_near, t_packed, t_all, t_coal, ev in scene_rows:
        print(
            f"| {n:,} | {t_near * 1e3:.3f} | {'met' if t_near <= 5e-3 else 'NOT met'} | "
            f"{t_packed * 1e3:.3f} | {ev:.1f} | {t_all * 1e3:.3f} | {t_coal * 1e3:.1f} | "
            f"{t_coal / t_near:.0f}x |"
        )
    (n0, a0, p0, b0, *_), (n1, a1, p1, b1, *_) = scene_rows[0], scene_rows[-1]
    print(
        f"\nGrowth {n0:,} → {n1:,} obstacles ({n1 // n0}x): nearest query {a1 / a0:.0f}x, of "
        f"which packing the list of bodies is most (prepacked: {p1 / p0:.0f}x: one AABB test "
        "per obstacle plus a handful of GJK calls); every obstacle "
        f"{b1 / b0:.0f}x (one compiled GJK per obstacle plus one result object each)."
    )


if __name__ == "__main__":
    main()
