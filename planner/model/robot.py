"""Robot models: the built-in arms and users' own URDF/MJCF files, loaded through one path.

MuJoCo's compiler parses every description; :func:`load_robot` then extracts the one
kinematic chain the planner works with (base frame to tool frame, five revolute joints) and
the joint limits, optionally replaced by a user's measured travel in LeRobot degrees.
"""

from __future__ import annotations

import contextlib
import math
import os
import threading
import warnings
from collections import Counter
from collections.abc import Iterator, Mapping, Sequence
from contextvars import ContextVar
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from xml.etree.ElementTree import Element, ParseError, SubElement, tostring

import defusedxml.ElementTree as SafeET
import mujoco
import numpy as np
from defusedxml import DefusedXmlException

from planner.errors import (
    ConventionError,
    InputError,
    JointLimitError,
    NoToolFrame,
    RobotFileError,
    TopologyError,
    UnknownFrame,
    UnknownRobot,
    require_loaded,
)
from planner.kinematics import fk, fk_position_axis, joint_frames
from planner.model.chain import JOINT_ROLES, KinematicChain, extract_chain
from planner.model.conventions import (
    KNOWN_TOOL_FRAMES,
    ConventionNote,
    Conventions,
    apply_to_spec,
    builtin_conventions,
    rename_joints,
    resolve_conventions,
)
from planner.model.mixups import (
    MAX_WORLD_DISTANCE_M,
    UnitsWarning,
    angle_units_error,
    millimetre_lengths_error,
    millimetres_hint,
    radians_hint,
    resolve_robot_name,
    unknown_robot_hint,
)

__all__ = [
    "Robot",
    "load_robot",
    "require_robot",
    "robot_spec",
    "BUILTIN_ROBOTS",
    "builtin_robot_names",
    "FullTurnNote",
    "limits_replaced_recorded",
]

_MAX_FILE_BYTES = 20_000_000


@dataclass(frozen=True)
class _Builtin:
    file: str
    base_body: str
    tool_frame: str
    title: str
    arm_prefix: str = ""


BUILTIN_ROBOTS: dict[str, _Builtin] = {
    "so101": _Builtin("so101.xml", "base_link", "tool", "SO-101 follower arm"),
    "so100": _Builtin("so100.xml", "base", "tool", "SO-100 arm"),
    "koch": _Builtin("koch.xml", "base_link", "tool", "Koch v1.1 follower arm"),
    "lekiwi": _Builtin(
        "lekiwi.xml", "arm_base_link", "arm_tool", "LeKiwi: SO-101 arm on three omniwheels", "arm_"
    ),
}


def builtin_robot_names() -> tuple[str, ...]:
    return tuple(BUILTIN_ROBOTS)


class FullTurnNote(ConventionNote):
    """Arm joints of a file that have no limits (or a range of a turn or more): taken as
    -180..180 deg.

    Attributes:
        where: the file, as the message names it.
        source: the robot's ``source`` (the file's path).
        joints: the joints' LeRobot names.
    """

    def __init__(self, where: str, source: str, joints: Sequence[str]) -> None:
        self.where = where
        self.source = source
        self.joints = tuple(joints)
        super().__init__(
            f"{where}: {', '.join(self.joints)} {'has' if len(self.joints) == 1 else 'have'} "
            "no limits (or a range of a turn or more) in the file: taken as -180 to 180 deg; "
            "give the measured range as limits (lerobot-find-joint-limits)"
        )

    def without(self, replaced: Mapping[str, set[str]]) -> FullTurnNote | None:
        """The note for the joints whose limits were not replaced later (see
        :func:`limits_replaced_recorded`), or None when every one was."""
        left = [j for j in self.joints if j not in replaced.get(self.source, set())]
        if len(left) == len(self.joints):
            return self
        return FullTurnNote(self.where, self.source, left) if left else None


_LIMITS_REPLACED: ContextVar[dict[str, set[str]] | None] = ContextVar(
    "limits_replaced", default=None
)


@contextlib.contextmanager
def limits_replaced_recorded() -> Iterator[dict[str, set[str]]]:
    """Record, while inside, which joints :meth:`Robot.with_limits` gives new limits:
    ``{robot source: {joint, ...}}``. The CLI loads a robot, then applies ``--limits`` or a
    task file's limits; a :class:`FullTurnNote` issued by the load is then reworded with
    :meth:`FullTurnNote.without`, so that it names no joint whose limits were given."""
    token = _LIMITS_REPLACED.set({})
    try:
        yield _LIMITS_REPLACED.get()  # type: ignore[misc]
    finally:
        _LIMITS_REPLACED.reset(token)


