"""Hostile input and hostile connections against a real server (issue 20): no 500, no
amplification, no computed abandoned upload, bounded headers and connection times.

Every test talks to ``python -m service.serve`` on loopback (``tests/server.py``), with raw
sockets where the behaviour is HTTP-level. Each asserts the status, the size of the reply, that
it came (or the connection closed) within the configured timeouts plus ``GRACE`` for
scheduling, and, for the expensive cases, that ``/health`` keeps answering meanwhile.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Iterator

import httpx
import pytest

from service.endpoints import ENDPOINTS
from tests.pg import wait_for
from tests.server import Server, body_of, read_one, read_reply, status_of

HEADER_TIMEOUT = 1.0
BODY_TIMEOUT = 1.0
KEEP_ALIVE = 1.0
MAX_HEADER = 16 * 1024
#: [s] added to a configured timeout for scheduling on a loaded machine
GRACE = 2.0
#: [s] the client's bound on a /health answer while the server chews on something expensive
HEALTH_TIMEOUT = 10.0
#: [bytes] an error reply, whatever the input
MAX_REPLY = 32 * 1024
PLAN = {"current_position": [0], "target_position": [1], "duration": 1, "n": 2}


@pytest.fixture(scope="module")
def server(tmp_path_factory) -> Iterator[Server]:
    s = Server(
        tmp_path_factory.mktemp("hostile") / "service.log",
        ASRS_HEADER_TIMEOUT_SECONDS=str(HEADER_TIMEOUT),
        ASRS_BODY_TIMEOUT_SECONDS=str(BODY_TIMEOUT),
        ASRS_KEEP_ALIVE_SECONDS=str(KEEP_ALIVE),
        ASRS_MAX_HEADER_BYTES=str(MAX_HEADER),
    )
    try:
        yield s
    finally:
        assert s.stop() == 0
        assert "Traceback" not in s.log.read_text()


def metric(server: Server, name: str, **labels: str) -> float:
    text = httpx.get(server.base + "/metrics", timeout=HEALTH_TIMEOUT).text
    total = 0.0
    for line in text.splitlines():
        if line.startswith(name + "{") and all(f'{k}="{v}"' in line for k, v in labels.items()):
            total += float(line.rsplit(" ", 1)[1])
    return total


def count_recordings(server: Server) -> int:
    return httpx.get(server.base + "/recordings", timeout=HEALTH_TIMEOUT).json()["count"]


class HealthWatch:
    """GET /health in a loop while a block runs; every answer must come within
    ``HEALTH_TIMEOUT`` and be 200."""

    def __init__(self, server: Server) -> None:
        self.server, self.answers, self.failures = server, 0, []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run)

    def _run(self) -> None:
        with httpx.Client(base_url=self.server.base, timeout=HEALTH_TIMEOUT) as c:
            while not self._stop.is_set():
                try:
                    r = c.get("/health")
                    if r.status_code != 200:
                        self.failures.append(r.status_code)
                    self.answers += 1
                except httpx.HTTPError as exc:
                    self.failures.append(repr(exc))
                self._stop.wait(0.05)

    def __enter__(self) -> HealthWatch:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        wait_for(lambda: self.answers > 0 or self.failures, HEALTH_TIMEOUT, "a /health answer")
        self._stop.set()
        self._thread.join()
        assert self.failures == [] and self.answers > 0


def assert_error_reply(r: httpx.Response, status: int = 422) -> list[dict]:
    assert r.status_code == status, r.text[:2000]
    assert len(r.content) <= MAX_REPLY, len(r.content)
    detail = r.json()["detail"]
    assert isinstance(detail, list) and 0 < len(detail) <= 21
    for entry in detail:
        assert {"type", "loc", "msg"} <= set(entry)
    return detail


# -- defect 2: lone surrogates --------------------------------------------------------------


def _variants(value, path=()):
    """Every place of a JSON document where a string can go: each string value, each key."""
    if isinstance(value, dict):
        for k, v in value.items():
            yield (*path, ("key", k))
            yield from _variants(v, (*path, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _variants(v, (*path, i))
    elif isinstance(value, str):
        yield path


def _with_surrogate(doc, path):
    if not path:
        return "\ud800"
    head, rest = path[0], path[1:]
    if isinstance(head, tuple):  # ("key", k): the key itself
        return {("\ud800" if k == head[1] else k): v for k, v in doc.items()}
    if isinstance(doc, dict):
        return {**doc, head: _with_surrogate(doc[head], rest)}
    return [_with_surrogate(v, rest) if i == head else v for i, v in enumerate(doc)]


SURROGATE_CASES = [
    (endpoint.name, json.dumps(_with_surrogate(example, path)))
    for endpoint in ENDPOINTS.values()
    for example in endpoint.request.model_config["json_schema_extra"]["examples"]
    for path in _variants(example)
]


def test_a_lone_surrogate_in_any_string_field_or_key_is_a_422_not_a_500(server):
    assert len(SURROGATE_CASES) > 50
    issue = json.dumps({**PLAN, "synchronization": "\ud800"})  # the issue's own case
    with httpx.Client(base_url=server.base, timeout=HEALTH_TIMEOUT) as c:
        for name, text in [("plan", issue), *SURROGATE_CASES]:
            r = c.post(f"/{name}", content=text, headers={"content-type": "application/json"})
            assert_error_reply(r)
        for query in ("endpoint", "since", "correlation_id", "cursor"):
            r = c.get(f"/recordings?{query}=%ED%A0%80")
            assert_error_reply(r)


# -- defect 3: amplification ----------------------------------------------------------------


def _many_bad_times() -> bytes:
    return json.dumps({**PLAN, "at_times": ["x"] * 10**6}).encode()  # 5 MB


def _many_unknown_keys() -> bytes:
    return json.dumps({**PLAN, **{f"k{i}": 0 for i in range(600_000)}}).encode()  # 7.6 MB


def _huge_unknown_key() -> bytes:
    return json.dumps({**PLAN, "a" * (7 * 1024 * 1024): 1}).encode()  # 7 MiB


@pytest.mark.parametrize("make", [_many_bad_times, _many_unknown_keys, _huge_unknown_key])
def test_validation_errors_of_a_huge_body_are_bounded_and_health_answers(server, make):
    body = make()
    with HealthWatch(server):
        r = httpx.post(
            server.base + "/plan",
            content=body,
            headers={"content-type": "application/json"},
            timeout=60,
        )
    detail = assert_error_reply(r)
    if make is not _huge_unknown_key:
        assert len(detail) == 21 and detail[-1]["type"] == "too_many_errors"
        assert "more errors" in detail[-1]["msg"]


# -- defect 5: malformed bodies are 422 ------------------------------------------------------


@pytest.mark.parametrize(
    "raw",
    [
        b'{"current_position":' + b"[" * 1000 + b"]" * 1000 + b"}",  # nesting 1,000 deep
        b'{"current_position":[0],"target_position":[1],"synchronization":"\xff\xfe"}',
        b'{"current_position":[' + b"9" * 100_000 + b'],"target_position":[1]}',
        b'{"current_position":[0]} trailing',
        b"",
    ],
    ids=["deep", "invalid-utf8", "100k-digits", "trailing", "empty"],
)
def test_malformed_bodies_are_422_in_the_error_shape_not_400(server, raw):
    r = httpx.post(
        server.base + "/plan",
        content=raw,
        headers={"content-type": "application/json"},
        timeout=HEALTH_TIMEOUT,
    )
    detail = assert_error_reply(r)
    assert detail[0]["loc"] == ["body"] and detail[0]["type"] in ("json_invalid", "missing")


# -- defect 6: no internal field surfaces ----------------------------------------------------


def test_simulate_never_blames_a_field_the_client_did_not_send(server):
    body = {
        "body": {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0, 0]},
        "goal": [6, 0],
        "speed": 1e3,
        "time_step": 1e6,
        "on_contact": "detour",
        "obstacles": [
            {"shape": {"kind": "box", "half_extents": [0.2, 1e6, 0.5]}, "position": [3, 0]}
        ],
    }
    r = httpx.post(server.base + "/simulate", json=body, timeout=60)
    if r.status_code != 200:
        for entry in assert_error_reply(r):
            assert entry["loc"][:2] in (["body", "time_step"], ["body", "speed"]), entry
            assert "time_step" in entry["msg"] and "speed" in entry["msg"]


# -- defect 7: an abandoned upload -----------------------------------------------------------


def test_an_abandoned_chunked_upload_is_neither_computed_nor_recorded(server):
    before = count_recordings(server)
    abandoned = metric(server, "asrs_http_requests_total", status="499")
    body = json.dumps(PLAN).encode()
    with server.connect() as s:
        s.sendall(
            b"POST /plan HTTP/1.1\r\nHost: test\r\ncontent-type: application/json\r\n"
            b"transfer-encoding: chunked\r\n\r\n%x\r\n%s\r\n" % (len(body), body)
        )  # a complete JSON object, but never the terminating 0-length chunk
    wait_for(
        lambda: (
            metric(server, "asrs_http_requests_total", status="499") > abandoned
            or count_recordings(server) > before
        ),
        HEALTH_TIMEOUT,
        "the server to see the client gone",
    )
    assert count_recordings(server) == before


# -- defect 8: header size and time, body time, idle and keep-alive connections ------------


def test_headers_over_the_limit_are_431_and_the_flood_is_cut_short(server):
    with server.connect(HEADER_TIMEOUT + GRACE) as s:
        s.sendall(b"GET /health HTTP/1.1\r\nHost: test\r\nX-Big: " + b"a" * (2 * MAX_HEADER))
        reply = read_reply(s)
    assert status_of(reply) == 431 and len(reply) < 4096
    assert json.loads(body_of(reply))["detail"][0]["type"] == "header_too_large"

    sent = 0
    with HealthWatch(server), server.connect(HEADER_TIMEOUT + GRACE) as s:
        try:
            s.sendall(b"GET /health HTTP/1.1\r\nHost: test\r\nX-Big: ")
            chunk = b"a" * 65536
            while sent < 64 * 1024 * 1024:  # the issue's 64 MiB header
                s.sendall(chunk)
                sent += len(chunk)
        except OSError:  # the server closed the connection: the rest is refused
            pass
    assert sent < 16 * 1024 * 1024  # socket buffers, not the server, took the rest


def test_headers_trickled_slowly_are_408_within_the_header_timeout(server):
    with HealthWatch(server), server.connect(0.2) as s:
        started = time.monotonic()
        s.sendall(b"GET /health HTTP/1.1\r\nHost: test\r\n")
        reply = None
        while time.monotonic() - started < HEADER_TIMEOUT + GRACE:
            try:
                reply = read_reply(s)
                break
            except TimeoutError:
                s.sendall(b"X-Slow: 1\r\n")  # a slowloris: a header line now and then
    assert reply is not None, "still open after the header timeout"
    assert status_of(reply) == 408
    assert json.loads(body_of(reply))["detail"][0]["type"] == "request_timeout"


def test_a_connection_that_sends_nothing_is_closed_within_the_header_timeout(server):
    with HealthWatch(server), server.connect(HEADER_TIMEOUT + GRACE) as s:
        assert read_reply(s) == b""  # closed, nothing to answer


def test_a_body_sent_too_slowly_is_408_within_the_body_timeout(server):
    with HealthWatch(server), server.connect(BODY_TIMEOUT + GRACE) as s:
        s.sendall(
            b"POST /plan HTTP/1.1\r\nHost: test\r\ncontent-type: application/json\r\n"
            b'content-length: 100\r\n\r\n{"current_'
        )
        reply = read_reply(s)
    assert status_of(reply) == 408 and len(reply) < 4096
    assert b"ASRS_BODY_TIMEOUT_SECONDS" in body_of(reply)


def test_an_idle_keep_alive_connection_is_closed_after_the_keep_alive_timeout(server):
    with server.connect(KEEP_ALIVE + GRACE) as s:
        s.sendall(b"GET /health HTTP/1.1\r\nHost: test\r\n\r\n")
        assert status_of(read_one(s)) == 200
        assert read_reply(s) == b""  # then closed by the server, not held


def test_past_the_concurrency_limit_requests_get_a_json_503(tmp_path):
    limit = 4
    server = Server(
        tmp_path / "service.log", ASRS_LIMIT_CONCURRENCY=str(limit), ASRS_BODY_TIMEOUT_SECONDS="60"
    )
    held = []
    try:
        for _ in range(limit):  # requests in flight, waiting for their bodies
            s = server.connect()
            s.sendall(
                b"POST /plan HTTP/1.1\r\nHost: test\r\ncontent-type: application/json\r\n"
                b"content-length: 100\r\n\r\n{"
            )
            held.append(s)
        seen = []

        def refused() -> bool:
            r = httpx.get(server.base + "/health", timeout=HEALTH_TIMEOUT)
            seen.append(r)
            return r.status_code == 503

        wait_for(refused, 30, "a 503 past the concurrency limit")
        r = seen[-1]
        assert r.headers["retry-after"] == "1"
        assert r.json()["detail"][0]["type"] == "unavailable"
        assert "ASRS_LIMIT_CONCURRENCY" in r.json()["detail"][0]["msg"]
    finally:
        for s in held:
            s.close()
        assert server.stop() == 0


# -- defect 9: the smaller ones --------------------------------------------------------------


def test_a_trailing_slash_is_a_404_naming_the_route_never_a_redirect_to_the_host(server):
    with server.connect() as s:
        s.sendall(b"GET /recordings/ HTTP/1.1\r\nHost: evil.example\r\nConnection: close\r\n\r\n")
        reply = read_reply(s)
    head = reply.split(b"\r\n\r\n", 1)[0].lower()
    assert status_of(reply) == 404 and b"location:" not in head and b"evil" not in reply
    assert "did you mean /recordings?" in json.loads(body_of(reply))["detail"][0]["msg"]


def test_head_is_answered_and_no_server_header_is_sent(server):
    r = httpx.head(server.base + "/health", timeout=HEALTH_TIMEOUT)
    assert r.status_code == 200 and r.content == b""
    assert int(r.headers["content-length"]) == len(b'{"status":"ok"}')
    assert "server" not in r.headers


# -- defect 5: every status the HTTP layer answers is declared --------------------------------


def test_every_status_the_http_layer_answers_is_declared_on_the_operation(server):
    """400, 405, 408 and 431 come before a request reaches its operation; each must still be
    one the OpenAPI declares for that path (the fuzz run checks the operations' own)."""
    spec = httpx.get(server.base + "/openapi.json", timeout=HEALTH_TIMEOUT).json()
    raw = {
        400: b"POST /plan HTTP/1.1\r\nHost: test\r\nContent-Length: x\r\n\r\n",
        405: b"GET /plan HTTP/1.1\r\nHost: test\r\nConnection: close\r\n\r\n",
        408: b"POST /plan HTTP/1.1\r\nHost: test\r\n",  # the rest never comes
        431: b"POST /plan HTTP/1.1\r\nHost: test\r\nX-Big: " + b"a" * (2 * MAX_HEADER),
    }
    for status, request in raw.items():
        with server.connect(HEADER_TIMEOUT + GRACE) as s:
            s.sendall(request)
            reply = read_reply(s)
        assert status_of(reply) == status, reply[:300]
        entry = json.loads(body_of(reply))["detail"][0]
        assert {"type", "loc", "msg"} <= set(entry)
        declared = spec["paths"]["/plan"]["post"]["responses"]
        assert str(status) in declared and "$ref" in json.dumps(declared[str(status)])
