"""Wire contract of ``/plan``'s ``sweep`` (SPEC §15): a body carried by the plan's axes through a
scene, its certified first contact and least clearance. Units: see ``core.conventions``.

The schema checks each field alone; that ``axes_to_xyz`` names axes the plan has is checked once
the plan is made (``core.motion.path``), as the same 422 shape with ``loc`` under ``sweep``.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from core import conventions as cv
from schemas.common import Coordinate, NonNegativeLength, RequestModel, ResponseModel
from schemas.distance import Body

#: [m] the sweep's tolerance on the wire (core.geometry.sweep's bounds and default, restated so
#: the contract does not import the kernels; tests/api/test_plan_sweep.py checks they match).
MIN_SWEEP_TOLERANCE = 1e-8
MAX_SWEEP_TOLERANCE = 1.0
DEFAULT_SWEEP_TOLERANCE = 1e-6
#: Instants of the drawn clearance curve (``samples``), plus the first contact and the minimum.
CURVE_POINTS = 201

AxisIndex = Annotated[int, Field(strict=True, ge=0, le=cv.MAX_AXES - 1)]
Vector3 = tuple[float, float, float]


class SweepRequest(RequestModel):
    """A convex body carried by up to three axes of the plan, against fixed obstacles.

    At time ``t`` of the plan the body, as given (its ``position``, ``quat_xyzw``, ``linear``),
    is translated by ``offset`` plus the plan's axis values placed on world x, y, z by
    ``axes_to_xyz``; it does not rotate. The sweep covers the move, from 0 to the plan's
    ``duration`` (the last axis's arrival), whatever the sampling asks.
    """

    body: Body = Field(description="the moving body (any /distance body), at zero translation")
    axes_to_xyz: Annotated[list[AxisIndex | None], Field(min_length=1, max_length=3)] = Field(
        default=[0, 2, 1],
        description="the plan axis that moves the body along world x, y, z, in that order "
        "(1 to 3 entries; null or a missing entry: that coordinate is fixed). Default "
        "[0, 2, 1], the crane's [travel x, lift z, fork y]",
    )
    offset: tuple[Coordinate, Coordinate, Coordinate] = Field(
        default=(0.0, 0.0, 0.0),
        description="[m] fixed translation added to the axis values, [x, y, z]",
    )
    obstacles: list[Body] = Field(
        min_length=1,
        max_length=cv.MAX_OBSTACLES,
        description="1 to 10,000 fixed bodies (as in /distance)",
    )
    margin: NonNegativeLength = Field(
        default=0.0,
        description="[m] the clearance required: the first contact is the first instant the "
        "body comes within margin of an obstacle",
    )
    tolerance: float = Field(
        default=DEFAULT_SWEEP_TOLERANCE,
        strict=True,
        allow_inf_nan=False,
        ge=MIN_SWEEP_TOLERANCE,
        le=MAX_SWEEP_TOLERANCE,
        description=f"[m] how close to margin the first contact is located, and how wide the "
        f"certified interval of min_clearance may be; {MIN_SWEEP_TOLERANCE:g} to "
        f"{MAX_SWEEP_TOLERANCE:g}, default {DEFAULT_SWEEP_TOLERANCE:g}",
    )


class SweepSamples(ResponseModel):
    """The clearance over time, for drawing: exact distances at these instants (the guarantee
    does not rest on them)."""

    time: list[float] = Field(
        description=f"[s] {CURVE_POINTS} evenly spaced instants over the move, with "
        "first_contact_time and min_clearance_time inserted, in increasing order"
    )
    clearance: list[float] = Field(description="[m] distance to the nearest obstacle then")
    obstacle: list[int] = Field(description="index of that obstacle")


class SweepOut(ResponseModel):
    """The certified sweep (SPEC §15): no sampling decides it (``core.geometry.sweep``)."""

    first_contact_time: float | None = Field(
        description="[s] the first instant the body comes within margin (+ tolerance) of an "
        "obstacle; before it the body keeps at least margin from every obstacle at every "
        "instant (0: it starts within margin). null: it keeps margin over the whole move"
    )
    first_contact_obstacle: int | None = Field(description="index of that obstacle")
    first_contact_point: Vector3 | None = Field(
        description="[m] the point of that obstacle nearest the body at first_contact_time"
    )
    first_contact_position: Vector3 | None = Field(
        description="[m] where the body's origin is at first_contact_time (its position + "
        "offset + the axis values): draw the body there"
    )
    min_clearance: float = Field(
        description="[m] the least distance found over the whole move (0: touching or "
        "overlapping), reached at min_clearance_time: an upper bound of the true minimum"
    )
    min_clearance_lower_bound: float = Field(
        description="[m] certified: the body is never closer to any obstacle than this; "
        "within tolerance of min_clearance when certified"
    )
    min_clearance_time: float = Field(description="[s]")
    min_clearance_obstacle: int = Field(description="index of the obstacle nearest then")
    certified: bool = Field(
        description="true: both guarantees hold over the whole move. false only when the "
        "evaluation budget ran out: then they hold until certified_until, and "
        "min_clearance_lower_bound is a looser valid bound"
    )
    certified_until: float = Field(
        description="[s] the no-contact guarantee holds before this instant: the duration, "
        "or first_contact_time"
    )
    evaluations: int = Field(description="GJK distance queries the sweep used")
    samples: SweepSamples
