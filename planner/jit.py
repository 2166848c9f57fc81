"""How the planner's inner loops run: compiled by numba, or the same Python source run by
the interpreter.

The kernels of :data:`planner.warmup.KERNEL_MODULES` are written once, in the subset of
Python that numba compiles, and decorated with :func:`njit` from here. Each process then
runs them in one of two modes, chosen once, before the first kernel runs:

- ``compiled``: numba compiles each kernel the first time it is called (or loads it from
  its cache) - microseconds per call, but importing numba and loading the cached kernels
  costs about a second per process, and compiling them after an install about a minute;
- ``interpreted``: the Python functions themselves - about a hundred times slower per
  call, no start-up cost. A command that makes a few hundred kernel calls (``planner ik``
  for one point, ``planner check`` on a file without a fix to search) answers sooner so.

Both run the same source, so they give the same answers (to rounding: the tests compare
them on random inputs). The library runs compiled unless told otherwise; the CLI asks for
the interpreter when a command's work is small (:func:`prefer`). The environment variable
``PLANNER_KERNELS`` (``compiled`` or ``interpreted``) overrides both.
"""

from __future__ import annotations

import hashlib
import os
import sys
import threading
from pathlib import Path

__all__ = [
    "COMPILED",
    "INTERPRETED",
    "Kernel",
    "cache_warm",
    "held_call",
    "holding",
    "kernels",
    "mode",
    "njit",
    "prange",
    "prefer",
    "resolve",
]

COMPILED = "compiled"
INTERPRETED = "interpreted"
ENV = "PLANNER_KERNELS"

prange = range
"""The parallel loop: ``range`` when interpreted, numba's ``prange`` once compiled (each
kernel module's global is rebound)."""

_lock = threading.RLock()
_registry: list[Kernel] = []
_mode: str | None = None  # the mode in force, once resolved
_preferred: str | None = None


class Kernel:
    """A kernel before the mode is chosen: calling it chooses the mode (:func:`resolve`)
    and runs the chosen implementation. Once chosen, the kernel module's own global is
    rebound to that implementation (numba's dispatcher or the function itself), so kernels
    call each other directly; a :class:`Kernel` kept elsewhere forwards."""

    def __init__(self, py_func, options: dict) -> None:
        self.py_func = py_func
        self.options = options
        self.impl = None
        self.__name__ = py_func.__name__
        self.__qualname__ = py_func.__qualname__
        self.__doc__ = py_func.__doc__

    def __call__(self, *args):
        impl = self.impl
        if impl is None:
            resolve()
            impl = self.impl
        return impl(*args)

    def __repr__(self) -> str:
        return f"<kernel {self.py_func.__module__}.{self.__qualname__} ({_mode or 'unresolved'})>"


def njit(*args, **options):
    """``numba.njit`` for the planner's kernels (``@njit`` or ``@njit(cache=True, ...)``):
    the options go to numba when the process runs compiled."""
    if args and callable(args[0]) and not options:
        return _register(args[0], {})

    def decorate(fn):
        return _register(fn, options)

    return decorate


def _register(fn, options: dict):
    with _lock:
        k = Kernel(fn, options)
        _registry.append(k)
        if _mode is not None:  # a module imported after the choice: bind it at once
            if _mode == COMPILED:
                from planner._startup import deferred_signals

                with deferred_signals():  # as in resolve: the first dispatcher sets up LLVM
                    _bind(k, _numba())
            else:
                _bind(k, None)
            return k.impl
        return k


def mode() -> str | None:
    """The mode in force (``compiled`` or ``interpreted``), or None before any kernel ran."""
    return _mode


def _env_mode() -> str | None:
    value = os.environ.get(ENV, "").strip().lower()
    if not value:
        return None
    if value not in (COMPILED, INTERPRETED):
        from planner.errors import InputError

        raise InputError(f"{ENV}={value!r}: use {COMPILED} or {INTERPRETED}")
    return value


def prefer(wanted: str) -> str:
    """Ask for a mode before any kernel runs (the environment's ``PLANNER_KERNELS`` still
    decides when set); returns the mode that will be in force. Once chosen, a mode stays
    for the life of the process."""
    global _preferred
    if wanted not in (COMPILED, INTERPRETED):
        raise ValueError(f"unknown kernel mode {wanted!r}")
    with _lock:
        if _mode is not None:
            return _mode
        _preferred = wanted
        return _env_mode() or wanted


def resolve(wanted: str | None = None) -> str:
    """Choose the mode now (the environment's, else ``wanted``, else the one preferred,
    else compiled) and bind every kernel; returns the mode in force. A process whose mode
    is chosen already keeps it."""
    global _mode
    with _lock:
        if _mode is not None:
            return _mode
        chosen = _env_mode() or wanted or _preferred or COMPILED
        if chosen != COMPILED:
            _mode = chosen
            for k in list(_registry):
                _bind(k, None)
            return _mode
        from planner._startup import deferred_signals

        # numba's import, its CPU target's set-up (LLVM's code generator, made with the
        # first dispatcher) and the listeners, with the stop signals held: a Ctrl-C raised
        # half-way through left them half made, and the first kernel call crashed the
        # process (SIGSEGV); a held signal acts once they are complete
        with deferred_signals():
            numba = _numba()
            _mode = chosen
            for k in list(_registry):
                _bind(k, numba)
            from planner.warmup import watch_compiles

            _hold_signals_while_compiling()
            watch_compiles()
        return _mode


