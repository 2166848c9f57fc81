"""The geometry analysis of an arm: what the five joints can and cannot do.

Everything is measured on the kinematic chain (not read from a table), so a user's own
description gets the same analysis as a built-in model.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import minimize

from planner.kinematics.forward import fk_position_axis, joint_frames
from planner.model import JOINT_ROLES, PARALLEL_TOL_RAD, Robot, find_moving_jaw, require_robot

__all__ = ["ArmGeometry", "analyse_geometry", "PARALLEL_TOL_RAD"]

_SAMPLES = 20_000
_MAX_SAMPLES = 200_000  # random configurations at most (about 0.8 kB each while measured)


@dataclass(frozen=True)
class ArmGeometry:
    """The measured geometry of an arm; lengths in metres, angles in degrees.

    Attributes:
        robot: robot name.
        joint_names: the chain joints, base to tool.
        joint_axes_at_zero: unit axis of each joint at q = 0, base frame.
        topology_ok: True when the arm is pan + three parallel flex joints + in-plane roll.
        topology_issues: what breaks that topology, one sentence each (empty when ok).
        axis_angles_deg: measured deviations: angle between lift and elbow axes, lift and
            wrist_flex axes, and the departures from 90 deg of pan/lift and roll/lift.
        pan_axis_point_m: (x, y) where the pan axis crosses z = 0 of the base frame.
        pan_axis_direction: unit direction of the pan axis.
        arm_plane_normal: unit normal of the arm plane at q = 0 (the flex-axis direction).
        lateral_offsets_m: signed distances from the plane through the pan axis with that
            normal, at q = 0: the three flex-joint frames, the wrist_roll axis, the tool point.
        tool_offset_from_roll_axis_m: distance of the tool point from the wrist_roll axis.
        tool_along_roll_axis_m: distance of the tool point along the wrist_roll axis from the
            wrist_roll joint frame (unsigned).
        tool_point_side: which side of the wrist_roll axis the tool point sits on:
            ``fixed jaw``, ``moving jaw``, ``on the roll axis`` (within 0.5 mm), or
            ``unknown`` (no moving jaw in the model).
        tool_offset_toward_moving_jaw_m: signed offset of the tool point from the wrist_roll
            axis along the jaw line, positive toward the moving jaw (None without one).
        link_lengths_m: in-plane axis-to-axis distances lift-elbow (upper_arm) and
            elbow-wrist_flex (forearm).
        joint_limits_deg: [min, max] per joint, LeRobot degrees.
        max_horizontal_reach_m: largest distance of the tool point from the pan axis.
        tool_height_range_m: [lowest, highest] tool-point z in the base frame.
        max_out_of_plane_axis: largest |tool axis . arm-plane normal| over the samples.
        samples: number of random configurations (seeded, uniform inside the limits).
        conventions: how the model relates to its file (tool frame and approach axis, the
            file's joint names, zero convention and offsets), see
            :class:`~planner.model.Conventions`.
    """

    robot: str
    joint_names: tuple[str, ...]
    joint_axes_at_zero: dict[str, list[float]]
    topology_ok: bool
    topology_issues: tuple[str, ...]
    axis_angles_deg: dict[str, float]
    pan_axis_point_m: list[float]
    pan_axis_direction: list[float]
    arm_plane_normal: list[float]
    lateral_offsets_m: dict[str, float]
    tool_offset_from_roll_axis_m: float
    tool_along_roll_axis_m: float
    tool_point_side: str
    tool_offset_toward_moving_jaw_m: float | None
    link_lengths_m: dict[str, float]
    joint_limits_deg: dict[str, list[float]]
    max_horizontal_reach_m: float
    tool_height_range_m: list[float]
    max_out_of_plane_axis: float
    samples: int
    conventions: dict

    def to_dict(self) -> dict:
        d = asdict(self)
        d["joint_names"] = list(self.joint_names)
        d["topology_issues"] = list(self.topology_issues)
        return d


def _angle(u: np.ndarray, v: np.ndarray) -> float:
    """Angle between two lines (direction sign ignored) [rad]."""
    c = abs(float(u @ v)) / (np.linalg.norm(u) * np.linalg.norm(v))
    return math.acos(min(1.0, c))


def _extreme(robot: Robot, fn, q_start: np.ndarray, values: np.ndarray, sign: float) -> float:
    """Refine max (sign=+1) or min (sign=-1) of fn(q) from the best samples, inside limits."""
    order = np.argsort(-sign * values)[:8]
    best = sign * float(values[order[0]])
    bounds = list(zip(robot.lower, robot.upper, strict=True))
    for i in order:
        res = minimize(
            lambda q: -sign * float(fn(q[None, :])[0]),
            q_start[i],
            # SLSQP, not L-BFGS-B: SciPy's C L-BFGS-B (1.15 and later) runs several times
            # slower with a multi-threaded OpenBLAS on this tiny problem (scipy#22438); both
            # reach the same optima here, to 1e-14 m.
            method="SLSQP",
            bounds=bounds,
            options={"ftol": 1e-15, "maxiter": 500},
        )
        best = max(best, -float(res.fun))
    return sign * best


def analyse_geometry(robot: Robot, samples: int = _SAMPLES, seed: int = 0) -> ArmGeometry:
    """Measure the arm's topology, offsets, reach and in-plane residual.

    The out-of-plane figure is ``max |z_tool . n(q)|`` over ``samples`` random
    configurations, where ``n(q)`` is the shoulder_lift axis at that configuration (the arm
    plane's normal); above ``sin(PARALLEL_TOL_RAD)`` it is a topology issue. Reach and height
    range are maximised by SLSQP from the best samples.

    Raises:
        InputError: ``robot`` is not a loaded :class:`Robot` (a name or a path:
            ``load_robot`` it first), or ``samples`` / ``seed`` are not whole numbers in range.
    """
    from planner.errors import InputError

    robot = require_robot(robot)
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise InputError(f"samples must be a whole number >= 1, got {samples!r:.40}")
    if samples > _MAX_SAMPLES:
        raise InputError(f"samples: at most {_MAX_SAMPLES:,}, got {samples:,}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed must be a whole number >= 0, got {seed!r:.40}")
    chain = robot.chain
    F0 = joint_frames(chain, np.zeros(5))
    axes = F0[:5, :3, 2]
    origins = F0[:5, :3, 3]
    names = robot.joint_names
    a_pan, a_lift, a_elbow, a_wrist, a_roll = axes

    angles = {
        "lift_vs_elbow": math.degrees(_angle(a_lift, a_elbow)),
        "lift_vs_wrist_flex": math.degrees(_angle(a_lift, a_wrist)),
        "pan_vs_lift_from_90": 90.0 - math.degrees(_angle(a_pan, a_lift)),
        "roll_vs_lift_from_90": 90.0 - math.degrees(_angle(a_roll, a_lift)),
    }
    tol = math.degrees(PARALLEL_TOL_RAD)
    issues = []
    if angles["lift_vs_elbow"] > tol:
        issues.append(
            f"elbow_flex axis is {angles['lift_vs_elbow']:.3f} deg off the shoulder_lift axis"
        )
    if angles["lift_vs_wrist_flex"] > tol:
        issues.append(
            f"wrist_flex axis is {angles['lift_vs_wrist_flex']:.3f} deg off the shoulder_lift axis"
        )
    if abs(angles["pan_vs_lift_from_90"]) > tol:
        issues.append(
            f"shoulder_pan axis is not perpendicular to the flex axes "
            f"({angles['pan_vs_lift_from_90']:.3f} deg off)"
        )
    if abs(angles["roll_vs_lift_from_90"]) > tol:
        issues.append(
            f"wrist_roll axis does not lie in the arm plane "
            f"({angles['roll_vs_lift_from_90']:.3f} deg off)"
        )

    p_pan = origins[0]
    u_pan = a_pan / np.linalg.norm(a_pan)
    if abs(u_pan[2]) > 1e-12:
        pan_point = p_pan - u_pan * (p_pan[2] / u_pan[2])
    else:
        pan_point = p_pan
    n = a_lift / np.linalg.norm(a_lift)
    p_tool = F0[5, :3, 3]
    lateral = {f"{JOINT_ROLES[i]}_frame": float((origins[i] - p_pan) @ n) for i in (1, 2, 3)}
    lateral["wrist_roll_axis"] = float((origins[4] - p_pan) @ n)
    lateral["tool_point"] = float((p_tool - p_pan) @ n)

    u_roll = a_roll / np.linalg.norm(a_roll)
    d_tool = p_tool - origins[4]
    along = float(d_tool @ u_roll)
    off_axis = float(np.linalg.norm(d_tool - along * u_roll))
    along = abs(along)

    def in_plane(v: np.ndarray) -> float:
        return float(np.linalg.norm(v - (v @ n) * n))

    links = {
        "upper_arm": in_plane(origins[2] - origins[1]),
        "forearm": in_plane(origins[3] - origins[2]),
    }

    side, toward_jaw = _tool_point_side(robot, p_tool - origins[4], u_roll)

    q = robot.random_configurations(samples, seed=seed)
    pos, tool_axis = fk_position_axis(chain, q)
    normals = joint_frames(chain, q)[:, 1, :3, 2]
    out_of_plane = float(np.max(np.abs(np.einsum("ij,ij->i", tool_axis, normals))))
    if out_of_plane > math.sin(PARALLEL_TOL_RAD):
        roll_off = math.degrees(_angle(F0[5, :3, 2], a_roll))
        issues.append(
            f"the tool's approach axis leaves the arm plane by up to "
            f"{math.degrees(math.asin(min(1.0, out_of_plane))):.3f} deg (it is {roll_off:.3f} "
            "deg off the wrist_roll axis)"
        )

    def radius(qq: np.ndarray) -> np.ndarray:
        p, _ = fk_position_axis(chain, qq)
        d = p - p_pan
        d = d - np.outer(d @ u_pan, u_pan)
        return np.linalg.norm(d, axis=1)

    def height(qq: np.ndarray) -> np.ndarray:
        return fk_position_axis(chain, qq)[0][:, 2]

    reach = _extreme(robot, radius, q, radius(q), +1.0)
    z_lo = _extreme(robot, height, q, pos[:, 2], -1.0)
    z_hi = _extreme(robot, height, q, pos[:, 2], +1.0)

    return ArmGeometry(
        robot=robot.name,
        joint_names=names,
        joint_axes_at_zero={nm: [float(x) for x in a] for nm, a in zip(names, axes, strict=True)},
        topology_ok=not issues,
        topology_issues=tuple(issues),
        axis_angles_deg=angles,
        pan_axis_point_m=[float(pan_point[0]), float(pan_point[1])],
        pan_axis_direction=[float(x) for x in u_pan],
        arm_plane_normal=[float(x) for x in n],
        lateral_offsets_m=lateral,
        tool_offset_from_roll_axis_m=off_axis,
        tool_along_roll_axis_m=along,
        tool_point_side=side,
        tool_offset_toward_moving_jaw_m=toward_jaw,
        link_lengths_m=links,
        joint_limits_deg={
            nm: [math.degrees(lo), math.degrees(hi)]
            for nm, lo, hi in zip(names, robot.lower, robot.upper, strict=True)
        },
        max_horizontal_reach_m=reach,
        tool_height_range_m=[z_lo, z_hi],
        max_out_of_plane_axis=out_of_plane,
        samples=samples,
        conventions=robot.conventions.to_dict(names) if robot.conventions is not None else {},
    )


_ON_AXIS_M = 5e-4


def _tool_point_side(
    robot: Robot, d_tool: np.ndarray, u_roll: np.ndarray
) -> tuple[str, float | None]:
    """Which jaw's side of the wrist_roll axis the tool point is on, and its signed offset
    along the jaw line toward the moving jaw [m]; ``d_tool`` is the tool point from the
    wrist_roll joint frame, base frame at q = 0."""
    jaw = find_moving_jaw(robot.model, robot.chain)
    if jaw is None:
        return "unknown", None
    # the jaw line in the base frame (find_moving_jaw gives it in the world frame)
    line = robot.T_world_base[:3, :3].T @ jaw.toward_jaw
    line = line - (line @ u_roll) * u_roll
    line /= np.linalg.norm(line)
    offset = float(d_tool @ line)
    perpendicular = float(np.linalg.norm(d_tool - (d_tool @ u_roll) * u_roll))
    if perpendicular < _ON_AXIS_M:
        return "on the roll axis", offset
    return ("moving jaw" if offset > 0 else "fixed jaw"), offset
