"""Both arms in one MuJoCo model: the hand-over cell, and its exact clearances.

The working arm and the helper are attached to one world with their LeRobot bimanual
prefixes (``right_shoulder_pan`` ...), the helper at its base pose; the table top and the
scene's obstacles (those not on the held part) are added as geoms. Distances are MuJoCo's
own (``mj_geomDistance``) between the arms' collision geoms, so they check the spheres the
optimiser used.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from planner.handover.setup import HandoverSetup
from planner.model import Robot, robot_spec

__all__ = ["HandoverCell", "build_cell"]


@dataclass(frozen=True, eq=False)
class HandoverCell:
    """The two-arm model.

    Attributes:
        model: the compiled MuJoCo model.
        working_qpos, helper_qpos: (5,) qpos addresses of each arm's chain joints.
        prefixes: (working, helper) name prefixes, "right_" / "left_".
        arm_pairs: (working geom, helper geom) pairs of colliding geoms, the two bases'
            pair left out (neither moves).
        scene_pairs: (arm geom, scene geom) pairs: every moving geom of either arm with
            the table and the obstacles.
        base_distance_m: the distance between the two bases' geoms.
    """

    model: mujoco.MjModel = field(repr=False)
    working_qpos: tuple[int, ...]
    helper_qpos: tuple[int, ...]
    prefixes: tuple[str, str]
    arm_pairs: tuple[tuple[int, int], ...] = field(repr=False)
    scene_pairs: tuple[tuple[int, int], ...] = field(repr=False)
    base_distance_m: float = 0.0

    def data(self, q_working: np.ndarray, q_helper: np.ndarray) -> mujoco.MjData:
        d = mujoco.MjData(self.model)
        d.qpos[list(self.working_qpos)] = q_working
        d.qpos[list(self.helper_qpos)] = q_helper
        mujoco.mj_kinematics(self.model, d)
        return d

    def clearance(
        self, q_working: np.ndarray, q_helper: np.ndarray, distmax: float = 0.5
    ) -> tuple[float, str, str]:
        """(smallest distance [m] between the arms (negative: overlap), working geom name,
        helper geom name) for one configuration of each."""
        d = self.data(q_working, q_helper)
        dist, a, b = self._closest(d, distmax, np.empty(6))
        if a < 0:
            return (np.inf, "", "")
        return (dist, self.model.geom(a).name, self.model.geom(b).name)

    def clearances(
        self, q_working: np.ndarray, q_helper: np.ndarray, distmax: float = 0.5
    ) -> np.ndarray:
        """(K,) the smallest distance [m] between the arms, as :meth:`clearance`, for K
        configurations of each (q_working, q_helper: (K, 5) [rad]), in one ``MjData``.

        The same minimum with fewer distance calls: a pair's geoms are at least their
        centres' distance less both bounding radii apart, so pairs are measured nearest
        bound first and the rest skipped once that bound reaches the smallest distance
        measured."""
        Qw = np.asarray(q_working, dtype=float).reshape(-1, 5)
        Qh = np.asarray(q_helper, dtype=float).reshape(-1, 5)
        model = self.model
        d = mujoco.MjData(model)
        fromto = np.empty(6)
        out = np.full(len(Qw), np.inf)
        A = np.array([a for a, _ in self.arm_pairs], dtype=int)
        B = np.array([b for _, b in self.arm_pairs], dtype=int)
        rb = np.asarray(model.geom_rbound)[A] + np.asarray(model.geom_rbound)[B]
        unbounded = (np.asarray(model.geom_rbound)[A] <= 0) | (
            np.asarray(model.geom_rbound)[B] <= 0
        )
        wq, hq = list(self.working_qpos), list(self.helper_qpos)
        for k in range(len(Qw)):
            d.qpos[wq] = Qw[k]
            d.qpos[hq] = Qh[k]
            mujoco.mj_kinematics(model, d)
            lb = np.linalg.norm(d.geom_xpos[A] - d.geom_xpos[B], axis=1) - rb
            lb[unbounded] = -np.inf
            best = np.inf
            for i in np.argsort(lb, kind="stable"):
                if lb[i] >= best:
                    break
                best = min(best, mujoco.mj_geomDistance(model, d, A[i], B[i], distmax, fromto))
            out[k] = best
        return out

    def _closest(self, d: mujoco.MjData, distmax: float, fromto: np.ndarray):
        best, ga, gb = np.inf, -1, -1
        for a, b in self.arm_pairs:
            dist = mujoco.mj_geomDistance(self.model, d, a, b, distmax, fromto)
            if dist < best:
                best, ga, gb = float(dist), a, b
        return best, ga, gb

    def scene_clearance(self, q_working: np.ndarray, q_helper: np.ndarray) -> tuple[float, str]:
        """(smallest distance [m] from a moving geom of either arm to the table or an
        obstacle, the arm geom's name)."""
        d = self.data(q_working, q_helper)
        fromto = np.empty(6)
        best = (np.inf, "")
        for a, b in self.scene_pairs:
            dist = mujoco.mj_geomDistance(self.model, d, a, b, 0.5, fromto)
            if dist < best[0]:
                best = (float(dist), self.model.geom(a).name)
        return best


def _attach(spec: mujoco.MjSpec, robot: Robot, prefix: str, T: np.ndarray) -> None:
    child = robot_spec(robot)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.asarray(T[:3, :3], dtype=float).reshape(-1))
    frame = spec.worldbody.add_frame(pos=np.asarray(T[:3, 3], dtype=float), quat=quat)
    frame.attach_body(child.body(robot.base_frame), prefix, "")


