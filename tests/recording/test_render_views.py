# ruff: noqa: F401, F811 (the fixtures are imported from test_render_support)
"""Each endpoint's recording opened in the real viewer, headless, as an operator would see it.

The viewer is the binary of the pinned rerun-sdk (``rerun_cli``) in ``--headless`` mode on
Mesa's software Vulkan (lavapipe), driven over its gRPC API (``rerun.experimental
.ViewerClient``), as ``tools/view-rrd.sh`` does: open the file, wait until it is loaded, put
the time cursor where the result is (paused), take screenshots until two in a row are equal.
The viewer then says which views it shows and what they report: every view of the layout
must be there and visible, none may report an error, and the frame must be a drawn one (many
colours; a few flat colours of the drawing are looked for in it). Where the machine has no
lavapipe or the viewer does not start, the tests skip and say why; the content is checked by
the reader-based tests (``test_render_plan.py``, ``test_render_endpoints.py``) everywhere.

The screenshots go to ``tmp_path``; with ``ASRS_SCREENSHOTS_DIR`` set, also there, downscaled
and quantised (``docs/screenshots/*.png`` are made so: ``ASRS_SCREENSHOTS_DIR=docs/screenshots
.venv/bin/python -m pytest -q tests/recording/test_render_views.py``).
"""

from __future__ import annotations

import hashlib
import io
import os
import signal
import socket
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from service.recording.render import palette
from tests.recording.test_render_cycle_analytics import CLASSES, RACK
from tests.recording.test_render_plan import _gantry
from tests.recording.test_render_support import (
    CYCLE_WAREHOUSE,
    FIG_7,
    SCENE,
    job_for,
    renderer,
    service,
)

LAVAPIPE = Path("/usr/share/vulkan/icd.d/lvp_icd.x86_64.json")
SIZE = (1600, 900)  # the viewer's window: the layouts are made for it
DOC_WIDTH = 1200  # the docs' images, downscaled
STARTUP_S = 60.0  # deadlines of the waits below (they wait on the viewer's state)
LOAD_S = 60.0
SETTLE_S = 60.0

PLAN_JERK = {"current_position": [0, 0], "target_position": [10, 4], "max_velocity": [2, 1],
             "max_acceleration": [1, 1], "current_velocity": [1, 0], "max_jerk": 2,
             "waypoints": [[6, 2.5]]}  # fmt: skip
FORK_IN_RACK = {"current_position": [7, 1.5, 1.4], "target_position": [18.2, 1.5, 1.4],
                "clearance": True}  # fmt: skip
GANTRY = _gantry({})  # the README's gantry tool, straight into the post
CYCLE_CLASSES = {**RACK, "storage": "class", "classes": CLASSES, "percentiles": [50, 95],
                 "arrival_rate": 40.0}  # fmt: skip


@dataclass
class Shot:
    name: str
    endpoint: str
    body: dict
    views: set[tuple[str, str]]  # (view class, origin) the layout must show
    colors: list[tuple[int, int, int]] = field(default_factory=list)  # flat colours to find
    time: str = "end"  # where the time cursor goes: "end", or a response field


SHOTS = [
    Shot("cycle-time", "cycle-time", CYCLE_WAREHOUSE,
         {("2D", "/rack"), ("TimeSeries", "/crane"), ("2D", "/jobs"), ("TextLog", "/crane/events"),
          ("TextDocument", "/summary")},
         [palette.axis(0), palette.axis(1), palette.FEM]),
    Shot("plan", "plan", PLAN_JERK,
         {("TimeSeries", "/plan/position"), ("TimeSeries", "/plan/velocity"),
          ("TimeSeries", "/plan/acceleration"), ("TimeSeries", "/plan/jerk"),
          ("StateTimeline", "/phases"), ("3D", "/space"), ("TextDocument", "/summary")},
         [palette.axis(0), palette.axis(1)]),
    Shot("plan-crane", "plan", FORK_IN_RACK,
         {("TimeSeries", "/plan/position"), ("3D", "/warehouse"), ("TextDocument", "/summary")},
         [palette.axis(0), palette.CONTACT], time="first_contact_time"),
    Shot("plan-sweep", "plan", GANTRY,
         {("TimeSeries", "/plan/position"), ("TimeSeries", "/plan/clearance"), ("3D", "/sweep"),
          ("TextDocument", "/summary")},
         [palette.axis(0), palette.CONTACT, palette.B], time="first_contact_time"),
    Shot("cycle-time-analytics", "cycle-time", CYCLE_CLASSES,
         {("2D", "/rack"), ("2D", "/analytics/distribution"), ("TextDocument", "/summary")},
         [palette.axis(0), palette.axis(1), palette.axis(2), palette.NOW]),
    Shot("distance", "distance", SCENE,
         {("3D", "/distance"), ("TextDocument", "/summary")}),
    Shot("simulate", "simulate", FIG_7,
         {("2D", "/sim2d"), ("TextLog", "/sim/events"), ("TextDocument", "/summary")},
         [palette.SEGMENT, palette.A]),
]  # fmt: skip


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for(check, what: str, deadline_s: float, alive=lambda: True):
    """Poll ``check()`` until it returns a value that is not None; fail after the deadline."""
    end = time.monotonic() + deadline_s
    while True:
        value = check()
        if value is not None:
            return value
        if not alive():
            pytest.fail(f"the headless viewer exited while waiting for {what}")
        if time.monotonic() > end:
            pytest.fail(f"the headless viewer did not reach: {what} (within {deadline_s:g} s)")
        time.sleep(0.1)


