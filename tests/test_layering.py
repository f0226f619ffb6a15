"""``core`` is a library of algorithms: it never imports the web, wire or recording layers."""

from __future__ import annotations

import ast
from pathlib import Path

FORBIDDEN = {"fastapi", "pydantic", "pydantic_settings", "starlette", "rerun", "schemas", "service"}
CORE = Path(__file__).resolve().parent.parent / "core"


def imported_roots(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    roots = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            roots.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            roots.add(node.module.split(".")[0])
    return roots


def test_core_imports_nothing_from_the_outer_layers():
    files = sorted(CORE.rglob("*.py"))
    assert len(files) >= 3
    offenders = {str(f.relative_to(CORE)): imported_roots(f) & FORBIDDEN for f in files}
    assert {k: v for k, v in offenders.items() if v} == {}


def test_layering_check_detects_a_forbidden_import(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("import numpy\nfrom fastapi import FastAPI\nimport rerun as rr\n")
    assert imported_roots(bad) & FORBIDDEN == {"fastapi", "rerun"}


SERVICE = CORE.parent / "service"


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports, in full (``a.b.c``), absolute imports only."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
    return found


def test_only_the_recording_package_imports_rerun():
    recording = SERVICE / "recording"
    outside = [
        f
        for package in (CORE, CORE.parent / "schemas", SERVICE)
        for f in sorted(package.rglob("*.py"))
        if recording not in f.parents
    ]
    assert len(outside) >= 30
    offenders = {str(f): imported_roots(f) & {"rerun", "rerun_cli"} for f in outside}
    assert {k: v for k, v in offenders.items() if v} == {}


def test_nothing_in_the_service_imports_the_app():
    """The app wires the service; nothing it wires reaches back for it (no import cycle)."""
    files = [f for f in sorted(SERVICE.rglob("*.py")) if f.name != "app.py"]
    assert len(files) >= 15
    offenders = {str(f.relative_to(SERVICE)) for f in files if "service.app" in _imports(f)}
    assert offenders == set()
