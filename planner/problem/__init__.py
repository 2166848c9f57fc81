"""Problem files: a task for the arm, declared in TOML and validated into frozen objects.

- :mod:`~planner.problem.schema`: the typed schema (:class:`Problem` and its tables).
- :mod:`~planner.problem.load`: :func:`load_problem`, :func:`parse_problem`, :func:`robot_for`.
- :mod:`~planner.problem.frames`: :func:`resolve_targets`, targets in the robot base frame.
- :mod:`~planner.problem.messages`: the one-line validation messages.
- :mod:`~planner.problem.poses`: the frames' poses; :mod:`~planner.problem.polygon`: outlines.
"""

from planner.problem.frames import ResolvedTarget, resolve_targets
from planner.problem.load import load_problem, parse_problem, robot_for
from planner.problem.polygon import MAX_POLYGON_VERTICES
from planner.problem.schema import (
    APPROACH_KINDS,
    MAX_FILE_BYTES,
    MAX_OBSTACLES,
    MAX_TARGETS,
    MIN_POSITIVE,
    MIN_TOLERANCE_DEG,
    MIN_TOLERANCE_MM,
    Approach,
    HeldByHelper,
    HelperArm,
    HelperBase,
    MobileBase,
    Obstacle,
    OdometryStd,
    Placement,
    Problem,
    RobotSpec,
    Scene,
    Table,
    Target,
    Turntable,
    Workpiece,
)

__all__ = [
    "APPROACH_KINDS",
    "MAX_FILE_BYTES",
    "MAX_OBSTACLES",
    "MAX_POLYGON_VERTICES",
    "MAX_TARGETS",
    "MIN_POSITIVE",
    "MIN_TOLERANCE_DEG",
    "MIN_TOLERANCE_MM",
    "Approach",
    "HeldByHelper",
    "HelperArm",
    "HelperBase",
    "MobileBase",
    "Obstacle",
    "OdometryStd",
    "Placement",
    "Problem",
    "ResolvedTarget",
    "RobotSpec",
    "Scene",
    "Table",
    "Target",
    "Turntable",
    "Workpiece",
    "load_problem",
    "parse_problem",
    "resolve_targets",
    "robot_for",
]
