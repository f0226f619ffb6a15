"""What both clients share: the endpoints, their models, the retry policy, the parsing.

Retries: an answer of 503 (the service or a proxy in front of it is not ready) or 429 (too
many requests; its ``Retry-After`` is honoured) is retried, any call; a transport failure is
retried for a call that is safe to repeat: every GET, and any call whose connection could not
even be opened (the request never reached the service). A POST that may have been received is
not sent again: it would be computed and recorded a second time. The delays are exponential
with full jitter: attempt ``k`` waits a uniform random time in ``[0, min(cap, base * 2**k)]``.
"""

from __future__ import annotations

import random
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import httpx
from pydantic import BaseModel, TypeAdapter

from client.errors import ApiError
from schemas.cycle_time import CycleTimeRequest, CycleTimeResponse
from schemas.distance import DistancePairResponse, DistanceRequest, DistanceSceneResponse
from schemas.plan import PlanRequest, PlanResponse
from schemas.recordings import RecordingList
from schemas.simulate import SimulateRequest, SimulateResponse
from schemas.warehouse import WarehouseResponse

#: statuses retried for any call
RETRY_STATUSES = frozenset({429, 503})


@dataclass(frozen=True)
class RetryPolicy:
    """How often and how long to retry (see the module docstring)."""

    attempts: int = 4
    """Tries in all, the first included."""
    base: float = 0.2
    """[s] the first retry's longest wait."""
    cap: float = 5.0
    """[s] the longest wait of any retry."""

    def delay(self, attempt: int, response: httpx.Response | None = None) -> float:
        """[s] the wait before try ``attempt + 1`` (``attempt`` counts from 0)."""
        if response is not None:
            after = response.headers.get("retry-after", "")
            if after.replace(".", "", 1).isdigit():
                return min(float(after), self.cap)
        return random.uniform(0.0, min(self.cap, self.base * 2**attempt))

    def retry_status(self, response: httpx.Response) -> bool:
        return response.status_code in RETRY_STATUSES

    @staticmethod
    def retry_error(method: str, error: httpx.TransportError) -> bool:
        """A transport failure worth another try: any for a GET; a connection that was never
        opened for any call."""
        return method == "GET" or isinstance(error, httpx.ConnectError | httpx.ConnectTimeout)


@dataclass(frozen=True)
class Endpoint:
    """A computing endpoint: its path, request model and response type."""

    path: str
    request: type[BaseModel]
    response: Any

    def body(self, request: BaseModel | Mapping[str, Any]) -> bytes:
        """The request's JSON (a mapping is validated by the model first: errors stay local)."""
        model = request if isinstance(request, BaseModel) else self.request.model_validate(request)
        if not isinstance(model, self.request):
            raise TypeError(f"{self.path} takes a {self.request.__name__}, not {type(model)}")
        return model.model_dump_json(exclude_unset=True).encode()


ENDPOINTS = {
    "cycle_time": Endpoint("/cycle-time", CycleTimeRequest, CycleTimeResponse),
    "plan": Endpoint("/plan", PlanRequest, PlanResponse),
    "distance": Endpoint(
        "/distance", DistanceRequest, DistancePairResponse | DistanceSceneResponse
    ),
    "simulate": Endpoint("/simulate", SimulateRequest, SimulateResponse),
}
_ADAPTERS: dict[Any, TypeAdapter] = {}


def parse(response: httpx.Response, model: Any, method: str, path: str) -> Any:
    """The answer as ``model`` with its ``request_id`` set; :class:`ApiError` if not 2xx."""
    if not response.is_success:
        raise ApiError.from_response(response, method, path)
    adapter = _ADAPTERS.get(model)
    if adapter is None:
        adapter = _ADAPTERS[model] = TypeAdapter(model)
    out = adapter.validate_json(response.content)
    if isinstance(out, BaseModel) and hasattr(out, "_request_id"):
        out._request_id = response.headers.get("x-request-id")
    return out


def listing_params(
    endpoint: str | None,
    status: str | None,
    since: str | None,
    until: str | None,
    page_size: int,
    cursor: str | None,
) -> dict[str, Any]:
    params: dict[str, Any] = {"limit": page_size}
    for name, value in (("endpoint", endpoint), ("status", status), ("since", since),
                        ("until", until), ("cursor", cursor)):  # fmt: skip
        if value is not None:
            params[name] = value
    return params


def unreachable(method: str, path: str, error: Exception) -> ApiError:
    detail = [{"type": "unreachable", "loc": [], "msg": f"{type(error).__name__}: {error}"}]
    return ApiError(None, detail, None, method, path)


def headers(api_key: str | None) -> dict[str, str]:
    return {"authorization": f"Bearer {api_key}"} if api_key else {}


__all__ = ["ENDPOINTS", "RecordingList", "RetryPolicy", "WarehouseResponse"]
