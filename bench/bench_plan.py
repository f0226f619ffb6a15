"""/plan: profile evaluation speed, and the route's end-to-end time against JSON encoding alone.

1. ``core.motion.trapezoid.evaluate`` (numpy, branchless) on 10^6 sample-axis values, against a
   plain Python loop over the same formulas on the same times, in this process.
2. ``POST /plan`` for 2 axes x 10,000 samples on a real uvicorn server over loopback (recording
   off, then on), against encoding the same response body alone with the serializer FastAPI
   uses (pydantic's ``dump_json``), measured in the same run.

Prints a Markdown section (see bench/run.py).
"""

from __future__ import annotations

import http.client
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from pydantic import TypeAdapter

from core.motion import plan_trapezoid
from core.motion import trapezoid as tz
from schemas.plan import PlanResponse
from service.deps import encode_result
from service.routes.plan import _payload

ROOT = Path(__file__).resolve().parent.parent
TARGET_NS = 50.0
TARGET_RATIO = 1.5
BODY = {
    "current_position": [0.0, 0.0],
    "target_position": [44.0, 17.0],
    "max_velocity": [4.0, 1.0],
    "max_acceleration": 0.5,
    "synchronization": "time",
    "samples": 10_000,
}


def best_of(fn, repeats: int) -> tuple[float, float]:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times)


def python_loop(current, target, duration, n, times):
    """The same formulas as ``tz.evaluate``, one sample-axis at a time, in plain Python."""
    out_p, out_v, out_a = [], [], []
    for c, g, tf, nn in zip(current, target, duration, n, strict=True):
        d = g - c
        a = nn * nn / (nn - 1.0) * d / (tf * tf) if d != 0.0 else 0.0
        t1 = tf / nn
        t2 = tf - t1
        p_row, v_row, a_row = [], [], []
        for t in times:
            tc = min(t, tf)
            u = min(tc, t1)
            left = tf - tc
            w = max(t1 - left, 0.0)
            v_row.append(a * min(u, left) + 0.0)
            p_row.append(
                g if t >= tf else c + a * (0.5 * u * u + t1 * max(tc - t1, 0.0) - 0.5 * w * w)
            )
            a_row.append(a * ((t < t1) - (t2 <= t <= tf)) + 0.0)
        out_p.append(p_row)
        out_v.append(v_row)
        out_a.append(a_row)
    return out_p, out_v, out_a


def bench_evaluation() -> list[str]:
    rows = []
    total = 1_000_000
    for axes in (1, 2, 6):
        k = total // axes
        rng = np.random.default_rng(axes)
        current = rng.uniform(-10, 10, axes)
        target = current + rng.uniform(-20, 20, axes)
        duration = rng.uniform(5, 10, axes)
        n = rng.uniform(2, 10, axes)
        times = np.linspace(0.0, 10.0, k)
        values = axes * k
        t_np, _ = best_of(lambda: tz.evaluate(current, target, duration, n, times), 7)  # noqa: B023
        tl = times.tolist()
        args = (current.tolist(), target.tolist(), duration.tolist(), n.tolist(), tl)
        t0 = time.perf_counter()
        ref = python_loop(*args)
        t_py = time.perf_counter() - t0
        # same formulas, same answers
        got = tz.evaluate(current, target, duration, n, times)
        for mine, theirs in zip(got, ref, strict=True):
            np.testing.assert_allclose(mine, np.asarray(theirs), rtol=1e-12, atol=1e-12)
        ns_np = t_np / values * 1e9
        ns_py = t_py / values * 1e9
        rows.append(
            f"| {axes} x {k:,} | {ns_np:.1f} ns | {ns_py:.0f} ns | {t_py / t_np:,.0f}× | "
            f"{'yes' if ns_np <= TARGET_NS else 'NO'} |"
        )
    return rows


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(recording: bool, recordings_dir: str) -> tuple[subprocess.Popen, int]:
    port = free_port()
    env = {
        **os.environ,
        "ASRS_RECORDING_ENABLED": "true" if recording else "false",
        "ASRS_RECORDINGS_DIR": recordings_dir,
        "ASRS_WARMUP": "false",
    }
    proc = subprocess.Popen(
        [sys.executable, "-m", "uvicorn", "--factory", "service.app:create_app",
         "--host", "127.0.0.1", "--port", str(port), "--log-level", "warning"],
        cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    return _wait_ready(proc, port, "GET", "/health")


def _wait_ready(proc: subprocess.Popen, port: int, method: str, path: str):
    """``(proc, port)`` once ``method path`` answers 200 (within 60 s)."""
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=2)
            conn.request(method, path, body=b"{}" if method == "POST" else None)
            if conn.getresponse().status == 200:
                conn.close()
                return proc, port
        except OSError:
            time.sleep(0.2)
    proc.kill()
    raise RuntimeError(f"server on port {port} did not start")


REFERENCE_APP = """
import json
from fastapi import FastAPI, Request, Response
from pydantic import TypeAdapter
from core.motion import plan_trapezoid
from schemas.plan import PlanResponse
from service.deps import encode_result
from service.routes.plan import _payload

BODY = json.loads({body!r})
ADAPTER = TypeAdapter(PlanResponse)
MODEL = ADAPTER.validate_json(encode_result(_payload(plan_trapezoid(**BODY))))
app = FastAPI()


@app.post("/plan")
async def plan(request: Request) -> Response:
    await request.body()
    return Response(ADAPTER.dump_json(MODEL), media_type="application/json")
"""


