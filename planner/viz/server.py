"""The interactive page: a viser server that answers a draggable target live.

:class:`VizApp` puts the page together: the 3D scene
(:class:`planner.viz.drawing.SceneDrawing`: the arm, the table or a problem's scene, the
arm plane and a target gizmo whose z axis is the approach arrow), the panel
(:class:`planner.viz.gui.Panel`) and the background work
(:class:`planner.viz.worker.Solver` and :class:`planner.viz.worker.MapWorker`), behind the
page's guard (:mod:`planner.viz.guard`); it holds the scene as it stands and runs the fix.
Every change of the target (a drag on the page, the GUI fields, or :meth:`VizApp.set_target`
from Python) goes to the solver, which keeps only the newest request: the arm moves with
:func:`planner.viz.state.solve_view`, then, if no newer request is waiting, the arrow takes
the colour of :func:`planner.viz.state.judge_view`'s verdict. The numbers shown are the
same as ``planner ik`` prints for the same input.

viser is an optional dependency (the ``viz`` extra), imported when a server starts.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable

import numpy as np

from planner.errors import InputError, PlannerError
from planner.lerobot import MissingDependency
from planner.model import Robot
from planner.viz.drawing import SceneDrawing, camera_view
from planner.viz.fix import SceneMove, find_fix, fix_markdown
from planner.viz.guard import OriginPolicy, PageGuard
from planner.viz.gui import Panel, quiet_callback
from planner.viz.ports import DEFAULT_PORT, PortInUse, check_port, free_port
from planner.viz.reach import ReachSection
from planner.viz.scene import ProblemScene, problem_scene
from planner.viz.state import (
    ViewState,
    body_poses,
    plane_pose,
    verdict_figures,
    verdict_text,
    wxyz_to_matrix,
)
from planner.viz.worker import MapWorker, Solver

__all__ = ["VizApp", "PortInUse", "require_viser", "check_port", "free_port", "DEFAULT_PORT"]

log = logging.getLogger("planner.viz")


def require_viser():
    """The viser module, or a one-line error saying how to install it."""
    try:
        import viser
    except ImportError:
        raise MissingDependency(
            "planner viz needs viser, which is not installed: pip install 'fiveaxis-planner[viz]'"
        ) from None
    return viser


def _handle(part: str, name: str) -> property:
    """One of the page's handles, as an attribute of the app (``app.gui_target`` is
    ``app.panel.target``)."""
    return property(lambda self: getattr(getattr(self, part), name))


class VizApp:
    """A running page for one robot (and optionally one problem).

    Args:
        robot: the arm.
        problem: a validated problem (:func:`planner.problem.load_problem`) whose scene and
            targets to show; its robot must be ``robot`` (:func:`planner.problem.robot_for`).
        host, port: where to listen (port 0: any free port).
        fix: the function behind the 'fix' button, with the signature of
            :func:`planner.viz.fix.find_fix` (the default: the placement planner).
        allow_origins: web origins besides the page's own (``http://host:port``) whose
            pages may connect, for a page opened under another name (a machine name,
            a reverse proxy); see :mod:`planner.viz.guard`.
        environment_map: light the scene with viser's image-based lighting (nicer, but each
            frame costs several times more where WebGL renders in software).
        verbose: let viser print connection messages.

    The page's parts are :attr:`drawing` (the 3D scene), :attr:`panel` (the GUI) and
    :attr:`solver` (the worker thread); their handles are also attributes of the app:
    ``gui_target`` for ``panel.target`` and so on for every field of
    :class:`planner.viz.gui.Panel`, and ``gizmo``, ``body_nodes``, ``frame_nodes``,
    ``plane_node``, ``arrow``, ``target_ball`` and ``map_cloud`` of
    :class:`planner.viz.drawing.SceneDrawing`.

    Raises:
        MissingDependency: viser is not installed.
        PortInUse: the port is taken (the message names a free one).
        InputError: an origin in ``allow_origins`` is malformed.
    """

    gui_problem_target = _handle("panel", "problem_target")
    gui_target = _handle("panel", "target")
    gui_approach = _handle("panel", "approach")
    gui_exact = _handle("panel", "exact")
    gui_weights = _handle("panel", "weights")
    gui_tolerance = _handle("panel", "tolerance")
    gui_verdict = _handle("panel", "verdict")
    gui_verdict_error = _handle("panel", "verdict_error")
    gui_verdict_position = _handle("panel", "verdict_position")
    gui_lower_bound = _handle("panel", "lower_bound")
    gui_arm_heading = _handle("panel", "arm_heading")
    gui_status = _handle("panel", "status")
    gui_approach_error = _handle("panel", "approach_error")
    gui_position_error = _handle("panel", "position_error")
    gui_joints = _handle("panel", "joints")
    gui_update = _handle("panel", "update")
    gui_map = _handle("panel", "map")
    gui_map_info = _handle("panel", "map_info")
    gui_fix = _handle("panel", "fix")
    gui_fix_info = _handle("panel", "fix_info")
    gizmo = _handle("drawing", "gizmo")
    body_nodes = _handle("drawing", "body_nodes")
    frame_nodes = _handle("drawing", "frame_nodes")
    plane_node = _handle("drawing", "plane_node")
    arrow = _handle("drawing", "arrow")
    target_ball = _handle("drawing", "target_ball")
    map_cloud = _handle("drawing", "map_cloud")

    def __init__(
        self,
        robot: Robot,
        problem=None,
        *,
        host: str = "127.0.0.1",
        port: int = DEFAULT_PORT,
        fix: Callable | None = None,
        environment_map: bool = False,
        verbose: bool = False,
        allow_origins: tuple[str, ...] = (),
    ) -> None:
        viser = require_viser()
        check_port(host, port)
        OriginPolicy.for_page(host, max(port, 1), allow_origins)  # malformed origins: now
        self.guard = PageGuard(OriginPolicy(frozenset(), frozenset()), gizmo_names=("/target",))
        self.robot = robot
        self.problem = problem
        self._scene_data: ProblemScene | None = (
            problem_scene(problem, robot) if problem is not None else None
        )
        self._resolved = self._resolve() if problem is not None else []
        self._fix_fn = fix
        with self.guard.serving():
            self.server = viser.ViserServer(
                host=host, port=port, label="planner viz", verbose=verbose
            )
        if port != 0 and self.server.get_port() != port:  # taken between the check and now
            self.server.stop()
            raise PortInUse(host, port, free_port(host, port))
        self.host = host
        self.port = int(self.server.get_port())
        self.guard.policy = OriginPolicy.for_page(host, self.port, allow_origins)

        self._state: ViewState | None = None
        self._error: str | None = None
        self._notes: tuple[str, ...] = ()
        self._workpiece_poses: dict = {}  # workpieces moved by a fix: name -> (x, y, yaw)
        self._turntable_deg: float | None = None  # the turntable's angle after a fix
        self._file_robot = robot  # the robot as the problem puts it (before any fix)
        self.fix_seconds = 1.2  # how long the fix's animation takes
        self.last_fix: SceneMove | None = None  # the last fix applied
        self._selected: int | None = None
        self._fix_lock = threading.Lock()
        self.fix_runs = 0  # fixes computed (a click while one runs joins it)
        self.fix_clicks_coalesced = 0
        self.solver = Solver(self._show, self._show_verdict, self._outcome)
        self._map = MapWorker(self._show_map, self._map_failed)

        with self.server.atomic():
            self.drawing = SceneDrawing(
                self.server,
                robot,
                self._scene_data,
                self._resolved,
                environment_map=environment_map,
            )
            self.drawing.gizmo.on_update(quiet_callback(self._on_gizmo))
            self.panel = Panel(
                self.server.gui,
                robot,
                [t.name for t in self._resolved],
                fix_unavailable=None if self._can_fix() else self._fix_unavailable_reason(),
                on_input=self._on_gui,
                on_problem_target=self._on_problem_target,
                on_map=lambda _: self._request_map(),
                on_fix=lambda _: self.run_fix(),
            )
        self.guard.set_inputs(self.panel.input_specs(self._can_fix))
        self.solver.start()
        if self._resolved:
            self._select_target(0)
        else:
            self._submit()

    # ------------------------------------------------------------------ public API

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}"

    @property
    def state(self) -> ViewState | None:
        """The state shown now (the newest one fully drawn)."""
        return self._state

    @property
    def submitted(self) -> int:
        """How many requests have been made; the page's answer counter reaches it."""
        return self.solver.submitted

    @property
    def update_times_s(self) -> list[float]:
        """Per answer, the time [s] to solve it and draw it."""
        return self.solver.update_times_s

    @property
    def error(self) -> str | None:
        """The message shown for the last request that failed, or None."""
        return self._error

    @property
    def notes(self) -> tuple[str, ...]:
        """The units warnings of the last request answered (a target 5 m or more from the
        base: millimetres?), as shown under the verdict and logged, one line each."""
        return self._notes

    def set_target(self, target, approach=None) -> None:
        """Set the target (tool point [m] and approach axis, base frame) through the page's
        GUI fields, exactly as typing them on the page does."""
        if approach is not None:
            self.panel.approach.value = tuple(float(v) for v in approach)
        self.panel.target.value = tuple(float(v) for v in target)

    def wait_idle(self, timeout: float = 120.0) -> ViewState | None:
        """Wait until every request has been answered and drawn; the state shown."""
        self.solver.wait_idle(timeout)
        return self._state

    def wait_map(self, timeout: float = 120.0) -> ReachSection | None:
        """Wait for the reachability map of the state shown (None when the map is off)."""
        return self._map.wait(timeout)

    def displayed(self) -> dict:
        """The figures as the page's fields hold them (what a viewer reads)."""
        return {**self.panel.displayed(), "arrow_colour": self.drawing.arrow_colour()}

    def serve_forever(self) -> None:
        try:
            while True:
                time.sleep(3600)
        finally:
            self.stop()

    def stop(self) -> None:
        self._map.cancel()
        self.solver.stop(timeout=10)
        self.server.stop()

    def __enter__(self) -> VizApp:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    # ------------------------------------------------------------------ inputs

    def _submit(self) -> None:
        try:
            selected = None
            if self._selected is not None:
                selected = (self._resolved[self._selected], self._nominal_base(self._selected))
            req = self.panel.request(selected)
        except PlannerError as exc:
            self._notes = ()  # the warnings were the last answer's
            self.panel.show_notes(())
            self._show_error(str(exc))
            return
        self.solver.submit(self.robot, req)

    def _on_gui(self, _event) -> None:
        axis = np.array(self.panel.approach.value, dtype=float)
        target = np.array(self.panel.target.value, dtype=float)
        if np.all(np.isfinite(target)) and np.all(np.isfinite(axis)) and np.linalg.norm(axis) > 0:
            self.drawing.place_target(self.robot, target, axis)
        self._submit()

    def _on_gizmo(self, event) -> None:
        g = event.target
        T_bw = np.linalg.inv(self.robot.T_world_base)
        p = T_bw[:3, :3] @ np.asarray(g.position, dtype=float) + T_bw[:3, 3]
        a = T_bw[:3, :3] @ wxyz_to_matrix(g.wxyz)[:, 2]
        with self.panel.quiet():
            self.panel.target.value = tuple(float(v) for v in p)
            self.panel.approach.value = tuple(float(v) for v in a)
        self._submit()

    def _nominal_base(self, i: int) -> np.ndarray:
        rt = self._resolved[i]
        if self._scene_data is None:  # only problems have targets to pick
            raise InputError("no problem loaded: there are no problem targets")
        m = self._scene_data.targets[i]
        R = rt.T_base_frame[:3, :3]
        a = R @ m.axis
        return a / np.linalg.norm(a)

    def _select_target(self, i: int) -> None:
        self._selected = i
        rt = self._resolved[i]
        with self.panel.quiet():
            self.panel.tolerance.value = (rt.tolerance_deg, rt.tolerance_mm)
            self.panel.approach.value = tuple(float(v) for v in self._nominal_base(i))
            self.panel.target.value = tuple(float(v) for v in rt.point)
            if self.panel.problem_target.value != rt.name:
                self.panel.problem_target.value = rt.name
        self._on_gui(None)

    def _on_problem_target(self, _event) -> None:
        name = self.panel.problem_target.value
        names = [t.name for t in self._resolved]
        if name in names:
            self._select_target(names.index(name))
        else:
            self._selected = None
            self._submit()

    # ------------------------------------------------------------------ answers

    def _show(self, state: ViewState, seq: int) -> None:
        with self.server.atomic():
            self.drawing.show_arm(state)
            self.panel.show_answer(state, seq)
            self._state = state
        self.server.flush()

    def _show_verdict(self, state: ViewState) -> None:
        v = state.verdict
        if v is not None:
            figures = verdict_figures(v, state.request)
            with self.server.atomic():
                if v.verdict != self.panel.verdict_name:  # a new colour costs the page a frame
                    self.drawing.colour_target(state.arrow_colour)
                self.panel.show_verdict(v.verdict, figures, verdict_text(figures))
                self._state = state
            self.server.flush()
        self._request_map()

    def _outcome(self, message: str | None, notes: tuple[str, ...] = ()) -> None:
        for text in notes:
            log.warning("planner viz: warning: %s", text)
        self._notes = tuple(notes)
        self.panel.show_notes(notes)
        if message is None:
            self._error = None
        else:
            self._show_error(message)

    def _show_error(self, message: str) -> None:
        self._error = message
        self.panel.show_error(message)

    # ------------------------------------------------------------------ map

    def _request_map(self) -> None:
        gen = self._map.begin()
        state = self._state
        if not self.panel.map.value or state is None:
            self.drawing.hide_map()
            self.panel.map_info.content = ""
            self._map.clear(gen)
            return
        self.panel.map_info.content = "computing…"
        T_base_plane = plane_pose(self.robot, state.q)
        self._map.compute(
            gen, self.robot, state.request.approach, T_base_plane, state.request.tolerance_deg
        )

    def _show_map(self, sec: ReachSection, tol_deg: float) -> None:
        ok = sec.reachable
        with self.server.atomic():
            self.drawing.show_map(self.robot, sec.points[ok], sec.colours(tol_deg)[ok])
            n_ok = int(np.sum(np.degrees(sec.error_rad[ok]) <= tol_deg))
            self.panel.map_info.content = (
                f"{int(ok.sum())} of {len(ok)} cells reachable, {n_ok} within {tol_deg:g} deg"
            )
        self.server.flush()

    def _map_failed(self, message: str) -> None:
        self.panel.map_info.content = message

    # ------------------------------------------------------------------ problems and the fix

    def _resolve(self, workpiece_poses=None):
        from planner.problem import resolve_targets

        return resolve_targets(self.problem, self.robot, workpiece_poses=workpiece_poses)

    def _can_fix(self) -> bool:
        if self.problem is None:
            return False
        if self._fix_fn is not None:
            return True
        from planner.placement import fix_kinds

        return bool(fix_kinds(self.problem))

    def _fix_unavailable_reason(self) -> str:
        if self.problem is None:
            return "load a problem file (planner viz FILE.toml) to move its workpiece or base"
        return "nothing in this problem may move (no workpiece placement, turntable or mobile base)"

    def run_fix(self) -> SceneMove | None:
        """Run the planner's fix for the problem and animate the scene to it (what the
        'fix' button does); the move, or None when there is none.

        One fix runs at a time: a call (a click) while one runs joins it and returns
        None at once (counted in :attr:`fix_clicks_coalesced`); the placement solvers are
        not safe to run side by side, and the one answer is the same anyway.
        """
        if not self._fix_lock.acquire(blocking=False):
            self.fix_clicks_coalesced += 1
            return None
        try:
            return self._run_fix()
        finally:
            self._fix_lock.release()

    def _run_fix(self) -> SceneMove | None:
        if not self._can_fix():
            self._show_error(self._fix_unavailable_reason())
            return None
        self.fix_runs += 1
        self.panel.fix.disabled = True
        try:
            fn = self._fix_fn or find_fix
            move = fn(
                self.problem,
                self._file_robot,
                workpiece_poses=dict(self._workpiece_poses),
                turntable_deg=self._turntable_deg,
                base_pose=self.robot.base_pose,
            )
            if not move.feasible:
                self.panel.fix_info.content = fix_markdown(move)
                self._show_error(f"no fix: {move.summary}")
                self._notify("no fix", move.summary)
                return move
            self.animate(move)
            self.last_fix = move
            self.panel.fix_info.content = fix_markdown(move)
            self._notify("fix", move.summary)
            return move
        except PlannerError as exc:
            self._show_error(str(exc))
            return None
        finally:
            self.panel.fix.disabled = False

    def _notify(self, title: str, body: str) -> None:
        for client in self.server.get_clients().values():
            client.add_notification(title, body, auto_close_seconds=10.0)

    def animate(self, move: SceneMove, seconds: float | None = None, steps: int = 30) -> None:
        """Move the workpieces and the base along a fix's path over ``seconds`` (default
        :attr:`fix_seconds`), then answer the selected target again where it now is."""
        seconds = self.fix_seconds if seconds is None else float(seconds)
        q = self._state.q if self._state is not None else np.zeros(5)
        for k in range(1, steps + 1):
            s = 0.5 - 0.5 * math.cos(math.pi * k / steps)  # ease in and out
            bp = move.base_pose(s)
            robot = self._file_robot.with_base_pose(*bp) if bp is not None else self.robot
            with self.server.atomic():
                for n, pose in move.workpiece_poses(s).items():
                    self.drawing.place_frame(n, self.problem.T_world_workpiece(n, pose))
                if bp is not None:
                    self.drawing.show_bodies(body_poses(robot, q))
                    self.drawing.place_frame("base", robot.T_world_base)
            self.server.flush()
            if k < steps:
                time.sleep(seconds / steps)
        end = move.base_pose(1.0)
        if end is not None:
            self.robot = self._file_robot.with_base_pose(*end)
            look_at, position = camera_view(self.robot, self._resolved)
            for client in self.server.get_clients().values():  # follow the base
                client.camera.look_at = look_at
                client.camera.position = position
        self._workpiece_poses.update(move.workpiece_poses(1.0))
        if move.turntable_deg is not None:
            self._turntable_deg = move.turntable_deg
        self._resolved = self._resolve(self._workpiece_poses)
        if self._selected is not None:
            self._select_target(self._selected)
        else:
            self._submit()
