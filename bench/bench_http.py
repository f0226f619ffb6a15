"""Every endpoint over HTTP against a trivial echo route of the same server: req/s, p50, p99.

The server is the product's (``python -m service.serve --workers N``: uvicorn, its worker
count, the render workers, the metrics folder), run by this script with one change: its app is
``create_app()`` plus ``POST /echo``, a route that answers the request's own bytes (the
framework's floor: middleware, routing, body read, a response). The echo route exists only in
this benchmark's server, never in the product. The load generator is wrk (Debian's package,
a C client that costs the 2 cores far less than the server it measures), one request body per
endpoint, kept-alive connections.

For each server (1 and 2 uvicorn workers; ``ASRS_RECORDING_ENABLED`` false, then true) and each
connection count (1 and 32), rounds of short wrk runs go through every endpoint and the echo
route in turn, so that each endpoint's requests/s is divided by the echo route's of the same
round: the ratio is measured side by side, and its spread over the rounds says how noisy the
machine was. Then the 10,000-obstacle scene: its answer over HTTP checked against the per-body
path (bit for bit), and the stages of that request timed in-process, the columns mapping
against the per-body mapping it replaced.

Usage: ``python bench/bench_http.py [--quick]`` prints a Markdown section (bench/run.py);
``--serve --port P --workers N`` is the server mode the script runs itself.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
from fastapi import Request, Response  # module level: FastAPI resolves the echo's annotations

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_recording import ensure_wrk, free_port, stop  # noqa: E402
from http_cases import CASES, SMALL, TARGETS, scene_profile  # noqa: E402


def echo_app():
    """``service.app.create_app()`` plus ``POST /echo`` (uvicorn ``--factory`` for this bench)."""
    from service.app import create_app

    app = create_app()

    @app.post("/echo", include_in_schema=False)
    async def echo(request: Request) -> Response:
        return Response(await request.body(), media_type="application/json")

    return app


def serve(port: int, workers: int) -> int:
    """``python -m service.serve``, as the product runs, with :func:`echo_app` as its app."""
    import uvicorn

    from service import serve as product

    run = uvicorn.run

    def run_echo(app: str, **options):
        assert app == "service.app:create_app", app  # the product's factory, replaced
        return run("bench_http:echo_app", **options)

    uvicorn.run = run_echo
    return product.main(["--port", str(port), "--workers", str(workers)])


class Server:
    """This script in ``--serve`` mode on a free port, ready once every worker has warmed up."""

    def __init__(self, workers: int, recording: bool, tmp: Path) -> None:
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        env = {k: v for k, v in os.environ.items() if not k.startswith("ASRS_")}
        env.update(
            ASRS_RECORDINGS_DIR=str(tmp / f"rec-{workers}-{recording}"),
            ASRS_RECORDING_ENABLED=str(recording).lower(),
            ASRS_LOG_LEVEL="warning",
        )
        self.proc = subprocess.Popen(
            [
                sys.executable,
                __file__,
                "--serve",
                "--port",
                str(self.port),
                "--workers",
                str(workers),
            ],
            cwd=ROOT,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        deadline, ready = time.monotonic() + 180, 0
        while ready < 20:  # several answers in a row: every worker warm
            if time.monotonic() > deadline:
                self.stop()
                raise RuntimeError("server did not become ready")
            try:
                ok = httpx.get(self.base + "/ready", timeout=2).status_code == 200
            except httpx.HTTPError:
                ok = False
            ready = ready + 1 if ok else 0
            time.sleep(0.05 if ok else 0.2)

    def stop(self) -> None:
        stop(self.proc)


def wrk(wrk_bin: str, url: str, body_file: Path, connections: int, seconds: float) -> dict:
    """One wrk run (POST of the file's bytes): requests/s, p50 and p99 [ms]; errors raise."""
    script = body_file.with_suffix(".lua")
    script.write_text(
        f'local f = io.open("{body_file}", "rb")\nwrk.body = f:read("*a")\nf:close()\n'
        'wrk.method = "POST"\nwrk.headers["Content-Type"] = "application/json"\n'
    )
    out = subprocess.run(
        [
            wrk_bin,
            f"-t{min(2, connections)}",
            f"-c{connections}",
            f"-d{seconds:g}s",
            "--timeout",
            "60s",
            "--latency",
            "-s",
            str(script),
            url,
        ],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    bad = re.search(r"Non-2xx or 3xx responses: (\d+)|Socket errors: (.*)", out)
    if bad:
        raise RuntimeError(f"wrk on {url}: {bad.group(0)}")

    def ms(label: str) -> float:
        value, unit = re.search(rf"^\s+{label}\s+([\d.]+)(us|ms|s)\s*$", out, re.M).groups()
        return float(value) * {"us": 1e-3, "ms": 1.0, "s": 1e3}[unit]

    rps = float(re.search(r"Requests/sec:\s+([\d.]+)", out).group(1))
    if rps == 0.0:  # no answer within the run (32 scenes of 10,000 obstacles at once)
        return {"rps": 0.0, "p50": math.nan, "p99": math.nan}
    return {"rps": rps, "p50": ms("50%"), "p99": ms("99%")}


def settle(base: str, timeout: float = 120.0) -> None:
    """Wait until the server answers ``/health`` promptly again: after wrk stops, the requests
    it had in flight (32 scenes of 10,000 obstacles: seconds of work) still run."""
    deadline = time.monotonic() + timeout
    fast = 0
    with httpx.Client(timeout=timeout) as client:
        while fast < 3 and time.monotonic() < deadline:
            t0 = time.perf_counter()
            client.get(base + "/health")
            fast = fast + 1 if time.perf_counter() - t0 < 0.02 else 0
            time.sleep(0.05)


def measure(
    wrk_bin: str, server: Server, tmp: Path, connections: int, rounds: int, seconds: float
) -> dict[str, list[dict]]:
    """Rounds over every case (the start rotated each round); per case, one run per round,
    each with its ratio to the echo route's run of the same round."""
    files = {}
    for case in CASES:
        files[case.label] = tmp / f"{case.slug}.json"
        files[case.label].write_text(json.dumps(case.body))
    for case in CASES:  # warm-up, untimed
        wrk(wrk_bin, server.base + case.path, files[case.label], 2, case.duration)
        settle(server.base)
    runs: dict[str, list[dict]] = {case.label: [] for case in CASES}
    for r in range(rounds):
        order = CASES[r % len(CASES) :] + CASES[: r % len(CASES)]
        this = {}
        for case in order:
            d = seconds * case.duration
            this[case.label] = wrk(
                wrk_bin, server.base + case.path, files[case.label], connections, d
            )
            settle(server.base)
        echo = this[CASES[0].label]["rps"]
        for label, run in this.items():
            runs[label].append({**run, "ratio": run["rps"] / echo})
    return runs


def _median(values: list[float]) -> float:
    kept = [v for v in values if not math.isnan(v)]  # runs that had no answer have no latency
    return statistics.median(kept) if kept else math.nan


def summary(runs: list[dict]) -> dict[str, float]:
    med = {k: _median([run[k] for run in runs]) for k in ("rps", "p50", "p99", "ratio")}
    med["lo"] = min(run["ratio"] for run in runs)
    med["hi"] = max(run["ratio"] for run in runs)
    return med


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--serve", action="store_true")
    parser.add_argument("--port", type=int)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="one server, fewer rounds")
    args = parser.parse_args()
    if args.serve:
        sys.exit(serve(args.port, args.workers))
    wrk_bin = ensure_wrk()
    rounds, seconds = (2, 1.0) if args.quick else (3, 2.0)
    configs = [(1, False)] if args.quick else [(1, False), (2, False), (1, True), (2, True)]
    table: dict[tuple[int, bool, int], dict[str, dict]] = {}
    loads: dict[tuple[int, bool, int], tuple[float, float]] = {}
    with tempfile.TemporaryDirectory(prefix="bench-http-") as name:
        tmp = Path(name)
        for workers, recording in configs:
            print(f"{workers} worker(s), recording {recording}", file=sys.stderr, flush=True)
            server = Server(workers, recording, tmp)
            try:
                if (workers, recording) == (1, False):
                    profile = scene_profile(server.base)
                for connections in (1, 32):
                    before = os.getloadavg()[0]
                    runs = measure(wrk_bin, server, tmp, connections, rounds, seconds)
                    table[workers, recording, connections] = {
                        k: summary(v) for k, v in runs.items()
                    }
                    loads[workers, recording, connections] = (before, os.getloadavg()[0])
            finally:
                server.stop()
    report(table, loads, profile, rounds, seconds)


def report(table, loads, profile, rounds: int, seconds: float) -> None:
    print("## HTTP: every endpoint against an echo route of the same server\n")
    print(
        "`python -m service.serve --workers N` on loopback, its app plus a bench-only `POST "
        "/echo` (answers the request's bytes); wrk (1 thread at 1 connection, else 2) on the "
        f"same 2 cores. {rounds} rounds of {seconds:g} s runs (10,000-obstacle scenes "
        f"{seconds * CASES[-2].duration:g} s) through every row in turn; **ratio** = the row's "
        "req/s over the echo route's in the same round (median, and [min-max] over the "
        "rounds: the noise). p50/p99 are wrk's, medians over the rounds. The machine is "
        "shared: each heading gives its load average (1 min) before and after the runs.\n"
    )
    for (workers, recording, connections), rows in table.items():
        rec = "recording on" if recording else "recording off"
        load = "load {:.1f} → {:.1f}".format(*loads[workers, recording, connections])
        print(
            f"### {workers} worker{'s' * (workers > 1)}, {rec}, {connections} "
            f"connection{'s' * (connections > 1)} ({load})\n"
        )
        print("| endpoint | req/s | ratio to echo | p50 [ms] | p99 [ms] | p99/p50 |")
        print("|---|---|---|---|---|---|")
        for label, s in rows.items():
            print(
                f"| {label} | {s['rps']:.0f} | **{s['ratio']:.2f}** [{s['lo']:.2f}-"
                f"{s['hi']:.2f}] | {s['p50']:.2f} | {s['p99']:.2f} | "
                f"{s['p99'] / s['p50']:.1f} |"
            )
        print()
    targets(table, profile)


def targets(table, profile) -> None:
    print("### Targets\n")
    print("| target | 1 worker, recording off | 2 workers, recording off |")
    print("|---|---|---|")
    for label, want in TARGETS.items():
        got = [table[w, False, 32][label]["ratio"] for w in (1, 2) if (w, False, 32) in table]
        cells = " | ".join(f"{g:.2f}× ({'met' if g >= want else 'missed'})" for g in got)
        print(f"| {label}: ≥ {want}× echo req/s, 32 connections | {cells} |")
    print(
        "\np99 ≤ 3× p50 at 32 connections, every small request. The echo route, which does "
        "nothing, is the control: its tail is the server's and the machine's.\n"
    )
    print("| server, 32 connections | echo p99/p50 | worst small request, p99/p50 | |")
    print("|---|---|---|---|")
    for (workers, recording, connections), rows in table.items():
        if connections == 32:
            worst = max((s["p99"] / s["p50"], label) for label, s in rows.items() if label in SMALL)
            echo = rows[CASES[0].label]
            print(
                f"| {workers} worker(s), recording {'on' if recording else 'off'} | "
                f"{echo['p99'] / echo['p50']:.1f} | {worst[0]:.1f} ({worst[1]}) | "
                f"{'met' if worst[0] <= 3 else 'missed'} |"
            )
    big = table[1, False, 1]["distance, 10,000 obstacles"]["p50"]
    share = profile["mapping"] / big
    inproc = sum(ms for stage, ms in profile["stages"].items() if profile["counted"](stage))
    print("\n| 10,000-obstacle scene, 1 worker, recording off | measured | |")
    print("|---|---|---|")
    print(
        f"| over HTTP ≤ 250 ms (wrk p50, 1 connection), every result exact | {big:.0f} ms; "
        f"{profile['exact']} | {'met' if big <= 250 and profile['all_exact'] else 'missed'} |"
    )
    print(
        f"| mapping (request and response) ≤ 20 % of that request | {profile['mapping']:.1f} "
        f"ms = {100 * share:.0f} % of the HTTP p50; {100 * profile['mapping'] / inproc:.0f} % "
        f"of the in-process stages' sum ({inproc:.0f} ms) | {'met' if share <= 0.2 else 'missed'} |"
    )
    print(
        "\nWhere a 10,000-obstacle request goes, in-process (medians of repeated runs, the "
        "collector configured as the service's lifespan configures it; rows marked *before* "
        "or *alternative* are for comparison, not part of the request):\n"
    )
    print("| stage | time [ms] |")
    print("|---|---|")
    for stage, ms in profile["stages"].items():
        print(f"| {stage} | {ms:.1f} |")
    print()


if __name__ == "__main__":
    main()
