"""``POST /distance``: GJK distance / EPA penetration for a pair, or one body against a scene.

Thin adapter: parse (``schemas.distance``) -> map (``service.mappers``) -> ``core.geometry`` ->
map back (a scene as columns both ways; the response a mapping in the shape of
``DistancePairResponse`` or ``DistanceSceneResponse``). Bad geometry is raised by core as
``InvalidInput`` (422 via the error table); non-convergence is a ``status`` in the result, never
an error. ``compute`` and ``inline`` are this endpoint's entries in the registry
(``service.endpoints``), which serves the route.
"""

from __future__ import annotations

from typing import Any

from core import geometry
from core.geometry.warmup import is_warm
from schemas.distance import DistanceRequest
from service.mappers import distance_call, distance_pair_response, distance_scene_response

#: Scenes up to this many obstacles are computed on the event loop.
INLINE_OBSTACLES = 100


def inline(body: DistanceRequest) -> bool:
    """A pair or a small scene takes microseconds, less than the hop to the thread pool; large
    scenes (up to 10,000 bodies, tens of milliseconds) must not hold the event loop, nor does
    any request before the GJK kernels are in (with an empty numba cache the first one would
    compile them for tens of seconds, on the loop, and /health with it)."""
    small = body.obstacles is None or len(body.obstacles) <= INLINE_OBSTACLES
    return small and is_warm()


def compute(body: DistanceRequest, warehouse: object = None) -> dict[str, Any]:
    """With ``b``: one pair, the result at the top level. With ``obstacles``: ``a`` against each
    (results in input order, or only those within ``max_distance``), plus ``nearest`` and
    ``min_distance`` over all obstacles (among colliding ones the deepest is nearest)."""
    call = distance_call(body)
    if call.b is not None:
        return distance_pair_response(geometry.distance(call.a, call.b, **call.options))
    scene = geometry.scene_distance(
        call.a, call.obstacles, max_distance=call.max_distance, **call.options
    )
    return distance_scene_response(scene)
