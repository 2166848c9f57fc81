"""Kinematics of a five-joint chain.

- :mod:`~planner.kinematics.forward`: batched forward kinematics in numpy, and the same
  chain as CasADi expressions.
- :mod:`~planner.kinematics.geometry`: the measured geometry of an arm (pan axis, arm
  plane, offsets, link lengths): :func:`analyse_geometry`.
"""

from planner._lazy import lazy_exports

__all__ = [
    "ArmGeometry",
    "PARALLEL_TOL_RAD",
    "analyse_geometry",
    "fk",
    "fk_casadi",
    "fk_position_axis",
    "joint_frames",
    "joint_frames_casadi",
]

# the geometry analysis needs the robot model, which needs the forward kinematics: each
# loaded on first use, so that importing the model does not go round in a circle
__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "planner.kinematics.forward": (
            "fk",
            "fk_casadi",
            "fk_position_axis",
            "joint_frames",
            "joint_frames_casadi",
        ),
        "planner.kinematics.geometry": ("ArmGeometry", "PARALLEL_TOL_RAD", "analyse_geometry"),
    },
)
