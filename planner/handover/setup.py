"""A hand-over problem ready to solve: both arms loaded, the grasp, the part's targets.

Frames: everything here is in the working arm's base frame, called "world" below (for the
built-in fixed arms it is their world frame too). The helper's base stands at
``T_world_helper``; the held part at ``T_world_part = T_world_helper @ T_helper_tool(q_h)
@ T_tool_part``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planner.approach import ApproachSet
from planner.errors import ProblemFileError
from planner.handover.grasp import Grasp, grasp_variants
from planner.handover.spheres import ArmSpheres, arm_spheres
from planner.model import Robot
from planner.problem import Problem, ResolvedTarget, resolve_targets, robot_for
from planner.problem.held import T_base_helper, helper_robot, helper_start

__all__ = [
    "MAX_HANDOVER_TARGETS",
    "MAX_HELD_OBSTACLES",
    "HandoverSetup",
    "handover_setup",
    "rpy_deg_of",
]

MAX_HANDOVER_TARGETS = 8
"""Targets on the held part a hand-over plans at most (the NLP has 5 + 5 M variables and
builds in about a second per target)."""
MAX_HELD_OBSTACLES = 16
"""Obstacles in the held part's frame at most (their 8 corners each are kept above the
table)."""


@dataclass(frozen=True, eq=False)
class HandoverSetup:
    """Everything the hand-over optimiser needs from a problem file.

    Attributes:
        problem: the validated problem.
        working: the working arm (limits applied).
        helper: the helper arm (its limits applied).
        T_world_helper: (4, 4) the helper's base in the working arm's base frame.
        helper_side, working_side: their LeRobot bimanual prefixes ("left", "right").
        workpiece: the name of the held workpiece.
        grasps: the grasp and its variant with the jaw reversed.
        part_targets: indices (into ``problem.targets``) of the targets on the held part.
        part_points: (M, 3) those targets' points [m] in the part frame.
        part_sets: their approach sets in the part frame (a vertical set stays vertical
            in the world: ``fixed_in_world``).
        fixed_in_world: (M,) True for sets that do not turn with the part.
        part_corners: (C, 3) corners [m], part frame, of the obstacles given in the held
            part's frame (they must stay above the table).
        q_start: (5,) the helper's joint angles now [rad].
        table_height: z of the table top [m].
        working_spheres, helper_spheres: the arms' collision spheres.
    """

    problem: Problem
    working: Robot
    helper: Robot
    T_world_helper: np.ndarray
    helper_side: str
    working_side: str
    workpiece: str
    grasps: tuple[Grasp, Grasp]
    part_targets: tuple[int, ...]
    part_points: np.ndarray
    part_sets: tuple[ApproachSet, ...]
    fixed_in_world: np.ndarray
    part_corners: np.ndarray
    q_start: np.ndarray
    table_height: float
    working_spheres: ArmSpheres = field(repr=False)
    helper_spheres: ArmSpheres = field(repr=False)

    def T_world_part(self, q_helper: np.ndarray, grasp: Grasp) -> np.ndarray:
        """(4, 4) the held part's pose for the helper at ``q_helper`` (5,) [rad]."""
        return (
            self.T_world_helper
            @ self.helper.fk(np.asarray(q_helper, dtype=float))
            @ (grasp.T_tool_part)
        )

    def resolve(self, T_world_part: np.ndarray) -> list[ResolvedTarget]:
        """Every target of the problem in the working arm's base frame, the held part at
        ``T_world_part`` (4, 4)."""
        T = np.asarray(self.working.T_world_base) @ np.asarray(T_world_part, dtype=float)
        return resolve_targets(self.problem, self.working, workpiece_transforms={self.workpiece: T})


