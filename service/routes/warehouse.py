"""``GET /warehouse``: the configured warehouse twin (SPEC §8)."""

from __future__ import annotations

from fastapi import APIRouter, Request

from schemas.warehouse import WarehouseResponse

router = APIRouter(tags=["warehouse"])


@router.get("/warehouse", response_model=WarehouseResponse)
def get_warehouse(request: Request) -> WarehouseResponse:
    """The rack and crane in use: dimensions, limits, and the structure as /distance bodies."""
    return request.app.state.warehouse_description
