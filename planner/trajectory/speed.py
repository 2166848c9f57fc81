"""Joint speed limits: the servos' no-load speeds and the fraction the planner uses.

Figures (no-load, from the manufacturers' data sheets):

- Feetech STS3215 (SO-100, SO-101, LeKiwi arm; the 7.4 V, 1:345 gear follower version):
  0.222 s per 60 deg at 7.4 V, i.e. 60 / 0.222 = 270 deg/s = 4.72 rad/s.
- ROBOTIS Dynamixel XL430-W250-T (Koch v1.1 follower, shoulder and elbow): 57 rev/min at
  11.1 V = 5.97 rad/s; the XL330-M288-T on its wrist is faster (103 rev/min at 5 V), so
  the XL430 figure bounds every Koch joint.

A servo under load runs slower than its no-load speed, and LeRobot's position loop lags a
reference that moves at full speed, so trajectories are planned at
:data:`PLANNING_SPEED_FRACTION` (half) of it: 2.36 rad/s on the STS3215.
"""

from __future__ import annotations

import math

import numpy as np

from planner.errors import InputError
from planner.model import Robot

__all__ = [
    "STS3215_NO_LOAD_SPEED_RAD_S",
    "XL430_NO_LOAD_SPEED_RAD_S",
    "MIN_SPEED_FRACTION",
    "PLANNING_SPEED_FRACTION",
    "servo_no_load_speed",
    "joint_speed_limits",
]

STS3215_NO_LOAD_SPEED_RAD_S = math.radians(60.0) / 0.222
"""Feetech STS3215 no-load speed at 7.4 V: 0.222 s/60 deg = 4.72 rad/s (data sheet)."""

XL430_NO_LOAD_SPEED_RAD_S = 57.0 * 2.0 * math.pi / 60.0
"""ROBOTIS XL430-W250-T no-load speed at 11.1 V: 57 rev/min = 5.97 rad/s (e-Manual)."""

PLANNING_SPEED_FRACTION = 0.5
"""Fraction of the no-load speed that plans use (loaded servos are slower; margin for lag)."""
MIN_SPEED_FRACTION = 0.05
"""Least speed fraction: slower, a plan's straight approach outlasts the planner's longest
segment (1e-9 was refused as "a singular configuration on the way?")."""

_ROBOT_SERVO = {
    "so101": STS3215_NO_LOAD_SPEED_RAD_S,
    "so100": STS3215_NO_LOAD_SPEED_RAD_S,
    "lekiwi": STS3215_NO_LOAD_SPEED_RAD_S,
    "koch": XL430_NO_LOAD_SPEED_RAD_S,
}


def servo_no_load_speed(robot: Robot) -> float:
    """No-load speed [rad/s] of the robot's servos; a user's own file is taken to use the
    STS3215 (the slowest of the servos these arms use)."""
    if robot.source.startswith("builtin:"):
        return _ROBOT_SERVO.get(robot.source.split(":", 1)[1], STS3215_NO_LOAD_SPEED_RAD_S)
    return STS3215_NO_LOAD_SPEED_RAD_S


def joint_speed_limits(
    robot: Robot, fraction: float = PLANNING_SPEED_FRACTION, max_speed: float | None = None
) -> np.ndarray:
    """(5,) planning speed limit per joint [rad/s].

    Args:
        robot: the arm.
        fraction: share of the servos' no-load speed to plan with, from
            :data:`MIN_SPEED_FRACTION` to 1.
        max_speed: an explicit limit [rad/s] for every joint instead (must not exceed the
            no-load speed).
    """
    no_load = servo_no_load_speed(robot)
    if max_speed is not None:
        v = float(max_speed)
        if not (math.isfinite(v) and 0.0 < v <= no_load):
            raise InputError(
                f"max joint speed must be in (0, {no_load:.3f}] rad/s (the servos' no-load "
                f"speed), got {max_speed!r}"
            )
        return np.full(5, v)
    f = float(fraction)
    if not (math.isfinite(f) and MIN_SPEED_FRACTION <= f <= 1.0):
        raise InputError(
            f"speed fraction must be from {MIN_SPEED_FRACTION:g} to 1 (a share of the servos' "
            f"no-load speed), got {fraction!r}"
        )
    return np.full(5, f * no_load)
