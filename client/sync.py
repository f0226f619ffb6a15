"""The blocking client (:class:`Client`)."""

from __future__ import annotations

import time
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import httpx
from pydantic import BaseModel

from client.errors import ApiError
from client.policy import (
    ENDPOINTS,
    RecordingList,
    RetryPolicy,
    WarehouseResponse,
    headers,
    listing_params,
    parse,
    unreachable,
)
from schemas.cycle_time import CycleTimeRequest, CycleTimeResponse
from schemas.distance import DistancePairResponse, DistanceRequest, DistanceSceneResponse
from schemas.plan import PlanRequest, PlanResponse
from schemas.recordings import RecordingInfo
from schemas.simulate import SimulateRequest, SimulateResponse

Body = BaseModel | Mapping[str, Any]


class Client:
    """asrs-motion over HTTP, one method per endpoint (see the package docstring).

    ``base_url`` e.g. ``http://127.0.0.1:8000``; ``api_key`` is sent as ``Authorization:
    Bearer``; ``timeout`` [s] per request; ``retry`` the :class:`RetryPolicy`.
    """

    def __init__(
        self,
        base_url: str = "http://127.0.0.1:8000",
        *,
        api_key: str | None = None,
        timeout: float = 60.0,
        retry: RetryPolicy | None = None,
        transport: httpx.BaseTransport | None = None,
    ) -> None:
        self.retry = retry or RetryPolicy()
        self._http = httpx.Client(
            base_url=base_url, headers=headers(api_key), timeout=timeout, transport=transport
        )

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._http.close()

    # -- transport ----------------------------------------------------------------------------

    def _send(self, method: str, path: str, **kwargs: Any) -> httpx.Response:
        """One call with the retry policy; the last answer (or :class:`ApiError`)."""
        for attempt in range(self.retry.attempts):
            last = attempt == self.retry.attempts - 1
            try:
                response = self._http.request(method, path, **kwargs)
            except httpx.TransportError as exc:
                if last or not self.retry.retry_error(method, exc):
                    raise unreachable(method, path, exc) from exc
                time.sleep(self.retry.delay(attempt))
                continue
            if last or not self.retry.retry_status(response):
                return response
            time.sleep(self.retry.delay(attempt, response))
        raise AssertionError("unreachable")  # the loop returns or raises

    def _compute(self, name: str, request: Body) -> Any:
        endpoint = ENDPOINTS[name]
        response = self._send(
            "POST",
            endpoint.path,
            content=endpoint.body(request),
            headers={"content-type": "application/json"},
        )
        return parse(response, endpoint.response, "POST", endpoint.path)

    # -- the endpoints ------------------------------------------------------------------------

    def plan(self, request: PlanRequest | Mapping[str, Any]) -> PlanResponse:
        """``POST /plan``."""
        return self._compute("plan", request)

    def cycle_time(self, request: CycleTimeRequest | Mapping[str, Any]) -> CycleTimeResponse:
        """``POST /cycle-time``."""
        return self._compute("cycle_time", request)

    def distance(
        self, request: DistanceRequest | Mapping[str, Any]
    ) -> DistancePairResponse | DistanceSceneResponse:
        """``POST /distance``: a pair's result, or a scene's (with ``obstacles``)."""
        return self._compute("distance", request)

    def simulate(self, request: SimulateRequest | Mapping[str, Any]) -> SimulateResponse:
        """``POST /simulate``."""
        return self._compute("simulate", request)

    def warehouse(self) -> WarehouseResponse:
        """``GET /warehouse``: the configured rack and crane."""
        return parse(self._send("GET", "/warehouse"), WarehouseResponse, "GET", "/warehouse")

    def ready(self) -> bool:
        """Whether ``GET /ready`` says the service is ready."""
        return self._send("GET", "/ready").status_code == 200

    # -- recordings ---------------------------------------------------------------------------

    def recordings_page(
        self,
        *,
        endpoint: str | None = None,
        status: str | None = None,
        since: str | None = None,
        until: str | None = None,
        page_size: int = 100,
        cursor: str | None = None,
    ) -> RecordingList:
        """One page of ``GET /recordings``, newest first."""
        params = listing_params(endpoint, status, since, until, page_size, cursor)
        response = self._send("GET", "/recordings", params=params)
        return parse(response, RecordingList, "GET", "/recordings")

    def recordings(self, **filters: Any) -> Iterator[RecordingInfo]:
        """Every recording matching ``filters`` (those of :meth:`recordings_page`), newest
        first, page after page."""
        cursor = None
        while True:
            page = self.recordings_page(**filters, cursor=cursor)
            yield from page.items
            cursor = page.next_cursor
            if cursor is None:
                return

    def download_recording(self, recording_id: str, path: str | Path) -> Path:
        """Stream the ``.rrd`` of ``recording_id`` to ``path`` (written under a temporary name,
        renamed when complete); the path."""
        target = Path(path)
        where = f"/recordings/{recording_id}"
        for attempt in range(self.retry.attempts):
            last = attempt == self.retry.attempts - 1
            try:
                with self._http.stream("GET", where) as response:
                    if response.is_success:
                        return _save(response.iter_bytes(), target)
                    response.read()
                    if last or not self.retry.retry_status(response):
                        raise ApiError.from_response(response, "GET", where)
                    wait = self.retry.delay(attempt, response)
            except httpx.TransportError as exc:
                if last:
                    raise unreachable("GET", where, exc) from exc
                wait = self.retry.delay(attempt)
            time.sleep(wait)
        raise AssertionError("unreachable")


def _save(chunks: Any, target: Path) -> Path:
    tmp = target.with_name(f".{target.name}.part")
    try:
        with open(tmp, "wb") as f:
            for chunk in chunks:
                f.write(chunk)
        tmp.replace(target)
    finally:
        tmp.unlink(missing_ok=True)
    return target
