"""Run every ``bench/bench_*.py`` and write their Markdown sections to ``docs/benchmarks.md``.

Each script prints one section to stdout; every figure in it is a ratio measured side by side in
the same run, because the machines are noisy. Usage: ``make bench`` (or ``python bench/run.py
[names...]`` to rerun only some, e.g. ``python bench/run.py cycle_time``: the file keeps the
other sections from their last run, each dated).
"""

from __future__ import annotations

import datetime as dt
import os
import platform
import re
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


MARK = "<!-- {} -->"  # opens each script's section in the file


def previous_sections() -> dict[str, str]:
    """The sections of the existing file, by script name (those a partial run keeps), but
    not those of scripts that no longer exist."""
    try:
        text = OUT.read_text()
    except FileNotFoundError:
        return {}
    parts = re.split(r"^<!-- (bench_\w+\.py) -->\n", text, flags=re.MULTILINE)
    return {
        name: body.rstrip() + "\n"
        for name, body in zip(parts[1::2], parts[2::2], strict=True)
        if (ROOT / "bench" / name).exists()  # a deleted script's section goes with it
    }


def main(argv: list[str]) -> int:
    scripts = sorted((ROOT / "bench").glob("bench_*.py"))
    if argv:
        scripts = [s for s in scripts if any(s.stem == f"bench_{a}" for a in argv)]
        if not scripts:
            print(f"no bench/bench_<name>.py for {argv}", file=sys.stderr)
            return 2
    sections = previous_sections() if argv else {}
    if argv and OUT.exists() and not sections:
        print(f"{OUT.name} has no section markers: run `make bench` once", file=sys.stderr)
        return 2
    failed = []
    for script in scripts:
        print(f"running {script.name} ...", file=sys.stderr, flush=True)
        started = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, str(script)], cwd=ROOT, capture_output=True, text=True, timeout=3600
        )
        took = time.perf_counter() - started
        now = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
        if proc.returncode != 0:
            failed.append(script.name)
            sys.stderr.write(proc.stderr)  # all of it here; its last lines in the section
            tail = "\n".join(proc.stderr.strip().splitlines()[-20:])
            body = f"## {script.name}: FAILED (exit {proc.returncode}), {now}\n\n```\n{tail}\n```\n"
        else:
            body = proc.stdout.strip() + f"\n\n_{script.name} ran in {took:.1f} s, {now}._\n"
        sections[script.name] = body
        print(f"  {script.name}: {took:.1f} s, exit {proc.returncode}", file=sys.stderr)
    header = (
        "# Benchmarks\n\n"
        f"Written by `make bench`; machine: {machine()}. Each section says when it ran "
        "(`python bench/run.py NAME...` reruns only some and keeps the others).\n\n"
        "Every figure is measured side by side with its reference in the same run and reported "
        "as a ratio; absolute times are given for context only, since the machines are noisy.\n"
    )
    body = "\n".join(MARK.format(name) + "\n" + sections[name] for name in sorted(sections))
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(header + "\n" + body)
    print(f"wrote {OUT.relative_to(ROOT)}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