@dataclass(frozen=True, eq=False)
class Robot:
    """A loaded arm: its MuJoCo model, its kinematic chain and its joint limits.

    Attributes:
        name: built-in name, or the file's stem.
        source: "builtin:<name>" or the path of the file it was loaded from.
        model: the compiled MuJoCo model (collision geometry, the whole scene of the file).
        chain: the base-to-tool chain the planner computes with.
        lower: (5,) lower joint limits [rad].
        upper: (5,) upper joint limits [rad].
        T_world_base: (4, 4) pose of the robot base frame in the world (identity unless the
            arm sits on a mobile base).
        base_pose: (x [m], y [m], yaw [rad]) of a mobile base in the world, or None.
        conventions: how the model relates to its file: the tool frame and its approach
            axis, the file's joint names, the zero offsets (``q_file = q + offset``).
    """

    name: str
    source: str
    model: mujoco.MjModel = field(repr=False)
    chain: KinematicChain = field(repr=False)
    lower: np.ndarray
    upper: np.ndarray
    T_world_base: np.ndarray = field(repr=False)
    base_pose: tuple[float, float, float] | None = None
    conventions: Conventions | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        for attr in ("lower", "upper", "T_world_base"):
            a = np.array(getattr(self, attr), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, attr, a)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The names of the five chain joints: LeRobot's motor names (``arm_`` prefixed on
        the LeKiwi), also for a user's file whose own names differ (see ``conventions``)."""
        return self.chain.joint_names

    @property
    def tool_frame(self) -> str:
        return self.chain.tool_frame

    @property
    def base_frame(self) -> str:
        return self.chain.base_body

    def fk(self, q: np.ndarray) -> np.ndarray:
        """(N, 5) [rad] -> (N, 4, 4) ``T_base_tool``; see :func:`planner.kinematics.fk`."""
        return fk(self.chain, q)

    def fk_position_axis(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return fk_position_axis(self.chain, q)

    def joint_frames(self, q: np.ndarray) -> np.ndarray:
        return joint_frames(self.chain, q)

    def joint_index(self, name: str) -> int:
        """Index in the chain of a joint given by its name, its LeRobot role or its name in
        the user's file."""
        if name in self.joint_names:
            return self.joint_names.index(name)
        if name in JOINT_ROLES:
            return JOINT_ROLES.index(name)
        if self.conventions is not None and name in self.conventions.file_joint_names:
            return self.conventions.file_joint_names.index(name)
        raise JointLimitError(
            f"unknown joint {name!r} for robot {self.name!r}; joints are: "
            f"{', '.join(self.joint_names)}"
        )

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        return ((q >= self.lower - tol) & (q <= self.upper + tol)).all(axis=-1)

    def random_configurations(self, n: int, seed: int = 0) -> np.ndarray:
        """(n, 5) configurations drawn uniformly inside the joint limits [rad]."""
        rng = np.random.default_rng(seed)
        return rng.uniform(self.lower, self.upper, size=(n, 5))

    def with_limits(
        self, limits_deg: Mapping[str, tuple[float, float]], what: str = "joint limits"
    ) -> Robot:
        """A copy with some joint limits replaced (LeRobot degrees; names or roles).

        Limits that look like radians (:func:`planner.model.radians_hint`: every value
        within +-3.2 while the model's ranges are far wider) are still read as degrees,
        with a :class:`~planner.model.UnitsWarning` that says so, naming ``what``.
        """
        if not isinstance(limits_deg, Mapping):  # a str had no .items()
            raise JointLimitError(
                f"{what} must be a mapping {{joint: (min_deg, max_deg)}}, got the "
                f"{type(limits_deg).__name__} {limits_deg!r:.60}"
            )
        lower, upper = self.lower.copy(), self.upper.copy()
        given: list[float] = []
        joints: list[int] = []
        named: dict[int, str] = {}
        for name, bounds in limits_deg.items():
            i = self.joint_index(name)
            if i in named:  # a role and its prefixed name (shoulder_pan, arm_shoulder_pan)
                raise JointLimitError(
                    f"limits for joint {self.joint_names[i]!r} are given twice, as "
                    f"{named[i]!r} and {name!r}; keep one"
                )
            named[i] = name
            try:
                lo, hi = (float(b) for b in bounds)
            except (TypeError, ValueError):
                raise JointLimitError(
                    f"limits for {name!r} must be two numbers [min_deg, max_deg], got {bounds!r}"
                ) from None
            if not (math.isfinite(lo) and math.isfinite(hi)):
                raise JointLimitError(f"limits for {name!r} must be finite, got [{lo}, {hi}]")
            if lo >= hi:
                raise JointLimitError(
                    f"limits for {name!r}: min {lo:g} deg must be below max {hi:g} deg"
                )
            if hi - lo > 360.0 + 1e-9:
                raise JointLimitError(
                    f"limits for {name!r} span {hi - lo:g} deg; a joint turns at most 360 deg"
                )
            if max(abs(lo), abs(hi)) > 360.0:
                raise JointLimitError(
                    f"limits for {name!r} [{lo:g}, {hi:g}] deg lie beyond a full turn from "
                    "zero; LeRobot's joint angles are within -360..360 deg"
                )
            m_lo, m_hi = math.degrees(self.lower[i]), math.degrees(self.upper[i])
            if lo > m_hi + 1e-9 or hi < m_lo - 1e-9:
                raise JointLimitError(
                    f"limits for {name!r} [{lo:g}, {hi:g}] deg lie wholly outside the joint's "
                    f"range on this model ({m_lo:.1f}..{m_hi:.1f} deg): are they another "
                    "joint's, or in other units?"
                )
            lower[i], upper[i] = math.radians(lo), math.radians(hi)
            given += [lo, hi]
            joints += [i, i]
        hint = radians_hint(
            given, np.degrees(self.lower[joints]), np.degrees(self.upper[joints]), what
        )
        if hint is not None:
            warnings.warn(UnitsWarning(hint), stacklevel=2)
        record = _LIMITS_REPLACED.get()
        if record is not None:
            record.setdefault(self.source, set()).update(self.joint_names[i] for i in named)
        return Robot(
            self.name,
            self.source,
            self.model,
            self.chain,
            lower,
            upper,
            self.T_world_base,
            self.base_pose,
            self.conventions,
        )

    def with_base_pose(self, x: float, y: float, yaw: float) -> Robot:
        """A copy whose mobile base stands at (x [m], y [m], yaw [rad]) in the world."""
        if self.base_pose is None:
            raise TopologyError(f"robot {self.name!r} has no mobile base to move")
        for label, v in (("x", x), ("y", y), ("yaw", yaw)):
            if not math.isfinite(float(v)):
                raise JointLimitError(f"base pose {label} must be finite, got {v!r}")
        model = _copy_model(self.model)
        _set_base_pose(model, float(x), float(y), float(yaw))
        return Robot(
            self.name,
            self.source,
            model,
            self.chain,
            self.lower,
            self.upper,
            _body_pose_in_world(model, self.base_frame),
            (float(x), float(y), float(yaw)),
            self.conventions,
        )


def _copy_model(model: mujoco.MjModel) -> mujoco.MjModel:
    import copy

    return copy.deepcopy(model)


def _set_base_pose(model: mujoco.MjModel, x: float, y: float, yaw: float) -> None:
    bid = model.body("lekiwi_base").id
    model.body_pos[bid] = [x, y, 0.0]
    model.body_quat[bid] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def _body_pose_in_world(model: mujoco.MjModel, body: str) -> np.ndarray:
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    bid = model.body(body).id
    T = np.eye(4)
    T[:3, :3] = data.xmat[bid].reshape(3, 3)
    T[:3, 3] = data.xpos[bid]
    return T


def _root_base_note(model: mujoco.MjModel, chain, where: str) -> str | None:
    """A note when the base frame (the file's root link, no base frame given) is not the
    link the arm's first joint hangs from and lies away from it: targets are then read in
    a frame the user may not mean (a table link 0.75 m below the arm read every target
    0.75 m off)."""
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, chain.joint_names[0])
    if jid < 0:
        return None
    parent = int(model.body_parentid[int(model.jnt_bodyid[jid])])
    arm_base = model.body(parent).name
    if parent == 0 or arm_base == chain.base_body or not arm_base:
        return None
    T_root = _body_pose_in_world(model, chain.base_body)
    T_arm = _body_pose_in_world(model, arm_base)
    T = np.linalg.inv(T_root) @ T_arm
    moved = float(np.linalg.norm(T[:3, 3]))
    turned = math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(T[:3, :3]) - 1.0) / 2.0))))
    if moved < 1e-6 and turned < 1e-4:
        return None
    return (
        f"{where}: targets are read in the frame of the file's root link "
        f"{chain.base_body!r}, not of {arm_base!r} that the arm's first joint hangs from "
        f"({moved * 1000:.1f} mm and {turned:.1f} deg from it); give base_frame = "
        f'"{arm_base}" in a task file (load_robot(..., base_frame=...) in the library) to read them there'
    )


