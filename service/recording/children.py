"""Child processes of the service: how they are started and what they inherit.

A child runs ``python -m service...`` with the project on its import path and the service's
environment, minus the API and metrics keys (a child never answers HTTP and has no use for
them).
"""

from __future__ import annotations

import ctypes
import os
import signal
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


#: prctl's option asking for a signal when the parent dies (linux/prctl.h)
_PR_SET_PDEATHSIG = 1


def die_with(parent: int) -> None:
    """Be killed when ``parent`` (the server that started this) dies, even by SIGKILL: Linux's
    parent-death signal, sent when the *thread* that started this child ends (so the caller
    starts it from a thread that lives as long as the child should). Elsewhere nothing: the
    server's stop kills its children itself."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL) != 0:
            return
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # it died before the signal was asked for
        os._exit(1)
