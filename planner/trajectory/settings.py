"""How a trajectory is planned: :class:`PlannerSettings` and its bounds."""

from __future__ import annotations

import math
from dataclasses import dataclass

from planner.errors import InputError
from planner.trajectory.speed import PLANNING_SPEED_FRACTION

__all__ = ["MAX_PHASE_S", "MAX_RATE_HZ", "PlannerSettings", "mink_solvers"]


MAX_RATE_HZ = 1000.0
"""Highest plan rate [Hz]."""


MAX_PHASE_S = 60.0
"""Longest straight approach (or dwell) [s]: 20 mm in a minute is already a crawl."""

MAX_DISTANCE_M = 0.5
"""[m] The largest clearance, margin or detection distance of a plan: more than a hobby
arm's reach, so a larger one is millimetres given as metres."""


@dataclass(frozen=True)
class PlannerSettings:
    """How a trajectory is planned.

    Attributes:
        rate_hz: samples per second of the plan; one mink step per sample (two on the transfer).
        speed_fraction: share of the servos' no-load speed used as the joint speed limit
            (see :mod:`planner.trajectory.speed`).
        max_joint_speed: an explicit joint speed limit [rad/s] instead of the fraction.
        approach_speed: peak tool speed on the approach and retreat lines [m/s]; the
            minimum-jerk law reaches it half way (duration = 1.875 * distance / speed).
        approach_duration: duration of the approach [s], instead of ``approach_speed``.
        dwell: time held still at the grasp, before any retreat [s] (rounded up to whole
            samples); a grasp's gripper closes in it.
        clearance: smallest distance the arm keeps from the scene [m].
        collision_margin: extra distance mink keeps on top of ``clearance`` [m], for the
            motion between two samples.
        self_clearance: smallest distance between non-adjacent arm links [m].
        detection_distance: distance below which a geom pair enters the QP [m].
        collision_avoidance: False plans without CollisionAvoidanceLimit (benchmarks).
        solver: qpsolvers backend for mink's QP.
        max_settle_steps: steps allowed after the transfer reference ends.
    """

    rate_hz: float = 30.0
    speed_fraction: float = PLANNING_SPEED_FRACTION
    max_joint_speed: float | None = None
    approach_speed: float = 0.05
    approach_duration: float | None = None
    dwell: float = 0.0
    clearance: float = 0.005
    collision_margin: float = 0.002
    self_clearance: float = 0.001
    detection_distance: float = 0.04
    collision_avoidance: bool = True
    solver: str = "daqp"
    max_settle_steps: int = 150

    def __post_init__(self) -> None:
        for name in ("rate_hz", "approach_speed", "detection_distance"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise InputError(f"planner setting {name} must be > 0, got {v!r}")
        for name in ("dwell", "clearance", "collision_margin", "self_clearance"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise InputError(f"planner setting {name} must be >= 0, got {v!r}")
        for name in ("clearance", "collision_margin", "self_clearance", "detection_distance"):
            v = getattr(self, name)
            if v > MAX_DISTANCE_M:  # 5.0 meant as 5 mm: "detection distance must exceed ..."
                raise InputError(
                    f"planner setting {name} is in metres, got {v:g} ({v:g} m, more than "
                    f"{MAX_DISTANCE_M:g} m); for {v:g} mm give {v / 1000.0:g}"
                )
        if self.approach_duration is not None and not (
            math.isfinite(self.approach_duration) and self.approach_duration > 0
        ):
            raise InputError(f"approach duration must be > 0 s, got {self.approach_duration!r}")
        if self.approach_duration is not None and self.approach_duration < 1.0 / self.rate_hz:
            # shorter than one control step: nothing can follow it (the plan failed with a
            # guess at a singular configuration instead)
            raise InputError(
                f"approach duration must be at least one control step (1 / {self.rate_hz:g} Hz "
                f"= {1.0 / self.rate_hz:.3g} s), got {self.approach_duration:g} s"
            )
        # one mink step per sample: the bounds keep a plan to minutes of work, not days
        for name, v, most in (
            ("rate_hz", self.rate_hz, MAX_RATE_HZ),
            ("approach_duration", self.approach_duration, MAX_PHASE_S),
            ("dwell", self.dwell, MAX_PHASE_S),
        ):
            if v is not None and v > most:
                raise InputError(f"planner setting {name} must be at most {most:g}, got {v!r}")
        if self.detection_distance <= self.clearance + self.collision_margin:
            raise InputError(
                "collision detection distance must exceed clearance + margin, got "
                f"{self.detection_distance} <= {self.clearance + self.collision_margin}"
            )
        if self.solver not in mink_solvers():
            raise InputError(
                f"unknown QP solver {self.solver!r}; installed: {', '.join(mink_solvers())}"
            )


def mink_solvers() -> tuple[str, ...]:
    import qpsolvers

    return tuple(qpsolvers.available_solvers)
