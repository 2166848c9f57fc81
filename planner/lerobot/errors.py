"""Errors of the LeRobot interop: calibration files, limits files and datasets.

All derive from :class:`planner.errors.PlannerError`, so the CLI prints them as one line.
"""

from __future__ import annotations

from planner.errors import InputError, PlannerError

__all__ = ["CalibrationError", "LimitsFileError", "DatasetError", "MissingDependency"]


class CalibrationError(InputError):
    """A LeRobot calibration file that is missing, malformed or for another robot."""


class LimitsFileError(InputError):
    """A measured-limits file (from ``lerobot-find-joint-limits``) that cannot be used."""


class DatasetError(InputError):
    """A folder that is not a readable LeRobot dataset, or data that does not fit the robot."""


class MissingDependency(PlannerError, ImportError):
    """An optional package the requested feature needs is not installed."""
