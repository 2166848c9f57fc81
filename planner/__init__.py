"""fiveaxis-planner: motion and fixture planning for five-joint hobby arms.

The public API; everything else is internal.
"""

from ._startup import deferred_interrupt as _deferred_interrupt

with _deferred_interrupt():  # Ctrl-C during these imports: an interruption, not a traceback
    from .chain import JOINT_ROLES, KinematicChain, extract_chain
    from .errors import (
        InputError,
        JointLimitError,
        PlannerError,
        ProblemFileError,
        RobotFileError,
        SolverError,
        TopologyError,
        UnknownFrame,
        UnknownRobot,
    )
    from .geometry import ArmGeometry, analyse_geometry
    from .kinematics import fk, fk_casadi, fk_position_axis, joint_frames
    from .problem import (
        Problem,
        ResolvedTarget,
        load_problem,
        parse_problem,
        resolve_targets,
        robot_for,
    )
    from .robot import BUILTIN_ROBOTS, Robot, builtin_robot_names, load_robot

    __version__ = "0.1.0"

__all__ = [
    "ArmGeometry",
    "BUILTIN_ROBOTS",
    "InputError",
    "JOINT_ROLES",
    "JointLimitError",
    "KinematicChain",
    "PlannerError",
    "Problem",
    "ProblemFileError",
    "ResolvedTarget",
    "Robot",
    "RobotFileError",
    "SolverError",
    "TopologyError",
    "UnknownFrame",
    "UnknownRobot",
    "analyse_geometry",
    "builtin_robot_names",
    "extract_chain",
    "fk",
    "fk_casadi",
    "fk_position_axis",
    "joint_frames",
    "load_problem",
    "load_robot",
    "parse_problem",
    "resolve_targets",
    "robot_for",
    "__version__",
]
