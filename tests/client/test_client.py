"""The typed client against a real server: every endpoint, errors, retries, paging, download,
and an install without the service's dependencies."""

from __future__ import annotations

import asyncio
import re
import subprocess
import sys

import pytest

from client import ApiError, AsyncClient, Client, RetryPolicy
from schemas.cycle_time import CycleTimeRequest, CycleTimeResponse
from schemas.distance import DistancePairResponse, DistanceRequest, DistanceSceneResponse
from schemas.plan import PlanRequest, PlanResponse
from schemas.simulate import SimulateRequest, SimulateResponse
from tests.recording import rrd
from tests.servers import ROOT, Service

RID = re.compile(r"^[0-9a-f]{32}$")
PLAN = PlanRequest(current_position=[0, 0], target_position=[10, 4], max_velocity=[2, 1],
                   max_acceleration=[1, 1])  # fmt: skip
CYCLE = CycleTimeRequest.model_validate(
    {"rack": {"length": 100, "height": 30}, "max_velocity": {"horizontal": 3, "vertical": 1}}
)
BOX = {"kind": "box", "half_extents": [0.5, 0.5, 0.5]}
PAIR = DistanceRequest.model_validate(
    {"a": {"shape": BOX, "position": [0, 0, 0]}, "b": {"shape": BOX, "position": [3, 0, 0]}}
)
SCENE = DistanceRequest.model_validate(
    {"a": {"shape": BOX, "position": [0, 0, 0]},
     "obstacles": [{"shape": BOX, "position": [x, 0, 0]} for x in (3, 5, -4)]}
)  # fmt: skip
SIMULATE = SimulateRequest.model_validate(
    {"body": {"shape": {"kind": "sphere", "radius": 0.5}, "position": [0, 0]}, "goal": [6, 3],
     "speed": 1.0, "time_step": 0.05, "plane": "xy", "on_contact": "slide",
     "obstacles": [{"shape": {"kind": "box", "half_extents": [0.1, 5, 1]}, "position": [3, 0]}]}
)  # fmt: skip


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("client")
    service = Service(tmp / "log", ASRS_RECORDINGS_DIR=str(tmp / "rec"))
    try:
        yield service
    finally:
        service.stop()


def test_every_endpoint_round_trips_typed(server):
    with Client(server.base) as api:
        plan = api.plan(PLAN)
        # axis 0 limits the move: |D|/v + v/a = 10/2 + 2/1 (SPEC §4)
        assert isinstance(plan, PlanResponse) and plan.duration == pytest.approx(7.0)
        assert RID.match(plan.request_id) and plan.recording_id == plan.request_id
        cycle = api.cycle_time(CYCLE)
        assert isinstance(cycle, CycleTimeResponse) and cycle.Q == pytest.approx(0.9)
        pair = api.distance(PAIR)
        assert isinstance(pair, DistancePairResponse) and pair.distance == pytest.approx(2.0)
        scene = api.distance(SCENE)
        assert isinstance(scene, DistanceSceneResponse) and scene.nearest == 0
        assert scene.min_distance == pytest.approx(2.0)
        sim = api.simulate(SIMULATE)
        assert isinstance(sim, SimulateResponse) and sim.reason == "blocked"
        assert api.warehouse().config.crane is not None and api.ready()
        # a mapping is validated by the model before it is sent
        assert api.plan(PLAN.model_dump(exclude_unset=True)).duration == plan.duration
        ids = {plan.request_id, cycle.request_id, pair.request_id, scene.request_id}
        assert len(ids) == 4


def test_the_async_client_round_trips_the_same(server):
    async def run():
        async with AsyncClient(server.base) as api:
            plan, cycle, pair = await asyncio.gather(
                api.plan(PLAN), api.cycle_time(CYCLE), api.distance(PAIR)
            )
            listed = [r async for r in api.recordings(endpoint="plan", page_size=2)]
            return plan, cycle, pair, listed

    plan, cycle, pair, listed = asyncio.run(run())
    assert plan.duration == pytest.approx(7.0) and cycle.Q == pytest.approx(0.9)
    assert pair.distance == pytest.approx(2.0) and RID.match(plan.request_id)
    assert plan.recording_id in [r.id for r in listed]


