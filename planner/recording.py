"""rerun recordings (``.rrd``) of plans and of diagnosed demonstrations.

rerun is the viewer LeRobot's own dataset visualiser uses; open a recording with
``rerun FILE.rrd``. Everything is in the robot base frame, in metres, on two timelines:
``frame`` (the frame index) and ``time`` (seconds). A plan's recording holds:

- ``base/arm/links``: the arm as a line strip through its joint origins to the tool
  point, and ``base/arm/joints`` the points on it, at every frame;
- ``base/tool_path``: the path of the tool point (static);
- ``base/target``: the task point; ``base/grasp/required_axis`` and
  ``base/grasp/achieved_axis``: arrows into the task point, 5 cm long;
- ``base/scene/NAME``: the table and the obstacles (boxes, cylinders);
- ``plot/gripper``, ``plot/approach_error_deg``: the gripper command and the angle of the
  tool axis from the required set at every frame.

A diagnosis's recording holds the same for every episode under ``episodes/NNNNNN/`` (its
frames on ``frame`` as ``frame_index``), with ``plot/approach_error_deg`` and
``plot/position_error_mm`` over time and the achieved axis at the detected grasp.

rerun-sdk is the ``rerun`` extra, imported when a recording is written; the file is
written next to its target and moved into place when complete.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from planner.errors import PlannerError
from planner.io import check_output_file
from planner.io.files import publish
from planner.kinematics import joint_frames

__all__ = ["RerunUnavailable", "check_rrd_path", "require_rerun", "record_plan", "record_diagnosis"]

ARROW_M = 0.05
"""Length of the approach-axis arrows [m]."""


class RerunUnavailable(PlannerError):
    """rerun-sdk is not installed."""


def require_rerun():
    """The ``rerun`` module, or :class:`RerunUnavailable` with the install hint."""
    try:
        import rerun as rr
    except ImportError:
        raise RerunUnavailable(
            "rerun recordings need rerun-sdk, which is not installed: "
            "pip install 'fiveaxis-planner[rerun]'"
        ) from None
    return rr


def check_rrd_path(path: str | os.PathLike, force: bool = False) -> Path:
    """The path of a recording, or a one-line error (see :func:`planner.io.check_output_file`)."""
    return check_output_file(path, (".rrd",), "recording", force)


@contextlib.contextmanager
def _recording(path: str | os.PathLike, name: str, force: bool):
    """A rerun recording stream saving to a temporary file beside ``path``."""
    rr = require_rerun()
    p = check_rrd_path(path, force)
    fd, tmp = tempfile.mkstemp(
        dir=p.parent if str(p.parent) else ".", prefix=f".{p.name}.", suffix=".rrd"
    )
    os.close(fd)
    rec = rr.RecordingStream(application_id="fiveaxis-planner", recording_id=name)
    try:
        rec.save(tmp)
        rec.log("base", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        yield rr, rec
        rec.flush()
        rec.disconnect()
        publish(tmp, p, force, "recording")  # never over a file that appeared meanwhile
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


def _columns(rr, frames: np.ndarray, times: np.ndarray) -> list:
    """The two timelines: the frame index and the time [s] of each frame (a dataset's
    recorded timestamps, not frame / fps: info.json's fps may disagree with them, and the
    diagnosis's times are the timestamps)."""
    return [
        rr.TimeColumn("frame", sequence=np.asarray(frames, dtype=np.int64)),
        rr.TimeColumn("time", duration=np.asarray(times, dtype=np.float64)),
    ]


def arm_points(robot, q: np.ndarray) -> np.ndarray:
    """(N, 7, 3) [m] the base origin, the five joint origins and the tool point per frame,
    base frame: the arm drawn as a line strip."""
    F = joint_frames(robot.chain, np.asarray(q, dtype=float).reshape(-1, 5))
    P = np.zeros((F.shape[0], 7, 3))
    P[:, 1:] = F[:, :, :3, 3]
    return P


def _log_arm(
    rr,
    rec,
    prefix: str,
    robot,
    q: np.ndarray,
    frames: np.ndarray,
    times: np.ndarray,
    transforms: np.ndarray | None = None,
) -> None:
    """The arm's links, joints and tool path over time; ``transforms`` (N, 4, 4), where
    given, take each frame's points into the frame they are drawn in (a LeKiwi base that
    drives: :func:`planner.lerobot.diagnosis.start_frame_transforms`)."""
    P = arm_points(robot, q)
    if transforms is not None:
        P = np.einsum("nij,nkj->nki", transforms[:, :3, :3], P) + transforms[:, None, :3, 3]
    P = P.astype(np.float32)
    n, k = P.shape[0], P.shape[1]
    idx = _columns(rr, frames, times)
    rec.send_columns(
        f"{prefix}/arm/links",
        indexes=idx,
        columns=rr.LineStrips3D.columns(strips=P).partition([1] * n),
    )
    rec.send_columns(
        f"{prefix}/arm/joints",
        indexes=idx,
        columns=rr.Points3D.columns(positions=P.reshape(-1, 3)).partition([k] * n),
    )
    rec.log(f"{prefix}/tool_path", rr.LineStrips3D([P[:, -1]], colors=[[40, 40, 40]]), static=True)


def _scalars(
    rr, rec, entity: str, values: np.ndarray, frames: np.ndarray, times: np.ndarray
) -> None:
    v = np.asarray(values, dtype=np.float64)
    rec.send_columns(
        entity, indexes=_columns(rr, frames, times), columns=rr.Scalars.columns(scalars=v)
    )


def _quat_xyzw(rpy: Iterable[float]) -> list[float]:
    r, p, y = (0.5 * float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return [
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ]


def _log_scene(rr, rec, scene) -> None:
    objects = list(scene.obstacles)
    if scene.table is not None:
        objects.append(scene.table.as_obstacle())
    for o in objects:
        colour = [200, 120, 60] if o.role == "workpiece" else [150, 150, 160]
        quat = rr.Quaternion(xyzw=_quat_xyzw(o.rpy))
        if o.shape == "box":
            arch = rr.Boxes3D(
                centers=[o.position],
                half_sizes=[[s / 2 for s in o.size]],
                quaternions=[quat],
                colors=[colour],
            )
        else:
            arch = rr.Cylinders3D(
                lengths=[o.size[1]],
                radii=[o.size[0]],
                centers=[o.position],
                quaternions=[quat],
                colors=[colour],
            )
        rec.log(f"base/scene/{o.name}", arch, static=True)


def _log_task(rr, rec, prefix: str, point: np.ndarray, required: np.ndarray) -> None:
    p = np.asarray(point, dtype=float)
    a = np.asarray(required, dtype=float)
    rec.log(
        f"{prefix}/target", rr.Points3D([p], radii=[0.004], colors=[[220, 40, 40]]), static=True
    )
    rec.log(
        f"{prefix}/grasp/required_axis",
        rr.Arrows3D(origins=[p - ARROW_M * a], vectors=[ARROW_M * a], colors=[[220, 40, 40]]),
        static=True,
    )


def record_plan(path, sm, traj, table, request, *, force: bool = False) -> Path:
    """Write a plan's recording (see the module docstring).

    Args:
        path: the ``.rrd`` file (its folder must exist).
        sm: the scene model the plan was made in.
        traj: the trajectory.
        table: its :class:`~planner.trajectory.TrajectoryTable` (the exported frames).
        request: the :class:`~planner.trajectory.TrajectoryRequest` (target, task).
        force: replace an existing file.

    Raises:
        RerunUnavailable: rerun-sdk is not installed.
        InputError, OutputExistsError: a bad path, an existing file without ``force``.
    """
    robot = sm.robot
    frames = np.arange(len(table.timestamp))
    with _recording(path, f"plan-{request.target.name}", force) as (rr, rec):
        _log_scene(rr, rec, sm.scene)
        _log_task(rr, rec, "base", request.task.position, request.task.approach)
        _log_arm(rr, rec, "base", robot, table.q, frames, table.timestamp)
        _, axes = robot.fk_position_axis(table.q)
        q_goal = np.asarray(traj.q_goal)
        p_g, a_g = robot.fk_position_axis(q_goal)
        rec.log(
            "base/grasp/achieved_axis",
            rr.Arrows3D(
                origins=[p_g - ARROW_M * a_g], vectors=[ARROW_M * a_g], colors=[[40, 160, 60]]
            ),
            static=True,
        )
        required = np.asarray(request.task.approach, dtype=float)
        err = np.degrees(
            np.arctan2(np.linalg.norm(np.cross(axes, required), axis=1), axes @ required)
        )
        _scalars(rr, rec, "plot/approach_error_deg", err, frames, table.timestamp)
        _scalars(rr, rec, "plot/gripper", table.gripper, frames, table.timestamp)
    return Path(path)


def record_diagnosis(path, robot, dataset, diagnosis, scene=None, *, force: bool = False) -> Path:
    """Write a diagnosis's recording: every episode's arm, tool path, approach and position
    errors over time, the achieved axis at its grasp; the task point, required axis and
    scene once.

    Args:
        path: the ``.rrd`` file.
        robot: the arm (its base frame is the dataset's).
        dataset: the :class:`~planner.lerobot.Dataset` read.
        diagnosis: its :class:`~planner.lerobot.diagnosis.DatasetDiagnosis`.
        scene: the task's :class:`~planner.trajectory.Scene` in the base frame, or None.
        force: replace an existing file.

    Raises:
        RerunUnavailable: rerun-sdk is not installed.
        InputError, OutputExistsError: a bad path, an existing file without ``force``.
    """
    from planner.lerobot import tool_track
    from planner.lerobot.diagnosis import integrate_base, start_frame_transforms

    d = diagnosis
    positions, axes = tool_track(robot, dataset.q)
    # a LeKiwi base that drives: each frame's arm drawn where the base took it, in the arm
    # base frame at the episode's start (the frame the task and the scene are drawn in)
    moves: dict[int, np.ndarray] = {}
    for ep, a, b in zip(dataset.episodes, dataset.starts[:-1], dataset.starts[1:], strict=True):
        v = ep.state.base_velocity
        if robot.base_pose is None or v is None or not np.any(v[:-1] != 0.0):
            continue
        M = start_frame_transforms(robot, integrate_base(v, ep.timestamp))
        moves[ep.index] = M
        sl = slice(int(a), int(b))
        positions[sl] = np.einsum("nij,nj->ni", M[:, :3, :3], positions[sl]) + M[:, :3, 3]
        axes[sl] = np.einsum("nij,nj->ni", M[:, :3, :3], axes[sl])
    err_deg = np.degrees(d.approach.distance(axes))
    pos_mm = np.linalg.norm(positions - d.point_m, axis=1) * 1000.0
    with _recording(path, "diagnosis", force) as (rr, rec):
        if scene is not None:
            _log_scene(rr, rec, scene)
        _log_task(rr, rec, "base", d.point_m, d.approach.centre)
        for ep, e, a, b in zip(
            dataset.episodes, d.episodes, dataset.starts[:-1], dataset.starts[1:], strict=True
        ):
            sl = slice(int(a), int(b))
            prefix = f"episodes/{ep.index:06d}"
            frames, t = np.asarray(ep.frame_index), np.asarray(ep.timestamp)
            _log_arm(
                rr, rec, f"{prefix}/base", robot, dataset.q[sl], frames, t, moves.get(ep.index)
            )
            _scalars(rr, rec, f"{prefix}/plot/approach_error_deg", err_deg[sl], frames, t)
            _scalars(rr, rec, f"{prefix}/plot/position_error_mm", pos_mm[sl], frames, t)
            p, ax = np.asarray(e.tool_point_m), np.asarray(e.approach_axis)
            colour = {"fine": [40, 160, 60], "compensating": [230, 160, 30]}.get(
                e.verdict, [220, 40, 40]
            )
            rec.log(
                f"{prefix}/base/grasp/achieved_axis",
                rr.Arrows3D(origins=[p - ARROW_M * ax], vectors=[ARROW_M * ax], colors=[colour]),
                static=True,
            )
            req = d.approach.nearest(ax)
            rec.log(
                f"{prefix}/base/grasp/required_axis",
                rr.Arrows3D(
                    origins=[p - ARROW_M * req], vectors=[ARROW_M * req], colors=[[220, 40, 40]]
                ),
                static=True,
            )
            rec.log(f"{prefix}/verdict", rr.TextDocument(f"{e.verdict}: {e.reason}"), static=True)
    return Path(path)
