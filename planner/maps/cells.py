"""The cells of a map: grids with a size bound, and the one batched solve over them.

Every map solves its cells with :func:`planner.ik.solve_ik_batch`, the solver behind
``planner ik``: a cell's numbers are what ``planner ik`` (weighted mode) or
``planner ik --exact-position`` (exact mode) prints for that point and approach. The
cells go to the solver in chunks, so that progress can be shown and Ctrl-C is answered
within a fraction of a second.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from planner.approach import ApproachSet
from planner.errors import InputError
from planner.ik import DEFAULT_WEIGHTS, IKBatch, solve_ik_batch
from planner.model import Robot

__all__ = [
    "MAP_MODES",
    "MAX_CELLS",
    "CellFields",
    "MIN_STEP_M",
    "check_cells",
    "check_step",
    "grid_axis",
    "grid_fields",
    "grid_range",
    "solve_cells",
]

MAP_MODES = ("exact", "weighted")

MIN_STEP_M = 1e-6
"""The finest grid step [m] a map takes (1 um; far finer steps overflow the cell count)."""

MAX_CELLS = 250_000
"""Most cells a map may have (about 500 x 500): under a minute to about four minutes on
one core (weighted cells out of reach are the slowest, about 0.9 ms each)."""

_CHUNK = 256  # cells per call of the batched solver


def grid_axis(
    lo: float, hi: float, step: float, name: str, step_name: str = "the grid step"
) -> np.ndarray:
    """The values lo, lo + step, ... <= hi of one side of a grid.

    Args:
        name, step_name: how the range and the step are called in the error messages.
    """
    if not all(math.isfinite(v) for v in (lo, hi, step)):
        raise InputError(f"{name} and {step_name} must be finite numbers")
    check_step(step, step_name)
    if hi <= lo:
        raise InputError(f"{name}: the first value must be below the second, got {lo:g} {hi:g}")
    if step > hi - lo + 1e-12:
        raise InputError(
            f"{step_name} {step:g} m is wider than {name} {lo:g}..{hi:g} m: the grid would be "
            "one cell (take a step below the range's width)"
        )
    n = math.floor((hi - lo) / step + 1e-9) + 1
    if n > MAX_CELLS:
        raise InputError(
            f"{name} with {step_name} {step:g} m gives {n:,} cells along one side; a map has "
            f"at most {MAX_CELLS:,} cells"
        )
    return lo + step * np.arange(n)


def grid_range(v, name: str) -> tuple[float, float]:
    """A range (lo, hi) [m] as two floats, or a one-line error: exactly two numbers (a third
    was dropped without a word)."""
    try:
        lo, hi = (float(x) for x in v)
    except (TypeError, ValueError):
        raise InputError(
            f"the {name} must be two numbers (from, to) in metres, got {v!r:.60}"
        ) from None
    return lo, hi


def check_step(step: float, step_name: str = "the grid step") -> None:
    """A one-line error unless step is a finite number of at least :data:`MIN_STEP_M`."""
    if not math.isfinite(step) or step <= 0:
        raise InputError(f"{step_name} must be a number > 0 m, got {step:g}")
    if step < MIN_STEP_M:
        raise InputError(
            f"{step_name} {step:g} m is below {MIN_STEP_M:g} m (1 um): take a step of "
            "millimetres (a map has at most 250,000 cells)"
        )


def check_cells(n: int, what: str) -> None:
    """A one-line error when a grid has more than :data:`MAX_CELLS` cells."""
    if n > MAX_CELLS:
        raise InputError(
            f"{what} gives {n:,} cells; a map has at most {MAX_CELLS:,} (take a coarser step "
            "or a smaller range)"
        )


def solve_cells(
    robot: Robot,
    P: np.ndarray,
    approach: ApproachSet,
    mode: str,
    weights=DEFAULT_WEIGHTS,
    progress: Callable[[int, int], None] | None = None,
) -> IKBatch:
    """:func:`planner.ik.solve_ik_batch` over the cells P (N, 3) [m], base frame, in chunks:
    exact-position mode for ``mode`` "exact", the weighted optimum for "weighted". The
    distance to the reach of cells out of reach is not computed (NaN).

    Args:
        progress: optional callable(done, total), called after every chunk.
    """
    if mode not in MAP_MODES:
        raise InputError(f"map mode {mode!r}: expected exact or weighted")
    P = np.ascontiguousarray(P, dtype=float).reshape(-1, 3)
    check_cells(len(P), "the grid")
    parts = []
    for s0 in range(0, len(P), _CHUNK):
        parts.append(
            solve_ik_batch(
                robot,
                P[s0 : s0 + _CHUNK],
                approach,
                weights,
                exact_position=mode == "exact",
                reach_distance=False,
            )
        )
        if progress is not None:
            progress(min(len(P), s0 + _CHUNK), len(P))
    if not parts:
        raise InputError("the grid has no cells")
    return IKBatch.concatenate(parts)


class CellFields(NamedTuple):
    """A map's solved cells on its grid (rows, columns): what every map holds."""

    reachable: np.ndarray
    error_deg: np.ndarray
    position_error_mm: np.ndarray
    lower_bound_deg: np.ndarray
    q: np.ndarray
    cost: np.ndarray


def grid_fields(b: IKBatch, shape: tuple[int, int], mode: str) -> CellFields:
    """The rows of :func:`solve_cells` on a grid of ``shape``: in exact mode the approach
    error, position error and configuration are NaN where the cell is out of reach (no
    configuration puts the tool point there); the lower bound is NaN out of reach in
    both modes."""
    reach = b.reachable.reshape(shape)
    err = b.approach_error_deg.reshape(shape)
    perr = b.position_error_mm.reshape(shape)
    q = b.q.reshape(shape + (5,))
    if mode == "exact":
        err = np.where(reach, err, np.nan)
        perr = np.where(reach, perr, np.nan)
        q = np.where(reach[..., None], q, np.nan)
    lb = np.where(reach, b.lower_bound_deg.reshape(shape), np.nan)
    return CellFields(reach, err, perr, lb, q, b.cost.reshape(shape))
