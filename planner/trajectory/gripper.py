"""The gripper over a plan: open on the way in, closing at a grasp, held for a contact.

The gripper is not planned in MuJoCo (the arm's collision geometry has no jaws); its
command is scheduled on the plan's phases, in LeRobot's ``gripper.pos`` units (the
``range_0_100`` mode of every LeRobot arm: 0 closed, 100 open):

- ``grasp``: at ``open_pct`` from the start to the end of the approach; then, while the
  arm holds still at the grasp (the plan's ``dwell`` phase), a straight ramp to
  ``closed_pct`` over ``close_s``; closed from there on (the retreat carries the part).
- ``contact`` (push, turn, wipe): held at ``open_pct`` for the whole plan.

A grasp needs a dwell of at least ``close_s`` (``PlannerSettings(dwell=...)``): closing
while the arm moves would drag the part.

An opening in (0, 1] is most likely a fraction of 1 for the 0..100 scale (0.5 for 50):
it is read as given, with a :class:`~planner.model.UnitsWarning` (:func:`fraction_hint`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from planner.errors import InputError

__all__ = [
    "GRIPPER_ACTIONS",
    "GripperPlan",
    "GripperSchedule",
    "fraction_hint",
    "schedule_gripper",
]

GRIPPER_ACTIONS = ("grasp", "contact")
MAX_CLOSE_S = 10.0
"""Longest closing time [s] (an STS3215 closes the SO-101's jaw in well under a second)."""
MIN_CLOSE_S = 0.01
"""Shortest closing time [s]: no hobby servo closes a jaw faster (1e-300 s was taken and
rounded up to one frame without a word)."""


def _pct(value, what: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a number from 0 to 100, got {value!r}") from None
    if not math.isfinite(v) or not 0.0 <= v <= 100.0:
        raise InputError(f"{what} must be from 0 to 100 (LeRobot's gripper.pos), got {value!r}")
    return v


MAX_FRACTION = 1.0
"""An opening above 0 and at most this looks like a fraction of 1 for the 0..100 scale."""

LIBRARY_OPENING = "GripperPlan open_pct"
"""What :class:`GripperPlan`'s own warning calls the opening (the CLI names its option)."""


def fraction_hint(open_pct: float, what: str) -> str | None:
    """A one-line warning when a gripper opening (LeRobot's gripper.pos, 0 closed .. 100
    open) looks like a fraction of 1, else None.

    The rule: above 0 and at most :data:`MAX_FRACTION` (0.5 is far more likely half open
    than a jaw opened by half a percent, all but shut on the way in).

    Args:
        open_pct: the opening as given.
        what: where it was given, for the message (``"--gripper-open"``).
    """
    v = float(open_pct)
    if not (math.isfinite(v) and 0.0 < v <= MAX_FRACTION):
        return None
    return (
        f"{what} {v:g} looks like a fraction of 1, but gripper.pos runs from 0 (closed) to "
        f"100 (open): {v:g} is all but closed on the way in; it is read as {v:g} (for "
        f"{100 * v:g} % open give {100 * v:g})"
    )


@dataclass(frozen=True)
class GripperPlan:
    """What the gripper does over a plan.

    Attributes:
        action: ``"grasp"`` (closes at the grasp) or ``"contact"`` (held open).
        open_pct: opening on the way in, LeRobot's gripper.pos (0 closed .. 100 open);
            a value in (0, 1] is warned about as a likely fraction (:func:`fraction_hint`).
        closed_pct: the command once closed (grasp only); 0 presses the jaws on the part.
        close_s: how long the closing takes [s] (grasp only).
    """

    action: str = "grasp"
    open_pct: float = 50.0
    closed_pct: float = 0.0
    close_s: float = 0.5

    def __post_init__(self) -> None:
        if self.action not in GRIPPER_ACTIONS:
            raise InputError(
                f"gripper action must be one of {', '.join(GRIPPER_ACTIONS)}, got {self.action!r}"
            )
        object.__setattr__(self, "open_pct", _pct(self.open_pct, "gripper opening"))
        object.__setattr__(self, "closed_pct", _pct(self.closed_pct, "closed gripper command"))
        try:
            c = float(self.close_s)
        except (TypeError, ValueError):
            raise InputError(
                f"closing time must be a number of seconds, got {self.close_s!r}"
            ) from None
        if not math.isfinite(c) or not MIN_CLOSE_S <= c <= MAX_CLOSE_S:
            raise InputError(
                f"closing time must be from {MIN_CLOSE_S:g} to {MAX_CLOSE_S:g} s, got "
                f"{self.close_s!r}"
            )
        object.__setattr__(self, "close_s", c)
        if self.action == "grasp" and self.closed_pct >= self.open_pct:
            raise InputError(
                f"a grasp closes the gripper: the closed command ({self.closed_pct:g}) must be "
                f"below the opening ({self.open_pct:g}); 0 is closed, 100 open"
            )
        hint = fraction_hint(self.open_pct, LIBRARY_OPENING)
        if hint is not None:  # (the dataclass's __init__ calls this: stacklevel 3)
            from planner.model import UnitsWarning

            warnings.warn(UnitsWarning(hint), stacklevel=3)

    @property
    def dwell_s(self) -> float:
        """The hold at the grasp the plan needs for this gripper [s] (0 for a contact)."""
        return self.close_s if self.action == "grasp" else 0.0


@dataclass(frozen=True)
class GripperSchedule:
    """A gripper plan placed on a trajectory's time line.

    Attributes:
        plan: the gripper plan.
        close_start_s: when the closing starts (the arm reaches the grasp) [s], or None
            for a contact.
        close_stop_s: when the gripper is closed [s], or None for a contact.
    """

    plan: GripperPlan
    close_start_s: float | None
    close_stop_s: float | None

    def values(self, t: np.ndarray) -> np.ndarray:
        """(K,) gripper.pos at times ``t`` [s] (LeRobot 0..100)."""
        t = np.asarray(t, dtype=float)
        p = self.plan
        if self.close_start_s is None:
            return np.full(t.shape, p.open_pct)
        s = np.clip((t - self.close_start_s) / p.close_s, 0.0, 1.0)
        return p.open_pct + (p.closed_pct - p.open_pct) * s

    def to_dict(self, ms: bool = False) -> dict:
        """JSON-ready; times in seconds (``close_start_s``, as the exported trajectory
        files hold them) or, with ``ms``, in milliseconds (``close_start_ms``, as every
        ``--json`` prints them)."""
        p = self.plan
        unit, scale = ("ms", 1000.0) if ms else ("s", 1.0)

        def t(v: float | None) -> float | None:
            return None if v is None else round(scale * v, 9)

        return {
            "action": p.action,
            "open_pct": p.open_pct,
            "closed_pct": p.closed_pct if p.action == "grasp" else None,
            f"close_start_{unit}": t(self.close_start_s),
            f"close_stop_{unit}": t(self.close_stop_s),
        }

    def describe(self) -> str:
        """One line for tables and pictures."""
        p = self.plan
        if self.close_start_s is None:
            return f"gripper held at {p.open_pct:g} (contact)"
        return (
            f"gripper open at {p.open_pct:g}, closes to {p.closed_pct:g} from "
            f"{self.close_start_s:.2f} s to {self.close_stop_s:.2f} s"
        )


def schedule_gripper(traj, plan: GripperPlan) -> GripperSchedule:
    """Place ``plan`` on the phases of ``traj``.

    Args:
        traj: a :class:`~planner.trajectory.plan.Trajectory`.
        plan: the gripper plan.

    Raises:
        InputError: a grasp on a plan without a dwell of at least ``plan.close_s``.
    """
    if plan.action == "contact":
        return GripperSchedule(plan, None, None)
    names = [ph.name for ph in traj.phases]
    if "dwell" not in names:
        raise InputError(
            f"closing the gripper takes {plan.close_s:g} s with the arm still at the grasp; "
            "the plan has no dwell (plan with a dwell of at least that)"
        )
    d = traj.phase("dwell")
    start, stop = d.start * traj.dt, d.stop * traj.dt
    if stop - start < plan.close_s - 1e-9:
        raise InputError(
            f"closing the gripper takes {plan.close_s:g} s but the plan dwells at the grasp "
            f"for {stop - start:g} s (plan with a dwell of at least that)"
        )
    return GripperSchedule(plan, start, start + plan.close_s)
