"""The azimuth sweep: how the best approach degrades as the required approach turns away
from the radial direction."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planner.analytic import planar_arm
from planner.approach import ApproachSet, best_approach
from planner.errors import InputError
from planner.ik import DEFAULT_WEIGHTS, IKResult, solve_ik_batch
from planner.model import Robot, UnitsWarning, radian_angles_hint
from planner.verdict import radial_direction

__all__ = ["SweepRow", "azimuth_sweep", "DEFAULT_OFFSETS_DEG", "offset_axis"]

DEFAULT_OFFSETS_DEG = (0.0, 5.0, 10.0, 20.0, 30.0, 45.0, 60.0, 90.0)
ON_PAN_AXIS_M = 1e-3
"""[m] A target nearer the pan axis than this (horizontally) has no radial direction to
speak of: the sweep turns its offsets from +x and says so."""


@dataclass(frozen=True)
class SweepRow:
    offset_deg: float
    axis: np.ndarray
    result: IKResult


def offset_axis(robot: Robot, p: np.ndarray, offset_deg: float) -> np.ndarray:
    """The horizontal approach turned by offset_deg (counter-clockwise seen from above)
    from the radial direction through the pan axis."""
    r = radial_direction(robot, p)
    o = math.radians(offset_deg)
    return np.array(
        [math.cos(o) * r[0] - math.sin(o) * r[1], math.sin(o) * r[0] + math.cos(o) * r[1], 0.0]
    )


def azimuth_sweep(
    robot: Robot,
    target,
    offsets_deg: Sequence[float] = DEFAULT_OFFSETS_DEG,
    weights=DEFAULT_WEIGHTS,
    solver: str = "auto",
) -> list[SweepRow]:
    """Weighted IK for a horizontal approach at each offset from radial (one batch of the
    same target, one row per offset)."""
    p = np.asarray(target, dtype=float)
    offsets = [float(o) for o in offsets_deg]
    if not offsets:
        raise InputError("give at least one offset")
    if not all(math.isfinite(o) for o in offsets):
        raise InputError(f"offsets must be finite numbers of degrees, got {offsets_deg!r}")
    hint = radian_angles_hint(offsets, "the azimuth offsets")
    if hint is not None:  # 0 0.7854 1.5708 read as degrees: every row "optimal" at 0 deg
        warnings.warn(UnitsWarning(hint), stacklevel=2)
    pan = robot.chain.A[0, :3, 3]
    off_axis = math.hypot(float(p[0] - pan[0]), float(p[1] - pan[1]))
    if off_axis < ON_PAN_AXIS_M:  # radial has no direction there: +x, and 0.1 mm off another
        warnings.warn(
            UnitsWarning(
                f"the target is {1000 * off_axis:.2g} mm from the pan axis, where 'radial' has "
                "no direction: the offsets are turned from the base frame's +x "
                "(move the target off the axis for the radial sweep)"
            ),
            stacklevel=2,
        )
    sets = [ApproachSet.single(offset_axis(robot, p, o)) for o in offsets]
    exact = best_approach(planar_arm(robot), p, sets)  # one analysis of the point
    b = solve_ik_batch(robot, np.tile(p, (len(sets), 1)), sets, weights, solver=solver, exact=exact)
    return [
        SweepRow(o, s.axis, b.result(i)) for i, (o, s) in enumerate(zip(offsets, sets, strict=True))
    ]
