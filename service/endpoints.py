"""The one registry of recorded endpoints: name -> wire models, computation and drawing.

The routes (``service.routes.recorded`` makes ``POST /<name>`` of each entry), the record of
requests (which endpoints a row may name, how its stored bodies are validated again) and the
renderer (which drawing a recording gets) all read this table (SPEC §13). ``compute`` is a plain
function of the validated request and the configured warehouse; ``inline`` says whether it is
cheap enough for the event loop. ``render`` names the drawing as ``module:function`` so that a
server imports Rerun only when it draws (``service.recording.render`` resolves it).
``summary`` and ``examples`` are the operation's in OpenAPI (its id is the name, ``-`` as
``_``: ``cycle_time``).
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
    #: OpenAPI ``examples`` of the request body: name -> {"summary", "value"} (Swagger UI
    #: offers each in a list; generated clients document them)
    examples: dict[str, dict[str, Any]]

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


def _examples(request: type[BaseModel], *named: tuple[str, str], **extra: dict) -> dict:
    """The request model's own examples (its ``json_schema_extra``: one copy of each), under
    the names and summaries given, in order (one added to the model later gets a plain name),
    then ``extra`` ones given as {"summary", "value"}."""
    values = request.model_config.get("json_schema_extra", {}).get("examples", [])  # type: ignore[union-attr]
    out = {}
    for i, value in enumerate(values):
        key, summary = named[i] if i < len(named) else (f"example_{i + 1}", f"Example {i + 1}")
        out[key] = {"summary": summary, "value": value}
    return out | extra


#: /simulate's slide: the ball meets a wall and slides up it (README, the paper's Fig 7).
_SLIDE = {
    "body": {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0, 0]},
    "goal": [6, 3],
    "speed": 1.0,
    "time_step": 0.05,
    "plane": "xy",
    "on_contact": "slide",
    "obstacles": [{"shape": {"kind": "box", "half_extents": [0.1, 5, 1]}, "position": [3, 0]}],
}


def _endpoint(
    name: str, request: type[BaseModel], response: Any, module: Any, summary: str, examples: dict
):
    return Endpoint(
        name=name,
        request=request,
        response_model=response,
        compute=module.compute,
        inline=module.inline,
        render=f"service.recording.render.{module.__name__.rsplit('.', 1)[1]}:draw",
        summary=summary,
        examples=examples,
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
            _examples(
                CycleTimeRequest,
                ("accelerated_jobs", "A 100 x 30 m rack, with accelerations, handling and jobs"),
                ("warehouse", "The configured warehouse's rack and crane, jobs at locations"),
            ),
        ),
        _endpoint(
            "plan",
            PlanRequest,
            PlanResponse,
            plan,
            "Plan a move of 1 to 16 axes with the n-period trapezoid, sampled",
            _examples(
                PlanRequest,
                ("paper", "The paper's mode: two axes, 8 s, n = 3"),
                ("minimum_time", "Minimum time of a crane's three axes, time-synchronised"),
                ("family", "The family of the paper's Figs 10-12: n from 2 to 10"),
                ("crane", "A crane move between warehouse locations, clearance checked"),
            ),
        ),
        _endpoint(
            "distance",
            DistanceRequest,
            DistancePairResponse | DistanceSceneResponse,
            distance,
            "Distance, closest points and penetration between convex bodies (GJK + EPA)",
            _examples(
                DistanceRequest,
                ("pair", "Two bodies: distance, witnesses, normal"),
                ("scene", "One body among obstacles, those within max_distance listed"),
            ),
        ),
        _endpoint(
            "simulate",
            SimulateRequest,
            SimulateResponse,
            simulate,
            "Move a body toward a goal among obstacles: slide, push, detour or stop",
            _examples(
                SimulateRequest,
                ("detour", "A ball goes around a wall, left or right, whichever is sooner"),
                slide={"summary": "A ball meets a wall and slides up it", "value": _SLIDE},
            ),
        ),
    )
}
