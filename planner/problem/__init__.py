"""Problem files: a task for the arm, declared in TOML and validated into frozen objects.

- :mod:`~planner.problem.schema`: the typed schema (:class:`Problem` and its tables).
- :mod:`~planner.problem.load`: :func:`load_problem`, :func:`parse_problem`, :func:`robot_for`.
- :mod:`~planner.problem.frames`: :func:`resolve_targets`, targets in the robot base frame.
- :mod:`~planner.problem.messages`: the one-line validation messages.
- :mod:`~planner.problem.poses`: the frames' poses; :mod:`~planner.problem.polygon`: outlines.
"""

from planner._lazy import lazy_exports

__all__ = [
    "APPROACH_KINDS",
    "Approach",
    "HeldByHelper",
    "HelperArm",
    "HelperBase",
    "MAX_FILE_BYTES",
    "MAX_OBSTACLES",
    "MAX_POLYGON_VERTICES",
    "MAX_TARGETS",
    "MIN_POSITIVE",
    "MIN_TOLERANCE_DEG",
    "MIN_TOLERANCE_MM",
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
    "require_problem",
    "parse_problem",
    "resolve_targets",
    "fix_kinds",
    "robot_for",
]


__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "planner.problem.frames": ("ResolvedTarget", "resolve_targets"),
        "planner.problem.load": ("load_problem", "parse_problem", "require_problem", "robot_for"),
        "planner.problem.polygon": ("MAX_POLYGON_VERTICES",),
        "planner.problem.schema": (
            "APPROACH_KINDS",
            "Approach",
            "HeldByHelper",
            "HelperArm",
            "HelperBase",
            "MAX_FILE_BYTES",
            "MAX_OBSTACLES",
            "MAX_TARGETS",
            "MIN_POSITIVE",
            "MIN_TOLERANCE_DEG",
            "MIN_TOLERANCE_MM",
            "MobileBase",
            "Obstacle",
            "OdometryStd",
            "Placement",
            "Problem",
            "RobotSpec",
            "Scene",
            "Table",
            "Target",
            "Turntable",
            "Workpiece",
            "fix_kinds",
        ),
    },
)
