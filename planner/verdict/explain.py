"""Words for numbers: where an approach error comes from."""

from __future__ import annotations

import math

import numpy as np

from planner.ik import IKResult
from planner.model import Robot

__all__ = ["explain_ik", "radial_direction"]


def radial_direction(robot: Robot, p: np.ndarray) -> np.ndarray:
    """Unit horizontal direction from the pan axis to p (base frame); x if p is on it."""
    pan = robot.chain.A[0, :3, 3]
    d = np.array([p[0] - pan[0], p[1] - pan[1], 0.0])
    n = float(np.linalg.norm(d))
    return d / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])


def explain_ik(robot: Robot, p: np.ndarray, result: IKResult, weights=None) -> str:
    """One paragraph: which freedom is missing, what the tool-point offset and the
    position slack buy back."""
    p = np.asarray(p, dtype=float)
    if not result.reachable:
        return (
            f"The target is out of reach: the closest the tool point gets is "
            f"{1000 * result.distance_to_reach_m:.1f} mm away, so no approach can be exact "
            "there; move the target (or the robot) closer."
        )
    exact = math.degrees(result.exact_error_rad)
    weighted = result.approach_error_deg
    az = math.degrees(result.azimuth_error_rad)
    half = math.degrees(result.pan_half_width_rad)
    parts = []
    if exact < 0.01:
        parts.append(
            "The required approach lies in an arm plane the arm can turn to, within the "
            "wrist's pitch range here: it is reachable with the tool point exactly on target."
        )
    elif az > 0.01 and exact - az < 0.05:
        parts.append(
            "The approach is out of the arm plane: everything past shoulder_pan moves in one "
            "vertical plane, and shoulder_pan alone aims it, so the gripper cannot choose the "
            "azimuth of its approach (a sixth freedom the arm does not have)."
        )
        if half > 0:
            parts.append(
                f"With the tool point on the target, the tool point's offset from the "
                f"wrist_roll axis lets the plane turn only {half:.2f} deg either side of radial, "
                f"leaving {exact:.2f} deg."
            )
        else:
            parts.append(f"With the tool point on the target that leaves {exact:.2f} deg.")
    elif az > 0.01:
        parts.append(
            f"Part of the error ({az:.2f} deg) is the azimuth the arm plane cannot take; the rest "
            f"comes from the wrist's pitch range at this radius and height, {exact:.2f} deg in all "
            "with the tool point on the target."
        )
    else:
        parts.append(
            f"The required approach lies in the arm plane, but its pitch is outside the wrist's "
            f"range at this radius and height: {exact:.2f} deg remain with the tool point on the "
            "target (joint limits, not the missing freedom)."
        )
    if exact >= 0.01 and result.position_error_m > 1e-7:
        parts.append(
            f"Letting the tool point move {result.position_error_mm:.2f} mm off the target"
            + (f" (weights {weights[0]:g} : {weights[1]:g})" if weights else "")
            + f" buys back {exact - weighted:.2f} deg, for {weighted:.2f} deg."
        )
    if weighted > 0.01:
        parts.append(
            "More data or a better policy cannot remove this error; turning the workpiece, a "
            "turntable or moving the base so that the approach becomes radial or vertical can."
        )
    return " ".join(parts)
