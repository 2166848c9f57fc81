r"""LeRobot's joint units and the planner's radians.

LeRobot reads each motor's raw position (encoder steps; a 12-bit Feetech STS3215 or
Dynamixel XL430/XL330 has ``max_res = 4096 - 1 = 4095``) and reports it in one of three
modes (``lerobot.motors.MotorNormMode``), computed in ``MotorsBus._normalize`` from the
motor's calibration (``m = range_min``, ``M = range_max``, ``d = drive_mode``):

``DEGREES`` (``"degrees"``)::

    deg = (raw - (m + M) / 2) * 360 / max_res

  Zero is the middle of the calibrated range. Not clamped; ``drive_mode`` is not applied.

``RANGE_M100_100`` (``"range_m100_100"``)::

    n = (clip(raw, m, M) - m) / (M - m) * 200 - 100        (negated when inverted)

``RANGE_0_100`` (``"range_0_100"``, the gripper in every arm)::

    n = (clip(raw, m, M) - m) / (M - m) * 100              (100 - n when inverted)

"Inverted" means ``drive_mode == 1`` on a bus that applies it: ``FeetechMotorsBus``
(SO-100, SO-101, LeKiwi) does, ``DynamixelMotorsBus`` (Koch v1.1) does not (the servo's
own Drive_Mode register reverses it in hardware). ``homing_offset`` lives in the servo and
never enters these formulas.

Eliminating ``raw`` gives the link between the normalised modes and degrees (inside the
calibrated range)::

    deg = n' * (M - m) * 1.8 / max_res                   n' = -n if inverted else n
    deg = (n' / 100 - 1/2) * (M - m) * 360 / max_res      n' = 100 - n if inverted else n

and the planner's angle is ``q = deg * pi / 180``: the built-in models put each joint's
zero at LeRobot's degree-mode zero and turn it the same way, as LeRobot's own kinematics
does when it feeds ``np.deg2rad(deg)`` to ``so101_new_calib.urdf``. :meth:`LeRobotUnits.for_robot`
defaults to degrees for SO arms and LeKiwi and to ``range_m100_100`` for Koch (which needs
the calibration file to become an angle); which mode a recording holds depends on the
lerobot release that made it (:mod:`planner.lerobot.robot_types`).

The conversions here are continuous: no clamping and no rounding to whole steps, so
round trips are exact to floating-point rounding. (LeRobot clamps into the calibrated
range when it reads a normalised value and truncates to a whole step when it writes.)
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from pathlib import Path

import numpy as np

from planner.lerobot.calibration import Calibration, MotorCalibration, load_calibration
from planner.lerobot.errors import CalibrationError
from planner.model import JOINT_ROLES, Robot

__all__ = [
    "NormMode",
    "DEFAULT_MAX_RES",
    "raw_to_value",
    "value_to_raw",
    "motor_names",
    "LeRobotUnits",
]

DEFAULT_MAX_RES = 4095
"""Resolution - 1 of the 12-bit servos these arms use (STS3215, XL430, XL330)."""


class NormMode(str, Enum):
    """LeRobot's ``MotorNormMode``: how a raw motor position is reported."""

    DEGREES = "degrees"
    RANGE_M100_100 = "range_m100_100"
    RANGE_0_100 = "range_0_100"

    @classmethod
    def parse(cls, value: NormMode | str) -> NormMode:
        """A mode from its LeRobot value or a common alias (``deg``, ``normalized``)."""
        if isinstance(value, NormMode):
            return value
        key = str(value).strip().lower().replace("-", "_")
        aliases = {
            "deg": cls.DEGREES,
            "degree": cls.DEGREES,
            "degrees": cls.DEGREES,
            "normalized": cls.RANGE_M100_100,
            "normalised": cls.RANGE_M100_100,
            "m100_100": cls.RANGE_M100_100,
            "range_m100_100": cls.RANGE_M100_100,
            "0_100": cls.RANGE_0_100,
            "range_0_100": cls.RANGE_0_100,
        }
        if key not in aliases:
            raise CalibrationError(
                f"unknown LeRobot unit mode {value!r}; modes are: degrees, range_m100_100 "
                "(normalised -100..100), range_0_100"
            )
        return aliases[key]


def _inverted(cal: MotorCalibration, apply_drive_mode: bool) -> bool:
    return bool(apply_drive_mode and cal.drive_mode == 1)


