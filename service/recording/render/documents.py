"""The text documents of every recording: ``/request``, ``/response``, ``/summary``, ``/error``.

The request and the response are the validated wire models, shown as JSON: the request as
the client sent it (the fields it set), the response without the recording fields (a
recording does not describe itself). JSON is written by orjson with the first two levels of
keys one per line and the values compact, as readable as ``indent=2`` for these bodies and a
fraction of its cost (``json``'s ``indent`` falls back to its pure-Python encoder).
"""

from __future__ import annotations

from collections.abc import Sequence
from datetime import UTC, datetime
from typing import Any

import orjson

from service.recording.render import components as c
from service.recording.render.writer import Recording

#: Largest JSON text kept in the request/response documents (the viewer chokes on huge text).
MAX_DOCUMENT_CHARS = 200_000
#: Fields of every recorded response that say where its recording is, not what was computed.
RECORDING_FIELDS = frozenset({"recording_id", "recording"})


def json_text(obj: Any, depth: int = 0) -> str:
    """JSON with the first two levels of keys one per line and the values compact."""
    if not isinstance(obj, dict) or not obj or depth >= 2:
        return orjson.dumps(obj).decode()
    pad = "  " * (depth + 1)
    items = ",\n".join(
        f"{pad}{orjson.dumps(str(k)).decode()}: {json_text(v, depth + 1)}" for k, v in obj.items()
    )
    return "{\n" + items + "\n" + "  " * depth + "}"


def _json_block(obj: Any) -> str:
    text = json_text(obj)
    if len(text) > MAX_DOCUMENT_CHARS:
        cut = len(text) - MAX_DOCUMENT_CHARS
        text = text[:MAX_DOCUMENT_CHARS] + f"\n… ({cut:,} more characters not shown)"
    return f"```json\n{text}\n```\n"


def log_documents(rec: Recording, job: Any) -> None:
    """``/request`` and ``/response`` of a :class:`~service.recording.render.RenderJob`."""
    created = datetime.fromtimestamp(job.created_ns / 1e9, UTC).isoformat(timespec="milliseconds")
    head = f"request id `{job.id}`, received {created}\n\n"
    request = job.request.model_dump(mode="json", exclude_unset=True)
    response = job.response.model_dump(mode="json", exclude=RECORDING_FIELDS)
    title = f"# POST /{job.endpoint}"
    rec.static("request", c.text_document(f"{title}: request\n\n{head}{_json_block(request)}"))
    rec.static("response", c.text_document(f"{title}: response\n\n{head}{_json_block(response)}"))


def log_summary(
    rec: Recording, title: str, rows: Sequence[tuple[str, str]], extra: str = "", level: int = 3
) -> None:
    """``/summary``: a heading, a table of ``(quantity, value)`` rows, then ``extra``
    (Markdown). The heading is level 3 by default: the viewer's level 1 takes a sixth of a
    small panel, and the Summary should fit its panel without scrolling."""
    table = "| quantity | value |\n|---|---|\n" + "".join(f"| {k} | {v} |\n" for k, v in rows)
    rec.static("summary", c.text_document(f"{'#' * level} {title}\n\n{table}\n{extra}"))


def log_error(rec: Recording, error: str) -> None:
    """``/error``: why the visuals of this recording could not be drawn."""
    rec.static(
        "error",
        c.text_document(
            f"# The visuals of this recording failed\n\n`{error}`\n\n"
            "The request and the response are in the other documents."
        ),
    )


def g(x: float, digits: int = 6) -> str:
    """A number for the summaries: ``digits`` significant digits."""
    return f"{x:.{digits}g}"


def vec(v: Sequence[float]) -> str:
    return "(" + ", ".join(g(float(x)) for x in v) + ")"
