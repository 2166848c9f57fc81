"""Kinematics of a five-joint chain.

- :mod:`~planner.kinematics.forward`: batched forward kinematics in numpy, and the same
  chain as CasADi expressions.
- :mod:`~planner.kinematics.geometry`: the measured geometry of an arm (pan axis, arm
  plane, offsets, link lengths): :func:`analyse_geometry`.
"""

from planner.kinematics.forward import (
    fk,
    fk_casadi,
    fk_position_axis,
    joint_frames,
    joint_frames_casadi,
)

__all__ = [
    "PARALLEL_TOL_RAD",
    "ArmGeometry",
    "analyse_geometry",
    "fk",
    "fk_casadi",
    "fk_position_axis",
    "joint_frames",
    "joint_frames_casadi",
]

_GEOMETRY = ("ArmGeometry", "PARALLEL_TOL_RAD", "analyse_geometry")


def __getattr__(name: str):
    # the geometry analysis needs the robot model, which needs the forward kinematics
    # above: loaded on first use, so that importing the model does not go round in a circle
    if name in _GEOMETRY:
        from planner.kinematics import geometry

        return getattr(geometry, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