def raw_to_value(
    raw: np.ndarray | float,
    cal: MotorCalibration,
    mode: NormMode | str,
    *,
    max_res: int = DEFAULT_MAX_RES,
    apply_drive_mode: bool = True,
    clamp: bool = True,
) -> np.ndarray:
    """LeRobot's ``MotorsBus._normalize`` for one motor, vectorised.

    Args:
        raw: raw positions [steps], any shape.
        cal: the motor's calibration.
        mode: the unit mode (see the module docstring for the formulas).
        max_res: encoder resolution - 1 (4095 for 12-bit servos).
        apply_drive_mode: whether the bus inverts ``drive_mode == 1`` motors (Feetech: yes,
            Dynamixel: no).
        clamp: clip into ``[range_min, range_max]`` first in the normalised modes, as
            LeRobot does; the degree mode is never clamped.

    Returns:
        The values in ``mode``, the shape of ``raw``.
    """
    mode = NormMode.parse(mode)
    r = np.asarray(raw, dtype=float)
    if mode is NormMode.DEGREES:
        return (r - cal.mid) * 360.0 / max_res
    lo, hi = float(cal.range_min), float(cal.range_max)
    bounded = np.clip(r, lo, hi) if clamp else r
    if mode is NormMode.RANGE_M100_100:
        n = (bounded - lo) / (hi - lo) * 200.0 - 100.0
        return -n if _inverted(cal, apply_drive_mode) else n
    n = (bounded - lo) / (hi - lo) * 100.0
    return 100.0 - n if _inverted(cal, apply_drive_mode) else n


def value_to_raw(
    value: np.ndarray | float,
    cal: MotorCalibration,
    mode: NormMode | str,
    *,
    max_res: int = DEFAULT_MAX_RES,
    apply_drive_mode: bool = True,
) -> np.ndarray:
    """The exact inverse of :func:`raw_to_value` (LeRobot's ``_unnormalize`` without its
    clamping and its truncation to a whole step): raw positions [steps] as floats."""
    mode = NormMode.parse(mode)
    v = np.asarray(value, dtype=float)
    if mode is NormMode.DEGREES:
        return v * max_res / 360.0 + cal.mid
    lo, hi = float(cal.range_min), float(cal.range_max)
    if mode is NormMode.RANGE_M100_100:
        v = -v if _inverted(cal, apply_drive_mode) else v
        return (v + 100.0) / 200.0 * (hi - lo) + lo
    v = 100.0 - v if _inverted(cal, apply_drive_mode) else v
    return v / 100.0 * (hi - lo) + lo


def motor_names(robot: Robot) -> tuple[str, ...]:
    """LeRobot's motor names for the robot: its five chain joints, then the gripper.

    The built-in arms use LeRobot's names (``shoulder_pan`` ... ``wrist_roll``, and
    ``arm_shoulder_pan`` ... on LeKiwi); a user's description whose joints are named
    otherwise maps by role, in LeRobot's motor order.
    """
    names = robot.joint_names
    prefixes = {
        n[: len(n) - len(r)] for n, r in zip(names, JOINT_ROLES, strict=True) if n.endswith(r)
    }
    ends_ok = all(n.endswith(r) for n, r in zip(names, JOINT_ROLES, strict=True))
    prefix = prefixes.pop() if ends_ok and len(prefixes) == 1 else ""
    return tuple(prefix + r for r in JOINT_ROLES) + (prefix + "gripper",)


# The bus each built-in arm uses decides the default mode and whether drive_mode applies.
_DEFAULTS: dict[str, tuple[NormMode, bool]] = {
    "so100": (NormMode.DEGREES, True),
    "so101": (NormMode.DEGREES, True),
    "lekiwi": (NormMode.DEGREES, True),
    "koch": (NormMode.RANGE_M100_100, False),
}