def _frame_names(model: mujoco.MjModel) -> list[str]:
    bodies = [model.body(i).name for i in range(1, model.nbody)]
    sites = [model.site(i).name for i in range(model.nsite)]
    return [n for n in sites + bodies if n]


def _limits_from_model(model: mujoco.MjModel, chain: KinematicChain):
    lower, upper = np.empty(5), np.empty(5)
    for i, name in enumerate(chain.joint_names):
        j = model.joint(name).id
        lo, hi = model.jnt_range[j]
        if model.jnt_limited[j] and hi - lo < 2 * math.pi:
            lower[i], upper[i] = lo, hi
        else:  # continuous, or a range of a turn or more: one full turn covers every
            # orientation (and keeps sampled angles and the analytic branches finite)
            lower[i], upper[i] = -math.pi, math.pi
    return lower, upper


# --------------------------------------------------------------------------- file loading


def read_xml(path: Path) -> Element:
    try:
        if not path.exists():
            raise RobotFileError(f"robot file not found: {path}")
        if not path.is_file():
            raise RobotFileError(f"robot file is not a regular file: {path}")
        size = path.stat().st_size
    except (OSError, ValueError) as exc:  # a name too long, a NUL byte in it
        raise RobotFileError(f"robot file {str(path)[:200]!r} cannot be opened ({exc})") from None
    if path.suffix.lower() == ".xacro":
        raise _xacro_error(path)
    if size > _MAX_FILE_BYTES:
        raise RobotFileError(
            f"{path}: {size} bytes is too large for a robot description "
            f"(limit {_MAX_FILE_BYTES} bytes)"
        )
    text = b""
    try:
        text = path.read_bytes()
        root = _parse_checked(text, path)
    except DefusedXmlException as exc:
        raise RobotFileError(
            f"{path}: rejected XML with a DTD, entities or external references ({type(exc).__name__})"
        ) from None
    except ParseError as exc:
        if b"xacro:" in text:  # xacro elements without the xacro namespace declared
            raise _xacro_error(path) from None
        raise RobotFileError(f"{path}: malformed XML ({exc})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise RobotFileError(f"{path}: cannot be read ({exc})") from None
    return root


# Bounds on a description, checked before MuJoCo's compiler sees it: its XML reader and
# compiler take time that grows faster than linearly in the number of attributes of an
# element and of bodies (5,000 bodies: seconds; 20,000: minutes), and the serialiser
# recurses once per level of nesting. A five-joint arm's description, scene included, is
# far inside them (the SO-101 URDF: 3 levels, 13 links, 200 elements).
_MAX_DEPTH = 100
_MAX_ELEMENTS = 20_000
_MAX_BODIES = 300
_MAX_ATTRIBUTES = 100
# attributes that hold names, types or paths rather than numbers
_TEXT_ATTRIBUTES = frozenset(
    "name class childclass type joint joint1 joint2 body body1 body2 site link parent child "
    "material mesh hfield texture target prefix file filename model plugin instance geom "
    "geom1 geom2 tendon actuator sensor objname refname version key value mode content_type "
    "builtin mark".split()
)
_NON_FINITE = frozenset({"nan", "inf", "infinity"})
# elements that make MuJoCo open another file (MJCF), and XInclude
_OUTSIDE = ("include", "model")
_XINCLUDE = "{http://www.w3.org/2001/XInclude}"
# MJCF elements that MuJoCo's compiler expands into many bodies, or a deformable: none
# belongs in an arm's description, and their counts multiply past every bound above
_GENERATORS = ("composite", "flexcomp")


def _xacro_error(path: Path) -> RobotFileError:
    return RobotFileError(
        f"{path}: this is a xacro file; expand it first: xacro {path} > robot.urdf "
        "(then give robot.urdf)"
    )


def _copies(element: Element) -> int:
    """How many copies of its children an MJCF ``<replicate>`` makes (1 for a count that
    is not a whole number: MuJoCo's compiler reports it)."""
    try:
        return max(int(element.get("count", "1")), 1)
    except ValueError:
        return 1


class _Chunks:
    """The document handed to the parser in pieces that double in size from 16 KiB,
    whatever it asks for: small pieces let a document over a bound stop early, and
    expat scans an unfinished token again with every piece, so fixed 16 KiB pieces
    (the stdlib's) made a 1 MB start tag cost 0.38 s against 0.13 s parsed whole."""

    def __init__(self, data: bytes) -> None:
        self._data = data
        self._at = 0
        self._size = 16 * 1024

    def read(self, _size: int = -1) -> bytes:
        piece = self._data[self._at : self._at + self._size]
        self._at += len(piece)
        self._size *= 2
        return piece


def _parse_checked(text: bytes, path: Path) -> Element:
    """Parse the document (no DTD, no entities), checking each element as the parser
    reaches it, so that a document over a bound is rejected without reading the rest
    (300,000 elements: 1.1 s to parse in full, then rejected): nesting deeper than
    _MAX_DEPTH, more than _MAX_ELEMENTS elements or _MAX_BODIES bodies/links (the copies
    an MJCF <replicate> makes counted), an element with more than _MAX_ATTRIBUTES
    attributes, a number that is not finite, an element that names another file, an MJCF
    <composite> or <flexcomp>, a xacro element or namespace."""
    depth = count = bodies = 0
    root_tag = None
    root = None
    # copies[-1]: how many times the open element is made, the <replicate> counts around it
    # multiplied (MuJoCo expands them at compile time: 20,000 copies of one body took
    # minutes)
    copies = [1]
    events = SafeET.iterparse(
        _Chunks(text),
        events=("start", "end", "start-ns"),
        forbid_dtd=True,
        forbid_entities=True,
    )
    for event, element in events:
        if event == "start-ns":
            if "xacro" in str(element[1]).lower():
                raise _xacro_error(path)
            continue
        if event == "end":
            depth -= 1
            copies.pop()
            continue
        depth += 1
        tag = element.tag if isinstance(element.tag, str) else ""
        if root is None:
            root, root_tag = element, tag
        made = copies[-1]
        copies.append(made * _copies(element) if tag == "replicate" else made)
        count += made
        if tag.startswith("{") and "xacro" in tag.lower():
            raise _xacro_error(path)
        if root_tag == "mujoco" and tag in _GENERATORS:
            raise RobotFileError(
                f"{path}: <{tag}> makes a grid of bodies or a deformable when MuJoCo compiles "
                "it; an arm's description (its scene included) needs none: remove it"
            )
        if depth > _MAX_DEPTH:
            raise RobotFileError(
                f"{path}: elements nested more than {_MAX_DEPTH} deep; a robot description "
                "needs far fewer levels"
            )
        replicated = " (counting the copies <replicate> makes)" if made > 1 else ""
        if count > _MAX_ELEMENTS:
            raise RobotFileError(
                f"{path}: more than {_MAX_ELEMENTS} XML elements{replicated}; a robot "
                "description for the planner has far fewer"
            )
        if tag in ("body", "link"):
            bodies += made
            if bodies > _MAX_BODIES:
                raise RobotFileError(
                    f"{path}: more than {_MAX_BODIES} bodies or links{replicated}; a "
                    "five-joint arm's description (its scene included) has far fewer"
                )
        if len(element.attrib) > _MAX_ATTRIBUTES:
            raise RobotFileError(
                f"{path}: <{tag[:40]}> has {len(element.attrib)} attributes; at most "
                f"{_MAX_ATTRIBUTES}"
            )
        if tag.startswith(_XINCLUDE) or (root_tag == "mujoco" and tag in _OUTSIDE):
            shown = "xi:include" if tag.startswith(_XINCLUDE) else tag
            raise RobotFileError(
                f"{path}: <{shown}> names an outside file; the planner reads only the given "
                "file (load the file that holds the robot itself)"
            )
        for key, value in element.attrib.items():
            if key in _TEXT_ATTRIBUTES:
                continue
            for token in value.split():
                if token.lower().lstrip("+-") in _NON_FINITE:
                    raise RobotFileError(
                        f"{path}: <{tag[:40]} {key[:40]}={value[:40]!r}>: {token[:20]!r} is "
                        "not a finite number"
                    )
    if root is None:  # iterparse raises on an empty document; kept for the type checker
        raise RobotFileError(f"{path}: malformed XML (no element)")
    return root


def _has_mesh(geometry_parent: Element) -> bool:
    return geometry_parent.find("./geometry/mesh") is not None


def prepare_urdf(root: Element) -> str:
    """Drop visuals and mesh collisions (the mesh files are not needed) and ask MuJoCo to
    keep every link as a body, so fixed tool frames such as gripper_frame_link survive."""
    for link in root.findall("link"):
        for visual in link.findall("visual"):
            link.remove(visual)
        for collision in link.findall("collision"):
            if _has_mesh(collision):
                link.remove(collision)
    for limit in root.findall("joint/limit"):
        lo, hi = _number(limit.get("lower"), 0.0), _number(limit.get("upper"), 0.0)
        if lo is not None and lo == hi:
            # MuJoCo ignores such a limit anyway, but warns on stderr and into a
            # MUJOCO_LOG.TXT in the working directory; load_robot reports it if it is an
            # arm joint.
            limit.attrib.pop("lower", None)
            limit.attrib.pop("upper", None)
    for old in root.findall("mujoco"):
        root.remove(old)
    mj = SubElement(root, "mujoco")
    SubElement(
        mj,
        "compiler",
        fusestatic="false",
        discardvisual="true",
        strippath="true",
        balanceinertia="true",
        boundmass="1e-6",
        boundinertia="1e-9",
    )
    return tostring(root, encoding="unicode")


def prepare_mjcf(root: Element, path: Path) -> str:
    """Strip mesh, height-field, skin and texture assets and the geoms that use them."""
    for parent in root.iter():
        for child in list(parent):
            tag = child.tag
            if tag in ("mesh", "hfield", "skin", "texture") and parent.tag == "asset":
                parent.remove(child)
            elif tag in ("geom", "site") and (
                child.get("type") in ("mesh", "hfield", "sdf")
                or child.get("mesh") is not None
                or child.get("hfield") is not None
            ):
                parent.remove(child)
            elif tag == "skin":
                parent.remove(child)
    for material in root.iter("material"):
        material.attrib.pop("texture", None)
    for geom_default in root.iter("geom"):
        if geom_default.get("type") == "mesh":  # a default class
            geom_default.attrib.pop("type")
    compiler = root.find("compiler")
    if compiler is None:
        compiler = Element("compiler")
        root.insert(0, compiler)
    for attr in ("meshdir", "texturedir", "assetdir"):
        compiler.attrib.pop(attr, None)
    compiler.set("boundmass", compiler.get("boundmass", "1e-6"))
    compiler.set("boundinertia", compiler.get("boundinertia", "1e-9"))
    return tostring(root, encoding="unicode")


_MAX_OFFSET_M = 1000.0
_MIN_LINK_M = 0.001  # upper arm and forearm, across the joint axis


def _check_equal_limits(
    chain: KinematicChain, file_limits: Mapping[str, tuple[float, float]], where: str
) -> None:
    for joint in chain.joint_names:
        lo, hi = file_limits.get(joint, (0.0, 1.0))
        if lo == hi:  # MuJoCo drops such a limit too; a chain joint cannot be locked
            raise JointLimitError(
                f"{where}: joint {joint!r} has equal lower and upper limits ({lo:g}); "
                "a joint of the arm needs lower < upper"
            )


def _check_chain_numbers(chain: KinematicChain, where: str) -> None:
    """The chain's fixed transforms must be finite and of a robot's size: a file with
    numbers such as 1e308 compiles, but its kinematics overflow to inf and NaN."""
    if not np.all(np.isfinite(chain.A)):
        raise RobotFileError(
            f"{where}: the chain from {chain.base_body!r} to {chain.tool_frame!r} has frame "
            "offsets or rotations that are not finite numbers"
        )
    largest = float(np.max(np.abs(chain.A[:, :3, 3])))
    if largest > _MAX_OFFSET_M:
        raise RobotFileError(
            f"{where}: a frame offset of {largest:.3g} m in the chain from "
            f"{chain.base_body!r} to {chain.tool_frame!r}; robot descriptions are in metres "
            f"and offsets up to {_MAX_OFFSET_M:g} m"
        )
    names = chain.joint_names
    labels = [
        f"{chain.base_body} to {names[0]}",
        *(f"{a} to {b}" for a, b in zip(names, names[1:], strict=False)),
        f"{names[-1]} to {chain.tool_frame}",
    ]
    millimetres = millimetre_lengths_error(np.linalg.norm(chain.A[:, :3, 3], axis=1), labels, where)
    if millimetres is not None:
        raise RobotFileError(millimetres)
    # The upper arm (lift -> elbow) and the forearm (elbow -> wrist_flex), each measured
    # across its joint's axis (the local z): the closed-form solve divides by them.
    for link, segment in (("upper arm", chain.A[2]), ("forearm", chain.A[3])):
        length = float(np.hypot(segment[0, 3], segment[1, 3]))
        if length < _MIN_LINK_M:
            raise RobotFileError(
                f"{where}: the {link} in the chain from {chain.base_body!r} to "
                f"{chain.tool_frame!r} is {1000 * length:.3g} mm long across its joint's "
                f"axis; the arm's links must be at least {1000 * _MIN_LINK_M:g} mm long"
            )


def _number(text: str | None, default: float) -> float | None:
    try:
        return default if text is None else float(text)
    except ValueError:
        return None  # not a number: MuJoCo's compiler reports it


def _file_limits(root: Element) -> list[tuple[str, float, float]]:
    """Joint limits as the file writes them (URDF <limit>, MJCF range): (name, lo, hi)."""
    limits = []
    for joint in root.iter("joint"):
        name = joint.get("name", "(unnamed)")
        if root.tag == "robot":
            limit = joint.find("limit")
            if joint.get("type") not in ("revolute", "prismatic") or limit is None:
                continue
            lo, hi = _number(limit.get("lower"), 0.0), _number(limit.get("upper"), 0.0)
        else:
            parts = (joint.get("range") or "").split()
            if len(parts) != 2:
                continue
            lo, hi = _number(parts[0], 0.0), _number(parts[1], 0.0)
        if lo is not None and hi is not None:
            limits.append((name, lo, hi))
    return limits


def _check_file_limits(limits: list[tuple[str, float, float]], where: str) -> None:
    # MuJoCo's URDF reader silently drops a limit whose lower bound is above its upper
    # bound (the joint would load as unlimited), so the file's own numbers are checked.
    for name, lo, hi in limits:
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise JointLimitError(
                f"{where}: joint {name!r} has a limit that is not a finite number "
                f"({lo:g}, {hi:g}); give finite limits, or make it a continuous joint"
            )
        if lo > hi:
            raise JointLimitError(
                f"{where}: joint {name!r} has its lower limit {lo:g} above its upper limit {hi:g}"
            )


def _file_angle_unit(root: Element) -> str:
    """How the file's joint ranges are read: ``urdf`` (radians), ``mjcf-radian`` or
    ``mjcf-degree`` (MJCF's default)."""
    if root.tag == "robot":
        return "urdf"
    angle = "degree"
    for compiler in root.iter("compiler"):
        angle = compiler.get("angle", angle)
    return "mjcf-radian" if angle.strip().lower() == "radian" else "mjcf-degree"


def _check_angle_units(
    model: mujoco.MjModel, chain: KinematicChain, root: Element, where: str
) -> None:
    """The arm joints' ranges must not look like the other angle unit
    (:func:`planner.model.mixups.angle_units_error`): degrees in a URDF, radians in an MJCF
    read in degrees. The ranges are the compiled ones (defaults applied), in the file's
    unit."""
    unit = _file_angle_unit(root)
    ranges = []
    for name in chain.joint_names:
        j = model.joint(name).id
        if model.jnt_limited[j]:
            lo, hi = (float(v) for v in model.jnt_range[j])
            if unit == "mjcf-degree":
                lo, hi = math.degrees(lo), math.degrees(hi)
            ranges.append((name, lo, hi))
    message = angle_units_error(ranges, unit, where)
    if message is not None:
        raise JointLimitError(message)
    _check_origin_angles(root, unit, where)


_TURN_TOL = 1e-6  # [rad] an orientation angle beyond a turn by more than this is refused


def _check_origin_angles(root: Element, unit: str, where: str) -> None:
    """Joint origins' orientation angles in radians (a URDF's ``rpy``; an MJCF's ``euler``
    under ``angle="radian"``) beyond a turn in size: degrees, most likely. ``rpy="0 90 0"``
    turned the tool 90 rad, its axis 26.6 deg off the roll axis, and the certified bounds
    of that arm did not hold."""
    if unit == "urdf":
        items = [
            (f"joint {j.get('name', '?')!r}", o.get("rpy"))
            for j in root.iter("joint")
            for o in j.findall("origin")
        ]
    elif unit == "mjcf-radian":
        items = [(f"body {b.get('name', '?')!r}", b.get("euler")) for b in root.iter("body")]
    else:
        return
    for what, text in items:
        if not text:
            continue
        try:
            values = [float(v) for v in text.split()]
        except ValueError:
            continue  # MuJoCo names the malformed attribute itself
        if any(math.isfinite(v) and abs(v) > 2.0 * math.pi + _TURN_TOL for v in values):
            attr = "rpy" if unit == "urdf" else "euler"
            as_rad = " ".join(f"{math.radians(v):.6g}" for v in values)
            raise RobotFileError(
                f'{where}: {what}: {attr}="{text.strip()}" is read in radians (the file\'s '
                f"unit) and turns more than a full turn: degrees? In radians they are {as_rad}; "
                "write those"
            )


def _compile(xml: str, where: str) -> mujoco.MjModel:
    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "unknown error"
        raise RobotFileError(f"{where}: MuJoCo could not compile it: {first}") from None


def _root_body_of(model: mujoco.MjModel, frame: str) -> str:
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, frame)
    b = int(model.site_bodyid[sid]) if sid >= 0 else model.body(frame).id
    while b != 0 and int(model.body_parentid[b]) != 0:
        b = int(model.body_parentid[b])
    return model.body(b).name