def test_an_error_is_an_api_error_with_the_services_detail(server):
    bad = CycleTimeRequest.model_validate(
        {**CYCLE.model_dump(exclude_unset=True), "jobs": [{"kind": "single", "location": [140, 5]}]}
    )
    with Client(server.base) as api, pytest.raises(ApiError) as caught:
        api.cycle_time(bad)
    err = caught.value
    assert err.status == 422 and err.types == ["invalid_input"]
    assert err.detail[0]["loc"][:3] == ["body", "jobs", 0] and "140" in err.detail[0]["msg"]
    assert RID.match(err.request_id) and err.request_id in str(err)
    with Client("http://127.0.0.1:9", retry=RetryPolicy(attempts=2, base=0.01)) as api:
        with pytest.raises(ApiError) as caught:
            api.plan(PLAN)
    assert caught.value.status is None and caught.value.types == ["unreachable"]


def test_paging_through_250_recordings(tmp_path):
    service = Service(tmp_path / "log", ASRS_RECORDINGS_DIR=str(tmp_path / "rec"),
                      ASRS_RENDER_WORKERS="0")  # fmt: skip
    try:
        with Client(service.base) as api:
            made = [api.cycle_time(CYCLE).recording_id for _ in range(250)]
            listed = [r.id for r in api.recordings(page_size=100)]
            assert listed == made[::-1]  # newest first, every page, no repeats
            assert len(api.recordings_page(page_size=100).items) == 100
            path = api.download_recording(made[0], tmp_path / "first.rrd")
        assert rrd.read(path).complete and rrd.read(path).recording_id == made[0]
        assert not list(tmp_path.glob(".*.part"))
    finally:
        service.stop()


def test_503_is_retried_with_backoff(tmp_path):
    service = Service(tmp_path / "log", factory="tests.client.flaky_app:create",
                      ASRS_RECORDINGS_DIR=str(tmp_path / "rec"))  # fmt: skip
    try:
        with Client(service.base, retry=RetryPolicy(attempts=4, base=0.01)) as api:
            assert api.plan(PLAN).duration == pytest.approx(7.0)  # 503, 503, 200
        with Client(service.base, retry=RetryPolicy(attempts=2, base=0.01)) as api:
            with pytest.raises(ApiError) as caught:
                api.plan(PLAN)  # 503, 503: out of attempts
            assert caught.value.status == 503 and caught.value.types == ["unavailable"]
            assert api.plan(PLAN).duration == pytest.approx(7.0)  # the third: 200
    finally:
        service.stop()


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_the_client_installs_and_runs_without_the_services_dependencies(server, tmp_path):
    """``pip install asrs-motion`` in a bare virtual environment: httpx and pydantic only."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = venv / "bin" / "python"
    subprocess.run([str(python), "-m", "pip", "install", "-q", str(ROOT)], check=True,
                   cwd=tmp_path)  # fmt: skip
    script = (
        "import importlib.util, sys\n"
        "from client import Client\n"
        "missing = [m for m in ('numpy', 'numba', 'rerun', 'fastapi', 'uvicorn', 'scipy')\n"
        "           if importlib.util.find_spec(m) is None]\n"
        f"with Client({server.base!r}) as api:\n"
        "    plan = api.plan({'current_position': [0], 'target_position': [3],\n"
        "                     'duration': 2, 'n': 3})\n"
        "print(len(missing), plan.duration, plan.recording)\n"
    )
    out = subprocess.run([str(python), "-c", script], check=True, capture_output=True,
                         text=True, cwd=tmp_path)  # fmt: skip
    assert out.stdout.split() == ["6", "2.0", "kept"]
