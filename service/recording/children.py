"""Child processes of the service: how they are started and what they inherit.

A child runs ``python -m service...`` with the project on its import path and the service's
environment, minus the API and metrics keys (a child never answers HTTP and has no use for
them).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

_PROJECT = str(Path(__file__).resolve().parent.parent.parent)
#: environment variables a child does not inherit
_WITHHELD = ("ASRS_API_KEY", "ASRS_METRICS_KEY")


def child_env(**extra: str) -> dict[str, str]:
    """The environment of a child: the project importable, secrets withheld, ``extra`` added."""
    env = {k: v for k, v in os.environ.items() if k not in _WITHHELD}
    path = env.get("PYTHONPATH")
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [_PROJECT, path]))
    env.update(extra)
    return env


def spawn(module: str, *args: str, env: dict[str, str] | None = None, **popen: Any):
    """Start ``python -m module args...`` with its stdin a pipe (the child's lifeline), in a
    process group of its own: a signal to the service's group (Ctrl-C, systemd's stop,
    ``docker stop`` of a shell) does not reach it; the service stops it by closing stdin."""
    return subprocess.Popen(
        [sys.executable, "-m", module, *args],
        stdin=subprocess.PIPE,
        env=env if env is not None else child_env(),
        process_group=0,
        **popen,
    )
