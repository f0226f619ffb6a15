"""How the service runs as an operator starts and stops it: ``python -m service.serve`` (what
``make serve`` and the image run), a stop by SIGTERM to the whole process group, secrets kept
from the children, the warning when it is open to the network without a key."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import threading
from pathlib import Path

import httpx
import pytest

from service.endpoints import ENDPOINTS
from tests.pg import wait_for
from tests.server import Server

PLAN = {"current_position": [0.0], "target_position": [1.0], "duration": 1.0, "n": 3.0}
#: [s] the issue's bound on a stop when idle
IDLE_STOP = 2.0
#: [s] `docker stop`'s default grace before its SIGKILL
DOCKER_GRACE = 10.0


def children(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True)
    return [int(p) for p in out.stdout.split()]


def gauge(server: Server, name: str) -> float:
    for line in httpx.get(server.base + "/metrics", timeout=10).text.splitlines():
        if line.startswith(name + " "):
            return float(line.split()[1])
    return -1.0


def exit_status(server: Server, timeout: float) -> int | None:
    """The server's exit status within ``timeout`` s of a stop signal; None if it was still
    running then (its process group is killed)."""
    try:
        return server.proc.wait(timeout)
    except subprocess.TimeoutExpired:
        os.killpg(server.proc.pid, signal.SIGKILL)
        server.proc.wait(10)
        return None


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_sigterm_to_the_process_group_stops_an_idle_service_within_2_s_with_status_0(
    tmp_path, workers
):
    server = Server(tmp_path / "service.log", ASRS_WORKERS=str(workers), ASRS_RENDER_WORKERS="2")
    try:
        for _ in range(4):
            assert httpx.post(server.base + "/plan", json=PLAN, timeout=30).status_code == 200
        # idle: both render workers in their loop, everything drawn
        wait_for(lambda: gauge(server, "asrs_render_workers") == 2, 60, "two render workers")
        wait_for(lambda: gauge(server, "asrs_recording_backlog") == 0, 60, "the rows drawn")
        family = children(server.proc.pid)
        assert len(family) >= 2 + (workers if workers > 1 else 0)
    except BaseException:
        server.stop()
        raise
    # what systemd's default stop and `docker stop` of a shell-wrapped process do
    os.killpg(server.proc.pid, signal.SIGTERM)
    assert exit_status(server, IDLE_STOP) == 0
    # no orphan: the render workers and uvicorn's workers (and multiprocessing's resource
    # tracker, which leaves when its pipe closes) go with it
    wait_for(lambda: not any(Path(f"/proc/{pid}").exists() for pid in family), 10, "no child left")
    log = server.log.read_text()
    assert "exited (code" not in log and "starting another" not in log, log[-3000:]
    assert "Traceback" not in log, log[-3000:]


@pytest.mark.slow
def test_sigterm_under_load_stops_within_docker_stops_grace_with_status_0(tmp_path):
    """Requests in flight and render workers mid-backlog: the stop still fits `docker stop`'s
    default 10 s grace (the README's bound: in-flight requests get the shutdown timeout, the
    render workers at most 5 s for their batch); every answer before it was a 200."""
    server = Server(tmp_path / "service.log", ASRS_RENDER_WORKERS="2")
    done = threading.Event()
    answered: list[int] = []

    def load() -> None:
        with httpx.Client(base_url=server.base, timeout=30) as client:
            while not done.is_set():
                try:
                    answered.append(client.post("/plan", json=PLAN).status_code)
                except httpx.HTTPError:  # the server going away mid-request
                    return

    threads = [threading.Thread(target=load, daemon=True) for _ in range(8)]
    try:
        for t in threads:
            t.start()
        wait_for(lambda: gauge(server, "asrs_render_workers") == 2, 60, "two render workers")
        wait_for(lambda: gauge(server, "asrs_recording_backlog") >= 200, 120, "a backlog")
    except BaseException:
        done.set()
        server.stop()
        raise
    os.killpg(server.proc.pid, signal.SIGTERM)  # busy: requests in flight, rows being drawn
    try:
        code = exit_status(server, DOCKER_GRACE)
    finally:
        done.set()
    assert code == 0
    assert answered and set(answered) == {200}, sorted(set(answered))
    log = server.log.read_text()
    assert "Traceback" not in log, log[-3000:]


@pytest.mark.slow
def test_render_workers_do_not_inherit_the_api_key(tmp_path):
    key = "k3y-not-for-children-0123456789"
    server = Server(
        tmp_path / "service.log",
        ASRS_API_KEY=key,
        ASRS_METRICS_KEY=key + "-metrics",
        ASRS_RENDER_WORKERS="1",
    )
    try:
        wait_for(lambda: children(server.proc.pid), 30, "the render worker")
        for pid in children(server.proc.pid):
            environ = Path(f"/proc/{pid}/environ").read_bytes()
            assert key.encode() not in environ and b"ASRS_API_KEY" not in environ
            assert b"ASRS_METRICS_KEY" not in environ
        r = httpx.get(server.base + "/metrics", headers={"x-api-key": key + "-metrics"})
        assert r.status_code == 200
    finally:
        assert server.stop() == 0
    assert key not in server.log.read_text()


@pytest.mark.slow
def test_bound_beyond_loopback_without_a_key_it_warns_and_with_a_key_it_does_not(tmp_path):
    # listening on every interface; the test's traffic stays on loopback
    open_ = Server(tmp_path / "open.log", host="0.0.0.0")
    assert open_.stop() == 0
    assert "without ASRS_API_KEY" in open_.log.read_text()
    keyed = Server(tmp_path / "keyed.log", host="0.0.0.0", ASRS_API_KEY="s3cret")
    assert keyed.stop() == 0
    assert "without ASRS_API_KEY" not in keyed.log.read_text()
    local = Server(tmp_path / "local.log")
    assert local.stop() == 0
    assert "without ASRS_API_KEY" not in local.log.read_text()


def child_running(pid: int, argument: bytes) -> int | None:
    """The child of ``pid`` with ``argument`` among its command-line arguments, if one runs."""
    for child in children(pid):
        try:
            cmdline = Path(f"/proc/{child}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if any(argument in arg for arg in cmdline):
            return child
    return None


def compiling_child(pid: int) -> int | None:
    """The ``python -m service.precompile`` child of ``pid``, if one runs."""
    return child_running(pid, b"service.precompile")


def interpreter_child(pid: int) -> int | None:
    """The interpreter's helper process of ``pid`` (a multiprocessing spawn), if one runs."""
    return child_running(pid, b"spawn_main")


