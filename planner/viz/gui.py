"""The page's panel: its GUI fields, what each accepts, and the request they make.

:class:`Panel` adds the panel's folders (target, answer, reachability map) and the fix
button to a viser GUI, reads its input fields into a :class:`planner.viz.state.ViewRequest`
(:meth:`Panel.request`), states what a client may send each field
(:meth:`Panel.input_specs`, for :class:`planner.viz.guard.PageGuard`) and writes answers,
verdicts and errors into its answer fields. :func:`quiet_callback` keeps a failing GUI
callback from leaving a traceback in the server log.
"""

from __future__ import annotations

import contextlib
import functools
import html
import logging
import math
import threading
from collections.abc import Callable, Iterator, Sequence

import numpy as np

from planner.approach import ApproachSet
from planner.ik import DEFAULT_WEIGHTS, MAX_WEIGHT, MIN_WEIGHT
from planner.model import Robot
from planner.viz.drawing import START_APPROACH, START_TARGET
from planner.viz.guard import InputSpec
from planner.viz.state import (
    DEFAULT_TOLERANCE_DEG,
    DEFAULT_TOLERANCE_MM,
    VERDICT_COLOURS,
    ViewRequest,
    ViewState,
)

__all__ = ["Panel", "quiet_callback"]

log = logging.getLogger("planner.viz")

_MAX_TARGET_M = 100.0
"""Largest coordinate [m] of a target typed or dragged on the page (base frame)."""


