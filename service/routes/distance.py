"""``POST /distance``: GJK distance / EPA penetration for a pair, or one body against a scene.

Thin adapter: parse (``schemas.distance``) -> map (``service.mappers``) -> ``core.geometry`` ->
record -> map back. Bad geometry is raised by core as ``InvalidInput`` (422 via the error table);
non-convergence is a ``status`` in the result, never an error.
"""

from __future__ import annotations

from fastapi import APIRouter, Request, Response

from core import geometry
from schemas.distance import DistancePairResponse, DistanceRequest, DistanceSceneResponse
from service.deps import RecorderDep, record_and_respond
from service.mappers import distance_call, distance_pair_response, distance_scene_response

router = APIRouter(tags=["distance"])


@router.post(
    "/distance",
    response_model=DistancePairResponse | DistanceSceneResponse,
    summary="Distance, closest points and penetration between convex bodies (GJK + EPA)",
)
def distance(body: DistanceRequest, request: Request, recorder: RecorderDep) -> Response:
    """With ``b``: one pair, the result at the top level. With ``obstacles``: ``a`` against each
    (results in input order, or only those within ``max_distance``), plus ``nearest`` and
    ``min_distance`` over all obstacles (among colliding ones the deepest is nearest)."""
    call = distance_call(body)
    out: DistancePairResponse | DistanceSceneResponse
    if call.b is not None:
        out = distance_pair_response(geometry.distance(call.a, call.b, **call.options))
    else:
        scene = geometry.scene_distance(
            call.a, call.obstacles, max_distance=call.max_distance, **call.options
        )
        out = distance_scene_response(scene)
    return record_and_respond(request, recorder, "distance", body, out)
