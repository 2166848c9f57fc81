"""The answer of the weighted IK: :class:`IKResult`, and the default weights."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["DEFAULT_WEIGHTS", "IKResult"]

DEFAULT_WEIGHTS = (1000.0, 1.0)
"""(w_p [1/m^2], w_a): 1 mm of position costs as much as 1.8 deg of approach."""


@dataclass(frozen=True)
class IKResult:
    """The answer of :func:`solve_ik`.

    Attributes:
        q: (5,) joint angles [rad], LeRobot motor order.
        joint_names: the robot's names of those joints.
        tool_point: (3,) [m] and tool_axis (3,) attained, base frame.
        position_error_m: |p(q) - p*|.
        approach_error_rad: angle from the attained axis to the required set.
        lower_bound_rad: certified lower bound on the approach error with the tool point
            exactly on the target (inf when no configuration reaches it).
        exact_error_rad: the approach error attained with the tool point exactly on target.
        azimuth_error_rad: the part of the exact-position error that no pitch removes.
        reachable: whether the tool point can be put exactly on the target.
        pan_half_width_rad: how far the arm plane can turn either side of the radial
            direction with the tool point on the target.
        distance_to_reach_m: how far the target is from the closest reachable point
            (0 when reachable).
        active_limits: joints at a limit, as "name.min" / "name.max".
        status: "optimal", "out_of_reach" (the best the arm can do, the target being out of
            reach), or "inaccurate" (the optimality check did not pass; best verified
            answer).
        solver: "newton" or "ipopt".
        cost: the objective value.
        solve_time_s: wall time of the solve.
    """

    q: np.ndarray
    joint_names: tuple[str, ...]
    tool_point: np.ndarray
    tool_axis: np.ndarray
    position_error_m: float
    approach_error_rad: float
    lower_bound_rad: float
    exact_error_rad: float
    azimuth_error_rad: float
    reachable: bool
    pan_half_width_rad: float
    distance_to_reach_m: float
    active_limits: tuple[str, ...]
    status: str
    solver: str
    cost: float
    solve_time_s: float

    @property
    def approach_error_deg(self) -> float:
        return math.degrees(self.approach_error_rad)

    @property
    def lower_bound_deg(self) -> float:
        return math.degrees(self.lower_bound_rad)

    @property
    def position_error_mm(self) -> float:
        return 1000.0 * self.position_error_m


# ----------------------------------------------------------------------------- helpers
