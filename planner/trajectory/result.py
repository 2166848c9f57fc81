"""A planned trajectory: :class:`Trajectory`, its :class:`Phase` stretches and
:class:`PlanStats`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planner.errors import InputError
from planner.trajectory.settings import PlannerSettings
from planner.trajectory.task import GraspTask

__all__ = ["Phase", "PlanStats", "Trajectory"]


@dataclass(frozen=True)
class Phase:
    """A stretch of the plan: samples ``start`` to ``stop`` inclusive (neighbouring phases
    share their boundary sample)."""

    name: str
    start: int
    stop: int


@dataclass(frozen=True)
class PlanStats:
    """Bookkeeping of the planner (what it did, not what the plan achieves).

    Attributes:
        mink_steps: QP steps taken, goal search included.
        goal_source: "given" or "mink".
        approach_duration: duration of the approach after any retiming [s].
        retimes: how often the approach was slowed down because a joint hit its speed limit.
        wall_time: planning time [s].
    """

    mink_steps: int
    goal_source: str
    approach_duration: float
    retimes: int
    wall_time: float


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A planned joint trajectory, uniformly sampled.

    Attributes:
        robot: robot name.
        joint_names: the chain joints (model names), LeRobot motor order.
        dt: sample period [s].
        t: (N,) sample times [s], ``t[i] = i * dt``.
        q: (N, 5) joint angles [rad].
        phases: transfer, approach, then dwell and retreat when planned.
        task: the grasp task.
        q_start, q_pre, q_goal: (5,) start, pre-grasp and goal configurations [rad].
        speed_limit: (5,) joint speed limits the plan respects [rad/s].
        settings: the planner settings used.
        stats: planner bookkeeping.
    """

    robot: str
    joint_names: tuple[str, ...]
    dt: float
    t: np.ndarray = field(repr=False)
    q: np.ndarray = field(repr=False)
    phases: tuple[Phase, ...]
    task: GraspTask = field(repr=False)
    q_start: np.ndarray = field(repr=False)
    q_pre: np.ndarray = field(repr=False)
    q_goal: np.ndarray = field(repr=False)
    speed_limit: np.ndarray = field(repr=False)
    settings: PlannerSettings = field(repr=False)
    stats: PlanStats

    def __post_init__(self) -> None:
        for name in ("t", "q", "q_start", "q_pre", "q_goal", "speed_limit"):
            a = np.array(getattr(self, name), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def phase(self, name: str) -> Phase:
        for p in self.phases:
            if p.name == name:
                return p
        raise InputError(
            f"no phase {name!r} in this trajectory; phases: {', '.join(p.name for p in self.phases)}"
        )

    def phase_names(self) -> np.ndarray:
        """(N,) the phase of each sample (a boundary sample belongs to the later phase)."""
        out = np.empty(len(self.t), dtype=object)
        for p in self.phases:
            out[p.start : p.stop + 1] = p.name
        return out
