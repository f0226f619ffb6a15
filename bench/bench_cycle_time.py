"""Acceleration-aware cycle time: the exact integral against a 10^6-sample Monte Carlo.

Both compute E(SC), E(TB) and E(DC) of the same model (per-axis time-optimal rest-to-rest
travel, random storage, Chebyshev legs); the Monte Carlo is written here, independently of
``core.asrs``. Prints a Markdown section (see bench/run.py).
"""

from __future__ import annotations

import statistics
import sys
import time
from functools import partial
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from core.asrs import AxisTravel, cycle_times

CASES = [
    ("pallet crane 100 x 30 m, 3/1 m/s, 0.5 m/s²", 100.0, 30.0, 3.0, 1.0, 0.5, 0.5),
    ("miniload 40 x 12 m, 5/3 m/s, 3/2.5 m/s²", 40.0, 12.0, 5.0, 3.0, 3.0, 2.5),
]
N = 1_000_000


def travel(d, v, a):
    d = np.abs(d)
    return np.where(d < v * v / a, 2 * np.sqrt(d / a), d / v + v / a)


def monte_carlo(length, height, vx, vz, ax, az, seed):
    rng = np.random.default_rng(seed)
    x1, x2 = rng.uniform(0, length, N), rng.uniform(0, length, N)
    z1, z2 = rng.uniform(0, height, N), rng.uniform(0, height, N)
    out = np.maximum(travel(x1, vx, ax), travel(z1, vz, az))
    back = np.maximum(travel(x2, vx, ax), travel(z2, vz, az))
    between = np.maximum(travel(x1 - x2, vx, ax), travel(z1 - z2, vz, az))
    sc = 2 * out
    dc = out + between + back
    se = (sc.std() / np.sqrt(N), dc.std() / np.sqrt(N))
    return sc.mean(), dc.mean(), se


def best_of(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times), result


def main() -> None:
    print("## Cycle time: exact acceleration-aware model vs Monte Carlo (10^6 samples)\n")
    print(
        "Same model both ways; the Monte Carlo (numpy, seeded) is independent of `core.asrs`. "
        "Time ratio = Monte Carlo time / exact time (best of runs, same process).\n"
    )
    print(
        "| case | exact SC [s] | MC SC [s] | SC diff | exact DC [s] | MC DC [s] | DC diff "
        "| MC std. error SC / DC | exact time | MC time | speed-up |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, L, H, vx, vz, ax, az in CASES:
        exact = partial(
            cycle_times,
            length=L,
            height=H,
            horizontal=AxisTravel(vx, ax),
            vertical=AxisTravel(vz, az),
        )
        t_exact, _, r = best_of(exact, 200)
        mc = partial(monte_carlo, L, H, vx, vz, ax, az, 11)
        t_mc, _, (sc_mc, dc_mc, (se_sc, se_dc)) = best_of(mc, 3)
        print(
            f"| {name} | {r.single_command:.4f} | {sc_mc:.4f} | "
            f"{(r.single_command / sc_mc - 1) * 100:+.3f} % | {r.dual_command:.4f} | "
            f"{dc_mc:.4f} | {(r.dual_command / dc_mc - 1) * 100:+.3f} % | "
            f"{se_sc / sc_mc * 100:.3f} % / {se_dc / dc_mc * 100:.3f} % | "
            f"{t_exact * 1e6:.0f} µs | {t_mc * 1e3:.0f} ms | {t_mc / t_exact:,.0f}× |"
        )
    print(
        "\nA difference within about two Monte Carlo standard errors is sampling noise, "
        "not model error (the tests assert agreement within 0.2 %)."
    )


if __name__ == "__main__":
    main()
