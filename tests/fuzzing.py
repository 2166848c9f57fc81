"""Helpers for the property-based (hypothesis) tests of the loaders and the CLI.

- :data:`FUZZ`: hypothesis settings for CI: derandomized (the same cases on every run, so
  CI is deterministic), no example database, no deadline (shared machines), and
  ``FUZZ_EXAMPLES`` cases per test (2,000 unless ``PLANNER_FUZZ_EXAMPLES`` says otherwise).
- :func:`toml_dumps`: a small TOML writer for what ``tomllib`` returns (the tests mutate
  parsed problem files and write them back).
- strategies for hostile values, and for mutations of a parsed tree, of a text and of an
  XML document.
- :func:`assert_one_line_error`: the contract every ``PlannerError`` keeps.
- :class:`FileAccessWatch`: inotify (Linux) on a folder, to show that loading a hostile file
  opened nothing in it, whichever library (Python, MuJoCo's C++) would have done it.
"""

from __future__ import annotations

import contextlib
import copy
import ctypes
import ctypes.util
import json
import math
import os
import struct
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from planner.errors import PlannerError

__all__ = [
    "FUZZ",
    "FUZZ_EXAMPLES",
    "fuzz_settings",
    "FileAccessWatch",
    "assert_one_line_error",
    "hostile_floats",
    "hostile_numbers_text",
    "hostile_strings",
    "in_directory",
    "mutated_text",
    "mutated_tree",
    "mutated_xml",
    "toml_dumps",
    "toml_values",
]

FUZZ_EXAMPLES = int(os.environ.get("PLANNER_FUZZ_EXAMPLES", "2000"))


def fuzz_settings(share: float = 1.0) -> settings:
    """Hypothesis settings for a fuzz test that runs ``share`` of the FUZZ_EXAMPLES cases of
    its input kind (two tests of one kind at 0.5 each make the 2,000)."""
    return settings(
        max_examples=max(1, round(FUZZ_EXAMPLES * share)),
        derandomize=True,
        database=None,
        deadline=None,
        print_blob=True,
        suppress_health_check=[
            HealthCheck.too_slow,
            HealthCheck.data_too_large,
            HealthCheck.filter_too_much,
            HealthCheck.function_scoped_fixture,
        ],
    )


FUZZ = fuzz_settings()
"""Settings of every fuzz test (hypothesis' derandomize: a fixed seed per test)."""


def assert_one_line_error(exc: BaseException, *, starts_with: str | None = None) -> None:
    """A PlannerError whose message is one non-empty line (the CLI prints it as it is)."""
    assert isinstance(exc, PlannerError), f"{type(exc).__name__}: {exc}"
    message = str(exc)
    assert message.strip(), f"{type(exc).__name__} with an empty message"
    assert "\n" not in message and "\r" not in message, repr(message)
    if starts_with is not None:
        assert message.startswith(starts_with), (message, starts_with)


@contextlib.contextmanager
def in_directory(path: Path) -> Iterator[Path]:
    """Run with ``path`` as the working directory (hypothesis runs many cases per test, so
    pytest's monkeypatch.chdir, a function-scoped fixture, does not fit)."""
    old = os.getcwd()
    os.chdir(path)
    try:
        yield path
    finally:
        os.chdir(old)


def run_cli(argv: list[str], folder: Path) -> tuple[object, str, str]:
    """``planner ARGV`` in this process from ``folder``: (exit status, stdout, stderr)."""
    import io

    from planner.cli import main

    out, err = io.StringIO(), io.StringIO()
    with in_directory(folder), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            result: object = main(argv)
        except SystemExit as exc:
            result = exc.code
    return result, out.getvalue(), err.getvalue()


# ----------------------------------------------------------------------------- TOML


def _toml_key(key: str) -> str:
    if key and all(c.isalnum() or c in "_-" for c in key) and key.isascii():
        return key
    return _toml_string(key)


