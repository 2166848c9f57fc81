"""LeRobot interop: calibration files, unit conversions, measured limits, datasets.

- :mod:`~planner.lerobot.calibration`: LeRobot calibration JSON files.
- :mod:`~planner.lerobot.units`: radians <-> LeRobot degrees <-> normalised -100..100 and
  the gripper's 0..100, with LeRobot's own formulas.
- :mod:`~planner.lerobot.limits`: joint and tool-point limits measured with
  ``lerobot-find-joint-limits``.
- :mod:`~planner.lerobot.dataset`: recorded datasets (pyarrow, the ``lerobot`` extra).
- :mod:`~planner.lerobot.batch_fk`: batched FK over every recorded frame.
- :mod:`~planner.lerobot.diagnosis`: recorded demonstrations against a task's approach.
- :mod:`~planner.lerobot.export`: writing datasets in the v3.0 layout lerobot 0.4 writes.
- :mod:`~planner.lerobot.robot_types`: LeRobot's robot types, the built-in robots they
  are, and what can be known of a dataset's unit mode.
"""

from planner.lerobot.batch_fk import tool_track
from planner.lerobot.calibration import Calibration, MotorCalibration, load_calibration
from planner.lerobot.dataset import (
    Dataset,
    DatasetInfo,
    Episode,
    FeatureMap,
    NaNRowsError,
    Track,
    load_dataset_info,
    map_features,
    read_dataset,
)
from planner.lerobot.errors import (
    CalibrationError,
    DatasetError,
    LimitsFileError,
    MissingDependency,
)
from planner.lerobot.export import LeRobotEpisode, write_lerobot_dataset
from planner.lerobot.limits import MeasuredLimits, load_limits, parse_limits
from planner.lerobot.robot_types import (
    LEROBOT_ROBOT_TYPES,
    LeRobotType,
    UnitsEvidence,
    recorded_units,
    robot_type_for,
)
from planner.lerobot.units import (
    DEFAULT_MAX_RES,
    LeRobotUnits,
    NormMode,
    motor_names,
    raw_to_value,
    value_to_raw,
)

__all__ = [
    "Calibration",
    "CalibrationError",
    "DEFAULT_MAX_RES",
    "Dataset",
    "DatasetDiagnosis",
    "DatasetError",
    "DatasetInfo",
    "Episode",
    "EpisodeDiagnosis",
    "FeatureMap",
    "LEROBOT_ROBOT_TYPES",
    "LeRobotEpisode",
    "LeRobotType",
    "LeRobotUnits",
    "LimitsFileError",
    "MeasuredLimits",
    "MissingDependency",
    "MotorCalibration",
    "NaNRowsError",
    "NormMode",
    "Track",
    "UnitsEvidence",
    "diagnose_dataset",
    "load_calibration",
    "load_dataset_info",
    "load_limits",
    "map_features",
    "motor_names",
    "parse_limits",
    "raw_to_value",
    "read_dataset",
    "recorded_units",
    "robot_type_for",
    "tool_track",
    "value_to_raw",
    "write_lerobot_dataset",
]

# The diagnosis needs the exact-approach analysis; loaded when first asked for, so that
# reading units, limits and datasets stays light.
_DIAGNOSIS = ("DatasetDiagnosis", "EpisodeDiagnosis", "diagnose_dataset")


def __getattr__(name: str):
    if name in _DIAGNOSIS:
        from planner.lerobot import diagnosis

        return getattr(diagnosis, name)
    raise AttributeError(f"module 'planner.lerobot' has no attribute {name!r}")
