"""Scene assembly: the robot's model and a :class:`~planner.trajectory.scene.Scene` in one
MuJoCo model, built with :class:`mujoco.MjSpec`, and the collision pairs that count.

The robot's description is read again from its source (the built-in MJCF or the user's
file, meshes stripped and its conventions applied as :func:`planner.model.load_robot` does:
:func:`planner.model.robot_spec`) so that the scene model is a fresh spec; then

- joints outside the five-joint chain (the gripper, LeKiwi's wheels) are removed, so the
  scene model's ``qpos`` is the chain's ``q`` (5,) [rad] and mink has five variables;
- the chain joints get the robot's limits (``robot.lower``/``robot.upper``, which may be a
  user's measured travel), so mink's ConfigurationLimit enforces those;
- a mobile base is put at the robot's base pose, and the scene objects are placed in the
  world through ``T_world_base`` (they are given in the robot base frame).

Collision pairs (geom id pairs, used both by mink's CollisionAvoidanceLimit and by the
replay):

- scene pairs: every moving arm geom (bodies from the first chain joint on) with every scene
  object, except gripper geoms (bodies from the wrist_roll joint on) with a workpiece part;
- contact pairs: those gripper geoms with the workpiece parts (the obstacles of the
  workpiece being grasped). The gripper may touch its workpiece only where it is meant to:
  in the :data:`CONTACT_PHASES` (the goal configuration, the straight approach into it, the
  dwell there and the straight retreat out of it). Everywhere else (the start, the transfer
  to the pre-grasp configuration, the pre-grasp configuration itself) they count exactly as
  scene pairs do, with the same clearance;
- self pairs: arm geoms with other robot geoms, except geoms on the same rigid body, on
  adjacent bodies (parent and child, which touch at the joint by construction), and pairs
  already within 2 mm of each other at the model's zero pose (overlaps of the simplified
  capsules, not collisions).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import mujoco
import numpy as np

from planner.model import Robot, robot_spec
from planner.trajectory.scene import Obstacle, Scene

__all__ = ["CONTACT_PHASES", "SceneModel", "build_scene", "SELF_PAIR_HOME_MARGIN_M"]

SELF_PAIR_HOME_MARGIN_M = 0.002
"""Robot geom pairs closer than this [m] at the zero pose are not self-collision pairs."""

CONTACT_PHASES = frozenset({"goal", "approach", "dwell", "retreat"})
"""The phases in which the gripper may touch its workpiece (:attr:`SceneModel.contact_pairs`
do not count): the goal configuration, the straight approach into it, the dwell at it and
the straight retreat out of it. Not the start, not the transfer to the pre-grasp
configuration, not the pre-grasp configuration (where the transfer ends)."""

_COLOURS = {
    "table": (0.72, 0.58, 0.42, 1.0),
    "obstacle": (0.85, 0.25, 0.2, 0.8),
    "workpiece": (0.2, 0.45, 0.85, 0.9),
}
_SCENE_PREFIX = "scene/"


@dataclass(frozen=True, eq=False)
class SceneModel:
    """The robot and its scene compiled into one MuJoCo model.

    Attributes:
        robot: the robot it was built from.
        scene: the scene description.
        model: compiled MuJoCo model; ``qpos`` is the chain's q (5,) [rad] at ``qpos_adr``.
        qpos_adr: (5,) addresses of the chain joints in ``model.qpos``.
        tool_frame: name of the tool site (or body) and ``tool_frame_type`` its kind
            ("site" or "body"), as mink names frames.
        T_world_base: (4, 4) pose of the robot base frame in the model's world.
        arm_geoms: ids of the moving arm's collision geoms.
        gripper_geoms: the subset of ``arm_geoms`` allowed to touch a workpiece in the
            :data:`CONTACT_PHASES`.
        object_geoms: scene object name -> geom id.
        scene_pairs: (arm geom id, scene geom id) pairs whose clearance always counts.
        contact_pairs: (gripper geom id, workpiece part geom id) pairs whose clearance
            counts outside the :data:`CONTACT_PHASES` (:meth:`counted_scene_pairs`).
        self_pairs: (geom id, geom id) pairs of robot geoms whose clearance counts.
        base_dofs: a mobile base's three joints (``base_x``, ``base_y`` slides along
            the landed base's own x and y, ``base_yaw`` about its vertical; zero at the
            landing pose): their DOF indices, which the planner holds still (empty for a
            fixed arm).
    """

    robot: Robot
    scene: Scene
    model: mujoco.MjModel = field(repr=False)
    qpos_adr: tuple[int, ...]
    tool_frame: str
    tool_frame_type: str
    T_world_base: np.ndarray = field(repr=False)
    arm_geoms: tuple[int, ...]
    gripper_geoms: tuple[int, ...]
    object_geoms: dict[str, int] = field(repr=False)
    scene_pairs: tuple[tuple[int, int], ...] = field(repr=False)
    self_pairs: tuple[tuple[int, int], ...] = field(repr=False)
    base_dofs: tuple[int, ...] = ()
    contact_pairs: tuple[tuple[int, int], ...] = field(default=(), repr=False)

    def counted_scene_pairs(self, phase: str) -> tuple[tuple[int, int], ...]:
        """The arm-vs-scene pairs whose clearance counts in ``phase``: the scene pairs, and
        the contact pairs unless the phase is one of the :data:`CONTACT_PHASES`."""
        if phase in CONTACT_PHASES:
            return self.scene_pairs
        return self.scene_pairs + self.contact_pairs

    def is_workpiece(self, name: str) -> bool:
        """True for a scene object that is a part of the workpiece being grasped."""
        return any(o.name == name and o.role == "workpiece" for o in self.scene.obstacles)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.robot.joint_names

    @property
    def lower(self) -> np.ndarray:
        return self.robot.lower

    @property
    def upper(self) -> np.ndarray:
        return self.robot.upper

    def geom_label(self, geom_id: int) -> str:
        """Scene object name for scene geoms, the model's geom name for robot geoms."""
        name = self.model.geom(int(geom_id)).name
        if name.startswith(_SCENE_PREFIX):
            return name[len(_SCENE_PREFIX) :]
        return name or f"geom {int(geom_id)}"

    def is_scene_geom(self, geom_id: int) -> bool:
        return self.model.geom(int(geom_id)).name.startswith(_SCENE_PREFIX)

    def qpos(self, q: np.ndarray) -> np.ndarray:
        """The model's qpos for a chain configuration q (5,) [rad]."""
        out = self.model.qpos0.copy()
        out[list(self.qpos_adr)] = q
        return out

    def distances(
        self, data: mujoco.MjData, pairs: tuple[tuple[int, int], ...], distmax: float = 1.0
    ) -> np.ndarray:
        """(len(pairs),) signed distances [m] between geom pairs (negative: overlap), capped
        at ``distmax``, from a data whose kinematics are computed."""
        fromto = np.empty(6)
        return np.array(
            [mujoco.mj_geomDistance(self.model, data, a, b, distmax, fromto) for a, b in pairs],
            dtype=float,
        )

    def tool_pose(self, data: mujoco.MjData) -> np.ndarray:
        """(4, 4) ``T_base_tool`` from a data whose kinematics are computed."""
        if self.tool_frame_type == "site":
            sid = self.model.site(self.tool_frame).id
            p, R = data.site_xpos[sid], data.site_xmat[sid]
        else:
            bid = self.model.body(self.tool_frame).id
            p, R = data.xpos[bid], data.xmat[bid]
        T_world_tool = np.eye(4)
        T_world_tool[:3, :3] = R.reshape(3, 3)
        T_world_tool[:3, 3] = p
        return _inverse(self.T_world_base) @ T_world_tool


