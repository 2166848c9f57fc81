"""A user's robot file in the planner's conventions: tool axis, joint names, zero, tool frame.

The planner computes in LeRobot's conventions: the five arm joints are named
shoulder_pan, shoulder_lift, elbow_flex, wrist_flex, wrist_roll (motor order), angles are
LeRobot degrees (zero at the middle of the calibrated range), and the tool frame's z axis is
the approach axis (the direction the gripper travels into the part), its x axis the jaw
line. The built-in models follow them by construction. Users' files often do not:

- **Tool axis.** MuJoCo Menagerie's SO-101 site ``gripperframe`` points its x axis along the
  fingers. The approach axis is a choice among the tool frame's axes (``x``, ``y``, ``z``,
  ``-x``, ``-y``, ``-z``; default ``z``), checked: it must run along the wrist_roll axis
  (only then does it stay in the arm plane for every roll angle), pointing from the wrist
  out past the tool point, within :data:`TOOL_AXIS_TOL_RAD`. A choice that fails while
  another axis of the frame passes is refused, naming that axis.
- **Joint names.** Chain joints not named like LeRobot's are named by their place in the
  chain (pan, lift, elbow, wrist flex, roll), with a note, or by an explicit mapping
  ``{shoulder_pan: "Rotation", ...}``. Outputs use LeRobot's names.
- **Zero.** ``zero = "file"`` keeps the file's zero, ``"middle"`` puts it at the middle of
  each joint's range (LeRobot's degree mode), ``zero_offsets_deg`` gives it per joint;
  ``"auto"`` (the default) is ``"file"`` unless some range is centred more than
  :data:`OFF_CENTRE_DEG` away from the file's zero, then ``"middle"``, with a note.
  Everywhere in the planner (limits, ``q_deg``) the angles are then LeRobot degrees::

      q_deg = q_file_deg - zero_offset_deg       (zero_offset_deg: the file's angle at
                                                  LeRobot's zero; (min + max) / 2 for "middle")

- **Tool frame.** Without one, the first site or body with a known tool-frame name
  (:data:`KNOWN_TOOL_FRAMES`, case ignored), with a note.

The conventions are applied to the MuJoCo model itself (joints renamed in the document,
each joint's reference angle and range moved by its offset, and, for a tool axis other
than z, a site added whose z is that axis), so every part of the planner, MuJoCo's
kinematics and collision model included, sees LeRobot's conventions.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from xml.etree.ElementTree import Element

import mujoco
import numpy as np

from planner.errors import ConventionError, ToolAxisError
from planner.model.chain import JOINT_ROLES, KinematicChain

__all__ = [
    "KNOWN_TOOL_FRAMES",
    "OFF_CENTRE_DEG",
    "PARALLEL_TOL_RAD",
    "TOOL_AXES",
    "TOOL_AXIS_TOL_RAD",
    "ZERO_CONVENTIONS",
    "ConventionNote",
    "Conventions",
    "MovingJaw",
    "ToolSite",
    "apply_to_spec",
    "builtin_conventions",
    "find_moving_jaw",
    "rename_joints",
    "resolve_conventions",
    "tool_axis_angles",
]

PARALLEL_TOL_RAD = 1e-3
"""Angle [rad] within which two joint axes count as parallel or perpendicular."""

TOOL_AXES = ("x", "y", "z", "-x", "-y", "-z")
"""The axes of a tool frame that may be its approach axis."""

TOOL_AXIS_TOL_RAD = PARALLEL_TOL_RAD
"""Angle [rad] within which a tool-frame axis counts as running along the wrist_roll axis
(1e-3 rad = 0.057 deg, the tolerance of the topology checks)."""

OFF_CENTRE_DEG = 10.0
"""A joint range whose middle is further than this from the file's zero [deg] is far from
centred: the file's zero is then not LeRobot's."""

ZERO_CONVENTIONS = ("auto", "file", "middle")

KNOWN_TOOL_FRAMES = (
    "tool",
    "gripper_frame_link",
    "gripperframe",
    "gripper_tcp",
    "tcp",
    "tool_frame",
    "tcp_link",
    "tool_link",
    "end_effector",
)
"""Names a tool frame is found by when none is given, in this order (case ignored)."""

_UNSURE_ALONG_M = 1e-3  # tool point this close to the wrist along the roll axis: no direction
_JAW_SIDE_M = 1e-4  # a moving jaw this close to the roll axis has no side
_HINGE, _SLIDE = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)


class ConventionNote(UserWarning):
    """A choice the loader made on the user's behalf (a tool frame found by its name, joints
    named in chain order, LeRobot's zero at the middle of the ranges). ``load_robot`` issues
    each as a warning; the CLI prints them on stderr as ``note:`` lines."""


@dataclass(frozen=True)
class ToolSite:
    """A site the loader adds to the model: the tool frame turned so that its z axis is the
    chosen approach axis (and its x axis the jaw line).

    Attributes:
        name: the site's name in the planner's model.
        body: the body it is attached to (the tool frame's body).
        pos: (3,) its position in that body [m].
        quat: (4,) its orientation in that body (w, x, y, z).
    """

    name: str
    body: str
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]


@dataclass(frozen=True)
class MovingJaw:
    """The moving jaw: the first joint hanging off the wrist_roll body that is not an arm
    joint.

    Attributes:
        joint: its name.
        toward_jaw: (3,) unit direction perpendicular to the wrist_roll axis along which the
            jaws close, pointing from the roll axis toward the moving jaw (frame of the
            positions given to :func:`find_moving_jaw`).
    """

    joint: str
    toward_jaw: np.ndarray


@dataclass(frozen=True)
class Conventions:
    """How a loaded model relates to the file it came from.

    Attributes:
        tool_frame: the tool site or body as the file names it.
        tool_frame_chosen: ``given``, ``known name`` (found by its name) or ``built-in``.
        tool_axis: the axis of that frame that is the approach axis (``z``, ``x``, ``-y``...).
        jaw_axis: the axis of that frame that is the planner's tool x axis (the jaw line).
        tool_axis_off_roll_deg: angle between the approach axis and the wrist_roll axis
            pointed from the wrist out past the tool point (the line angle when the tool point
            is at the wrist).
        file_joint_names: the file's names of the five arm joints, base to tool.
        joint_names_from: ``built-in``, ``lerobot`` (the file has LeRobot's names),
            ``chain order`` or ``explicit``.
        zero: ``built-in``, ``file``, ``middle`` or ``offsets``.
        zero_offsets_rad: (5,) the file's angle at LeRobot's zero, ``q_file = q + offset``.
        off_centre: the arm joints (LeRobot names) whose file range is centred more than
            :data:`OFF_CENTRE_DEG` from the file's zero.
        notes: the choices made on the user's behalf, one sentence each.
        tool_site: the site added to the model for a tool axis other than z, or None.
    """

    tool_frame: str
    tool_frame_chosen: str
    tool_axis: str
    jaw_axis: str
    tool_axis_off_roll_deg: float
    file_joint_names: tuple[str, ...]
    joint_names_from: str
    zero: str
    zero_offsets_rad: tuple[float, ...]
    off_centre: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    tool_site: ToolSite | None = field(default=None, repr=False)

    @property
    def renames(self) -> dict[str, str]:
        """{file name: LeRobot name} of the arm joints renamed in the model."""
        return {
            old: new
            for old, new in zip(self.file_joint_names, self.model_joint_names, strict=True)
            if old != new
        }

    @property
    def model_joint_names(self) -> tuple[str, ...]:
        """The arm joints' names in the planner's model, base to tool."""
        if self.joint_names_from in ("chain order", "explicit"):
            return JOINT_ROLES
        return self.file_joint_names

    @property
    def changes_model(self) -> bool:
        return bool(self.renames) or any(self.zero_offsets_rad) or self.tool_site is not None

    def to_dict(self, joint_names: Sequence[str]) -> dict:
        """JSON-ready, keyed by the planner's joint names ``joint_names``."""
        return {
            "tool_frame": self.tool_frame,
            "tool_frame_chosen": self.tool_frame_chosen,
            "tool_axis": self.tool_axis,
            "jaw_axis": self.jaw_axis,
            "tool_axis_off_roll_deg": self.tool_axis_off_roll_deg,
            "joint_names_from": self.joint_names_from,
            "file_joint_names": dict(zip(joint_names, self.file_joint_names, strict=True)),
            "zero": self.zero,
            "zero_offsets_deg": {
                n: math.degrees(o) for n, o in zip(joint_names, self.zero_offsets_rad, strict=True)
            },
            "off_centre_joints": list(self.off_centre),
        }


def builtin_conventions(tool_frame: str, joint_names: Sequence[str]) -> Conventions:
    """The conventions of a built-in model: LeRobot's own, nothing changed."""
    return Conventions(
        tool_frame=tool_frame,
        tool_frame_chosen="built-in",
        tool_axis="z",
        jaw_axis="x",
        tool_axis_off_roll_deg=0.0,
        file_joint_names=tuple(joint_names),
        joint_names_from="built-in",
        zero="built-in",
        zero_offsets_rad=(0.0,) * 5,
    )


# --------------------------------------------------------------------------- geometry


def _axis_vector(R: np.ndarray, axis: str) -> np.ndarray:
    v = R[:, "xyz".index(axis[-1])]
    return -v if axis.startswith("-") else v


def _pose_at_zero(model: mujoco.MjModel, chain: KinematicChain) -> mujoco.MjData:
    """MuJoCo's kinematics with the arm joints at q = 0 and every other joint at qpos0."""
    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    for adr in chain.qpos_adr:
        data.qpos[adr] = 0.0
    mujoco.mj_kinematics(model, data)
    return data


def _frame_pose(
    model: mujoco.MjModel, data: mujoco.MjData, name: str
) -> tuple[np.ndarray, np.ndarray]:
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
    if sid >= 0:
        return data.site_xpos[sid].copy(), data.site_xmat[sid].reshape(3, 3).copy()
    bid = model.body(name).id
    return data.xpos[bid].copy(), data.xmat[bid].reshape(3, 3).copy()


def _unit(v: np.ndarray) -> np.ndarray | None:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 and math.isfinite(n) else None


def _out_of_fingers(
    model: mujoco.MjModel, data: mujoco.MjData, chain: KinematicChain, p_tool: np.ndarray
) -> tuple[np.ndarray, bool]:
    """The wrist_roll axis (unit) pointed from the wrist out past the tool point, and
    whether that direction is known (False when the tool point sits at the wrist).

    The wrist is where the wrist_flex axis meets the roll axis (their closest point on the
    roll axis), a point of the arm that does not depend on where a file puts the roll
    joint's frame along its axis.
    """
    j_flex = model.joint(chain.joint_names[3]).id
    j_roll = model.joint(chain.joint_names[4]).id
    r = _unit(np.array(data.xaxis[j_roll], dtype=float))
    if r is None:
        return np.array([0.0, 0.0, 1.0]), False
    p_r = np.array(data.xanchor[j_roll], dtype=float)
    w = _unit(np.array(data.xaxis[j_flex], dtype=float))
    p_w = np.array(data.xanchor[j_flex], dtype=float)
    s = float((p_w - p_r) @ r)  # parallel lines: the flex anchor's foot on the roll axis
    if w is not None:
        b = float(r @ w)
        denom = 1.0 - b * b
        if denom > 1e-9:
            d = p_r - p_w
            s = (b * float(w @ d) - float(r @ d)) / denom
    along = float((p_tool - (p_r + s * r)) @ r)
    if not math.isfinite(along) or abs(along) < _UNSURE_ALONG_M:
        return r, False
    return (r if along > 0 else -r), True


def tool_axis_angles(model: mujoco.MjModel, chain: KinematicChain) -> tuple[dict[str, float], bool]:
    """Angle [rad] of each axis of the chain's tool frame to the wrist_roll axis pointed
    out of the fingers, and whether that direction is known (when it is not, the angles
    are those of the lines, direction ignored).

    Returns:
        ({"x": ..., "-x": ..., ...}, direction_known).
    """
    data = _pose_at_zero(model, chain)
    p_tool, R_tool = _frame_pose(model, data, chain.tool_frame)
    u, known = _out_of_fingers(model, data, chain, p_tool)
    angles = {}
    for axis in TOOL_AXES:
        c = float(_axis_vector(R_tool, axis) @ u)
        c = abs(c) if not known else c
        angles[axis] = math.acos(max(-1.0, min(1.0, c))) if math.isfinite(c) else math.pi
    return angles, known


def find_moving_jaw(
    model: mujoco.MjModel, chain: KinematicChain, data: mujoco.MjData | None = None
) -> MovingJaw | None:
    """The moving jaw of the arm, or None when no joint hangs off the wrist_roll body.

    The jaw line is perpendicular to the wrist_roll axis and, for a hinged jaw, to its hinge
    axis (the jaw swings in that plane), or along a sliding jaw's axis; it points toward the
    side of the roll axis where the jaw's hinge (or the sliding jaw's body) sits.
    ``toward_jaw`` is in the world frame of ``data`` (default: the arm at q = 0).
    """
    data = _pose_at_zero(model, chain) if data is None else data
    j_roll = model.joint(chain.joint_names[4]).id
    roll_body = int(model.jnt_bodyid[j_roll])
    arm = {model.joint(n).id for n in chain.joint_names}
    r = _unit(np.array(data.xaxis[j_roll], dtype=float))
    if r is None:
        return None
    p_r = np.array(data.xanchor[j_roll], dtype=float)
    for j in range(model.njnt):
        kind = int(model.jnt_type[j])
        if j in arm or kind not in (_HINGE, _SLIDE):
            continue
        b = int(model.jnt_bodyid[j])
        while b not in (0, roll_body):
            b = int(model.body_parentid[b])
        if b != roll_body or int(model.jnt_bodyid[j]) == roll_body:
            continue
        h = np.array(data.xaxis[j], dtype=float)
        if kind == _HINGE:
            line, at = np.cross(h, r), np.array(data.xanchor[j], dtype=float)
        else:
            line, at = h - (h @ r) * r, np.array(data.xpos[model.jnt_bodyid[j]], dtype=float)
        n = float(np.linalg.norm(line))
        if not (math.isfinite(n) and n > 0.1):  # a hinge along the roll axis: no jaw line
            continue
        line = line / n
        side = float((at - p_r) @ line)
        if not math.isfinite(side) or abs(side) < _JAW_SIDE_M:
            continue
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
        return MovingJaw(name, line if side > 0 else -line)
    return None


# --------------------------------------------------------------------------- joint names


def _lerobot_named(names: Sequence[str]) -> bool:
    """True when the names are LeRobot's in motor order, with one common prefix
    (``arm_`` on a LeKiwi)."""
    prefixes = set()
    for name, role in zip(names, JOINT_ROLES, strict=True):
        if not name.endswith(role):
            return False
        prefixes.add(name[: len(name) - len(role)])
    return len(prefixes) == 1


def _chain_list(names: Sequence[str]) -> str:
    return ", ".join(names)


def _joint_targets(
    names: tuple[str, ...], explicit: Mapping[str, str] | None, where: str
) -> tuple[tuple[str, ...], str]:
    """(the planner's names of the chain joints, how they were found)."""
    if explicit:
        for role, name in explicit.items():
            if role not in JOINT_ROLES:
                raise ConventionError(
                    f"{where}: joint names: {role!r} is not a LeRobot joint; LeRobot's are "
                    f"{_chain_list(JOINT_ROLES)}",
                    "joint_names",
                )
            if not isinstance(name, str) or name not in names:
                raise ConventionError(
                    f"{where}: joint names: {role} = {name!r}, but the arm's joints (base to "
                    f"tool) are {_chain_list(names)}",
                    "joint_names",
                )
            at = names.index(name)
            if at != JOINT_ROLES.index(role):
                raise ConventionError(
                    f"{where}: joint names: {role} = {name!r}, but {name!r} is joint {at + 1} "
                    f"of the chain, the place of {JOINT_ROLES[at]}; the arm's joints (base to "
                    f"tool) are {_chain_list(names)}",
                    "joint_names",
                )
        return JOINT_ROLES, "explicit"
    if _lerobot_named(names):
        return names, "lerobot"
    misplaced = [(n, i) for i, n in enumerate(names) if n in JOINT_ROLES and n != JOINT_ROLES[i]]
    if misplaced:
        n, i = misplaced[0]
        raise ConventionError(
            f"{where}: joint {n!r} is joint {i + 1} of the chain, the place of "
            f"{JOINT_ROLES[i]} in LeRobot's order (the arm's joints, base to tool: "
            f"{_chain_list(names)}); name the joints with an explicit joint-name mapping",
            "joint_names",
        )
    return JOINT_ROLES, "chain order"


def rename_joints(root: Element, renames: Mapping[str, str]) -> None:
    """Rename joints in a URDF or MJCF document, and every reference to them (actuators,
    sensors, equality constraints, tendons, URDF mimic and transmission joints)."""
    if not renames:
        return
    refs = ("joint", "joint1", "joint2", "jointinparent")
    if root.tag == "robot":
        for el in root.iter("joint"):
            if el.get("name") in renames:
                el.set("name", renames[el.get("name")])
        for el in root.iter("mimic"):
            if el.get("joint") in renames:
                el.set("joint", renames[el.get("joint")])
        return
    for parent in root.iter():
        for el in parent:
            if el.tag == "joint" and parent.tag in ("body", "frame", "replicate"):
                if el.get("name") in renames:
                    el.set("name", renames[el.get("name")])
            for key in refs:
                if el.get(key) in renames:
                    el.set(key, renames[el.get(key)])


# --------------------------------------------------------------------------- zero


def _file_ranges(
    model: mujoco.MjModel, chain: KinematicChain
) -> tuple[tuple[float, float] | None, ...]:
    out = []
    for name in chain.joint_names:
        j = model.joint(name).id
        lo, hi = (float(x) for x in model.jnt_range[j])
        limited = bool(model.jnt_limited[j]) and hi - lo < 2 * math.pi
        out.append((lo, hi) if limited else None)
    return tuple(out)


def _offsets(
    given: Mapping[str, float] | Sequence[float],
    file_names: tuple[str, ...],
    where: str,
) -> np.ndarray:
    out = np.zeros(5)
    if isinstance(given, Mapping):
        items = list(given.items())
    else:
        values = list(given)
        if len(values) != 5:
            raise ConventionError(
                f"{where}: zero offsets: expected 5 numbers (LeRobot order "
                f"{_chain_list(JOINT_ROLES)}), got {len(values)}",
                "zero_offsets_deg",
            )
        items = list(zip(JOINT_ROLES, values, strict=True))
    for name, value in items:
        if name in JOINT_ROLES:
            i = JOINT_ROLES.index(name)
        elif name in file_names:
            i = file_names.index(name)
        else:
            raise ConventionError(
                f"{where}: zero offsets: unknown joint {name!r}; the arm's joints are "
                f"{_chain_list(JOINT_ROLES)} (in the file: {_chain_list(file_names)})",
                "zero_offsets_deg",
            )
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ConventionError(
                f"{where}: zero offsets: {name} must be a number of degrees, got {value!r}",
                "zero_offsets_deg",
            ) from None
        if not math.isfinite(v) or abs(v) > 360.0:
            raise ConventionError(
                f"{where}: zero offsets: {name} = {value!r} deg; an offset is a finite angle "
                "of at most 360 deg",
                "zero_offsets_deg",
            )
        out[i] = math.radians(v)
    return out


def _joint_label(role: str, file_name: str) -> str:
    return role if role == file_name else f"{role} ({file_name})"


# --------------------------------------------------------------------------- tool frame


def _axes_of(axis: str, jaw_target: np.ndarray | None) -> tuple[str, np.ndarray]:
    """(jaw axis name, M): M's columns are the new x, y, z axes in the tool frame's
    coordinates. z is ``axis``; x is the frame's axis nearest ``jaw_target`` (the jaw
    line pointing away from the moving jaw, in the tool frame's coordinates), or the next
    axis in cyclic order when there is none."""
    e = np.eye(3)
    k = "xyz".index(axis[-1])
    z = -e[k] if axis.startswith("-") else e[k]
    candidates = [(n, _axis_vector(e, n)) for n in TOOL_AXES]
    candidates = [(n, v) for n, v in candidates if abs(float(v @ z)) < 0.5]
    cyclic = "xyz"[(k + 1) % 3]
    jaw = next(c for c in candidates if c[0] == cyclic)
    if jaw_target is not None:
        t = jaw_target - (jaw_target @ z) * z
        if float(np.linalg.norm(t)) > 0.5:
            jaw = max(candidates, key=lambda c: float(c[1] @ t))
    x = jaw[1]
    return jaw[0], np.column_stack([x, np.cross(z, x), z])


def _tool_site(
    model: mujoco.MjModel, chain: KinematicChain, axis: str, frames: Sequence[str]
) -> tuple[str, ToolSite]:
    tool = chain.tool_frame
    data = _pose_at_zero(model, chain)
    _, R_world_tool = _frame_pose(model, data, tool)
    jaw = find_moving_jaw(model, chain, data)
    target = None if jaw is None else R_world_tool.T @ (-jaw.toward_jaw)
    jaw_axis, M = _axes_of(axis, target)
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, tool)
    if sid >= 0:
        body = int(model.site_bodyid[sid])
        pos = np.array(model.site_pos[sid], dtype=float)
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, np.array(model.site_quat[sid], dtype=float))
        R_body_tool = R.reshape(3, 3)
    else:
        body, pos, R_body_tool = model.body(tool).id, np.zeros(3), np.eye(3)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, (R_body_tool @ M).reshape(-1))
    name = f"{tool}_approach_{axis.replace('-', 'minus_')}"
    while name in frames:
        name += "_"
    return jaw_axis, ToolSite(
        name,
        model.body(body).name,
        (float(pos[0]), float(pos[1]), float(pos[2])),
        (float(quat[0]), float(quat[1]), float(quat[2]), float(quat[3])),
    )


