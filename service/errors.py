"""One table maps errors to HTTP; every error body has FastAPI's shape.

``{"detail": [{"type": ..., "loc": [...], "msg": ...}]}``, for schema violations (422), domain
errors raised by ``core`` (422), and the HTTP-level errors of Starlette (401, 404, 405, 413).

=======================  ======  ============================================================
error                    status  when
=======================  ======  ============================================================
RequestValidationError   422     the body breaks the schema (type, bound, missing, extra field,
                                 malformed JSON, NaN/inf, a boolean given as a number)
core.errors.InvalidInput 422     a precondition the schema cannot express (degenerate geometry,
                                 mismatched list lengths, a location off the rack)
core.errors.Infeasible   422     valid input that no solution satisfies (too short a duration)
body too large           413     the body is over ``ASRS_MAX_BODY_BYTES``
missing/wrong API key    401     ``ASRS_API_KEY`` is set and the request lacks it
unknown path / id        404
=======================  ======  ============================================================
"""

from __future__ import annotations

import logging
import math
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from core.errors import DomainError, Infeasible, InvalidInput

log = logging.getLogger("asrs_motion")

#: Domain error class -> HTTP status. The only place where core errors meet status codes.
DOMAIN_ERROR_STATUS: dict[type[DomainError], int] = {InvalidInput: 422, Infeasible: 422}

_HTTP_TYPES = {
    400: "bad_request",
    401: "unauthorized",
    403: "forbidden",
    404: "not_found",
    405: "method_not_allowed",
    413: "body_too_large",
    415: "unsupported_media_type",
}


def error_body(type_: str, loc: list[Any], msg: str, **extra: Any) -> dict[str, Any]:
    return {"detail": [{"type": type_, "loc": loc, "msg": msg, **extra}]}


def _encodable(value: Any, depth: int = 0) -> Any:
    """A JSON-encodable, size-bounded copy of an offending input (NaN and inf become strings)."""
    if depth > 3:
        return "..."
    if isinstance(value, float):
        return value if math.isfinite(value) else repr(value)
    if isinstance(value, bool | int | str) or value is None:
        return value if not isinstance(value, str) or len(value) <= 200 else value[:200] + "..."
    if isinstance(value, list | tuple):
        head = [_encodable(v, depth + 1) for v in value[:8]]
        return head + (["..."] if len(value) > 8 else [])
    if isinstance(value, dict):
        items = list(value.items())[:16]
        return {str(k): _encodable(v, depth + 1) for k, v in items}
    return repr(value)[:200]


def _describe(value: Any) -> str:
    text = repr(_encodable(value))
    return text if len(text) <= 80 else text[:77] + "..."


def validation_detail(errors: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Pydantic errors -> FastAPI entries whose ``msg`` names the field, the value and the bound."""
    out = []
    for err in errors:
        loc = [p if isinstance(p, int | str) else str(p) for p in err.get("loc", ())]
        field = ".".join(str(p) for p in loc[1:]) or "body"
        msg = str(err.get("msg", "invalid"))
        entry: dict[str, Any] = {"type": err.get("type", "value_error"), "loc": loc}
        if err.get("type") == "json_invalid":
            reason = (err.get("ctx") or {}).get("error", "")
            entry["loc"] = ["body"]
            entry["msg"] = f"body: malformed JSON at character {loc[-1]}: {reason}"
            out.append(entry)
            continue
        if err.get("type") == "value_error" and (err.get("ctx") or {}).get("error"):
            # a rule across fields (model validator): its message already names the fields
            entry["msg"] = f"{field}: {err['ctx']['error']}"
            out.append(entry)
            continue
        if "input" in err and err.get("type") not in ("missing", "json_invalid"):
            entry["msg"] = f"{field}: {msg} (got {_describe(err['input'])})"
            entry["input"] = _encodable(err["input"])
        else:
            entry["msg"] = f"{field}: {msg}"
        ctx = err.get("ctx")
        if ctx:
            entry["ctx"] = {
                str(k): _encodable(v if not isinstance(v, Exception) else str(v))
                for k, v in ctx.items()
            }
        out.append(entry)
    return out


async def _on_validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
    return JSONResponse({"detail": validation_detail(list(exc.errors()))}, status_code=422)


async def _on_domain_error(request: Request, exc: DomainError) -> JSONResponse:
    status = next((code for cls, code in DOMAIN_ERROR_STATUS.items() if isinstance(exc, cls)), 422)
    return JSONResponse(error_body(exc.type, ["body", *exc.loc], exc.message), status_code=status)


async def _on_http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
    if isinstance(exc.detail, list):
        body: dict[str, Any] = {"detail": exc.detail}
    else:
        type_ = _HTTP_TYPES.get(exc.status_code, "http_error")
        body = error_body(type_, [], str(exc.detail))
    return JSONResponse(body, status_code=exc.status_code, headers=exc.headers)


async def _on_unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.exception("unhandled error on %s %s", request.method, request.url.path)
    return JSONResponse(error_body("internal_error", [], "internal error"), status_code=500)


def install_error_handlers(app: FastAPI) -> None:
    """Register the table above on ``app``."""
    app.add_exception_handler(RequestValidationError, _on_validation_error)
    for cls in DOMAIN_ERROR_STATUS:
        app.add_exception_handler(cls, _on_domain_error)
    app.add_exception_handler(DomainError, _on_domain_error)
    app.add_exception_handler(StarletteHTTPException, _on_http_error)
    app.add_exception_handler(Exception, _on_unexpected)
