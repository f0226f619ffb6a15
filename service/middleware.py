"""The one ASGI middleware in front of every route: ids, API key, body, HEAD, access log.

Per request, in this order:

- **ids**: the service's request id (32 hex digits, the recording's id) and the client's
  correlation id: its ``X-Request-Id`` when safe (``CORRELATION_ID``: 1-128 letters, digits and
  ``._:/+=@-``; otherwise ignored). The response's ``X-Request-Id`` is the client's id when it
  sent one, else the service's; both are logged, and the correlation id is kept with the
  recording (``GET /recordings?correlation_id=...``).
- **API key** (``ASRS_API_KEY``): needed everywhere but the probes (``/health``, ``/ready``) and
  the documentation (``/docs``, its assets, ``/openapi.json``: they hold no data). ``/metrics``
  takes ``ASRS_METRICS_KEY`` when set, else the API key, or nothing with
  ``ASRS_METRICS_OPEN=true``. A request is let in when any key it presents
  (``Authorization: Bearer <key>`` or ``X-API-Key: <key>``, blanks around it ignored) is the
  key, compared in constant time; keys are never logged.
- **body**: read ahead, bounded by ``ASRS_MAX_BODY_BYTES`` (413; uvicorn has no limit of its
  own) and by ``ASRS_BODY_TIMEOUT_SECONDS`` (408, connection closed). A body is complete only
  when the transfer says so: a client that disconnects before (an abandoned chunked upload)
  is neither computed nor recorded (logged and counted with status 499).
- **HEAD** on a GET route is answered as the GET without its body.
- **access log** (``asrs_motion.access``): method, path, status, milliseconds, both ids.
"""

from __future__ import annotations

import asyncio
import hmac
import logging
import re
import time
import uuid
from typing import Any

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from service.errors import error_body, error_response
from service.settings import Settings

access_log = logging.getLogger("asrs_motion.access")
log = logging.getLogger("asrs_motion")

#: a client's X-Request-Id accepted as its correlation id
CORRELATION_ID = re.compile(rb"[A-Za-z0-9][A-Za-z0-9._:/+=@-]{0,127}")
#: paths open without the API key: the probes, the documentation and the operator page's
#: login and web viewer files (no data in them)
OPEN_PATHS = frozenset({"/health", "/ready", "/docs", "/openapi.json", "/ui/login"})
OPEN_PREFIXES = ("/static/docs/", "/ui/viewer/")
#: paths where the key may also come as the operator page's cookie (set by its login form):
#: the page, and the recordings the viewer fetches from it
COOKIE = b"asrs_key"
COOKIE_PREFIXES = ("/ui", "/recordings")
#: the status counted for a request whose client left before its body was complete
CLIENT_CLOSED = 499

_TOO_LARGE = object()
_ABANDONED = object()


def _key(secret: Any) -> bytes | None:
    return secret.get_secret_value().encode() if secret is not None else None


