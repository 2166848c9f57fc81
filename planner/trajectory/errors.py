"""The failures of trajectory planning, each a :class:`~planner.errors.PlannerError`.

Messages are one line and name what failed (the obstacle, the joint, the phase), so the CLI
can print them as they are.
"""

from __future__ import annotations

from planner.errors import OutputExistsError, PlannerError, SolverError

__all__ = [
    "ObstacleError",
    "UnreachablePoseError",
    "NoProgressError",
    "NoFixError",
    "OutputExistsError",
]


class ObstacleError(PlannerError):
    """An obstacle makes the task infeasible: it is hit at the goal, or it blocks a phase.

    Attributes:
        obstacle: name of the scene object (or robot part) in the way.
        arm_geom: name of the arm's collision geom that meets it.
        phase: "start", "goal", "pre-grasp", "transfer", "approach" or "retreat".
        distance_m: the smallest distance between the two that the planner could keep [m]
            (negative when they overlap).
    """

    def __init__(
        self, message: str, *, obstacle: str, arm_geom: str, phase: str, distance_m: float
    ) -> None:
        self.obstacle = obstacle
        self.arm_geom = arm_geom
        self.phase = phase
        self.distance_m = float(distance_m)
        super().__init__(message)


class UnreachablePoseError(PlannerError):
    """The grasp or the pre-grasp pose cannot be reached within the joint limits.

    Attributes:
        phase: "goal", "approach" or "retreat".
        position_error_m: the smallest position error reached [m].
        axis_error_deg: the approach-axis error there [deg].
    """

    def __init__(
        self, message: str, *, phase: str, position_error_m: float, axis_error_deg: float
    ) -> None:
        self.phase = phase
        self.position_error_m = float(position_error_m)
        self.axis_error_deg = float(axis_error_deg)
        super().__init__(message)


class NoProgressError(SolverError):
    """mink stopped making progress towards a phase's goal (and no obstacle explains it).

    Attributes:
        phase: the phase that stalled.
        remaining_rad: joint-space distance [rad] still to go when it stalled.
    """

    def __init__(self, message: str, *, phase: str, remaining_rad: float) -> None:
        self.phase = phase
        self.remaining_rad = float(remaining_rad)
        super().__init__(message)


class NoFixError(PlannerError):
    """A fix was asked for, but the problem file allows none or its fix is infeasible.

    Attributes:
        fix: the infeasible :class:`~planner.placement.Fix`, or None when the file allows
            no fix at all.
    """

    def __init__(self, message: str, *, fix=None) -> None:
        self.fix = fix
        super().__init__(message)
