"""The interactive page: a viser server that answers a draggable target live.

:class:`VizApp` draws the arm from its collision geometry (coloured per link), the table or
a problem's scene, the arm plane as a translucent sheet and a target gizmo whose z axis is
the approach arrow. Every change of the target (a drag on the page, the GUI fields, or
:meth:`VizApp.set_target` from Python) goes to one worker thread that keeps only the newest
request: it runs :func:`planner.viz.state.solve_view` and moves the arm, then, if no newer
request is waiting, :func:`planner.viz.state.judge_view` and colours the arrow by the
verdict. The numbers shown are the same as ``planner ik`` prints for the same input.

viser is an optional dependency (the ``viz`` extra), imported when a server starts.
"""

from __future__ import annotations

import errno
import functools
import logging
import math
import socket
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from planner.approach import ApproachSet
from planner.errors import InputError, PlannerError
from planner.ik import DEFAULT_WEIGHTS
from planner.lerobot import MissingDependency
from planner.model import Robot
from planner.viz.fix import SceneMove, find_fix, fix_markdown
from planner.viz.guard import InputSpec, OriginPolicy, PageGuard
from planner.viz.meshes import robot_geom_meshes, sheet_mesh, sphere_mesh
from planner.viz.reach import ReachSection, reach_section
from planner.viz.scene import ProblemScene, SceneItem, default_table, problem_scene
from planner.viz.state import (
    DEFAULT_TOLERANCE_DEG,
    DEFAULT_TOLERANCE_MM,
    VERDICT_COLOURS,
    ViewRequest,
    ViewState,
    body_poses,
    judge_view,
    matrix_to_wxyz,
    plane_pose,
    solve_view,
    verdict_figures,
    verdict_text,
    wxyz_for_axis,
    wxyz_to_matrix,
)

__all__ = ["VizApp", "PortInUse", "require_viser", "check_port", "free_port", "DEFAULT_PORT"]

log = logging.getLogger("planner.viz")

DEFAULT_PORT = 8080
_ARROW_LENGTH = 0.12  # [m] drawn from the target on along the approach, into the part
# (behind the target it would hide inside the gripper whenever the approach works)
_SHEET = (-0.08, 0.48, 0.0, 0.42)  # arm-plane sheet extent [m]: x0, x1, z0, z1
_START_TARGET = (0.3388, 0.0, 0.15)
_START_APPROACH = (1.0, 0.0, 0.0)


class PortInUse(InputError):
    """The port asked for is taken; the message names a free one."""

    def __init__(self, host: str, port: int, free: int) -> None:
        self.host, self.port, self.free = host, port, free
        super().__init__(f"port {port} on {host} is already in use; port {free} is free")


def require_viser():
    """The viser module, or a one-line error saying how to install it."""
    try:
        import viser
    except ImportError:
        raise MissingDependency(
            "planner viz needs viser, which is not installed: pip install 'fiveaxis-planner[viz]'"
        ) from None
    return viser


