"""One table maps errors to HTTP; every error body has FastAPI's shape.

``{"detail": [{"type": ..., "loc": [...], "msg": ...}]}``, for schema violations (422), domain
errors raised by ``core`` (422), the HTTP-level errors (401, 404, 405, 408, 413, 415, 503) and
the unexpected (500). ``msg`` names the field, the value and the bound, and, where a common
mistake is recognised, the fix (:mod:`service.hints`).

=======================  ======  ============================================================
error                    status  when
=======================  ======  ============================================================
RequestValidationError   422     the body breaks the schema (type, bound, missing, extra field,
                                 malformed JSON, NaN/inf, a boolean given as a number), or a
                                 query or header parameter is malformed
core.errors.InvalidInput 422     a precondition the schema cannot express (degenerate geometry,
                                 mismatched list lengths, a location off the rack)
core.errors.Infeasible   422     valid input that no solution satisfies (too short a duration)
missing/wrong API key    401     ``ASRS_API_KEY`` is set and the request lacks it
unknown path / id        404     (a path with or without a trailing slash says which exists)
method not allowed       405     names the methods the path takes
body too slow            408     the body did not arrive within ``ASRS_BODY_TIMEOUT_SECONDS``
body too large           413     the body is over ``ASRS_MAX_BODY_BYTES``
not JSON                 415     a body sent with a content-type other than JSON
overloaded               503     more than ``ASRS_LIMIT_CONCURRENCY`` requests in flight
anything else            500     a bug: logged with the request id, never the input
=======================  ======  ============================================================

An error body is bounded whatever the input: at most ``MAX_ERRORS`` entries (then one entry
counting the rest), echoed inputs and field names cut to a few hundred characters, and every
string made encodable (a lone UTF-16 surrogate is written as its escape, never a 500).
"""

from __future__ import annotations

import json
import logging
import math
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field, ValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException

from core.errors import DomainError, Infeasible, InvalidInput
from service.hints import clean_errors, hint_for

log = logging.getLogger("asrs_motion")

#: Domain error class -> HTTP status. The only place where core errors meet status codes.
DOMAIN_ERROR_STATUS: dict[type[DomainError], int] = {InvalidInput: 422, Infeasible: 422}
#: Entries of one error body at most; the rest are counted in a last entry.
MAX_ERRORS = 20
#: [characters] of an echoed string value, and of a field name in ``loc``
MAX_TEXT = 200
MAX_NAME = 64

#: context pydantic adds that names its internals (a model's class name), not the client's input
_INTERNAL_CTX = frozenset({"class_name"})

_HTTP_TYPES = {
    400: "bad_request",
    401: "unauthorized",
    403: "forbidden",
    404: "not_found",
    405: "method_not_allowed",
    408: "request_timeout",
    413: "body_too_large",
    415: "unsupported_media_type",
    503: "unavailable",
}


class ErrorEntry(BaseModel):
    """One thing wrong with the request."""

    type: str = Field(description="machine-readable kind, e.g. 'greater_than', 'infeasible'")
    loc: list[str | int] = Field(
        description="where: ['body', field, ...], ['query', name], ['header', name], or []"
    )
    msg: str = Field(description="the field, the value and the bound, and the fix if known")
    input: Any = Field(default=None, description="the offending value (shortened)")
    ctx: dict[str, Any] | None = Field(default=None, description="the bound, e.g. {'gt': 0}")


class ErrorBody(BaseModel):
    """Every error answer (FastAPI's shape)."""

    detail: list[ErrorEntry]


_DESCRIPTIONS = {
    400: "a malformed HTTP request (request line, headers or framing), closed after the answer",
    401: "missing or wrong API key (`Authorization: Bearer <key>` or `X-API-Key: <key>`)",
    404: "no such path or recording",
    405: "this path with another method: the `Allow` header names the ones it takes",
    408: "the request's headers did not arrive within ASRS_HEADER_TIMEOUT_SECONDS, or its "
    "body within ASRS_BODY_TIMEOUT_SECONDS",
    413: "the request body is larger than ASRS_MAX_BODY_BYTES",
    415: "the body is not sent as `content-type: application/json`",
    431: "the request line and headers are larger than ASRS_MAX_HEADER_BYTES",
    422: "the request breaks the schema or the domain's rules: each entry names the field, "
    "the value and the bound",
    500: "an internal error (a bug; logged with the request id)",
    503: "overloaded (more requests in flight than ASRS_LIMIT_CONCURRENCY): retry",
}


