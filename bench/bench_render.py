"""Rendering recordings: CPU per render of each endpoint kind, and renders per second.

The jobs are real: each request is answered by the service in-process (recording disabled),
its bodies are validated by the endpoint registry as a stored row would be, and rendered by
``service.recording.render.Renderer``. The reference is the renderer before it became a package
(``service/recording/render/__init__.py`` as it was before the renderer became a package: a
stream per recording, the blueprint sent into each one, archetypes converted by rerun-sdk),
loaded from git by its blob id (content-addressed: it outlives rewritten commits) into a
temporary module and given the same bodies as dicts, in the same run.

1. **CPU per render**: ``time.process_time`` (every thread of the process: Rerun encodes in
   its own threads too) over a batch of renders, old and new in alternating rounds; the median
   round of each, and their ratio. Target: the ``/plan`` of 2 axes x 101 samples <= 3 ms.
2. **Renders per second**: 1 and 2 processes (``spawn``) rendering that ``/plan`` job in a
   loop for a fixed time, started together. Target: >= 400/s with 2 processes.

Prints a Markdown section (see bench/run.py). Takes about a minute.
"""

from __future__ import annotations

import importlib.util
import json
import multiprocessing as mp
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

#: git blob of the renderer before it became a package (``service/recording/render/__init__.py``)
REFERENCE_BLOB = "ef5baffe7a2a8f99a9d4024e2d524577296d1a07"
TARGET_MS = 3.0
TARGET_RATE = 400.0
ROUNDS = 7
ROUND_SECONDS = 0.25
RATE_SECONDS = 4.0
CREATED_NS = 1_765_000_000_000_000_000

PLAN_101 = {"current_position": [0, 0], "target_position": [10, 4], "max_velocity": [2, 1],
            "max_acceleration": [1, 1]}  # fmt: skip
CRANE = {"from_location": {"bay": 2, "level": 1, "side": "left"},
         "to_location": {"bay": 15, "level": 6, "side": "right"},
         "synchronization": "time"}  # fmt: skip
CYCLE = {
    "rack": {"length": 100.0, "height": 30.0},
    "max_velocity": {"horizontal": 3.0, "vertical": 1.0},
    "max_acceleration": {"horizontal": 0.5, "vertical": 0.5},
    "load_unload_time": 10.0,
    "jobs": [
        {"kind": "single", "location": [40.0, 12.0]},
        {"kind": "dual", "store": [20.0, 20.0], "retrieve": [66.0, 6.0]},
        {"kind": "single", "location": [100.0, 0.0]},
    ],
}
PAIR = {
    "a": {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0.0, 0.0, 0.0]},
    "b": {"shape": {"kind": "box", "half_extents": [0.5, 0.25, 0.75]}, "position": [2.0, 0.3, 0.4],
          "quat_xyzw": [0.0, 0.0, 0.3826834, 0.9238795]},
}  # fmt: skip
FIG_7 = {  # the ball slides up the wall (README, /simulate)
    "body": {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0, 0]},
    "goal": [6, 3], "speed": 1.0, "time_step": 0.05, "plane": "xy", "on_contact": "slide",
    "obstacles": [{"shape": {"kind": "box", "half_extents": [0.1, 5, 1]}, "position": [3, 0]}],
}  # fmt: skip


