"""A problem file's target and scene as a trajectory request.

The mapping (all into the robot base frame, through ``robot.T_world_base``):

- ``scene.table``: a box named ``table`` whose top is at ``height`` (world), over the
  bounding box of ``region`` or, without one, 1.2 m x 1.2 m around the robot base;
  3 cm thick.
- ``scene.obstacles``: boxes and cylinders in their ``frame`` (world, base or a
  workpiece); obstacles given in the frame of the workpiece being grasped are parts of it
  (role ``"workpiece"``: the gripper may touch them only at the goal, on the straight
  approach, in the dwell and on the retreat, the rest of the arm never; see
  :data:`~planner.trajectory.assembly.CONTACT_PHASES`).
- ``scene.turntable``: a cylinder named ``turntable`` from the table up to its top
  ``height`` (none when its top is flush with the table).
- ``scene.mobile_base``: the LeKiwi base pose (already in the robot from ``robot_for``).

With ``fix=True`` the file's fix (:func:`planner.placement.fix_for`, the one ``planner
check`` prints) is applied first: a fixture placement's workpiece pose, the workpiece poses
the chosen turntable angle carries the workpieces to, or the LeKiwi base pose.

The goal configuration comes from the exact IK (:func:`planner.ik.solve_ik` with the tool
point exactly on the target); the approach line runs along the axis it reaches, and the
task's axis is the member of the accepted set nearest to it, so the final-pose check is the
distance to the set. Where the target requires a jaw line, the goal is the configuration
with the tool point on the target whose larger error, axis or jaw, is least
(:func:`planner.ik.best_jaw_pose`); the task then holds its roll and checks its jaw line.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from planner.approach import ApproachSet
from planner.errors import InputError
from planner.ik import IKResult, best_jaw_pose, solve_ik
from planner.model import Robot
from planner.problem import Problem, ResolvedTarget, resolve_targets, robot_for
from planner.trajectory.errors import NoFixError, UnreachablePoseError
from planner.trajectory.gripper import GripperPlan
from planner.trajectory.scene import Obstacle, Scene
from planner.trajectory.task import GraspTask

__all__ = ["TrajectoryRequest", "fix_poses", "request_from_problem", "scene_from_problem"]

_GOAL_TIE_RAD = math.radians(0.01)
"""Goals with a jaw line this close to the best count as equally good; the one furthest
from the joint limits is taken (the best, 87 deg of wrist_flex's 95, left no straight
approach line into it on stack_blocks)."""
_DEFAULT_TABLE_HALF_M = 0.6
_TABLE_THICKNESS_M = 0.03


@dataclass(frozen=True, eq=False)
class TrajectoryRequest:
    """Everything :func:`~planner.trajectory.plan.plan_trajectory` needs for one target.

    Attributes:
        problem: the problem file.
        robot: its robot (limits and base pose applied).
        scene: the scene in the robot base frame.
        target: the chosen target, resolved into the base frame.
        task: the grasp task for the planner.
        ik: the exact-IK answer (the goal, unless the target requires a jaw line).
        goal: the goal configuration (5,) [rad] where it is not ``ik``'s: the best pose
            with the required jaw line (:func:`planner.ik.best_jaw_pose`).
        fix: the :class:`~planner.placement.Fix` applied (``fix=True``), else None.
        gripper: the gripper plan; its action is the target's (``grasp`` or ``contact``).
    """

    problem: Problem = field(repr=False)
    robot: Robot = field(repr=False)
    scene: Scene
    target: ResolvedTarget = field(repr=False)
    task: GraspTask = field(repr=False)
    ik: IKResult = field(repr=False)
    fix: object | None = field(default=None, repr=False)
    gripper: GripperPlan = field(default_factory=GripperPlan)
    goal: np.ndarray | None = field(default=None, repr=False)

    @property
    def q_goal(self) -> np.ndarray:
        return np.asarray(self.ik.q if self.goal is None else self.goal)

    @property
    def task_text(self) -> str:
        """The task in words, as LeRobot stores it: the target's description, else the
        problem's, else the action and the target's name."""
        target = self.problem.target(self.target.name)
        for text in (target.description, self.problem.description):
            if text and text.strip():
                return " ".join(text.split())
        return f"{self.target.action} {self.target.name}"


def _rpy_of(R: np.ndarray) -> tuple[float, float, float]:
    """roll, pitch, yaw (fixed X, Y, Z) of a rotation matrix: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    pitch = math.asin(max(-1.0, min(1.0, -float(R[2, 0]))))
    if abs(R[2, 0]) < 1.0 - 1e-12:
        roll = math.atan2(float(R[2, 1]), float(R[2, 2]))
        yaw = math.atan2(float(R[1, 0]), float(R[0, 0]))
    else:  # gimbal lock: put the whole turn about z into yaw
        roll = 0.0
        yaw = math.atan2(-float(R[0, 1]), float(R[1, 1]))
    return roll, pitch, yaw


