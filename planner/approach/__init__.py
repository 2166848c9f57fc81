"""Required approaches and what the arm can do with the tool point exactly on a target.

- :mod:`~planner.approach.sets`: :class:`ApproachSet`, the set of tool axes that do a task.
- :mod:`~planner.approach.exact`: :func:`best_approach` / :func:`best_approaches`, the
  certified exact-position analysis (pan free) and its :class:`ExactApproach` result.
"""

from planner._lazy import lazy_exports

__all__ = [
    "APPROACH_KINDS",
    "ApproachSet",
    "ExactApproach",
    "band_distance",
    "best_approach",
    "best_approach_errors",
    "best_approaches",
]


__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "planner.approach.exact": (
            "ExactApproach",
            "best_approach",
            "best_approach_errors",
            "best_approaches",
        ),
        "planner.approach.sets": ("APPROACH_KINDS", "ApproachSet", "band_distance"),
    },
)
