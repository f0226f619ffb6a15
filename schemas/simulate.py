"""Wire contract of ``POST /simulate`` (SPEC §7). Units: see ``core.conventions``."""

from __future__ import annotations

from typing import Literal

from pydantic import ConfigDict, Field, model_validator

from core import conventions as cv
from schemas.common import (
    Coordinate,
    Count,
    Duration,
    Flag,
    RecordedResponse,
    RequestModel,
    ResponseModel,
    Speed,
)
from schemas.distance import Body

MAX_STEPS = 20_000
DEFAULT_MAX_STEPS = 5_000


class SimObstacle(Body):
    """An obstacle: a body that is fixed (default) or pushed by the moving body."""

    pushable: Flag = Field(default=False, description="moved by the body that pushes it")


_EXAMPLE = {
    "body": {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0, 0]},
    "goal": [6, 0],
    "speed": 1.0,
    "time_step": 0.05,
    "plane": "xy",
    "on_contact": "detour",
    "obstacles": [
        {"shape": {"kind": "box", "half_extents": [0.2, 1.0, 0.5]}, "position": [3, 0.4]}
    ],
}


class SimulateRequest(RequestModel):
    """A body moving toward a goal among obstacles."""

    model_config = ConfigDict(json_schema_extra={"examples": [_EXAMPLE]})

    body: Body = Field(description="the moving body (it translates; its orientation stays)")
    goal: list[Coordinate] = Field(
        min_length=2, max_length=3, description="[m] goal of the body's origin ([x, y] → z = 0)"
    )
    speed: Speed = Field(description="[m/s]")
    time_step: Duration | None = Field(
        default=None,
        description="[s] sampling period; default: the straight path divided in `steps`",
    )
    steps: Count | None = Field(
        default=None,
        ge=1,
        le=MAX_STEPS,
        description="number of steps of the straight path (instead of time_step; default 200)",
    )
    max_steps: Count = Field(
        default=DEFAULT_MAX_STEPS,
        ge=1,
        le=MAX_STEPS,
        description=f"bound on the steps simulated (at most {MAX_STEPS})",
    )
    obstacles: list[SimObstacle] = Field(default_factory=list, max_length=cv.MAX_OBSTACLES)
    plane: Literal["xy", "xz", "yz"] | None = Field(
        default=None, description="lock the third coordinate (the camera moves in x, y only)"
    )
    on_contact: Literal["slide", "push", "detour", "stop"] = Field(
        default="slide",
        description="slide along (Fig 7), push pushables (Fig 8), go around left or right "
        "(Fig 9), or stop",
    )
    tolerance: float = Field(
        default=1e-6,
        strict=True,
        allow_inf_nan=False,
        ge=1e-12,
        le=1e-2,
        description="[m] GJK tolerance; bodies that meet keep a gap of 10 × tolerance",
    )

    @model_validator(mode="after")
    def _one_step_rule(self) -> SimulateRequest:
        if self.time_step is not None and self.steps is not None:
            raise ValueError("give time_step or steps, not both")
        return self


class Sample(ResponseModel):
    time: list[float] = Field(description="[s]")
    position: list[tuple[float, float, float]] = Field(description="[m] the body's origin")


class ContactOut(ResponseModel):
    time: float = Field(description="[s] when the contact began")
    obstacle: int = Field(description="index of the obstacle in the request")
    point: tuple[float, float, float] = Field(description="[m] contact point on the obstacle")
    normal: tuple[float, float, float] = Field(description="unit normal from body to obstacle")


class SimulateResponse(RecordedResponse):
    reached: bool
    reason: Literal["reached", "blocked", "stuck", "max_steps"]
    blocking_obstacle: int | None = Field(description="the obstacle that blocked, if any")
    detour_side: Literal["left", "right"] | None = Field(
        description="with detour: the side taken (null when no obstacle was met)"
    )
    duration: float = Field(description="[s] time of the last sample")
    distance_travelled: float = Field(description="[m] length of the path")
    min_clearance: float | None = Field(
        description="[m] least distance seen to a fixed obstacle within reach (null: none near)"
    )
    time_step: float = Field(description="[s] the sampling period used")
    path: Sample
    contacts: list[ContactOut]
    obstacle_positions: list[tuple[float, float, float]] = Field(
        description="[m] final positions of the obstacles, in request order"
    )