def _builtin_spec(spec: _Builtin) -> mujoco.MjSpec:
    models = resources.files("planner.model") / "builtin"
    main = mujoco.MjSpec.from_string((models / spec.file).read_text())
    if spec.arm_prefix:
        arm = mujoco.MjSpec.from_string((models / "so101.xml").read_text())
        main.attach(arm, prefix=spec.arm_prefix, site=main.site("arm_mount"))
    return main


def _file_spec(root: Element, path: Path, conventions: Conventions | None) -> mujoco.MjSpec:
    """A spec of a user's file: meshes and visuals stripped, the conventions applied."""
    xml = prepare_urdf(root) if root.tag == "robot" else prepare_mjcf(root, path)
    if conventions is not None:
        rename_joints(root, conventions.renames)
        xml = tostring(root, encoding="unicode")
    try:
        spec = mujoco.MjSpec.from_string(xml)
    except ValueError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "unknown error"
        raise RobotFileError(f"{path}: MuJoCo could not read it: {first}") from None
    if conventions is not None:
        apply_to_spec(spec, conventions)
    return spec


def robot_spec(robot: Robot) -> mujoco.MjSpec:
    """A fresh MuJoCo spec of the robot's description as :func:`load_robot` compiled it: a
    built-in's file, or a user's file with meshes and visuals stripped and its conventions
    applied (LeRobot joint names, zero offsets, the tool site of a non-z tool axis), so
    that a scene built from it has the robot's joint names, angles and tool frame.

    Raises:
        RobotFileError: the file cannot be read again.
    """
    if robot.source.startswith("builtin:"):
        return _builtin_spec(BUILTIN_ROBOTS[robot.source.split(":", 1)[1]])
    path = Path(robot.source)
    return _file_spec(read_xml(path), path, robot.conventions)