def _check_tool_axis(model: mujoco.MjModel, chain: KinematicChain, axis: str, where: str) -> float:
    """The chosen axis's angle to the roll axis [rad]; raises when it is off and another
    axis is on."""
    angles, known = tool_axis_angles(model, chain)
    chosen = angles[axis]
    if chosen <= TOOL_AXIS_TOL_RAD:
        return chosen
    best = min(TOOL_AXES, key=lambda a: angles[a])
    if angles[best] > TOOL_AXIS_TOL_RAD:
        return chosen  # no axis of the frame runs along the roll axis: analyse_geometry says so
    tol_deg = math.degrees(TOOL_AXIS_TOL_RAD)
    tool = chain.tool_frame
    if best.lstrip("-") == axis.lstrip("-"):
        why = (
            f"the {axis} axis of tool frame {tool!r} points back into the wrist "
            f"({math.degrees(chosen):.1f} deg off the wrist_roll axis pointed out past the "
            f"tool point)"
        )
    else:
        why = (
            f"the {axis} axis of tool frame {tool!r} is {math.degrees(chosen):.1f} deg off the "
            "wrist_roll axis, so it would leave the arm plane as wrist_roll turns"
        )
    raise ToolAxisError(
        f"{where}: {why}; its {best} axis runs along that axis out past the tool point "
        f"({math.degrees(angles[best]):.4f} deg off, within {tol_deg:.3f} deg): the approach "
        f"axis of this frame is {best}",
        axis,
        best,
    )


