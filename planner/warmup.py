"""The compiled kernels (numba): what compiling them costs, said while it happens, and
``planner warm-up``, which compiles them all at once.

Each kernel of :mod:`planner.analytic.kernels` and :mod:`planner.ik.kernels` is compiled
the first time it is called and kept in numba's cache (``__pycache__`` beside the module,
or ``NUMBA_CACHE_DIR``); later runs load only the kernels they call, from the cache. The
first run after an install therefore compiles what its command needs, which takes from
seconds to a minute: :func:`report_compiles` says so on a stream (the CLI's stderr), kernel
by kernel, and :func:`warm_up` compiles up front the kernels the commands use.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

__all__ = ["KERNEL_MODULES", "kernels", "report_compiles", "warm_up", "watch_compiles"]

KERNEL_MODULES = ("planner.analytic.kernels", "planner.ik.kernels")
"""The modules whose numba kernels the planner compiles and caches."""

_stream: IO[str] | None = None  # where compiles are reported (None: not reported)
_state: dict = {"compiled": set(), "announced": False, "started": 0.0, "width": 0}
_watching = False


def kernels() -> dict[str, object]:
    """Every kernel of :data:`KERNEL_MODULES`, ``{"module.name": implementation}`` (imports
    the modules; the implementations are numba's dispatchers once the process runs
    compiled, see :mod:`planner.jit`)."""
    import importlib

    from planner import jit

    for name in KERNEL_MODULES:
        importlib.import_module(name)
    out: dict[str, object] = {}
    for k in jit.kernels():
        module = k.py_func.__module__
        if module in KERNEL_MODULES:
            out[f"{module.rsplit('.', 2)[-2]}.{k.__name__}"] = k.impl or k
    return out


def watch_compiles() -> None:
    """Listen to numba's compile events (a kernel module calls this once numba is
    imported); what is heard is written only inside :func:`report_compiles`."""
    global _watching
    if _watching:
        return
    from numba.core import event

    class _Listener(event.Listener):
        def on_start(self, ev) -> None:
            dispatcher = ev.data.get("dispatcher")
            module = getattr(getattr(dispatcher, "py_func", None), "__module__", "")
            if _stream is not None and module in KERNEL_MODULES:
                _compiling(dispatcher.py_func.__name__, id(dispatcher))

        def on_end(self, ev) -> None:
            pass

    event.register("numba:compile", _Listener())
    _watching = True


def _total() -> int:
    return len(kernels())


def _compiling(name: str, key: int) -> None:
    assert _stream is not None
    s = _state
    if key in s["compiled"]:  # another version of a kernel already counted
        return
    if not s["announced"]:
        s["announced"] = True
        s["started"] = time.monotonic()
        s["total"] = _total()
        _stream.write("planner: compiling numerical kernels, once after an install (then cached)\n")
    s["compiled"].add(key)
    done, total = min(len(s["compiled"]), s["total"]), s["total"]
    if _stream.isatty():
        bar = "#" * round(20 * done / total) + "." * (20 - round(20 * done / total))
        line = f"\r  [{bar}] {done}/{total} {name}"
        pad = max(0, s["width"] - len(line))
        s["width"] = len(line)
        _stream.write(line + " " * pad)
    else:
        _stream.write(f"  compiling {done}/{total}: {name}\n")
    _stream.flush()


@contextmanager
def report_compiles(stream: IO[str] | None = None) -> Iterator[None]:
    """Within the block, each kernel compiled (not loaded from the cache) is reported on
    ``stream`` (default stderr): a line saying what happens before the first, then a
    progress bar on a terminal (one line per kernel elsewhere), and the time taken at the
    end. Nothing is written when every kernel comes from the cache."""
    global _stream
    if _stream is not None:  # already reported (planner warm-up inside the CLI's block)
        yield
        return
    _stream = stream if stream is not None else sys.stderr
    _state.update(compiled=set(), announced=False, started=0.0, width=0)
    try:
        yield
    finally:
        out, _stream = _stream, None
        if _state["announced"]:
            took = time.monotonic() - _state["started"]
            _end_bar(out)
            out.write(f"  compiled {len(_state['compiled'])} kernels in {took:.0f} s\n")
            out.flush()


def _end_bar(out: IO[str]) -> None:
    """End the progress bar's line (on a terminal), so that the next line starts afresh."""
    if _state["width"]:
        out.write("\n")
        _state["width"] = 0


