"""Pictures of a trajectory: the arm at start, pre-grasp and grasp, with the approach line.

Drawn with matplotlib's Agg canvas (no display, no GPU): two panels, a side view onto the
vertical plane of the approach (horizontal axis: the arm plane's direction at the grasp)
and a top view. The arm is its collision geometry (capsules as thick strokes, boxes as
outlines), the scene objects are filled outlines, and the tool path is a thin line.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import mujoco
import numpy as np

from planner.io import atomic_write, check_output_file
from planner.io.plots import FIGURE_SUFFIXES
from planner.trajectory.assembly import SceneModel
from planner.trajectory.result import Trajectory

__all__ = ["plot_key_frames"]

_KEY_COLOURS = {"start": "0.6", "pre-grasp": "tab:blue", "grasp": "tab:green"}


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (k, 2) of 2-D points, counter-clockwise (monotone chain)."""
    pts = sorted(set(map(tuple, np.round(points, 12))))
    if len(pts) < 3:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _solid_points(gtype: int, size: np.ndarray, pos: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Points (n, 3) whose hull is a box or cylinder geom (a capsule's ends, for strokes)."""
    if gtype == mujoco.mjtGeom.mjGEOM_BOX:
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return pos + (corners * size[:3]) @ R.T
    if gtype == mujoco.mjtGeom.mjGEOM_CYLINDER:
        t = np.linspace(0, 2 * np.pi, 24, endpoint=False)
        ring = np.column_stack([size[0] * np.cos(t), size[0] * np.sin(t), np.zeros_like(t)])
        local = np.vstack([ring + [0, 0, size[1]], ring - [0, 0, size[1]]])
        return pos + local @ R.T
    r = float(size[0])
    t = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    ball = np.column_stack([r * np.cos(t), r * np.sin(t), np.zeros_like(t)])
    return pos + np.vstack([ball, ball[:, [0, 2, 1]], ball[:, [2, 0, 1]]])


class _Views:
    """Projections of base-frame points onto the side and top panels."""

    def __init__(self, horizontal: np.ndarray):
        h = np.array([horizontal[0], horizontal[1], 0.0])
        n = np.linalg.norm(h)
        self.h = h / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])

    def side(self, P: np.ndarray) -> np.ndarray:
        return np.column_stack([P @ self.h, P[:, 2]])

    @staticmethod
    def top(P: np.ndarray) -> np.ndarray:
        return P[:, :2]


def _draw_geoms(ax_side, ax_top, views, sm, data, T_base_world, geoms, colour, alpha, z, scale):
    model = sm.model
    R_bw, p_bw = T_base_world[:3, :3], T_base_world[:3, 3]
    for g in geoms:
        pos = R_bw @ data.geom_xpos[g] + p_bw
        R = R_bw @ data.geom_xmat[g].reshape(3, 3)
        gtype = int(model.geom_type[g])
        size = model.geom_size[g]
        if gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
            ends = np.array([pos - size[1] * R[:, 2], pos + size[1] * R[:, 2]])
            width = max(1.0, 2 * size[0] * scale)  # the capsule's diameter in points
            for ax, proj in ((ax_side, views.side), (ax_top, views.top)):
                xy = proj(ends)
                ax.plot(
                    xy[:, 0],
                    xy[:, 1],
                    color=colour,
                    lw=width,
                    alpha=alpha,
                    solid_capstyle="round",
                    zorder=z,
                )
            continue
        pts = _solid_points(gtype, size, pos, R)
        for ax, proj in ((ax_side, views.side), (ax_top, views.top)):
            hull = _hull(proj(pts))
            if len(hull) >= 3:
                ax.fill(
                    hull[:, 0],
                    hull[:, 1],
                    facecolor=colour,
                    edgecolor=colour,
                    alpha=alpha,
                    zorder=z,
                )


