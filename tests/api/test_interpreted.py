"""While numba compiles, the service answers with the kernels' Python source (service.interpreter).

The helper process runs with ``NUMBA_DISABLE_JIT=1``: its ``@njit`` functions are the plain
Python functions they decorate. Its answers must be the compiled ones: every OpenAPI example of
every endpoint, and a 10,000-obstacle scene of every shape kind (``linear`` maps, margins, 2D
bodies), against the same request computed here by the compiled kernels, bit for bit; and a
domain error raised there reaches the caller as the same error.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import pytest

from core.errors import Infeasible
from schemas.distance import DistanceRequest
from schemas.plan import PlanRequest
from service.endpoints import ENDPOINTS
from service.interpreter import BrokenProcessPool, Interpreter
from service.routes import recorded
from service.routes.recorded import compute
from service.warehouse import load_warehouse
from tests.api.test_distance_scene_arrays import scene_request

WAREHOUSE = load_warehouse(None)
#: difference allowed between interpreted and compiled floats: none (numba compiles without
#: fastmath, so LLVM neither reorders nor contracts the operations the interpreter runs)
TOLERANCE = 0.0


def _jit_disabled() -> tuple[bool, str]:
    """In the helper: numba's switch, and what a GJK kernel is there."""
    from numba.core import config

    from core.geometry import _kernels

    return bool(config.DISABLE_JIT), type(_kernels.gjk).__name__


@pytest.fixture(scope="module")
def interpreter() -> Iterator[Interpreter]:
    helper = Interpreter()
    helper.start()
    helper.started.result(timeout=120)
    yield helper
    helper.stop(wait=False)


def plain(value: Any) -> Any:
    """A computed answer as JSON-like Python: models dumped, numpy arrays as lists."""
    if hasattr(value, "model_dump"):
        value = value.model_dump(mode="json")
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if hasattr(value, "tolist"):
        return plain(value.tolist())
    return value


def differences(a: Any, b: Any, path: str = "") -> Iterator[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            yield f"{path}: keys {sorted(a)} != {sorted(b)}"
        for key in a.keys() & b.keys():
            yield from differences(a[key], b[key], f"{path}.{key}")
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            yield f"{path}: {len(a)} items != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b, strict=False)):
            yield from differences(x, y, f"{path}[{i}]")
    elif isinstance(a, float) and isinstance(b, float):
        if not math.isclose(a, b, rel_tol=TOLERANCE, abs_tol=TOLERANCE):
            yield f"{path}: {a!r} != {b!r}"
    elif a != b or type(a) is not type(b):
        yield f"{path}: {a!r} != {b!r}"


CASES = [
    (name, key, example["value"])
    for name, endpoint in ENDPOINTS.items()
    for key, example in endpoint.examples.items()
]


def test_the_helper_runs_the_kernels_as_python(interpreter: Interpreter) -> None:
    disabled, kind = interpreter.call(_jit_disabled).result(timeout=60)
    assert disabled and kind == "function"
    from core.geometry import _kernels

    assert type(_kernels.gjk).__name__ == "CPUDispatcher"  # here: compiled


@pytest.mark.parametrize(("name", "key", "raw"), CASES, ids=[f"{n}:{k}" for n, k, _ in CASES])
def test_every_example_is_answered_as_compiled(interpreter, name, key, raw) -> None:
    endpoint = ENDPOINTS[name]
    body = endpoint.request.model_validate(raw)
    compiled = plain(endpoint.compute(body, WAREHOUSE))
    interpreted = plain(interpreter.call(_compute_by_name, name, body).result(timeout=300))
    assert not list(differences(interpreted, compiled))[:10]


def _compute_by_name(name: str, body: Any) -> Any:
    from service.interpreter import _compute

    return _compute(name, body, WAREHOUSE)


def test_a_10000_obstacle_scene_of_every_kind_is_answered_as_compiled(interpreter) -> None:
    body = DistanceRequest.model_validate(scene_request(10_000, seed=29, max_distance=2.0))
    compiled = plain(ENDPOINTS["distance"].compute(body, WAREHOUSE))
    interpreted = plain(interpreter.call(_compute_by_name, "distance", body).result(timeout=300))
    assert len(compiled["results"]) > 100  # a scene that lists many, and every kind (seeded)
    assert not list(differences(interpreted, compiled))[:10]


def test_a_domain_error_reaches_the_caller_as_itself(interpreter) -> None:
    body = PlanRequest.model_validate(
        {"current_position": [0.0], "target_position": [10.0], "max_velocity": [1.0],
         "max_acceleration": [1.0], "duration": 1.0}
    )  # fmt: skip
    with pytest.raises(Infeasible) as compiled:
        ENDPOINTS["plan"].compute(body, WAREHOUSE)
    with pytest.raises(Infeasible) as interpreted:
        interpreter.call(_compute_by_name, "plan", body).result(timeout=60)
    assert str(interpreted.value) == str(compiled.value)
    assert interpreted.value.loc == compiled.value.loc


def test_a_stopped_helper_refuses_new_calls() -> None:
    helper = Interpreter()
    helper.start()
    helper.started.result(timeout=120)
    helper.stop(wait=False)
    with pytest.raises(BrokenProcessPool):
        helper.call(_jit_disabled)


PAIR = {
    "a": {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0, 0, 0]},
    "b": {"shape": {"kind": "box", "half_extents": [0.5, 0.25, 0.75]}, "position": [2, 0.3, 0.4]},
}


