"""Trajectories with both arms: the helper brings the part to the hold, then the working
arm approaches the target.

Only one arm moves at a time, so each phase is planned with the project's one-arm planner
(mink in MuJoCo, :func:`planner.trajectory.plan_trajectory`) with the other arm frozen in
the scene: its collision geoms become obstacles (a capsule is covered by the cylinder
over its whole length, caps included; boxes stay boxes), and each phase is replayed as for
one arm (:func:`planner.trajectory.replay`: approach line, clearance >= 5 mm to the scene
and to the other arm, speeds within the servo limits). The whole timeline is then
replayed again in the two-arm model (:mod:`planner.handover.cell`), where MuJoCo measures
the distance between the two arms' own geoms at every sample.

The phases:

1. ``helper``: the helper, holding the part, goes from its start configuration to the
   hold (its last 20 mm straight along its tool axis); the working arm waits at its start.
2. ``working``: the working arm goes from its start to the pre-grasp point and straight
   into the target; the helper holds still.

Export (:func:`write_handover_motion`): one frame per 1/fps s with LeRobot's bimanual
names (``left_shoulder_pan.pos`` ... ``right_gripper.pos``, LeRobot degrees, gripper
0..100), as CSV, JSON or NPZ.
"""

from __future__ import annotations

import io
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from planner.errors import InputError
from planner.handover.cell import build_cell
from planner.handover.result import HandoverPlan
from planner.handover.setup import HandoverSetup, rpy_deg_of
from planner.io import atomic_write, check_output_file
from planner.model import Robot
from planner.trajectory import (
    GraspTask,
    Obstacle,
    ReplayReport,
    Scene,
    Trajectory,
    build_scene,
    plan_trajectory,
    replay,
    scene_from_problem,
    tabulate,
)
from planner.trajectory.plan import home_start

__all__ = ["HandoverMotion", "plan_handover_motion", "write_handover_motion"]

_LINE_M = 0.02
_HELPER_GRIPPER = 0.0  # closed on the part (LeRobot's 0..100)


@dataclass(frozen=True, eq=False)
class HandoverMotion:
    """Both arms' plan for one target.

    Attributes:
        target: the target the working arm goes to.
        helper_side, working_side: LeRobot prefixes.
        helper_joint_names, working_joint_names: LeRobot motor names.
        helper, working: the two phases' one-arm trajectories.
        helper_report, working_report: their replays.
        fps: frames per second of ``timestamp``/``helper_q``/``working_q``.
        timestamp: (K,) [s]; phase: (K,) "helper" or "working".
        helper_q, working_q: (K, 5) [rad]; helper_gripper, working_gripper: (K,) 0..100.
        arm_clearance_m: the smallest distance between the arms' geoms over the timeline
            (the two-arm model).
        passed: both replays pass and the arms stay ``min_arm_clearance_m`` apart.
        failures: what failed, one sentence each.
        plan_ms: wall-clock time of planning and validating.
    """

    target: str
    helper_side: str
    working_side: str
    helper_joint_names: tuple[str, ...]
    working_joint_names: tuple[str, ...]
    helper: Trajectory = field(repr=False)
    working: Trajectory = field(repr=False)
    helper_report: ReplayReport = field(repr=False)
    working_report: ReplayReport = field(repr=False)
    fps: float
    timestamp: np.ndarray = field(repr=False)
    phase: np.ndarray = field(repr=False)
    helper_q: np.ndarray = field(repr=False)
    working_q: np.ndarray = field(repr=False)
    helper_gripper: np.ndarray = field(repr=False)
    working_gripper: np.ndarray = field(repr=False)
    arm_clearance_m: float
    passed: bool
    failures: tuple[str, ...]
    plan_ms: float

    @property
    def columns(self) -> tuple[str, ...]:
        """``timestamp``, ``frame_index``, then LeRobot's bimanual action names, left arm
        first."""
        sides = {
            self.helper_side: (self.helper_joint_names, "helper"),
            self.working_side: (self.working_joint_names, "working"),
        }
        out = ["timestamp", "frame_index"]
        for side in ("left", "right"):
            names, _ = sides[side]
            out += [f"{side}_{n}.pos" for n in (*names, "gripper")]
        return tuple(out)

    def matrix(self) -> np.ndarray:
        """(K, len(columns)) the frames: joints in LeRobot degrees, grippers 0..100."""
        arms = {
            self.helper_side: np.column_stack([np.degrees(self.helper_q), self.helper_gripper]),
            self.working_side: np.column_stack([np.degrees(self.working_q), self.working_gripper]),
        }
        K = len(self.timestamp)
        return np.column_stack([self.timestamp, np.arange(K), arms["left"], arms["right"]])

    def to_dict(self) -> dict:
        def rep(r: ReplayReport) -> dict:
            return {
                "passed": bool(r.passed),
                "approach_max_lateral_deviation_mm": round(
                    1000 * r.approach_max_lateral_deviation_m, 4
                ),
                "min_clearance_mm": round(1000 * r.min_clearance_m, 4),
                "max_speed_ratio": round(float(r.max_speed_ratio), 4),
                "failures": list(r.failures),
            }

        return {
            "target": self.target,
            "passed": self.passed,
            "failures": list(self.failures),
            "duration_ms": round(1000 * float(self.timestamp[-1]), 2),
            "frames": len(self.timestamp),
            "fps": self.fps,
            "arm_clearance_mm": round(1000 * self.arm_clearance_m, 4),
            "helper_phase": rep(self.helper_report),
            "working_phase": rep(self.working_report),
            "plan_ms": round(self.plan_ms, 2),
        }