def _in_base(name, shape, size, T_base_obj, role="obstacle") -> Obstacle:
    return Obstacle(name, shape, size, tuple(T_base_obj[:3, 3]), _rpy_of(T_base_obj[:3, :3]), role)


def scene_from_problem(
    problem: Problem,
    robot: Robot,
    grasped_frame: str | None = None,
    workpiece_poses: Mapping[str, tuple[float, float, float]] | None = None,
) -> Scene:
    """The problem's table, obstacles and turntable as a :class:`Scene` in the base frame.

    Args:
        problem: the problem file.
        robot: the robot (its ``T_world_base`` places the world frame).
        grasped_frame: the frame of the target being grasped; obstacles in that workpiece
            frame become workpiece parts.
        workpiece_poses: ``{name: (x [m], y [m], yaw [rad])}`` instead of the workpieces'
            current poses (a placement or turntable fix); their obstacles move with them.
    """
    poses = dict(workpiece_poses or {})
    T_base_world = np.linalg.inv(robot.T_world_base)
    objects: list[Obstacle] = []
    sc = problem.scene
    if sc.table is not None:
        if sc.table.region is not None:
            xy = np.array(sc.table.region)
            lo, hi = xy.min(axis=0), xy.max(axis=0)
        else:
            c = robot.T_world_base[:2, 3]
            lo, hi = c - _DEFAULT_TABLE_HALF_M, c + _DEFAULT_TABLE_HALF_M
        T = np.eye(4)
        T[:3, 3] = [*(0.5 * (lo + hi)), sc.table.height - _TABLE_THICKNESS_M / 2]
        size = (float(hi[0] - lo[0]), float(hi[1] - lo[1]), _TABLE_THICKNESS_M)
        objects.append(_in_base("table", "box", size, T_base_world @ T))
    workpieces = set(problem.workpieces)
    for o in sc.obstacles:
        T_world_frame = problem.T_world_frame(o.frame, robot.T_world_base, poses.get(o.frame))
        T = T_base_world @ T_world_frame @ o.T_frame_obstacle()
        role = "workpiece" if o.frame in workpieces and o.frame == grasped_frame else "obstacle"
        size = tuple(o.size) if o.shape == "box" else (o.radius, o.length)
        objects.append(_in_base(o.name, o.shape, size, T, role))
    tt = sc.turntable
    if tt is not None and tt.height is not None and tt.height > problem.table_height + 1e-6:
        length = tt.height - problem.table_height
        T = np.eye(4)
        T[:3, 3] = [tt.centre[0], tt.centre[1], problem.table_height + length / 2]
        objects.append(_in_base("turntable", "cylinder", (tt.radius, length), T_base_world @ T))
    return Scene(table=None, obstacles=tuple(objects))


def _approach_set(target: ResolvedTarget) -> ApproachSet:
    a = target.approach
    if isinstance(a, ApproachSet):
        return a
    return ApproachSet(a.kind, a.axis, a.centre, a.min_angle_rad, a.max_angle_rad, a.jaw)


def fix_poses(
    problem: Problem, robot: Robot | None = None
) -> tuple[object, dict[str, tuple[float, float, float]], tuple[float, float, float] | None]:
    """The file's fix and the poses it sets: ``(fix, workpiece_poses, base_pose)``.

    ``workpiece_poses`` is ``{name: (x [m], y [m], yaw [rad])}`` in the world (the placed
    workpiece, or every workpiece the turntable carries to the chosen angle);
    ``base_pose`` is the LeKiwi base's (x [m], y [m], yaw [rad]) or None.

    Raises:
        NoFixError: the file allows no fix, or its fix is infeasible (the solver's reason).
    """
    from planner.placement import (
        BasePlacement,
        FixturePlacement,
        TurntableSolution,
        fix_for,  # cvxpy: only loaded when a fix is asked for
    )

    fix = fix_for(problem, robot)
    if fix is None:
        raise NoFixError(
            f"{problem.source}: the file allows no fix (no workpiece with a placement table, "
            "no turntable, no LeKiwi base)"
        )
    if not fix.feasible:
        raise NoFixError(
            f"{problem.source}: the {fix.kind} fix is infeasible: {fix.result.reason}", fix=fix
        )
    if fix.kind == "handover":
        raise NoFixError(
            f"{problem.source}: the fix is a hand-over by the helper arm, which moves both "
            "arms; plan both with planner.handover.plan_handover_motion",
            fix=fix,
        )
    r = fix.result
    if isinstance(r, FixturePlacement):
        return fix, {r.workpiece: tuple(r.pose)}, None
    if isinstance(r, TurntableSolution):
        tt = problem.scene.turntable
        poses = {}
        for name in tt.carries:
            w = problem.workpieces[name]
            poses[name] = tt.carry(w.x, w.y, math.radians(w.yaw_deg), r.angle_deg)
        return fix, poses, None
    if isinstance(r, BasePlacement):
        return fix, {}, tuple(r.pose)
    raise NoFixError(f"{problem.source}: unknown fix kind {fix.kind!r}", fix=fix)