@pytest.fixture
def viewer(tmp_path_factory):
    """A headless viewer of the pinned rerun-sdk and a client connected to it: one per test.
    A viewer keeps the blueprint of the first recording of an application it opened: the
    next recording of another layout would show in the first one's views."""
    experimental = pytest.importorskip("rerun.experimental", reason="no rerun.experimental")
    rerun_cli = pytest.importorskip("rerun_cli", reason="no rerun_cli (the viewer's binary)")
    binary = Path(rerun_cli.__file__).parent / "rerun"
    if not binary.is_file():
        pytest.skip(f"no viewer binary at {binary}")
    if not LAVAPIPE.is_file():
        pytest.skip(
            "the headless viewer needs Mesa's software Vulkan (lavapipe, Debian's "
            f"mesa-vulkan-drivers): {LAVAPIPE} is missing"
        )
    run = tmp_path_factory.mktemp("viewer")
    (run / "xdg").mkdir(mode=0o700)
    env = {**os.environ, "VK_ICD_FILENAMES": str(LAVAPIPE), "VK_DRIVER_FILES": str(LAVAPIPE),
           "XDG_RUNTIME_DIR": str(run / "xdg"), "WGPU_BACKEND": "vulkan"}  # fmt: skip
    subprocess.run([binary, "analytics", "disable"], env=env, capture_output=True, check=False)
    port = _free_port()
    log = (run / "viewer.log").open("wb")
    proc = subprocess.Popen(
        [binary, "--headless", "--bind", "127.0.0.1", "--port", str(port),
         "--hide-welcome-screen", "--window-size", f"{SIZE[0]}x{SIZE[1]}"],
        env=env, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
        start_new_session=True,
    )  # fmt: skip
    try:

        def connect():
            try:
                client = experimental.ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy")
                client.get_state()
                return client
            except Exception:
                if proc.poll() is not None:
                    return False
                return None

        client = _wait_for(connect, "a connection", STARTUP_S)
        if client is False:
            tail = (run / "viewer.log").read_text(errors="replace")[-600:]
            pytest.skip(f"the headless viewer did not start (no usable Vulkan adapter?): {tail}")
        yield client, proc
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        log.close()


def _screenshot(client, proc, rrd: Path, timeline_at: float | None) -> tuple[bytes, object]:
    """Open ``rrd``, wait until it is loaded, set the cursor, return a stable frame and the
    viewer's state."""
    client.open(str(rrd))
    alive = lambda: proc.poll() is None  # noqa: E731

    def loaded():
        st = client.get_state()
        rec = next((r for r in st.recordings if r.store_id == st.active_recording), None)
        return rec if rec is not None and not st.loading else None

    rec = _wait_for(loaded, f"{rrd.name} loaded", LOAD_S, alive)
    timelines = {t.name: t for t in rec.timelines}
    if "t" in timelines:
        tl = timelines["t"]
        if timeline_at is None:
            client.set_time("t", duration=np.timedelta64(int(tl.end), "ns"), play_state="paused")
        else:
            client.set_time("t", duration=float(timeline_at), play_state="paused")
    shots: list[bytes] = []

    def stable():
        shots.append(client.take_screenshot())
        same = (
            len(shots) >= 2 and hashlib.sha1(shots[-1]).digest() == hashlib.sha1(shots[-2]).digest()
        )
        return shots[-1] if same else None

    png = _wait_for(stable, "two equal frames in a row", SETTLE_S, alive)
    return png, client.get_state()


def _has_color(image, rgb, tolerance: int = 12, least: int = 30) -> bool:
    px = np.asarray(image.convert("RGB"), dtype=np.int16).reshape(-1, 3)
    return int(np.sum(np.all(np.abs(px - np.array(rgb)) <= tolerance, axis=1))) >= least


@pytest.mark.parametrize("shot", SHOTS, ids=[s.name for s in SHOTS])
def test_recording_opens_in_the_viewer_on_its_layout(viewer, service, renderer, tmp_path, shot):
    image_lib = pytest.importorskip("PIL.Image", reason="no Pillow to read the frames")
    client, proc = viewer
    out, job = job_for(service, shot.endpoint, shot.body, rid="9" * 32)
    rendered = renderer.render(job)
    assert rendered.visuals_error is None
    path = tmp_path / f"{shot.name}.rrd"
    path.write_bytes(rendered.rrd)
    at = None
    if shot.time != "end":
        at = (out.get("clearance") or out.get("sweep") or out).get(shot.time)
        assert at is not None, shot.time
    png, state = _screenshot(client, proc, path, at)

    shown = {(v.view_class, v.origin): v for v in state.views}
    for want in shot.views:
        assert want in shown, (want, sorted(shown))
        assert shown[want].visible, want
    errors = [(v.name, r.summary) for v in state.views for r in v.reports
              if str(r.severity).lower().endswith("error")]  # fmt: skip
    assert not errors, errors

    image = image_lib.open(io.BytesIO(png))
    assert image.size == SIZE
    small = image.convert("RGB").resize((SIZE[0] // 4, SIZE[1] // 4))
    assert len(small.getcolors(1 << 20) or []) >= 64, "a blank frame, not a drawn one"
    for rgb in shot.colors:
        assert _has_color(image, rgb), f"no {rgb} drawn in {shot.name}"
    (tmp_path / f"{shot.name}.png").write_bytes(png)

    docs = os.environ.get("ASRS_SCREENSHOTS_DIR")
    if docs:
        target = Path(docs)
        target.mkdir(parents=True, exist_ok=True)
        scaled = image.convert("RGB").resize((DOC_WIDTH, DOC_WIDTH * SIZE[1] // SIZE[0]))
        scaled.quantize(colors=128, dither=0).save(target / f"{shot.name}.png", optimize=True)
