"""The planner's status words, in one place (as cvxpy keeps its statuses in ``settings.py``).

Each vocabulary is a string enum: a member compares equal to its word, prints as it, and
goes into JSON as it, so ``result.status == "optimal"`` and ``json.dumps(result.status)``
keep working while the code names ``IKStatus.OPTIMAL``.
"""

from __future__ import annotations

import enum

__all__ = [
    "DemoVerdict",
    "IKStatus",
    "PlacementStatus",
    "ReplayStatus",
    "TargetVerdict",
    "Words",
]


class Words(str, enum.Enum):
    """A vocabulary of status words: members are their words (``str``, ``format`` and
    JSON give the word itself, on every Python version)."""

    __hash__ = str.__hash__  # a member finds its word's entries in dicts and sets

    def __str__(self) -> str:
        return str.__str__(self)

    def __format__(self, spec: str) -> str:
        return str.__format__(str.__str__(self), spec)

    @classmethod
    def words(cls) -> tuple[str, ...]:
        """The words, in their order of definition."""
        return tuple(m.value for m in cls)


class IKStatus(Words):
    """The weighted IK's answer (:class:`planner.ik.IKResult`)."""

    OPTIMAL = "optimal"
    """The optimality check passed."""
    OUT_OF_REACH = "out_of_reach"
    """The best the arm can do: the target is out of reach (the distance is given)."""
    INACCURATE = "inaccurate"
    """The optimality check did not pass; the best verified answer is given."""


class TargetVerdict(Words):
    """The verdict on one target (:class:`planner.verdict.Verdict`)."""

    WORKS = "works"
    MARGINAL = "marginal"
    IMPOSSIBLE = "impossible"


class PlacementStatus(Words):
    """A placement solver's answer (fixture, turntable, base, hand-over)."""

    OPTIMAL = "optimal"
    NOT_ROBUST = "not_robust"
    INFEASIBLE = "infeasible"
    UNVERIFIED = "unverified"


class DemoVerdict(Words):
    """The verdict on one recorded demonstration (:mod:`planner.lerobot.diagnosis`)."""

    FINE = "fine"
    COMPENSATING = "compensating"
    OFF_TARGET = "off-target"


class ReplayStatus(Words):
    """A trajectory's replay validation (:class:`planner.trajectory.ReplayReport`)."""

    OK = "ok"
    OUTSIDE_TOLERANCE = "outside_tolerance"
    """A clean trajectory to a final pose that misses the task's tolerances."""
    FAILED = "failed"