def _can_bind(host: str, port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        # the same option the server's listening socket uses, so a port left in TIME_WAIT
        # by an earlier run counts as free, as it is for the server
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError as exc:
            if exc.errno in (errno.EADDRINUSE, errno.EACCES):
                return False
            raise InputError(f"cannot listen on {host}:{port}: {exc.strerror}") from None
    return True


def free_port(host: str = "127.0.0.1", near: int | None = None) -> int:
    """A port that is free on ``host`` now: the first free one after ``near`` (up to 100
    further), else one the system picks."""
    if near is not None:
        for p in range(near + 1, min(near + 101, 65536)):
            if _can_bind(host, p):
                return p
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def check_port(host: str, port: int) -> None:
    """Raise :class:`PortInUse` (naming a free port) if ``port`` is taken on ``host``."""
    if not isinstance(port, int) or isinstance(port, bool) or not 0 <= port <= 65535:
        raise InputError(f"the port must be an integer from 0 to 65535, got {port!r}")
    if port != 0 and not _can_bind(host, port):
        raise PortInUse(host, port, free_port(host, port))


def _pose_of(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return matrix_to_wxyz(T[:3, :3]), np.array(T[:3, 3], dtype=float)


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

    Raises:
        MissingDependency: viser is not installed.
        PortInUse: the port is taken (the message names a free one).
        InputError: an origin in ``allow_origins`` is malformed.
    """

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
        self._environment_map = environment_map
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

        self._cv = threading.Condition()
        self._pending: tuple[int, Robot, ViewRequest] | None = None
        self._busy = False
        self._stopping = False
        self._seq = 0
        self._shown_seq = 0
        self._state: ViewState | None = None
        self._error: str | None = None
        self._quiet = threading.local()
        self._map_gen = 0
        self._map_gen_done = 0
        self._map_lock = threading.Lock()
        self._map: ReachSection | None = None
        self._workpiece_poses: dict = {}  # workpieces moved by a fix: name -> (x, y, yaw)
        self._turntable_deg: float | None = None  # the turntable's angle after a fix
        self._file_robot = robot  # the robot as the problem puts it (before any fix)
        self.fix_seconds = 1.2  # how long the fix's animation takes
        self.last_fix: SceneMove | None = None  # the last fix applied
        self._selected: int | None = None
        self.update_times_s: list[float] = []
        self._fix_lock = threading.Lock()
        self.fix_runs = 0  # fixes computed (a click while one runs joins it)
        self.fix_clicks_coalesced = 0

        with self.server.atomic():
            self._build_scene()
            self._build_gui()
        self.guard.set_inputs(self._input_specs())
        self._worker = threading.Thread(target=self._work, name="planner-viz", daemon=True)
        self._worker.start()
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
        return self._seq

    @property
    def error(self) -> str | None:
        """The message shown for the last request that failed, or None."""
        return self._error

    def set_target(self, target, approach=None) -> None:
        """Set the target (tool point [m] and approach axis, base frame) through the page's
        GUI fields, exactly as typing them on the page does."""
        if approach is not None:
            self.gui_approach.value = tuple(float(v) for v in approach)
        self.gui_target.value = tuple(float(v) for v in target)

    def wait_idle(self, timeout: float = 120.0) -> ViewState | None:
        """Wait until every request has been answered and drawn; the state shown."""
        deadline = time.monotonic() + timeout
        with self._cv:
            while self._pending is not None or self._busy:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError(f"planner viz: no answer within {timeout:g} s")
                self._cv.wait(left)
        return self._state

    def wait_map(self, timeout: float = 120.0) -> ReachSection | None:
        """Wait for the reachability map of the state shown (None when the map is off)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._map_lock:
                if self._map_gen_done == self._map_gen:
                    return self._map
            time.sleep(0.01)
        raise TimeoutError(f"planner viz: no map within {timeout:g} s")

    def displayed(self) -> dict:
        """The figures as the page's fields hold them (what a viewer reads)."""
        return {
            "verdict": self._verdict_name,
            "status": self.gui_status.value,
            "approach_error_deg": self.gui_approach_error.value,
            "position_error_mm": self.gui_position_error.value,
            "lower_bound_deg": self.gui_lower_bound.value if self.gui_lower_bound.visible else None,
            "verdict_approach_error_deg": self.gui_verdict_error.value,
            "verdict_position_error_mm": self.gui_verdict_position.value,
            "verdict_text": self.gui_verdict.content,
            "fix": self.gui_fix_info.content,
            "q_deg": {n: h.value for n, h in self.gui_joints.items()},
            "arrow_colour": tuple(int(c) for c in self.arrow.colors.reshape(-1, 3)[0]),
        }

    def serve_forever(self) -> None:
        try:
            while True:
                time.sleep(3600)
        finally:
            self.stop()

    def stop(self) -> None:
        with self._cv:
            self._stopping = True
            self._cv.notify_all()
        with self._map_lock:
            self._map_gen += 1
        self._worker.join(timeout=10)
        self.server.stop()

    def __enter__(self) -> VizApp:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    # ------------------------------------------------------------------ scene

    def _camera(self) -> tuple[np.ndarray, np.ndarray]:
        """(look_at, position) framing the arm's base and reach, and the problem's targets."""
        T = self.robot.T_world_base
        pts = [T[:3, 3], T[:3, :3] @ np.array([0.35, 0.0, 0.15]) + T[:3, 3]]
        pts += [T[:3, :3] @ rt.point + T[:3, 3] for rt in self._resolved]
        P = np.array(pts)
        c = 0.5 * (P.min(axis=0) + P.max(axis=0))
        r = max(0.35, 0.5 * float(np.linalg.norm(P.max(axis=0) - P.min(axis=0))))
        return c, c + r * np.array([1.3, -1.1, 0.9])

    def _mesh(self, name: str, vertices, faces, **kw):
        # no shadows: they double the cost of every frame, which matters on machines that
        # render WebGL in software
        kw.setdefault("cast_shadow", False)
        kw.setdefault("receive_shadow", False)
        return self.server.scene.add_mesh_simple(name, vertices, faces, **kw)

    def _build_scene(self) -> None:
        sc = self.server.scene
        s = self.server
        sc.configure_default_lights(cast_shadow=False)
        if not self._environment_map:
            sc.configure_environment_map(None)
        look_at, position = self._camera()
        s.initial_camera.position = position
        s.initial_camera.look_at = look_at
        s.initial_camera.up = (0.0, 0.0, 1.0)
        floor = 0.0 if self.robot.base_pose is not None else -0.0205
        sc.add_grid(
            "/grid",
            width=2.0,
            height=2.0,
            cell_size=0.1,
            shadow_opacity=0.0,
            position=(0.0, 0.0, floor),
        )
        # the robot, body by body
        self.body_nodes: dict[int, Any] = {}
        for k, g in enumerate(robot_geom_meshes(self.robot)):
            if g.body_id not in self.body_nodes:
                self.body_nodes[g.body_id] = sc.add_frame(f"/robot/b{g.body_id}", show_axes=False)
            self._mesh(f"/robot/b{g.body_id}/g{k}", g.vertices, g.faces, color=g.colour)
        # the work cell
        self.frame_nodes = {}
        items: list[SceneItem] = []
        if self._scene_data is not None:
            items = list(self._scene_data.items)
            frames = self._scene_data.T_world_frames
        else:
            table = default_table(self.robot)
            items = [table] if table is not None else []
            frames = {"world": np.eye(4), "base": np.array(self.robot.T_world_base)}
        for name, T in frames.items():
            wxyz, pos = _pose_of(T)
            self.frame_nodes[name] = sc.add_frame(
                f"/scene/{name}",
                show_axes=name not in ("world", "base"),
                axes_length=0.04,
                axes_radius=0.002,
                wxyz=wxyz,
                position=pos,
            )
        for it in items:
            self._mesh(
                f"/scene/{it.frame}/{it.name}",
                it.vertices,
                it.faces,
                color=it.colour,
                opacity=None if it.opacity >= 1 else it.opacity,
            )
        if self._scene_data is not None:
            sv, sf = sphere_mesh(0.006, 12)
            for m in self._scene_data.targets:
                base = f"/scene/{m.frame}/targets/{m.name}"
                self._mesh(base, sv, sf, color=(60, 60, 60), position=m.point)
                pts = np.array([[m.point, m.point + _ARROW_LENGTH * 0.6 * m.axis]])
                sc.add_arrows(
                    f"{base}_arrow",
                    pts,
                    (60, 60, 60),
                    shaft_radius=0.002,
                    head_radius=0.005,
                    head_length=0.012,
                )
                sc.add_label(f"{base}_label", m.name, position=m.point + np.array([0, 0, 0.015]))
        # the arm plane
        self.plane_node = sc.add_frame("/arm_plane", show_axes=False)
        v, f = sheet_mesh(*_SHEET)
        self._mesh(
            "/arm_plane/sheet",
            v,
            f,
            color=(120, 170, 255),
            opacity=0.18,
            side="double",
        )
        # the target: gizmo, point and approach arrow (the gripper travels along +z)
        p0, a0 = np.array(_START_TARGET), np.array(_START_APPROACH)
        T = self.robot.T_world_base
        self.gizmo = sc.add_transform_controls(
            "/target",
            scale=0.07,
            line_width=2.0,
            depth_test=False,
            position=T[:3, :3] @ p0 + T[:3, 3],
            wxyz=wxyz_for_axis(T[:3, :3] @ a0),
        )
        sv, sf = sphere_mesh(0.008, 16)
        self.target_ball = self._mesh("/target/point", sv, sf, color=(40, 40, 40))
        self.arrow = sc.add_arrows(
            "/target/arrow",
            np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, _ARROW_LENGTH]]]),
            VERDICT_COLOURS["pending"],
            shaft_radius=0.005,
            head_radius=0.011,
            head_length=0.025,
        )
        self.gizmo.on_update(_quiet_callback(self._on_gizmo))
        self.map_cloud = None

    # ------------------------------------------------------------------ GUI

    def _build_gui(self) -> None:
        gui = self.server.gui
        gui.add_markdown(
            f"**{self.robot.name}** — drag the gizmo: its origin is the tool point, its "
            "z axis (the arrow) the approach the gripper travels along. Base frame, metres."
        )
        with gui.add_folder("Target"):
            if self._resolved:
                names = ["(dragged)"] + [t.name for t in self._resolved]
                self.gui_problem_target = gui.add_dropdown(
                    "problem target", names, initial_value=names[1]
                )
                self.gui_problem_target.on_update(_quiet_callback(self._on_problem_target))
            self.gui_target = gui.add_vector3("point (m)", _START_TARGET, step=0.001)
            self.gui_approach = gui.add_vector3("approach", _START_APPROACH, step=0.001)
            self.gui_exact = gui.add_checkbox(
                "exact position",
                False,
                hint="keep the tool point exactly on the target "
                "(planner ik --exact-position); off: the weighted trade-off",
            )
            self.gui_weights = gui.add_vector2(
                "weights WP WA",
                DEFAULT_WEIGHTS,
                step=0.1,
                hint="weighted mode: WP |p - p*|^2 + WA |a - a*|^2, p in metres",
            )
            self.gui_tolerance = gui.add_vector2(
                "tolerance deg mm",
                (DEFAULT_TOLERANCE_DEG, DEFAULT_TOLERANCE_MM),
                step=0.1,
                hint="the verdict's tolerances: works within them, marginal up to 10 deg",
            )
        with gui.add_folder("Answer"):
            self.gui_verdict = gui.add_html(self._verdict_html("pending", ""))
            # the verdict's own figures: the best approach with the tool point anywhere
            # inside the position tolerance, and the bound with it exactly on the target
            self.gui_verdict_error = gui.add_number(
                "verdict: approach error (deg)",
                0.0,
                step=0.001,
                disabled=True,
                hint="the verdict's: the smallest approach error with the tool point within "
                "the position tolerance",
            )
            self.gui_verdict_position = gui.add_number(
                "verdict: position error (mm)",
                0.0,
                step=0.001,
                disabled=True,
                hint="the verdict's: where the tool point is for that approach",
            )
            self.gui_lower_bound = gui.add_number(
                "lower bound, exact position (deg)",
                0.0,
                step=0.001,
                disabled=True,
                hint="certified: no configuration with the tool point exactly on the target "
                "does better (with the position tolerance the verdict can do better)",
            )
            self.gui_arm_heading = gui.add_markdown(self._arm_heading())
            self.gui_status = gui.add_text("status", "", disabled=True)
            self.gui_approach_error = gui.add_number(
                "approach error (deg)", 0.0, step=0.001, disabled=True
            )
            self.gui_position_error = gui.add_number(
                "position error (mm)", 0.0, step=0.001, disabled=True
            )
            self.gui_joints = {
                n: gui.add_number(f"{n} (deg)", 0.0, step=0.01, disabled=True)
                for n in self.robot.joint_names
            }
            self.gui_update = gui.add_html(_update_html(0, math.nan))
        with gui.add_folder("Reachability map"):
            self.gui_map = gui.add_checkbox(
                "show map",
                False,
                hint="exact-position error of this approach over the arm "
                "plane: green within tolerance, amber up to 10 deg, red beyond",
            )
            self.gui_map_info = gui.add_markdown("")
        fixable = self._can_fix()
        self.gui_fix = gui.add_button(
            "fix (placement / base)",
            disabled=not fixable,
            hint="move the workpiece or the LeKiwi base so that the target works"
            if fixable
            else self._fix_unavailable_reason(),
        )
        self.gui_fix.on_click(_quiet_callback(lambda _: self.run_fix()))
        self.gui_fix_info = gui.add_markdown("")
        self._verdict_name = "pending"
        for h in (
            self.gui_target,
            self.gui_approach,
            self.gui_exact,
            self.gui_weights,
            self.gui_tolerance,
        ):
            h.on_update(_quiet_callback(self._on_gui))
        self.gui_map.on_update(_quiet_callback(lambda _: self._request_map()))

    def _input_specs(self) -> dict[str, InputSpec]:
        """What each GUI element of the page accepts from a client, by viser uuid: the
        inputs with their ranges, the answer fields nothing (see :mod:`planner.viz.guard`)."""
        from planner.problem import MIN_TOLERANCE_DEG, MIN_TOLERANCE_MM

        big = _MAX_TARGET_M
        specs = [
            (self.gui_target, InputSpec.vector("point (m)", 3, (-big,) * 3, (big,) * 3)),
            (self.gui_approach, InputSpec.vector("approach", 3, (-1e3,) * 3, (1e3,) * 3)),
            (self.gui_exact, InputSpec.boolean("exact position")),
            (self.gui_weights, InputSpec.vector("weights WP WA", 2, (1e-9,) * 2, (1e12,) * 2)),
            (
                self.gui_tolerance,
                InputSpec.vector(
                    "tolerance deg mm",
                    2,
                    (MIN_TOLERANCE_DEG, MIN_TOLERANCE_MM),
                    (179.999, 1e6),
                ),
            ),
            (self.gui_map, InputSpec.boolean("show map")),
            # clicks while a fix runs go through, and join it (run_fix coalesces them)
            (self.gui_fix, InputSpec.button("fix", self._can_fix)),
        ]
        if self._resolved:
            options = self.gui_problem_target
            specs.append(
                (options, InputSpec.choice("problem target", lambda: tuple(options.options)))
            )
        for h in (
            self.gui_status,
            self.gui_approach_error,
            self.gui_position_error,
            self.gui_verdict_error,
            self.gui_verdict_position,
            self.gui_lower_bound,
            *self.gui_joints.values(),
        ):
            specs.append((h, InputSpec.output(h.label)))
        # viser's handles know their uuid only as _impl.uuid (no public name)
        return {h._impl.uuid: spec for h, spec in specs}

    @staticmethod
    def _arm_heading(exact: bool = False) -> str:
        mode = "exact position" if exact else "weighted"
        return f"**The arm shown**: planner ik ({mode}), its own figures"

    @staticmethod
    def _verdict_html(verdict: str, reason: str) -> str:
        r, g, b = VERDICT_COLOURS[verdict]
        text = verdict if verdict != "pending" else "judging…"
        return (
            f'<div style="padding:4px 8px;border-radius:4px;background:rgb({r},{g},{b});'
            f'color:white;font-weight:600">verdict: {text}</div>'
            f'<div style="font-size:0.85em;padding:2px 8px">{reason}</div>'
        )

    # ------------------------------------------------------------------ inputs

    def _request(self) -> ViewRequest:
        target = np.array(self.gui_target.value, dtype=float)
        axis = np.array(self.gui_approach.value, dtype=float)
        approach = ApproachSet.single(axis)  # as `planner ik --approach` makes it
        tol_deg, tol_mm = self.gui_tolerance.value
        label = ""
        if self._selected is not None:
            rt = self._resolved[self._selected]
            nominal = self._nominal_base(self._selected)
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
            exact_position=bool(self.gui_exact.value),
            weights=tuple(self.gui_weights.value),
            tolerance_deg=tol_deg,
            tolerance_mm=tol_mm,
            label=label,
        )

    def _submit(self) -> None:
        try:
            req = self._request()
        except PlannerError as exc:
            self._show_error(str(exc))
            return
        with self._cv:
            self._seq += 1
            self._pending = (self._seq, self.robot, req)
            self._cv.notify_all()

    def _on_gui(self, _event) -> None:
        if getattr(self._quiet, "on", False):
            return
        axis = np.array(self.gui_approach.value, dtype=float)
        target = np.array(self.gui_target.value, dtype=float)
        if np.all(np.isfinite(target)) and np.all(np.isfinite(axis)) and np.linalg.norm(axis) > 0:
            T = self.robot.T_world_base
            self.gizmo.position = T[:3, :3] @ target + T[:3, 3]
            self.gizmo.wxyz = wxyz_for_axis(T[:3, :3] @ axis, self.gizmo.wxyz)
        self._submit()

    def _on_gizmo(self, event) -> None:
        g = event.target
        T_bw = np.linalg.inv(self.robot.T_world_base)
        p = T_bw[:3, :3] @ np.asarray(g.position, dtype=float) + T_bw[:3, 3]
        a = T_bw[:3, :3] @ wxyz_to_matrix(g.wxyz)[:, 2]
        self._quiet.on = True
        try:
            self.gui_target.value = tuple(float(v) for v in p)
            self.gui_approach.value = tuple(float(v) for v in a)
        finally:
            self._quiet.on = False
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
        self._quiet.on = True
        try:
            self.gui_tolerance.value = (rt.tolerance_deg, rt.tolerance_mm)
            self.gui_approach.value = tuple(float(v) for v in self._nominal_base(i))
            self.gui_target.value = tuple(float(v) for v in rt.point)
            if self.gui_problem_target.value != rt.name:
                self.gui_problem_target.value = rt.name
        finally:
            self._quiet.on = False
        self._on_gui(None)

    def _on_problem_target(self, _event) -> None:
        if getattr(self._quiet, "on", False):
            return
        name = self.gui_problem_target.value
        names = [t.name for t in self._resolved]
        if name in names:
            self._select_target(names.index(name))
        else:
            self._selected = None
            self._submit()

    # ------------------------------------------------------------------ worker

    def _work(self) -> None:
        while True:
            with self._cv:
                while self._pending is None and not self._stopping:
                    self._cv.wait()
                if self._stopping:
                    return
                item = self._pending
                self._pending = None
                if item is None:
                    continue
                seq, robot, req = item
                self._busy = True
            try:
                t0 = time.perf_counter()
                state = solve_view(robot, req)
                self._show(state, seq)
                self.update_times_s.append(time.perf_counter() - t0)
                with self._cv:
                    newer = self._pending is not None
                if not newer:
                    state = judge_view(robot, state)
                    with self._cv:
                        newer = self._pending is not None
                    if not newer:
                        self._show_verdict(state)
                        self._request_map()
                self._error = None
            except PlannerError as exc:
                self._show_error(str(exc))
            except Exception as exc:  # keep the page alive; say what failed
                self._show_error(f"{type(exc).__name__}: {exc}")
            finally:
                with self._cv:
                    self._busy = False
                    self._cv.notify_all()

    def _show(self, state: ViewState, seq: int) -> None:
        with self.server.atomic():
            for b, node in self.body_nodes.items():
                wxyz, pos = _pose_of(state.T_world_bodies[b])
                node.wxyz = wxyz
                node.position = pos
            wxyz, pos = _pose_of(state.T_world_plane)
            self.plane_node.wxyz = wxyz
            self.plane_node.position = pos
            f = state.figures
            self.gui_status.value = f["status"] + (
                f" ({state.request.label})" if state.request.label else ""
            )
            self.gui_arm_heading.content = self._arm_heading(state.request.exact_position)
            self.gui_approach_error.value = f["approach_error_deg"]
            self.gui_position_error.value = f["position_error_mm"]
            for n, v in f["q_deg"].items():
                self.gui_joints[n].value = v
            self.gui_update.content = _update_html(seq, state.ik.solve_time_s)
            self._state = state
            self._shown_seq = seq
        self.server.flush()

    def _show_verdict(self, state: ViewState) -> None:
        v = state.verdict
        if v is None:
            return
        figures = verdict_figures(v, state.request)
        html = self._verdict_html(v.verdict, verdict_text(figures))
        with self.server.atomic():
            self.gui_verdict_error.value = figures["approach_error_deg"]
            self.gui_verdict_position.value = figures["position_error_mm"]
            if figures["lower_bound_deg"] is None:
                self.gui_lower_bound.visible = False
            else:
                self.gui_lower_bound.visible = True
                self.gui_lower_bound.value = figures["lower_bound_deg"]
            if v.verdict != self._verdict_name:  # a new colour costs the page a frame
                self.arrow.colors = np.array([state.arrow_colour], dtype=np.uint8)
                self.target_ball.color = state.arrow_colour
            if html != self.gui_verdict.content:
                self.gui_verdict.content = html
            self._verdict_name = v.verdict
            self._state = state
        self.server.flush()

    def _show_error(self, message: str) -> None:
        self._error = message
        self.gui_verdict.content = (
            '<div style="padding:4px 8px;color:rgb(214,39,40);font-weight:600">'
            f"error: {message}</div>"
        )

    # ------------------------------------------------------------------ map

    def _request_map(self) -> None:
        with self._map_lock:
            self._map_gen += 1
            gen = self._map_gen
        state = self._state
        if not self.gui_map.value or state is None:
            if self.map_cloud is not None:
                self.map_cloud.visible = False
            self.gui_map_info.content = ""
            with self._map_lock:
                self._map, self._map_gen_done = None, gen
            return
        self.gui_map_info.content = "computing…"
        T_base_plane = plane_pose(self.robot, state.q)
        threading.Thread(
            target=self._compute_map,
            args=(gen, state.request.approach, T_base_plane, state.request.tolerance_deg),
            daemon=True,
        ).start()

    def _compute_map(self, gen: int, approach, T_base_plane, tol_deg: float) -> None:
        def cancelled() -> bool:
            return self._map_gen != gen

        try:
            sec = reach_section(self.robot, approach, T_base_plane, cancelled=cancelled)
        except PlannerError as exc:
            self.gui_map_info.content = f"map failed: {exc}"
            return
        if sec is None or cancelled():
            return
        ok = sec.reachable
        T = self.robot.T_world_base
        pts = sec.points[ok] @ T[:3, :3].T + T[:3, 3]
        cols = sec.colours(tol_deg)[ok]
        with self.server.atomic():
            if len(pts):
                self.map_cloud = self.server.scene.add_point_cloud(
                    "/map",
                    pts.astype(np.float32),
                    cols,
                    point_size=0.014,
                    point_shape="circle",
                    precision="float32",
                )
            n_ok = int(np.sum(np.degrees(sec.error_rad[ok]) <= tol_deg))
            self.gui_map_info.content = (
                f"{int(ok.sum())} of {len(ok)} cells reachable, {n_ok} within {tol_deg:g} deg"
            )
        self.server.flush()
        with self._map_lock:
            if gen == self._map_gen:
                self._map, self._map_gen_done = sec, gen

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
        self.gui_fix.disabled = True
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
                self.gui_fix_info.content = fix_markdown(move)
                self._show_error(f"no fix: {move.summary}")
                self._notify("no fix", move.summary)
                return move
            self.animate(move)
            self.last_fix = move
            self.gui_fix_info.content = fix_markdown(move)
            self._notify("fix", move.summary)
            return move
        except PlannerError as exc:
            self._show_error(str(exc))
            return None
        finally:
            self.gui_fix.disabled = False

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
                    wxyz, pos = _pose_of(self.problem.T_world_workpiece(n, pose))
                    self.frame_nodes[n].wxyz = wxyz
                    self.frame_nodes[n].position = pos
                if bp is not None:
                    Tb = body_poses(robot, q)
                    for b, node in self.body_nodes.items():
                        node.wxyz, node.position = _pose_of(Tb[b])
                    node = self.frame_nodes["base"]
                    node.wxyz, node.position = _pose_of(robot.T_world_base)
            self.server.flush()
            if k < steps:
                time.sleep(seconds / steps)
        end = move.base_pose(1.0)
        if end is not None:
            self.robot = self._file_robot.with_base_pose(*end)
            look_at, position = self._camera()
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


_MAX_TARGET_M = 100.0
"""Largest coordinate [m] of a target typed or dragged on the page (base frame)."""


def _quiet_callback(fn: Callable) -> Callable:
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


def _solver_set(s) -> ApproachSet:
    """A problem's approach set as the solvers' :class:`planner.approach.ApproachSet`."""
    if isinstance(s, ApproachSet):
        return s
    return ApproachSet(
        s.kind, s.axis, s.centre, float(s.min_angle_rad), float(s.max_angle_rad), s.jaw
    )
