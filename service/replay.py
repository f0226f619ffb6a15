"""Recompute a response from its request: the recorder's recovery path after a power loss.

The spool makes a request's body durable while the route computes (its *intent* line) and the
request and response together (its *entry* line) just before the answer, fsynced by a later
request or by compaction (``service.recorder``). A SIGKILL cannot lose the entry line (it is
in the page cache); when a power loss takes it, the writer asks this module for the entry: the
body goes through the service's own app, in the writer process, with recording off, so the
response comes from the very code that answered the client, with the server's settings
(:func:`configure`). It equals that answer unless the deployment changed in between (the code,
or the warehouse file's contents); the recording says it was recomputed. The same path meets
an intent whose request was still computing when the server died: that request was never
answered, a 200 replay gives a recording nobody was promised, and a failing one (``ReplayError``)
a ``failed`` entry.
"""

from __future__ import annotations

import asyncio
import json
from typing import Any

_APP: Any = None
_SETTINGS: str | None = None  # the server's settings (JSON), given by the writer


def configure(settings_json: str) -> None:
    """Replay with the server's settings (``Settings`` as JSON) rather than the environment."""
    global _APP, _SETTINGS
    if settings_json != _SETTINGS:
        _SETTINGS, _APP = settings_json, None


class ReplayError(RuntimeError):
    """The request did not give a 200 answer when replayed."""


def _app() -> Any:
    global _APP
    if _APP is None:
        from service.app import create_app
        from service.settings import Settings

        base = Settings.model_validate_json(_SETTINGS) if _SETTINGS else Settings()
        settings = base.model_copy(
            update={"recording_enabled": False, "warmup": False, "api_key": None}
        )
        _APP = create_app(settings)
    return _APP


async def _call(app: Any, path: str, body: bytes) -> tuple[int, bytes]:
    """One ``POST path`` through the ASGI app: the status and the body."""
    scope = {
        "type": "http",
        "asgi": {"version": "3.0"},
        "http_version": "1.1",
        "method": "POST",
        "scheme": "http",
        "path": path,
        "raw_path": path.encode(),
        "root_path": "",
        "query_string": b"",
        "headers": [
            (b"host", b"replay"),
            (b"content-type", b"application/json"),
            (b"content-length", str(len(body)).encode()),
        ],
        "client": ("127.0.0.1", 0),
        "server": ("replay", 80),
        "state": {},
    }
    sent = False
    status = 500
    chunks: list[bytes] = []

    async def receive() -> dict[str, Any]:
        nonlocal sent
        if not sent:
            sent = True
            return {"type": "http.request", "body": body, "more_body": False}
        await asyncio.Event().wait()  # the client never disconnects
        raise AssertionError("unreachable")

    async def send(message: dict[str, Any]) -> None:
        nonlocal status
        if message["type"] == "http.response.start":
            status = message["status"]
        elif message["type"] == "http.response.body":
            chunks.append(message.get("body", b""))

    await app(scope, receive, send)
    return status, b"".join(chunks)


def recompute(endpoint: str, body: bytes) -> tuple[dict[str, Any], dict[str, Any]]:
    """The request (validated, as the route spools it) and the response body (without the
    recording fields) that ``POST /<endpoint>`` gives for the client's ``body``.

    Raises :class:`ReplayError` unless the answer is 200: such a request was never answered
    with a recording id (its route failed, or it was still computing when the server died).
    """
    from service.deps import RECORDED  # here: deps imports the recorder, which imports us

    model = RECORDED.get(endpoint)
    if model is None:
        raise ReplayError(f"no endpoint /{endpoint} to replay")
    status, raw = asyncio.run(_call(_app(), f"/{endpoint}", body))
    if status != 200:
        raise ReplayError(f"replaying POST /{endpoint} gave HTTP {status}: {raw[:300]!r}")
    validated = model.model_validate_json(body)
    request = json.loads(validated.__pydantic_serializer__.to_json(validated))
    response = json.loads(raw)
    response.pop("recording_id", None)
    response.pop("recording", None)
    return request, response