def _arm_obstacles(robot: Robot, q: np.ndarray, prefix: str, T_frame_base: np.ndarray):
    """The colliding geoms of an arm at ``q`` as obstacles in a frame (``T_frame_base``:
    the arm's base frame in it)."""
    model = robot.model
    data = mujoco.MjData(model)
    data.qpos[list(robot.chain.qpos_adr)] = q
    mujoco.mj_kinematics(model, data)
    T_base_world = np.linalg.inv(np.asarray(robot.T_world_base))
    out = []
    for g in range(model.ngeom):
        if not (model.geom_contype[g] or model.geom_conaffinity[g]):
            continue
        T = np.eye(4)
        T[:3, :3] = data.geom_xmat[g].reshape(3, 3)
        T[:3, 3] = data.geom_xpos[g]
        T = T_frame_base @ T_base_world @ T
        rpy = tuple(math.radians(a) for a in rpy_deg_of(T[:3, :3]))
        size = model.geom_size[g]
        gtype = int(model.geom_type[g])
        name = prefix + (model.geom(g).name or f"geom{g}")
        if gtype in (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER)):
            cap = 2 * float(size[0]) if gtype == int(mujoco.mjtGeom.mjGEOM_CAPSULE) else 0.0
            out.append(
                Obstacle.cylinder(name, float(size[0]), 2 * float(size[1]) + cap, T[:3, 3], rpy)
            )
        elif gtype == int(mujoco.mjtGeom.mjGEOM_BOX):
            out.append(Obstacle.box(name, 2 * np.asarray(size[:3]), T[:3, 3], rpy))
        else:
            r = float(model.geom_rbound[g])
            out.append(Obstacle.box(name, (2 * r, 2 * r, 2 * r), T[:3, 3], rpy))
    return out


def _moved(objects, T: np.ndarray, skip: set[str]):
    """Scene objects (working arm's base frame) in another frame ``T`` (frame <- working
    base), without those named in ``skip``."""
    out = []
    for o in objects:
        if o.name in skip:
            continue
        P = T @ o.T_base_obstacle
        rpy = tuple(math.radians(a) for a in rpy_deg_of(P[:3, :3]))
        out.append(Obstacle(o.name, o.shape, o.size, tuple(P[:3, 3]), rpy, o.role))
    return out


