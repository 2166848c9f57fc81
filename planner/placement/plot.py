"""Top-down pictures of a fix: the table, keep-outs, the robot and its reachable band for
the required pitch, the old and new pose, and the approach arrows (matplotlib, Agg)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from planner.errors import InputError
from planner.io.plots import pyplot, save_figure
from planner.placement.results import BasePlacement, FixturePlacement, TurntableSolution
from planner.problem import Problem, resolve_targets

__all__ = ["plot_fixture", "plot_turntable", "plot_base", "plot_drive"]

_ARROW = 0.06  # [m] length of an approach arrow


def _poly(ax, V, **kw):
    V = np.asarray(V, dtype=float)
    ax.fill(V[:, 0], V[:, 1], **kw)


def _outline(ax, V, **kw):
    V = np.asarray(V, dtype=float)
    V = np.vstack([V, V[:1]])
    ax.plot(V[:, 0], V[:, 1], **kw)


def _band(ax, centre, lo, hi, az_lo, az_hi, label, color="tab:green"):
    """The reachable band: an annular sector about the pan axis."""
    from matplotlib.patches import Wedge

    ax.add_patch(
        Wedge(
            tuple(centre),
            hi,
            math.degrees(az_lo),
            math.degrees(az_hi),
            width=hi - lo,
            color=color,
            alpha=0.15,
            label=label,
        )
    )


def _arrows(ax, resolved, T_world_base, color, label):
    first = True
    for t in resolved:
        p = T_world_base[:3, :3] @ t.point + T_world_base[:3, 3]
        a = T_world_base[:3, :3] @ np.asarray(t.approach.axis)
        h = a[:2]
        ax.plot(p[0], p[1], "o", color=color, ms=4, label=label if first else None)
        first = False
        if np.linalg.norm(h) > 1e-6:
            d = _ARROW * h / np.linalg.norm(h)
            ax.annotate(
                "",
                xy=(p[0] + d[0], p[1] + d[1]),
                xytext=(p[0], p[1]),
                arrowprops={"arrowstyle": "->", "color": color, "lw": 1.5},
            )
        else:
            ax.plot(p[0], p[1], "x", color=color, ms=7)


def _robot(ax, robot, pan_xy, label="arm base / pan axis"):
    o = robot.T_world_base[:2, 3]
    ax.plot(*o, "ks", ms=6, label=label)
    ax.plot(*pan_xy, "k+", ms=10)


def _pan_range_world(robot, frame):
    """World azimuths of the arm plane at the pan limits (low, high)."""
    T = robot.T_world_base
    yaw = math.atan2(T[1, 0], T[0, 0])
    lo, hi = frame.pan_limits_rad
    az = [frame.azimuth_mid_rad + (v - frame.pan_mid_rad) / frame.pan_sign + yaw for v in (lo, hi)]
    return min(az), max(az)


def _finish(ax, fig, title, path):
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m] (world)")
    ax.set_ylabel("y [m] (world)")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    seen = {}
    for h, lab in zip(handles, labels, strict=True):
        seen.setdefault(lab, h)
    ax.legend(seen.values(), seen.keys(), fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    save_figure(fig, path)


def _table(ax, problem: Problem):
    tb = problem.scene.table
    if tb is not None and tb.region is not None:
        _poly(ax, tb.region, color="0.9", label="table")


def plot_fixture(path, problem: Problem, robot, result: FixturePlacement, model) -> None:
    """Top-down picture of a fixture placement."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 6.0))
    _table(ax, problem)
    wp = problem.workpieces[result.workpiece]
    pl = wp.placement
    if pl is None:
        raise InputError(f"workpiece {result.workpiece!r} has no placement table to draw")
    _outline(ax, pl.region, color="tab:blue", ls="--", lw=1, label="placement region")
    for K in pl.keep_outs:
        _poly(ax, K, color="tab:red", alpha=0.35, label="keep-out")
    frame = model.frame
    az_lo, az_hi = _pan_range_world(robot, frame)
    for m in model.movable:
        for opt in m.options[:1]:
            lo, hi = opt.interval
            _band(ax, model.c_world, lo, hi, az_lo, az_hi, "reachable band (required pitch)")
    _robot(ax, robot, model.c_world)
    foot = np.array(wp.footprint) if wp.footprint is not None else None

    def draw_pose(pose, color, label, ls):
        x, y, yaw = pose
        if foot is not None:
            c, s = math.cos(yaw), math.sin(yaw)
            V = foot @ np.array([[c, s], [-s, c]]) + [x, y]
            _outline(ax, V, color=color, ls=ls, lw=1.5, label=label)
        else:
            ax.plot(x, y, "D", color=color, label=label)

    draw_pose(result.current, "0.4", f"{result.workpiece} now", ":")
    _arrows(ax, resolve_targets(problem, robot), robot.T_world_base, "0.4", "targets now")
    if result.pose is not None:
        draw_pose(result.pose, "tab:blue", f"{result.workpiece} moved", "-")
        after = resolve_targets(problem, robot, workpiece_poses={result.workpiece: result.pose})
        _arrows(ax, after, robot.T_world_base, "tab:blue", "targets moved (approach)")
        for t in after:
            p = robot.T_world_base[:3, :3] @ t.point + robot.T_world_base[:3, 3]
            ax.plot(
                [model.c_world[0], p[0]],
                [model.c_world[1], p[1]],
                color="tab:blue",
                lw=0.6,
                alpha=0.6,
            )
        title = f"{Path(problem.source).name}: {result.status}, margin {1000 * result.margins.get('reach_m', math.nan):.0f} mm"
    else:
        title = f"{Path(problem.source).name}: no placement ({result.status})"
    _finish(ax, fig, title, path)
    plt.close(fig)


