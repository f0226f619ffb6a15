"""Validation errors as a client reads them: pydantic's internal labels out, the fix in.

pydantic names the branches of a union in ``loc`` by their types (``constrained-float``,
``list[constrained-float]``, a model's class name): :func:`clean_errors` takes those labels out
(``loc`` is then the client's path to the field), keeps the branch that got furthest (a list
with one bad item is reported at that item, not also as "not a number"), and merges what the
branches say about one place into one entry. :func:`hint_for` recognises common mistakes: an
unknown field or a ``kind`` close to a known one ("did you mean"), a quaternion given as three
angles, 2D vertices on a ``convex`` shape (3D on a ``polygon``).
"""

from __future__ import annotations

import difflib
import functools
import re
from typing import Any

from pydantic import BaseModel

_BASIC = frozenset(
    "float int str bool bytes none list tuple dict set frozenset literal model dataclass "
    "nullable chain union tagged-union json-or-python lax-or-strict is-instance any".split()
)
_QUATERNION = (
    "quat_xyzw is a unit quaternion [x, y, z, w], scalar last (4 numbers), not Euler angles: "
    "a turn of θ about z is [0, 0, sin(θ/2), cos(θ/2)]"
)
_CONVEX_2D = "convex takes 3D vertices [x, y, z]; for 2D vertices [x, y] use kind 'polygon'"
_POLYGON_3D = "polygon takes 2D vertices [x, y] in the plane z = 0; for 3D use kind 'convex'"


@functools.lru_cache(maxsize=32)
def _schema(model: type[BaseModel]) -> dict[str, Any]:
    return model.model_json_schema()


@functools.lru_cache(maxsize=32)
def _model_names(model: type[BaseModel] | None) -> frozenset[str]:
    if model is None:
        return frozenset()
    return frozenset({model.__name__, *_schema(model).get("$defs", {})})


def is_label(segment: Any, model: type[BaseModel] | None = None) -> bool:
    """Whether a ``loc`` segment names a type (a union's branch), not a field or a tag."""
    if not isinstance(segment, str):
        return False
    return (
        "[" in segment
        or segment in _BASIC
        or segment.startswith(("constrained-", "function-"))
        or segment in _model_names(model)
    )


def clean_errors(errors: list[dict[str, Any]], model: type[BaseModel] | None = None) -> list[dict]:
    """The errors with the type labels out of ``loc``, one entry per place (see the module
    docstring)."""
    parsed = []
    furthest: dict[tuple, int] = {}
    for err in errors:
        loc = tuple(err.get("loc", ()))
        at = next((k for k, seg in enumerate(loc) if is_label(seg, model)), None)
        depth = 0 if at is None else len(loc) - at - 1
        if at is not None:
            furthest[loc[:at]] = max(furthest.get(loc[:at], 0), depth)
        parsed.append((err, loc, at, depth))
    merged: dict[tuple, dict[str, Any]] = {}
    for err, loc, at, depth in parsed:
        if at is not None and depth == 0 and furthest[loc[:at]] > 0:
            continue  # another branch of this union got further: that is the client's mistake
        clean = tuple(seg for seg in loc if not is_label(seg, model))
        same = merged.get(clean)
        if same is None:
            merged[clean] = {**err, "loc": clean}
            continue
        more = str(err.get("msg", ""))
        more = more[len("Input should be ") :] if more.startswith("Input should be ") else more
        if more and more not in same["msg"]:
            same["msg"] = f"{same['msg']}, or {more}"
        same.pop("ctx", None)
    return list(merged.values())


def hint_for(
    kind: str, loc: tuple | list, model: type[BaseModel] | None, ctx: dict | None = None
) -> str | None:
    """The fix for a recognised mistake at ``loc`` (pydantic's, labels included), or None."""
    names = [seg for seg in loc if isinstance(seg, str)]
    if kind == "union_tag_invalid" and ctx:
        expected = re.findall(r"'([^']*)'", str(ctx.get("expected_tags", "")))
        close = _close_names(str(ctx.get("tag", "")), expected)
        return f"did you mean {_listed(close)}?" if close else None
    if "quat_xyzw" in names and kind in ("missing", "too_short", "too_long"):
        return _QUATERNION
    if "convex" in names and "vertices" in names and kind == "missing":
        return _CONVEX_2D
    if "polygon" in names and "vertices" in names and kind == "too_long":
        return _POLYGON_3D
    if kind == "extra_forbidden" and model is not None and loc and isinstance(loc[-1], str):
        path = [seg for seg in loc[1:-1] if not is_label(seg, model)] if loc[0] == "body" else []
        close = _close_names(str(loc[-1]), _fields_at(model, path))
        if close:
            return f"did you mean {_listed(close)}?"
    return None


def _listed(names: list[str]) -> str:
    quoted = [f"'{n}'" for n in names]
    return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " or " + quoted[-1]


def _close_names(name: str, candidates: list[str]) -> list[str]:
    """Known field names a mistyped or shortened ``name`` may stand for (at most 3)."""
    low = name.lower()
    prefix = [c for c in candidates if len(low) >= 3 and (c.startswith(low) or low.startswith(c))]
    similar = difflib.get_close_matches(low, candidates, n=3, cutoff=0.6)
    out = list(dict.fromkeys(prefix + similar))
    return out[:3]


def _fields_at(model: type[BaseModel], path: list[Any]) -> list[str]:
    """The field names the request model accepts at ``path`` (in the body), in schema order."""
    schema = _schema(model)
    defs = schema.get("$defs", {})
    nodes = [schema]
    for seg in path:
        nodes = [n for node in nodes for n in _step(node, seg, defs)]
    names: list[str] = []
    for node in nodes:
        for n in _expand(node, defs):
            names += list(n.get("properties", {}))
    return list(dict.fromkeys(names))


def _expand(node: dict[str, Any], defs: dict[str, Any], depth: int = 0) -> list[dict[str, Any]]:
    """A schema node as the concrete object/array schemas it may be (refs and unions opened)."""
    if depth > 8:
        return []
    if "$ref" in node:
        return _expand(defs.get(node["$ref"].rsplit("/", 1)[-1], {}), defs, depth + 1)
    branches = node.get("anyOf") or node.get("oneOf") or node.get("allOf")
    if branches:
        return [n for b in branches for n in _expand(b, defs, depth + 1)]
    return [node]


def _step(node: dict[str, Any], seg: Any, defs: dict[str, Any]) -> list[dict[str, Any]]:
    out = []
    for n in [node, *_expand(node, defs)]:
        mapping = n.get("discriminator", {}).get("mapping", {})
        if isinstance(seg, str) and seg in mapping:
            return [{"$ref": mapping[seg]}]
    for n in _expand(node, defs):
        if isinstance(seg, int):
            prefix = n.get("prefixItems")
            if prefix is not None and seg < len(prefix):
                out.append(prefix[seg])
            elif isinstance(n.get("items"), dict):
                out.append(n["items"])
        elif seg in n.get("properties", {}):
            out.append(n["properties"][seg])
    return out
