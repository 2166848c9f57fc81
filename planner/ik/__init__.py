"""Exact weighted inverse kinematics.

- :mod:`~planner.ik.result`: :class:`IKResult`, :class:`IKBatch` and :data:`DEFAULT_WEIGHTS`.
- :mod:`~planner.ik.nlp`: the CasADi NLP (:func:`build_ik_nlp`) and IPOPT on it.
- :mod:`~planner.ik.seeds`: the starting points of the global search.
- :mod:`~planner.ik.jaw`: :func:`best_jaw_pose`, the best pose when the jaw line is
  required too.
- :mod:`~planner.ik.solve`: :func:`solve_ik_batch`, the certified global weighted solve of
  many targets, and :func:`solve_ik`, the same for one.
"""

from planner._lazy import lazy_exports

__all__ = [
    "DEFAULT_WEIGHTS",
    "IKBatch",
    "IKResult",
    "IPOPT_OPTIONS",
    "JawPose",
    "MAX_WEIGHT",
    "MIN_WEIGHT",
    "as_approach_set",
    "best_jaw_pose",
    "build_ik_nlp",
    "check_weights",
    "exact_position_answers",
    "jaw_error_rad",
    "jaw_error_upper_bounds",
    "solve_ik",
    "solve_ik_batch",
]


__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "planner.ik.jaw": (
            "JawPose",
            "best_jaw_pose",
            "jaw_error_rad",
            "jaw_error_upper_bounds",
        ),
        "planner.ik.nlp": ("IPOPT_OPTIONS", "build_ik_nlp"),
        "planner.ik.result": ("DEFAULT_WEIGHTS", "IKBatch", "IKResult"),
        "planner.ik.solve": (
            "MAX_WEIGHT",
            "MIN_WEIGHT",
            "as_approach_set",
            "check_weights",
            "exact_position_answers",
            "solve_ik",
            "solve_ik_batch",
        ),
    },
)