def plan_handover_motion(
    setup: HandoverSetup,
    plan: HandoverPlan,
    target: str | None = None,
    fps: float = 30.0,
    min_arm_clearance_m: float = 0.005,
) -> HandoverMotion:
    """Plan and validate both arms' motion for one target of a feasible hand-over.

    Args:
        setup: the problem.
        plan: its hand-over (:func:`planner.handover.plan_handover`).
        target: the target's name (default: the first on the held part).
        fps: export frames per second.
        min_arm_clearance_m: the distance the two arms must keep [m].

    Raises:
        InputError: the plan is infeasible, or the target is unknown or not on the part.
        ObstacleError, UnreachablePoseError, NoProgressError: as the one-arm planner.
    """
    t0 = time.perf_counter()
    if not plan.feasible or plan.q_helper is None or plan.T_world_part is None:
        raise InputError(f"no hand-over to plan a motion for: {plan.reason}")
    moved = [t for t in plan.targets if t.moved and t.q is not None]
    names = [t.name for t in moved]
    if target is None:
        row = moved[0]
    elif target in names:
        row = moved[names.index(target)]
    else:
        raise InputError(
            f"target {target!r} is not a target on the held part; those are: {', '.join(names)}"
        )
    problem = setup.problem
    held_names = {o.name for o in problem.scene.obstacles if o.frame == setup.workpiece}
    base_objects = scene_from_problem(problem, setup.working).obstacles
    q_w_start = home_start(  # not moved into the limits: a jump the plan never checked
        setup.working.lower,
        setup.working.upper,
        setup.working.joint_names,
        "the working arm starts at home; give it limits that hold 0",
    )

    # phase 1: the helper, the working arm frozen at its start
    T_h_w = np.linalg.inv(setup.T_world_helper)
    h_objects = _moved(base_objects, T_h_w, held_names)
    h_objects += _arm_obstacles(setup.working, q_w_start, setup.working_side + "_", T_h_w)
    sm_h = build_scene(setup.helper, Scene(table=None, obstacles=tuple(h_objects)))
    T_tool = setup.helper.fk(plan.q_helper)
    task_h = GraspTask(T_tool[:3, 3], T_tool[:3, 2], _LINE_M, roll_free=False)
    traj_h = plan_trajectory(sm_h, task_h, q_start=plan.q_helper_start, q_goal=plan.q_helper)
    rep_h = replay(sm_h, traj_h)

    # phase 2: the working arm, the helper frozen at the hold with the part
    resolved = {t.name: t for t in setup.resolve(plan.T_world_part)}[row.name]
    w_objects = _moved(base_objects, np.eye(4), held_names)
    for o in problem.scene.obstacles:
        if o.frame != setup.workpiece:
            continue
        P = plan.T_world_part @ o.T_frame_obstacle()
        rpy = tuple(math.radians(a) for a in rpy_deg_of(P[:3, :3]))
        size = tuple(o.size) if o.shape == "box" else (o.radius, o.length)
        w_objects.append(Obstacle(o.name, o.shape, size, tuple(P[:3, 3]), rpy, "workpiece"))
    w_objects += _arm_obstacles(
        setup.helper, plan.q_helper, setup.helper_side + "_", setup.T_world_helper
    )
    sm_w = build_scene(setup.working, Scene(table=None, obstacles=tuple(w_objects)))
    T_goal = setup.working.fk(row.q)
    task_w = GraspTask(
        resolved.point,
        T_goal[:3, 2],
        _LINE_M,
        axis_tolerance_deg=max(1.0, min(resolved.tolerance_deg, 5.0)),
        position_tolerance=resolved.tolerance_mm / 1000.0,
        roll_free=resolved.approach.jaw is None,
    )
    traj_w = plan_trajectory(sm_w, task_w, q_start=q_w_start, q_goal=row.q)
    rep_w = replay(sm_w, traj_w)

    tab_h = tabulate(sm_h, traj_h, fps)
    tab_w = tabulate(sm_w, traj_w, fps)
    K1, K2 = len(tab_h.timestamp), len(tab_w.timestamp)
    timestamp = np.arange(K1 + K2) / float(fps)
    helper_q = np.vstack([tab_h.q, np.repeat(plan.q_helper[None], K2, axis=0)])
    working_q = np.vstack([np.repeat(q_w_start[None], K1, axis=0), tab_w.q])
    helper_gripper = np.full(K1 + K2, _HELPER_GRIPPER)
    working_gripper = np.concatenate([np.full(K1, tab_w.gripper[0]), tab_w.gripper])
    phase = np.array(["helper"] * K1 + ["working"] * K2)

    # the whole timeline in the two-arm model: the arms' own geoms
    cell = build_cell(setup)
    clear = float(cell.clearances(working_q, helper_q).min())
    failures = [f"helper phase: {f}" for f in rep_h.failures]
    failures += [f"working phase: {f}" for f in rep_w.failures]
    if clear < min_arm_clearance_m:
        failures.append(
            f"the arms come {1000 * clear:.1f} mm close, less than "
            f"{1000 * min_arm_clearance_m:.0f} mm"
        )
    return HandoverMotion(
        target=row.name,
        helper_side=setup.helper_side,
        working_side=setup.working_side,
        helper_joint_names=setup.helper.joint_names,
        working_joint_names=setup.working.joint_names,
        helper=traj_h,
        working=traj_w,
        helper_report=rep_h,
        working_report=rep_w,
        fps=float(fps),
        timestamp=timestamp,
        phase=phase,
        helper_q=helper_q,
        working_q=working_q,
        helper_gripper=helper_gripper,
        working_gripper=working_gripper,
        arm_clearance_m=float(clear),
        passed=not failures,
        failures=tuple(failures),
        plan_ms=1000 * (time.perf_counter() - t0),
    )


