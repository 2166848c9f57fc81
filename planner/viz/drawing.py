"""The page's 3D scene: the viser nodes that draw the arm, the work cell and the target.

:class:`SceneDrawing` adds the floor grid, the arm from its collision geometry (one frame
per body, coloured per link), the table or a problem's scene (its frames, items and target
markers), the arm plane as a translucent sheet, the target gizmo whose z axis is the
approach arrow, and the reachability map's point cloud; its methods move and colour them.
It draws what it is given and decides nothing.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from planner.model import Robot
from planner.viz.meshes import robot_geom_meshes, sheet_mesh, sphere_mesh
from planner.viz.scene import ProblemScene, SceneItem, default_table
from planner.viz.state import VERDICT_COLOURS, ViewState, matrix_to_wxyz, wxyz_for_axis

__all__ = ["START_APPROACH", "START_TARGET", "SceneDrawing", "camera_view"]

_ARROW_LENGTH = 0.12  # [m] drawn from the target on along the approach, into the part
# (behind the target it would hide inside the gripper whenever the approach works)
_SHEET = (-0.08, 0.48, 0.0, 0.42)  # arm-plane sheet extent [m]: x0, x1, z0, z1
START_TARGET = (0.3388, 0.0, 0.15)
"""The target the page opens with: tool point [m], base frame."""
START_APPROACH = (1.0, 0.0, 0.0)
"""The approach axis the page opens with, base frame."""


def _pose_of(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return matrix_to_wxyz(T[:3, :3]), np.array(T[:3, 3], dtype=float)


def camera_view(robot: Robot, targets: Sequence = ()) -> tuple[np.ndarray, np.ndarray]:
    """(look_at, position) [m, world] framing the arm's base and reach, and ``targets``
    (resolved problem targets: their ``point`` in the base frame)."""
    T = robot.T_world_base
    pts = [T[:3, 3], T[:3, :3] @ np.array([0.35, 0.0, 0.15]) + T[:3, 3]]
    pts += [T[:3, :3] @ rt.point + T[:3, 3] for rt in targets]
    P = np.array(pts)
    c = 0.5 * (P.min(axis=0) + P.max(axis=0))
    r = max(0.35, 0.5 * float(np.linalg.norm(P.max(axis=0) - P.min(axis=0))))
    return c, c + r * np.array([1.3, -1.1, 0.9])


class SceneDrawing:
    """The 3D scene of one page, added to ``server`` when made.

    Args:
        server: the viser server.
        robot: the arm, standing where the page opens.
        scene_data: a problem's scene (:func:`planner.viz.scene.problem_scene`), or None
            for the robot's default table.
        targets: the problem's resolved targets, framed by the initial camera.
        environment_map: light the scene with viser's image-based lighting.

    Attributes:
        body_nodes: one frame per robot body, by body id.
        frame_nodes: the scene's frames by name (``world``, ``base``, workpieces).
        plane_node: the arm plane's frame.
        gizmo: the target's transform control (origin: tool point; z: approach).
        target_ball, arrow: the target's point and approach arrow (coloured by verdict).
        map_cloud: the reachability map's points (None before the first map).
    """

    def __init__(
        self,
        server,
        robot: Robot,
        scene_data: ProblemScene | None,
        targets: Sequence = (),
        *,
        environment_map: bool = False,
    ) -> None:
        self.server = server
        sc = server.scene
        sc.configure_default_lights(cast_shadow=False)
        if not environment_map:
            sc.configure_environment_map(None)
        look_at, position = camera_view(robot, targets)
        server.initial_camera.position = position
        server.initial_camera.look_at = look_at
        server.initial_camera.up = (0.0, 0.0, 1.0)
        floor = 0.0 if robot.base_pose is not None else -0.0205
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
        for k, g in enumerate(robot_geom_meshes(robot)):
            if g.body_id not in self.body_nodes:
                self.body_nodes[g.body_id] = sc.add_frame(f"/robot/b{g.body_id}", show_axes=False)
            self._mesh(f"/robot/b{g.body_id}/g{k}", g.vertices, g.faces, color=g.colour)
        # the work cell
        self.frame_nodes: dict[str, Any] = {}
        items: list[SceneItem] = []
        if scene_data is not None:
            items = list(scene_data.items)
            frames = scene_data.T_world_frames
        else:
            table = default_table(robot)
            items = [table] if table is not None else []
            frames = {"world": np.eye(4), "base": np.array(robot.T_world_base)}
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
        if scene_data is not None:
            sv, sf = sphere_mesh(0.006, 12)
            for m in scene_data.targets:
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
        p0, a0 = np.array(START_TARGET), np.array(START_APPROACH)
        T = robot.T_world_base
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
        self.map_cloud = None

    def _mesh(self, name: str, vertices, faces, **kw):
        # no shadows: they double the cost of every frame, which matters on machines that
        # render WebGL in software
        kw.setdefault("cast_shadow", False)
        kw.setdefault("receive_shadow", False)
        return self.server.scene.add_mesh_simple(name, vertices, faces, **kw)

    def show_arm(self, state: ViewState) -> None:
        """Pose the arm's bodies and the arm plane as ``state`` has them."""
        self.show_bodies(state.T_world_bodies)
        wxyz, pos = _pose_of(state.T_world_plane)
        self.plane_node.wxyz = wxyz
        self.plane_node.position = pos

    def show_bodies(self, Ts_world_body: np.ndarray) -> None:
        """Pose the arm's bodies: ``Ts_world_body`` (nbody, 4, 4), by body id."""
        for b, node in self.body_nodes.items():
            wxyz, pos = _pose_of(Ts_world_body[b])
            node.wxyz = wxyz
            node.position = pos

    def place_frame(self, name: str, T_world_frame: np.ndarray) -> None:
        """Move the scene frame ``name`` (a workpiece, ``base``) and what it carries."""
        node = self.frame_nodes[name]
        node.wxyz, node.position = _pose_of(T_world_frame)

    def place_target(self, robot: Robot, target: np.ndarray, axis: np.ndarray) -> None:
        """Move the gizmo to ``target`` [m] with its z axis along ``axis`` (base frame)."""
        T = robot.T_world_base
        self.gizmo.position = T[:3, :3] @ target + T[:3, 3]
        self.gizmo.wxyz = wxyz_for_axis(T[:3, :3] @ axis, self.gizmo.wxyz)

    def colour_target(self, colour) -> None:
        """Colour the target's arrow and point (a verdict's RGB)."""
        self.arrow.colors = np.array([colour], dtype=np.uint8)
        self.target_ball.color = colour

    def arrow_colour(self) -> tuple[int, int, int]:
        """The arrow's RGB as the page has it."""
        return tuple(int(c) for c in self.arrow.colors.reshape(-1, 3)[0])

    def show_map(self, robot: Robot, points, colours) -> None:
        """Draw the map's cells: ``points`` (N, 3) [m, base frame of ``robot``] in
        ``colours`` (N, 3) RGB. With no points the cloud drawn before stays."""
        if not len(points):
            return
        T = robot.T_world_base
        pts = points @ T[:3, :3].T + T[:3, 3]
        self.map_cloud = self.server.scene.add_point_cloud(
            "/map",
            pts.astype(np.float32),
            colours,
            point_size=0.014,
            point_shape="circle",
            precision="float32",
        )

    def hide_map(self) -> None:
        if self.map_cloud is not None:
            self.map_cloud.visible = False