def quiet_callback(fn: Callable) -> Callable:
    """A GUI callback that never leaves a traceback in the server log: a failure is one
    logged line (the page shows planner errors itself)."""

    @functools.wraps(fn)
    def run(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - the server must keep serving
            log.warning(
                "planner viz: %s failed: %s: %s",
                getattr(fn, "__name__", "a callback"),
                type(exc).__name__,
                " ".join(str(exc).split())[:300],
            )
            return None

    return run


def _update_html(seq: int, solve_time_s: float) -> str:
    """The answered-request counter; ``data-planner-update`` lets a page script (the
    benchmark) see when an answer has arrived."""
    t = "" if not math.isfinite(solve_time_s) else f" · IK {1000 * solve_time_s:.1f} ms"
    return (
        f'<div data-planner-update="{seq}" style="font-size:0.8em;color:#888;'
        f'padding:0 8px">answer {seq}{t}</div>'
    )


def _arm_heading(exact: bool = False) -> str:
    mode = "exact position" if exact else "weighted"
    return f"**The arm shown**: planner ik ({mode}), its own figures"


def _verdict_html(verdict: str, reason: str) -> str:
    r, g, b = VERDICT_COLOURS[verdict]
    text = verdict if verdict != "pending" else "judging…"
    return (
        f'<div style="padding:4px 8px;border-radius:4px;background:rgb({r},{g},{b});'
        f'color:white;font-weight:600">verdict: {text}</div>'
        f'<div style="font-size:0.85em;padding:2px 8px">{reason}</div>'
    )


def _notes_html(notes: Sequence[str]) -> str:
    """The units warnings of the answer shown, under the verdict."""
    return "".join(
        '<div style="font-size:0.85em;padding:2px 8px;color:rgb(180,95,6);font-weight:600">'
        f"warning: {html.escape(n)}</div>"
        for n in notes
    )


def _solver_set(s) -> ApproachSet:
    """A problem's approach set as the solvers' :class:`planner.approach.ApproachSet`."""
    if isinstance(s, ApproachSet):
        return s
    return ApproachSet(
        s.kind, s.axis, s.centre, float(s.min_angle_rad), float(s.max_angle_rad), s.jaw
    )


class Panel:
    """The GUI panel of one page, added to ``gui`` (a viser server's ``gui``) when made.

    Args:
        gui: where to add the fields.
        robot: the arm (its name heads the panel; a field per joint).
        target_names: the problem's targets, offered in a dropdown (none: no dropdown).
        fix_unavailable: why the fix button is disabled, or None when it is enabled.
        on_input: called with the event when a target field changes (not while
            :meth:`quiet`).
        on_problem_target: called when another problem target is picked (not while
            :meth:`quiet`).
        on_map: called when the map is switched on or off.
        on_fix: called when the fix button is clicked.

    The callbacks run through :func:`quiet_callback`. Each field is an attribute:
    ``problem_target`` (None without targets), ``target``, ``approach``, ``exact``,
    ``weights``, ``tolerance`` (the inputs), ``verdict``, ``verdict_error``,
    ``verdict_position``, ``lower_bound``, ``arm_heading``, ``status``, ``approach_error``,
    ``position_error``, ``joints`` (by joint name), ``update`` (the answers), ``map``,
    ``map_info``, ``fix`` and ``fix_info``; ``verdict_name`` is the verdict shown.
    """

    def __init__(
        self,
        gui,
        robot: Robot,
        target_names: Sequence[str],
        *,
        fix_unavailable: str | None,
        on_input: Callable,
        on_problem_target: Callable,
        on_map: Callable,
        on_fix: Callable,
    ) -> None:
        self._quiet = threading.local()
        gui.add_markdown(
            f"**{robot.name}** — drag the gizmo: its origin is the tool point, its "
            "z axis (the arrow) the approach the gripper travels along. Base frame, metres."
        )
        self.problem_target = None
        with gui.add_folder("Target"):
            if target_names:
                names = ["(dragged)", *target_names]
                self.problem_target = gui.add_dropdown(
                    "problem target", names, initial_value=names[1]
                )
                self.problem_target.on_update(quiet_callback(self._unless_quiet(on_problem_target)))
            self.target = gui.add_vector3("point (m)", START_TARGET, step=0.001)
            self.approach = gui.add_vector3("approach", START_APPROACH, step=0.001)
            self.exact = gui.add_checkbox(
                "exact position",
                False,
                hint="keep the tool point exactly on the target "
                "(planner ik --exact-position); off: the weighted trade-off",
            )
            self.weights = gui.add_vector2(
                "weights WP WA",
                DEFAULT_WEIGHTS,
                step=0.1,
                hint="weighted mode: WP |p - p*|^2 + WA |a - a*|^2, p in metres",
            )
            self.tolerance = gui.add_vector2(
                "tolerance deg mm",
                (DEFAULT_TOLERANCE_DEG, DEFAULT_TOLERANCE_MM),
                step=0.1,
                hint="the verdict's tolerances: works within them, marginal up to 10 deg",
            )
        with gui.add_folder("Answer"):
            self._verdict_body = _verdict_html("pending", "")  # the verdict or an error
            self._notes = ""  # the answer's units warnings, under it
            self.verdict = gui.add_html(self._verdict_body)
            # the verdict's own figures: the best approach with the tool point anywhere
            # inside the position tolerance, and the bound with it exactly on the target
            self.verdict_error = gui.add_number(
                "verdict: approach error (deg)",
                0.0,
                step=0.001,
                disabled=True,
                hint="the verdict's: the smallest approach error with the tool point within "
                "the position tolerance",
            )
            self.verdict_position = gui.add_number(
                "verdict: position error (mm)",
                0.0,
                step=0.001,
                disabled=True,
                hint="the verdict's: where the tool point is for that approach",
            )
            self.lower_bound = gui.add_number(
                "lower bound, exact position (deg)",
                0.0,
                step=0.001,
                disabled=True,
                hint="certified: no configuration with the tool point exactly on the target "
                "does better (with the position tolerance the verdict can do better)",
            )
            self.arm_heading = gui.add_markdown(_arm_heading())
            self.status = gui.add_text("status", "", disabled=True)
            self.approach_error = gui.add_number(
                "approach error (deg)", 0.0, step=0.001, disabled=True
            )
            self.position_error = gui.add_number(
                "position error (mm)", 0.0, step=0.001, disabled=True
            )
            self.joints = {
                n: gui.add_number(f"{n} (deg)", 0.0, step=0.01, disabled=True)
                for n in robot.joint_names
            }
            self.update = gui.add_html(_update_html(0, math.nan))
        with gui.add_folder("Reachability map"):
            self.map = gui.add_checkbox(
                "show map",
                False,
                hint="exact-position error of this approach over the arm "
                "plane: green within tolerance, amber up to 10 deg, red beyond",
            )
            self.map_info = gui.add_markdown("")
        self.fix = gui.add_button(
            "fix (placement / base)",
            disabled=fix_unavailable is not None,
            hint="move the workpiece or the LeKiwi base so that the target works"
            if fix_unavailable is None
            else fix_unavailable,
        )
        self.fix.on_click(quiet_callback(on_fix))
        self.fix_info = gui.add_markdown("")
        self.verdict_name = "pending"
        for h in self.inputs():
            h.on_update(quiet_callback(self._unless_quiet(on_input)))
        self.map.on_update(quiet_callback(on_map))

    # ------------------------------------------------------------------ inputs

    def inputs(self) -> tuple:
        """The fields that make the request: point, approach, mode, weights, tolerances."""
        return (self.target, self.approach, self.exact, self.weights, self.tolerance)

    @contextlib.contextmanager
    def quiet(self) -> Iterator[None]:
        """Set fields from this thread without calling ``on_input`` or
        ``on_problem_target``."""
        self._quiet.on = True
        try:
            yield
        finally:
            self._quiet.on = False

    def _unless_quiet(self, fn: Callable) -> Callable:
        @functools.wraps(fn)
        def run(*args, **kwargs):
            if getattr(self._quiet, "on", False):
                return None
            return fn(*args, **kwargs)

        return run

    def request(self, selected=None) -> ViewRequest:
        """The request the input fields make.

        Args:
            selected: ``(target, nominal_axis)`` for the problem target picked (a resolved
                target and its nominal approach axis in the base frame), or None. While
                the approach field holds that axis the request takes the target's own
                approach set, and while the point is the target's too, its name.

        Raises:
            PlannerError: a field holds what no request may (a zero approach axis).
        """
        target = np.array(self.target.value, dtype=float)
        axis = np.array(self.approach.value, dtype=float)
        approach = ApproachSet.single(axis)  # as `planner ik --approach` makes it
        tol_deg, tol_mm = self.tolerance.value
        label = ""
        if selected is not None:
            rt, nominal = selected
            n = float(np.linalg.norm(axis))
            same_axis = n > 0 and float(np.linalg.norm(axis / n - nominal)) < 1e-9
            same_point = float(np.linalg.norm(target - rt.point)) < 1e-12
            if same_axis:
                approach = _solver_set(rt.approach)
            if same_axis and same_point:
                label = rt.name
        return ViewRequest(
            target=target,
            approach=approach,
            exact_position=bool(self.exact.value),
            weights=tuple(self.weights.value),
            tolerance_deg=tol_deg,
            tolerance_mm=tol_mm,
            label=label,
        )

    def input_specs(self, can_fix: Callable[[], bool]) -> dict[str, InputSpec]:
        """What each field accepts from a client, by viser uuid: the inputs with their
        ranges, the answer fields nothing (see :mod:`planner.viz.guard`); the fix button
        while ``can_fix()``."""
        from planner.problem import MIN_TOLERANCE_DEG, MIN_TOLERANCE_MM

        big = _MAX_TARGET_M
        specs = [
            (self.target, InputSpec.vector("point (m)", 3, (-big,) * 3, (big,) * 3)),
            (self.approach, InputSpec.vector("approach", 3, (-1e3,) * 3, (1e3,) * 3)),
            (self.exact, InputSpec.boolean("exact position")),
            (
                self.weights,
                InputSpec.vector("weights WP WA", 2, (MIN_WEIGHT,) * 2, (MAX_WEIGHT,) * 2),
            ),
            (
                self.tolerance,
                InputSpec.vector(
                    "tolerance deg mm",
                    2,
                    (MIN_TOLERANCE_DEG, MIN_TOLERANCE_MM),
                    (179.999, 1e6),
                ),
            ),
            (self.map, InputSpec.boolean("show map")),
            # clicks while a fix runs go through, and join it (run_fix coalesces them)
            (self.fix, InputSpec.button("fix", can_fix)),
        ]
        if self.problem_target is not None:
            options = self.problem_target
            specs.append(
                (options, InputSpec.choice("problem target", lambda: tuple(options.options)))
            )
        for h in (
            self.status,
            self.approach_error,
            self.position_error,
            self.verdict_error,
            self.verdict_position,
            self.lower_bound,
            *self.joints.values(),
        ):
            specs.append((h, InputSpec.output(h.label)))
        # viser's handles know their uuid only as _impl.uuid (no public name)
        return {h._impl.uuid: spec for h, spec in specs}

    # ------------------------------------------------------------------ answers

    def show_answer(self, state: ViewState, seq: int) -> None:
        """Write the IK's answer (``state``, the ``seq``-th request) into the fields."""
        f = state.figures
        self.status.value = f["status"] + (
            f" ({state.request.label})" if state.request.label else ""
        )
        self.arm_heading.content = _arm_heading(state.request.exact_position)
        self.approach_error.value = f["approach_error_deg"]
        self.position_error.value = f["position_error_mm"]
        for n, v in f["q_deg"].items():
            self.joints[n].value = v
        self.update.content = _update_html(seq, state.ik.solve_time_s)

    def show_verdict(self, verdict: str, figures: dict, text: str) -> None:
        """Write a verdict (its name, :func:`planner.viz.state.verdict_figures` and
        :func:`planner.viz.state.verdict_text`) into the fields."""
        self._verdict_body = _verdict_html(verdict, text)
        self.verdict_error.value = figures["approach_error_deg"]
        self.verdict_position.value = figures["position_error_mm"]
        if figures["lower_bound_deg"] is None:
            self.lower_bound.visible = False
        else:
            self.lower_bound.visible = True
            self.lower_bound.value = figures["lower_bound_deg"]
        self._render_verdict()
        self.verdict_name = verdict

    def show_error(self, message: str) -> None:
        """Show ``message`` where the verdict stands."""
        self._verdict_body = (
            '<div style="padding:4px 8px;color:rgb(214,39,40);font-weight:600">'
            f"error: {message}</div>"
        )
        self._render_verdict()

    def show_notes(self, notes: Sequence[str]) -> None:
        """Show the answer's warnings (one-line texts; none: no line) under the verdict."""
        self._notes = _notes_html(notes)
        self._render_verdict()

    def _render_verdict(self) -> None:
        content = self._verdict_body + self._notes
        if content != self.verdict.content:  # a resend costs the page a frame
            self.verdict.content = content

    def displayed(self) -> dict:
        """The figures as the fields hold them (what a viewer reads)."""
        return {
            "verdict": self.verdict_name,
            "status": self.status.value,
            "approach_error_deg": self.approach_error.value,
            "position_error_mm": self.position_error.value,
            "lower_bound_deg": self.lower_bound.value if self.lower_bound.visible else None,
            "verdict_approach_error_deg": self.verdict_error.value,
            "verdict_position_error_mm": self.verdict_position.value,
            "verdict_text": self.verdict.content,
            "fix": self.fix_info.content,
            "q_deg": {n: h.value for n, h in self.joints.items()},
        }
