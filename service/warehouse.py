"""The configured warehouse: the built-in demo, or the JSON file of ``ASRS_WAREHOUSE_FILE``.

Conversions between the wire model (``schemas.warehouse``) and ``core.asrs.warehouse``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from core.asrs.warehouse import DEMO_WAREHOUSE, AxisLimits, Crane, Warehouse
from schemas.warehouse import Box, RackFace, StructureBody, WarehouseConfig, WarehouseResponse


class WarehouseFileError(RuntimeError):
    """The warehouse file cannot be read or is not a valid warehouse model."""


def from_config(cfg: WarehouseConfig) -> Warehouse:
    """Wire model -> core (same field names on both sides)."""
    crane = cfg.crane.model_dump()
    for axis in ("travel", "lift", "fork"):
        crane[axis] = AxisLimits(**crane[axis])
    return Warehouse(**cfg.model_dump(exclude={"crane"}), crane=Crane(**crane))


def to_config(w: Warehouse) -> WarehouseConfig:
    """Core -> wire model (same field names on both sides)."""
    return WarehouseConfig.model_validate(dataclasses.asdict(w))


def load_warehouse(path: Path | None) -> Warehouse:
    """The warehouse of the settings: the demo when ``path`` is None.

    Raises
    ------
    WarehouseFileError
        The file is missing, is not JSON, or breaks the model; the message says where.
    """
    if path is None:
        return DEMO_WAREHOUSE
    from pydantic import ValidationError

    from core.errors import DomainError

    try:
        cfg = WarehouseConfig.model_validate_json(Path(path).read_bytes())
        return from_config(cfg)
    except OSError as exc:
        raise WarehouseFileError(f"ASRS_WAREHOUSE_FILE {path}: {exc}") from exc
    except ValidationError as exc:
        raise WarehouseFileError(
            f"ASRS_WAREHOUSE_FILE {path} is not a valid warehouse: {exc}"
        ) from exc
    except DomainError as exc:
        raise WarehouseFileError(
            f"ASRS_WAREHOUSE_FILE {path}: {'.'.join(map(str, exc.loc))}: {exc}"
        ) from exc


def describe(w: Warehouse) -> WarehouseResponse:
    return WarehouseResponse(
        config=to_config(w),
        rack=RackFace(length=w.length, height=w.height),
        io_point=(0.0, 0.0),
        structure=[
            StructureBody(name=p.name, shape=Box(half_extents=p.half_extents), position=p.center)
            for p in w.structure()
        ],
    )
