"""The interactive 3D page (``planner viz``): drag a target and watch the planner answer.

:mod:`planner.viz.state` holds the pure part (target pose and mode in, what the page shows
out), usable and testable without a browser or viser; :mod:`planner.viz.server` the viser
server (the ``viz`` extra: ``pip install 'fiveaxis-planner[viz]'``), imported only when a
server starts.
"""

from __future__ import annotations

from planner.viz.reach import ReachSection, reach_section
from planner.viz.state import (
    DEFAULT_TOLERANCE_DEG,
    DEFAULT_TOLERANCE_MM,
    VERDICT_COLOURS,
    ViewRequest,
    ViewState,
    judge_view,
    request_from_gizmo,
    solve_view,
    view_state,
)

__all__ = [
    "DEFAULT_TOLERANCE_DEG",
    "DEFAULT_TOLERANCE_MM",
    "ReachSection",
    "VERDICT_COLOURS",
    "ViewRequest",
    "ViewState",
    "VizApp",
    "judge_view",
    "reach_section",
    "request_from_gizmo",
    "solve_view",
    "view_state",
]


def __getattr__(name: str):
    if name == "VizApp":  # the server, and with it viser, only when asked for
        from planner.viz.server import VizApp

        return VizApp
    raise AttributeError(f"module 'planner.viz' has no attribute {name!r}")
