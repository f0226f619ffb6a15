"""The configured warehouse: the built-in demo, or the JSON file of ``ASRS_WAREHOUSE_FILE``.

Conversions between the wire model (``schemas.warehouse``) and ``core.asrs.warehouse``.
"""

from __future__ import annotations

from pathlib import Path

from core.asrs.warehouse import DEMO_WAREHOUSE, AxisLimits, Crane, Warehouse
from schemas.warehouse import (
    AxisLimitsConfig,
    Box,
    CraneConfig,
    RackFace,
    StructureBody,
    WarehouseConfig,
    WarehouseResponse,
)


class WarehouseFileError(RuntimeError):
    """The warehouse file cannot be read or is not a valid warehouse model."""


def _limits(c: AxisLimitsConfig) -> AxisLimits:
    return AxisLimits(c.max_velocity, c.max_acceleration)


def from_config(cfg: WarehouseConfig) -> Warehouse:
    c = cfg.crane
    crane = Crane(
        travel=_limits(c.travel),
        lift=_limits(c.lift),
        fork=_limits(c.fork),
        load_unload_time=c.load_unload_time,
        mast_half_extents=c.mast_half_extents,
        carriage_half_extents=c.carriage_half_extents,
        fork_half_extents=c.fork_half_extents,
        camera_half_extents=c.camera_half_extents,
        camera_offset=c.camera_offset,
        fork_clearance=c.fork_clearance,
    )
    fields = cfg.model_dump(exclude={"crane"})
    return Warehouse(**fields, crane=crane)


def to_config(w: Warehouse) -> WarehouseConfig:
    c = w.crane

    def limits(a: AxisLimits) -> AxisLimitsConfig:
        return AxisLimitsConfig(max_velocity=a.max_velocity, max_acceleration=a.max_acceleration)

    crane = CraneConfig(
        travel=limits(c.travel),
        lift=limits(c.lift),
        fork=limits(c.fork),
        load_unload_time=c.load_unload_time,
        mast_half_extents=c.mast_half_extents,
        carriage_half_extents=c.carriage_half_extents,
        fork_half_extents=c.fork_half_extents,
        camera_half_extents=c.camera_half_extents,
        camera_offset=c.camera_offset,
        fork_clearance=c.fork_clearance,
    )
    return WarehouseConfig(
        name=w.name,
        bays=w.bays,
        levels=w.levels,
        bay_width=w.bay_width,
        level_height=w.level_height,
        rack_depth=w.rack_depth,
        aisle_width=w.aisle_width,
        upright_width=w.upright_width,
        beam_height=w.beam_height,
        crane=crane,
    )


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
