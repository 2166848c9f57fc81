"""Public names of a package, imported on first use.

A package ``__init__`` lists where each of its public names lives and hands the list to
:func:`lazy_exports`; the module that holds a name is imported the first time the name
is read (``planner.solve_ik``, ``from planner.ik import solve_ik``), not when the package
is. A name must not also be a submodule's name (the import system would put the module
in its place), so a package with such a name imports it directly. So ``planner --help`` does not load MuJoCo, numba, SciPy or CasADi, and each command
loads only what it uses.

    from planner._lazy import lazy_exports

    __getattr__, __dir__ = lazy_exports(__name__, {
        "planner.ik.result": ("DEFAULT_WEIGHTS", "IKBatch", "IKResult"),
        "planner.ik.solve": ("solve_ik", "solve_ik_batch"),
    })
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Iterable, Mapping

from planner._startup import deferred_interrupt

__all__ = ["lazy_exports"]


def lazy_exports(
    package: str, where: Mapping[str, Iterable[str]]
) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """The module ``__getattr__`` and ``__dir__`` of a package whose public names are
    imported on first use.

    Args:
        package: the package's ``__name__``.
        where: module name -> the names it holds that the package exports.

    Returns:
        ``(__getattr__, __dir__)``: the first imports the module holding a name the first
        time it is read and keeps the value in the package (later reads are plain
        attribute reads); the second lists the exported names beside the package's own.
    """
    home: dict[str, str] = {}
    for module, names in where.items():
        for name in names:
            if name in home:
                raise ValueError(f"{package}: {name} is exported from two modules")
            home[name] = module

    def __getattr__(name: str) -> object:
        module = home.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        # Ctrl-C while a C extension initialises (MuJoCo's bindings): an interruption,
        # not "ImportError: initialization failed"
        with deferred_interrupt():
            value = getattr(importlib.import_module(module), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(home))

    return __getattr__, __dir__
