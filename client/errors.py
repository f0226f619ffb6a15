"""The client's one error: an answer that is not a success, or no answer at all."""

from __future__ import annotations

from typing import Any


class ApiError(Exception):
    """The service answered with an error, or could not be reached.

    ``status`` is the HTTP status (None when no answer came), ``detail`` FastAPI's error list
    (``[{"type", "loc", "msg"}, ...]``), ``request_id`` the ``X-Request-Id`` of the answer.
    """

    def __init__(
        self,
        status: int | None,
        detail: list[dict[str, Any]],
        request_id: str | None = None,
        method: str = "",
        path: str = "",
    ) -> None:
        self.status = status
        self.detail = detail
        self.request_id = request_id
        self.method = method
        self.path = path
        what = "; ".join(str(d.get("msg", d.get("type", "error"))) for d in detail) or "error"
        where = f"{method} {path}".strip()
        code = f"HTTP {status}" if status is not None else "no answer"
        rid = f" [request {request_id}]" if request_id else ""
        super().__init__(f"{where}: {code}: {what}{rid}")

    @property
    def types(self) -> list[str]:
        """The ``type`` of each entry of ``detail`` (e.g. ``["greater_than"]``)."""
        return [str(d.get("type")) for d in self.detail]

    @classmethod
    def from_response(cls, response: Any, method: str, path: str) -> ApiError:
        """From an httpx response whose status is not a success."""
        detail: list[dict[str, Any]]
        try:
            body = response.json()
            raw = body.get("detail") if isinstance(body, dict) else None
            if isinstance(raw, list):
                detail = [d if isinstance(d, dict) else {"msg": str(d)} for d in raw]
            else:
                detail = [{"type": "http_error", "loc": [], "msg": str(raw or body)}]
        except ValueError:
            detail = [{"type": "http_error", "loc": [], "msg": response.text[:500]}]
        rid = response.headers.get("x-request-id")
        return cls(response.status_code, detail, rid, method, path)