def _compile_spec(spec: mujoco.MjSpec, where: str) -> mujoco.MjModel:
    try:
        return spec.compile()
    except ValueError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "unknown error"
        raise RobotFileError(f"{where}: MuJoCo could not compile it: {first}") from None


def require_robot(robot) -> Robot:
    """``robot`` if it is a :class:`Robot`, else a one-line :class:`InputError` (a name or a
    path given where a loaded robot is read: ``load_robot`` it first)."""
    return require_loaded(robot, Robot, "load_robot")


def load_robot(
    robot: str | Path,
    tool_frame: str | None = None,
    *,
    base_frame: str | None = None,
    limits: Mapping[str, tuple[float, float]] | None = None,
    base_pose: tuple[float, float, float] | None = None,
    tool_axis: str | None = None,
    joint_names: Mapping[str, str] | None = None,
    zero: str | None = None,
    zero_offsets_deg: Mapping[str, float] | Sequence[float] | None = None,
) -> Robot:
    """Load a built-in robot by name or a user's URDF/MJCF file.

    A user's file is brought into the planner's conventions (see
    :mod:`planner.model.conventions`): LeRobot joint names, LeRobot degrees, the tool
    frame's approach axis as z. What is chosen on the user's behalf is issued as a
    :class:`~planner.model.conventions.ConventionNote` warning and kept in
    ``robot.conventions``.

    Args:
        robot: a built-in name (``so101``, ``so100``, ``koch``, ``lekiwi``) or a path to a
            ``.urdf`` or ``.xml`` (MJCF) file. Mesh files it names need not exist.
        tool_frame: site or body (URDF link) that is the tool frame. Built-ins have one;
            for files it defaults to the first site or body with a known tool-frame name
            (tool, gripper_frame_link, gripperframe, gripper_tcp, tcp, ...).
        base_frame: body (URDF link) that is the robot base frame; defaults to the root
            body of the tool's tree.
        limits: joint limits to replace, ``{joint: (min_deg, max_deg)}`` in LeRobot degrees;
            joints by name, LeRobot role (``shoulder_pan``...) or the file's name.
        base_pose: (x [m], y [m], yaw [rad]) of a mobile base (LeKiwi) in the world.
        tool_axis: the tool frame's axis that is the approach axis: ``x``, ``y``, ``z``
            (default), ``-x``, ``-y``, ``-z``; it must run along the wrist_roll axis.
        joint_names: ``{LeRobot name: file name}`` for the arm joints (default: LeRobot's
            names if the file has them, else by their place in the chain).
        zero: ``auto`` (default), ``file`` or ``middle``: where LeRobot's zero lies.
        zero_offsets_deg: the file's joint angles at LeRobot's zero, ``{joint: deg}`` or five
            numbers in LeRobot order: ``q_deg = q_file_deg - offset``.

    Raises:
        UnknownRobot, RobotFileError, UnknownFrame (NoToolFrame when none is given or
        found), TopologyError, JointLimitError, ConventionError (ToolAxisError when the
        approach axis is another of the frame's axes).
    """
    if isinstance(robot, Robot):  # "robot file not found: Robot(name=..., ...)"
        raise InputError(
            f"robot {robot.name!r} is already loaded; pass it on as it is (load_robot takes a "
            "name or a file)"
        )
    if not isinstance(robot, (str, os.PathLike)):
        raise InputError(
            f"robot must be a built-in name or a file path, got the {type(robot).__name__} "
            f"{robot!r:.60}"
        )
    if isinstance(robot, str) and robot not in BUILTIN_ROBOTS and not _is_file(robot):
        builtin, note = resolve_robot_name(robot)  # LeRobot's names, SO-101, ...
        if builtin is not None:
            warnings.warn(ConventionNote(note), stacklevel=2)
            robot = builtin
    with _mujoco_warnings_collected():
        robot_ = _load_robot(
            robot,
            tool_frame,
            base_frame,
            limits,
            base_pose,
            dict(
                tool_axis=tool_axis,
                joint_names=joint_names,
                zero=zero,
                zero_offsets_deg=zero_offsets_deg,
            ),
        )
    for note in robot_.conventions.notes if robot_.conventions is not None else ():
        warnings.warn(ConventionNote(note), stacklevel=2)
    return robot_