def scene(count: int) -> dict:
    """A capsule among ``count`` obstacles on a grid: boxes, cylinders, spheres, capsules."""
    kinds = [
        {"kind": "box", "half_extents": [0.3, 0.2, 0.5]},
        {"kind": "cylinder", "radius": 0.2, "half_length": 0.5},
        {"kind": "sphere", "radius": 0.3},
        {"kind": "capsule", "radius": 0.15, "half_length": 0.3},
    ]
    obstacles = [
        {"shape": kinds[i % 4], "position": [1.5 * (i % 10) - 6.75, 1.5 * (i // 10) + 1.0, 0.5]}
        for i in range(count)
    ]
    capsule = {"kind": "capsule", "radius": 0.2, "half_length": 0.5}
    return {"a": {"shape": capsule, "position": [0.0, 0.0, 0.5]}, "obstacles": obstacles}


KINDS = [
    ("plan, 2 axes x 101 samples, axis space", "plan", PLAN_101),
    ("plan, crane move between two locations", "plan", CRANE),
    ("cycle-time, 3 jobs", "cycle-time", CYCLE),
    ("distance, a pair (sphere, box)", "distance", PAIR),
    ("distance, a scene of 100 obstacles", "distance", scene(100)),
    ("simulate, Fig 7 (slide up the wall)", "simulate", FIG_7),
]


def answer(endpoint: str, body: dict) -> dict:
    """The service's response to ``body`` (recording disabled), without the recording fields."""
    from fastapi.testclient import TestClient

    from service.app import create_app
    from service.settings import Settings

    with tempfile.TemporaryDirectory() as tmp:
        settings = Settings(recordings_dir=tmp, warmup=False, recording_enabled=False)
        with TestClient(create_app(settings)) as client:
            r = client.post(f"/{endpoint}", json=body)
    assert r.status_code == 200, r.text
    return {k: v for k, v in r.json().items() if k not in ("recording", "recording_id")}


def load_reference(folder: Path):
    """The renderer of :data:`REFERENCE_BLOB`, as a module of its own."""
    source = subprocess.run(
        ["git", "cat-file", "blob", REFERENCE_BLOB],
        cwd=ROOT, check=True, capture_output=True, text=True,
    ).stdout  # fmt: skip
    path = folder / "reference_render.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("reference_render", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def new_renderer():
    from service.recording.render import RenderContext, Renderer
    from service.warehouse import load_warehouse

    return Renderer(RenderContext(warehouse=load_warehouse(None)))


def job_of(endpoint: str, body: dict, response: dict, k: int = 0):
    from service.endpoints import ENDPOINTS
    from service.recording.render import RenderJob

    entry = ENDPOINTS[endpoint]
    return RenderJob(
        id=f"{k:032x}",
        endpoint=endpoint,
        created_ns=CREATED_NS,
        request=entry.parse_request(json.dumps(body).encode()),
        response=entry.parse_response(json.dumps(response).encode()),
    )


def cpu_per_render(fn, count: int) -> float:
    """[ms] CPU of the whole process per call of ``fn``, over ``count`` calls."""
    started = time.process_time()
    for _ in range(count):
        fn()
    return (time.process_time() - started) / count * 1e3


def side_by_side(old, new) -> tuple[float, float]:
    """Median CPU per render [ms] of ``old`` and ``new`` over alternating rounds."""
    for _ in range(5):
        old(), new()  # warm-up: imports, layouts, numba
    est = max(cpu_per_render(old, 3), cpu_per_render(new, 3))
    count = max(3, int(ROUND_SECONDS / (est / 1e3)))
    rounds: dict[str, list[float]] = {"old": [], "new": []}
    for _ in range(ROUNDS):
        rounds["old"].append(cpu_per_render(old, count))
        rounds["new"].append(cpu_per_render(new, count))
    return statistics.median(rounds["old"]), statistics.median(rounds["new"])


def bench_kinds(reference) -> tuple[list[str], float]:
    rows, plan_new = [], float("nan")
    renderer = new_renderer()
    try:
        for label, endpoint, body in KINDS:
            response = answer(endpoint, body)
            job = job_of(endpoint, body, response)
            rid = job.id

            def old(endpoint=endpoint, body=body, response=response, rid=rid):
                return reference.render(endpoint, rid, CREATED_NS, body, response)

            def new(job=job):
                return renderer.render(job)

            t_old, t_new = side_by_side(old, new)
            size_old, size_new = len(old()[0]), len(new().rrd)
            if body is PLAN_101:
                plan_new = t_new
            rows.append(
                f"| {label} | {t_old:.2f} | {t_new:.2f} | **{t_old / t_new:.1f}×** "
                f"| {size_old / 1e3:.0f} / {size_new / 1e3:.0f} kB |"
            )
    finally:
        renderer.close()
    return rows, plan_new


def _render_loop(which, response, barrier, seconds, out) -> None:
    """A render process: the ``/plan`` job in a loop for ``seconds`` after ``barrier``."""
    sys.path.insert(0, str(ROOT))
    if which == "new":
        renderer = new_renderer()
        job = job_of("plan", PLAN_101, response)

        def render():
            return renderer.render(job)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            reference = load_reference(Path(tmp))

        def render():
            return reference.render("plan", "0" * 32, CREATED_NS, PLAN_101, response)

    for _ in range(20):
        render()
    barrier.wait()
    count, started, cpu = 0, time.perf_counter(), time.process_time()
    while time.perf_counter() - started < seconds:
        render()
        count += 1
    out.put((count, time.perf_counter() - started, time.process_time() - cpu))


def renders_per_second(which: str, processes: int, response: dict) -> tuple[float, float]:
    """Renders/s of ``processes`` processes together, and CPU ms per render."""
    ctx = mp.get_context("spawn")
    barrier, out = ctx.Barrier(processes), ctx.Queue()
    procs = [
        ctx.Process(target=_render_loop, args=(which, response, barrier, RATE_SECONDS, out))
        for _ in range(processes)
    ]
    for p in procs:
        p.start()
    results = [out.get(timeout=300) for _ in procs]
    for p in procs:
        p.join(timeout=60)
    count = sum(r[0] for r in results)
    rate = sum(r[0] / r[1] for r in results)
    return rate, sum(r[2] for r in results) / count * 1e3


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        reference = load_reference(Path(tmp))
        rows, plan_ms = bench_kinds(reference)
    response = answer("plan", PLAN_101)
    rates = {
        (which, n): renders_per_second(which, n, response)
        for n in (1, 2)
        for which in ("old", "new")
    }
    print("## Rendering recordings: CPU per render and renders per second\n")
    print(
        "Jobs answered by the service in-process, rendered by `service.recording.render` "
        "(new) and by the renderer before it became a package "
        f"(git blob `{REFERENCE_BLOB[:10]}`; old: a stream per recording, the blueprint "
        "encoded into each, archetypes converted by rerun-sdk), with "
        "the same bodies, in this run. CPU = `process_time` of the whole process (Rerun's "
        f"threads included) per render, median of {ROUNDS} alternating rounds.\n"
    )
    print("| recording | old [ms CPU] | new [ms CPU] | old / new | file old / new |")
    print("|---|---|---|---|---|")
    for row in rows:
        print(row)
    verdict = "met" if plan_ms <= TARGET_MS else "missed"
    print(
        f"\nTarget: the `/plan` of 2 axes x 101 samples ≤ {TARGET_MS:g} ms of CPU: "
        f"{plan_ms:.2f} ms, {verdict}.\n"
    )
    print(f"### Renders per second of that `/plan`, {RATE_SECONDS:g} s per run\n")
    print("| processes | old [1/s] | new [1/s] | new / old | new per process [1/s] | ms CPU |")
    print("|---|---|---|---|---|---|")
    for n in (1, 2):
        (old, _), (new, cpu) = rates[("old", n)], rates[("new", n)]
        print(f"| {n} | {old:.0f} | {new:.0f} | {new / old:.1f}× | {new / n:.0f} | {cpu:.2f} |")
    two = rates[("new", 2)][0]
    verdict = "met" if two >= TARGET_RATE else "missed"
    print(
        f"\nTarget: ≥ {TARGET_RATE:g} renders/s with 2 processes on this machine: {two:.0f}/s, "
        f"{verdict}. The machine's 2 cores are shared: the 2-process figure is bounded by what "
        "the other load leaves."
    )


if __name__ == "__main__":
    main()
