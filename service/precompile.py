"""Compile every numba kernel of the service once, into numba's on-disk cache.

``python -m service.precompile`` runs at install time (the Makefile's ``.venv/.compiled`` stamp,
the Dockerfile's build step), so that a server started afterwards loads machine code in about
a second or two instead of compiling it for a minute. Measured on a 2-core machine
(docs/benchmarks.md, "First start", bench/bench_start.py): with an empty cache 56-86 s in all
over four runs (GJK and scene kernels 21-32 s, planners 16-26 s, cycle analytics 8-14 s, sweep
11-14 s, renderer 1 s); from the cache 0.4-2 s.

The kernels are ``@njit(cache=True)``: numba keys each cached entry on its source file's path,
size and modification time and on the CPU, so an edited source or another machine recompiles
(the service's warm-up then runs this in a child process, ``service.app.Warmup``). The cache lives
next to the sources (``__pycache__``) unless ``NUMBA_CACHE_DIR`` says otherwise; whatever runs
this must see the same ``NUMBA_CACHE_DIR`` as the server (the Docker image sets it in ``ENV``).
numba does not notice a change in a kernel's callee in another file, so this removes every
cached kernel first when any kernel source changed (:func:`stale_caches`): the Makefile runs it
again after any source change, and a checkout updated in place never loads stale code.

The same functions warm a running server, in this order: the GJK kernels (``/ready`` waits
for them), then the planners', the cycle analytics', the sweep's and the renderer's. A server
that finds the cache stale (not built by this for these sources) runs this in a child process
(``--progress``) and loads each stage once the child has compiled it (``service.app.Warmup``).
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import hashlib
import importlib
import os
import re
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
from numba.core.registry import CPUDispatcher as Dispatcher

from service.recording.children import die_with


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
    from service.recording.xxh32 import xxh32

    xxh32(np.zeros(8, dtype=np.uint8), 0)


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


#: Written into each kernel cache directory: the digest of every kernel source it was built from.
STAMP = "asrs-kernel-sources.sha256"


def kernel_sources() -> list[Path]:
    """The service's source files that define numba kernels."""
    root = Path(__file__).resolve().parent.parent
    return sorted(
        path
        for package in ("core", "service")
        for path in (root / package).rglob("*.py")
        if re.search(r"^\s*(from numba import|import numba)", path.read_text(), re.MULTILINE)
    )


def stale_caches() -> tuple[str, dict[Path, list[str]]]:
    """The digest of the kernel sources, and each cache directory whose stamp differs from it
    with the source stems cached there.

    numba keys a cached kernel on its own file's size and modification time only: a kernel
    whose callee in *another* file changed (``core.motion.roots`` under
    ``third_order_steps``) loads the old machine code, silently. So any change to any kernel
    source makes every kernel cache stale.
    """
    sources = kernel_sources()
    digest = hashlib.sha256()
    for path in sources:
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    hexdigest = digest.hexdigest()
    stems: dict[Path, list[str]] = {}
    root = Path(__file__).resolve().parent.parent
    for path in sources:
        module = importlib.import_module(".".join(path.relative_to(root).with_suffix("").parts))
        for obj in vars(module).values():
            cache_path = getattr(getattr(obj, "stats", None), "cache_path", None)
            own = isinstance(obj, Dispatcher) and obj.py_func.__module__ == module.__name__
            if own and cache_path:
                stems.setdefault(Path(cache_path), []).append(path.stem)
                break
    stale = {}
    for directory, names in stems.items():
        stamp = directory / STAMP
        if not stamp.exists() or stamp.read_text().strip() != hexdigest:
            stale[directory] = sorted(set(names))
    return hexdigest, stale


def remove_stale(stale: dict[Path, list[str]]) -> int:
    """Remove the cached kernels of ``stale`` (:func:`stale_caches`); how many files."""
    removed = 0
    for directory, names in stale.items():
        for name in names:
            for cached in (*directory.glob(f"{name}.*.nbi"), *directory.glob(f"{name}.*.nbc")):
                cached.unlink(missing_ok=True)
                removed += 1
    return removed


def stamp(digest: str, directories) -> None:
    """Mark ``directories`` as built from the kernel sources of ``digest``."""
    for directory in directories:
        if directory.is_dir():
            (directory / STAMP).write_text(digest + "\n")


#: What ``--progress`` prints after each stage, with the stage's name (``service.app.Warmup``).
PROGRESS = "stage done: "


@contextlib.contextmanager
def _one_at_a_time() -> Iterator[None]:
    """Held while compiling: two of these (the uvicorn workers of one server starting together
    on a stale cache) would compile the same kernels twice and remove each other's files. A
    file lock named after this checkout and its cache; without a writable temporary folder,
    no lock."""
    key = f"{Path(__file__).resolve()}\0{os.environ.get('NUMBA_CACHE_DIR', '')}"
    name = hashlib.sha256(key.encode()).hexdigest()[:16]
    try:
        lock = open(Path(tempfile.gettempdir()) / f"asrs-precompile-{name}.lock", "a")
    except OSError:
        yield
        return
    with lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def build(report: Callable[[str], None] | None = None) -> dict[str, float]:
    """What the install runs: remove a stale cache's kernels, compile or load every stage,
    stamp the cache; seconds per stage. ``report(name)`` after each stage."""
    with _one_at_a_time():
        digest, stale = stale_caches()
        if removed := remove_stale(stale):
            print(f"kernel sources changed: {removed} cached kernel files removed", flush=True)
        seconds = {}
        for name, stage in STAGES:
            seconds.update(compile_all([(name, stage)]))
            if report is not None:
                report(name)
        stamp(digest, stale)
    return seconds


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m service.precompile",
        description="Compile every numba kernel of the service into numba's on-disk cache.",
    )
    parser.add_argument(
        "--progress", action="store_true", help=f"print '{PROGRESS}NAME' after each stage"
    )
    parser.add_argument("--parent", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.parent is not None:
        # no compiler outlives its server (the warm-up thread that started it, precisely)
        die_with(args.parent)
    seconds = build((lambda name: print(PROGRESS + name, flush=True)) if args.progress else None)
    figures = ", ".join(f"{name} {s:.1f} s" for name, s in seconds.items())
    print(f"numba kernels compiled or loaded from the cache: {figures}", flush=True)


if __name__ == "__main__":
    main()
