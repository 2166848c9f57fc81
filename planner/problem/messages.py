"""One-line messages for the problem file's validation errors: the key path, what was
expected, what was given, and the nearest valid word."""

from __future__ import annotations

import difflib
import json
import math
import re
import sys
from collections.abc import Mapping
from typing import Annotated, Any, get_args, get_origin

from pydantic import (
    BaseModel,
)

from planner.io.documents import integer_size

if sys.version_info >= (3, 11):
    pass
else:  # pragma: no cover - exercised on 3.10 only
    pass

__all__ = ["describe_error", "primary_errors", "show_value", "suggest"]


def suggest(word: str, choices: list[str] | tuple[str, ...]) -> str:
    """`` (did you mean 'x'?)`` for a near miss among ``choices``, else ""."""
    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def show_value(v: Any) -> str:
    """A value as it would be written in TOML, shortened."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return f"{v:g}"
    if isinstance(v, int):
        return str(v) if abs(v) < 10**15 else integer_size(v)
    if isinstance(v, str):
        s = json.dumps(v)
        return s if len(s) <= 40 else s[:37] + '..."'
    if isinstance(v, dict):
        return "a table"
    if isinstance(v, (list, tuple)):
        return f"an array of {len(v)}"
    return type(v).__name__


def _inner_model(annotation: Any) -> tuple[type[BaseModel] | None, bool]:
    """The table type inside an annotation, and whether a dict key comes before it."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation, False
    origin = get_origin(annotation)
    args = get_args(annotation)
    if origin is dict:
        inner, _ = _inner_model(args[1])
        return inner, True
    if origin is Annotated:
        return _inner_model(args[0])
    for arg in args:
        inner, is_dict = _inner_model(arg)
        if inner is not None:
            return inner, is_dict
    return None, False


def _field_at(loc: tuple[Any, ...], root: type[BaseModel]) -> Any:
    """The FieldInfo of the deepest named key on a path, for its description."""
    cls: type[BaseModel] | None = root
    info = None
    skip = False
    for part in loc:
        if skip:
            skip = False
            continue
        if isinstance(part, str) and cls is not None and part in cls.model_fields:
            info = cls.model_fields[part]
            cls, skip = _inner_model(info.annotation)
    return info


def _key_path(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            s = str(part)
            s = s if re.fullmatch(r"[A-Za-z0-9_-]+", s) else json.dumps(s)[:60]
            out += ("." if out else "") + s
    return out


_BOUNDS = {
    "greater_than": ">",
    "greater_than_equal": ">=",
    "less_than": "<",
    "less_than_equal": "<=",
}


def primary_errors(errors: list[Any]) -> list[Any]:
    """Drop the "too short" errors that only follow from a bad entry inside the array."""
    locs = [tuple(e["loc"]) for e in errors]

    def follows(e: Any) -> bool:
        n = len(e["loc"])
        return e["type"] == "too_short" and any(
            len(other) > n and other[:n] == tuple(e["loc"]) for other in locs
        )

    return [e for e in errors if not follows(e)] or errors


def describe_error(err: Mapping[str, Any], root: type[BaseModel]) -> tuple[str, str]:
    """(key path, message) for one pydantic error."""
    ctx = err.get("ctx") or {}
    loc = tuple(err["loc"]) + tuple(ctx.get("at", ()))
    info = _field_at(loc, root)
    kind = err["type"]
    got = show_value(err.get("input"))
    desc = info.description if info is not None and info.description else ""
    if kind == "missing":
        message = "missing required key" + (f"; expected {desc}" if desc else "")
    elif kind in ("float_type", "float_parsing", "int_type", "int_parsing"):
        message = f"expected a number, got {got}"
    elif kind == "finite_number":
        message = f"expected a finite number, got {got}"
    elif kind in _BOUNDS:
        bound = next(iter(ctx.values()))
        message = f"must be {_BOUNDS[kind]} {bound:g}, got {got}" + (f" ({desc})" if desc else "")
    elif kind in ("string_type", "path_type"):
        message = f"expected a string, got {got}"
    elif kind in ("dict_type", "model_type", "model_attributes_type"):
        message = f"expected {desc or 'a table'}, got {got}"
    elif kind in ("tuple_type", "list_type"):
        message = f"expected {desc or 'an array'}, got {got}"
    elif kind == "too_short":
        n, have = ctx.get("min_length", 1), ctx.get("actual_length", 0)
        message = f"expected at least {n} entr{'y' if n == 1 else 'ies'}, got {have}" + (
            f" ({desc})" if desc else ""
        )
    elif kind == "too_long":
        n, have = ctx.get("max_length", 0), ctx.get("actual_length", 0)
        message = f"expected at most {n} entr{'y' if n == 1 else 'ies'}, got {have}"
    elif kind == "literal_error":
        choices = re.findall(r"'([^']*)'", str(ctx.get("expected", "")))
        given = err.get("input")
        hint = suggest(given, choices) if isinstance(given, str) else ""
        message = f"expected one of {', '.join(choices)}, got {got}{hint}"
    elif kind == "value_error":
        message = str(ctx.get("error", err["msg"]))
    else:
        message = err["msg"]
    return _key_path(loc), message
