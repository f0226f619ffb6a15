"""The one registry of recorded endpoints: name -> wire models, computation and rendering.

The routes, the recording store (what a row's ``endpoint`` may be, how its bodies are parsed
back) and the renderer (which drawing a recording gets) all read this table (SPEC §13).
``render`` names the drawing function as ``module:function`` so that the server imports Rerun
only when it renders (``service.recording.render`` resolves it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, TypeAdapter

from schemas.cycle_time import CycleTimeRequest, CycleTimeResponse
from schemas.distance import DistancePairResponse, DistanceRequest, DistanceSceneResponse
from schemas.plan import PlanRequest, PlanResponse
from schemas.simulate import SimulateRequest, SimulateResponse


@dataclass(frozen=True)
class Endpoint:
    """One recorded endpoint: ``POST /<name>``."""

    name: str
    request: type[BaseModel]
    response: TypeAdapter[Any]
    render: str

    @property
    def path(self) -> str:
        return f"/{self.name}"

    def parse_request(self, raw: bytes) -> BaseModel:
        """A stored request body, validated again by its wire model."""
        return self.request.model_validate_json(raw)

    def parse_response(self, raw: bytes) -> BaseModel:
        """A stored response body (without the recording fields), as its wire model."""
        return self.response.validate_json(raw)


def _endpoint(name: str, request: type[BaseModel], response: Any, render: str) -> Endpoint:
    return Endpoint(name, request, TypeAdapter(response), f"service.recording.render.{render}")


ENDPOINTS: dict[str, Endpoint] = {
    e.name: e
    for e in (
        _endpoint("cycle-time", CycleTimeRequest, CycleTimeResponse, "cycle_time:draw"),
        _endpoint("plan", PlanRequest, PlanResponse, "plan:draw"),
        _endpoint(
            "distance",
            DistanceRequest,
            DistancePairResponse | DistanceSceneResponse,
            "distance:draw",
        ),
        _endpoint("simulate", SimulateRequest, SimulateResponse, "simulate:draw"),
    )
}