_holding = False


def _hold_signals_while_compiling() -> None:
    """Hold the main thread's stop signals while numba holds its compiler lock (every
    compile and every load from the cache runs under it; numba's event API announces it),
    and act on them once it is released. A Ctrl-C raised as KeyboardInterrupt in there
    lands inside llvmlite's object handling (in its finalisers, which Python then
    reports as ignored) and left half-disposed objects behind: the process crashed with
    SIGSEGV, before it could say it was interrupted."""
    global _holding
    if _holding:
        return
    from numba.core import event

    from planner._startup import deferred_signals

    class _Hold(event.Listener):
        def __init__(self) -> None:
            self.depth = 0
            self.block: deferred_signals | None = None

        def on_start(self, ev) -> None:  # noqa: ARG002 - the listener's signature
            if threading.current_thread() is not threading.main_thread():
                return
            self.depth += 1
            if self.depth == 1:
                self.block = deferred_signals()
                self.block.__enter__()

        def on_end(self, ev) -> None:  # noqa: ARG002
            if threading.current_thread() is not threading.main_thread() or self.depth == 0:
                return
            self.depth -= 1
            if self.depth == 0 and self.block is not None:
                block, self.block = self.block, None
                block.__exit__(None, None, None)  # a held signal acts here, lock released

    event.register("numba:compiler_lock", _Hold())
    _holding = True


_held = threading.local()  # .depth: open blocks of `holding` in this thread


class holding:  # noqa: N801 - used as a function, like contextlib's
    """A block within which the main thread's stop signals are held (see
    :func:`held_call`), entered once for many kernel calls: each :func:`held_call` inside
    it is then a plain call. Setting the three handlers and restoring them costs about
    15 us, which, paid by each of a single IK solve's six kernel calls, was a tenth of
    the solve. Nested blocks hold once."""

    def __enter__(self):
        depth = getattr(_held, "depth", 0)
        _held.depth = depth + 1
        self._block = None
        if depth == 0:
            from planner._startup import deferred_signals

            self._block = deferred_signals()
            try:
                self._block.__enter__()
            except BaseException:
                _held.depth = depth
                raise
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        _held.depth -= 1
        if self._block is not None:
            self._block.__exit__(exc_type, exc, tb)  # a held signal acts here


def held_call(kernel, *args):
    """``kernel(*args)`` with the main thread's stop signals held until it returns (then
    acted on). numba boxes a kernel's returned tuple item by item; a KeyboardInterrupt
    raised meanwhile left a NULL item in it, and unpacking the tuple crashed the process
    (SIGSEGV, seen in a core dump of a map run stopped by Ctrl-C). For the calls of the
    kernels that return tuples; inside a :class:`holding` block, a plain call."""
    if getattr(_held, "depth", 0):
        return kernel(*args)
    with holding():
        return kernel(*args)


def _numba():
    """numba, imported. Its callers hold the stop signals: one while numba's C extensions
    (llvmlite, scipy.linalg) initialise crashed the process (SIGSEGV)."""
    import numba

    return numba


def _bind(k: Kernel, numba) -> None:
    """Bind one kernel to its implementation, and rebind its module's globals (the kernel
    itself, kernels imported from other kernel modules, and ``prange``)."""
    if k.impl is None:
        k.impl = k.py_func if numba is None else numba.njit(**k.options)(k.py_func)
    g = k.py_func.__globals__
    for name, value in list(g.items()):
        if isinstance(value, Kernel):
            if value.impl is None:
                _bind(value, numba)
            g[name] = value.impl
    if "prange" in g and g["prange"] is range and numba is not None:
        g["prange"] = numba.prange


def kernels() -> list[Kernel]:
    """Every kernel registered so far (those of the kernel modules imported)."""
    return list(_registry)


def cache_warm() -> bool:
    """Whether numba's cache (under ``NUMBA_CACHE_DIR`` when set, else beside each module)
    holds most registered kernels (at least half; a command calls only some of them),
    judged by their index files alone, without importing numba: a compiled run would then
    mostly load kernels instead of compiling them. Only a choice of speed rests on it. (A
    cache elsewhere, such as numba's user-wide one, is not looked at: it counts as cold.)"""
    tag = f"py{sys.version_info[0]}{sys.version_info[1]}{getattr(sys, 'abiflags', '')}"
    user_dir = os.environ.get("NUMBA_CACHE_DIR")
    folders: dict[str, list[Path]] = {}
    cached = 0
    for k in kernels():
        source = Path(k.py_func.__code__.co_filename)
        places = folders.get(str(source))
        if places is None:
            places = [source.parent / "__pycache__"]
            if user_dir:  # numba's _UserProvidedCacheLocator (first): folder name + SHA1
                folder = os.path.dirname(os.path.abspath(source))
                digest = hashlib.sha1(folder.encode()).hexdigest()
                sub = "_".join([os.path.split(folder)[-1], digest])
                places = [Path(os.path.abspath(user_dir)) / sub]
            folders[str(source)] = places
        name = (
            f"{source.stem}.{k.py_func.__qualname__.replace('<', '').replace('>', '')}"
            f"-{k.py_func.__code__.co_firstlineno}.{tag}.nbi"
        )
        cached += any((place / name).is_file() for place in places)
    return bool(_registry) and 2 * cached >= len(_registry)