def _corners(problem: Problem, frame: str) -> np.ndarray:
    out = []
    for o in problem.scene.obstacles:
        if o.frame != frame:
            continue
        T = o.T_frame_obstacle()
        if o.shape == "box" and o.size is not None:
            h = np.array(o.size) / 2
        else:
            r = float(o.radius or 0.0)
            h = np.array([r, r, float(o.length or 0.0) / 2])
        for sx in (-1, 1):
            for sy in (-1, 1):
                for sz in (-1, 1):
                    out.append(T[:3, :3] @ (h * [sx, sy, sz]) + T[:3, 3])
    return np.array(out, dtype=float).reshape(-1, 3)


def handover_setup(problem: Problem, working: Robot | None = None) -> HandoverSetup:
    """Load both arms of a hand-over problem and put its targets in the part frame.

    Args:
        problem: a problem with a ``[helper_arm]`` table and a held workpiece.
        working: the working arm to use (default: :func:`planner.problem.robot_for`, the
            file's robot with its limits; pass one with measured limits applied).

    Raises:
        ProblemFileError: the file has no helper arm, the helper's robot does not load,
            a joint named in its tables is unknown, or its base overlaps the working arm's.
    """
    h = problem.helper_arm
    held = problem.held_workpiece
    if h is None or held is None:
        raise ProblemFileError(
            problem.source,
            "helper_arm",
            "missing: this file has no helper arm holding a workpiece ([helper_arm] and "
            "[workpieces.NAME.held_by_helper])",
        )
    working = working if working is not None else robot_for(problem)
    helper = helper_robot(problem)
    q_start = helper_start(problem, helper)
    T_world_helper = T_base_helper(problem)
    wp = problem.workpieces[held].held_by_helper
    assert wp is not None  # held_workpiece says so
    grasps = grasp_variants(wp, wp.error_mm, wp.error_deg)
    in_part = resolve_targets(
        problem, working, workpiece_transforms={held: np.asarray(working.T_world_base)}
    )
    idx = tuple(t.index for t in in_part if t.frame == held)
    if len(idx) > MAX_HANDOVER_TARGETS:
        raise ProblemFileError(
            problem.source,
            "targets",
            f"{len(idx)} targets are given in the frame of the held workpiece {held!r}; a "
            f"hand-over plans at most {MAX_HANDOVER_TARGETS}",
        )
    n_held = sum(o.frame == held for o in problem.scene.obstacles)
    if n_held > MAX_HELD_OBSTACLES:
        raise ProblemFileError(
            problem.source,
            "scene.obstacles",
            f"{n_held} obstacles are given in the frame of the held workpiece {held!r}; a "
            f"hand-over takes at most {MAX_HELD_OBSTACLES}",
        )
    sets = tuple(in_part[i].approach for i in idx)
    return HandoverSetup(
        problem=problem,
        working=working,
        helper=helper,
        T_world_helper=T_world_helper,
        helper_side=h.side,
        working_side="right" if h.side == "left" else "left",
        workpiece=held,
        grasps=grasps,
        part_targets=idx,
        part_points=np.array([in_part[i].point for i in idx], dtype=float).reshape(-1, 3),
        part_sets=sets,
        fixed_in_world=np.array([s.kind == "vertical_any_yaw" for s in sets]),
        part_corners=_corners(problem, held),
        q_start=q_start,
        table_height=problem.table_height,
        working_spheres=arm_spheres(working),
        helper_spheres=arm_spheres(helper),
    )


def rpy_deg_of(R: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) [deg] of a rotation (3, 3), URDF convention
    (``R = Rz(yaw) Ry(pitch) Rx(roll)``, the inverse of the problem files' ``rpy_deg``)."""
    R = np.asarray(R, dtype=float)
    pitch = math.asin(max(-1.0, min(1.0, -float(R[2, 0]))))
    if abs(float(R[2, 0])) < 1.0 - 1e-12:
        roll = math.atan2(float(R[2, 1]), float(R[2, 2]))
        yaw = math.atan2(float(R[1, 0]), float(R[0, 0]))
    else:  # gimbal lock: put it all in yaw
        roll = 0.0
        yaw = math.atan2(-float(R[0, 1]), float(R[1, 1]))
    return (math.degrees(roll), math.degrees(pitch), math.degrees(yaw))