def _is_file(name: str) -> bool:
    try:
        return Path(name).exists()
    except (OSError, ValueError):  # a name too long to be a path, a NUL byte
        return False


_WARNINGS_LOCK = threading.Lock()


@contextlib.contextmanager
def _mujoco_warnings_collected() -> Iterator[list[str]]:
    """Collect MuJoCo's warnings instead of letting it print them and append them to a
    MUJOCO_LOG.TXT in the working directory (its default, on a user's odd inertia or
    NaN): loading a description writes no file."""
    collected: list[str] = []
    with _WARNINGS_LOCK:
        previous = mujoco.get_mju_user_warning()
        mujoco.set_mju_user_warning(collected.append)
        try:
            yield collected
        finally:
            mujoco.set_mju_user_warning(previous)


def _guess_tool_frame(frames: list[str]) -> str | None:
    """The first frame with a known tool-frame name (case ignored; sites before bodies)."""
    for guess in KNOWN_TOOL_FRAMES:
        for frame in frames:
            if frame.lower() == guess:
                return frame
    return None


def _checked_chain(model: mujoco.MjModel, tool: str, base: str, where: str) -> KinematicChain:
    frames = _frame_names(model)
    if tool not in frames:
        raise UnknownFrame(tool, frames, where)
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, base) < 0:
        bodies = [model.body(i).name for i in range(1, model.nbody)]
        raise UnknownFrame(base, bodies, where)
    try:
        chain = extract_chain(model, tool, base)
    except TopologyError as exc:
        raise TopologyError(f"{where}: {exc}") from None
    for j, adr in enumerate(chain.qpos_adr):
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, chain.joint_names[j]) < 0:
            raise RobotFileError(
                f"{where}: joint {j + 1} of the chain (qpos {adr}) has no name; name the "
                "arm's five joints (the planner reports and overrides them by name)"
            )
    _check_chain_numbers(chain, where)
    return chain


