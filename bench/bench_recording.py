"""Recording on vs off: saturation, render throughput, latency, and two replicas on PostgreSQL.

Services run as ``make serve`` runs them (``python -m service.serve``), on loopback, identical
but for ``ASRS_RECORDING_ENABLED``; the load generator is wrk (Debian's package: a C client that
costs the 2 cores far less than the server it measures), and, for latency at a fixed rate, a
minimal keep-alive HTTP/1.1 client on asyncio streams (:class:`RawClient`, open loop).

1. **Saturation** (the embedded store, 2 uvicorn workers, 2 render workers): wrk with 64
   connections for 30 s on ``POST /cycle-time`` and on ``POST /plan`` (2 axes, 101 samples),
   recording on, then off: requests/s and their ratio; none may be dropped. The render
   workers run at a lower priority, so the backlog grows in the store during the run.
2. **Render throughput**: then the service is idle and the render workers draw that backlog:
   renders per second (both workers, and per worker) and the CPU time per render, read from the
   workers' own CPU clocks.
3. **Latency** at a load the render workers keep up with: open-loop ``POST /plan`` at a fixed
   rate, rounds alternating between the two services; p50 and p90, and their ratio.
4. **PostgreSQL**: two replicas (one uvicorn worker and one render worker each) on one database
   (a throwaway server started from the machine's binaries), wrk on both at once (32
   connections each), recording on vs off; then the backlog's drain.

Prints a Markdown section (see bench/run.py). Takes about fifteen minutes on 2 cores (the
backlogs of the recording-on runs drain at the render workers' rate).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import re
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
CYCLE = {"rack": {"length": 100.0, "height": 30.0},
         "max_velocity": {"horizontal": 3.0, "vertical": 1.0}}  # fmt: skip
PLAN = {  # a typical crane move: 2 axes, 101 samples (the default)
    "current_position": [0.0, 0.0],
    "target_position": [44.0, 17.0],
    "max_velocity": [4.0, 1.0],
    "max_acceleration": 0.5,
    "synchronization": "time",
}
SATURATION_SECONDS = 30
CONNECTIONS = 64
WORKERS = 2
RATE = 100.0  # [req/s] open-loop rate of part 3
ROUNDS = 10
ROUND_SECONDS = 2.5
TARGETS = {"saturation": 0.7, "renders": 400.0, "p50": 1.05, "render_ms": 3.0}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stop(proc: subprocess.Popen) -> float:
    """SIGTERM to a service started in its own process group (SIGKILL to the group after a
    minute); the seconds it took to exit."""
    started = time.perf_counter()
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(10)
    return time.perf_counter() - started


def ensure_wrk() -> str:
    found = shutil.which("wrk")
    if found is None and os.geteuid() == 0:
        subprocess.run(["apt-get", "install", "-y", "-q", "wrk"], check=True,
                       capture_output=True)  # fmt: skip
        found = shutil.which("wrk")
    if found is None:
        raise SystemExit("bench_recording needs wrk (Debian package 'wrk')")
    return found


class Service:
    """``python -m service.serve`` with these settings, on a free port; its log (warnings and
    uvicorn's own lines) in a file, printed should the bench fail (:data:`LOGS`)."""

    def __init__(self, **env: str) -> None:
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        full = {k: v for k, v in os.environ.items() if not k.startswith("ASRS_")}
        full.update(ASRS_WARMUP="false", PORT=str(self.port), ASRS_LOG_LEVEL="warning", **env)
        log = Path(tempfile.mkstemp(prefix=f"bench-service-{self.port}-", suffix=".log")[1])
        LOGS.append(log)
        with log.open("wb") as out:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "service.serve"], cwd=ROOT, env=full,
                stdout=out, stderr=subprocess.STDOUT, start_new_session=True,
            )  # fmt: skip
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            with contextlib.suppress(httpx.HTTPError):
                if httpx.get(self.base + "/health", timeout=1).status_code == 200:
                    return
            time.sleep(0.1)
        raise RuntimeError("service did not start")

    def render_workers(self) -> list[int]:
        """Pids of the render workers this service started."""
        pids = []
        for entry in Path("/proc").iterdir():
            if not entry.name.isdigit():
                continue
            with contextlib.suppress(OSError):
                cmd = (entry / "cmdline").read_bytes()
                ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
                if b"service.recording.worker" in cmd and ppid == self.proc.pid:
                    pids.append(int(entry.name))
        return pids

    def stop(self) -> None:
        stop(self.proc)


