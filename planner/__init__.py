"""fiveaxis-planner: motion and fixture planning for five-joint hobby arms.

The public API; everything else is internal.
"""

from planner._startup import deferred_interrupt as _deferred_interrupt

with _deferred_interrupt():  # Ctrl-C during these imports: an interruption, not a traceback
    from planner.approach import ApproachSet, ExactApproach, best_approach, best_approaches
    from planner.errors import (
        ConventionError,
        InputError,
        JointLimitError,
        NoToolFrame,
        PlannerError,
        ProblemFileError,
        RobotFileError,
        SolverError,
        ToolAxisError,
        TopologyError,
        UnknownFrame,
        UnknownRobot,
    )
    from planner.ik import DEFAULT_WEIGHTS, IKBatch, IKResult, solve_ik, solve_ik_batch
    from planner.kinematics import (
        ArmGeometry,
        analyse_geometry,
        fk,
        fk_casadi,
        fk_position_axis,
        joint_frames,
    )
    from planner.model import (
        BUILTIN_ROBOTS,
        JOINT_ROLES,
        ConventionNote,
        Conventions,
        KinematicChain,
        Robot,
        builtin_robot_names,
        extract_chain,
        load_robot,
    )
    from planner.problem import (
        Problem,
        ResolvedTarget,
        load_problem,
        parse_problem,
        resolve_targets,
        robot_for,
    )

    __version__ = "0.1.0"

__all__ = [
    "ApproachSet",
    "ArmGeometry",
    "DEFAULT_WEIGHTS",
    "ExactApproach",
    "IKBatch",
    "IKResult",
    "BUILTIN_ROBOTS",
    "ConventionError",
    "ConventionNote",
    "Conventions",
    "InputError",
    "JOINT_ROLES",
    "JointLimitError",
    "KinematicChain",
    "NoToolFrame",
    "PlannerError",
    "Problem",
    "ProblemFileError",
    "ResolvedTarget",
    "Robot",
    "RobotFileError",
    "SolverError",
    "ToolAxisError",
    "TopologyError",
    "UnknownFrame",
    "UnknownRobot",
    "analyse_geometry",
    "best_approach",
    "best_approaches",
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
    "solve_ik",
    "solve_ik_batch",
    "__version__",
]