def start_reference(body: bytes, tmp: str) -> tuple[subprocess.Popen, int]:
    """A server that only encodes the same response body (pydantic) and sends it."""
    Path(tmp, "plan_reference.py").write_text(REFERENCE_APP.format(body=body.decode()))
    port = free_port()
    env = {**os.environ, "PYTHONPATH": f"{tmp}{os.pathsep}{ROOT}"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "uvicorn", "plan_reference:app", "--host", "127.0.0.1",
         "--port", str(port), "--log-level", "warning"],
        cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    return _wait_ready(proc, port, "POST", "/plan")


def end_to_end(port: int, body: bytes, repeats: int) -> tuple[float, float, bytes]:
    """Median and best wall time of POST /plan until the last byte of the response is read."""
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    headers = {"content-type": "application/json"}
    data = b""
    times = []
    for i in range(repeats + 20):
        t0 = time.perf_counter()
        conn.request("POST", "/plan", body=body, headers=headers)
        resp = conn.getresponse()
        data = resp.read()
        took = time.perf_counter() - t0
        assert resp.status == 200, data[:300]
        if i >= 20:  # warm-up
            times.append(took)
    conn.close()
    return statistics.median(times), min(times), data


def bench_route() -> tuple[list[str], list[str]]:
    body = json.dumps(BODY).encode()
    adapter = TypeAdapter(PlanResponse)
    stages = []
    plan = plan_trapezoid(**BODY)
    payload = _payload(plan)
    t_plan = best_of(lambda: plan_trapezoid(**BODY), 50)[1]
    t_payload = best_of(lambda: _payload(plan), 50)[1]
    t_route_encode = best_of(lambda: encode_result(payload), 50)[1]
    model = adapter.validate_json(encode_result(payload))
    t_encode = best_of(lambda: adapter.dump_json(model), 50)[1]
    t_json = best_of(lambda: json.dumps(model.model_dump(mode="json")), 5)[1]
    stages.append(f"| plan (core: timing + sampling) | {t_plan * 1e3:.2f} ms |")
    stages.append(f"| response mapping from the arrays (no copy) | {t_payload * 1e3:.2f} ms |")
    stages.append(f"| encode it once, orjson from float64 arrays (the route's encoder) | "
                  f"{t_route_encode * 1e3:.2f} ms |")  # fmt: skip
    stages.append(f"| encode the same body, pydantic `dump_json` (FastAPI's default) | "
                  f"{t_encode * 1e3:.2f} ms |")  # fmt: skip
    stages.append(f"| encode the same body, stdlib `json.dumps` (for scale) | "
                  f"{t_json * 1e3:.2f} ms |")  # fmt: skip

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        proc, port = start_reference(body, tmp)
        try:
            ref_med, ref_best, ref_data = end_to_end(port, body, 200)
        finally:
            proc.terminate()
            proc.wait(timeout=30)
        rows.append(
            f"| reference: encode the same body (pydantic) and send it | {ref_med * 1e3:.2f} ms "
            f"(best {ref_best * 1e3:.2f}) | {len(ref_data) / 1e3:.0f} kB | 1.00× | |"
        )
        for recording in (False, True):
            proc, port = start_server(recording, tmp)
            try:
                med, best, data = end_to_end(port, body, 200)
            finally:
                proc.terminate()
                proc.wait(timeout=30)
            label = "on" if recording else "off"
            rows.append(
                f"| POST /plan, recording {label} | {med * 1e3:.2f} ms (best {best * 1e3:.2f}) | "
                f"{len(data) / 1e3:.0f} kB | {med / ref_med:.2f}× | {_verdict(med / ref_med)} |"
            )
    return stages, rows


def _verdict(ratio: float) -> str:
    return "(meets ≤ 1.5)" if ratio <= TARGET_RATIO else "(misses ≤ 1.5)"


def main() -> None:
    print("## /plan: profile evaluation and end-to-end route time\n")
    print(
        "Figures are medians or best-of runs on a shared 2-core machine, so expect noise of "
        "±10-20 %; each ratio compares two things measured in this same run.\n"
    )
    print("### Evaluation of the n-period profile (position, velocity, acceleration)\n")
    print(
        f"10^6 sample-axis values per row; target ≤ {TARGET_NS:.0f} ns per sample-axis for the "
        "numpy path. The reference is a plain Python loop over the same formulas on the same "
        "times (and gives the same numbers, checked to 1e-12).\n"
    )
    print("| axes x samples | numpy | Python loop | speed-up | ≤ 50 ns |")
    print("|---|---|---|---|---|")
    for row in bench_evaluation():
        print(row)
    stages, rows = bench_route()
    print("\n### POST /plan, 2 axes x 10,000 samples, against encoding the same body alone\n")
    print(
        "Real uvicorn servers (one worker each) on loopback, stdlib `http.client` with a "
        "kept-alive connection; end-to-end = request sent until the last response byte is read "
        "(median of 200 after 20 warm-up requests). The reference is a FastAPI server that, "
        "for the same request, only encodes the same response body (pydantic's "
        "`TypeAdapter(PlanResponse).dump_json`, what FastAPI does for a response model) and "
        f"sends it. Target: POST /plan ≤ {TARGET_RATIO}× the reference, measured in this run.\n"
    )
    print("| server | end-to-end | body | ratio to the reference | target |")
    print("|---|---|---|---|---|")
    for row in rows:
        print(row)
    print("\nWhere the time goes, in-process (medians):\n")
    print("| stage | time |")
    print("|---|---|")
    for row in stages:
        print(row)
    print(
        "\nThe trajectory math (first stage) is a small share of the end-to-end time; the rest "
        "is encoding (once: the same bytes go to the client and to the recording spool) and the "
        "HTTP transfer of the body. With recording on, the request also waits for the spool "
        "append of those bytes to be fsynced (SPEC §9)."
    )


if __name__ == "__main__":
    main()