# --------------------------------------------------------------------------- all together


def resolve_conventions(
    model: mujoco.MjModel,
    chain: KinematicChain,
    where: str,
    *,
    tool_frame_chosen: str = "given",
    tool_axis: str | None = None,
    joint_names: Mapping[str, str] | None = None,
    zero: str | None = None,
    zero_offsets_deg: Mapping[str, float] | Sequence[float] | None = None,
) -> Conventions:
    """Check a user's file against the conventions asked for and work out the changes.

    Args:
        model: the file compiled as it is.
        chain: its arm chain (the file's joint names and zero).
        where: the file, for messages.
        tool_frame_chosen: ``given`` or ``known name``.
        tool_axis: the tool frame's approach axis (default ``z``).
        joint_names: ``{LeRobot name: file name}`` for some or all of the arm joints.
        zero: ``auto`` (default), ``file`` or ``middle``.
        zero_offsets_deg: the file's angle at LeRobot's zero, per joint (LeRobot or file
            names; others 0) or five numbers in LeRobot order; excludes ``zero``.

    Raises:
        ToolAxisError: the approach axis does not run along the roll axis, another does.
        ConventionError: an unknown axis, zero convention or joint, a mapping against the
            chain's order, bad offsets.
    """
    axis = "z" if tool_axis is None else str(tool_axis)
    if axis not in TOOL_AXES:
        raise ConventionError(
            f"tool axis {axis!r} is not one of {', '.join(TOOL_AXES)}", "tool_axis"
        )
    file_names = tuple(chain.joint_names)
    targets, names_from = _joint_targets(file_names, joint_names, where)
    off_roll = _check_tool_axis(model, chain, axis, where)

    ranges = _file_ranges(model, chain)
    middles = [None if r is None else 0.5 * (r[0] + r[1]) for r in ranges]
    far = [
        i for i, m in enumerate(middles) if m is not None and abs(math.degrees(m)) > OFF_CENTRE_DEG
    ]
    mode = "auto" if zero is None else str(zero)
    if mode not in ZERO_CONVENTIONS:
        raise ConventionError(
            f"zero convention {mode!r} is not one of {', '.join(ZERO_CONVENTIONS)}", "zero"
        )
    if zero_offsets_deg is not None and mode != "auto":
        raise ConventionError(
            "give a zero convention or zero offsets, not both", "zero_offsets_deg"
        )
    notes = []
    if zero_offsets_deg is not None:
        offsets, mode = _offsets(zero_offsets_deg, file_names, where), "offsets"
    elif mode == "middle" or (mode == "auto" and far):
        offsets = np.array([0.0 if m is None else m for m in middles])
        if mode == "auto":
            shown = "; ".join(
                f"{_joint_label(JOINT_ROLES[i], file_names[i])} "
                f"{math.degrees(ranges[i][0]):.1f}..{math.degrees(ranges[i][1]):.1f} deg"
                for i in far
                if ranges[i] is not None
            )
            notes.append(
                f"{where}: joint ranges far from centred on the file's zero ({shown}; more "
                f"than {OFF_CENTRE_DEG:g} deg off), so LeRobot's zero is taken at the middle "
                "of each range (zero 'middle'): q_deg = q_file_deg - zero_offset_deg, offsets "
                + ", ".join(f"{math.degrees(o):.3f}" for o in offsets)
                + " deg; zero 'file' keeps the file's zero"
            )
        mode = "middle"
    else:
        offsets, mode = np.zeros(5), "file"

    if names_from == "chain order":
        notes.insert(
            0,
            f"{where}: joints named as LeRobot's by their place in the chain (base to tool): "
            + ", ".join(f"{old} = {new}" for old, new in zip(file_names, targets, strict=True)),
        )
    if tool_frame_chosen == "known name":
        kind = (
            "site"
            if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, chain.tool_frame) >= 0
            else "body"
        )
        notes.insert(
            0,
            f"{where}: no tool frame given; using {kind} {chain.tool_frame!r}, found by its "
            f"name (known tool-frame names: {', '.join(KNOWN_TOOL_FRAMES)})",
        )

    if off_roll > TOOL_AXIS_TOL_RAD:  # no axis of the frame runs along the roll axis
        notes.append(
            f"{where}: the approach axis ({axis} of tool frame {chain.tool_frame!r}) is "
            f"{math.degrees(off_roll):.1f} deg off the wrist_roll axis, and no axis of that "
            "frame runs along it: the approach leaves the arm plane as wrist_roll turns, "
            "which the planner's analysis assumes it does not (the exact-position figures, "
            "their bounds and the explanations do not hold; the weighted answer is the NLP's "
            "alone); give the tool frame whose axis runs along wrist_roll (planner describe "
            "shows the topology)"
        )

    jaw_axis, site = "x", None
    if axis != "z":
        frames = [model.site(i).name for i in range(model.nsite)]
        jaw_axis, site = _tool_site(model, chain, axis, frames)
    return Conventions(
        tool_frame=chain.tool_frame,
        tool_frame_chosen=tool_frame_chosen,
        tool_axis=axis,
        jaw_axis=jaw_axis,
        tool_axis_off_roll_deg=math.degrees(off_roll),
        file_joint_names=file_names,
        joint_names_from=names_from,
        zero=mode,
        zero_offsets_rad=tuple(float(o) for o in offsets),
        off_centre=tuple(JOINT_ROLES[i] for i in far),
        notes=tuple(notes),
        tool_site=site,
    )


def apply_to_spec(spec: mujoco.MjSpec, conventions: Conventions) -> None:
    """Move each arm joint's zero by its offset and add the tool site, in a spec of the
    file whose joints :func:`rename_joints` has already renamed."""
    unit = 180.0 / math.pi if spec.compiler.degree else 1.0
    for name, offset in zip(
        conventions.model_joint_names, conventions.zero_offsets_rad, strict=True
    ):
        if offset == 0.0:
            continue
        joint = spec.joint(name)
        joint.ref = joint.ref - offset * unit
        lo, hi = (float(x) for x in joint.range)
        if lo < hi:
            joint.range = [lo - offset * unit, hi - offset * unit]
    site = conventions.tool_site
    if site is not None:
        spec.body(site.body).add_site(
            name=site.name, pos=list(site.pos), quat=list(site.quat), group=4
        )
