"""Robot models: the built-in arms (MJCF files in ``builtin/``) and users' own URDF/MJCF.

- :mod:`~planner.model.robot`: :class:`Robot` and :func:`load_robot`, one loading path
  through MuJoCo's compiler for every model.
- :mod:`~planner.model.chain`: the kinematic chain extracted from the compiled model.
"""

from planner.model.chain import JOINT_ROLES, KinematicChain, extract_chain
from planner.model.robot import BUILTIN_ROBOTS, Robot, builtin_robot_names, load_robot

__all__ = [
    "BUILTIN_ROBOTS",
    "JOINT_ROLES",
    "KinematicChain",
    "Robot",
    "builtin_robot_names",
    "extract_chain",
    "load_robot",
]