def _load_robot(
    robot: str | Path,
    tool_frame: str | None,
    base_frame: str | None,
    limits: Mapping[str, tuple[float, float]] | None,
    base_pose: tuple[float, float, float] | None,
    asked: dict,
) -> Robot:
    name = str(robot)
    if name in BUILTIN_ROBOTS:
        spec = BUILTIN_ROBOTS[name]
        given = [
            k for k, v in asked.items() if v is not None and not (k == "tool_axis" and v == "z")
        ]
        if given:
            raise ConventionError(
                f"built-in robot {name!r} has LeRobot's joint names, zero and tool axis; "
                f"{given[0]} goes with a user's file",
                given[0],
            )
        model = _compile_spec(_builtin_spec(spec), f"built-in robot {name!r}")
        source = f"builtin:{name}"
        where = f"built-in robot {name!r}"
        chain = _checked_chain(
            model, tool_frame or spec.tool_frame, base_frame or spec.base_body, where
        )
        conventions = builtin_conventions(chain.tool_frame, chain.joint_names)
    else:
        try:
            looks_like_path = any(ch in name for ch in "/\\.") or Path(name).exists()
        except (OSError, ValueError):  # a name too long to be a path, a NUL byte
            looks_like_path = True
        if not looks_like_path:
            raise UnknownRobot(name, BUILTIN_ROBOTS, unknown_robot_hint(name))
        path = Path(name)
        root = read_xml(path)
        if root.tag not in ("robot", "mujoco"):
            raise RobotFileError(
                f"{path}: root element <{root.tag}> is neither <robot> (URDF) nor <mujoco> (MJCF)"
            )
        if root.tag == "robot":  # MuJoCo drops a repeated joint name without a word
            for kind in ("link", "joint"):
                counts = Counter(e.get("name") for e in root.findall(kind))
                twice = next((n for n, c in counts.items() if c > 1), None)
                if twice is not None:
                    raise RobotFileError(
                        f"{path}: {counts[twice]} {kind}s are named {str(twice)[:80]!r}; "
                        f"each {kind} of a URDF needs a name of its own"
                    )
        file_limits = _file_limits(root)
        _check_file_limits(file_limits, str(path))
        file_limits_by_name = {n: (lo, hi) for n, lo, hi in file_limits}
        xml = prepare_urdf(root) if root.tag == "robot" else prepare_mjcf(root, path)
        model = _compile(xml, str(path))
        source = str(path)
        name = path.stem
        where = str(path)
        frames = _frame_names(model)
        chosen = "given"
        if tool_frame is None:
            tool = _guess_tool_frame(frames)
            if tool is None:
                raise NoToolFrame(frames, where, KNOWN_TOOL_FRAMES)
            chosen = "known name"
        else:
            tool = tool_frame
        base = base_frame or (_root_body_of(model, tool) if tool in frames else "")
        chain = _checked_chain(model, tool, base, where)
        _check_equal_limits(chain, file_limits_by_name, where)
        _check_angle_units(model, chain, root, where)
        conventions = resolve_conventions(model, chain, where, tool_frame_chosen=chosen, **asked)
        if conventions.changes_model:
            model = _compile_spec(_file_spec(root, path, conventions), where)
            tool = conventions.tool_site.name if conventions.tool_site else tool
            chain = _checked_chain(model, tool, base, where)
            if chain.joint_names != conventions.model_joint_names:
                raise RobotFileError(
                    f"{where}: the arm's joints could not be renamed to LeRobot's names "
                    f"(they are {', '.join(chain.joint_names)} after renaming); rename them "
                    "in the file"
                )

        if base_frame is None:  # the file's root link is the base frame: say so if unusual
            note = _root_base_note(model, chain, where)
            if note is not None:
                conventions = replace(conventions, notes=(*conventions.notes, note))

    lower, upper = _limits_from_model(model, chain)
    if np.any(lower >= upper):
        bad = chain.joint_names[int(np.argmax(lower >= upper))]
        raise JointLimitError(f"{where}: joint {bad!r} has its lower limit above its upper limit")
    has_base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "lekiwi_base") >= 0
    result = Robot(
        name,
        source,
        model,
        chain,
        lower,
        upper,
        _body_pose_in_world(model, chain.base_body),
        (0.0, 0.0, 0.0) if has_base else None,
        conventions,
    )
    if limits:
        result = result.with_limits(limits)
    full = [
        n
        for n, lo, hi in zip(result.joint_names, result.lower, result.upper, strict=True)
        if lo == -math.pi and hi == math.pi
    ]
    if full and not source.startswith("builtin:"):
        warnings.warn(FullTurnNote(where, source, full), stacklevel=3)
    if base_pose is not None:
        result = result.with_base_pose(*_checked_base_pose(base_pose))
    return result


