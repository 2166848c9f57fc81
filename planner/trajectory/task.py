"""What a trajectory must achieve: a grasp pose, its approach, and the tolerances."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.errors import InputError

__all__ = ["GraspTask", "MAX_LINE_M"]

MAX_LINE_M = 1.0
"""Longest straight approach or retreat [m]: more than any of these arms reaches (a longer
line only made the planner step along it for hours)."""


def _vector3(values, what: str) -> np.ndarray:
    try:
        v = np.array(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be three numbers, got {values!r}") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise InputError(f"{what} must be three finite numbers, got {values!r}")
    return v


def _positive(
    value, what: str, allow_none: bool = False, at_most: float = math.inf
) -> float | None:
    if value is None and allow_none:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0.0:
        raise InputError(f"{what} must be > 0, got {value!r}")
    if v > at_most:
        raise InputError(f"{what} must be at most {at_most:g}, got {value!r}")
    return v


@dataclass(frozen=True, eq=False)
class GraspTask:
    """A grasp approached along a straight line.

    The tool travels along ``approach`` into the part: it goes first to the pre-grasp
    point ``position - pre_grasp_distance * approach`` (same tool axis), then straight to
    ``position``, then (when ``retreat_distance`` is set) straight back out by that much.

    Attributes:
        position: (3,) grasp point of the tool in the robot base frame [m].
        approach: (3,) unit approach axis, the tool's z at contact (normalised here).
        pre_grasp_distance: how far back along the approach axis the straight line starts [m].
        retreat_distance: length of the straight retreat after the grasp [m], or None.
        position_tolerance: largest acceptable final position error [m].
        axis_tolerance_deg: largest acceptable final approach-axis error [deg].
        roll_free: True when the jaw's turn about the approach axis does not matter (only
            the axis is a task); False holds the goal configuration's full orientation.
        jaw: (3,) the required jaw line (tool x, either way round) at the goal, or None;
            with it the final pose is checked against it too (the same angle tolerance),
            and the roll is not free.
    """

    position: np.ndarray
    approach: np.ndarray
    pre_grasp_distance: float = 0.02
    retreat_distance: float | None = None
    position_tolerance: float = 0.001
    axis_tolerance_deg: float = 1.0
    roll_free: bool = True
    jaw: np.ndarray | None = None

    def __post_init__(self) -> None:
        p = _vector3(self.position, "grasp position [m]")
        a = _vector3(self.approach, "approach axis")
        n = float(np.linalg.norm(a))
        if n < 1e-9:
            raise InputError("approach axis must not be the zero vector")
        a = a / n
        for arr in (p, a):
            arr.setflags(write=False)
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "approach", a)
        object.__setattr__(
            self,
            "pre_grasp_distance",
            _positive(self.pre_grasp_distance, "pre-grasp distance [m]", at_most=MAX_LINE_M),
        )
        object.__setattr__(
            self,
            "retreat_distance",
            _positive(
                self.retreat_distance, "retreat distance [m]", allow_none=True, at_most=MAX_LINE_M
            ),
        )
        object.__setattr__(
            self, "position_tolerance", _positive(self.position_tolerance, "position tolerance [m]")
        )
        object.__setattr__(
            self,
            "axis_tolerance_deg",
            _positive(self.axis_tolerance_deg, "approach-axis tolerance [deg]"),
        )
        object.__setattr__(self, "roll_free", bool(self.roll_free))
        if self.jaw is not None:
            j = _vector3(self.jaw, "jaw line")
            n = float(np.linalg.norm(j))
            if n < 1e-9:
                raise InputError("the jaw line must not be the zero vector")
            j = j / n
            j.setflags(write=False)
            object.__setattr__(self, "jaw", j)
            object.__setattr__(self, "roll_free", False)

    @property
    def pre_grasp_position(self) -> np.ndarray:
        """(3,) the pre-grasp point for the requested axis [m]."""
        return self.position - self.pre_grasp_distance * self.approach
