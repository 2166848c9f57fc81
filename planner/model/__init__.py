"""Robot models: the built-in arms (MJCF files in ``builtin/``) and users' own URDF/MJCF.

- :mod:`~planner.model.robot`: :class:`Robot` and :func:`load_robot`, one loading path
  through MuJoCo's compiler for every model.
- :mod:`~planner.model.chain`: the kinematic chain extracted from the compiled model.
- :mod:`~planner.model.conventions`: a user's file in the planner's conventions (tool axis,
  joint names, zero, tool frame), checked and applied to the model.
"""

from planner._lazy import lazy_exports

__all__ = [
    "BUILTIN_ROBOTS",
    "JOINT_ROLES",
    "KNOWN_TOOL_FRAMES",
    "OFF_CENTRE_DEG",
    "PARALLEL_TOL_RAD",
    "TOOL_AXES",
    "TOOL_AXIS_TOL_RAD",
    "ZERO_CONVENTIONS",
    "ConventionNote",
    "Conventions",
    "KinematicChain",
    "MAX_CHAIN_M",
    "MAX_LIMIT_RAD",
    "MAX_SEGMENT_M",
    "MAX_TARGET_DISTANCE_M",
    "MAX_WORLD_DISTANCE_M",
    "MovingJaw",
    "ROBOT_ALIASES",
    "Robot",
    "UnitsWarning",
    "builtin_robot_names",
    "extract_chain",
    "find_moving_jaw",
    "load_robot",
    "millimetres_hint",
    "radian_angles_hint",
    "axis_angles_hint",
    "radians_hint",
    "require_robot",
    "resolve_robot_name",
    "robot_spec",
    "tool_axis_angles",
    "unknown_robot_hint",
]


__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "planner.model.chain": ("JOINT_ROLES", "KinematicChain", "extract_chain"),
        "planner.model.conventions": (
            "KNOWN_TOOL_FRAMES",
            "OFF_CENTRE_DEG",
            "PARALLEL_TOL_RAD",
            "TOOL_AXES",
            "TOOL_AXIS_TOL_RAD",
            "ZERO_CONVENTIONS",
            "ConventionNote",
            "Conventions",
            "MovingJaw",
            "find_moving_jaw",
            "tool_axis_angles",
        ),
        "planner.model.mixups": (
            "MAX_CHAIN_M",
            "MAX_LIMIT_RAD",
            "MAX_SEGMENT_M",
            "MAX_TARGET_DISTANCE_M",
            "MAX_WORLD_DISTANCE_M",
            "ROBOT_ALIASES",
            "UnitsWarning",
            "millimetres_hint",
            "radian_angles_hint",
            "axis_angles_hint",
            "radians_hint",
            "resolve_robot_name",
            "unknown_robot_hint",
        ),
        "planner.model.robot": (
            "BUILTIN_ROBOTS",
            "Robot",
            "builtin_robot_names",
            "load_robot",
            "require_robot",
            "robot_spec",
        ),
    },
)
