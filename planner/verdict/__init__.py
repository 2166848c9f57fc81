"""Verdicts: works, marginal or impossible, per target, with the reason in words.

- :mod:`~planner.verdict.judge`: :func:`judge_target`, the verdict on one target.
- :mod:`~planner.verdict.check`: :func:`check_problem`, a verdict per target of a file.
- :mod:`~planner.verdict.explain`: where an approach error comes from, in words.
"""

from planner._lazy import lazy_exports

__all__ = [
    "MARGINAL_DEG",
    "REASONS",
    "CheckRow",
    "Verdict",
    "check_problem",
    "explain_ik",
    "inside_scene",
    "judge_target",
    "radial_direction",
]


__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "planner.verdict.check": ("CheckRow", "check_problem", "inside_scene"),
        "planner.verdict.explain": ("explain_ik", "radial_direction"),
        "planner.verdict.judge": ("MARGINAL_DEG", "REASONS", "Verdict", "judge_target"),
    },
)
