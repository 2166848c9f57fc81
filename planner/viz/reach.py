"""The reachability map of one approach in the arm plane, for the page's point cloud.

A coarse grid of radius (from the pan axis, along the plane) and height in the arm plane of
the current configuration; in every cell the certified exact-position analysis
(:func:`planner.approach.best_approach`) gives the smallest approach error for the required
approach set with the tool point exactly there. Cells no configuration reaches are left out.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from planner.approach import ApproachSet
from planner.errors import InputError
from planner.ik import solve_ik_batch
from planner.model import Robot
from planner.verdict import MARGINAL_DEG
from planner.viz.state import VERDICT_COLOURS

__all__ = ["ReachSection", "reach_section", "DEFAULT_RADII", "DEFAULT_HEIGHTS"]

_CHUNK = 32  # cells per call of the batched solve (and per cancellation check)

DEFAULT_RADII = tuple(np.round(np.arange(0.04, 0.4601, 0.03), 6))
"""Radii [m] of the default grid, along the arm plane from the pan axis."""
DEFAULT_HEIGHTS = tuple(np.round(np.arange(0.0, 0.4201, 0.03), 6))
"""Heights [m] of the default grid above the base frame's origin."""


@dataclass(frozen=True, eq=False)
class ReachSection:
    """The approach error over a grid in the arm plane.

    Attributes:
        points: (N, 3) cell centres [m], base frame (every cell of the grid).
        error_rad: (N,) smallest approach error with the tool point exactly there
            [rad]; inf where the arm cannot put the tool point there.
        radii, heights: the grid's axes [m] (points run radius-major).
        approach: the approach set the map is for.
    """

    points: np.ndarray
    error_rad: np.ndarray
    radii: tuple[float, ...]
    heights: tuple[float, ...]
    approach: ApproachSet

    @property
    def reachable(self) -> np.ndarray:
        """(N,) bool: cells the tool point can reach exactly."""
        return np.isfinite(self.error_rad)

    def colours(self, tolerance_deg: float) -> np.ndarray:
        """(N, 3) uint8: green within ``tolerance_deg``, amber up to 10 deg, red beyond
        (grey for unreachable cells, which the page leaves out)."""
        deg = np.degrees(self.error_rad)
        out = np.empty((len(deg), 3), dtype=np.uint8)
        out[:] = VERDICT_COLOURS["pending"]
        out[deg <= MARGINAL_DEG] = VERDICT_COLOURS["marginal"]
        out[deg <= tolerance_deg] = VERDICT_COLOURS["works"]
        out[np.isfinite(deg) & (deg > MARGINAL_DEG)] = VERDICT_COLOURS["impossible"]
        return out


def reach_section(
    robot: Robot,
    approach: ApproachSet,
    T_base_plane: np.ndarray,
    radii: Sequence[float] = DEFAULT_RADII,
    heights: Sequence[float] = DEFAULT_HEIGHTS,
    cancelled: Callable[[], bool] | None = None,
) -> ReachSection | None:
    """The map of one approach set over a grid of the plane ``T_base_plane``.

    Args:
        robot: the arm.
        approach: the required approach set, base frame.
        T_base_plane: (4, 4) the plane's frame in the base frame: x along the plane from
            the pan axis, z up (see :func:`planner.viz.state.plane_pose`).
        radii: distances along x [m].
        heights: heights along z [m].
        cancelled: called between cells; when it returns True the map is abandoned.

    Returns:
        The section, or None if ``cancelled`` stopped it.
    """
    if not isinstance(approach, ApproachSet):
        raise InputError(f"approach must be an ApproachSet, got {type(approach).__name__}")
    r = np.asarray(radii, dtype=float).reshape(-1)
    h = np.asarray(heights, dtype=float).reshape(-1)
    if len(r) == 0 or len(h) == 0 or not (np.all(np.isfinite(r)) and np.all(np.isfinite(h))):
        raise InputError("the map grid needs finite radii and heights")
    T = np.asarray(T_base_plane, dtype=float)
    R, H = np.meshgrid(r, h, indexing="ij")
    local = np.column_stack([R.ravel(), np.zeros(R.size), H.ravel()])
    points = local @ T[:3, :3].T + T[:3, 3]
    err = np.full(len(points), math.inf)
    for start in range(0, len(points), _CHUNK):
        if cancelled is not None and cancelled():
            return None
        b = solve_ik_batch(
            robot,
            points[start : start + _CHUNK],
            approach,
            exact_position=True,
            reach_distance=False,
        )
        err[start : start + len(b.q)] = np.where(b.reachable, b.approach_error_rad, math.inf)
    return ReachSection(points, err, tuple(map(float, r)), tuple(map(float, h)), approach)
