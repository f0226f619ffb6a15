"""The first start: numba's compilation with an empty cache against loading from a warmed one.

Every kernel of the service is ``@njit(cache=True)``; ``python -m service.precompile`` compiles
them into numba's cache, and the install runs it (the Makefile's ``.venv/.compiled``, the
Dockerfile's build step). This measures, side by side in one run, each in its own empty
``NUMBA_CACHE_DIR`` (a temporary directory, so the checkout's cache is untouched):

1. **precompile**: ``python -m service.precompile`` with an empty cache (compiling), then again
   with the cache it wrote (loading), seconds per stage.
2. **a server** (``python -m service.serve``, one worker, recording on, as ``make serve`` starts
   it): seconds from the launch to ``/health``, to ``/ready``, to the first answer of each
   endpoint (all sent together as soon as ``/health`` answers; with an empty cache computed by
   the interpreter, ``service.interpreter``) and until every kernel is compiled, once with an
   empty cache and once with the warmed cache.
3. **SIGTERM during the warm-up** of an empty-cache server: seconds from the signal to exit.

Prints a Markdown section (see bench/run.py). Takes about four minutes on 2 cores.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))

from bench_recording import free_port, stop  # noqa: E402

CRANE = {"from_location": {"bay": 2, "level": 1, "side": "left"},
         "to_location": {"bay": 15, "level": 6, "side": "right"},
         "synchronization": "time"}  # fmt: skip
#: the first request of each endpoint (the README's examples, and the kernels behind each)
FIRST = {
    "/cycle-time": {"rack": {"length": 100.0, "height": 30.0},
                    "max_velocity": {"horizontal": 3.0, "vertical": 1.0},
                    "load_unload_time": 10.0},
    "/plan": {"current_position": [0, 0], "target_position": [10, 4], "max_velocity": [2, 1],
              "max_acceleration": [1, 1], "samples": 5},
    "/plan jerk-limited": {"current_position": [0, 0], "target_position": [10, 4],
                           "current_velocity": [0.5, 0], "max_velocity": [2, 1],
                           "max_acceleration": [1, 1], "max_jerk": [2, 2], "samples": 5},
    "/plan clearance": {**CRANE, "clearance": True},
    "/distance": {"a": {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0, 0, 0]},
                  "b": {"shape": {"kind": "box", "half_extents": [0.5, 0.25, 0.75]},
                        "position": [2.0, 0.3, 0.4]}},
    "/simulate": {"body": {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0, 0]},
                  "goal": [6, 3], "speed": 1.0, "time_step": 0.05, "plane": "xy",
                  "on_contact": "slide",
                  "obstacles": [{"shape": {"kind": "box", "half_extents": [0.1, 5, 1]},
                                 "position": [3, 0]}]},
}  # fmt: skip


def env_with(cache: Path, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("ASRS_")}
    env.update(NUMBA_CACHE_DIR=str(cache), **extra)
    return env


def precompile(cache: Path) -> dict[str, float]:
    # what the install runs (``python -m service.precompile``): the stages, and the cache stamped
    code = "import json; from service import precompile; print(json.dumps(precompile.build()))"
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env_with(cache), capture_output=True,
        text=True, check=True, timeout=900,
    )  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


class Launch:
    """``python -m service.serve`` in its own process group, timed from its launch."""

    def __init__(self, cache: Path, work: Path) -> None:
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        env = env_with(cache, PORT=str(self.port), HOST="127.0.0.1",
                       ASRS_RECORDINGS_DIR=str(work / f"rec-{self.port}"))  # fmt: skip
        self.t0 = time.perf_counter()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "service.serve"], cwd=ROOT, env=env,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
        )  # fmt: skip

    def since(self) -> float:
        return time.perf_counter() - self.t0

    def until(self, path: str, limit: float = 300.0) -> float:
        """Seconds from the launch until ``GET path`` answers 200 (polled every 50 ms)."""
        while self.since() < limit:
            if self.proc.poll() is not None:
                raise RuntimeError(f"the server exited with {self.proc.returncode}")
            try:
                if httpx.get(self.base + path, timeout=2).status_code == 200:
                    return self.since()
            except httpx.HTTPError:
                pass
            time.sleep(0.05)
        raise RuntimeError(f"{path} not 200 within {limit} s")

    def compiled(self, limit: float = 600.0) -> float:
        """Seconds from the launch until ``/ready`` says every kernel is compiled: warm, and
        the requests no longer interpreted (``service.interpreter``)."""
        while self.since() < limit:
            state = httpx.get(self.base + "/ready", timeout=10).json()
            if state["warm"] and not state["interpreted"]:
                return self.since()
            time.sleep(0.2)
        raise RuntimeError(f"the kernels not compiled within {limit} s")

    def stop(self) -> float:
        return stop(self.proc)


def first_answers(server: Launch) -> dict[str, float]:
    """Every endpoint's first request, sent together: seconds from the launch to each answer."""
    answered: dict[str, float] = {}

    def send(name: str, body: dict) -> None:
        path = name.split()[0]
        response = httpx.post(server.base + path, json=body, timeout=300)
        response.raise_for_status()
        answered[name] = server.since()

    threads = [threading.Thread(target=send, args=item) for item in FIRST.items()]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    if len(answered) != len(FIRST):
        raise RuntimeError(f"answered only {sorted(answered)}")
    return answered


