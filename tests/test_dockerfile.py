"""The production image, without a Docker daemon: its Dockerfile's steps run in a clean venv
from a copy of the build context (what ``.dockerignore`` lets through, then the ``COPY`` lines),
the service started by its ``CMD``, found healthy by its ``HEALTHCHECK`` command, and stopped
by SIGTERM to its whole process group, as ``docker stop`` does.

Paths of the image are mapped into a temporary folder (``/app``, ``/data/recordings``,
``/home/asrs``); the steps that only make sense in an image (``useradd``, ``chown``) are
skipped. The installed size, with the viewer binary removed as the image does, is printed and
bounded (under 1 GiB: the README's figure).
"""

from __future__ import annotations

import fnmatch
import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import httpx
import pytest

from tests.pg import wait_for
from tests.server import free_port

ROOT = Path(__file__).resolve().parent.parent
DOCKERFILE = (ROOT / "Dockerfile").read_text()
SKIPPED = ("useradd", "chown")


def instructions() -> list[tuple[str, str]]:
    """``(INSTRUCTION, arguments)`` of the Dockerfile, continuation lines joined."""
    joined = re.sub(r"\\\n", " ", DOCKERFILE)
    out = []
    for line in joined.splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            word, _, rest = line.partition(" ")
            out.append((word.upper(), rest.strip()))
    return out


def ignored(relative: str) -> bool:
    patterns = [
        p.strip()
        for p in (ROOT / ".dockerignore").read_text().splitlines()
        if p.strip() and not p.startswith("#")
    ]
    parts = relative.split("/")
    for pattern in patterns:
        bare = pattern.removeprefix("**/")
        if fnmatch.fnmatch(relative, pattern) or any(fnmatch.fnmatch(p, bare) for p in parts):
            return True
    return False


def test_the_context_and_the_image_are_what_the_issue_asks():
    steps = instructions()
    base = next(arg for word, arg in steps if word == "FROM")
    assert re.fullmatch(r"python:\d+\.\d+\.\d+-slim-\w+(@sha256:[0-9a-f]{64})?", base), base
    env = " ".join(arg for word, arg in steps if word == "ENV")
    numba = re.search(r"NUMBA_CACHE_DIR=(\S+)", env).group(1)
    assert not numba.startswith("/tmp")
    health = next(arg for word, arg in steps if word == "HEALTHCHECK")
    assert "/ready" in health
    kept_out = (".venv/bin/python", "recordings/recordings.db", ".pytest_cache/x", ".git/HEAD",
                "service/__pycache__/app.cpython-311.pyc", ".ruff_cache/x")  # fmt: skip
    for path in kept_out:
        assert ignored(path), path
    for path in ("pyproject.toml", "README.md", "service/app.py", "core/conventions.py"):
        assert not ignored(path), path


def _context(into: Path) -> None:
    """The build context as Docker sends it: every file ``.dockerignore`` lets through."""
    for folder, dirs, files in os.walk(ROOT):
        here = Path(folder).relative_to(ROOT)
        dirs[:] = [d for d in dirs if not ignored((here / d).as_posix())]
        for name in files:
            relative = (here / name).as_posix()
            if not ignored(relative):
                target = into / relative
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(ROOT / relative, target)


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_the_dockerfile_steps_build_a_service_that_is_healthy_and_stops_cleanly(tmp_path):
    context, app, venv = tmp_path / "context", tmp_path / "app", tmp_path / "venv"
    mapped = {"/app": str(app), "/data/recordings": str(tmp_path / "data"),
              "/home/asrs": str(tmp_path / "home")}  # fmt: skip

    def remap(text: str) -> str:
        for image, here in mapped.items():
            text = text.replace(image, here)
        return text

    _context(context)
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)  # a clean venv
    env = {k: v for k, v in os.environ.items() if not k.startswith(("ASRS_", "VIRTUAL_ENV"))}
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env['PATH']}"
    env.pop("PYTHONPATH", None)
    (tmp_path / "home").mkdir()
    workdir = app
    cmd = health = None
    for word, arg in instructions():
        if word == "ENV":
            for item in shlex.split(arg):
                key, _, value = item.partition("=")
                env[key] = remap(value)
        elif word == "WORKDIR":
            workdir = Path(remap(arg))
            workdir.mkdir(parents=True, exist_ok=True)
        elif word == "COPY":
            *sources, dest = arg.split()
            target = workdir / dest
            for source in sources:
                src = context / source
                if src.is_dir():
                    shutil.copytree(src, target, dirs_exist_ok=True)
                else:
                    target.mkdir(parents=True, exist_ok=True)
                    shutil.copy2(src, target / src.name)
        elif word == "RUN":
            for step in arg.split("&&"):
                step = remap(step.strip())
                if step.startswith(SKIPPED):
                    continue
                done = subprocess.run(["bash", "-c", step], cwd=workdir, env=env,
                                      capture_output=True, text=True, timeout=1200)  # fmt: skip
                assert done.returncode == 0, f"{step}\n{done.stdout[-3000:]}{done.stderr[-3000:]}"
        elif word == "HEALTHCHECK":
            health = json.loads(arg.split("CMD", 1)[1])
        elif word == "CMD":
            cmd = json.loads(arg)
    # every kernel module compiled at build time into the image's cache, not at the first start
    cache = Path(env["NUMBA_CACHE_DIR"])
    modules = ("_kernels", "_sweep_kernels", "third_order_steps", "second_order", "_dual_kernel",
               "axis_profile", "xxh32")  # fmt: skip
    for module in modules:
        assert any(cache.rglob(f"{module}.*.nbi")), f"{module}'s kernels are not in {cache}"
    site = next((venv / "lib").glob("python3*/site-packages"))
    assert not (site / "rerun_cli" / "rerun").exists()
    size = sum(f.stat().st_size for f in venv.rglob("*") if f.is_file())
    print(f"\ninstalled size of the image's Python environment: {size / 2**20:.0f} MiB")
    # the README's "about 890 MiB instead of 1.17 GiB": without the viewer binary, under 1 GiB
    assert size < 2**30, f"the image's Python environment is {size / 2**20:.0f} MiB"

    port = free_port()
    env.update(HOST="127.0.0.1", PORT=str(port))  # loopback here; 0.0.0.0 in the image
    log = tmp_path / "service.log"
    service = subprocess.Popen(cmd, cwd=workdir, env=env, stdout=log.open("wb"),
                               stderr=subprocess.STDOUT, start_new_session=True)  # fmt: skip
    try:

        def healthy() -> bool:
            assert service.poll() is None, log.read_text()[-3000:]
            check = subprocess.run(health, cwd=workdir, env=env, capture_output=True, timeout=30)
            return check.returncode == 0

        wait_for(healthy, 120, "the HEALTHCHECK command to pass")
        plan = {"current_position": [0], "target_position": [1], "duration": 1, "n": 3}
        r = httpx.post(f"http://127.0.0.1:{port}/plan", json=plan, timeout=30)
        assert r.status_code == 200 and r.json()["recording"] == "kept"
        ready = httpx.get(f"http://127.0.0.1:{port}/ready", timeout=30).json()
        assert ready["warm"] and ready["warmup_seconds"] is not None
    finally:
        os.killpg(service.pid, signal.SIGTERM)  # docker stop, to the whole group
        try:
            code = service.wait(10)  # docker stop's default grace
        except subprocess.TimeoutExpired:
            os.killpg(service.pid, signal.SIGKILL)
            raise
    text = log.read_text()
    assert code == 0, text[-3000:]
    assert "starting another" not in text and "Traceback" not in text, text[-3000:]
