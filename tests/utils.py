"""Test helpers: an independent URDF reader and forward kinematics, standard library + numpy.

This deliberately shares no code with the planner (which goes through MuJoCo's compiler):
it reads joint origins, axes and limits with ``xml.etree`` and chains the transforms
itself, so the planner's FK can be checked against the reference files.

URDF conventions used here (from the URDF specification):
    T_parent_child(q) = Trans(xyz) Rot(rpy) Motion(axis, q)
    Rot(rpy) = Rz(yaw) Ry(pitch) Rx(roll)            (fixed axes X, then Y, then Z)
    Motion = rotation by q about ``axis`` (revolute, continuous) or translation q * axis
    (prismatic), with ``axis`` in the child frame (default (1, 0, 0)).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "UrdfJoint",
    "UrdfModel",
    "read_urdf",
    "rpy_matrix",
    "rotation_about",
    "URDF_WITH_FIVE_JOINTS",
    "write_urdf",
]


def _floats(text: str | None, default: tuple[float, ...]) -> np.ndarray:
    if text is None:
        return np.array(default, dtype=float)
    return np.array([float(v) for v in text.split()], dtype=float)


def rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """(3, 3) rotation of URDF roll-pitch-yaw angles [rad]: Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def rotation_about(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations by ``angles`` (N,) [rad] about the unit ``axis`` (Rodrigues)."""
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    a = np.asarray(angles, dtype=float)[:, None, None]
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * (K @ K)


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    type: str
    parent: str
    child: str
    T_parent_origin: np.ndarray  # (4, 4)
    axis: np.ndarray  # (3,) in the child frame
    lower: float | None
    upper: float | None

    @property
    def middle(self) -> float:
        """Middle of the joint range [rad] (LeRobot's degree-mode zero)."""
        assert self.lower is not None and self.upper is not None
        return 0.5 * (self.lower + self.upper)


@dataclass(frozen=True)
class UrdfModel:
    links: tuple[str, ...]
    joints: dict[str, UrdfJoint]

    @property
    def root(self) -> str:
        children = {j.child for j in self.joints.values()}
        roots = [link for link in self.links if link not in children]
        assert len(roots) == 1, roots
        return roots[0]

    @property
    def moving_joints(self) -> list[UrdfJoint]:
        return [j for j in self.joints.values() if j.type != "fixed"]

    def link_frames(self, q: dict[str, np.ndarray], n: int) -> dict[str, np.ndarray]:
        """(n, 4, 4) pose of every link in the root link's frame.

        Args:
            q: joint name -> (n,) joint values [rad or m]; missing moving joints are 0.
            n: batch size.
        """
        frames = {self.root: np.broadcast_to(np.eye(4), (n, 4, 4)).copy()}
        by_parent: dict[str, list[UrdfJoint]] = {}
        for j in self.joints.values():
            by_parent.setdefault(j.parent, []).append(j)
        stack = [self.root]
        while stack:
            parent = stack.pop()
            for j in by_parent.get(parent, []):
                motion = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
                value = np.asarray(q.get(j.name, np.zeros(n)), dtype=float)
                if j.type in ("revolute", "continuous"):
                    motion[:, :3, :3] = rotation_about(j.axis, value)
                elif j.type == "prismatic":
                    motion[:, :3, 3] = value[:, None] * (j.axis / np.linalg.norm(j.axis))
                frames[j.child] = frames[parent] @ j.T_parent_origin @ motion
                stack.append(j.child)
        return frames


def read_urdf(path: Path) -> UrdfModel:
    root = ET.parse(path).getroot()
    links = tuple(link.get("name") for link in root.findall("link"))
    joints: dict[str, UrdfJoint] = {}
    for j in root.findall("joint"):
        origin = j.find("origin")
        xyz = _floats(None if origin is None else origin.get("xyz"), (0.0, 0.0, 0.0))
        rpy = _floats(None if origin is None else origin.get("rpy"), (0.0, 0.0, 0.0))
        T = np.eye(4)
        T[:3, :3] = rpy_matrix(rpy)
        T[:3, 3] = xyz
        axis_el = j.find("axis")
        axis = _floats(None if axis_el is None else axis_el.get("xyz"), (1.0, 0.0, 0.0))
        limit = j.find("limit")
        lower = upper = None
        if limit is not None and limit.get("lower") is not None:
            lower, upper = float(limit.get("lower")), float(limit.get("upper"))
        joints[j.get("name")] = UrdfJoint(
            name=j.get("name"),
            type=j.get("type"),
            parent=j.find("parent").get("link"),
            child=j.find("child").get("link"),
            T_parent_origin=T,
            axis=axis,
            lower=lower,
            upper=upper,
        )
    return UrdfModel(links=links, joints=joints)


# A small arm with the SO-101's topology: pan about z, three parallel flex joints about the
# local y, roll about the local x; all offsets in metres. Tests edit it into bad variants.
URDF_WITH_FIVE_JOINTS = """\
<robot name="toy">
  <link name="base_link"/><link name="l1"/><link name="l2"/><link name="l3"/>
  <link name="l4"/><link name="l5"/><link name="tool"/>
  <joint name="pan" type="revolute"><origin xyz="0 0 0.05"/><parent link="base_link"/>
    <child link="l1"/><axis xyz="0 0 1"/><limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="lift" type="revolute"><origin xyz="0 0 0.05"/><parent link="l1"/>
    <child link="l2"/><axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="elbow" type="revolute"><origin xyz="0.1 0 0"/><parent link="l2"/>
    <child link="l3"/><axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="wrist" type="revolute"><origin xyz="0.1 0 0"/><parent link="l3"/>
    <child link="l4"/><axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="roll" type="revolute"><origin xyz="0.03 0 0"/><parent link="l4"/>
    <child link="l5"/><axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="tool_joint" type="fixed"><origin xyz="0.05 0 0" rpy="0 1.5707963267948966 0"/>
    <parent link="l5"/><child link="tool"/></joint>
</robot>
"""


def write_urdf(path: Path, text: str = URDF_WITH_FIVE_JOINTS) -> Path:
    path.write_text(text)
    return path
