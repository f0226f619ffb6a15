"""Compile every numba kernel of the service once, into numba's on-disk cache.

``python -m service.precompile`` runs at install time (the Makefile's ``.venv/.compiled`` stamp,
the Dockerfile's build step), so that a server started afterwards loads machine code in about
a second or two instead of compiling it for well over a minute. Measured on a 2-core machine
(docs/benchmarks.md, "First start", bench/bench_start.py): with an empty cache 104 s in all
(GJK and scene kernels 64 s, planners 19 s, sweep 19 s, renderer 2.5 s); from the cache 2.4 s.

The kernels are ``@njit(cache=True)``: numba keys each cached entry on its source file's path,
size and modification time and on the CPU, so an edited source or another machine recompiles
(the service then compiles in its background warm-up, ``service.app.Warmup``). The cache lives
next to the sources (``__pycache__``) unless ``NUMBA_CACHE_DIR`` says otherwise; whatever runs
this must see the same ``NUMBA_CACHE_DIR`` as the server (the Docker image sets it in ``ENV``).

The same functions warm a running server, in this order: the GJK kernels (``/ready`` waits
for them), then the planners', the cycle analytics', the sweep's and the renderer's.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np


def gjk() -> None:
    """The distance, scene and packing kernels (every ``/distance``, ``/simulate``)."""
    from core.geometry.warmup import warmup

    warmup()


def planners() -> None:
    """The state-to-state planners, second and third order (``/plan`` from any state)."""
    from core.motion import plan_state_to_state

    for jerk in (None, 2.0):
        plan_state_to_state(
            current_position=[0.0, 0.0], target_position=[1.0, 2.0],
            max_velocity=1.0, max_acceleration=1.0, max_jerk=jerk,
            current_velocity=[0.1, 0.0], synchronization="time", samples=3,
        )  # fmt: skip


def cycle_analytics() -> None:
    """The dual-cycle distribution's kernel (``/cycle-time`` with ``percentiles`` or a queue
    that interleaves): a 3-class face with both profile regimes."""
    from core.asrs import AxisTravel, ClassBasedStorage, Face, StorageClass, cycle_analytics

    face = Face(20.0, 8.0, AxisTravel(3.0, 0.5), AxisTravel(1.0, 0.5))
    classes = (StorageClass("A", 0.2, 0.8), StorageClass("B", 0.8, 0.2))
    cycle_analytics(face, storage=ClassBasedStorage(classes), percentiles=[50.0])


def sweep() -> None:
    """The certified sweep's kernels (``/plan`` with ``sweep`` or ``clearance``)."""
    from core.geometry.sweep import warm_sweep

    warm_sweep()


def renderer() -> None:
    """The recording encoder's checksum (every rendered ``.rrd``)."""
    from service.recording.render.rrd import _xxh32

    _xxh32(np.zeros(8, dtype=np.uint8), 0)


#: the stages in the order a server warms them: ``/ready`` after the first
STAGES: tuple[tuple[str, Callable[[], None]], ...] = (
    ("gjk", gjk),
    ("planners", planners),
    ("cycle analytics", cycle_analytics),
    ("sweep", sweep),
    ("renderer", renderer),
)


def compile_all(stages=STAGES) -> dict[str, float]:
    """Run every stage; seconds taken by each (compilation or cache loading)."""
    seconds = {}
    for name, stage in stages:
        t0 = time.perf_counter()
        stage()
        seconds[name] = time.perf_counter() - t0
    return seconds


def main() -> None:
    seconds = compile_all()
    figures = ", ".join(f"{name} {s:.1f} s" for name, s in seconds.items())
    print(f"numba kernels compiled or loaded from the cache: {figures}", flush=True)


if __name__ == "__main__":
    main()