def serve(cache: Path, work: Path) -> dict[str, float]:
    server = Launch(cache, work)
    try:
        figures = {"/health": server.until("/health")}
        figures.update(first_answers(server))
        figures["/ready"] = server.until("/ready")
        figures["interpreted"] = httpx.get(server.base + "/ready", timeout=10).json()["interpreted"]
        figures["compiled"] = server.compiled()
    finally:
        figures["stop"] = server.stop()
    return figures


def main() -> None:
    with tempfile.TemporaryDirectory(prefix="asrs-bench-start-") as tmp:
        work = Path(tmp)
        cold = serve(work / "cache-server", work)
        compiled = precompile(work / "cache-install")
        loaded = precompile(work / "cache-install")
        warm = serve(work / "cache-install", work)
        early = Launch(work / "cache-sigterm", work)
        early.until("/health")
        sigterm = early.stop()

    print("## First start: numba compiling with an empty cache vs loading a warmed one\n")
    print("Each run in its own `NUMBA_CACHE_DIR` (bench/bench_start.py). The install compiles")
    print("into the cache (`make serve`/`make test` through `.venv/.compiled`, the Docker build)")
    print("so that a server loads instead of compiling.\n")
    print("### `python -m service.precompile`, seconds per stage\n")
    print("| stage | empty cache (compiles) | warmed cache (loads) | ratio |")
    print("|---|---:|---:|---:|")
    for name in compiled:
        c, w = compiled[name], loaded[name]
        print(f"| {name} | {c:.1f} | {w:.2f} | {c / max(w, 1e-3):.0f}× |")
    c, w = sum(compiled.values()), sum(loaded.values())
    print(f"| **all** | **{c:.1f}** | **{w:.2f}** | **{c / max(w, 1e-3):.0f}×** |\n")
    print("### A server (`python -m service.serve`), seconds from its launch\n")
    print("Every endpoint's first request is sent together as soon as `/health` answers.\n")
    print("| | empty cache | warmed cache (installed) | target |")
    print("|---|---:|---:|---:|")
    print(f"| `/health` | {cold['/health']:.1f} | {warm['/health']:.1f} | |")
    print(f"| `/ready` | {cold['/ready']:.1f} | {warm['/ready']:.1f} | ≤ 15 |")
    mode = {True: "interpreted", False: "compiled"}
    print(f"| answers then | {mode[cold['interpreted']]} | {mode[warm['interpreted']]} | |")
    print(f"| every kernel compiled | {cold['compiled']:.1f} | {warm['compiled']:.1f} | |")
    for name in FIRST:
        print(f"| first answer of `{name}` | {cold[name]:.1f} | {warm[name]:.1f} | ≤ 10 |")
    last_cold = max(cold[n] for n in FIRST)
    last_warm = max(warm[n] for n in FIRST)
    print(f"| **every endpoint answered** | **{last_cold:.1f}** | **{last_warm:.1f}** | ≤ 10 |")
    print(f"| SIGTERM to exit, once answered | {cold['stop']:.1f} | {warm['stop']:.1f} | ≤ 2 |")
    print(f"\nSIGTERM during an empty-cache warm-up: exited {sigterm:.1f} s after it (target ≤ 2).")


if __name__ == "__main__":
    main()