def request_from_problem(
    problem: Problem,
    target: str | None = None,
    *,
    pre_grasp_distance: float = 0.02,
    retreat_distance: float | None = None,
    workpiece_poses: Mapping[str, tuple[float, float, float]] | None = None,
    base_pose: tuple[float, float, float] | None = None,
    fix: bool = False,
    robot: Robot | None = None,
    gripper: GripperPlan | None = None,
) -> TrajectoryRequest:
    """The trajectory request for one target of a problem (the first when not named).

    Args:
        problem: the problem file.
        target: the target's name.
        pre_grasp_distance: length of the straight approach [m].
        retreat_distance: length of the straight retreat [m], or None.
        workpiece_poses: ``{name: (x [m], y [m], yaw [rad])}`` for workpieces moved by a
            fix (placement, turntable); targets and obstacles in their frames follow.
        base_pose: (x [m], y [m], yaw [rad]) of a mobile base moved by a fix.
        fix: compute the file's fix (:func:`fix_poses`) and apply its poses; not together
            with ``workpiece_poses`` or ``base_pose``.
        robot: the problem's robot as loaded by :func:`~planner.problem.robot_for`, with
            changes such as measured joint limits (default: loaded here).
        gripper: opening, closed command and closing time (default :class:`GripperPlan`);
            its action is set to the target's.

    Raises:
        InputError: an unknown target or workpiece name; ``fix`` with explicit poses.
        NoFixError: ``fix`` and the file allows no fix, or its fix is infeasible.
        UnreachablePoseError: the exact IK cannot put the tool point on the target.
    """
    robot = robot if robot is not None else robot_for(problem)
    applied = None
    if fix:
        if workpiece_poses or base_pose is not None:
            raise InputError("give either fix or workpiece/base poses, not both")
        applied, workpiece_poses, base_pose = fix_poses(problem, robot)
    if base_pose is not None:
        robot = robot.with_base_pose(*base_pose)
    targets = resolve_targets(problem, robot, workpiece_poses=workpiece_poses)
    if target is None:
        chosen = targets[0]
    else:
        problem.target(target)  # one-line error naming the targets
        chosen = next(t for t in targets if t.name == target)
    aset = _approach_set(chosen)
    from planner.verdict import inside_scene

    where = inside_scene(problem, robot, chosen)
    if where is not None:  # (the 3 cm table top let the arm reach under a LeKiwi's table)
        raise UnreachablePoseError(
            f"target {chosen.name!r}: the tool point "
            f"({', '.join(f'{v:.3f}' for v in chosen.point)}) m lies inside {where}, where "
            "planner check calls it impossible",
            phase="goal",
            position_error_m=math.nan,
            axis_error_deg=math.nan,
        )
    ik = solve_ik(robot, chosen.point, aset, exact_position=True)
    if ik.status == "out_of_reach":
        raise UnreachablePoseError(
            f"target {chosen.name!r}: the tool point ({', '.join(f'{v:.3f}' for v in chosen.point)}) "
            f"m is out of reach ({ik.distance_to_reach_m * 1000:.1f} mm beyond the workspace)",
            phase="goal",
            position_error_m=ik.distance_to_reach_m,
            axis_error_deg=math.nan,
        )
    goal = None
    jaw = None
    axis = aset.nearest(np.asarray(ik.tool_axis))
    if aset.jaw is not None:
        jp = best_jaw_pose(robot, chosen.point, aset, 0.0, seeds=[ik.q], tie_rad=_GOAL_TIE_RAD)
        if jp is None:
            raise UnreachablePoseError(
                f"target {chosen.name!r}: no configuration puts the tool point on "
                f"({', '.join(f'{v:.3f}' for v in chosen.point)}) m with the jaw line",
                phase="goal",
                position_error_m=ik.position_error_m,
                axis_error_deg=math.nan,
            )
        goal = jp.q
        axis = aset.nearest(robot.fk_position_axis(goal)[1])
        jaw = aset.jaw_for(axis)
    task = GraspTask(
        chosen.point,
        axis,
        pre_grasp_distance=pre_grasp_distance,
        retreat_distance=retreat_distance,
        position_tolerance=chosen.tolerance_m,
        axis_tolerance_deg=chosen.tolerance_deg,
        roll_free=aset.roll_free,
        jaw=jaw,
    )
    scene = scene_from_problem(problem, robot, chosen.frame, workpiece_poses)
    grip = replace(gripper if gripper is not None else GripperPlan(), action=chosen.action)
    return TrajectoryRequest(problem, robot, scene, chosen, task, ik, applied, grip, goal)
