"""The planner's full analytic answer against a Monte Carlo of equal accuracy.

The answer: the acceleration-aware pallet crane of NOTES.md under 3-class storage, the single-
and dual-cycle percentiles p50/p90/p95/p99, per-class figures, and the queue at 40 requests/h
with its 20-point response curve (``core.asrs.cycle_analytics``, in-process). The Monte Carlo,
written here independently of ``core.asrs``, samples class-based locations and cycles and
reads the same percentiles and means. Its error on ``F`` at p = 0.5 is ``sqrt(p(1-p)/n)``;
the analytic dual-cycle CDF is within 2e-5 (``core.asrs.dual_cycle``), so a Monte Carlo of
equal accuracy needs ``n = 0.25 / (2e-5)² = 6.25·10^8`` samples: its time is measured at 10^6
and 4·10^6 (to check it grows linearly) and scaled to that ``n``. Prints a Markdown section
(see bench/run.py).
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from core.asrs import AxisTravel, ClassBasedStorage, Face, StorageClass, cycle_analytics

L, H, VX, VZ, AX, AZ, TLU = 100.0, 30.0, 3.0, 1.0, 0.5, 0.5, 10.0
ABC = ((0.2, 0.8), (0.3, 0.15), (0.5, 0.05))
LEVELS = [50.0, 90.0, 95.0, 99.0]
ACCURACY = 2e-5  # |ΔF| of the analytic dual-cycle CDF
N_EQUAL = 0.25 / ACCURACY**2


def travel(d, v, a):
    d = np.abs(d)
    return np.where(d < v * v / a, 2 * np.sqrt(d / a), d / v + v / a)


def one_way(x, z):
    return np.maximum(travel(x, VX, AX), travel(z, VZ, AZ))


def monte_carlo(n, seed):
    """Class-based locations (class by request share, uniform in its band of one-way time)."""
    rng = np.random.default_rng(seed)
    s, q = np.array([c[0] for c in ABC]), np.array([c[1] for c in ABC])
    reference = one_way(rng.uniform(0, L, n), rng.uniform(0, H, n))
    bounds = np.concatenate([[0.0], np.quantile(reference, np.cumsum(s)[:-1]), [np.inf]])

    def locations():
        zone = rng.choice(3, size=n, p=q)
        x, z = np.empty(n), np.empty(n)
        todo = np.arange(n)
        while todo.size:
            xt, zt = rng.uniform(0, L, todo.size), rng.uniform(0, H, todo.size)
            r = one_way(xt, zt)
            ok = (r >= bounds[zone[todo]]) & (r < bounds[zone[todo] + 1])
            x[todo[ok]], z[todo[ok]] = xt[ok], zt[ok]
            todo = todo[~ok]
        return x, z

    (xa, za), (xb, zb) = locations(), locations()
    ra, rb = one_way(xa, za), one_way(xb, zb)
    between = np.maximum(travel(xa - xb, VX, AX), travel(za - zb, VZ, AZ))
    single, dual = 2 * ra + 2 * TLU, ra + between + rb + 4 * TLU
    return np.percentile(single, LEVELS), np.percentile(dual, LEVELS), dual.mean()


def timed(fn, repeats):
    walls, cpus, result = [], [], None
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        result = fn()
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    return min(walls), statistics.median(walls), min(cpus), result


def main() -> None:
    face = Face(L, H, AxisTravel(VX, AX), AxisTravel(VZ, AZ))
    policy = ClassBasedStorage(tuple(StorageClass(n, *c) for n, c in zip("ABC", ABC, strict=True)))

    def answer():
        return cycle_analytics(
            face, load_unload_time=TLU, storage=policy, percentiles=LEVELS, arrival_rate=40.0
        )

    answer()  # imports and first-touch allocations out of the timing
    best, median, cpu, a = timed(answer, 15)
    rnd_best, _, _, _ = timed(
        lambda: cycle_analytics(face, load_unload_time=TLU, percentiles=LEVELS, arrival_rate=40.0),
        15,
    )
    mc1, _, _, (_, dp, dmean) = timed(lambda: monte_carlo(1_000_000, 5), 3)
    mc4, _, _, _ = timed(lambda: monte_carlo(4_000_000, 6), 2)
    per_sample = mc4 / 4e6
    equal = per_sample * N_EQUAL

    print("## Cycle analytics: the planner's full answer vs a Monte Carlo of equal accuracy\n")
    print(
        "Pallet crane 100 x 30 m, 3/1 m/s, 0.5 m/s², T_LU 10 s; A/B/C = 20/30/50 % of the space "
        "with 80/15/5 % of the requests; percentiles p50/p90/p95/p99 of single and dual cycles; "
        "queue at 40 requests/h with its 20-point response curve. In-process, best of 15.\n"
    )
    print("| figure | value |")
    print("|---|---|")
    print(
        f"| analytic full answer, 3 classes | {best * 1e3:.1f} ms "
        f"(median {median * 1e3:.1f}, CPU {cpu * 1e3:.1f}) |"
    )
    print(f"| analytic full answer, random storage | {rnd_best * 1e3:.1f} ms |")
    print("| target | 20 ms |")
    print(
        f"| Monte Carlo 10^6 / 4·10^6 samples | {mc1:.2f} s / {mc4:.2f} s "
        f"({mc4 / mc1:.1f}x for 4x) |"
    )
    print(f"| Monte Carlo of equal accuracy ({N_EQUAL:.3g} samples, scaled) | {equal:,.0f} s |")
    print(f"| speed-up at equal accuracy | {equal / best:,.0f}x |")
    print(
        f"| analytic vs Monte Carlo 10^6, dual p50 / p99 | {a.dual_percentiles[0]:.3f} / "
        f"{dp[0]:.3f} s, {a.dual_percentiles[-1]:.3f} / {dp[-1]:.3f} s |"
    )
    print(f"| analytic vs Monte Carlo 10^6, E(DC) | {a.dual_command:.3f} / {dmean:.3f} s |")
    met = "met" if best <= 0.020 else "not met"
    print(
        f"\nThe 20 ms target is {met}. The dual-cycle percentiles are most of the answer (a 2-D "
        "quadrature per probed time, compiled: `core.asrs._dual_kernel`; a coarse evaluation "
        "on a grid, then about 3 exact ones per solve); the Monte Carlo's error at 10^6 "
        f"samples is {0.5 / 1e3:.1e} on F at the median, 25x the analytic answer's."
    )


if __name__ == "__main__":
    main()
