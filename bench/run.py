"""Run every ``bench/bench_*.py`` and write their Markdown sections to ``docs/benchmarks.md``.

Each script prints one section to stdout; every figure in it is a ratio measured side by side in
the same run, because the machines are noisy. Usage: ``make bench`` (or ``python bench/run.py
[names...]`` to run only some, e.g. ``python bench/run.py cycle_time``).
"""

from __future__ import annotations

import datetime as dt
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "benchmarks.md"


def machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numpy

    return (
        f"{os.cpu_count()} cores ({cpu}), Python {platform.python_version()}, "
        f"numpy {numpy.__version__}, {platform.system()} {platform.release()}"
    )


def main(argv: list[str]) -> int:
    scripts = sorted((ROOT / "bench").glob("bench_*.py"))
    if argv:
        scripts = [s for s in scripts if any(s.stem == f"bench_{a}" for a in argv)]
    sections = []
    failed = []
    for script in scripts:
        print(f"running {script.name} ...", file=sys.stderr, flush=True)
        started = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, str(script)], cwd=ROOT, capture_output=True, text=True, timeout=900
        )
        took = time.perf_counter() - started
        if proc.returncode != 0:
            failed.append(script.name)
            tail = "\n".join(proc.stderr.strip().splitlines()[-20:])
            sections.append(
                f"## {script.name}: FAILED (exit {proc.returncode})\n\n```\n{tail}\n```\n"
            )
        else:
            sections.append(proc.stdout.strip() + f"\n\n_{script.name} ran in {took:.1f} s._\n")
        print(f"  {script.name}: {took:.1f} s, exit {proc.returncode}", file=sys.stderr)
    now = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    header = (
        "# Benchmarks\n\n"
        f"Written by `make bench` on {now}; machine: {machine()}.\n\n"
        "Every figure is measured side by side with its reference in the same run and reported "
        "as a ratio; absolute times are given for context only, since the machines are noisy.\n"
    )
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(header + "\n" + "\n".join(sections))
    print(f"wrote {OUT.relative_to(ROOT)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