def _toml_string(s: str) -> str:
    out = ['"']
    for ch in s:
        o = ord(ch)
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif o < 0x20 or o == 0x7F:
            out.append(f"\\u{o:04x}")
        elif 0xD800 <= o <= 0xDFFF:  # lone surrogates cannot be written in UTF-8
            out.append("\\ufffd")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return (
            "{" + ", ".join(f"{_toml_key(str(k))} = {_toml_value(x)}" for k, x in v.items()) + "}"
        )
    raise TypeError(f"no TOML for {type(v).__name__}")


def toml_dumps(doc: dict) -> str:
    """TOML text for a document of tables, arrays and scalars (one ``key = value`` line per
    top-level key, inline tables below that): ``tomllib.loads(toml_dumps(d)) == d``."""
    return "".join(f"{_toml_key(str(k))} = {_toml_value(v)}\n" for k, v in doc.items())


# ------------------------------------------------------------------- hostile values

_EXTREME_FLOATS = [
    0.0,
    -0.0,
    1e-9,
    -1e-9,
    5e-324,
    2.2250738585072014e-308,
    1e-300,
    1.0,
    -1.0,
    0.5,
    180.0,
    360.0,
    1e6,
    1e9,
    1e15,
    1e300,
    -1e300,
    1.7976931348623157e308,
    -1.7976931348623157e308,
    math.inf,
    -math.inf,
    math.nan,
]


def hostile_floats() -> st.SearchStrategy[float]:
    """Floats that break careless numerics: extremes, signed zeros, inf, nan, subnormals."""
    return st.one_of(
        st.sampled_from(_EXTREME_FLOATS),
        st.floats(allow_nan=True, allow_infinity=True),
        st.floats(-2.0, 2.0),
    )


def hostile_numbers_text() -> st.SearchStrategy[str]:
    """Number-like strings for XML attributes and command-line arguments."""
    return st.one_of(
        st.sampled_from(
            [
                "0",
                "-0",
                "1",
                "nan",
                "NaN",
                "-nan",
                "inf",
                "-inf",
                "Infinity",
                "1e999",
                "-1e999",
                "1e308",
                "-1e308",
                "1e300",
                "5e-324",
                "1e-320",
                "0x10",
                "1_000",
                "1,5",
                " 1",
                "",
                "--",
                "-",
                "1e",
                ".",
                "9" * 400,
                "0." + "0" * 400 + "1",
                "1" + "0" * 20,
                "1 2 3",
                "1 2 3 4 5 6 7 8",
            ]
        ),
        hostile_floats().map(repr),
        st.integers(-(2**70), 2**70).map(str),
    )


def hostile_strings(*, nul: bool = True, surrogates: bool = True) -> st.SearchStrategy[str]:
    """Names and paths that break careless code: empty, control characters, NUL, very
    long, path traversal, devices, unicode (without NUL bytes or lone surrogates when
    asked: file names and XML cannot hold them)."""
    values = [
        v
        for v in _HOSTILE_STRINGS
        if (nul or "\x00" not in v) and (surrogates or "\ud800" not in v)
    ]
    text = st.text(
        st.characters(
            codec="utf-8",
            exclude_characters="" if nul else "\x00",
            exclude_categories=() if surrogates else ("Cs",),
        ),
        max_size=20,
    )
    return st.one_of(st.sampled_from(values), text)


_HOSTILE_STRINGS = [
    "",
    " ",
    "-",
    "--",
    ".",
    "..",
    "/",
    "a\x00b",
    "\n",
    "tab\there",
    "x" * 300,
    "x" * 5000,
    "../../../../etc/passwd",
    "/etc/passwd",
    "/dev/zero",
    "/dev/null",
    "/proc/self/environ",
    "file:///etc/passwd",
    "package://so101/meshes/base.stl",
    "http://127.0.0.1:1/x",
    "C:\\robot.urdf",
    "~/robot.urdf",
    "$HOME/robot.urdf",
    "so101",
    "SO101",
    "so101 ",
    "lekiwi",
    "koch",
    "so100",
    "tool",
    "gripper_frame_link",
    "base",
    "world",
    "Ω≈ç√",
    "\U0001f916",
    "\ud800",
    "\ufeffbom",
    "nan",
    "inf",
    "0",
]


