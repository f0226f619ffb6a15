"""Connections are served fairly by a busy worker, and with several workers no response waits
for the client's delayed ACK (issue 13: p99 within 3x p50 at 32 connections).

Both were found with wrk against ``python -m service.serve``: under uvloop a busy worker took in
one new connection per turn of its loop, after serving every connection it already had, so the
k-th of 32 connections opened together waited k turns for its first answer (1.8 s for the
32nd); and with ``ASRS_WORKERS=2`` the shared listening socket left Nagle's algorithm on, so
each response waited for the client's delayed ACK. The fairness test counts answers, not time:
it drives the connections itself, one request in flight on each, and counts how many answers
the server gave before each connection's first.
"""

from __future__ import annotations

import json
import selectors
import socket

from tests.server import Server

CONNECTIONS = 16
#: a request of a few milliseconds of the server's time (the test's own cost per answer is
#: far less, so the server is the busy side)
CYCLE_100 = {
    "rack": {"length": 100.0, "height": 30.0},
    "max_velocity": {"horizontal": 3.0, "vertical": 1.0},
    "jobs": [{"kind": "single", "location": [k % 100, k % 30]} for k in range(100)],
}


def request_bytes(port: int) -> bytes:
    body = json.dumps(CYCLE_100).encode()
    return (
        b"POST /cycle-time HTTP/1.1\r\nhost: 127.0.0.1:%d\r\ncontent-type: application/json\r\n"
        b"x-record: false\r\ncontent-length: %d\r\n\r\n%s" % (port, len(body), body)
    )


def complete(buffer: bytes) -> int:
    """The length of the first whole response in ``buffer``, or 0."""
    end = buffer.find(b"\r\n\r\n")
    if end < 0:
        return 0
    head = buffer[:end].lower()
    assert head.startswith(b"http/1.1 200"), buffer[:300]
    length = int(head.split(b"content-length:", 1)[1].split(b"\r\n", 1)[0])
    total = end + 4 + length
    return total if len(buffer) >= total else 0


def answers_before_first(server: Server, rounds: int) -> list[int]:
    """Open :data:`CONNECTIONS` connections together, keep one request in flight on each (the
    next sent as soon as the answer is read) until each had ``rounds`` answers; for each
    connection, the answers the server gave on all of them before its first."""
    request = request_bytes(server.port)
    selector = selectors.DefaultSelector()
    socks = [server.connect() for _ in range(CONNECTIONS)]
    buffers = {s: b"" for s in socks}
    answered = {s: 0 for s in socks}
    first: dict[socket.socket, int] = {}
    total = 0
    try:
        for s in socks:
            s.sendall(request)
            s.setblocking(False)
            selector.register(s, selectors.EVENT_READ)
        while min(answered.values()) < rounds:
            events = selector.select(timeout=60)
            assert events, "no answer within 60 s"
            for key, _ in events:
                s = key.fileobj
                chunk = s.recv(1 << 20)
                assert chunk, "the server closed a connection"
                buffers[s] += chunk
                while n := complete(buffers[s]):
                    buffers[s] = buffers[s][n:]
                    first.setdefault(s, total)
                    total += 1
                    answered[s] += 1
                    s.setblocking(True)
                    s.sendall(request)
                    s.setblocking(False)
    finally:
        selector.close()
        for s in socks:
            s.close()
    return [first[s] for s in socks]


def test_connections_opened_together_on_a_busy_worker_all_get_their_first_answer_in_turn(
    tmp_path,
):
    server = Server(tmp_path / "service.log", ASRS_RECORDING_ENABLED="false")
    try:
        answers_before_first(server, 2)  # the route's first call is not part of the count
        before = answers_before_first(server, 3)
    finally:
        assert server.stop() == 0
    # served in turn, each connection's first answer comes within about one round of the
    # others' (uvloop: the last one after ~120 answers, a round per connection before it)
    assert max(before) <= 2 * CONNECTIONS, sorted(before)


def test_a_connection_is_set_tcp_nodelay_on_a_listening_socket_made_as_uvicorn_shares_it():
    """The option cannot be read from the client's side, so the service's protocol class is
    served here on a listening socket made as uvicorn makes the one its workers share
    (protocol number 0, on which asyncio leaves Nagle on), and the accepted socket is read."""
    import asyncio

    import uvicorn
    from uvicorn.server import ServerState

    from service.http import BoundedHttpToolsProtocol

    async def app(scope, receive, send):  # never called: no request is sent
        raise AssertionError("no request was sent")

    async def run() -> int:
        config = uvicorn.Config(app)
        config.load()
        state = ServerState()
        made: asyncio.Future = asyncio.get_running_loop().create_future()

        def factory():
            protocol = BoundedHttpToolsProtocol(config=config, server_state=state, app_state={})
            made.set_result(protocol)
            return protocol

        listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)  # protocol 0
        listener.bind(("127.0.0.1", 0))
        assert listener.proto == 0
        srv = await asyncio.get_running_loop().create_server(factory, sock=listener)
        _reader, writer = await asyncio.open_connection(*listener.getsockname())
        protocol = await asyncio.wait_for(made, 10)
        sock = protocol.transport.get_extra_info("socket")
        flag = sock.getsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY)
        writer.close()
        protocol.transport.close()
        srv.close()
        return flag

    assert asyncio.run(run()) != 0
