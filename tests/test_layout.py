"""The package's layout: every exported name exists, and no module reaches into another
module's private names (one implementation per idea, public where it belongs)."""

from __future__ import annotations

import ast
import importlib
import pathlib

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "planner"


def _module_name(path: pathlib.Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _private_imports() -> list[str]:
    """Every ``from X import _name`` in the package where X is another module (absolute or
    relative) and _name is not itself a module."""
    hits = []
    for path in sorted(PACKAGE.rglob("*.py")):
        here = _module_name(path)
        package = here if path.name == "__init__.py" else here.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.ImportFrom):
                continue
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            if not source.startswith("planner"):
                continue
            for alias in node.names:
                name = alias.name
                if not name.startswith("_") or name.startswith("__"):
                    continue
                if (
                    (PACKAGE.parent / (source + "." + name).replace(".", "/"))
                    .with_suffix(".py")
                    .exists()
                ):
                    continue  # a private module, imported as a module
                hits.append(f"{path.relative_to(PACKAGE.parent)}: from {source} import {name}")
    return hits


def test_no_module_imports_another_modules_private_name():
    assert _private_imports() == []


PACKAGES = sorted(_module_name(p) for p in PACKAGE.rglob("__init__.py") if "builtin" not in p.parts)


@pytest.mark.parametrize("name", PACKAGES)
def test_every_exported_name_exists(name):
    module = importlib.import_module(name)
    exported = getattr(module, "__all__", [])
    missing = [n for n in exported if not hasattr(module, n)]
    assert missing == []
    assert len(exported) == len(set(exported))
