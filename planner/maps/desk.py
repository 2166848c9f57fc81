"""The desk map: where on a horizontal plane a fixed approach axis can be reached.

The question of someone placing a fixture: "where on my desk can a socket facing +y be
reached?". The grid is the x-y plane at height z of the map frame, and the required
approach axis is the same direction in that frame in every cell (world-fixed: it does not
turn with the radial direction the way the arm-plane map's approaches do). The map frame
is the robot's base frame for a fixed arm, and the mobile base's frame for an arm on one
(LeKiwi: on the floor under the base centre, x forward, z up), whatever the base pose the
robot was loaded with.

A cell holds what ``planner ik`` prints for that point and approach, solved with
:func:`planner.ik.solve_ik_batch` (the same meaning as the arm-plane map,
:mod:`planner.maps.arm_plane`): in ``exact`` mode the smallest approach error with the tool
point exactly there over all five joints, with its certified lower bound (NaN where out of
reach); in ``weighted`` mode the approach and position errors of the 1000 : 1 weighted
optimum.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from planner.analytic import planar_arm
from planner.approach import ApproachSet
from planner.errors import InputError
from planner.ik import DEFAULT_WEIGHTS
from planner.maps.cells import (
    MAP_MODES,
    check_cells,
    check_step,
    grid_axis,
    grid_fields,
    grid_range,
    solve_cells,
)
from planner.model import Robot, require_robot

__all__ = ["DeskMap", "desk_frame", "desk_map", "desk_range"]

_MAX_COORDINATE = 1e3  # [m] a desk map's heights and ranges


@dataclass(frozen=True)
class DeskMap:
    """Approach error over an (y, x) grid of a horizontal plane; see the module docstring.

    Attributes:
        x_m: (nx,) and y_m: (ny,) the grid [m], map frame.
        height_m: the plane's height [m], map frame.
        axis: (3,) the required approach axis (unit), map frame.
        frame: "base" (the robot base frame) or "mobile base" (e.g. LeKiwi's).
        mode: "exact" or "weighted".
        error_deg: (ny, nx) approach error [deg]; NaN where out of reach (exact mode).
        position_error_mm: (ny, nx) tool-point error [mm] (NaN where out of reach in exact
            mode).
        lower_bound_deg: (ny, nx) certified lower bound of the exact-position error [deg];
            NaN where out of reach.
        reachable: (ny, nx) whether some configuration puts the tool point exactly there.
        q: (ny, nx, 5) joint angles [rad] (NaN where out of reach in exact mode).
        T_map_base: (4, 4) the robot base frame in the map frame.
        pan_xy: (2,) where the pan axis crosses the plane, map frame [m].
    """

    x_m: np.ndarray
    y_m: np.ndarray
    height_m: float
    axis: np.ndarray
    frame: str
    mode: str
    error_deg: np.ndarray
    position_error_mm: np.ndarray
    lower_bound_deg: np.ndarray
    reachable: np.ndarray
    q: np.ndarray = field(repr=False)
    T_map_base: np.ndarray = field(repr=False)
    pan_xy: np.ndarray = field(repr=False)

    def at(self, x: float, y: float) -> float:
        """Error [deg] of the cell nearest to (x, y)."""
        i = int(np.argmin(np.abs(self.y_m - y)))
        j = int(np.argmin(np.abs(self.x_m - x)))
        return float(self.error_deg[i, j])


def desk_frame(robot: Robot) -> tuple[np.ndarray, str]:
    """(T_map_base (4, 4), frame name): the robot base frame in the desk map's frame, which
    is the base frame itself for a fixed arm and the mobile base's frame for an arm on one
    (its pose in the world taken out)."""
    if robot.base_pose is None:
        return np.eye(4), "base"
    x, y, yaw = robot.base_pose
    c, s = math.cos(yaw), math.sin(yaw)
    T_world_mobile = np.array([[c, -s, 0, x], [s, c, 0, y], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    return np.linalg.inv(T_world_mobile) @ robot.T_world_base, "mobile base"


def _pan_axis(robot: Robot, T_map_base: np.ndarray, z: float) -> np.ndarray:
    """(2,) where the pan axis crosses the plane at height z of the map frame."""
    A0 = planar_arm(robot).A0
    point = T_map_base[:3, :3] @ A0[:3, 3] + T_map_base[:3, 3]
    axis = T_map_base[:3, :3] @ A0[:3, 2]
    if abs(axis[2]) > 1e-9:
        point = point + axis * ((z - point[2]) / axis[2])
    return point[:2].copy()


def desk_range(robot: Robot, step: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """The default grid: a square about the pan axis, as wide as the arm reaches (its
    farthest tool point from the pan axis over 4,096 configurations, plus 2 cm), its edges
    on multiples of ``step``."""
    check_step(step)
    T, _ = desk_frame(robot)
    pan = _pan_axis(robot, T, 0.0)
    Q = robot.random_configurations(4096, seed=0)
    pos = robot.fk_position_axis(Q)[0] @ T[:3, :3].T + T[:3, 3]
    reach = float(np.max(np.hypot(pos[:, 0] - pan[0], pos[:, 1] - pan[1]))) + 0.02
    if step > reach:  # the edges, on multiples of the step, would lie far outside the reach
        raise InputError(
            f"the grid step {step:g} m is wider than the arm's reach ({reach:.2f} m from the "
            "pan axis): take a step of a few centimetres"
        )
    out = []
    for c in pan:
        lo = math.floor((c - reach) / step) * step
        hi = math.ceil((c + reach) / step) * step
        out.append((round(lo, 9), round(hi, 9)))
    return out[0], out[1]


def desk_map(
    robot: Robot,
    height: float,
    axis,
    x=None,
    y=None,
    step: float = 0.02,
    mode: str = "exact",
    weights=DEFAULT_WEIGHTS,
    progress: Callable[[int, int], None] | None = None,
) -> DeskMap:
    """The desk map; see the module docstring.

    Args:
        height: the plane's height [m], map frame.
        axis: (3,) the required approach axis, map frame (normalised here).
        x, y: (lo, hi) ranges [m], map frame; default :func:`desk_range`.
        step: grid step [m]; the grid has at most :data:`planner.maps.cells.MAX_CELLS`
            cells.
        mode: "exact" or "weighted".
        progress: optional callable(done, total) for long runs.
    """
    robot = require_robot(robot)
    if mode not in MAP_MODES:
        raise InputError(f"map mode {mode!r}: expected exact or weighted")
    z = float(height)
    if not math.isfinite(z) or abs(z) > _MAX_COORDINATE:
        raise InputError(
            f"the height must be a finite number of metres, at most {_MAX_COORDINATE:g} in "
            f"size, got {z:g}"
        )
    if robot.base_pose is not None and z < 0.0:  # the mobile base's frame is on the floor
        raise InputError(
            f"the height {z:g} m is below the floor: a {robot.name} desk map's frame is on the "
            "floor under the base centre (z up); give the height above the floor"
        )
    a = np.asarray(axis, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.isfinite(a).all() or float(np.abs(a).max()) > 1e6:
        raise InputError(f"the approach axis must be three finite numbers, got {axis!r}")
    if float(np.linalg.norm(a)) < 1e-12:
        raise InputError("the approach axis must not be the zero vector")
    a = a / np.linalg.norm(a)
    step = float(step)
    if not math.isfinite(step) or step <= 0:
        raise InputError(f"the grid step must be > 0 m, got {step:g}")
    dx, dy = desk_range(robot, step) if x is None or y is None else (None, None)
    xr = grid_range(x, "x range") if x is not None else dx
    yr = grid_range(y, "y range") if y is not None else dy
    for name, r in (("x range", xr), ("y range", yr)):
        if not all(math.isfinite(v) and abs(v) <= _MAX_COORDINATE for v in r):
            raise InputError(f"the {name} must be finite numbers of metres, at most 1000 in size")
    X = grid_axis(xr[0], xr[1], step, "x range")
    Y = grid_axis(yr[0], yr[1], step, "y range")
    check_cells(len(X) * len(Y), f"{len(X)} x {len(Y)} cells")
    T, frame = desk_frame(robot)
    T_base_map = np.linalg.inv(T)
    XX, YY = np.meshgrid(X, Y)
    cells = np.column_stack([XX.ravel(), YY.ravel(), np.full(XX.size, z)])
    P = cells @ T_base_map[:3, :3].T + T_base_map[:3, 3]
    aset = ApproachSet.single(T_base_map[:3, :3] @ a)
    b = solve_cells(robot, P, aset, mode, weights, progress)
    f = grid_fields(b, (len(Y), len(X)), mode)
    return DeskMap(
        X,
        Y,
        z,
        a,
        frame,
        mode,
        f.error_deg,
        f.position_error_mm,
        f.lower_bound_deg,
        f.reachable,
        f.q,
        T,
        _pan_axis(robot, T, z),
    )
