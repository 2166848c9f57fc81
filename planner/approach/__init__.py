"""Required approaches and what the arm can do with the tool point exactly on a target.

- :mod:`~planner.approach.sets`: :class:`ApproachSet`, the set of tool axes that do a task.
- :mod:`~planner.approach.exact`: :func:`best_approach` / :func:`best_approaches`, the
  certified exact-position analysis (pan free) and its :class:`ExactApproach` result.
"""

from planner.approach.exact import (
    ExactApproach,
    best_approach,
    best_approach_errors,
    best_approaches,
)
from planner.approach.sets import APPROACH_KINDS, ApproachSet, band_distance

__all__ = [
    "APPROACH_KINDS",
    "ApproachSet",
    "ExactApproach",
    "band_distance",
    "best_approach",
    "best_approach_errors",
    "best_approaches",
]