def toml_scalars() -> st.SearchStrategy[Any]:
    return st.one_of(
        st.booleans(),
        st.integers(-(2**63), 2**63 - 1),
        hostile_floats(),
        hostile_strings(),
    )


def toml_values() -> st.SearchStrategy[Any]:
    """Any value a TOML document can hold (arrays and tables nested a few levels)."""
    return st.recursive(
        toml_scalars(),
        lambda inner: st.one_of(
            st.lists(inner, max_size=5),
            st.dictionaries(st.sampled_from(_KEYS) | st.text(max_size=8), inner, max_size=4),
        ),
        max_leaves=12,
    )


# keys the problem schema knows, so that mutations build plausible documents
_KEYS = [
    "robot",
    "name",
    "urdf",
    "tool_frame",
    "base_frame",
    "description",
    "joint_limits_deg",
    "targets",
    "point",
    "frame",
    "approach",
    "kind",
    "axis",
    "jaw",
    "about",
    "half_angle_deg",
    "tolerance_deg",
    "tolerance_mm",
    "action",
    "workpieces",
    "x",
    "y",
    "z",
    "yaw_deg",
    "placement",
    "region",
    "keep_outs",
    "yaw_range_deg",
    "error_mm",
    "error_deg",
    "scene",
    "table",
    "height",
    "obstacles",
    "shape",
    "position",
    "size",
    "radius",
    "length",
    "rpy_deg",
    "turntable",
    "centre",
    "center",
    "angle_deg",
    "range_deg",
    "carries",
    "mobile_base",
    "odometry_std",
    "x_mm",
    "y_mm",
    "shoulder_pan",
    "wrist_flex",
]


# ---------------------------------------------------------------- tree mutations


def _paths(tree: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path (keys and indices) to a node of a tree of dicts and lists."""
    out = [prefix]
    if isinstance(tree, dict):
        for k, v in tree.items():
            out.extend(_paths(v, prefix + (k,)))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            out.extend(_paths(v, prefix + (i,)))
    return out


def _get(tree: Any, path: tuple) -> Any:
    for p in path:
        tree = tree[p]
    return tree


@st.composite
def mutated_tree(draw, seeds: list[dict], max_mutations: int = 4) -> dict:
    """A copy of one of ``seeds`` with a few random edits: a value replaced by another
    (of any type, or a hostile number or string), a key deleted, an unknown or known key
    added, an array entry duplicated or deleted, a subtree moved elsewhere."""
    doc = copy.deepcopy(draw(st.sampled_from(seeds)))
    for _ in range(draw(st.integers(1, max_mutations))):
        paths = _paths(doc)
        path = draw(st.sampled_from(paths))
        node = _get(doc, path)
        parent = _get(doc, path[:-1]) if path else None
        op = draw(
            st.sampled_from(["replace", "replace", "number", "delete", "add", "duplicate", "graft"])
        )
        if op in ("replace", "number") and parent is not None:
            if op == "number":
                value = draw(st.one_of(hostile_floats(), st.integers(-(2**63), 2**63 - 1)))
            else:
                value = draw(toml_values())
            parent[path[-1]] = value
        elif op == "delete" and parent is not None:
            del parent[path[-1]]
        elif op == "add" and isinstance(node, dict):
            node[draw(st.sampled_from(_KEYS) | st.text(max_size=8))] = draw(toml_values())
        elif op == "add" and isinstance(node, list):
            node.insert(draw(st.integers(0, len(node))), draw(toml_values()))
        elif op == "duplicate" and isinstance(parent, list):
            parent.append(copy.deepcopy(node))
        elif op == "graft" and parent is not None:
            donor = _get(doc, draw(st.sampled_from(paths)))
            parent[path[-1]] = copy.deepcopy(donor)
    return doc


# ---------------------------------------------------------------- text mutations

_SNIPPETS = [
    "\x00",
    "\ufeff",
    "\r\n",
    "\\",
    '"',
    "'''",
    '"""',
    "[",
    "]",
    "[[",
    "]]",
    "{",
    "}",
    "=",
    "#",
    "nan",
    "inf",
    "1e999",
    "9" * 40,
    "\n[targets]\n",
    "\n[[targets]]\n",
    "\nrobot = 1\n",
    "<",
    ">",
    "&",
    "&amp;",
    "&lol;",
    "<!--",
    "-->",
    "<![CDATA[",
    "]]>",
    "<?xml version='1.0'?>",
    '<!DOCTYPE r [<!ENTITY x "y">]>',
    '<!DOCTYPE r SYSTEM "file:///etc/passwd">',
    '<!ENTITY % p SYSTEM "file:///etc/passwd">',
    '<xi:include xmlns:xi="http://www.w3.org/2001/XInclude" href="/etc/passwd" parse="text"/>',
    '<include file="/etc/passwd"/>',
    "</",
    "/>",
]


