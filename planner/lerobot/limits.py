"""Joint limits measured on the real arm with ``lerobot-find-joint-limits``.

That script teleoperates the follower for a while, then prints the extremes it saw::

    # End Effector Bounds (x, y, z):
    max_ee = [0.4213, 0.3102, 0.4017]
    min_ee = [-0.0831, -0.3098, 0.0112]

    # Joint Position Limits (radians):
    max_pos = [97.1, 95.3, 96.2, 99.0, 158.2, 43.1]
    min_pos = [-98.5, -101.0, -96.9, -97.3, -160.0, 1.2]

The ``*_pos`` values are the robot's observation values, in LeRobot motor order
(shoulder_pan, shoulder_lift, elbow_flex, wrist_flex, wrist_roll, gripper) and in the
robot's units: degrees for SO arms (``use_degrees=True``; the script's "(radians)" label
notwithstanding), ``range_m100_100`` for a Koch left at ``use_degrees=False``, and 0..100
for the gripper. The ``*_ee`` values are the position [m] of the ``--target_frame_name``
frame in the base frame of the URDF the script was given.

Those four lines are valid TOML, so a limits file can be the pasted output. The other
form names each joint (TOML or JSON with the same keys)::

    units = "degrees"              # or "range_m100_100", which needs a calibration:
    # calibration = "my_follower.json"   (relative to this file)
    # robot = "koch"               # the robot type whose bus conventions apply (a user's
    #                                robot file: default the SO arms' Feetech bus)

    [joints]                       # [min, max] per motor, LeRobot names
    shoulder_pan = [-98.5, 97.1]
    wrist_roll = [-160.0, 158.2]
    gripper = [1.2, 43.1]          # kept, not applied (the gripper is not a chain joint)

    [tool]                         # optional
    min = [-0.0831, -0.3098, 0.0112]
    max = [0.4213, 0.3102, 0.4017]
    frame = "gripper_frame_link"   # optional: which frame the script measured

Normalised values are turned into LeRobot degrees with the calibration file
(:mod:`planner.lerobot.units`); the joints then replace the model's limits through
:meth:`planner.model.robot.Robot.with_limits`. The tool-point bounds are read, checked and kept
(:attr:`MeasuredLimits.tool_min_m`, :attr:`MeasuredLimits.tool_max_m`).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planner.errors import JointLimitError
from planner.io import (
    DocumentError,
    check_tree,
    decode_utf8,
    parse_json,
    parse_toml,
    path_kind,
    read_bounded,
)
from planner.lerobot.calibration import Calibration, load_calibration
from planner.lerobot.errors import CalibrationError, LimitsFileError
from planner.lerobot.units import LeRobotUnits, NormMode, raw_to_value, value_to_raw
from planner.model import JOINT_ROLES, ConventionNote, Robot, resolve_robot_name

__all__ = ["MeasuredLimits", "load_limits", "parse_limits"]

_KEYS = (
    "units",
    "calibration",
    "robot",
    "joints",
    "tool",
    "min_pos",
    "max_pos",
    "min_ee",
    "max_ee",
)
_MOTOR_ORDER = (*JOINT_ROLES, "gripper")
_MAX_FILE_BYTES = 1_000_000
_MAX_VALUE = 1e6  # degrees, -100..100 units, metres: larger values are typos or hostile


def _is_gripper(name: str) -> bool:
    return name == "gripper" or name.endswith("_gripper")


@dataclass(frozen=True)
class MeasuredLimits:
    """Limits measured on the real arm.

    Attributes:
        joints: ``{motor: (min, max)}`` for the arm motors (LeRobot motor names or roles),
            in :attr:`units`.
        units: the unit mode of :attr:`joints` (``DEGREES`` or ``RANGE_M100_100``).
        calibration: the calibration that turns normalised :attr:`joints` into degrees.
        gripper: the gripper's measured (min, max) in its 0..100 units, or None.
        tool_min_m: (3,) lowest x, y, z [m] the tool point reached (URDF base frame), or None.
        tool_max_m: (3,) highest x, y, z [m], or None.
        tool_frame: the frame whose origin the tool bounds are of, when the file says.
        source: the file they came from.
        robot_type: the built-in robot type whose bus conventions turn normalised values
            into degrees (``robot = "koch"`` in the file), or None: the robot's own (a
            user's file: the Feetech bus of the SO arms, said in a note).
    """

    joints: Mapping[str, tuple[float, float]]
    units: NormMode = NormMode.DEGREES
    calibration: Calibration | None = field(default=None, repr=False)
    gripper: tuple[float, float] | None = None
    tool_min_m: np.ndarray | None = field(default=None, repr=False)
    tool_max_m: np.ndarray | None = field(default=None, repr=False)
    tool_frame: str | None = None
    source: str = "<dict>"
    robot_type: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "joints", dict(self.joints))
        object.__setattr__(self, "units", NormMode.parse(self.units))
        for attr in ("tool_min_m", "tool_max_m"):
            v = getattr(self, attr)
            if v is not None:
                a = np.array(v, dtype=float)
                a.setflags(write=False)
                object.__setattr__(self, attr, a)
        if self.units is not NormMode.DEGREES and self.calibration is None:
            raise LimitsFileError(
                f"limits {self.source} are in {self.units.value}; turning them into degrees "
                'needs the calibration file: add calibration = "FILE.json" to the limits file'
            )

    def joints_deg(self, robot: Robot) -> dict[str, tuple[float, float]]:
        """The arm limits in LeRobot degrees, keyed as in the file.

        Normalised limits go through the calibration with the conventions of the robot's
        bus (:class:`~planner.lerobot.units.LeRobotUnits`); an inverted motor swaps min and
        max.
        """
        builtin = robot.source.startswith("builtin:")
        if self.robot_type is not None and builtin and self.robot_type != robot.name:
            raise LimitsFileError(
                f"limits {self.source} are for robot {self.robot_type!r} (its robot key), "
                f"not {robot.name!r}; give the limits measured on this robot"
            )
        if self.units is NormMode.DEGREES:
            return dict(self.joints)
        if self.robot_type is None and not builtin:
            warnings.warn(
                ConventionNote(
                    f"limits {self.source}: normalised values turned into degrees with the "
                    "Feetech bus convention of the SO arms and LeKiwi (drive_mode 1 inverts "
                    f"a motor) for {robot.source}; for a Koch (Dynamixel bus) add "
                    'robot = "koch" to the limits file'
                ),
                stacklevel=2,
            )
        try:
            units = LeRobotUnits.for_robot(
                robot, self.units, self.calibration, robot_type=self.robot_type
            )
            out = {}
            for name, (lo, hi) in self.joints.items():
                j = robot.joint_index(name)
                cal = self.calibration[units.motors[j]]  # type: ignore[index]
                kw = {"max_res": units.max_res, "apply_drive_mode": units.apply_drive_mode}
                raw = value_to_raw(np.array([lo, hi]), cal, self.units, **kw)
                a, b = raw_to_value(raw, cal, NormMode.DEGREES, **kw)
                out[name] = (float(min(a, b)), float(max(a, b)))
        except (CalibrationError, JointLimitError) as exc:
            raise LimitsFileError(f"limits {self.source}: {exc}") from None
        return out

    def apply(self, robot: Robot) -> Robot:
        """A copy of ``robot`` whose joint limits are the measured ones (others kept).

        Raises:
            LimitsFileError: a joint name the robot does not have, or invalid bounds.
        """
        limits = self.joints_deg(robot)
        try:
            return robot.with_limits(limits, f"limits {self.source}")
        except JointLimitError as exc:
            raise LimitsFileError(f"limits {self.source}: {exc}") from None


def _shown(value: Any) -> str:
    """A value for a message: short, one line."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _pair(value: Any, where: str) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise LimitsFileError(f"{where} must be [min, max], got {_shown(value)}")
    lo, hi = (_number(v, where) for v in value)
    if lo > hi:
        raise LimitsFileError(f"{where}: min {lo:g} is above max {hi:g}")
    return lo, hi


