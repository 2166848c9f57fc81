"""LeRobot calibration files: one JSON object per motor, as ``lerobot-calibrate`` writes them.

A calibration file (``~/.cache/huggingface/lerobot/calibration/robots/<type>/<id>.json``)
maps each motor name to its calibration::

    {
      "shoulder_pan": {"id": 1, "drive_mode": 0, "homing_offset": -1436,
                       "range_min": 757, "range_max": 3320},
      ...
      "gripper": {"id": 6, "drive_mode": 0, "homing_offset": 1250,
                  "range_min": 2040, "range_max": 3455}
    }

``range_min``/``range_max`` are the raw encoder steps the joint travelled through during
calibration; they set LeRobot's unit conversions (:mod:`planner.lerobot.units`).
``homing_offset`` is written into the servo, which applies it before it reports a position,
so it never enters the conversions; it is read and kept only for completeness.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from planner.io import DocumentError, check_tree, decode_utf8, parse_json, path_kind, read_bounded
from planner.lerobot.errors import CalibrationError

__all__ = ["MotorCalibration", "Calibration", "load_calibration"]

_FIELDS = ("id", "drive_mode", "homing_offset", "range_min", "range_max")
_MAX_FILE_BYTES = 1_000_000
_MAX_MOTORS = 64  # LeRobot robots have 6 to 9 motors
_MAX_STEPS = 1_000_000  # Feetech and Dynamixel encoders count 4,096 steps per turn


@dataclass(frozen=True)
class MotorCalibration:
    """LeRobot's calibration of one motor (``lerobot.motors.MotorCalibration``).

    Attributes:
        id: bus id of the motor.
        drive_mode: 0, or 1 when the motor's direction is inverted.
        homing_offset: offset [steps] the servo applies itself (not used by conversions).
        range_min: lowest raw position [steps] recorded during calibration.
        range_max: highest raw position [steps] recorded during calibration.
    """

    id: int
    drive_mode: int
    homing_offset: int
    range_min: int
    range_max: int

    def __post_init__(self) -> None:
        if self.drive_mode not in (0, 1):
            raise CalibrationError(f"drive_mode must be 0 or 1, got {self.drive_mode!r}")
        if self.range_min >= self.range_max:
            raise CalibrationError(
                f"range_min {self.range_min} must be below range_max {self.range_max}"
            )

    @property
    def mid(self) -> float:
        """Middle of the calibrated range [steps]: LeRobot's degree-mode zero."""
        return (self.range_min + self.range_max) / 2

    def to_dict(self) -> dict[str, int]:
        return {name: int(getattr(self, name)) for name in _FIELDS}


@dataclass(frozen=True)
class Calibration(Mapping[str, MotorCalibration]):
    """A whole calibration file: motor name -> :class:`MotorCalibration`.

    Attributes:
        motors: the motors in the file's order.
        source: the file it was read from (or ``"<dict>"``).
    """

    motors: Mapping[str, MotorCalibration]
    source: str = "<dict>"
    _order: tuple[str, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "motors", dict(self.motors))
        object.__setattr__(self, "_order", tuple(self.motors))

    def __getitem__(self, name: str) -> MotorCalibration:
        try:
            return self.motors[name]
        except KeyError:
            raise CalibrationError(
                f"calibration {self.source} has no motor {name!r}; its motors are: "
                f"{', '.join(self._order)}"
            ) from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._order)

    def __len__(self) -> int:
        return len(self._order)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "<dict>") -> Calibration:
        """Validate a parsed calibration (motor name -> dict with the five fields)."""
        if not isinstance(data, Mapping) or not data:
            raise CalibrationError(
                f"calibration {source} must be a JSON object of motors "
                f"(name -> {{{', '.join(_FIELDS)}}})"
            )
        try:
            check_tree(dict(data))  # a document parsed elsewhere gets the bounds of the files
        except DocumentError as exc:
            raise CalibrationError(f"calibration {source}: {exc}") from None
        if len(data) > _MAX_MOTORS:
            raise CalibrationError(
                f"calibration {source} lists {len(data)} motors; a robot has at most {_MAX_MOTORS}"
            )
        motors: dict[str, MotorCalibration] = {}
        for name, entry in data.items():
            name = str(name)[:60]
            if not isinstance(entry, Mapping):
                raise CalibrationError(
                    f"calibration {source}: motor {name!r} must be an object with "
                    f"{', '.join(_FIELDS)}, got {type(entry).__name__}"
                )
            missing = [f for f in _FIELDS if f not in entry]
            if missing:
                raise CalibrationError(
                    f"calibration {source}: motor {name!r} lacks {', '.join(missing)} "
                    f"(a LeRobot calibration has {', '.join(_FIELDS)} per motor)"
                )
            values = {}
            for f in _FIELDS:
                v = entry[f]
                shown = repr(v) if len(repr(v)) <= 40 else repr(v)[:37] + "..."
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise CalibrationError(
                        f"calibration {source}: {name}.{f} must be an integer, got {shown}"
                    )
                if not (math.isfinite(v) and float(v).is_integer()):
                    raise CalibrationError(
                        f"calibration {source}: {name}.{f} must be an integer, got {shown}"
                    )
                if abs(v) > _MAX_STEPS:
                    raise CalibrationError(
                        f"calibration {source}: {name}.{f} is {v:.6g}; encoder values of a "
                        f"LeRobot motor are at most {_MAX_STEPS} in size"
                    )
                values[f] = int(v)
            try:
                motors[str(name)] = MotorCalibration(**values)
            except CalibrationError as exc:
                raise CalibrationError(f"calibration {source}: motor {name!r}: {exc}") from None
        return cls(motors, source)

    def to_dict(self) -> dict[str, dict[str, int]]:
        """The file's JSON content."""
        return {name: self.motors[name].to_dict() for name in self._order}

    def require(self, names: Iterable[str], robot: str = "the robot") -> None:
        """Raise :class:`CalibrationError` unless every motor in ``names`` is calibrated.

        A file whose motor names do not match is a calibration for another robot; the
        message lists both sets of names.
        """
        needed = list(names)
        missing = [n for n in needed if n not in self.motors]
        if not missing:
            return
        hint = ""
        if all(f"arm_{n}" in self.motors for n in missing):
            hint = " (its names are LeKiwi's arm_ names: take the robot lekiwi)"
        elif all(n.startswith("arm_") and n[4:] in self.motors for n in missing):
            hint = " (it is a calibration of a bare arm, not of a LeKiwi)"
        raise CalibrationError(
            f"calibration {self.source} is for another robot: {robot} needs motors "
            f"{', '.join(needed)} but the file has {', '.join(self._order)}; "
            f"missing: {', '.join(missing)}{hint}"
        )


def load_calibration(path: str | Path) -> Calibration:
    """Read a LeRobot calibration JSON file.

    Raises:
        CalibrationError: the file is missing, is not JSON, or a motor entry is malformed.
    """
    p = Path(path).expanduser()
    kind, detail = path_kind(p)
    if kind == "missing":
        raise CalibrationError(f"calibration file not found: {p}")
    if kind == "bad_name":
        raise CalibrationError(f"calibration file {str(p)[:200]!r} cannot be opened ({detail})")
    if kind != "file":
        raise CalibrationError(f"calibration file {p} is not a regular file")
    try:
        data = parse_json(decode_utf8(read_bounded(p, _MAX_FILE_BYTES, "a calibration file")))
    except DocumentError as exc:
        raise CalibrationError(f"{p}: {exc}") from None
    except OSError as exc:
        raise CalibrationError(f"{p}: cannot be read ({exc.strerror})") from None
    return Calibration.from_dict(data, str(p))
