"""Required approaches and what the arm can do with the tool point exactly on a target.

- :mod:`~planner.approach.sets`: :class:`ApproachSet`, the set of tool axes that do a task.
- :mod:`~planner.approach.exact`: :func:`best_approach` / :func:`best_approaches`, the
  certified exact-position analysis (pan free) and its :class:`ExactApproach` result
  (:func:`exact_rows`: the same as arrays, :class:`ExactRows`).
"""

from planner._lazy import lazy_exports

__all__ = [
    "APPROACH_KINDS",
    "ApproachSet",
    "ExactApproach",
    "ExactRows",
    "band_distance",
    "best_approach",
    "best_approach_errors",
    "best_approaches",
    "exact_rows",
]


__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "planner.approach.exact": (
            "ExactApproach",
            "ExactRows",
            "best_approach",
            "best_approach_errors",
            "best_approaches",
            "exact_rows",
        ),
        "planner.approach.sets": ("APPROACH_KINDS", "ApproachSet", "band_distance"),
    },
)