#: every OpenAPI example of every endpoint: what a new user sends first
EXAMPLES = [
    (endpoint.path, example["value"])
    for endpoint in ENDPOINTS.values()
    for example in endpoint.examples.values()
]


def answer(response: httpx.Response) -> dict:
    body = response.json()
    assert response.status_code == 200, body
    return {k: v for k, v in body.items() if k not in ("recording", "recording_id")}


@pytest.mark.slow
def test_with_an_empty_kernel_cache_every_endpoint_answers_interpreted_while_a_child_compiles(
    tmp_path, client
):
    """numba's compiler holds the GIL for seconds: the warm-up compiles in a child process and
    the server loads each stage from the cache once the child has it (service.app.Warmup).
    Meanwhile the requests are computed by the kernels' Python source in a helper process
    (service.interpreter): ready in seconds, the compiled answers (``client``: this process's
    compiled kernels). A SIGTERM stops the server, the child and the helper within 2 s."""
    cache = tmp_path / "numba-cache"  # empty: every kernel is compiled
    server = Server(tmp_path / "service.log", ASRS_WARMUP="true", NUMBA_CACHE_DIR=str(cache))
    try:
        wait_for(lambda: compiling_child(server.proc.pid), 60, "the compiling child")
        child = compiling_child(server.proc.pid)

        def readiness() -> dict:
            return httpx.get(server.base + "/ready", timeout=10).json()

        wait_for(lambda: readiness()["ready"], 120, "/ready: the interpreter up")
        assert readiness()["interpreted"] and not readiness()["warm"]
        helper = interpreter_child(server.proc.pid)
        assert helper is not None
        for path, body in EXAMPLES:
            served = answer(httpx.post(server.base + path, json=body, timeout=120))
            assert served == answer(client.post(path, json=body)), path
        # all of them interpreted: the child compiles for over a minute, still at it
        assert readiness()["interpreted"] and compiling_child(server.proc.pid) == child
    except BaseException:
        server.stop()
        raise
    server.proc.send_signal(signal.SIGTERM)  # the server alone: it stops its children itself
    assert exit_status(server, IDLE_STOP) == 0
    for pid in (child, helper):
        wait_for(lambda: not _alive(pid), 10, f"process {pid} gone")  # noqa: B023
    log = server.log.read_text()
    assert f"compiling the kernels in process {child}" in log, log[-3000:]
    assert "Traceback" not in log, log[-3000:]


@pytest.mark.slow
def test_a_sigkilled_server_takes_its_compiling_child_and_its_interpreter_along(tmp_path):
    """SIGKILL gives the server no chance to stop its children: the kernel's parent-death
    signal does (``precompile --parent``, the interpreter's initializer); the child would
    otherwise compile for a minute, the helper wait for work forever."""
    cache = tmp_path / "numba-cache"  # empty: every kernel is compiled
    server = Server(tmp_path / "service.log", ASRS_WARMUP="true", NUMBA_CACHE_DIR=str(cache))
    try:
        wait_for(lambda: compiling_child(server.proc.pid), 60, "the compiling child")
        wait_for(lambda: interpreter_child(server.proc.pid), 60, "the interpreter's helper")
        child = compiling_child(server.proc.pid)
        helper = interpreter_child(server.proc.pid)
        server.proc.send_signal(signal.SIGKILL)  # the server alone, not its process group
        assert server.proc.wait(10) == -signal.SIGKILL
        wait_for(lambda: not _alive(child), 10, "the compiling child gone with its server")
        wait_for(lambda: not _alive(helper), 10, "the interpreter gone with its server")
    finally:
        with contextlib.suppress(ProcessLookupError):  # whatever is left of the group
            os.killpg(server.proc.pid, signal.SIGKILL)
        server.proc.wait(10)


def _alive(pid: int) -> bool:
    """``pid`` runs (a zombie, dead but not yet reaped by init, does not)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"