def _checked_base_pose(base_pose) -> tuple[float, float, float]:
    """(x [m], y [m], yaw [rad]) as floats, or a one-line error: three finite numbers, the
    position within :data:`~planner.model.mixups.MAX_WORLD_DISTANCE_M` of the origin (millimetres, most likely) and the
    yaw within a turn (degrees, most likely: ``planner base`` prints the yaw in degrees,
    and -89.9 read as radians turned the base by -110.9 deg)."""
    try:
        x, y, yaw = (float(v) for v in base_pose)
    except (TypeError, ValueError):
        raise JointLimitError(
            f"base_pose must be three numbers (x [m], y [m], yaw [rad]), got {base_pose!r}"
        ) from None
    far = millimetres_hint(
        (x, y),
        math.hypot(x, y),
        "base_pose",
        origin="the world origin",
        bound_m=MAX_WORLD_DISTANCE_M,
    )
    if far is not None:
        raise JointLimitError(far)
    if math.isfinite(yaw) and abs(yaw) > 2.0 * math.pi + 1e-9:
        raise JointLimitError(
            f"base_pose yaw {yaw:g} is more than a turn in radians: the yaw is in radians "
            f"(degrees, most likely: {yaw:g} deg is {math.radians(yaw):.6g} rad)"
        )
    return x, y, yaw