@st.composite
def mutated_text(draw, seeds: list[str], max_mutations: int = 4) -> bytes:
    """One of ``seeds`` with a few byte-level edits: a span deleted, duplicated or
    replaced by random bytes or by a syntax snippet; sometimes cut short."""
    data = bytearray(draw(st.sampled_from(seeds)).encode("utf-8"))
    for _ in range(draw(st.integers(1, max_mutations))):
        n = len(data)
        i = draw(st.integers(0, n))
        j = min(n, i + draw(st.integers(0, 40)))
        op = draw(st.sampled_from(["delete", "duplicate", "bytes", "snippet", "snippet", "cut"]))
        if op == "delete":
            del data[i:j]
        elif op == "duplicate":
            data[j:j] = data[i:j]
        elif op == "bytes":
            data[i:j] = draw(st.binary(max_size=8))
        elif op == "snippet":
            data[i:i] = draw(st.sampled_from(_SNIPPETS)).encode("utf-8", "surrogatepass")
        elif op == "cut":
            del data[i:]
    return bytes(data)


# ----------------------------------------------------------------- XML mutations

_HOSTILE_ATTRIBUTES = [
    ("file", "/etc/passwd"),
    ("filename", "file:///etc/passwd"),
    ("meshdir", "/"),
    ("assetdir", "/"),
    ("texturedir", "/"),
    ("href", "/etc/passwd"),
    ("model", "m"),
    ("mesh", "m"),
    ("class", "nosuchclass"),
    ("childclass", "main"),
]


