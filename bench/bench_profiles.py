"""State-to-state profiles: per-axis computation against ruckig, and evaluation per sample-axis.

1. Step 1 of one axis (the minimum duration and the blocked intervals: what ruckig computes for
   one DoF) on the same seeded random states, second and third order: our compiled kernel on
   packed rows, the same through ``SecondOrderAxis.timings``/``ThirdOrderAxis.timings`` (packing
   the axis objects and building the result lists in Python), and one axis per call, against
   ruckig's Python binding (``Ruckig(1).calculate``, one call per axis), all in this process.
2. A whole 3-axis plan with time synchronization (``plan_state_to_state``, one sample) against
   ruckig's 3-DoF ``calculate`` on the same inputs.
3. Evaluation of the planned profiles (``core.motion.profile.evaluate_profiles``) on 10^6
   sample-axis values, against ruckig's ``at_time`` per sample.

Prints a Markdown section (see bench/run.py).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import ruckig

from core.motion import plan_state_to_state, third_order_steps
from core.motion import second_order as second
from core.motion import third_order as third
from core.motion.profile import evaluate_profiles
from core.motion.second_order import SecondOrderAxis
from core.motion.third_order import ThirdOrderAxis

TARGET_RATIO = 2.0
TARGET_NS = 50.0
COUNT = 2000


def states(seed: int, count: int, jerk: bool) -> np.ndarray:
    """Rows ``(p0, v0, a0, pf, vf, af, V, A, J)`` within limits, with nonzero velocities (and
    accelerations with jerk), whose targets ruckig accepts."""
    rng = np.random.default_rng(seed)
    rows = []
    while len(rows) < count:
        V, A, J = rng.uniform(0.5, 3), rng.uniform(0.5, 3), rng.uniform(1, 8)
        v0, vf = rng.uniform(-0.8, 0.8, 2) * V
        a0, af = (rng.uniform(-0.5, 0.5, 2) * A) if jerk else (0.0, 0.0)
        if abs(vf - af * abs(af) / (2 * J)) > V or abs(v0 + a0 * abs(a0) / (2 * J)) > V:
            continue
        rows.append((rng.uniform(-5, 5), v0, a0, rng.uniform(-5, 5), vf, af, V, A, J))
    return np.array(rows)


def ruckig_input(rows: np.ndarray, jerk: bool) -> ruckig.InputParameter:
    inp = ruckig.InputParameter(rows.shape[0])
    inp.current_position, inp.current_velocity = rows[:, 0].tolist(), rows[:, 1].tolist()
    inp.target_position, inp.target_velocity = rows[:, 3].tolist(), rows[:, 4].tolist()
    inp.max_velocity, inp.max_acceleration = rows[:, 6].tolist(), rows[:, 7].tolist()
    if jerk:
        inp.current_acceleration, inp.target_acceleration = rows[:, 2].tolist(), rows[:, 5].tolist()
        inp.max_jerk = rows[:, 8].tolist()
    return inp


def best(fn, repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def axes_of(rows: np.ndarray, jerk: bool) -> list:
    if jerk:
        return [ThirdOrderAxis(*map(float, r)) for r in rows]
    return [SecondOrderAxis(*map(float, r[[0, 1, 3, 4, 6, 7]])) for r in rows]


def bench_step1(jerk: bool) -> list[str]:
    rows = states(1 if jerk else 2, COUNT, jerk)
    axes = axes_of(rows, jerk)
    kind = ThirdOrderAxis if jerk else SecondOrderAxis
    kind.timings(axes[:2])  # compile (or load the cache) outside the timing
    inputs = [ruckig_input(rows[i : i + 1], jerk) for i in range(COUNT)]
    otg, trajectory = ruckig.Ruckig(1), ruckig.Trajectory(1)

    def theirs():
        for inp in inputs:
            otg.calculate(inp, trajectory)

    packed = rows if jerk else rows[:, [0, 1, 3, 4, 6, 7]].copy()
    width = third_order_steps.MAX_CANDIDATES if jerk else 4
    buffers = (np.empty((COUNT, width)), np.zeros(COUNT, np.int64), np.zeros((COUNT, width), bool))
    kernel = third.timings if jerk else second.timings

    def ours_kernel():
        kernel(packed, *buffers)

    def ours_batch():
        kind.timings(axes)

    def ours_each():
        for axis in axes:
            kind.timings([axis])

    # the same answers: every minimum equals ruckig's
    for inp, timing in zip(inputs, kind.timings(axes), strict=True):
        otg.calculate(inp, trajectory)
        assert abs(timing[0] - trajectory.duration) <= 1e-8
    t_ref = best(theirs) / COUNT
    label = "third order (jerk)" if jerk else "second order"
    out = []
    runs = (
        ("compiled kernel on packed rows", ours_kernel),
        ("`timings(axes)`: packing and lists too", ours_batch),
        ("`timings([axis])`, one call per axis", ours_each),
    )
    for name, fn in runs:
        t = best(fn) / COUNT
        verdict = "meets" if t / t_ref <= TARGET_RATIO else "misses"
        out.append(
            f"| {label}: {name} | {t * 1e6:.2f} µs | {t_ref * 1e6:.2f} µs | {t / t_ref:.2f}× | "
            f"{verdict} ≤ {TARGET_RATIO:.0f}× |"
        )
    return out


def bench_plan(jerk: bool) -> str:
    rows = states(3 if jerk else 4, 600, jerk).reshape(200, 3, 9)
    plans = [
        {
            "current_position": r[:, 0].tolist(),
            "current_velocity": r[:, 1].tolist(),
            "target_position": r[:, 3].tolist(),
            "target_velocity": r[:, 4].tolist(),
            "max_velocity": r[:, 6].tolist(),
            "max_acceleration": r[:, 7].tolist(),
            "synchronization": "time",
            "at_times": [0.0],
            **(
                {
                    "current_acceleration": r[:, 2].tolist(),
                    "target_acceleration": r[:, 5].tolist(),
                    "max_jerk": r[:, 8].tolist(),
                }
                if jerk
                else {}
            ),
        }
        for r in rows
    ]
    inputs = [ruckig_input(r, jerk) for r in rows]
    otg, trajectory = ruckig.Ruckig(3), ruckig.Trajectory(3)
    plan_state_to_state(**plans[0])
    for inp, body in zip(inputs, plans, strict=True):
        otg.calculate(inp, trajectory)
        assert abs(plan_state_to_state(**body).duration - trajectory.duration) <= 1e-8

    def theirs():
        for inp in inputs:
            otg.calculate(inp, trajectory)

    def ours():
        for body in plans:
            plan_state_to_state(**body)

    t_ref, t = best(theirs, 3) / len(plans), best(ours, 3) / len(plans)
    label = "third order" if jerk else "second order"
    return f"| {label}, 3 axes, time | {t * 1e6:.1f} µs | {t_ref * 1e6:.1f} µs | {t / t_ref:.1f}× |"


def bench_evaluation(jerk: bool) -> str:
    body = {
        "current_position": [0.0] * 6,
        "target_position": [1.0, 2.0, 3.0, -1.0, -2.0, 0.5],
        "current_velocity": [0.3, 0.0, 0.0, 0.0, 0.0, 0.1],
        "max_velocity": 1.0,
        "max_acceleration": 1.0,
        "synchronization": "time",
        "at_times": [0.0],
        **({"max_jerk": 2.0} if jerk else {}),
    }
    plan = plan_state_to_state(**body)
    times = np.linspace(0.0, plan.duration, 1_000_000 // 6)
    evaluate_profiles(plan.profiles, times[:10])
    t = best(lambda: evaluate_profiles(plan.profiles, times)) / (times.size * 6)
    inp = ruckig_input(
        np.c_[
            np.zeros(6),
            body["current_velocity"],
            np.zeros(6),
            body["target_position"],
            np.zeros((6, 2)),
            np.ones(6),
            np.ones(6),
            np.full(6, 2.0),
        ],
        jerk,
    )
    inp.synchronization = ruckig.Synchronization.Time
    trajectory = ruckig.Trajectory(6)
    ruckig.Ruckig(6).calculate(inp, trajectory)
    some = times[:: max(1, times.size // 2000)]
    t_ref = best(lambda: [trajectory.at_time(x) for x in some]) / (some.size * 6)
    label = "jerk-limited" if jerk else "second order"
    verdict = "yes" if t * 1e9 <= TARGET_NS else "NO"
    return f"| {label}, 6 axes | {t * 1e9:.1f} ns | {t_ref * 1e9:.0f} ns | {verdict} |"


def main() -> None:
    print("## /plan state to state: profile computation against ruckig, evaluation\n")
    print(
        "Shared 2-core machine: each ratio compares two things measured in this run, on the "
        f"same seeded inputs (ruckig {ruckig.__version__ if hasattr(ruckig, '__version__') else ''}"
        " Python binding, its durations checked equal to ours within 1e-8 s first).\n"
    )
    print("### Step 1 of one axis: minimum duration and blocked intervals\n")
    print(
        f"{COUNT:,} random states per order (start and target velocities, and accelerations "
        "with jerk); ruckig computes the same for one DoF in `Ruckig(1).calculate` (plus its "
        f"profile). Target: ≤ {TARGET_RATIO:.0f}× ruckig's time.\n"
    )
    print("| ours | per axis | ruckig per call | ratio | target |")
    print("|---|---|---|---|---|")
    for jerk in (False, True):
        for row in bench_step1(jerk):
            print(row)
    print("\n### A whole plan: 3 axes, time synchronization, one sample\n")
    print("| plan | ours (plan_state_to_state) | ruckig (3-DoF calculate) | ratio |")
    print("|---|---|---|---|")
    for jerk in (False, True):
        print(bench_plan(jerk))
    print("\n### Evaluation per sample-axis (position, velocity, acceleration, jerk)\n")
    print(
        f"10^6 sample-axis values; target ≤ {TARGET_NS:.0f} ns. Reference: ruckig's "
        "`Trajectory.at_time` per sample (all 6 DoFs in one call), per sample-axis.\n"
    )
    print("| profile | ours | ruckig at_time | ≤ 50 ns |")
    print("|---|---|---|---|")
    for jerk in (False, True):
        print(bench_evaluation(jerk))
    print(
        "\nThe plan row includes the validation, the second step of every axis, the profile "
        "objects and the phase report in Python: that, not the profile math, is what separates "
        "it from ruckig's C++."
    )


if __name__ == "__main__":
    main()
