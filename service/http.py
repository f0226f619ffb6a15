"""uvicorn's HTTP protocol (httptools) with the limits uvicorn lacks, answered in the error shape.

uvicorn bounds neither the size of a request's headers nor the time they take: a 64 MiB header
is accepted, and a connection that sends half a request line, or nothing at all, is held open
forever (its keep-alive timer starts only after a first response). This protocol adds:

- ``ASRS_MAX_HEADER_BYTES``: the request line and headers of one request; beyond: 431, closed;
- ``ASRS_HEADER_TIMEOUT_SECONDS``: from a connection's opening, or a request's first byte, to
  its complete headers; beyond: 408 and closed (a connection that sent nothing is just closed);
- ``ASRS_LIMIT_CONCURRENCY`` answered as a JSON 503 with ``Retry-After`` (uvicorn's own is
  plain text);
- uvicorn's 400 for a malformed request, in the error shape;
- ``TCP_NODELAY`` on every connection: asyncio sets it only on sockets whose protocol number
  says TCP, and the listening socket that uvicorn shares with its worker processes is made
  with protocol 0, so with ``ASRS_WORKERS`` > 1 every response waited for the client's delayed
  ACK (Nagle): 44 ms per request, 720 req/s at 32 connections.

The body's own limits (size, time) are the middleware's (:mod:`service.middleware`); the
keep-alive timeout and the graceful-shutdown timeout are uvicorn's, set by
:mod:`service.serve`. Each worker process reads the limits from its ``ASRS_*`` environment.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import json
import socket
from typing import Any

from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

from service.errors import error_body, error_response
from service.settings import Settings

_REASONS = {400: b"Bad Request", 408: b"Request Timeout", 431: b"Request Header Fields Too Large"}


@functools.cache
def _settings() -> Settings:
    return Settings()


async def _overloaded(scope: Any, receive: Any, send: Any) -> None:
    body = error_body(
        "unavailable",
        [],
        f"more than {_settings().limit_concurrency} connections or requests in flight "
        "(ASRS_LIMIT_CONCURRENCY): retry shortly",
    )
    await error_response(body, 503, {"retry-after": "1"})(scope, receive, send)


class BoundedHttpToolsProtocol(HttpToolsProtocol):
    """See the module docstring."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        settings = _settings()
        self.max_header_bytes = settings.max_header_bytes
        self.header_timeout = settings.header_timeout_seconds
        # checked in on_headers_complete, answered in the error shape
        self.concurrency, self.limit_concurrency = self.limit_concurrency, None
        self._in_headers = True
        self._header_bytes = 0
        self._header_timer: asyncio.TimerHandle | None = None

    # -- the header clock -------------------------------------------------------------------

    def _arm(self) -> None:
        if self._header_timer is None:
            self._header_timer = self.loop.call_later(self.header_timeout, self._headers_late)

    def _disarm(self) -> None:
        if self._header_timer is not None:
            self._header_timer.cancel()
            self._header_timer = None

    def _headers_late(self) -> None:
        self._header_timer = None
        if self.transport.is_closing() or not self._in_headers:
            return
        if self._header_bytes == 0:  # nothing of a request arrived: nobody to answer
            self.transport.close()
            return
        self._refuse(
            408,
            "request_timeout",
            f"the request line and headers did not arrive within {self.header_timeout:g} s "
            "(ASRS_HEADER_TIMEOUT_SECONDS)",
        )

    def _refuse(self, status: int, type_: str, msg: str) -> None:
        """Answer ``status`` in the error shape on the raw connection, and close it."""
        self._disarm()
        content = json.dumps(error_body(type_, [], msg)).encode()
        self.transport.write(
            b"HTTP/1.1 %d %s\r\ncontent-type: application/json\r\ncontent-length: %d\r\n"
            b"connection: close\r\n\r\n%s" % (status, _REASONS[status], len(content), content)
        )
        self.transport.close()

    # -- asyncio.Protocol --------------------------------------------------------------------

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        sock = transport.get_extra_info("socket")
        if sock is not None and sock.family in (socket.AF_INET, socket.AF_INET6):
            with contextlib.suppress(OSError):  # already reset by the client: nothing to send
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        super().connection_made(transport)
        self._arm()

    def connection_lost(self, exc: Exception | None) -> None:
        self._disarm()
        super().connection_lost(exc)

    def data_received(self, data: bytes) -> None:
        if self._in_headers:
            self._header_bytes += len(data)
        super().data_received(data)
        if (
            self._in_headers
            and self._header_bytes > self.max_header_bytes
            and not self.transport.is_closing()
        ):
            self._refuse(
                431,
                "header_too_large",
                f"the request line and headers are larger than {self.max_header_bytes} bytes "
                "(ASRS_MAX_HEADER_BYTES)",
            )

    def send_400_response(self, msg: str) -> None:
        self._refuse(400, "bad_request", f"malformed HTTP request: {msg}")

    # -- parser callbacks --------------------------------------------------------------------

    def on_message_begin(self) -> None:
        super().on_message_begin()
        self._in_headers = True
        self._arm()

    def on_headers_complete(self) -> None:
        self._in_headers = False
        self._header_bytes = 0
        self._disarm()
        limit = self.concurrency
        if limit is not None and (len(self.connections) >= limit or len(self.tasks) >= limit):
            app, self.app = self.app, _overloaded
            try:
                super().on_headers_complete()
            finally:
                self.app = app
            return
        super().on_headers_complete()

    def on_message_complete(self) -> None:
        super().on_message_complete()
        self._in_headers = True
        self._header_bytes = 0