def cpu_seconds(pids: list[int]) -> float:
    """User + system CPU time of these processes [s]."""
    tick = os.sysconf("SC_CLK_TCK")
    total = 0.0
    for pid in pids:
        with contextlib.suppress(OSError):
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / tick
    return total


_POLL = httpx.Client(timeout=30)


def metric(base: str, name: str) -> float:
    total = 0.0
    for line in _POLL.get(f"{base}/metrics").text.splitlines():
        if line.startswith(name + "{") or line.startswith(name + " "):
            total += float(line.rsplit(" ", 1)[1])
    return total


def wait_drained(base: str, timeout: float = 900.0) -> float:
    """Seconds until no row is pending (polled 5 times a second)."""
    started = time.perf_counter()
    while time.perf_counter() - started < timeout:
        if metric(base, "asrs_recording_backlog") == 0:
            return time.perf_counter() - started
        time.sleep(0.2)
    raise RuntimeError("backlog did not drain")


def wrk(wrk_bin: str, base: str, endpoint: str, body: dict, connections: int, seconds: float,
        script_dir: Path) -> dict[str, float]:  # fmt: skip
    """One wrk run: requests/s, p50 and p99 [ms], and non-2xx answers."""
    script = script_dir / f"{endpoint}.lua"
    script.write_text(
        'wrk.method = "POST"\nwrk.headers["Content-Type"] = "application/json"\n'
        f"wrk.body = {json.dumps(json.dumps(body))}\n"
    )
    out = subprocess.run(
        [wrk_bin, "-t2", f"-c{connections}", f"-d{seconds:.0f}s", "--latency", "-s", str(script),
         f"{base}/{endpoint}"],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip

    def ms(label: str) -> float:
        value, unit = re.search(rf"^\s+{label}\s+([\d.]+)(us|ms|s)\s*$", out, re.M).groups()
        return float(value) * {"us": 1e-3, "ms": 1.0, "s": 1e3}[unit]

    errors = re.search(r"Non-2xx or 3xx responses: (\d+)", out)
    return {
        "rps": float(re.search(r"Requests/sec:\s+([\d.]+)", out).group(1)),
        "p50": ms("50%"),
        "p99": ms("99%"),
        "errors": float(errors.group(1)) if errors else 0.0,
    }


class RawClient:
    """Keep-alive HTTP/1.1 ``POST /plan`` over asyncio streams: one pre-encoded request,
    responses read by ``Content-Length`` (the service always sends it). A pool of connections,
    opened as needed and reused, at most ``connections`` (as httpx's pool): should the server
    stall, requests queue here instead of opening a connection each."""

    def __init__(self, base: str, connections: int = 64) -> None:
        hostport = base.split("//", 1)[1]
        self.host, port = hostport.rsplit(":", 1)
        self.port = int(port)
        payload = json.dumps(PLAN).encode()
        self.request = (
            f"POST /plan HTTP/1.1\r\nHost: {hostport}\r\nContent-Type: application/json\r\n"
            f"Content-Length: {len(payload)}\r\n\r\n"
        ).encode() + payload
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


async def open_loop(base: str, rate: float, seconds: float) -> list[float]:
    """Requests at a fixed rate; latency [s] from each request's scheduled time."""
    latencies: list[float] = []
    c = RawClient(base)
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


def pct(values: list[float], q: float) -> float:
    return statistics.quantiles(values, n=100, method="inclusive")[int(q) - 1]


def saturation(wrk_bin: str, tmp: Path) -> tuple[list[str], dict]:
    """Parts 1 and 2 on the embedded store; Markdown rows and the figures."""
    rows, figures = [], {}
    for endpoint, body in (("cycle-time", CYCLE), ("plan", PLAN)):
        result = {}
        for recording in (True, False):
            service = Service(
                ASRS_RECORDINGS_DIR=str(tmp / f"{endpoint}-{recording}"),
                ASRS_RECORDING_ENABLED=str(recording).lower(),
                ASRS_WORKERS=str(WORKERS),
            )
            try:
                wrk(wrk_bin, service.base, endpoint, body, 8, 2, tmp)  # warm-up
                if recording:
                    wait_drained(service.base)
                dropped0 = metric(service.base, "asrs_recordings_dropped_total")
                run = wrk(wrk_bin, service.base, endpoint, body, CONNECTIONS,
                          SATURATION_SECONDS, tmp)  # fmt: skip
                run["dropped"] = metric(service.base, "asrs_recordings_dropped_total") - dropped0
                if recording:
                    pids = service.render_workers()
                    backlog = metric(service.base, "asrs_recording_backlog")
                    written0 = metric(service.base, "asrs_recordings_written_total")
                    cpu0 = cpu_seconds(pids)
                    run["drain"] = wait_drained(service.base)
                    drawn = metric(service.base, "asrs_recordings_written_total") - written0
                    run["backlog"] = backlog
                    run["renders"] = drawn / run["drain"] if run["drain"] else float("nan")
                    run["render_ms"] = (cpu_seconds(pids) - cpu0) / max(drawn, 1) * 1e3
                    run["workers"] = len(pids)
                result[recording] = run
            finally:
                service.stop()
        on, off = result[True], result[False]
        ratio = on["rps"] / off["rps"]
        figures[endpoint] = (ratio, on)
        rows.append(
            f"| `POST /{endpoint}`, {CONNECTIONS} connections, {SATURATION_SECONDS} s, "
            f"{WORKERS} workers | {on['rps']:.0f} req/s (p50 {on['p50']:.1f} ms, p99 "
            f"{on['p99']:.1f} ms) | {off['rps']:.0f} req/s (p50 {off['p50']:.1f} ms, p99 "
            f"{off['p99']:.1f} ms) | **{ratio:.2f}** | ≥ {TARGETS['saturation']} |"
        )
        rows.append(
            f"| then: backlog {on['backlog']:.0f} rows, drawn by {on['workers']} render workers "
            f"in {on['drain']:.1f} s with the service idle | **{on['renders']:.0f} renders/s** "
            f"({on['renders'] / max(on['workers'], 1):.0f} per worker), "
            f"**{on['render_ms']:.2f} ms of CPU per render** | dropped: on {on['dropped']:.0f}, "
            f"non-2xx: on {on['errors']:.0f}, off {off['errors']:.0f} | | |"
        )
    return rows, figures


def latency(tmp: Path) -> dict:
    """Part 3: alternating open-loop rounds on two services (recording on and off)."""
    on = Service(ASRS_RECORDINGS_DIR=str(tmp / "lat-on"), ASRS_WORKERS=str(WORKERS))
    off = Service(ASRS_RECORDINGS_DIR=str(tmp / "lat-off"), ASRS_WORKERS=str(WORKERS),
                  ASRS_RECORDING_ENABLED="false")  # fmt: skip
    lat_on: list[float] = []
    lat_off: list[float] = []
    ratios: list[float] = []
    try:
        for service in (on, off):
            asyncio.run(open_loop(service.base, RATE, 2.0))  # warm-up
        wait_drained(on.base)
        for _ in range(ROUNDS):
            a = asyncio.run(open_loop(on.base, RATE, ROUND_SECONDS))
            b = asyncio.run(open_loop(off.base, RATE, ROUND_SECONDS))
            ratios.append(statistics.median(a) / statistics.median(b))
            lat_on += a
            lat_off += b
        backlog = metric(on.base, "asrs_recording_backlog")
    finally:
        on.stop()
        off.stop()
    return {
        "p50": (statistics.median(lat_on), statistics.median(lat_off)),
        "p90": (pct(lat_on, 90), pct(lat_off, 90)),
        "rounds": ratios,
        "count": (len(lat_on), len(lat_off)),
        "backlog": backlog,
    }


async def _both(runs):
    return await asyncio.gather(*(asyncio.to_thread(*r) for r in runs))


def postgres(wrk_bin: str, tmp: Path) -> list[str]:
    """Part 4: two replicas on one PostgreSQL database, wrk on both at once."""
    from tests.pg import PostgresCluster

    cluster = PostgresCluster()
    cluster.start()
    rows = []
    try:
        for endpoint, body in (("cycle-time", CYCLE), ("plan", PLAN)):
            result = {}
            for recording in (True, False):
                cluster.reset()
                env = {"ASRS_DATABASE_URL": cluster.url, "ASRS_RENDER_WORKERS": "1",
                       "ASRS_RECORDING_ENABLED": str(recording).lower()}  # fmt: skip
                replicas = [Service(ASRS_RECORDINGS_DIR=str(tmp / f"pg-{k}"), **env)
                            for k in range(2)]  # fmt: skip
                try:
                    for r in replicas:
                        wrk(wrk_bin, r.base, endpoint, body, 4, 2, tmp)
                    if recording:
                        wait_drained(replicas[0].base)
                    runs = [(wrk, wrk_bin, r.base, endpoint, body, CONNECTIONS // 2,
                             SATURATION_SECONDS, tmp) for r in replicas]  # fmt: skip
                    both = asyncio.run(_both(runs))
                    run = {"rps": sum(b["rps"] for b in both),
                           "errors": sum(b["errors"] for b in both)}  # fmt: skip
                    if recording:
                        run["dropped"] = metric(replicas[0].base, "asrs_recordings_dropped_total")
                        run["backlog"] = metric(replicas[0].base, "asrs_recording_backlog")
                        run["drain"] = wait_drained(replicas[0].base)
                    result[recording] = run
                finally:
                    for r in replicas:
                        r.stop()
            on, off = result[True], result[False]
            rows.append(
                f"| `POST /{endpoint}`, 2 replicas × {CONNECTIONS // 2} connections, "
                f"{SATURATION_SECONDS} s | {on['rps']:.0f} req/s | {off['rps']:.0f} req/s | "
                f"**{on['rps'] / off['rps']:.2f}** | backlog {on['backlog']:.0f} drawn in "
                f"{on['drain']:.1f} s by 2 render workers ("
                f"{on['backlog'] / max(on['drain'], 1e-9):.0f} /s); dropped {on['dropped']:.0f}, "
                f"non-2xx {on['errors']:.0f} / {off['errors']:.0f} |"
            )
    finally:
        cluster.remove()
    return rows


#: the services' log files of this run
LOGS: list[Path] = []


def main() -> None:
    wrk_bin = ensure_wrk()
    tmp = Path(tempfile.mkdtemp(prefix="bench-recording-"))
    try:
        sat_rows, figures = saturation(wrk_bin, tmp)
        lat = latency(tmp)
        pg_rows = postgres(wrk_bin, tmp)
    except BaseException:
        for log in LOGS:  # what the services said, for the failure's report
            print(f"--- {log.name}:\n{log.read_text(errors='replace')[-2000:]}", file=sys.stderr)
        raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        for log in LOGS:
            log.unlink(missing_ok=True)
    print("## Recording: saturation, render throughput, latency, replicas on PostgreSQL\n")
    print(
        "`python -m service.serve` (what `make serve` runs) on loopback, recording on vs off, "
        "the embedded store (SQLite) unless said; load by wrk (2 threads), on the same 2 cores. "
        "The render workers run at a lower priority than the requests: under saturation the "
        "rows wait in the store and are drawn once the load stops.\n"
    )
    print("| measure | recording on | recording off | ratio on/off | target |")
    print("|---|---|---|---|---|")
    for row in sat_rows:
        print(row)
    (p50_on, p50_off), (p90_on, p90_off) = lat["p50"], lat["p90"]
    rounds = lat["rounds"]
    print(
        f"| p50 latency of `POST /plan` at {RATE:.0f} req/s open loop ({lat['count'][0]} + "
        f"{lat['count'][1]} requests, {ROUNDS} alternating rounds; rounds {min(rounds):.2f} to "
        f"{max(rounds):.2f}) | {p50_on * 1e3:.2f} ms | {p50_off * 1e3:.2f} ms | "
        f"**{p50_on / p50_off:.2f}** ({(p50_on - p50_off) * 1e3:+.2f} ms) | ≤ {TARGETS['p50']} |"
    )
    print(
        f"| p90 latency, same runs (backlog at the end: {lat['backlog']:.0f}) | "
        f"{p90_on * 1e3:.2f} ms | {p90_off * 1e3:.2f} ms | {p90_on / p90_off:.2f} | |"
    )
    print()
    print("Two replicas on one PostgreSQL 15 database (one uvicorn worker and one render worker "
          "each; a throwaway server on the same machine, fsync on):\n")  # fmt: skip
    print("| measure | recording on | recording off | ratio on/off | then |")
    print("|---|---|---|---|---|")
    for row in pg_rows:
        print(row)
    print()
    plan_renders = figures["plan"][1]
    print(
        f"Targets: saturation ratio ≥ {TARGETS['saturation']} (cycle-time "
        f"{figures['cycle-time'][0]:.2f}, plan {figures['plan'][0]:.2f}); ≥ "
        f"{TARGETS['renders']:.0f} renders/s idle (plan {plan_renders['renders']:.0f}); render "
        f"cost of a /plan-101 ≤ {TARGETS['render_ms']} ms CPU ({plan_renders['render_ms']:.2f} "
        f"ms); p50 on/off ≤ {TARGETS['p50']} ({p50_on / p50_off:.2f}).\n"
    )


if __name__ == "__main__":
    main()
