"""The interactive 3D page (``planner viz``): drag a target and watch the planner answer.

:mod:`planner.viz.state` holds the pure part (target pose and mode in, what the page shows
out), usable and testable without a browser or viser; :mod:`planner.viz.server` the viser
server (the ``viz`` extra: ``pip install 'fiveaxis-planner[viz]'``), imported only when a
server starts. The server's parts: :mod:`planner.viz.ports` (is the port free),
:mod:`planner.viz.drawing` (the 3D scene), :mod:`planner.viz.gui` (the panel and the
request it makes), :mod:`planner.viz.worker` (the solver thread and the map),
:mod:`planner.viz.guard` (who may drive the page) and :mod:`planner.viz.fix` (the fix as a
move of the scene).
"""

from __future__ import annotations

from planner._lazy import lazy_exports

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

# the server, and with it viser, only when asked for
__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "planner.viz.reach": ("ReachSection", "reach_section"),
        "planner.viz.server": ("VizApp",),
        "planner.viz.state": (
            "DEFAULT_TOLERANCE_DEG",
            "DEFAULT_TOLERANCE_MM",
            "VERDICT_COLOURS",
            "ViewRequest",
            "ViewState",
            "judge_view",
            "request_from_gizmo",
            "solve_view",
            "view_state",
        ),
    },
)