@dataclass(frozen=True)
class LeRobotUnits:
    """How one robot's LeRobot values map to the planner's radians.

    Build it with :meth:`for_robot`. Arrays are ``(..., 5)`` in LeRobot motor order
    (shoulder_pan, shoulder_lift, elbow_flex, wrist_flex, wrist_roll); the gripper has its
    own methods.

    Attributes:
        robot: the robot's name (for messages).
        motors: LeRobot names of the five arm motors, chain order.
        gripper_motor: LeRobot name of the gripper motor.
        mode: the arm joints' unit mode (``DEGREES`` or ``RANGE_M100_100``).
        gripper_mode: the gripper's unit mode (``RANGE_0_100`` in every LeRobot arm).
        calibration: the robot's calibration file; needed for the normalised modes.
        max_res: encoder resolution - 1.
        apply_drive_mode: whether ``drive_mode == 1`` inverts the normalised values.
    """

    robot: str
    motors: tuple[str, ...]
    gripper_motor: str
    mode: NormMode = NormMode.DEGREES
    gripper_mode: NormMode = NormMode.RANGE_0_100
    calibration: Calibration | None = None
    max_res: int = DEFAULT_MAX_RES
    apply_drive_mode: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "mode", NormMode.parse(self.mode))
        object.__setattr__(self, "gripper_mode", NormMode.parse(self.gripper_mode))
        if len(self.motors) != 5:
            raise CalibrationError(f"an arm has 5 motors, got {len(self.motors)}")
        if self.mode is NormMode.RANGE_0_100:
            raise CalibrationError(
                "arm joints are recorded in degrees or range_m100_100; range_0_100 is the gripper's"
            )
        if int(self.max_res) <= 0:
            raise CalibrationError(f"max_res must be positive, got {self.max_res}")
        if self.calibration is not None:
            self.calibration.require(self.motors, f"robot {self.robot!r}")
            # a calibrated range spans at most one turn of the encoder (0..max_res
            # steps): range_max 99999 mapped an elbow over 8,700 deg without a word
            for name in self.motors:
                c = self.calibration[name]
                if c.range_max - c.range_min > int(self.max_res):
                    raise CalibrationError(
                        f"motor {name!r}: range_min {c.range_min} .. range_max {c.range_max} "
                        f"spans more than the encoder's one turn of {int(self.max_res)} "
                        "steps; give the calibration file of this robot"
                    )
        elif self.mode is not NormMode.DEGREES:
            raise CalibrationError(
                f"robot {self.robot!r} values in {self.mode.value} (normalised -100..100) "
                "become angles only with the robot's calibration file (range_min/range_max "
                "per motor); give it, or use mode 'degrees' if you recorded with use_degrees=true"
            )

    @classmethod
    def for_robot(
        cls,
        robot: Robot,
        mode: NormMode | str | None = None,
        calibration: Calibration | str | Path | None = None,
        *,
        max_res: int = DEFAULT_MAX_RES,
        apply_drive_mode: bool | None = None,
        robot_type: str | None = None,
    ) -> LeRobotUnits:
        """Units for ``robot``, with LeRobot's defaults for its bus.

        Args:
            robot: the planner's robot.
            mode: the arm joints' mode; default ``degrees`` for SO arms, LeKiwi and user
                files, ``range_m100_100`` for Koch (LeRobot's ``use_degrees`` defaults).
            calibration: a :class:`Calibration` or the path of a calibration file.
            max_res: encoder resolution - 1.
            apply_drive_mode: default True (Feetech bus), False for Koch (Dynamixel bus).
            robot_type: the built-in robot whose bus defaults apply (``koch``...); default
                the robot's name (a user's file: its stem, so the Feetech defaults unless
                the file is named like a built-in).

        Raises:
            CalibrationError: a normalised mode without a calibration, or a calibration
                whose motor names are not this robot's.
        """
        default_mode, default_drive = _DEFAULTS.get(
            robot_type or robot.name, (NormMode.DEGREES, True)
        )
        if calibration is not None and not isinstance(calibration, Calibration):
            calibration = load_calibration(calibration)
        names = motor_names(robot)
        return cls(
            robot=robot.name,
            motors=names[:5],
            gripper_motor=names[5],
            mode=NormMode.parse(mode) if mode is not None else default_mode,
            calibration=calibration,
            max_res=int(max_res),
            apply_drive_mode=default_drive if apply_drive_mode is None else bool(apply_drive_mode),
        )

    # ------------------------------------------------------------------ arm joints

    def _columns(self, values: np.ndarray, what: str) -> np.ndarray:
        v = np.asarray(values, dtype=float)
        if v.shape[-1:] != (5,):
            raise CalibrationError(f"{what} must have shape (..., 5), got {v.shape}")
        return v

    def _convert(self, v: np.ndarray, to_degrees: bool) -> np.ndarray:
        if self.mode is NormMode.DEGREES:
            return v.copy()
        assert self.calibration is not None  # checked in __post_init__
        out = np.empty_like(v)
        kw = {"max_res": self.max_res, "apply_drive_mode": self.apply_drive_mode}
        for j, name in enumerate(self.motors):
            cal = self.calibration[name]
            if to_degrees:
                raw = value_to_raw(v[..., j], cal, self.mode, **kw)
                out[..., j] = raw_to_value(raw, cal, NormMode.DEGREES, **kw)
            else:
                raw = value_to_raw(v[..., j], cal, NormMode.DEGREES, **kw)
                out[..., j] = raw_to_value(raw, cal, self.mode, clamp=False, **kw)
        return out

    def to_degrees(self, values: np.ndarray) -> np.ndarray:
        """(..., 5) values in :attr:`mode` -> (..., 5) LeRobot degrees."""
        return self._convert(self._columns(values, "values"), to_degrees=True)

    def from_degrees(self, deg: np.ndarray) -> np.ndarray:
        """(..., 5) LeRobot degrees -> (..., 5) values in :attr:`mode`."""
        return self._convert(self._columns(deg, "degrees"), to_degrees=False)

    def to_radians(self, values: np.ndarray) -> np.ndarray:
        """(..., 5) values in :attr:`mode` -> (..., 5) joint angles q [rad]."""
        return np.radians(self.to_degrees(values))

    def from_radians(self, q: np.ndarray) -> np.ndarray:
        """(..., 5) joint angles q [rad] -> (..., 5) values in :attr:`mode`."""
        return self.from_degrees(np.degrees(self._columns(q, "q")))

    def degree_limits(self) -> dict[str, tuple[float, float]]:
        """Each arm motor's calibrated range in LeRobot degrees (needs the calibration):
        ``(range_min - mid) * 360 / max_res`` to ``(range_max - mid) * 360 / max_res``."""
        cal = self._require_calibration("the calibrated ranges")
        out = {}
        for name in self.motors:
            c = cal[name]
            lo, hi = raw_to_value([c.range_min, c.range_max], c, "degrees", max_res=self.max_res)
            out[name] = (float(lo), float(hi))
        return out

    def _require_calibration(self, what: str) -> Calibration:
        if self.calibration is None:
            raise CalibrationError(f"{what} of robot {self.robot!r} need its calibration file")
        return self.calibration

    # ------------------------------------------------------------------ gripper

    def _gripper_calibration(self) -> MotorCalibration:
        if self.calibration is None:
            raise CalibrationError(
                f"turning robot {self.robot!r} gripper values into angles needs the "
                "calibration file (the gripper is recorded 0..100 of its calibrated range)"
            )
        self.calibration.require([self.gripper_motor], f"robot {self.robot!r}")
        return self.calibration[self.gripper_motor]

    def gripper_to_degrees(self, values: np.ndarray) -> np.ndarray:
        """Gripper values in :attr:`gripper_mode` (0..100) -> LeRobot degrees."""
        cal = self._gripper_calibration()
        kw = {"max_res": self.max_res, "apply_drive_mode": self.apply_drive_mode}
        raw = value_to_raw(values, cal, self.gripper_mode, **kw)
        return raw_to_value(raw, cal, NormMode.DEGREES, **kw)

    def gripper_from_degrees(self, deg: np.ndarray) -> np.ndarray:
        """LeRobot degrees -> gripper values in :attr:`gripper_mode`."""
        cal = self._gripper_calibration()
        kw = {"max_res": self.max_res, "apply_drive_mode": self.apply_drive_mode}
        raw = value_to_raw(deg, cal, NormMode.DEGREES, **kw)
        return raw_to_value(raw, cal, self.gripper_mode, clamp=False, **kw)

    def gripper_to_radians(self, values: np.ndarray) -> np.ndarray:
        """Gripper values (0..100) -> gripper joint angle [rad] (needs the calibration)."""
        return np.radians(self.gripper_to_degrees(values))

    def gripper_from_radians(self, q: np.ndarray) -> np.ndarray:
        """Gripper joint angle [rad] -> gripper values (0..100)."""
        return self.gripper_from_degrees(np.degrees(np.asarray(q, dtype=float)))
