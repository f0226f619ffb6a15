"""The kernel cache is never stale: a change to any kernel source invalidates every cache.

numba keys a cached kernel on its own file only, so a kernel whose callee in another file
changed would load old machine code (``service.precompile.stale_caches``). These run on a copy
of ``core/`` and ``service/`` in a subprocess (the modules are imported there, nothing is
compiled).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

from service import precompile

ROOT = Path(__file__).resolve().parent.parent

PROBE = """
import json
from service import precompile
digest, stale = precompile.stale_caches()
print(json.dumps({"digest": digest, "stale": {str(k): v for k, v in stale.items()}}))
"""


def probe(tree: Path) -> dict:
    out = subprocess.run([sys.executable, "-c", PROBE], cwd=tree, capture_output=True,
                         text=True, check=True, timeout=120)  # fmt: skip
    return json.loads(out.stdout.splitlines()[-1])


def test_the_install_left_every_kernel_cache_stamped_with_the_sources():
    """``make test`` ran ``python -m service.precompile`` (the ``.venv/.compiled`` stamp)."""
    digest, stale = precompile.stale_caches()
    assert stale == {}
    assert len(digest) == 64


def test_a_change_to_one_kernel_source_makes_every_kernel_cache_stale(tmp_path):
    for package in ("core", "service"):
        ignore = shutil.ignore_patterns(precompile.STAMP)
        shutil.copytree(ROOT / package, tmp_path / package, ignore=ignore)
    first = probe(tmp_path)  # no stamps: every kernel cache directory is to be checked
    directories = {Path(d) for d in first["stale"]}
    assert {d.relative_to(tmp_path).as_posix() for d in directories} == {
        "core/asrs/__pycache__",
        "core/geometry/__pycache__",
        "core/motion/__pycache__",
        "service/recording/__pycache__",
    }
    precompile.stamp(first["digest"], directories)
    assert probe(tmp_path)["stale"] == {}
    # an edit to the root finder, whose callers live in other files and other directories
    roots = tmp_path / "core" / "motion" / "roots.py"
    roots.write_text(roots.read_text() + "\n# edited\n")
    after = probe(tmp_path)
    assert after["digest"] != first["digest"]
    assert {Path(d) for d in after["stale"]} == directories
    assert "third_order_steps" in after["stale"][str(tmp_path / "core" / "motion" / "__pycache__")]
    # and the removal takes the stale kernels of every directory, not only the edited file's
    stale = {Path(d): names for d, names in after["stale"].items()}
    cached = lambda: sorted(p.name for d in directories for p in d.glob("*.nb[ic]"))  # noqa: E731
    assert cached(), "the copy has the checkout's cached kernels"
    precompile.remove_stale(stale)
    assert cached() == []
