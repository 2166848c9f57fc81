"""Reading the JSON and TOML documents users give (problem, limits, calibration, a
dataset's ``info.json``) with bounded work and one-line errors.

Python's parsers recurse once per level of nesting (a few kilobytes of ``[[[[`` raise
``RecursionError``), convert integers of any length (5,000 digits raise ``ValueError``,
400 digits overflow a float later), accept ``NaN`` and ``Infinity`` in JSON, and refuse a
UTF-8 byte-order mark. Every document therefore goes through one path here:

- :func:`read_bounded`: at most ``max_bytes`` read from a regular file (a file that grows
  while it is read is cut off, not read to the end);
- :func:`decode_utf8`: UTF-8 text, the byte-order mark (which Windows editors write)
  dropped;
- :func:`parse_json` / :func:`parse_toml`: the parsed document, checked by
  :func:`check_tree`: at most :data:`MAX_DEPTH` levels of arrays and tables, integers of at
  most :data:`MAX_INT_DIGITS` digits and magnitude below :data:`MAX_INT`, and (JSON) only
  finite numbers and no key twice in one object (:func:`unique_keys`; Python's parser
  keeps the last silently, TOML refuses a key given twice by itself).

Each raises :class:`DocumentError` with a message that names the place (line, or key
path) but not the file: the loaders prefix the file and wrap it in their own error class.
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
from typing import Any

from planner.errors import InputError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

__all__ = [
    "DocumentError",
    "DuplicateKeyError",
    "MAX_DEPTH",
    "MAX_INT",
    "MAX_INT_DIGITS",
    "check_tree",
    "decode_utf8",
    "integer_size",
    "key_path",
    "parse_json",
    "parse_toml",
    "read_bounded",
    "unique_keys",
]

MAX_DEPTH = 32
"""Deepest nesting of arrays and tables accepted (the planner's own files use at most 6)."""
MAX_INT = 2**53
"""Largest magnitude of an integer accepted: every integer below it is exact as a float."""
MAX_INT_DIGITS = 30
"""Longest run of digits an integer literal may have (checked before it is converted)."""


class DocumentError(InputError):
    """A document that cannot be read or parsed, or that exceeds a bound; one line."""


class DuplicateKeyError(DocumentError):
    """A JSON object that gives one key twice (Python's parser would keep the last).

    Attributes:
        key: the key given more than once.
    """

    def __init__(self, key: str, where: str | None = None) -> None:
        self.key = key
        shown = json.dumps(key if len(key) <= 80 else key[:77] + "...")
        place = f" in the object {where}" if where else ""
        super().__init__(f"the key {shown} is given twice{place}; JSON keys are unique: keep one")


def unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """``object_pairs_hook`` for :func:`json.loads`: the object as a dict, refusing a key
    given twice (by default the last one would win without a word: ``{"fps": 30,
    "fps": 3}`` read as 3 fps).

    Raises:
        DuplicateKeyError: a key appears more than once in the object.
    """
    out = dict(pairs)
    if len(out) != len(pairs):
        seen: set[str] = set()
        for key, _ in pairs:
            if key in seen:
                raise DuplicateKeyError(key)
            seen.add(key)
    return out


def read_bounded(path: str | os.PathLike, max_bytes: int, what: str = "this file") -> bytes:
    """The bytes of a file of at most ``max_bytes`` bytes (``what`` names the kind of
    file in the message); a longer one is an error, found without reading past the limit.

    Raises:
        DocumentError: the file holds more than ``max_bytes`` bytes.
        OSError: the system refused to read it.
    """
    with open(path, "rb") as fh:
        data = fh.read(max_bytes + 1)
    if len(data) > max_bytes:
        raise DocumentError(f"larger than {max_bytes} bytes, the limit for {what}")
    return data


def decode_utf8(data: bytes) -> str:
    """UTF-8 text without a leading byte-order mark.

    Raises:
        DocumentError: not UTF-8 (names the reason and the byte).
    """
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DocumentError(f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    return text[1:] if text.startswith("\ufeff") else text


def key_path(path: list[str | int]) -> str:
    """``a.b[0].c`` for a list of keys and indices."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + (part if part.isidentifier() else json.dumps(part))
    return out or "(top level)"


def integer_size(n: int) -> str:
    """``"an integer of 400 digits"``, without converting a huge integer to text (Python
    refuses to for more than 4,300 digits)."""
    n = abs(int(n))
    if n.bit_length() < 14_000:
        return f"an integer of {len(str(n))} digits"
    return f"an integer of about {int(n.bit_length() * math.log10(2)) + 1} digits"


def _shown(path: list[str | int], limit: int = 6) -> str:
    if len(path) <= limit:
        return key_path(path)
    return key_path(path[:limit]) + "..."


def check_tree(data: Any) -> Any:
    """Check a parsed document without recursion: the depth of its arrays and tables, and
    the size of its integers (NaN and infinities are left to the validators: in TOML they
    are legal literals, and the validator can say which key wants a finite number).

    Returns:
        ``data`` unchanged.

    Raises:
        DocumentError: nesting deeper than :data:`MAX_DEPTH`, or an integer beyond
            :data:`MAX_INT` (the message gives the key path).
    """
    stack: list[tuple[Any, int]] = [([data], -1)]  # a list around it: a bare value too
    while stack:
        node, depth = stack.pop()
        values = node.values() if type(node) is dict else node
        for x in values:
            t = type(x)
            if t is dict or t is list or t is tuple:
                if depth + 1 >= MAX_DEPTH:
                    raise DocumentError(
                        f"{_shown(_path_to(data, x))}: nested deeper than {MAX_DEPTH} levels "
                        "of arrays and tables"
                    )
                stack.append((x, depth + 1))
            elif t is int and (x > MAX_INT or x < -MAX_INT):
                raise DocumentError(
                    f"{_shown(_path_to(data, x))}: {integer_size(x)} is too large "
                    f"(integers are at most 2^53 = {MAX_INT} in size)"
                )
    return data


def _path_to(data: Any, target: Any) -> list[str | int]:
    """The key path of the first value that is ``target`` (by identity), for a message."""
    if data is target or type(data) not in (dict, list, tuple):
        return []
    stack: list[tuple[Any, list[str | int]]] = [(data, [])]
    while stack:
        node, path = stack.pop()
        items = node.items() if type(node) is dict else enumerate(node)
        for key, x in items:
            here = [*path, key if isinstance(key, int) else str(key)]
            if x is target:
                return here
            if type(x) in (dict, list, tuple) and len(here) <= MAX_DEPTH:
                stack.append((x, here))
    return []


class _Number(ValueError):
    def __init__(self, message: str) -> None:
        super().__init__(message)


def _json_int(text: str) -> int:
    if len(text.lstrip("-")) > MAX_INT_DIGITS:
        raise _Number(
            f"an integer of {len(text.lstrip('-'))} digits is too large "
            f"(integers are at most 2^53 = {MAX_INT} in size)"
        )
    return int(text)


def _json_float(text: str) -> float:
    if len(text) > 100:
        raise _Number(f"a number written with {len(text)} characters is too long")
    v = float(text)
    if not math.isfinite(v):
        raise _Number(f"the number {text[:40]} is out of range (beyond 1.8e308)")
    return v


def _json_constant(name: str) -> Any:
    raise _Number(f"{name} is not a JSON number (JSON numbers are finite)")


def _loads(text: str, object_pairs_hook) -> Any:
    """json.loads with the number rules of :func:`parse_json` and the given object hook."""
    return json.loads(
        text,
        parse_int=_json_int,
        parse_float=_json_float,
        parse_constant=_json_constant,
        object_pairs_hook=object_pairs_hook,
    )


def parse_json(text: str) -> Any:
    """Parse JSON text with the bounds of :func:`check_tree`; NaN, Infinity and numbers
    beyond the float range are refused.

    Raises:
        DocumentError: ``not valid JSON (...)``, a bound exceeded, or
            :class:`DuplicateKeyError`: a key given twice in one object (the message names
            it and the key path of its object).
    """
    try:
        data = _loads(text, unique_keys)
    except DuplicateKeyError as exc:
        raise DuplicateKeyError(exc.key, _duplicate_place(text)) from None
    except json.JSONDecodeError as exc:
        raise DocumentError(f"not valid JSON ({exc})") from None
    except _Number as exc:
        raise DocumentError(f"not valid JSON: {exc}") from None
    except RecursionError:
        raise DocumentError(
            f"nested deeper than {MAX_DEPTH} levels of arrays and objects"
        ) from None
    return check_tree(data)


class _Pairs(list):
    """A JSON object kept as its list of (key, value) pairs, repeats and all."""


def _duplicate_place(text: str) -> str | None:
    """Where the first object with a key given twice sits (``features.action``), found by
    parsing again with every object kept as its pairs, so that an object dropped by a
    repeated key further out is found too (only after :func:`unique_keys` refused: the
    common path parses once); None at the top level."""
    marked: list[_Pairs] = []

    def keep(pairs: list[tuple[str, Any]]) -> _Pairs:
        out = _Pairs(pairs)
        if not marked and len({k for k, _ in pairs}) != len(pairs):
            marked.append(out)
        return out

    try:
        data = _loads(text, keep)
    except (ValueError, RecursionError):  # a fault after the repeated key: name the key alone
        return None
    if not marked:
        return None
    stack: list[tuple[Any, list[str | int]]] = [(data, [])]
    while stack:
        node, path = stack.pop()
        if node is marked[0]:
            return _shown(path) if path else None
        if type(node) is _Pairs:
            stack.extend((v, [*path, k]) for k, v in node)
        elif type(node) is list:
            stack.extend((v, [*path, i]) for i, v in enumerate(node))
    return None


def parse_toml(text: str) -> dict[str, Any]:
    """Parse TOML text with the bounds of :func:`check_tree`.

    Raises:
        DocumentError: ``malformed TOML: ...`` or a bound exceeded.
    """
    m = _LONG_DOTTED_KEY.search(text) if text.count(".") >= MAX_DEPTH else None
    if m is not None:  # tomllib's memory grows with the square of a dotted key's length
        line = text.count("\n", 0, m.start()) + 1
        raise DocumentError(
            f"a dotted key of more than {MAX_DEPTH} parts at line {line}; tables nest at "
            f"most {MAX_DEPTH} levels"
        )
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DocumentError(f"malformed TOML: {exc}") from None
    except RecursionError:
        raise DocumentError(f"nested deeper than {MAX_DEPTH} levels of arrays and tables") from None
    except ValueError as exc:  # Python's limit on converting long integers (4,300 digits)
        m = _LONG_DIGITS.search(text)
        if m is None:
            raise DocumentError(f"malformed TOML: {exc}") from None
        line = text.count("\n", 0, m.start()) + 1
        raise DocumentError(
            f"an integer of {m.end() - m.start()} digits at line {line} is too large "
            f"(integers are at most 2^53 = {MAX_INT} in size)"
        ) from None
    return check_tree(data)


_LONG_DIGITS = re.compile(r"[0-9_]{4000,}")
_KEY_PART = r"""(?:[A-Za-z0-9_-]++|"(?:[^"\\\n]|\\.)*+"|'[^'\n]*+')"""
_LONG_DOTTED_KEY = re.compile(
    r"""(?<![A-Za-z0-9_"'-])(?:""" + _KEY_PART + r"[ \t]*+\.[ \t]*+){" + str(MAX_DEPTH) + "}"
)
"""MAX_DEPTH key parts joined by dots (possessive, starting at a part: linear time). It
may also match inside a string, which a problem file has no reason to hold."""