def _number(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise LimitsFileError(f"{where} must hold finite numbers, got {_shown(v)}")
    if isinstance(v, int) and abs(v) > _MAX_VALUE:
        raise LimitsFileError(f"{where}: {v:.3g} is too large (at most {_MAX_VALUE:g} in size)")
    if not math.isfinite(v) or abs(v) > _MAX_VALUE:
        raise LimitsFileError(
            f"{where} must hold finite numbers of at most {_MAX_VALUE:g}, got {v!r}"
        )
    return float(v)


def _vector(value: Any, n: tuple[int, ...], where: str) -> list[float]:
    if not isinstance(value, (list, tuple)) or len(value) not in n:
        counts = " or ".join(str(k) for k in n)
        raise LimitsFileError(f"{where} must be a list of {counts} numbers, got {_shown(value)}")
    return [_number(v, where) for v in value]


_CALIBRATION_KEYS = ("id", "drive_mode", "homing_offset", "range_min", "range_max")


def _other_shape(data: Mapping[str, Any], unknown: list, source: str) -> str | None:
    """The error for two files often given as limits: a LeRobot calibration file (per motor
    id, drive_mode, homing_offset, range_min, range_max) and a bare ``{joint: [min, max]}``
    map without its ``joints`` table; None for anything else."""
    if not unknown:
        return None
    values = [data[k] for k in unknown]
    if all(isinstance(v, Mapping) for v in values) and any(
        "homing_offset" in v or ("range_min" in v and "range_max" in v) for v in values
    ):
        name = Path(source).name if source != "<dict>" else "FILE.json"
        return (
            f"limits {source} is a LeRobot calibration file ({', '.join(_CALIBRATION_KEYS)} "
            "per motor), not joint limits: give limits in degrees (a [joints] table, or the "
            "lines lerobot-find-joint-limits prints), or for limits in -100..100 a limits "
            f'file with units = "range_m100_100", calibration = "{name}" and a [joints] table'
        )
    if all(isinstance(v, (list, tuple)) and len(v) == 2 for v in values):
        shown = ", ".join(str(k)[:40] for k in unknown[:3]) + (" ..." if len(unknown) > 3 else "")
        return (
            f"limits {source}: {shown} at the top level; joint limits go in a joints table: "
            'a [joints] line above them in TOML, {"joints": {"shoulder_pan": [min, max], '
            "...}} in JSON"
        )
    return None


def parse_limits(
    data: Mapping[str, Any],
    source: str = "<dict>",
    *,
    calibration: Calibration | None = None,
    base_dir: Path | None = None,
) -> MeasuredLimits:
    """Validate a parsed limits file (see the module docstring for its two forms).

    Args:
        data: the parsed TOML or JSON object.
        source: where it came from, for messages.
        calibration: the robot's calibration, for normalised units (else the file's
            ``calibration`` key is read, relative to ``base_dir``).
        base_dir: the folder relative paths in the file start from.
    """
    if not isinstance(data, Mapping):
        raise LimitsFileError(f"limits {source} must be a table/object, got {type(data).__name__}")
    try:
        check_tree(dict(data))  # a document parsed elsewhere gets the bounds of the files
    except DocumentError as exc:
        raise LimitsFileError(f"limits {source}: {exc}") from None
    unknown = [k for k in data if k not in _KEYS]
    shape = _other_shape(data, unknown, source)
    if shape is not None:
        raise LimitsFileError(shape)
    if unknown:
        raise LimitsFileError(
            f"limits {source}: unknown key {_shown(unknown[0])}; keys are: {', '.join(_KEYS)}"
        )
    try:
        mode = NormMode.parse(data.get("units", "degrees"))
    except CalibrationError as exc:
        raise LimitsFileError(f"limits {source}: {exc}") from None
    if mode is NormMode.RANGE_0_100:
        raise LimitsFileError(
            f"limits {source}: units must be degrees or range_m100_100 (the gripper's 0..100 "
            "is implied)"
        )
    if calibration is None and "calibration" in data:
        if not isinstance(data["calibration"], str):
            raise LimitsFileError(
                f"limits {source}: calibration must be a file name (a string), got "
                f"{_shown(data['calibration'])}"
            )
        cal_path = Path(data["calibration"]).expanduser()
        if not cal_path.is_absolute() and base_dir is not None:
            cal_path = base_dir / cal_path
        try:
            calibration = load_calibration(cal_path)
        except CalibrationError as exc:
            raise LimitsFileError(f"limits {source}: {exc}") from None

    robot_type = None
    if "robot" in data:
        given = data["robot"]
        robot_type = resolve_robot_name(given)[0] if isinstance(given, str) else None
        if robot_type is None:
            raise LimitsFileError(
                f"limits {source}: robot must be a built-in robot type (so101, so100, koch, "
                f"lekiwi; LeRobot's koch_follower ... too), got {_shown(given)}"
            )

    named = "joints" in data
    flat = "min_pos" in data or "max_pos" in data
    if named and flat:
        raise LimitsFileError(
            f"limits {source}: give either a [joints] table or min_pos/max_pos lists, not both"
        )
    pairs: dict[str, tuple[float, float]] = {}
    if named:
        joints = data["joints"]
        if not isinstance(joints, Mapping) or not joints:
            raise LimitsFileError(f"limits {source}: [joints] must map motor names to [min, max]")
        for name, value in joints.items():
            pairs[str(name)] = _pair(value, f"limits {source}: joints.{str(name)[:60]}")
    elif flat:
        if "min_pos" not in data or "max_pos" not in data:
            raise LimitsFileError(f"limits {source}: min_pos and max_pos go together")
        lo = _vector(data["min_pos"], (5, 6), f"limits {source}: min_pos")
        hi = _vector(data["max_pos"], (5, 6), f"limits {source}: max_pos")
        if len(lo) != len(hi):
            raise LimitsFileError(
                f"limits {source}: min_pos has {len(lo)} values but max_pos has {len(hi)}"
            )
        # five values when the gripper was left out
        for name, a, b in zip(_MOTOR_ORDER, lo, hi, strict=False):
            pairs[name] = _pair([a, b], f"limits {source}: {name} (min_pos/max_pos)")
    else:
        raise LimitsFileError(
            f"limits {source} has no joint limits: give a [joints] table or the min_pos/max_pos "
            "lines printed by lerobot-find-joint-limits"
        )

    joints = {name: pair for name, pair in pairs.items() if not _is_gripper(name)}
    grippers = [pair for name, pair in pairs.items() if _is_gripper(name)]
    gripper = grippers[0] if grippers else None

    tool_min = tool_max = None
    tool_frame = None
    if "tool" in data and ("min_ee" in data or "max_ee" in data):
        raise LimitsFileError(f"limits {source}: give either [tool] or min_ee/max_ee, not both")
    if "tool" in data:
        tool = data["tool"]
        if not isinstance(tool, Mapping) or "min" not in tool or "max" not in tool:
            raise LimitsFileError(
                f"limits {source}: [tool] needs min = [x, y, z] and max = [x, y, z]"
            )
        extra = [k for k in tool if k not in ("min", "max", "frame")]
        if extra:
            raise LimitsFileError(
                f"limits {source}: unknown key tool.{str(extra[0])[:60]}; keys are: min, max, frame"
            )
        tool_min = _vector(tool["min"], (3,), f"limits {source}: tool.min")
        tool_max = _vector(tool["max"], (3,), f"limits {source}: tool.max")
        tool_frame = str(tool["frame"]) if "frame" in tool else None
    elif "min_ee" in data or "max_ee" in data:
        if "min_ee" not in data or "max_ee" not in data:
            raise LimitsFileError(f"limits {source}: min_ee and max_ee go together")
        tool_min = _vector(data["min_ee"], (3,), f"limits {source}: min_ee")
        tool_max = _vector(data["max_ee"], (3,), f"limits {source}: max_ee")
    if tool_min is not None and tool_max is not None:
        for axis, a, b in zip("xyz", tool_min, tool_max, strict=True):
            if a > b:
                raise LimitsFileError(
                    f"limits {source}: tool {axis} min {a:g} m is above max {b:g} m"
                )
    return MeasuredLimits(
        joints, mode, calibration, gripper, tool_min, tool_max, tool_frame, source, robot_type
    )


def load_limits(path: str | Path, *, calibration: Calibration | None = None) -> MeasuredLimits:
    """Read a limits file (``.toml`` or ``.json``; see the module docstring).

    Raises:
        LimitsFileError: missing or malformed file, unknown keys, bad bounds, normalised
            units without a calibration.
    """
    p = Path(path).expanduser()
    kind, detail = path_kind(p)
    if kind == "missing":
        raise LimitsFileError(f"limits file not found: {p}")
    if kind == "bad_name":
        raise LimitsFileError(f"limits file {str(p)[:200]!r} cannot be opened ({detail})")
    if kind != "file":
        raise LimitsFileError(f"limits file {p} is not a regular file")
    suffix = p.suffix.lower()
    if suffix not in (".json", ".toml"):
        raise LimitsFileError(
            f"{p}: a limits file is .toml or .json, got {suffix or 'no suffix'!r}"
        )
    try:
        text = decode_utf8(read_bounded(p, _MAX_FILE_BYTES, "a limits file"))
        data = parse_json(text) if suffix == ".json" else parse_toml(text)
    except DocumentError as exc:
        raise LimitsFileError(f"{p}: {exc}") from None
    except OSError as exc:
        raise LimitsFileError(f"{p}: cannot be read ({exc.strerror})") from None
    return parse_limits(data, str(p), calibration=calibration, base_dir=p.parent)
