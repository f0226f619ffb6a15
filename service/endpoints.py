"""The one registry of recorded endpoints: name -> wire models, computation and drawing.

The routes (``service.routes.recorded`` makes ``POST /<name>`` of each entry), the record of
requests (which endpoints a row may name, how its stored bodies are validated again) and the
renderer (which drawing a recording gets) all read this table (SPEC §13). ``compute`` is a plain
function of the validated request and the configured warehouse; ``inline`` says whether it is
cheap enough for the event loop. ``render`` names the drawing as ``module:function`` so that a
server imports Rerun only when it draws (``service.recording.render`` resolves it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, TypeAdapter

from schemas.cycle_time import CycleTimeRequest, CycleTimeResponse
from schemas.distance import DistancePairResponse, DistanceRequest, DistanceSceneResponse
from schemas.plan import PlanRequest, PlanResponse
from schemas.simulate import SimulateRequest, SimulateResponse
from service.routes import cycle_time, distance, plan, simulate


@dataclass(frozen=True)
class Endpoint:
    """One recorded endpoint: ``POST /<name>``."""

    name: str
    request: type[BaseModel]
    response_model: Any
    compute: Callable[[Any, Any], Any]
    inline: Callable[[Any], bool]
    render: str
    summary: str

    @property
    def path(self) -> str:
        return f"/{self.name}"

    @property
    def response(self) -> TypeAdapter[Any]:
        return _adapter(self.response_model)

    def parse_request(self, raw: bytes) -> BaseModel:
        """A stored request body, validated again by its wire model."""
        return self.request.model_validate_json(raw)

    def parse_response(self, raw: bytes) -> BaseModel:
        """A stored response body (without the recording fields), as its wire model."""
        return self.response.validate_json(raw)


_ADAPTERS: dict[Any, TypeAdapter[Any]] = {}


def _adapter(model: Any) -> TypeAdapter[Any]:
    adapter = _ADAPTERS.get(model)
    if adapter is None:
        adapter = _ADAPTERS[model] = TypeAdapter(model)
    return adapter


def _endpoint(name: str, request: type[BaseModel], response: Any, module: Any, summary: str):
    return Endpoint(
        name=name,
        request=request,
        response_model=response,
        compute=module.compute,
        inline=module.inline,
        render=f"service.recording.render.{module.__name__.rsplit('.', 1)[1]}:draw",
        summary=summary,
    )


ENDPOINTS: dict[str, Endpoint] = {
    e.name: e
    for e in (
        _endpoint(
            "cycle-time",
            CycleTimeRequest,
            CycleTimeResponse,
            cycle_time,
            "Stacker-crane cycle times: single and dual command, FEM 9.851, concrete jobs",
        ),
        _endpoint(
            "plan",
            PlanRequest,
            PlanResponse,
            plan,
            "Plan a move of 1 to 16 axes with the n-period trapezoid, sampled",
        ),
        _endpoint(
            "distance",
            DistanceRequest,
            DistancePairResponse | DistanceSceneResponse,
            distance,
            "Distance, closest points and penetration between convex bodies (GJK + EPA)",
        ),
        _endpoint(
            "simulate",
            SimulateRequest,
            SimulateResponse,
            simulate,
            "Move a body toward a goal among obstacles: slide, push, detour or stop",
        ),
    )
}
