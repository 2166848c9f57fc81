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

from planner._lazy import lazy_exports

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


__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "planner.lerobot.batch_fk": ("tool_track",),
        "planner.lerobot.calibration": ("Calibration", "MotorCalibration", "load_calibration"),
        "planner.lerobot.diagnosis": ("DatasetDiagnosis", "EpisodeDiagnosis", "diagnose_dataset"),
        "planner.lerobot.dataset": (
            "Dataset",
            "DatasetInfo",
            "Episode",
            "FeatureMap",
            "NaNRowsError",
            "Track",
            "load_dataset_info",
            "map_features",
            "read_dataset",
        ),
        "planner.lerobot.errors": (
            "CalibrationError",
            "DatasetError",
            "LimitsFileError",
            "MissingDependency",
        ),
        "planner.lerobot.export": ("LeRobotEpisode", "write_lerobot_dataset"),
        "planner.lerobot.limits": ("MeasuredLimits", "load_limits", "parse_limits"),
        "planner.lerobot.robot_types": (
            "LEROBOT_ROBOT_TYPES",
            "LeRobotType",
            "UnitsEvidence",
            "recorded_units",
            "robot_type_for",
        ),
        "planner.lerobot.units": (
            "DEFAULT_MAX_RES",
            "LeRobotUnits",
            "NormMode",
            "motor_names",
            "raw_to_value",
            "value_to_raw",
        ),
    },
)