@st.composite
def mutated_xml(draw, seeds: list[str], max_mutations: int = 4) -> bytes:
    """One of the XML ``seeds`` with a few structural edits (an element deleted,
    duplicated, moved or renamed; an attribute set to a hostile number or name, or
    deleted; an element that names an outside file added), then sometimes a text edit."""
    root = ET.fromstring(draw(st.sampled_from(seeds)))
    tags = sorted({e.tag for e in root.iter()})
    attrs = sorted({a for e in root.iter() for a in e.attrib})
    names = sorted({v for e in root.iter() for k, v in e.attrib.items() if k == "name"})
    for _ in range(draw(st.integers(1, max_mutations))):
        parents = {c: p for p in root.iter() for c in p}
        elements = list(root.iter())
        e = draw(st.sampled_from(elements))
        op = draw(
            st.sampled_from(
                [
                    "attr",
                    "attr",
                    "attr",
                    "delattr",
                    "delete",
                    "duplicate",
                    "move",
                    "rename",
                    "outside",
                ]
            )
        )
        if op == "attr":
            key = draw(st.sampled_from(attrs or ["name"]) | st.sampled_from(["type", "name"]))
            value = draw(
                st.one_of(
                    hostile_numbers_text(),
                    st.sampled_from(names or ["x"]),
                    st.sampled_from(
                        [
                            "revolute",
                            "continuous",
                            "prismatic",
                            "fixed",
                            "floating",
                            "planar",
                            "hinge",
                            "slide",
                            "ball",
                            "free",
                            "mesh",
                            "sdf",
                            "hfield",
                            "box",
                            "capsule",
                        ]
                    ),
                    hostile_strings(nul=False, surrogates=False),
                )
            )
            e.set(key, _xml_safe(value))
        elif op == "delattr" and e.attrib:
            del e.attrib[draw(st.sampled_from(sorted(e.attrib)))]
        elif op == "delete" and e in parents:
            parents[e].remove(e)
        elif op == "duplicate" and e in parents:
            parents[e].append(copy.deepcopy(e))
        elif op == "move" and e in parents:
            target = draw(st.sampled_from(elements))
            if target not in list(e.iter()):  # not into its own subtree
                parents[e].remove(e)
                target.append(e)
        elif op == "rename":
            e.tag = draw(st.sampled_from(tags) | st.sampled_from(["include", "model", "x"]))
        elif op == "outside":
            tag = draw(
                st.sampled_from(["include", "mesh", "texture", "hfield", "skin", "model", "asset"])
            )
            key, value = draw(st.sampled_from(_HOSTILE_ATTRIBUTES))
            ET.SubElement(e, tag, {key: value, "name": "m"})
    text = ET.tostring(root, encoding="unicode")
    if draw(st.integers(0, 3)) == 0:
        return draw(mutated_text([text], max_mutations=2))
    return text.encode("utf-8")


def _xml_safe(s: str) -> str:
    """Characters XML 1.0 cannot hold at all (ET would write them anyway) dropped."""
    return "".join(
        ch
        for ch in s
        if ch in "\t\n\r"
        or (0x20 <= ord(ch) <= 0xD7FF)
        or (0xE000 <= ord(ch) <= 0xFFFD)
        or ord(ch) >= 0x10000
    )


# ----------------------------------------------------------------- file access

_IN_ACCESS, _IN_OPEN = 0x00000001, 0x00000020
_IN_NONBLOCK = 0o4000


class FileAccessWatch:
    """Records every open or read of a file in ``folder`` by any code in any process
    (inotify), so a test can show that nothing outside the given file was touched.

    ``available`` is False where inotify is missing (not Linux); callers skip then.
    """

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self.available = False
        self._fd = -1
        if not sys.platform.startswith("linux"):
            return
        libc_name = ctypes.util.find_library("c")
        if libc_name is None:
            return
        self._libc = ctypes.CDLL(libc_name, use_errno=True)
        fd = self._libc.inotify_init1(_IN_NONBLOCK)
        if fd < 0:
            return
        wd = self._libc.inotify_add_watch(fd, os.fsencode(self.folder), _IN_OPEN | _IN_ACCESS)
        if wd < 0:
            os.close(fd)
            return
        self._fd = fd
        self.available = True

    def events(self) -> list[str]:
        """Names of the files opened or read since the last call."""
        names: list[str] = []
        while True:
            try:
                buf = os.read(self._fd, 65536)
            except BlockingIOError:
                return names
            i = 0
            while i < len(buf):
                _wd, _mask, _cookie, length = struct.unpack_from("iIII", buf, i)
                raw = buf[i + 16 : i + 16 + length].rstrip(b"\0")
                names.append(raw.decode(errors="replace") or "(the folder)")
                i += 16 + length

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> FileAccessWatch:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def dumps_sorted(obj: Any) -> str:
    """JSON with sorted keys (for comparing documents, not bytes)."""
    return json.dumps(obj, sort_keys=True, allow_nan=True)