def _arm_geoms(model: mujoco.MjModel, prefix: str, robot: Robot) -> tuple[list[int], list[int]]:
    """(all colliding geoms, the moving ones) of one attached arm."""
    first = int(model.joint(prefix + robot.joint_names[0]).bodyid[0])
    moving_bodies = {first}
    for b in range(first + 1, model.nbody):
        if int(model.body_parentid[b]) in moving_bodies:
            moving_bodies.add(b)
    base = model.body(prefix + robot.base_frame).id
    tree = {base}
    for b in range(base + 1, model.nbody):
        if int(model.body_parentid[b]) in tree:
            tree.add(b)
    geoms = [
        g
        for g in range(model.ngeom)
        if int(model.geom_bodyid[g]) in tree
        and (model.geom_contype[g] or model.geom_conaffinity[g])
    ]
    return geoms, [g for g in geoms if int(model.geom_bodyid[g]) in moving_bodies]


def build_cell(setup: HandoverSetup) -> HandoverCell:
    """The two-arm model of a hand-over problem."""
    spec = mujoco.MjSpec()
    pw, ph = setup.working_side + "_", setup.helper_side + "_"
    _attach(spec, setup.working, pw, np.asarray(setup.working.T_world_base))
    _attach(spec, setup.helper, ph, np.asarray(setup.working.T_world_base) @ setup.T_world_helper)
    problem = setup.problem
    top = setup.table_height
    spec.worldbody.add_geom(
        name="scene/table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[2.0, 2.0, 0.015],
        pos=[0.0, 0.0, top - 0.015],
        rgba=[0.72, 0.58, 0.42, 1.0],
    )
    for o in problem.scene.obstacles:
        if o.frame == setup.workpiece:
            continue  # on the held part, which both grippers touch
        if o.frame in ("world", "base"):
            T = o.T_frame_obstacle()
        else:
            T = problem.T_world_workpiece(o.frame) @ o.T_frame_obstacle()
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, T[:3, :3].reshape(-1))
        if o.shape == "box" and o.size is not None:
            gtype, size = mujoco.mjtGeom.mjGEOM_BOX, [s / 2 for s in o.size]
        else:
            gtype = mujoco.mjtGeom.mjGEOM_CYLINDER
            size = [float(o.radius or 0.0), float(o.length or 0.0) / 2, 0.0]
        spec.worldbody.add_geom(
            name="scene/" + o.name,
            type=gtype,
            size=size,
            pos=T[:3, 3],
            quat=quat,
            rgba=[0.85, 0.25, 0.2, 0.8],
        )
    model = spec.compile()
    wq = tuple(int(model.joint(pw + n).qposadr[0]) for n in setup.working.joint_names)
    hq = tuple(int(model.joint(ph + n).qposadr[0]) for n in setup.helper.joint_names)
    w_all, w_moving = _arm_geoms(model, pw, setup.working)
    h_all, h_moving = _arm_geoms(model, ph, setup.helper)
    pairs = tuple((a, b) for a in w_all for b in h_all if a in w_moving or b in h_moving)
    scene = [g for g in range(model.ngeom) if model.geom(g).name.startswith("scene/")]
    scene_pairs = tuple((a, s) for a in (*w_moving, *h_moving) for s in scene)
    cell = HandoverCell(model, wq, hq, (pw, ph), pairs, scene_pairs)
    d = cell.data(np.zeros(5), setup.q_start)
    fromto = np.empty(6)
    base = min(
        (
            mujoco.mj_geomDistance(model, d, a, b, 1.0, fromto)
            for a in w_all
            if a not in w_moving
            for b in h_all
            if b not in h_moving
        ),
        default=np.inf,
    )
    object.__setattr__(cell, "base_distance_m", float(base))
    return cell
