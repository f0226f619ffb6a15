"""The request bodies of bench_http.py, and the in-process profile of a 10,000-obstacle scene.

Cases: the echo route (the reference) with the small /cycle-time body, then /cycle-time (small,
and with 100 jobs), /plan (2 axes, 101 samples: bench_recording's crane move), /distance (a
pair; one box against 1,000 and 10,000 boxes scattered in a 100 x 20 x 30 m aisle, as in
bench_distance.py) and /simulate (Fig 7: a ball slides up a wall).
"""

from __future__ import annotations

import statistics
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import numpy as np
from bench_recording import CYCLE, PLAN


@dataclass(frozen=True)
class Case:
    label: str
    path: str
    body: dict[str, Any]
    duration: float = 1.0  # times the run length of the small cases

    @property
    def slug(self) -> str:
        return "".join(c if c.isalnum() else "-" for c in self.label)


def scene(n: int, seed: int = 0) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    obstacles = [
        {
            "shape": {"kind": "box", "half_extents": rng.uniform(0.2, 1.0, 3).round(3).tolist()},
            "position": rng.uniform([0, 0, 0], [100, 20, 30]).round(4).tolist(),
            "quat_xyzw": rng.normal(size=4).round(5).tolist(),
        }
        for _ in range(n)
    ]
    a = {"shape": {"kind": "box", "half_extents": [0.5, 0.5, 0.5]}, "position": [50, 10, 15]}
    return {"a": a, "obstacles": obstacles}


rng = np.random.default_rng(1)
JOBS = dict(
    CYCLE,
    jobs=[
        {"kind": "single", "location": rng.uniform([0, 0], [100, 30]).round(2).tolist()}
        if k % 2
        else {
            "kind": "dual",
            "store": rng.uniform([0, 0], [100, 30]).round(2).tolist(),
            "retrieve": rng.uniform([0, 0], [100, 30]).round(2).tolist(),
        }
        for k in range(100)
    ],
)
PAIR = {
    "a": {"shape": {"kind": "box", "half_extents": [0.5, 0.4, 0.3]}, "position": [0, 0, 0]},
    "b": {
        "shape": {"kind": "capsule", "radius": 0.2, "half_length": 0.5},
        "position": [1.5, 0.2, 0.1],
        "quat_xyzw": [0.1, 0.2, 0.3, 0.9],
    },
}
FIG7 = {
    "body": {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0, 0]},
    "goal": [6, 3],
    "speed": 1.0,
    "time_step": 0.05,
    "plane": "xy",
    "obstacles": [
        {"shape": {"kind": "box", "half_extents": [0.1, 5.0, 1.0]}, "position": [3, 0, 0]}
    ],
}
SCENE_10K = scene(10_000)

CASES = [
    Case("echo (reference)", "/echo", CYCLE),
    Case("cycle-time, small", "/cycle-time", CYCLE),
    Case("cycle-time, 100 jobs", "/cycle-time", JOBS),
    Case("plan, 2 axes x 101 samples", "/plan", PLAN),
    Case("distance, pair", "/distance", PAIR),
    Case("distance, 1,000 obstacles", "/distance", scene(1_000)),
    Case("distance, 10,000 obstacles", "/distance", SCENE_10K, duration=4.0),
    Case("simulate, Fig 7", "/simulate", FIG7),
]
#: The small requests (the p99 <= 3 x p50 target).
SMALL = {
    "echo (reference)",
    "cycle-time, small",
    "cycle-time, 100 jobs",
    "plan, 2 axes x 101 samples",
    "distance, pair",
    "simulate, Fig 7",
}
#: Requests/s over the echo route's at 32 connections (issue 13).
TARGETS = {"cycle-time, small": 0.5, "distance, pair": 0.5, "plan, 2 axes x 101 samples": 0.4}


def per_body_reference(req: Any) -> dict[str, Any]:
    """The 10,000-obstacle answer as the path before columns computed it: a Body per obstacle
    and one pair query each (tests/api/test_distance_scene_arrays.py does the same)."""
    from core import geometry
    from service.mappers import distance_body_to_core, distance_result_fields

    a = distance_body_to_core(req.a, ("a",))
    pairs = [
        geometry.distance(a, distance_body_to_core(ob, ("obstacles", i)))
        for i, ob in enumerate(req.obstacles)
    ]
    colliding = [i for i, r in enumerate(pairs) if r.colliding]
    nearest = (
        max(colliding, key=lambda i: pairs[i].penetration_depth)
        if colliding
        else min(range(len(pairs)), key=lambda i: pairs[i].distance)
    )
    return {
        "results": [{"index": i, **distance_result_fields(r)} for i, r in enumerate(pairs)],
        "nearest": nearest,
        "min_distance": pairs[nearest].distance,
    }


