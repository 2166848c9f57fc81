"""A workpiece held by the helper arm: the helper's model and where it holds the part.

The helper's base stands at ``helper_arm.base`` in the working arm's base frame, so

    T_world_part = T_world_base T_base_helper T_helper_tool(q) T_tool_part

with ``T_tool_part`` the inverse of :meth:`planner.problem.HeldByHelper.T_part_tool`.
"""

from __future__ import annotations

import math

import numpy as np

from planner.errors import PlannerError, ProblemFileError
from planner.model import Robot
from planner.problem.load import robot_for
from planner.problem.poses import planar_pose
from planner.problem.schema import Problem

__all__ = ["T_base_helper", "held_pose", "helper_robot", "helper_start"]


def _helper_table(problem: Problem):
    if problem.helper_arm is None or problem.held_workpiece is None:
        raise ProblemFileError(
            problem.source,
            "helper_arm",
            "missing: this file has no helper arm holding a workpiece ([helper_arm] and "
            "[workpieces.NAME.held_by_helper])",
        )
    return problem.helper_arm


def helper_robot(problem: Problem) -> Robot:
    """The helper arm's robot with the limits of its table.

    Raises:
        ProblemFileError: no helper arm, or its robot does not load (the key named under
            ``helper_arm``).
    """
    h = _helper_table(problem)
    as_working = problem.model_copy(
        update={"robot": h.robot, "joint_limits_deg": h.joint_limits_deg}
    )
    return robot_for(as_working, table="helper_arm")


def helper_start(problem: Problem, helper: Robot) -> np.ndarray:
    """(5,) the helper's start configuration [rad] (``start_deg``, others 0).

    Raises:
        ProblemFileError: an unknown joint, or a start outside the helper's limits (the
            joint, its value and its limits named).
    """
    h = _helper_table(problem)
    q = np.zeros(5)
    given: dict[int, str] = {}
    for name, deg in h.start_deg.items():
        try:
            i = helper.joint_index(name)
        except PlannerError as exc:
            raise ProblemFileError(
                problem.source, f"helper_arm.start_deg.{name}", str(exc)
            ) from None
        q[i] = math.radians(deg)
        given[i] = name
    outside = np.where((q < helper.lower - 1e-9) | (q > helper.upper + 1e-9))[0]
    if outside.size:  # the joint, its value and its limits, as --start names them
        i = int(outside[0])
        name = given.get(i, helper.joint_names[i])
        limits = f"[{math.degrees(helper.lower[i]):.2f}, {math.degrees(helper.upper[i]):.2f}] deg"
        if i in given:
            what = f"{name} = {math.degrees(q[i]):.2f} deg is outside its limits {limits}"
        else:
            what = f"{name} is not given, so 0 deg, which is outside its limits {limits}"
        raise ProblemFileError(
            problem.source,
            "helper_arm.start_deg",
            f"the helper's start configuration: {what}; give start_deg.{name} within them",
        )
    if h.start_deg:  # values that look like radians: said, and read as degrees (as --start)
        import warnings

        from planner.model import UnitsWarning, radians_hint

        idx = [helper.joint_index(n) for n in h.start_deg]
        hint = radians_hint(
            list(h.start_deg.values()),
            np.degrees(helper.lower[idx]),
            np.degrees(helper.upper[idx]),
            f"{problem.source}: helper_arm.start_deg",
        )
        if hint is not None:
            warnings.warn(UnitsWarning(hint), stacklevel=2)
    return q


def T_base_helper(problem: Problem) -> np.ndarray:
    """(4, 4) the helper's base in the working arm's base frame."""
    b = _helper_table(problem).base
    return planar_pose(b.x, b.y, b.z, math.radians(b.yaw_deg))


def held_pose(problem: Problem, q_helper: np.ndarray | None = None) -> np.ndarray:
    """(4, 4) the held workpiece's pose in the world, the helper at ``q_helper`` (5,) [rad]
    (default: its start configuration) holding it with the stated grasp."""
    helper = helper_robot(problem)
    q = helper_start(problem, helper) if q_helper is None else np.asarray(q_helper, dtype=float)
    held = problem.workpieces[str(problem.held_workpiece)].held_by_helper
    if held is None:  # held_workpiece says it is held
        raise ProblemFileError(problem.source, "workpieces", "no held workpiece")
    T_world_base = np.asarray(robot_for(problem).T_world_base)
    return T_world_base @ T_base_helper(problem) @ helper.fk(q) @ np.linalg.inv(held.T_part_tool())