class RequestContext:
    """Pure ASGI middleware; see the module docstring."""

    def __init__(self, app: ASGIApp, settings: Settings, state: Any) -> None:
        self.app = app
        self.max_body = settings.max_body_bytes
        self.body_timeout = settings.body_timeout_seconds
        self.api_key = _key(settings.api_key)
        self.metrics_key = None if settings.metrics_open else _key(settings.metrics_key)
        if self.metrics_key is None and not settings.metrics_open:
            self.metrics_key = self.api_key
        self.access = settings.access_log
        self.state = state

    def _key_for(self, path: str) -> bytes | None:
        """The key ``path`` needs, or None when it is open."""
        if path == "/metrics":
            return self.metrics_key
        if path in OPEN_PATHS or path.startswith(OPEN_PREFIXES):
            return None
        return self.api_key

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = time.perf_counter()
        headers = scope.get("headers", [])
        rid = uuid.uuid4().hex
        given = next((v for k, v in headers if k == b"x-request-id"), None)
        correlation = given.decode() if given and CORRELATION_ID.fullmatch(given) else None
        state = scope.setdefault("state", {})
        state["request_id"], state["correlation_id"] = rid, correlation
        echo = (correlation or rid).encode()
        method = state["method"] = scope["method"]  # as sent (HEAD is served as GET below)
        head = method == "HEAD"
        if head:
            scope = {**scope, "method": "GET"}
        status_holder = [500]

        async def send_with_id(message: Message) -> None:
            if message["type"] == "http.response.start":
                status_holder[0] = message["status"]
                message = {
                    **message,
                    "headers": [*message.get("headers", ()), (b"x-request-id", echo)],
                }
            elif head and message["type"] == "http.response.body":
                message = {**message, "body": b""}
            await send(message)

        try:
            path = scope["path"]
            key = self._key_for(path)
            cookie = path.startswith(COOKIE_PREFIXES)
            if key is not None and not _authorized(headers, key, cookie):
                if path == "/ui":  # a person at a browser: the login form
                    await _redirect("/ui/login", send_with_id)
                    return
                await _reply(
                    send_with_id,
                    401,
                    "unauthorized",
                    "missing or wrong API key (Authorization: Bearer <key> or X-API-Key: <key>)",
                    {"www-authenticate": "Bearer"},
                )
                return
            if scope["method"] in ("POST", "PUT", "PATCH"):
                body = await self._body(scope, receive, send_with_id)
                if body is None:
                    return
                if body is _ABANDONED:
                    status_holder[0] = CLIENT_CLOSED
                    log.info(
                        "%s %s: the client left before its body was complete; not computed",
                        scope["method"],
                        scope["path"],
                    )
                    return
                receive = _replay(body, receive)
                state["body"] = body  # the record keeps the request as it came
            await self.app(scope, receive, send_with_id)
        finally:
            self._finish(scope, method, status_holder[0], started, rid, correlation)

    async def _body(self, scope: Scope, receive: Receive, send: Send) -> Any:
        """The whole body; ``_ABANDONED`` if the client left first; None when answered here."""
        try:
            async with asyncio.timeout(self.body_timeout):
                body = await self._read_body(scope, receive)
        except TimeoutError:
            await _reply(
                send,
                408,
                "request_timeout",
                f"the request body did not arrive within {self.body_timeout:g} s "
                "(ASRS_BODY_TIMEOUT_SECONDS)",
                {"connection": "close"},
            )
            return None
        if body is _TOO_LARGE:
            await _reply(
                send,
                413,
                "body_too_large",
                f"request body is larger than the limit of {self.max_body} bytes "
                "(ASRS_MAX_BODY_BYTES)",
            )
            return None
        return body

    async def _read_body(self, scope: Scope, receive: Receive) -> Any:
        headers = dict(scope.get("headers", []))
        declared = headers.get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.max_body:
            return _TOO_LARGE
        chunks: list[bytes] = []
        size = 0
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                return _ABANDONED
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.max_body:
                return _TOO_LARGE
            chunks.append(chunk)
            if not message.get("more_body", False):
                return b"".join(chunks)

    def _finish(
        self,
        scope: Scope,
        method: str,
        status: int,
        started: float,
        rid: str,
        correlation: str | None,
    ) -> None:
        seconds = time.perf_counter() - started
        route = scope.get("route")
        path = getattr(route, "path", None) or "unmatched"
        metrics = getattr(self.state, "metrics", None)
        if metrics is not None:
            metrics.observe_request(method, path, status, seconds)
        if self.access and access_log.isEnabledFor(logging.INFO):
            client = scope.get("client") or ("-", 0)
            access_log.info(
                '%s "%s %s" %d %.1f ms request_id=%s correlation_id=%s',
                client[0],
                method,
                scope["path"],
                status,
                seconds * 1000,
                rid,
                correlation or "-",
            )


def _authorized(headers: list[tuple[bytes, bytes]], key: bytes, cookie: bool = False) -> bool:
    """Whether any key the request presents is ``key`` (constant-time comparisons); with
    ``cookie``, the operator page's cookie counts as presenting one."""
    presented = []
    for name, value in headers:
        if name == b"x-api-key":
            presented.append(value.strip())
        elif name == b"authorization" and value[:7].lower() == b"bearer ":
            presented.append(value[7:].strip())
        elif cookie and name == b"cookie":
            presented += [v.strip(b'"') for k, v in _cookies(value) if k == COOKIE]
    ok = False
    for given in presented:
        ok |= hmac.compare_digest(given, key)  # every one compared: no early exit
    return ok


async def _reply(
    send: Send, status: int, type_: str, msg: str, headers: dict[str, str] | None = None
) -> None:
    response = error_response(error_body(type_, [], msg), status, headers)
    await response({"type": "http"}, _no_receive, send)


def _cookies(header: bytes) -> list[tuple[bytes, bytes]]:
    """The ``(name, value)`` pairs of a ``Cookie`` header."""
    pairs = []
    for part in header.split(b";"):
        name, _, value = part.strip().partition(b"=")
        pairs.append((name, value))
    return pairs


async def _redirect(location: str, send: Send) -> None:
    await send(
        {
            "type": "http.response.start",
            "status": 303,
            "headers": [(b"location", location.encode()), (b"content-length", b"0")],
        }
    )
    await send({"type": "http.response.body", "body": b""})  # fmt: skip


async def _no_receive() -> Message:
    return {"type": "http.disconnect"}


def _replay(body: bytes, receive: Receive) -> Receive:
    sent = False

    async def replay() -> Message:
        nonlocal sent
        if not sent:
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}
        return await receive()

    return replay