#: Statuses any request can get before it reaches its operation (``service.http``, the router):
#: declared on every operation.
HTTP_LEVEL_STATUSES = (400, 405, 408, 431, 503)


def error_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` for these error statuses, each with the error body's schema."""
    return {s: {"model": ErrorBody, "description": _DESCRIPTIONS[s]} for s in statuses}


def error_body(type_: str, loc: list[Any], msg: str, **extra: Any) -> dict[str, Any]:
    return {"detail": [{"type": type_, "loc": loc, "msg": msg, **extra}]}


def text(value: str, limit: int = MAX_TEXT) -> str:
    """``value`` cut to ``limit`` characters and encodable as UTF-8 (surrogates escaped)."""
    if len(value) > limit:
        value = value[:limit] + f"... ({len(value)} characters)"
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        value = value.encode("utf-8", "backslashreplace").decode("utf-8")
    return value


def encodable(value: Any, depth: int = 0) -> Any:
    """A JSON-encodable, size-bounded copy of an offending input (NaN and inf become strings)."""
    if depth > 3:
        return "..."
    if isinstance(value, float):
        return value if math.isfinite(value) else repr(value)
    if isinstance(value, bool) or value is None:
        return value
    if isinstance(value, int):
        return value if abs(value) < 10**30 else text(str(value), 40)
    if isinstance(value, str):
        return text(value)
    if isinstance(value, bytes | bytearray):
        return text(bytes(value[:MAX_TEXT]).decode("utf-8", "replace"))
    if isinstance(value, list | tuple):
        head = [encodable(v, depth + 1) for v in value[:8]]
        return head + (["..."] if len(value) > 8 else [])
    if isinstance(value, dict):
        items = list(value.items())[:16]
        return {text(str(k), MAX_NAME): encodable(v, depth + 1) for k, v in items}
    return text(repr(value))


def _describe(value: Any) -> str:
    out = repr(encodable(value))
    return out if len(out) <= 80 else out[:77] + "..."


def _entry(err: dict[str, Any], model: type[BaseModel] | None) -> dict[str, Any]:
    loc = [p if isinstance(p, int) else text(str(p), MAX_NAME) for p in err.get("loc", ())]
    kind = str(err.get("type", "value_error"))
    field = ".".join(str(p) for p in loc[1:]) or loc[0] if loc else "body"
    msg = text(str(err.get("msg", "invalid")), 500)
    ctx = err.get("ctx") or {}
    entry: dict[str, Any] = {"type": kind, "loc": loc}
    if kind == "json_invalid":
        reason = text(str(ctx.get("error") or msg), 200)
        at = f" at character {loc[-1]}" if loc and isinstance(loc[-1], int) else ""
        entry["loc"] = ["body"]
        entry["msg"] = f"body: malformed JSON{at}: {reason}"
        if "hex escape" in reason:
            entry["msg"] += " (a \\uD800-\\uDFFF escape must be one half of a surrogate pair)"
        return entry
    if kind == "value_error" and ctx.get("error"):
        # a rule across fields (model validator): its message already names the fields
        entry["msg"] = f"{field}: {text(str(ctx['error']), 500)}"
        return entry
    if "input" in err and kind != "missing":
        entry["msg"] = f"{field}: {msg} (got {_describe(err['input'])})"
        entry["input"] = encodable(err["input"])
    else:
        entry["msg"] = f"{field}: {msg}"
    hint = hint_for(kind, err.get("loc", ()), model, ctx)
    if hint:
        entry["msg"] += f"; {hint}"
    ctx = {k: v for k, v in ctx.items() if k not in _INTERNAL_CTX}
    if ctx:
        entry["ctx"] = {
            text(str(k), MAX_NAME): encodable(v if not isinstance(v, Exception) else str(v))
            for k, v in ctx.items()
        }
    return entry


def validation_detail(
    errors: list[dict[str, Any]], model: type[BaseModel] | None = None, total: int | None = None
) -> list[dict[str, Any]]:
    """Pydantic errors -> at most ``MAX_ERRORS`` entries naming the field, the value and the
    bound (and the fix when a hint knows it), then one entry counting the others.

    ``errors`` may be only the first of ``total`` errors (``service.routes.recorded`` reads no
    more than it reports); ``model`` is the request model, for the hints.
    """
    total = len(errors) if total is None else total
    examined = errors[: 4 * MAX_ERRORS]
    cleaned = clean_errors(examined, model)
    out = [_entry(err, model) for err in cleaned[:MAX_ERRORS]]
    # entries not shown, and errors not even examined (a union's other branches are not more)
    more = len(cleaned) - len(out) + total - len(examined)
    if more > 0:
        out.append(
            {
                "type": "too_many_errors",
                "loc": ["body"],
                "msg": f"and {more} more errors, not shown ({MAX_ERRORS} at most are)",
            }
        )
    return out


class RequestInvalid(RequestValidationError):
    """A request that broke its model, its answer's entries already made where it was
    validated (in the thread pool for a large body)."""

    def __init__(self, detail: list[dict[str, Any]]) -> None:
        super().__init__(detail)
        self.detail = detail


def first_errors(exc: ValidationError, prefix: tuple[str, ...] = ("body",)) -> list[dict]:
    """The first errors of ``exc`` (enough to report), ``loc`` under ``prefix``.

    A body of 10^6 bad numbers holds 10^6 errors: ``exc.errors()`` would build a Python dict
    for each (seconds, and a gigabyte); the JSON pydantic writes of them costs a tenth of that,
    and only its first entries are decoded.
    """
    count = exc.error_count()
    want = 4 * MAX_ERRORS
    if count <= want:
        errors = exc.errors(include_url=False)
    else:
        raw, errors, at = exc.json(include_url=False), [], 1
        decoder = json.JSONDecoder()
        while len(errors) < want:
            entry, at = decoder.raw_decode(raw, at)
            errors.append(entry)
            at += 1  # the comma
    return [{**e, "loc": (*prefix, *e.get("loc", ()))} for e in errors]


def error_response(
    body: dict[str, Any], status: int, headers: dict[str, str] | None = None
) -> JSONResponse:
    return JSONResponse(body, status_code=status, headers=headers)


async def _on_validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
    if isinstance(exc, RequestInvalid):
        return error_response({"detail": exc.detail}, 422)
    errors = list(exc.errors())
    return error_response({"detail": validation_detail(errors)}, 422)


async def _on_domain_error(request: Request, exc: DomainError) -> JSONResponse:
    status = next((code for cls, code in DOMAIN_ERROR_STATUS.items() if isinstance(exc, cls)), 422)
    loc = ["body", *(p if isinstance(p, int) else text(str(p), MAX_NAME) for p in exc.loc)]
    return error_response(error_body(exc.type, loc, text(exc.message, 2000)), status)


def _route_exists(request: Request, path: str) -> bool:
    from starlette.routing import Match

    scope = {**request.scope, "path": path, "method": "GET"}
    return any(r.matches(scope)[0] != Match.NONE for r in request.app.router.routes)


def _http_message(request: Request, exc: StarletteHTTPException) -> str:
    path = text(request.url.path, MAX_NAME)
    method = request.scope.get("state", {}).get("method") or request.scope.get("method", "GET")
    if exc.status_code == 404 and exc.detail == "Not Found":
        other = path.rstrip("/") if path.endswith("/") else path + "/"
        if other and other != path and _route_exists(request, other):
            return f"no route {path}: did you mean {other}?"
        return f"no route {method} {path} (the API is described at /docs)"
    if exc.status_code == 405:
        allowed = (exc.headers or {}).get("Allow", "")
        return f"{method} is not allowed on {path}: use {allowed or 'another method'}"
    return text(str(exc.detail), 500)


async def _on_http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
    if isinstance(exc.detail, list):
        body: dict[str, Any] = {"detail": exc.detail}
    else:
        type_ = _HTTP_TYPES.get(exc.status_code, "http_error")
        body = error_body(type_, [], _http_message(request, exc))
    return error_response(body, exc.status_code, exc.headers)


async def _on_unexpected(request: Request, exc: Exception) -> JSONResponse:
    state = request.scope.get("state", {})
    log.exception(
        "unhandled error on %s %s (request %s, correlation id %s)",
        request.method,
        request.url.path,
        state.get("request_id"),
        state.get("correlation_id"),
    )
    return error_response(error_body("internal_error", [], "internal error"), 500)


def install_error_handlers(app: FastAPI) -> None:
    """Register the table above on ``app``."""
    app.add_exception_handler(RequestValidationError, _on_validation_error)
    for cls in DOMAIN_ERROR_STATUS:
        app.add_exception_handler(cls, _on_domain_error)
    app.add_exception_handler(DomainError, _on_domain_error)
    app.add_exception_handler(StarletteHTTPException, _on_http_error)
    app.add_exception_handler(Exception, _on_unexpected)