def test_a_route_answers_through_the_helper_and_here_once_it_is_gone(client, monkeypatch):
    """The route computes in the helper while the warm-up has one; a helper that died leaves
    the request to this process (the same answer), never an error."""
    compiled = client.post("/distance", json=PAIR).json()
    here: list[str] = []

    def counted(endpoint, body, warehouse):
        here.append(endpoint.name)
        return compute(endpoint, body, warehouse)

    monkeypatch.setattr(recorded, "compute", counted)
    helper = Interpreter()
    helper.start()
    helper.started.result(timeout=120)
    warmup = client.app.state.warmup
    warmup.interpreter = helper
    try:
        (process,) = helper.processes
        served = client.post("/distance", json=PAIR)
        assert served.status_code == 200 and served.json()["distance"] == compiled["distance"]
        assert here == []  # computed by the helper, and counted
        registry = client.app.state.metrics.registry
        labels = {"endpoint": "distance"}
        assert registry.get_sample_value("asrs_requests_interpreted_total", labels) == 1.0
        degenerate = {**PAIR, "b": {"shape": {"kind": "convex", "vertices": [[0, 0, 0]] * 2},
                                    "linear": [[0, 0, 0]] * 3, "position": [1, 0, 0]}}  # fmt: skip
        rejected = client.post("/distance", json=degenerate)  # a domain error, from the helper
        assert rejected.status_code == 422 and here == [], rejected.text
        assert registry.get_sample_value("asrs_requests_interpreted_total", labels) == 2.0
        process.kill()
        process.join()
        after = client.post("/distance", json=PAIR)
        assert after.status_code == 200 and after.json()["distance"] == compiled["distance"]
        assert here == ["distance"]  # computed here
    finally:
        warmup.interpreter = None
        helper.stop(wait=False)


def test_a_request_whose_helper_is_killed_by_the_stop_gets_a_503(client) -> None:
    helper = Interpreter()
    helper.start()
    helper.started.result(timeout=120)
    warmup = client.app.state.warmup
    warmup.interpreter = helper
    warmup.stop()  # what the lifespan's shutdown does: the helper killed
    response = client.post("/distance", json=PAIR)
    assert response.status_code == 503, response.text
    assert "stopping" in response.json()["detail"][0]["msg"]
