"""The work cell as things to draw: table, obstacles, workpieces, turntable, targets.

Plain data built from a problem (:mod:`planner.problem`) and its robot, no viewer. Every
item is a mesh in the frame of a named *frame* (``world``, ``base`` or a workpiece name),
so that moving a workpiece (the fix) moves what stands in its frame with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planner.model import Robot
from planner.viz.meshes import box_mesh, cylinder_mesh, polygon_mesh

__all__ = [
    "SceneItem",
    "TargetMarker",
    "ProblemScene",
    "default_table",
    "helper_items",
    "problem_scene",
    "TABLE_THICKNESS",
]

TABLE_THICKNESS = 0.02
"""Thickness [m] of the drawn table top."""

_TABLE_COLOUR = (205, 180, 140)
_OBSTACLE_COLOUR = (200, 70, 70)
_WORKPIECE_COLOUR = (90, 140, 200)
_TURNTABLE_COLOUR = (110, 110, 110)


@dataclass(frozen=True, eq=False)
class SceneItem:
    """A mesh to draw.

    Attributes:
        name: unique name (a path segment).
        frame: the frame it is given in: "world", "base" or a workpiece name.
        vertices: (V, 3) [m] in that frame; faces (F, 3).
        colour: (r, g, b); opacity 0..1.
    """

    name: str
    frame: str
    vertices: np.ndarray
    faces: np.ndarray
    colour: tuple[int, int, int]
    opacity: float = 1.0


@dataclass(frozen=True, eq=False)
class TargetMarker:
    """A problem target to draw and to pick.

    Attributes:
        name: the target's name; frame: the frame it is given in.
        point: (3,) [m] and axis (3,) unit nominal approach axis, in that frame.
        index: its position in the problem's targets.
    """

    name: str
    frame: str
    point: np.ndarray
    axis: np.ndarray
    index: int


@dataclass(frozen=True, eq=False)
class ProblemScene:
    """Everything a problem adds to the page.

    Attributes:
        items: meshes (table, obstacles, workpieces, turntable).
        targets: one marker per target.
        T_world_frames: frame name -> (4, 4) pose in the world now.
    """

    items: tuple[SceneItem, ...]
    targets: tuple[TargetMarker, ...]
    T_world_frames: dict[str, np.ndarray] = field(default_factory=dict)


def _transform(v: np.ndarray, T: np.ndarray) -> np.ndarray:
    return v @ T[:3, :3].T + T[:3, 3]


def default_table(robot: Robot) -> SceneItem | None:
    """A table top in front of a fixed arm (surface at the base frame's z = 0); None for a
    mobile base, which stands on the floor."""
    if robot.base_pose is not None:
        return None
    v, f = box_mesh(np.array([0.45, 0.35, TABLE_THICKNESS / 2]))
    v = v + np.array([0.25, 0.0, -TABLE_THICKNESS / 2])
    return SceneItem("table", "base", v, f, _TABLE_COLOUR)


def _square(half: float) -> np.ndarray:
    return np.array([[-half, -half], [half, -half], [half, half], [-half, half]])


def problem_scene(problem, robot: Robot) -> ProblemScene:
    """The scene of a validated problem (:class:`planner.problem.Problem`) for its robot
    (:func:`planner.problem.robot_for`)."""
    frames: dict[str, np.ndarray] = {"world": np.eye(4), "base": np.array(robot.T_world_base)}
    for name in problem.workpieces:
        frames[name] = problem.T_world_workpiece(name)
    items: list[SceneItem] = []
    sc = problem.scene
    h = problem.table_height
    if sc.table is not None and sc.table.region is not None:
        v, f = polygon_mesh(sc.table.region, h - TABLE_THICKNESS, h)
        items.append(SceneItem("table", "world", v, f, _TABLE_COLOUR))
    elif robot.base_pose is None:
        v, f = box_mesh(np.array([0.45, 0.35, TABLE_THICKNESS / 2]))
        v = _transform(v + np.array([0.25, 0.0, -TABLE_THICKNESS / 2]), frames["base"])
        v[:, 2] += h - float(frames["base"][2, 3])
        items.append(SceneItem("table", "world", v, f, _TABLE_COLOUR))
    elif sc.table is not None:
        v, f = box_mesh(np.array([0.4, 0.4, TABLE_THICKNESS / 2]))
        v = v + np.array([0.0, 0.0, h - TABLE_THICKNESS / 2])
        items.append(SceneItem("table", "world", v, f, _TABLE_COLOUR))
    if sc.turntable is not None:
        tt = sc.turntable
        top = tt.height if tt.height is not None else h
        thick = max(0.005, top - h) if top > h else 0.01
        v, f = cylinder_mesh(tt.radius, thick / 2, segments=48)
        v = v + np.array([tt.centre[0], tt.centre[1], top - thick / 2])
        items.append(SceneItem("turntable", "world", v, f, _TURNTABLE_COLOUR))
    for name, w in problem.workpieces.items():
        poly = np.array(w.footprint) if w.footprint is not None else _square(0.01)
        v, f = polygon_mesh(poly, 0.0, 0.004)
        items.append(SceneItem(f"workpiece_{name}", name, v, f, _WORKPIECE_COLOUR, 0.9))
    for ob in sc.obstacles:
        T = ob.T_frame_obstacle()
        if ob.shape == "box":
            v, f = box_mesh(np.array(ob.size) / 2)
        else:
            v, f = cylinder_mesh(float(ob.radius), float(ob.length) / 2)
        items.append(
            SceneItem(f"obstacle_{ob.name}", ob.frame, _transform(v, T), f, _OBSTACLE_COLOUR, 0.8)
        )
    if getattr(problem, "helper_arm", None) is not None:
        items.extend(helper_items(problem))
    markers = []
    for i, t in enumerate(problem.targets):
        axis = _nominal_axis(t)
        markers.append(TargetMarker(t.name, t.frame, np.array(t.point, dtype=float), axis, i))
    return ProblemScene(tuple(items), tuple(markers), frames)


def _nominal_axis(target) -> np.ndarray:
    """The target's nominal approach axis in its own frame (straight down, world -z, for
    vertical_any_yaw)."""
    a = target.approach
    axis = getattr(a, "axis", None)
    if a.kind == "vertical_any_yaw" or axis is None:
        return np.array([0.0, 0.0, -1.0])
    v = np.asarray(axis, dtype=float)
    n = float(np.linalg.norm(v))
    return v / n if n > 0 and math.isfinite(n) else np.array([0.0, 0.0, -1.0])


_HELPER_OPACITY = 0.85


def helper_items(problem, q_helper: np.ndarray | None = None) -> list[SceneItem]:
    """The helper arm of a problem with a ``[helper_arm]``, as meshes in the working arm's
    base frame, at ``q_helper`` (5,) [rad] (default: its start configuration, where it
    holds the part drawn in the held workpiece's frame)."""
    import mujoco

    from planner.problem.held import T_base_helper, helper_robot, helper_start
    from planner.viz.meshes import robot_geom_meshes

    helper = helper_robot(problem)
    q = helper_start(problem, helper) if q_helper is None else np.asarray(q_helper, dtype=float)
    model = helper.model
    data = mujoco.MjData(model)
    data.qpos[list(helper.chain.qpos_adr)] = q
    mujoco.mj_kinematics(model, data)
    T_base = T_base_helper(problem) @ np.linalg.inv(np.asarray(helper.T_world_base))
    out = []
    for g in robot_geom_meshes(helper):
        T = np.eye(4)
        T[:3, :3] = data.xmat[g.body_id].reshape(3, 3)
        T[:3, 3] = data.xpos[g.body_id]
        v = _transform(g.vertices, T_base @ T)
        out.append(SceneItem(f"helper_{g.name}", "base", v, g.faces, g.colour, _HELPER_OPACITY))
    return out