_UNITS = "timestamp s; arm joints LeRobot degrees; grippers 0..100"
"""The units of the written columns (:meth:`HandoverMotion.matrix`)."""


def write_handover_motion(motion: HandoverMotion, path, force: bool | None = None) -> Path:
    """Write the frames to ``path``: ``.csv`` (a header row of :attr:`HandoverMotion.columns`
    and ``phase``), ``.json`` (columns, units, fps, frames, phases, the replay figures) or
    ``.npz`` (one array per column, plus ``phase``, ``columns``, ``fps`` and ``units``)."""
    p = check_output_file(path, (".csv", ".json", ".npz"), "trajectory", force)
    M = motion.matrix()
    cols = list(motion.columns)
    suffix = p.suffix.lower()
    if suffix == ".csv":
        buf = io.StringIO()
        buf.write(",".join([*cols, "phase"]) + "\n")
        for row, ph in zip(M, motion.phase, strict=True):
            vals = [f"{row[0]:.6f}", str(int(row[1]))] + [f"{v:.6f}" for v in row[2:]]
            buf.write(",".join([*vals, str(ph)]) + "\n")
        payload = buf.getvalue().encode()
    elif suffix == ".json":
        doc = {
            "format": "fiveaxis-planner hand-over trajectory",
            "version": 1,
            "robot_type": "bi_so_follower",
            "fps": motion.fps,
            "units": _UNITS,
            "columns": cols,
            "frames": [[round(float(v), 6) for v in row] for row in M],
            "phase": motion.phase.tolist(),
            "validation": motion.to_dict(),
        }
        payload = (json.dumps(doc, indent=1, allow_nan=False) + "\n").encode()
    else:
        buf = io.BytesIO()
        arrays = {c.replace(".", "_"): M[:, i] for i, c in enumerate(cols)}
        arrays["phase"] = motion.phase.astype(str)
        # what the trajectory's .npz says of itself too (a reader had to guess degrees)
        arrays["columns"] = np.array(cols)
        arrays["fps"] = np.array(motion.fps)
        arrays["units"] = np.array(_UNITS)
        np.savez(buf, **arrays)
        payload = buf.getvalue()
    return atomic_write(p, payload, force, "trajectory")
