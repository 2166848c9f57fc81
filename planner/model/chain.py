"""The serial kinematic chain of a five-joint arm, extracted from a compiled MuJoCo model.

MuJoCo's compiler is the one parser of robot descriptions; this module reads its model
constants (body poses, joint anchors and axes) into a small chain that the numpy, CasADi and
analytic code share:

    T_base_tool(q) = A[0] Rz(q0) A[1] Rz(q1) A[2] Rz(q2) A[3] Rz(q3) A[4] Rz(q4) A[5]

Every joint axis is turned onto the local z axis when the chain is built, so each joint is a
plain rotation about z through the origin of its frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from planner.errors import TopologyError

__all__ = ["KinematicChain", "extract_chain", "JOINT_ROLES"]

JOINT_ROLES = ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll")
"""The role of each chain joint, in LeRobot's motor order."""


def _pose(pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat, dtype=float))
    T[:3, :3] = R.reshape(3, 3)
    T[:3, 3] = pos
    return T


def _translation(p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    T = np.eye(4)
    quat = np.empty(4)
    mujoco.mju_axisAngle2Quat(quat, np.asarray(axis, dtype=float), float(angle))
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, quat)
    T[:3, :3] = R.reshape(3, 3)
    return T


def _align_z(axis: np.ndarray) -> np.ndarray:
    """A rotation (4x4) whose z column is ``axis`` (unit)."""
    z = axis / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = helper - z * (helper @ z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    return T


@dataclass(frozen=True, eq=False)
class KinematicChain:
    """Five revolute joints between a base frame and a tool frame.

    Attributes:
        A: (6, 4, 4) fixed transforms; ``A[0]`` is the first joint frame in the base frame,
            ``A[i]`` the joint-i frame in the joint-(i-1) frame, ``A[5]`` the tool frame in
            the last joint frame. Each joint turns about the z axis of its own frame.
        joint_names: the model's names of the five joints, base to tool.
        qpos_adr: (5,) addresses of the joints in the MuJoCo model's qpos.
        base_body: name of the body whose frame is the base frame.
        tool_frame: name of the site or body whose frame is the tool frame.
    """

    A: np.ndarray
    joint_names: tuple[str, ...]
    qpos_adr: tuple[int, ...]
    base_body: str
    tool_frame: str

    def __post_init__(self) -> None:
        A = np.array(self.A, dtype=float)
        if A.shape != (6, 4, 4):
            raise ValueError(f"A must have shape (6, 4, 4), got {A.shape}")
        A.setflags(write=False)
        object.__setattr__(self, "A", A)


def _tool_offset(model: mujoco.MjModel, tool_frame: str) -> tuple[int, np.ndarray]:
    """(body id, T_body_tool) for a site or body name."""
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, tool_frame)
    if sid >= 0:
        return int(model.site_bodyid[sid]), _pose(model.site_pos[sid], model.site_quat[sid])
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, tool_frame)
    if bid >= 0:
        return bid, np.eye(4)
    raise KeyError(tool_frame)


def extract_chain(model: mujoco.MjModel, tool_frame: str, base_body: str) -> KinematicChain:
    """Read the chain from ``base_body`` to ``tool_frame`` out of a compiled model.

    Raises:
        TopologyError: the path holds something other than exactly five hinge joints, or the
            base body is not an ancestor of the tool frame.
        KeyError: the tool frame or base body name is not in the model (callers turn this
            into UnknownFrame with the list of names).
    """
    if not isinstance(model, mujoco.MjModel):  # mj_name2id's TypeError named its overloads
        from planner.errors import InputError

        raise InputError(
            f"extract_chain reads a compiled mujoco.MjModel, got the {type(model).__name__} "
            f"{model!r:.60} (for a robot by name or file: planner.load_robot)"
        )
    tool_body, T_body_tool = _tool_offset(model, tool_frame)
    base_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, base_body)
    if base_id < 0:
        raise KeyError(base_body)

    path = []
    b = tool_body
    while b != base_id:
        if b == 0:
            raise TopologyError(
                f"base body {base_body!r} is not an ancestor of the tool frame {tool_frame!r}"
            )
        path.append(b)
        b = int(model.body_parentid[b])
    path.reverse()

    # Walk base -> tool, accumulating fixed transforms between joint frames.
    segments: list[np.ndarray] = []
    names: list[str] = []
    adrs: list[int] = []
    acc = np.eye(4)
    for body in path:
        acc = acc @ _pose(model.body_pos[body], model.body_quat[body])
        jnt_ids = range(model.body_jntadr[body], model.body_jntadr[body] + model.body_jntnum[body])
        for j in jnt_ids:
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
            if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
                kind = {0: "free", 1: "ball", 2: "slide"}.get(int(model.jnt_type[j]), "?")
                raise TopologyError(
                    f"joint {name!r} between the base and the tool is a {kind} joint; "
                    "the planner needs five revolute (hinge) joints"
                )
            axis = np.array(model.jnt_axis[j], dtype=float)
            anchor = np.array(model.jnt_pos[j], dtype=float)
            ref = float(model.qpos0[model.jnt_qposadr[j]])
            align = _align_z(axis)
            # Rotation about (anchor, axis) by (q - ref) == Trans(anchor) Rot(axis, -ref)
            # Align Rz(q) Align^T Trans(-anchor).
            segments.append(acc @ _translation(anchor) @ _rotation(axis, -ref) @ align)
            acc = align.T @ _translation(-anchor)
            names.append(name)
            adrs.append(int(model.jnt_qposadr[j]))
    segments.append(acc @ T_body_tool)

    if len(names) != 5:
        found = ", ".join(names) if names else "none"
        raise TopologyError(
            f"the chain from {base_body!r} to {tool_frame!r} has {len(names)} revolute "
            f"joints ({found}); the planner needs exactly five "
            "(shoulder_pan, shoulder_lift, elbow_flex, wrist_flex, wrist_roll)"
        )
    return KinematicChain(
        A=np.stack(segments),
        joint_names=tuple(names),
        qpos_adr=tuple(adrs),
        base_body=base_body,
        tool_frame=tool_frame,
    )