def plot_key_frames(
    sm: SceneModel,
    traj: Trajectory,
    path: str | os.PathLike,
    *,
    title: str | None = None,
    force: bool = False,
    gripper=None,
) -> Path:
    """Draw the arm at start, pre-grasp and grasp with the approach line, as a picture.

    Args:
        sm: the scene model.
        traj: the planned trajectory.
        path: a ``.png``, ``.svg`` or ``.pdf`` file (as every plot of the planner); its
            folder must exist.
        title: the figure title (default: robot and grasp point).
        force: replace an existing file.
        gripper: the gripper's :class:`~planner.trajectory.gripper.GripperSchedule`, named
            under the title (its timing), or None.

    Returns:
        The path written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    p = check_output_file(path, FIGURE_SUFFIXES, "plot", force)

    model = sm.model
    data = mujoco.MjData(model)
    adr = list(sm.qpos_adr)
    T_base_world = np.linalg.inv(sm.T_world_base)

    def kinematics(q):
        data.qpos[adr] = q
        mujoco.mj_kinematics(model, data)
        return sm.tool_pose(data)

    T_goal = kinematics(traj.q_goal)
    p_g, a_g = T_goal[:3, 3], T_goal[:3, 2]
    p_pre = p_g - traj.task.pre_grasp_distance * a_g
    pan_point = np.array([sm.robot.chain.A[0][0, 3], sm.robot.chain.A[0][1, 3], 0.0])
    horizontal = p_g - pan_point
    if np.hypot(horizontal[0], horizontal[1]) < 1e-6:
        horizontal = a_g
    views = _Views(horizontal)

    scene_geoms = list(sm.object_geoms.values())
    robot_static = [
        g
        for g in range(model.ngeom)
        if g not in sm.arm_geoms
        and g not in scene_geoms
        and (model.geom_contype[g] or model.geom_conaffinity[g])
    ]
    keys = [("start", traj.q[0]), ("pre-grasp", traj.q_pre), ("grasp", traj.q_goal)]
    tool = np.array([kinematics(q)[:3, 3] for q in traj.q])

    # What must be in view: the tool path, the arm at the key frames, the robot's own
    # parts and every obstacle but the table (which is only cut to the view).
    pts = [tool, p_pre[None], p_g[None]]
    R_bw, p_bw = T_base_world[:3, :3], T_base_world[:3, 3]
    for _, q in keys:
        kinematics(q)
        for g in (*sm.arm_geoms, *robot_static):
            c = R_bw @ data.geom_xpos[g] + p_bw
            pts.append(c[None] + model.geom_rbound[g] * np.vstack([np.eye(3), -np.eye(3)]))
    for name, g in sm.object_geoms.items():
        if name != "table":
            c = R_bw @ data.geom_xpos[g] + p_bw
            pts.append(
                c[None] + min(model.geom_rbound[g], 0.3) * np.vstack([np.eye(3), -np.eye(3)])
            )
    pts = np.vstack(pts)
    panel_in = 5.0  # inches per panel side
    fig = Figure(figsize=(2 * panel_in + 1.0, panel_in + 0.6), dpi=110)
    FigureCanvasAgg(fig)
    ax_side, ax_top = fig.subplots(1, 2)
    spans = []
    for ax, proj in ((ax_side, views.side), (ax_top, views.top)):
        xy = proj(pts)
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        half = 0.5 * max(hi - lo) + 0.03
        mid = 0.5 * (lo + hi)
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
        ax.set_aspect("equal", adjustable="box")
        spans.append(2 * half)
    scale = 0.8 * panel_in * 72 / max(spans)  # points per metre, roughly, in both panels

    kinematics(traj.q[0])
    for name, g in sm.object_geoms.items():
        colour = tuple(model.geom_rgba[g][:3])
        _draw_geoms(ax_side, ax_top, views, sm, data, T_base_world, [g], colour, 0.45, 1, scale)
        c = views.side((R_bw @ data.geom_xpos[g] + p_bw)[None])[0]
        if name != "table":
            ax_side.annotate(name, c, fontsize=8, ha="center", zorder=6)
    _draw_geoms(ax_side, ax_top, views, sm, data, T_base_world, robot_static, "0.25", 0.8, 2, scale)

    for label, q in keys:
        kinematics(q)
        colour = _KEY_COLOURS[label]
        _draw_geoms(
            ax_side, ax_top, views, sm, data, T_base_world, sm.arm_geoms, colour, 0.55, 3, scale
        )
        ax_side.plot([], [], color=colour, lw=6, alpha=0.6, label=label)

    line = np.array([p_pre, p_g])
    for ax, proj in ((ax_side, views.side), (ax_top, views.top)):
        xy = proj(tool)
        ax.plot(
            xy[:, 0],
            xy[:, 1],
            color="k",
            lw=0.8,
            zorder=4,
            label="tool path" if ax is ax_side else None,
        )
        ln = proj(line)
        ax.plot(
            ln[:, 0],
            ln[:, 1],
            "--",
            color="tab:red",
            lw=1.6,
            zorder=5,
            label="approach line" if ax is ax_side else None,
        )
        if np.linalg.norm(ln[1] - ln[0]) > 1e-6:
            ax.annotate(
                "",
                xy=ln[1],
                xytext=ln[0],
                arrowprops={"arrowstyle": "->", "color": "tab:red"},
                zorder=5,
            )
        ax.grid(True, lw=0.3)
    ax_side.set_xlabel("along the arm plane at the grasp [m]")
    ax_side.set_ylabel("z [m]")
    ax_side.set_title("side view")
    ax_top.set_xlabel("x [m]")
    ax_top.set_ylabel("y [m]")
    ax_top.set_title("top view")
    ax_side.legend(loc="upper left", fontsize=8)
    heading = (
        title
        or f"{sm.robot.name}: grasp at ({', '.join(f'{v:.3f}' for v in p_g)}) m, "
        f"approach ({', '.join(f'{v:+.2f}' for v in a_g)}), {traj.duration:.2f} s"
    )
    if gripper is not None:
        heading += f"\n{gripper.describe()} (LeRobot gripper.pos, 0 closed)"
    fig.suptitle(heading)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format=p.suffix.lstrip(".").lower())
    return atomic_write(p, buf.getvalue(), force, "plot")