def _inverse(T: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def _robot_spec(robot: Robot) -> mujoco.MjSpec:
    """A fresh spec of the robot's description, as load_robot compiled it."""
    return robot_spec(robot)


def _add_object(spec: mujoco.MjSpec, obj: Obstacle, T_world_base: np.ndarray) -> None:
    T = T_world_base @ obj.T_base_obstacle
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, T[:3, :3].reshape(-1))
    if obj.shape == "box":
        gtype, size = mujoco.mjtGeom.mjGEOM_BOX, [s / 2 for s in obj.size]
    else:
        gtype, size = mujoco.mjtGeom.mjGEOM_CYLINDER, [obj.size[0], obj.size[1] / 2, 0.0]
    colour = _COLOURS["table"] if obj.name == "table" else _COLOURS[obj.role]
    spec.worldbody.add_geom(
        name=_SCENE_PREFIX + obj.name,
        type=gtype,
        size=size,
        pos=T[:3, 3],
        quat=quat,
        rgba=colour,
        contype=1,
        conaffinity=1,
    )


def _subtree(model: mujoco.MjModel, root: int) -> set[int]:
    bodies = {root}
    for b in range(root + 1, model.nbody):
        if int(model.body_parentid[b]) in bodies:
            bodies.add(b)
    return bodies


def _adjacent_or_same(model: mujoco.MjModel, g1: int, g2: int) -> bool:
    """mink's rule: geoms on one rigid body (weld) or on a parent-child pair of welds."""
    w1 = int(model.body_weldid[model.geom_bodyid[g1]])
    w2 = int(model.body_weldid[model.geom_bodyid[g2]])
    if w1 == w2:
        return True
    p1 = int(model.body_weldid[model.body_parentid[w1]])
    p2 = int(model.body_weldid[model.body_parentid[w2]])
    return p1 == w2 or p2 == w1


