"""The asyncio client (:class:`AsyncClient`): the same methods as :class:`client.Client`,
awaited."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator, Mapping
from pathlib import Path
from typing import Any

import httpx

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


class AsyncClient:
    """asrs-motion over HTTP from asyncio code (see :class:`client.Client`)."""

    def __init__(
        self,
        base_url: str = "http://127.0.0.1:8000",
        *,
        api_key: str | None = None,
        timeout: float = 60.0,
        retry: RetryPolicy | None = None,
        transport: httpx.AsyncBaseTransport | None = None,
    ) -> None:
        self.retry = retry or RetryPolicy()
        self._http = httpx.AsyncClient(
            base_url=base_url, headers=headers(api_key), timeout=timeout, transport=transport
        )

    async def __aenter__(self) -> AsyncClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    async def close(self) -> None:
        await self._http.aclose()

    async def _send(self, method: str, path: str, **kwargs: Any) -> httpx.Response:
        for attempt in range(self.retry.attempts):
            last = attempt == self.retry.attempts - 1
            try:
                response = await self._http.request(method, path, **kwargs)
            except httpx.TransportError as exc:
                if last or not self.retry.retry_error(method, exc):
                    raise unreachable(method, path, exc) from exc
                await asyncio.sleep(self.retry.delay(attempt))
                continue
            if last or not self.retry.retry_status(response):
                return response
            await asyncio.sleep(self.retry.delay(attempt, response))
        raise AssertionError("unreachable")

    async def _compute(self, name: str, request: Any) -> Any:
        endpoint = ENDPOINTS[name]
        response = await self._send(
            "POST",
            endpoint.path,
            content=endpoint.body(request),
            headers={"content-type": "application/json"},
        )
        return parse(response, endpoint.response, "POST", endpoint.path)

    async def plan(self, request: PlanRequest | Mapping[str, Any]) -> PlanResponse:
        return await self._compute("plan", request)

    async def cycle_time(self, request: CycleTimeRequest | Mapping[str, Any]) -> CycleTimeResponse:
        return await self._compute("cycle_time", request)

    async def distance(
        self, request: DistanceRequest | Mapping[str, Any]
    ) -> DistancePairResponse | DistanceSceneResponse:
        return await self._compute("distance", request)

    async def simulate(self, request: SimulateRequest | Mapping[str, Any]) -> SimulateResponse:
        return await self._compute("simulate", request)

    async def warehouse(self) -> WarehouseResponse:
        response = await self._send("GET", "/warehouse")
        return parse(response, WarehouseResponse, "GET", "/warehouse")

    async def ready(self) -> bool:
        return (await self._send("GET", "/ready")).status_code == 200

    async def recordings_page(
        self,
        *,
        endpoint: str | None = None,
        status: str | None = None,
        since: str | None = None,
        until: str | None = None,
        page_size: int = 100,
        cursor: str | None = None,
    ) -> RecordingList:
        params = listing_params(endpoint, status, since, until, page_size, cursor)
        response = await self._send("GET", "/recordings", params=params)
        return parse(response, RecordingList, "GET", "/recordings")

    async def recordings(self, **filters: Any) -> AsyncIterator[RecordingInfo]:
        cursor = None
        while True:
            page = await self.recordings_page(**filters, cursor=cursor)
            for item in page.items:
                yield item
            cursor = page.next_cursor
            if cursor is None:
                return

    async def download_recording(self, recording_id: str, path: str | Path) -> Path:
        target = Path(path)
        where = f"/recordings/{recording_id}"
        for attempt in range(self.retry.attempts):
            last = attempt == self.retry.attempts - 1
            try:
                async with self._http.stream("GET", where) as response:
                    if response.is_success:
                        tmp = target.with_name(f".{target.name}.part")
                        try:
                            with open(tmp, "wb") as f:
                                async for chunk in response.aiter_bytes():
                                    f.write(chunk)
                            tmp.replace(target)
                        finally:
                            tmp.unlink(missing_ok=True)
                        return target
                    await response.aread()
                    if last or not self.retry.retry_status(response):
                        raise ApiError.from_response(response, "GET", where)
                    wait = self.retry.delay(attempt, response)
            except httpx.TransportError as exc:
                if last:
                    raise unreachable("GET", where, exc) from exc
                wait = self.retry.delay(attempt)
            await asyncio.sleep(wait)
        raise AssertionError("unreachable")