def _steps() -> list[tuple[str, Callable[[], object]]]:
    """The calls that reach every kernel: small inputs, every kind of query."""
    import numpy as np

    from planner.analytic import analytic_ik_many, pan_intervals, planar_arm, roll_roots
    from planner.approach import ApproachSet, best_approaches
    from planner.ik import solve_ik, solve_ik_batch
    from planner.model import load_robot
    from planner.placement import radial_reach

    robot = load_robot("so101")
    arm = planar_arm(robot)
    p = np.array([0.25, 0.05, 0.12])
    P = np.array([[0.25, 0.05, 0.12], [0.18, -0.1, 0.05], [0.30, 0.0, 0.20]])
    down = np.array([0.0, 0.0, -1.0])
    sideways = np.array([0.0, 1.0, 0.0])
    sets = (
        ApproachSet.single(sideways),
        ApproachSet.free_roll(down),
        ApproachSet.vertical(),
        ApproachSet.symmetric_about(np.array([1.0, 0.0, 0.0]), down),
        ApproachSet.within_cone(sideways, 20.0),
    )

    def analytic() -> None:
        analytic_ik_many(arm, P, np.tile(down, (len(P), 1)))
        pan_intervals(arm, p)
        roll_roots(arm, p, np.zeros(5))

    def weighted_sets() -> None:
        for s in sets:
            solve_ik(robot, p, s)
        solve_ik(robot, p, sideways, exact_position=True)

    def batched() -> None:
        for s in sets:
            solve_ik_batch(robot, P, s)
        solve_ik_batch(robot, P, sideways, exact_position=True)

    def task() -> None:
        import tempfile

        from planner.verdict import check_problem

        with tempfile.TemporaryDirectory(prefix="planner-warm-up-") as folder:
            path = Path(folder) / "warm_up.toml"
            path.write_text(_TASK)
            check_problem(path, fix=False)

    return [
        ("closed-form IK", analytic),
        ("exact-position analysis", lambda: [best_approaches(robot, P, s) for s in sets]),
        ("weighted IK, one point", lambda: solve_ik(robot, p, sideways)),
        ("weighted IK, sets of approaches", weighted_sets),
        ("batched IK (maps, sweep, check)", batched),
        ("radial reach (placement)", lambda: radial_reach(robot, 0.1, 1.0, 0.0)),
        ("a task file, one target per kind of approach (check)", task),
    ]


_TASK = """\
robot = "so101"

[workpieces.part]
x = 0.22
y = 0.06
yaw_deg = 30.0

[[targets]]
name = "axis"
frame = "part"
point = [0.0, 0.0, 0.02]
approach = { kind = "axis", axis = [0.0, 1.0, 0.0], jaw = [0.0, 0.0, 1.0] }
tolerance_deg = 5.0
tolerance_mm = 2.0

[[targets]]
name = "free_roll"
frame = "part"
point = [0.03, 0.0, 0.02]
approach = { kind = "axis_free_roll", axis = [1.0, 0.0, 0.0] }
tolerance_deg = 5.0
tolerance_mm = 2.0

[[targets]]
name = "vertical"
frame = "world"
point = [0.2, -0.1, 0.03]
approach = { kind = "vertical_any_yaw" }
tolerance_deg = 5.0
tolerance_mm = 2.0

[[targets]]
name = "symmetric"
frame = "part"
point = [0.0, 0.03, 0.05]
approach = { kind = "symmetric", axis = [1.0, 0.0, 0.0], about = [0.0, 0.0, 1.0], jaw = [0.0, 1.0, 0.0] }
tolerance_deg = 5.0
tolerance_mm = 2.0

[[targets]]
name = "cone"
frame = "base"
point = [0.25, 0.0, 0.1]
approach = { kind = "cone", axis = [0.0, 0.0, -1.0], half_angle_deg = 20.0 }
tolerance_deg = 5.0
tolerance_mm = 2.0
"""


def warm_up(stream: IO[str] | None = None) -> dict[str, object]:
    """Compile (or load from the cache) every kernel, reporting each step on ``stream``.

    Returns:
        ``{"kernels": N, "compiled": n, "seconds": s}``: the number of kernels in
        :data:`KERNEL_MODULES`, how many were compiled by this call (0: all came from the
        cache) and the time taken [s].
    """
    from planner import jit
    from planner.errors import PlannerError

    out = stream if stream is not None else sys.stderr
    t0 = time.monotonic()
    for name in KERNEL_MODULES:
        __import__(name)
    if jit.resolve(jit.COMPILED) != jit.COMPILED:
        raise PlannerError(
            f"the kernels run interpreted in this process ({jit.ENV}="
            f"{jit.mode()}): there is nothing to compile"
        )
    with report_compiles(out):
        steps = _steps()
        for i, (what, call) in enumerate(steps, 1):
            _end_bar(out)
            out.write(f"planner warm-up: {i}/{len(steps)} {what}\n")
            out.flush()
            call()
        compiled = len(_state["compiled"])
    return {"kernels": _total(), "compiled": compiled, "seconds": time.monotonic() - t0}
