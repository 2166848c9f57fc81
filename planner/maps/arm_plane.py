"""Reachability maps in the arm plane: the approach error over a grid of radius and height.

The grid lies in the vertical plane through the pan axis that the arm reaches along at
q = 0: a cell at radius r from the pan axis and height z (base frame) is the point
``pan_point + r u + z e_z`` with u that horizontal direction. The required approach is the
same in every cell: straight down, radial (horizontal, outward along u), or pitched ``DEG``
below horizontal (``cos(DEG) u - sin(DEG) e_z``).

What a cell holds is what ``planner ik`` prints for that point and approach (every cell is
solved by :func:`planner.ik.solve_ik_batch`, the solver behind it), over all five joints,
shoulder_pan included:

- ``exact``: the smallest approach error with the tool point exactly on the cell (the
  exact-position optimum, ``planner ik --exact-position``), and its certified lower bound;
  NaN where no configuration inside the joint limits puts the tool point there;
- ``weighted``: the approach and position errors of the 1000 : 1 weighted optimum
  (``planner ik``), in every cell (out of reach, the tool point stops short of it).
"""

from __future__ import annotations

import math
import warnings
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
    grid_axis,
    grid_fields,
    grid_range,
    solve_cells,
)
from planner.model import Robot, UnitsWarning, radian_angles_hint, require_robot

__all__ = ["ReachMap", "map_approach", "map_plane", "parse_approach", "reach_map"]


@dataclass(frozen=True)
class ReachMap:
    """Approach error over a (height, radius) grid; see the module docstring.

    Attributes:
        radius_m: (nr,) radii from the pan axis [m].
        height_m: (nz,) heights, base frame [m].
        approach: "down", "radial" or "pitch:DEG".
        mode: "exact" or "weighted".
        error_deg: (nz, nr) approach error [deg]; NaN where the cell is out of reach
            (exact mode).
        position_error_mm: (nz, nr) tool-point error [mm] (exact mode: about 1e-9 where
            reachable, NaN where not).
        q: (nz, nr, 5) joint angles [rad]; NaN where out of reach (exact mode).
        reachable: (nz, nr) whether some configuration puts the tool point exactly on the
            cell.
        lower_bound_deg: (nz, nr) certified lower bound on the exact-position approach
            error [deg]; NaN where out of reach.
        cost: (nz, nr) the weighted cost (weighted mode; NaN in exact mode).
    """

    radius_m: np.ndarray
    height_m: np.ndarray
    approach: str
    mode: str
    error_deg: np.ndarray
    position_error_mm: np.ndarray
    q: np.ndarray = field(repr=False)
    reachable: np.ndarray = field(repr=False)
    lower_bound_deg: np.ndarray = field(repr=False)
    cost: np.ndarray = field(repr=False)

    def at(self, radius: float, height: float) -> float:
        """Error [deg] of the cell nearest to (radius, height)."""
        i = int(np.argmin(np.abs(self.height_m - height)))
        j = int(np.argmin(np.abs(self.radius_m - radius)))
        return float(self.error_deg[i, j])


def parse_approach(text: str) -> tuple[str, float]:
    """'down' | 'radial' | 'pitch:DEG' -> (name, pitch below horizontal [deg])."""
    t = text.strip().lower()
    if t == "down":
        return "down", 90.0
    if t == "radial":
        return "radial", 0.0
    if t.startswith("pitch:"):
        try:
            deg = float(t.split(":", 1)[1])
        except ValueError:
            deg = math.nan
        if not math.isfinite(deg) or not -90.0 <= deg <= 90.0:
            raise InputError(f"approach {text!r}: pitch must be a number of degrees in [-90, 90]")
        hint = radian_angles_hint([deg], f"the pitch of approach {text!r}")
        if hint is not None:  # pitch:1.5708 mapped a pitch of 1.6 deg
            warnings.warn(UnitsWarning(hint), stacklevel=2)
        return f"pitch:{deg:g}", deg
    raise InputError(f"approach {text!r}: expected down, radial or pitch:DEG (e.g. pitch:45)")


def map_plane(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """The map's plane: (the point (3,) where the pan axis crosses z = 0 of the base frame,
    the unit horizontal direction u (3,) the arm reaches along at q = 0)."""
    arm = planar_arm(robot)
    pan_point = arm.A0[:3, 3].copy()
    axis = arm.A0[:3, 2]
    if abs(axis[2]) > 1e-12:  # where the pan axis crosses z = 0
        pan_point = pan_point - axis * (pan_point[2] / axis[2])
    tool0 = robot.fk_position_axis(np.zeros(5))[0]
    d = tool0 - pan_point
    d[2] = 0.0
    n = np.linalg.norm(d)
    u = d / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])
    return pan_point, u


def map_approach(robot: Robot, pitch_deg: float) -> np.ndarray:
    """The map's required axis (3,), pitched ``pitch_deg`` below horizontal along u."""
    _, u = map_plane(robot)
    p = math.radians(pitch_deg)
    return math.cos(p) * u - math.sin(p) * np.array([0.0, 0.0, 1.0])


def reach_map(
    robot: Robot,
    approach: str = "down",
    mode: str = "exact",
    radius=(0.0, 0.45),
    height=(-0.10, 0.40),
    step: float = 0.005,
    weights=DEFAULT_WEIGHTS,
    progress: Callable[[int, int], None] | None = None,
) -> ReachMap:
    """Compute a map; see the module docstring.

    Args:
        approach: "down", "radial" or "pitch:DEG".
        mode: "exact" or "weighted".
        radius: (r0, r1) [m] from the pan axis, r0 >= 0.
        height: (z0, z1) [m], base frame.
        step: grid step [m]; the grid has at most
            :data:`planner.maps.cells.MAX_CELLS` cells.
        progress: optional callable(done, total) for long runs.
    """
    robot = require_robot(robot)
    name, pitch = parse_approach(approach)
    if mode not in MAP_MODES:
        raise InputError(f"map mode {mode!r}: expected exact or weighted")
    R = grid_axis(*grid_range(radius, "radius range"), float(step), "radius range")
    Z = grid_axis(*grid_range(height, "height range"), float(step), "height range")
    if R[0] < 0:
        raise InputError(f"the radius must be >= 0 m, got {R[0]:g}")
    check_cells(len(R) * len(Z), f"{len(R)} radii x {len(Z)} heights")
    pan_point, u = map_plane(robot)
    aset = ApproachSet.single(map_approach(robot, pitch))
    RR, ZZ = np.meshgrid(R, Z)
    P = pan_point + RR.reshape(-1, 1) * u + ZZ.reshape(-1, 1) * np.array([0.0, 0.0, 1.0])
    b = solve_cells(robot, P, aset, mode, weights, progress)
    f = grid_fields(b, (len(Z), len(R)), mode)
    return ReachMap(
        R,
        Z,
        name,
        mode,
        f.error_deg,
        f.position_error_mm,
        f.q,
        f.reachable,
        f.lower_bound_deg,
        f.cost,
    )