def _per_body_call(req: Any) -> list[Any]:
    from service.mappers import distance_body_to_core

    shapes: dict = {}
    return [
        distance_body_to_core(ob, ("obstacles", i), shapes) for i, ob in enumerate(req.obstacles)
    ]


def _per_item_response(scene_result: Any) -> Any:
    """The scene response as it was built before columns: a pydantic model per result."""
    from schemas.distance import DistanceSceneResponse
    from service.mappers import distance_result_fields

    return DistanceSceneResponse.model_validate(
        {
            "results": [{"index": i, **distance_result_fields(r)} for i, r in scene_result.results],
            "nearest": scene_result.nearest,
            "min_distance": scene_result.min_distance,
        }
    )


def stage_times(repeats: int = 9) -> dict[str, float]:
    """Medians of the stages of a 10,000-obstacle request in this process, inside the app's
    lifespan (which configures the collector): each repetition runs the request's stages in
    order and lets go of everything before the next, as a server does; then the rows for
    comparison, the same way."""
    import json

    from fastapi.testclient import TestClient

    from core import geometry
    from schemas.distance import DistanceRequest
    from service import mappers
    from service.app import create_app
    from service.deps import encode_result
    from service.settings import Settings

    raw = json.dumps(SCENE_10K).encode()
    geometry.warmup()

    def request(t: dict[str, list[float]]) -> None:
        def timed(stage: str, f: Callable[[], Any]) -> Any:
            t0 = time.perf_counter()
            out = f()
            t.setdefault(stage, []).append((time.perf_counter() - t0) * 1e3)
            return out

        data = timed("parse JSON (json.loads, as FastAPI does)", lambda: json.loads(raw))
        req = timed("validate (DistanceRequest)", lambda: DistanceRequest.model_validate(data))
        call = timed(MAP_REQUEST, lambda: mappers.distance_call(req))
        result = timed(
            "scene query (core)", lambda: geometry.scene_distance(call.a, call.obstacles)
        )
        out = timed(MAP_RESPONSE, lambda: mappers.distance_scene_response(result))
        timed("encode response (orjson)", lambda: encode_result(out))
        timed("encode request for its row (record_and_respond)",
              lambda: req.__pydantic_serializer__.to_json(req))  # fmt: skip
        timed(PER_BODY, lambda: _per_body_call(req))
        timed(PER_ITEM, lambda: _per_item_response(result))
        timed(VALIDATE_JSON, lambda: DistanceRequest.model_validate_json(raw))

    times: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        settings = Settings(
            recordings_dir=Path(tmp), recording_enabled=False, warmup=False, render_workers=0
        )
        with TestClient(create_app(settings)):
            for _ in range(repeats):
                request(times)
    t = {stage: statistics.median(v) for stage, v in times.items()}
    order = [*list(t)[:2], MAP_REQUEST, PER_BODY, *list(t)[3:5], PER_ITEM, *list(t)[5:7]]
    return {stage: t[stage] for stage in [*order, VALIDATE_JSON]}


MAP_REQUEST = "**map request: columns** (distance_call)"
MAP_RESPONSE = "**map response: columns**"
PER_BODY = "map request: per body, *before*"
PER_ITEM = "map response: a model per result, *before*"
VALIDATE_JSON = "*alternative*: parse and validate at once (model_validate_json)"


def scene_profile(base: str) -> dict[str, Any]:
    """The 10,000-obstacle scene: its answer over HTTP against the per-body path, and its
    stages in a fresh process (this one holds the reference and the cases: its collector would
    have far more to traverse than a server's)."""
    import json
    import subprocess
    import sys

    from schemas.distance import DistanceRequest

    raw = json.dumps(SCENE_10K).encode()
    want = per_body_reference(DistanceRequest.model_validate_json(raw))
    got = httpx.post(
        base + "/distance", content=raw, timeout=60, headers={"content-type": "application/json"}
    ).json()
    same = sum(g == w for g, w in zip(got["results"], want["results"], strict=True))
    top = got["nearest"] == want["nearest"] and got["min_distance"] == want["min_distance"]
    out = subprocess.run(
        [sys.executable, __file__], capture_output=True, text=True, check=True
    ).stdout
    stages = json.loads(out.strip().splitlines()[-1])
    return {
        "stages": stages,
        "counted": lambda stage: "*before*" not in stage and "*alternative*" not in stage,
        "mapping": stages[MAP_REQUEST] + stages[MAP_RESPONSE],
        "exact": f"{same:,} of {len(want['results']):,} results identical"
        + (", nearest and min_distance too" if top else ", nearest or min_distance differ"),
        "all_exact": same == len(want["results"]) and top,
    }


if __name__ == "__main__":  # the stage profile, in a process of its own
    import json

    print(json.dumps(stage_times()))