def plot_turntable(path, problem: Problem, robot, result: TurntableSolution) -> None:
    """Top-down picture of a turntable solution."""
    from matplotlib.patches import Circle

    from planner.placement.reach import arm_frame

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 6.0))
    _table(ax, problem)
    tt = problem.scene.turntable
    if tt is None:
        raise InputError(f"{problem.source}: no turntable to draw")
    ax.add_patch(
        Circle(
            (tt.centre[0], tt.centre[1]),
            tt.radius,
            fill=False,
            color="tab:purple",
            lw=1.5,
            label="turntable",
        )
    )
    frame = arm_frame(robot)
    pan = (robot.T_world_base @ np.array([*frame.pan_point, 0.0, 1.0]))[:2]
    az_lo, az_hi = _pan_range_world(robot, frame)
    _robot(ax, robot, pan)
    _arrows(
        ax,
        resolve_targets(problem, robot),
        robot.T_world_base,
        "0.4",
        f"targets at {tt.angle_deg:g} deg",
    )
    if result.angle_deg is not None:
        poses = {}
        for name in tt.carries:
            w = problem.workpieces[name]
            poses[name] = tt.carry(w.x, w.y, math.radians(w.yaw_deg), result.angle_deg)
        after = resolve_targets(problem, robot, workpiece_poses=poses)
        _arrows(
            ax, after, robot.T_world_base, "tab:purple", f"targets at {result.angle_deg:.1f} deg"
        )
        for t in after:
            p = robot.T_world_base[:3, :3] @ t.point + robot.T_world_base[:3, 3]
            ax.plot([pan[0], p[0]], [pan[1], p[1]], color="tab:purple", lw=0.6, alpha=0.6)
            lo_hi = _reach_of(robot, t)
            if lo_hi is not None:
                lo, hi = lo_hi
                _band(ax, pan, lo, hi, az_lo, az_hi, "reachable band (required pitch)")
        title = f"{Path(problem.source).name}: turn to {result.angle_deg:.1f} deg ({result.rotation_deg:+.1f})"
    else:
        title = f"{Path(problem.source).name}: no turntable angle works"
    _finish(ax, fig, title, path)
    plt.close(fig)


def _reach_of(robot, t):
    from planner.placement.reach import radial_reach

    a = t.approach.axis
    rr = radial_reach(robot, float(t.point[2]), math.hypot(a[0], a[1]), float(a[2]))
    if rr.empty:
        return None
    return max(rr.intervals_m, key=lambda iv: iv[1] - iv[0])


