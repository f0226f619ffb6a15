"""The Rerun web viewer that rerun-sdk ships, as files the service serves itself (``/ui``).

The wheel embeds the viewer's assets (an HTML page, its JavaScript and a WebAssembly module of
about 40 MB) in its native module and serves them only through its own web server. Once per
rerun-sdk version the service starts that server in a child process on a free loopback port,
copies the assets into ``<recordings_dir>/.web-viewer/<version>/`` and stops it; from then on
they are plain static files (no Rerun in the serving process, no internet: the page's links to
web fonts are removed, it falls back to the browser's fonts). The viewer opens a recording
from a URL: ``index.html?url=<absolute URL of the .rrd>``.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from importlib import metadata
from pathlib import Path

from service.recording.children import child_env

#: What the viewer's page loads (checked against its server, rerun-sdk 0.41).
ASSETS = ("index.html", "re_viewer.js", "re_viewer_bg.wasm", "sw.js", "favicon.ico",
          "apple-touch-icon.png")  # fmt: skip
#: [s] to start the viewer's server and copy the assets.
EXTRACT_TIMEOUT = 120.0
_FONTS = re.compile(r"<link[^>]*fonts\.(googleapis|gstatic)\.com[^>]*/>\s*", re.S)
_lock = threading.Lock()


def assets_dir(recordings_dir: Path) -> Path:
    """Where this rerun-sdk's viewer assets are kept."""
    return Path(recordings_dir) / ".web-viewer" / metadata.version("rerun-sdk")


def ensure_assets(recordings_dir: Path) -> Path:
    """The folder of the viewer's assets, copied there first if they are not yet."""
    target = assets_dir(recordings_dir)
    with _lock:
        if all((target / name).is_file() for name in ASSETS):
            return target
        _extract(target)
    return target


def _extract(target: Path) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    code = (
        "import sys, rerun as rr; "
        f"rr.serve_web_viewer(web_port={port}, open_browser=False); sys.stdin.read()"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code],
        stdin=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=child_env(),
    )
    staging = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    try:
        shutil.rmtree(staging, ignore_errors=True)
        staging.mkdir(parents=True)
        base = f"http://127.0.0.1:{port}/"
        deadline = time.monotonic() + EXTRACT_TIMEOUT
        for name in ASSETS:
            data = _fetch(base + name, deadline)
            if name == "index.html":
                data = _FONTS.sub("", data.decode()).encode()
            (staging / name).write_bytes(data)
        shutil.rmtree(target, ignore_errors=True)
        staging.rename(target)
    finally:
        with contextlib.suppress(OSError):
            proc.stdin.close()
        proc.kill()
        proc.wait(10)
        shutil.rmtree(staging, ignore_errors=True)


def _fetch(url: str, deadline: float) -> bytes:
    while True:
        try:
            with urllib.request.urlopen(url, timeout=30) as r:
                return r.read()
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)