def build_scene(robot: Robot, scene: Scene | None = None) -> SceneModel:
    """Assemble the robot and the scene into one MuJoCo model.

    Args:
        robot: a loaded robot (built-in or a user's file; limits and base pose as loaded).
        scene: table and obstacles in the robot base frame; ``Scene()`` (a default table
            whose top is at the base frame's z = 0) when None.

    Returns:
        The compiled :class:`SceneModel` with its collision pairs.
    """
    scene = Scene() if scene is None else scene
    spec = _robot_spec(robot)
    chain_joints = set(robot.joint_names)
    for joint in list(spec.joints):
        if joint.name not in chain_joints:
            spec.delete(joint)
    unit = 180.0 / np.pi if spec.compiler.degree else 1.0  # an MJCF's default is degrees
    for name, lo, hi in zip(robot.joint_names, robot.lower, robot.upper, strict=True):
        joint = spec.joint(name)
        joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        joint.range = [float(lo) * unit, float(hi) * unit]
    if robot.base_pose is not None:
        x, y, yaw = robot.base_pose
        base = spec.body("lekiwi_base")
        base.pos = [x, y, 0.0]
        base.quat = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        for jname, jtype, axis in BASE_JOINTS:
            base.add_joint(name=jname, type=jtype, axis=axis)
    T_world_base = np.array(robot.T_world_base)
    for obj in scene.objects():
        _add_object(spec, obj, T_world_base)
    model = spec.compile()

    qpos_adr = tuple(int(model.joint(n).qposadr[0]) for n in robot.joint_names)
    tool = robot.tool_frame
    tool_type = "site" if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, tool) >= 0 else "body"

    first_body = int(model.joint(robot.joint_names[0]).bodyid[0])
    last_body = int(model.joint(robot.joint_names[-1]).bodyid[0])
    arm_bodies, gripper_bodies = _subtree(model, first_body), _subtree(model, last_body)

    def collides(g: int) -> bool:
        return bool(model.geom_contype[g] or model.geom_conaffinity[g])

    object_geoms = {
        model.geom(g).name[len(_SCENE_PREFIX) :]: g
        for g in range(model.ngeom)
        if model.geom(g).name.startswith(_SCENE_PREFIX)
    }
    scene_ids = set(object_geoms.values())
    robot_geoms = [g for g in range(model.ngeom) if g not in scene_ids and collides(g)]
    arm = tuple(g for g in robot_geoms if int(model.geom_bodyid[g]) in arm_bodies)
    gripper = tuple(g for g in arm if int(model.geom_bodyid[g]) in gripper_bodies)
    workpieces = {object_geoms[o.name] for o in scene.obstacles if o.role == "workpiece"}

    scene_pairs = tuple(
        (a, s) for a in arm for s in object_geoms.values() if not (a in gripper and s in workpieces)
    )
    contact_pairs = tuple((a, s) for a in gripper for s in object_geoms.values() if s in workpieces)

    data = mujoco.MjData(model)
    data.qpos[list(qpos_adr)] = np.clip(0.0, robot.lower, robot.upper)
    mujoco.mj_kinematics(model, data)
    fromto = np.empty(6)
    self_pairs = []
    for g1, g2 in itertools.combinations(robot_geoms, 2):
        if g1 not in arm and g2 not in arm:
            continue
        if _adjacent_or_same(model, g1, g2):
            continue
        d = mujoco.mj_geomDistance(model, data, g1, g2, 1.0, fromto)
        if d > SELF_PAIR_HOME_MARGIN_M:
            self_pairs.append((g1, g2))

    return SceneModel(
        robot=robot,
        scene=scene,
        model=model,
        qpos_adr=qpos_adr,
        tool_frame=tool,
        tool_frame_type=tool_type,
        T_world_base=_body_pose(model, data, robot.base_frame),
        arm_geoms=arm,
        gripper_geoms=gripper,
        object_geoms=object_geoms,
        scene_pairs=scene_pairs,
        self_pairs=tuple(self_pairs),
        contact_pairs=contact_pairs,
        base_dofs=tuple(
            int(model.joint(j).dofadr[0]) for j, *_ in BASE_JOINTS if robot.base_pose is not None
        ),
    )


BASE_JOINTS = (
    ("base_x", mujoco.mjtJoint.mjJNT_SLIDE, [1.0, 0.0, 0.0]),
    ("base_y", mujoco.mjtJoint.mjJNT_SLIDE, [0.0, 1.0, 0.0]),
    ("base_yaw", mujoco.mjtJoint.mjJNT_HINGE, [0.0, 0.0, 1.0]),
)
"""A mobile base's joints in the scene model: (name, type, axis in the base's frame)."""


def _body_pose(model: mujoco.MjModel, data: mujoco.MjData, body: str) -> np.ndarray:
    bid = model.body(body).id
    T = np.eye(4)
    T[:3, :3] = data.xmat[bid].reshape(3, 3)
    T[:3, 3] = data.xpos[bid]
    T.setflags(write=False)
    return T