def plot_base(path, problem: Problem, robot, result: BasePlacement, model) -> None:
    """Top-down picture of a LeKiwi base placement."""
    from matplotlib.patches import Circle

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 6.0))
    _table(ax, problem)
    mb = problem.scene.mobile_base
    if mb is None:
        raise InputError(f"{problem.source}: no mobile base to draw")
    if mb.region is not None:
        _outline(ax, mb.region, color="tab:blue", ls="--", lw=1, label="floor region")
    for K in mb.keep_outs:
        _poly(ax, K, color="tab:red", alpha=0.35, label="keep-out (footprint)")
    R = result.footprint_radius_m

    def draw_base(pose, color, label, ls):
        x, y, yaw = pose
        ax.add_patch(Circle((x, y), R, fill=False, color=color, ls=ls, lw=1.5, label=label))
        ax.annotate(
            "",
            xy=(x + 0.8 * R * math.cos(yaw), y + 0.8 * R * math.sin(yaw)),
            xytext=(x, y),
            arrowprops={"arrowstyle": "->", "color": color},
        )

    draw_base(result.current, "0.4", "base now", ":")
    _arrows(ax, resolve_targets(problem, robot), robot.T_world_base, "0.2", "targets (approach)")
    if result.pose is not None:
        moved = robot.with_base_pose(*result.pose)
        draw_base(result.pose, "tab:blue", "base moved", "-")
        frame = model.frame
        pan = (moved.T_world_base @ np.array([*frame.pan_point, 0.0, 1.0]))[:2]
        az_lo, az_hi = _pan_range_world(moved, frame)
        for m in model.targets:
            if m.options:
                lo, hi = m.options[0].interval
                _band(ax, pan, lo, hi, az_lo, az_hi, "reachable band (required pitch)")
        ax.plot(*pan, "b+", ms=10, label="pan axis (moved)")
        for t in resolve_targets(problem, moved):
            p = moved.T_world_base[:3, :3] @ t.point + moved.T_world_base[:3, 3]
            ax.plot([pan[0], p[0]], [pan[1], p[1]], color="tab:blue", lw=0.8)
        title = f"{Path(problem.source).name}: drive {result.travel_m:.2f} m"
        if result.drive is not None and result.drive.feasible:
            _draw_drive(ax, result.drive, result.landing)
            title = f"{Path(problem.source).name}: drive {result.drive.length_m:.2f} m"
        if result.landing is not None:
            title += f", {result.landing.works_text()}"
    else:
        title = f"{Path(problem.source).name}: no base pose works"
    _finish(ax, fig, title, path)
    plt.close(fig)


def _draw_drive(ax, drive, landing) -> None:
    """The drive's path, its footprint every few centimetres, and the landing spread."""
    from matplotlib.patches import Circle, Ellipse

    W = drive.waypoints
    P = drive.path_points(0.005)
    ax.plot(P[:, 0], P[:, 1], "-", color="tab:purple", lw=1.5, label="drive (base centre)")
    ax.plot(W[1:-1, 0], W[1:-1, 1], ".", color="tab:purple", ms=2)
    n = max(2, int(drive.length_m / 0.05))
    for x, y, _ in drive.pose_at(np.linspace(0.0, drive.duration_s, n)):
        ax.add_patch(
            Circle(
                (x, y), drive.footprint_radius_m, fill=False, color="tab:purple", lw=0.4, alpha=0.35
            )
        )
    ax.add_patch(
        Circle(
            (W[0, 0], W[0, 1]),
            drive.footprint_radius_m + drive.margin_m,
            fill=False,
            color="tab:purple",
            ls=":",
            lw=0.8,
            label="footprint + margin",
        )
    )
    if landing is not None:
        k = math.sqrt(5.991)  # the 95 % ellipse of a 2-D normal
        sx, sy, _ = landing.std
        ax.add_patch(
            Ellipse(
                (W[-1, 0], W[-1, 1]),
                2 * k * sx,
                2 * k * sy,
                fill=True,
                color="tab:orange",
                alpha=0.35,
                label="landing spread (95 %)",
            )
        )


def plot_drive(path, problem: Problem, drive, obstacles, landing=None, *, force=None):
    """Top-down picture of a LeKiwi drive: the floor region, the keep-outs and the floor
    outlines of the obstacles, the path with its footprint, and the landing spread."""
    from matplotlib.patches import Circle

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 6.0))
    mb = problem.scene.mobile_base
    if mb is not None and mb.region is not None:
        _outline(ax, mb.region, color="tab:blue", ls="--", lw=1, label="floor region")
    for name, P in zip(obstacles.names, obstacles.polygons, strict=True):
        kind = "keep-out" if name.startswith("keep_out") else "obstacle (floor outline)"
        _poly(ax, P, color="tab:red" if kind == "keep-out" else "tab:brown", alpha=0.35, label=kind)
    _draw_drive(ax, drive, landing)
    for pose, color, label in ((drive.start, "0.4", "base now"), (drive.goal, "tab:blue", "goal")):
        x, y, yaw = pose
        R = drive.footprint_radius_m
        ax.add_patch(Circle((x, y), R, fill=False, color=color, lw=1.5, label=label))
        ax.annotate(
            "",
            xy=(x + 0.8 * R * math.cos(yaw), y + 0.8 * R * math.sin(yaw)),
            xytext=(x, y),
            arrowprops={"arrowstyle": "->", "color": color},
        )
    title = f"{Path(problem.source).name}: drive {drive.length_m:.2f} m, {drive.duration_s:.1f} s"
    if landing is not None:
        title += f", {landing.works_text()}"
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m] (world)")
    ax.set_ylabel("y [m] (world)")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    seen = {}
    for h, lab in zip(handles, labels, strict=True):
        seen.setdefault(lab, h)
    ax.legend(seen.values(), seen.keys(), fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    save_figure(fig, path, force)
    plt.close(fig)
    return Path(path)
