"""fiveaxis-planner: motion and fixture planning for five-joint hobby arms.

The public API; everything else is internal.
"""

from .chain import JOINT_ROLES, KinematicChain, extract_chain
from .errors import (
    InputError,
    JointLimitError,
    PlannerError,
    RobotFileError,
    SolverError,
    TopologyError,
    UnknownFrame,
    UnknownRobot,
)
from .geometry import ArmGeometry, analyse_geometry
from .kinematics import fk, fk_casadi, fk_position_axis, joint_frames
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
    "load_robot",
    "__version__",
]
