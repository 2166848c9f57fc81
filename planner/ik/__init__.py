"""Exact weighted inverse kinematics.

- :mod:`~planner.ik.result`: :class:`IKResult` and :data:`DEFAULT_WEIGHTS`.
- :mod:`~planner.ik.nlp`: the CasADi NLP (:func:`build_ik_nlp`) and IPOPT on it.
- :mod:`~planner.ik.seeds`: the starting points of the global search.
- :mod:`~planner.ik.solve`: :func:`solve_ik`, the certified global weighted solve.
"""

from planner.ik.nlp import IPOPT_OPTIONS, build_ik_nlp
from planner.ik.result import DEFAULT_WEIGHTS, IKResult
from planner.ik.solve import as_approach_set, solve_ik

__all__ = [
    "DEFAULT_WEIGHTS",
    "IKResult",
    "IPOPT_OPTIONS",
    "as_approach_set",
    "build_ik_nlp",
    "solve_ik",
]
