"""Recording on vs off: request latency, sustained recordings per second, a 2,000-request burst.

Two uvicorn servers (one worker each) run side by side on loopback, identical except for
``ASRS_RECORDING_ENABLED``. The load generator runs in this process: a minimal HTTP/1.1
keep-alive client on asyncio streams (:class:`RawClient`, what wrk does: pre-encoded requests,
responses read by ``Content-Length``), which costs about a fifth of the CPU per request of an
httpx client. On a 2-core machine that matters twice: the generator's CPU is taken from the
server and the writers, and its own latency is added to both sides of the ratio, which hides
what the recording adds. The httpx client's view of the latency is reported too.

1. **Latency at a load the writers keep up with**: open-loop ``POST /plan`` at a fixed rate,
   rounds alternating between the two servers (the recording server's backlog is drained
   before each of its rounds ends); p50 and p90 from the scheduled send time, and their ratio;
   then the same with httpx as the client.
2. **Sustained rate**: open-loop load at increasing rates on the recording server; the
   sustained rate is the highest at which the writers keep up (recordings written per second
   equal to the rate, the backlog does not grow). Then closed-loop load at full speed on both
   servers: HTTP throughput on vs off, and what the writers manage while the HTTP side takes
   all the CPU it can.
3. **Burst**: 2,000 requests at full speed; every acknowledged recording is then read back
   (footer found), and the time from the last response to an empty backlog is reported.

Prints a Markdown section (see bench/run.py). Takes about three minutes.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parent.parent
BODY = {  # a typical crane move: 2 axes, 101 samples (the default)
    "current_position": [0.0, 0.0],
    "target_position": [44.0, 17.0],
    "max_velocity": [4.0, 1.0],
    "max_acceleration": 0.5,
    "synchronization": "time",
}
PAYLOAD = json.dumps(BODY).encode()
RATE = 50.0  # [req/s] open-loop rate of part 1
ROUNDS = 10  # alternating rounds per server: short ones follow the host's drifting speed
ROUND_SECONDS = 2.5
HTTPX_ROUNDS = 4
STEPS = (60.0, 90.0, 120.0, 150.0, 180.0)  # [req/s] offered rates of part 2
STEP_SECONDS = 6.0
SUSTAIN_SECONDS = 6.0
CONCURRENCY = 16
BURST = 2000
TARGET_RATIO = 1.10
TARGET_RATE = 100.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(recording: bool, recordings_dir: Path) -> tuple[subprocess.Popen, str]:
    port = free_port()
    env = {
        **os.environ,
        "ASRS_RECORDINGS_DIR": str(recordings_dir),
        "ASRS_RECORDING_ENABLED": "true" if recording else "false",
        "ASRS_WARMUP": "false",
    }
    env.pop("ASRS_API_KEY", None)
    proc = subprocess.Popen(
        [sys.executable, "-m", "uvicorn", "--factory", "service.app:create_app",
         "--host", "127.0.0.1", "--port", str(port), "--log-level", "warning"],
        cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"{base}/health", timeout=1).status_code == 200:
                return proc, base
        except httpx.HTTPError:
            time.sleep(0.1)
    proc.kill()
    raise RuntimeError("server did not start")


_POLL = httpx.Client(timeout=10)


def metric(base: str, name: str) -> float:
    total = 0.0
    for line in _POLL.get(f"{base}/metrics").text.splitlines():
        if line.startswith(name + "{") or line.startswith(name + " "):
            total += float(line.rsplit(" ", 1)[1])
    return total


def wait_drained(base: str, timeout: float = 120.0) -> float:
    """Seconds until the recording backlog is empty (polled 5 times a second, so that the
    polling itself costs the writer next to nothing)."""
    started = time.perf_counter()
    while time.perf_counter() - started < timeout:
        if metric(base, "asrs_recording_backlog") == 0:
            return time.perf_counter() - started
        time.sleep(0.2)
    raise RuntimeError("backlog did not drain")


class RawClient:
    """Keep-alive HTTP/1.1 ``POST /plan`` over asyncio streams: one pre-encoded request,
    responses read by ``Content-Length`` (the service always sends it). A pool of connections,
    opened as needed and reused, at most ``connections`` (as httpx's pool): should the server
    stall, requests queue here instead of opening a connection each."""

    def __init__(self, base: str, connections: int = 64) -> None:
        hostport = base.split("//", 1)[1]
        self.host, port = hostport.rsplit(":", 1)
        self.port = int(port)
        self.request = (
            f"POST /plan HTTP/1.1\r\nHost: {hostport}\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(PAYLOAD)}\r\n\r\n"
        ).encode() + PAYLOAD
        self.idle: list[tuple[asyncio.StreamReader, asyncio.StreamWriter]] = []
        self.opened: list[asyncio.StreamWriter] = []
        self.slots = asyncio.Semaphore(connections)

    async def post(self) -> tuple[int, bytes]:
        async with self.slots:
            return await self._post()

    async def _post(self) -> tuple[int, bytes]:
        reused = bool(self.idle)
        if reused:
            reader, writer = self.idle.pop()
        else:
            reader, writer = await asyncio.open_connection(self.host, self.port)
            self.opened.append(writer)
        writer.write(self.request)
        try:
            head = await reader.readuntil(b"\r\n\r\n")
        except (asyncio.IncompleteReadError, ConnectionError):
            if not reused:
                raise
            writer.close()  # the server closed it while idle (keep-alive timeout): anew
            return await self._post()
        status = int(head[9:12])
        at = head.lower().index(b"content-length:") + 15
        body = await reader.readexactly(int(head[at : head.index(b"\r\n", at)]))
        self.idle.append((reader, writer))
        return status, body

    async def close(self) -> None:
        for writer in self.opened:
            writer.close()
        for writer in self.opened:
            with contextlib.suppress(OSError):
                await writer.wait_closed()


class HttpxClient:
    """The same requests through an httpx async client (a typical Python client)."""

    def __init__(self, base: str, connections: int = 64) -> None:
        limits = httpx.Limits(max_connections=connections)
        self.client = httpx.AsyncClient(base_url=base, limits=limits, timeout=60)

    async def post(self) -> tuple[int, bytes]:
        r = await self.client.post("/plan", json=BODY)
        return r.status_code, r.content

    async def close(self) -> None:
        await self.client.aclose()


async def open_loop(base: str, rate: float, seconds: float, client=RawClient) -> list[float]:
    """Requests at a fixed rate; latency [s] from each request's scheduled time."""
    latencies: list[float] = []
    c = client(base)
    try:
        start = time.perf_counter() + 0.05

        async def one(at: float) -> None:
            await asyncio.sleep(max(0.0, at - time.perf_counter()))
            status, body = await c.post()
            assert status == 200, body[:500]
            latencies.append(time.perf_counter() - at)

        await asyncio.gather(*(one(start + k / rate) for k in range(int(rate * seconds))))
    finally:
        await c.close()
    return latencies


async def closed_loop(base: str, concurrency: int, *, seconds=None, count=None):
    """Full-speed load; returns (recording states, recording ids, elapsed [s])."""
    states: list[str] = []
    ids: list[str] = []
    c = RawClient(base)
    try:
        started = time.perf_counter()
        todo = iter(range(count)) if count is not None else None

        async def worker() -> None:
            while True:
                if todo is not None and next(todo, None) is None:
                    return
                if seconds is not None and time.perf_counter() - started >= seconds:
                    return
                status, body = await c.post()
                assert status == 200, body[:500]
                out = json.loads(body)
                states.append(out["recording"])
                if out["recording_id"]:
                    ids.append(out["recording_id"])

        await asyncio.gather(*(worker() for _ in range(concurrency)))
        elapsed = time.perf_counter() - started
    finally:
        await c.close()
    return states, ids, elapsed


def alternate(on_base: str, off_base: str, rounds: int, client) -> tuple[list, list, list]:
    """Open-loop rounds, recording server then the other, ``rounds`` times: latencies of
    each, and the p50 ratio of each pair of rounds."""
    lat_on: list[float] = []
    lat_off: list[float] = []
    ratios: list[float] = []
    for _ in range(rounds):
        on_round = asyncio.run(open_loop(on_base, RATE, ROUND_SECONDS, client))
        wait_drained(on_base)
        off_round = asyncio.run(open_loop(off_base, RATE, ROUND_SECONDS, client))
        ratios.append(statistics.median(on_round) / statistics.median(off_round))
        lat_on += on_round
        lat_off += off_round
    return lat_on, lat_off, ratios


def pct(values: list[float], q: float) -> float:
    return statistics.quantiles(values, n=100, method="inclusive")[int(q) - 1]


def main() -> None:
    sys.path.insert(0, str(ROOT))
    tmp = Path(tempfile.mkdtemp(prefix="bench-recording-"))
    on, on_base = start_server(True, tmp / "on")
    off, off_base = start_server(False, tmp / "off")
    try:
        for base in (on_base, off_base):  # warm-up: imports, blueprints, connection pools
            asyncio.run(closed_loop(base, 4, count=200))
        wait_drained(on_base)

        # 1. latency, alternating rounds (round_ratios: the noise, in view)
        lat_on, lat_off, round_ratios = alternate(on_base, off_base, ROUNDS, RawClient)
        p50_on, p50_off = statistics.median(lat_on), statistics.median(lat_off)
        p90_on, p90_off = pct(lat_on, 90), pct(lat_off, 90)
        hx_on, hx_off, hx_ratios = alternate(on_base, off_base, HTTPX_ROUNDS, HttpxClient)
        hx50_on, hx50_off = statistics.median(hx_on), statistics.median(hx_off)

        # 2. sustained: offered rates; the writers keep up when written/s ~ rate
        steps = []
        for rate in STEPS:
            wait_drained(on_base)
            w0 = metric(on_base, "asrs_recordings_written_total")
            t0 = time.perf_counter()
            asyncio.run(open_loop(on_base, rate, STEP_SECONDS))
            elapsed = time.perf_counter() - t0
            written = metric(on_base, "asrs_recordings_written_total") - w0
            backlog = metric(on_base, "asrs_recording_backlog")
            steps.append((rate, written / elapsed, backlog, int(rate * STEP_SECONDS)))
        kept_up = [r for r, _, backlog, n in steps if backlog <= 0.05 * n]
        sustained = max(kept_up) if kept_up else 0.0
        wait_drained(on_base)
        w0 = metric(on_base, "asrs_recordings_written_total")
        states_on, _, el_on = asyncio.run(
            closed_loop(on_base, CONCURRENCY, seconds=SUSTAIN_SECONDS)
        )
        w1 = metric(on_base, "asrs_recordings_written_total")
        backlog_end = metric(on_base, "asrs_recording_backlog")
        written_rate = (w1 - w0) / el_on
        http_on = len(states_on) / el_on
        drain_sustain = wait_drained(on_base)
        drain_rate = backlog_end / drain_sustain if drain_sustain > 0 else float("nan")
        states_off, _, el_off = asyncio.run(
            closed_loop(off_base, CONCURRENCY, seconds=SUSTAIN_SECONDS)
        )
        http_off = len(states_off) / el_off

        # 3. burst
        dropped0 = metric(on_base, "asrs_recordings_dropped_total")
        failed0 = metric(on_base, "asrs_recordings_failed_total")
        states, ids, el_burst = asyncio.run(closed_loop(on_base, 32, count=BURST))
        backlog_burst = metric(on_base, "asrs_recording_backlog")
        drain = wait_drained(on_base)
        dropped = metric(on_base, "asrs_recordings_dropped_total") - dropped0
        failed = metric(on_base, "asrs_recordings_failed_total") - failed0
        from rerun.chunk import RrdReader

        complete = 0
        for rid in ids:
            (path,) = (tmp / "on").glob(f"*/{rid}.rrd")
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                RrdReader(path).recordings()
            complete += not any("no footer" in str(w.message) for w in caught)
    finally:
        for proc in (on, off):
            proc.terminate()
            proc.wait(60)

    ratio = p50_on / p50_off
    added = (p50_on - p50_off) * 1e3
    kept = states.count("kept")
    print("## Recording: overhead on the request path, writer throughput, burst\n")
    print(
        "Two uvicorn servers (1 worker each), identical but for `ASRS_RECORDING_ENABLED`, on "
        "loopback, the recording one with its default 2 writer processes "
        "(`ASRS_RECORDING_WRITERS`); `POST /plan` with 2 axes and 101 samples. The load "
        "generator, in the same machine, is a minimal keep-alive HTTP/1.1 client on asyncio "
        "streams (like wrk: pre-encoded requests), so that its own CPU and latency take as "
        "little as possible from the comparison; an httpx client's view is the third row. "
        "Machine noise: the figures that matter are the ratios, measured side by side in this "
        "run (the load generator shares the 2 cores).\n"
    )
    print("| measure | recording on | recording off | ratio on/off | target |")
    print("|---|---|---|---|---|")
    print(
        f"| p50 latency at {RATE:.0f} req/s open loop ({len(lat_on)} + {len(lat_off)} requests, "
        f"{ROUNDS} alternating rounds) | {p50_on * 1e3:.2f} ms | {p50_off * 1e3:.2f} ms "
        f"| **{ratio:.2f}** ({added:+.2f} ms) | ≤ {TARGET_RATIO:.2f} |"
    )
    print(
        f"| p50 ratio of each round alone (min, median, max) | | "
        f"| {min(round_ratios):.2f}, {statistics.median(round_ratios):.2f}, "
        f"{max(round_ratios):.2f} | |"
    )
    print(
        f"| p90 latency, same runs | {p90_on * 1e3:.2f} ms | {p90_off * 1e3:.2f} ms "
        f"| {p90_on / p90_off:.2f} | |"
    )
    print(
        f"| p50 latency with an httpx async client as the load generator ({len(hx_on)} + "
        f"{len(hx_off)} requests, {HTTPX_ROUNDS} alternating rounds; rounds "
        f"{min(hx_ratios):.2f} to {max(hx_ratios):.2f}) | {hx50_on * 1e3:.2f} ms "
        f"| {hx50_off * 1e3:.2f} ms | {hx50_on / hx50_off:.2f} | |"
    )
    print(
        f"| HTTP throughput at full speed, {CONCURRENCY} concurrent, {SUSTAIN_SECONDS:.0f} s "
        f"| {http_on:.0f} req/s | {http_off:.0f} req/s | {http_on / http_off:.2f} | |"
    )
    print(
        f"| sustained recordings per second (highest offered rate the writers kept up with, "
        f"of {', '.join(f'{r:.0f}' for r in STEPS)} req/s) | **{sustained:.0f} /s** | | "
        f"| ≥ {TARGET_RATE:.0f} /s |"
    )
    print()
    print("Offered rate steps (recording server, open loop, each after an empty backlog):\n")
    print("| offered [req/s] | recordings written [/s] | backlog at the end of the step |")
    print("|---|---|---|")
    for rate, written, backlog, n in steps:
        print(f"| {rate:.0f} | {written:.0f} | {backlog:.0f} of {n} |")
    print()
    print(
        f"At full HTTP speed the writers wrote {written_rate:.0f} recordings/s while the server "
        f"answered {http_on:.0f} req/s (they share 2 cores with the load generator); the "
        f"{backlog_end:.0f} entries left (spooled, durable) drained in {drain_sustain:.1f} s "
        f"({drain_rate:.0f} /s with the HTTP side idle).\n"
    )
    print(
        f"Burst of {BURST} requests at full speed (32 concurrent): answered in {el_burst:.1f} s "
        f"({BURST / el_burst:.0f} req/s); {kept} kept, {dropped:.0f} dropped, {failed:.0f} failed; "
        f"backlog at the last response {backlog_burst:.0f}, drained {drain:.1f} s later; "
        f"{complete} of {len(ids)} acknowledged recordings read back complete (footer found), "
        f"**{len(ids) - complete} lost**.\n"
    )


if __name__ == "__main__":
    main()
