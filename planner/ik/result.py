"""The answers of the weighted IK: :class:`IKResult` (one target), :class:`IKBatch` (many),
and the default weights."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["DEFAULT_WEIGHTS", "IKBatch", "IKResult"]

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
        solver: "newton", "newton+ipopt" (some seeds went to IPOPT), "ipopt" or
            "analytic" (exact-position mode, the tool point on the target).
        cost: the objective value (NaN in exact-position mode).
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


@dataclass(frozen=True, eq=False)
class IKBatch:
    """The answers of :func:`planner.ik.solve_ik_batch`, one row per target: row i is what
    :func:`planner.ik.solve_ik` returns for target i (:meth:`result` gives it as an
    :class:`IKResult`).

    Attributes:
        q: (N, 5) joint angles [rad], LeRobot motor order.
        joint_names: the robot's names of those joints.
        targets: (N, 3) the target tool points [m], base frame.
        tool_point: (N, 3) [m] and tool_axis (N, 3) attained, base frame.
        position_error_m: (N,) |p(q) - p*| [m].
        approach_error_rad: (N,) angle from the attained axis to the required set.
        lower_bound_rad: (N,) certified lower bound on the approach error with the tool
            point exactly on the target (inf where no configuration reaches it).
        exact_error_rad: (N,) the approach error attained with the tool point exactly on
            the target (inf where unreachable).
        azimuth_error_rad: (N,) the part of the exact-position error no pitch removes.
        reachable: (N,) bool, whether the tool point can be put exactly on the target.
        pan_half_width_rad: (N,) how far the arm plane can turn either side of the radial
            direction with the tool point on the target.
        distance_to_reach_m: (N,) how far the target is from the closest reachable point
            (0 where reachable; NaN where the solve was asked not to compute it).
        at_limit: (N, 5) int8, -1 where a joint is at its lower limit, +1 at its upper.
        status: (N,) "optimal", "out_of_reach" or "inaccurate" (see :class:`IKResult`).
        solver: (N,) "newton", "newton+ipopt", "ipopt" or "analytic".
        cost: (N,) the objective value (NaN in exact-position mode).
        solve_time_s: wall time of the whole batch [s].
    """

    q: np.ndarray
    joint_names: tuple[str, ...]
    targets: np.ndarray
    tool_point: np.ndarray
    tool_axis: np.ndarray
    position_error_m: np.ndarray
    approach_error_rad: np.ndarray
    lower_bound_rad: np.ndarray
    exact_error_rad: np.ndarray
    azimuth_error_rad: np.ndarray
    reachable: np.ndarray
    pan_half_width_rad: np.ndarray
    distance_to_reach_m: np.ndarray
    at_limit: np.ndarray
    status: np.ndarray
    solver: np.ndarray
    cost: np.ndarray
    solve_time_s: float

    def __len__(self) -> int:
        return len(self.q)

    @classmethod
    def concatenate(cls, batches: Sequence[IKBatch]) -> IKBatch:
        """The rows of several batches, in order (their solve times added)."""
        if not batches:
            raise ValueError("no batches to concatenate")
        fields = {}
        for f in dataclasses.fields(cls):
            if f.name == "joint_names":
                fields[f.name] = batches[0].joint_names
            elif f.name == "solve_time_s":
                fields[f.name] = float(sum(b.solve_time_s for b in batches))
            else:
                fields[f.name] = np.concatenate([getattr(b, f.name) for b in batches])
        return cls(**fields)

    @property
    def approach_error_deg(self) -> np.ndarray:
        return np.degrees(self.approach_error_rad)

    @property
    def lower_bound_deg(self) -> np.ndarray:
        return np.degrees(self.lower_bound_rad)

    @property
    def exact_error_deg(self) -> np.ndarray:
        return np.degrees(self.exact_error_rad)

    @property
    def position_error_mm(self) -> np.ndarray:
        return 1000.0 * self.position_error_m

    def result(self, i: int) -> IKResult:
        """Row i as an :class:`IKResult` (its solve_time_s is the whole batch's)."""
        i = int(i)
        active = tuple(
            f"{name}.{'min' if s < 0 else 'max'}"
            for name, s in zip(self.joint_names, self.at_limit[i], strict=True)
            if s
        )
        return IKResult(
            q=self.q[i].copy(),
            joint_names=self.joint_names,
            tool_point=self.tool_point[i].copy(),
            tool_axis=self.tool_axis[i].copy(),
            position_error_m=float(self.position_error_m[i]),
            approach_error_rad=float(self.approach_error_rad[i]),
            lower_bound_rad=float(self.lower_bound_rad[i]),
            exact_error_rad=float(self.exact_error_rad[i]),
            azimuth_error_rad=float(self.azimuth_error_rad[i]),
            reachable=bool(self.reachable[i]),
            pan_half_width_rad=float(self.pan_half_width_rad[i]),
            distance_to_reach_m=float(self.distance_to_reach_m[i]),
            active_limits=active,
            status=str(self.status[i]),
            solver=str(self.solver[i]),
            cost=float(self.cost[i]),
            solve_time_s=float(self.solve_time_s),
        )
