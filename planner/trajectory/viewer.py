"""MuJoCo's interactive viewer playing a trajectory, for desktop users.

Needs a display (and, on macOS, the ``mjpython`` launcher MuJoCo ships); headless machines
get a one-line error instead of a crash.
"""

from __future__ import annotations

import os
import sys
import time

import mujoco
import numpy as np

from planner.errors import PlannerError
from planner.trajectory.assembly import SceneModel
from planner.trajectory.result import Trajectory

__all__ = ["ViewerUnavailable", "check_display", "view"]


class ViewerUnavailable(PlannerError):
    """MuJoCo's viewer cannot open here (no display, or macOS without mjpython)."""


def check_display() -> None:
    """A one-line :class:`ViewerUnavailable` unless a display is set and GLFW, which
    MuJoCo's viewer opens its window with, can open it. (On a stale display, an SSH
    forwarding whose X server is gone, the viewer printed its own "ERROR: could not
    initialize GLFW" and ended the process with status 1.)"""
    if not sys.platform.startswith("linux"):
        return
    name = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    if not name:
        raise ViewerUnavailable(
            "the viewer needs a display and none is set (DISPLAY/WAYLAND_DISPLAY)"
        )
    try:
        import glfw
    except ImportError:  # pragma: no cover - a dependency of the mujoco wheel's viewer
        return
    if not getattr(glfw, "_glfw", None):  # pragma: no cover - no GLFW library: the viewer's
        return  # own import says so
    reporting = glfw.ERROR_REPORTING
    glfw.ERROR_REPORTING = "ignore"  # the failure is said below, in one line
    try:
        ok = glfw.init()
        if ok:
            glfw.terminate()
    finally:
        glfw.ERROR_REPORTING = reporting
    if not ok:
        raise ViewerUnavailable(
            f"cannot open the display {name!r} (GLFW could not initialise it: is its X or "
            "Wayland server running?)"
        )


def _approach_line(viewer, sm: SceneModel, traj: Trajectory) -> None:
    """The approach line as a thin red capsule in the viewer's user scene (world frame)."""
    data = mujoco.MjData(sm.model)
    data.qpos[list(sm.qpos_adr)] = traj.q_goal
    mujoco.mj_kinematics(sm.model, data)
    T = sm.T_world_base @ sm.tool_pose(data)
    p_g, a_g = T[:3, 3], T[:3, 2]
    p_pre = p_g - traj.task.pre_grasp_distance * a_g
    scn = viewer.user_scn
    if scn.maxgeom < 1:
        return
    geom = scn.geoms[0]
    mujoco.mjv_initGeom(
        geom,
        mujoco.mjtGeom.mjGEOM_CAPSULE,
        np.zeros(3),
        np.zeros(3),
        np.eye(3).reshape(-1),
        np.array([0.85, 0.1, 0.1, 0.8], dtype=np.float32),
    )
    mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.0015, p_pre, p_g)
    scn.ngeom = 1


def view(sm: SceneModel, traj: Trajectory, *, loop: bool = True, speed: float = 1.0) -> None:
    """Open MuJoCo's viewer on the scene and play the trajectory in real time.

    Args:
        sm: the scene model.
        traj: the trajectory.
        loop: start again at the end until the window is closed.
        speed: playback speed (1 = real time).

    Raises:
        ViewerUnavailable: no display, or the viewer cannot start on this platform.
    """
    check_display()
    try:
        import mujoco.viewer
    except ImportError as exc:  # pragma: no cover - part of the mujoco wheel
        raise ViewerUnavailable(f"mujoco.viewer cannot be imported ({exc})") from None
    model = sm.model
    data = mujoco.MjData(model)
    adr = list(sm.qpos_adr)
    period = traj.dt / max(float(speed), 1e-6)
    try:
        handle = mujoco.viewer.launch_passive(model, data)
    except RuntimeError as exc:  # e.g. macOS outside mjpython
        raise ViewerUnavailable(f"MuJoCo's viewer cannot start here: {exc}") from None
    with handle as viewer:
        with viewer.lock():
            _approach_line(viewer, sm, traj)
        while viewer.is_running():
            for q in traj.q:
                start = time.perf_counter()
                data.qpos[adr] = q
                mujoco.mj_forward(model, data)
                viewer.sync()
                if not viewer.is_running():
                    return
                time.sleep(max(0.0, period - (time.perf_counter() - start)))
            time.sleep(0.5)
            if not loop:
                return
