"""Export: a trajectory resampled at a chosen rate, as CSV, JSON or NPZ.

Every frame holds the time, the joint positions under LeRobot's action names
(``shoulder_pan.pos`` ... ``wrist_roll.pos``; ``arm_...`` on LeKiwi) in LeRobot's degree
mode, and the tool pose in the robot base frame computed by MuJoCo from those joint
values. The built-in models put each joint's zero at LeRobot's degree-mode zero and turn it
the same way, so ``deg = rad * 180 / pi`` (for a user's own description that holds only if
its zero is LeRobot's too). SO arms and LeKiwi record in degrees by default; Koch needs
``use_degrees=True``. The gripper is not planned and has no column.

Frames are ``t_k = k / fps`` up to the first one at or after the end, the trajectory held at
its last sample after the end; between samples the joints move in a straight line (as the
replay assumes), so no joint is faster in the export than in the plan.

Files are written to a temporary file in the target folder and moved into place; an existing
file is replaced only with ``force``, and a missing folder is an error.
"""

from __future__ import annotations

import io
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from planner.errors import InputError
from planner.io import atomic_write, check_output_file
from planner.lerobot import motor_names
from planner.trajectory.assembly import SceneModel
from planner.trajectory.result import Trajectory

__all__ = [
    "EXPORT_FORMATS",
    "DEFAULT_FPS",
    "TrajectoryTable",
    "tabulate",
    "write_trajectory",
    "check_output_path",
]

DEFAULT_FPS = 30.0
EXPORT_FORMATS = {".csv": "csv", ".json": "json", ".npz": "npz"}
TOOL_COLUMNS = ("tool.x", "tool.y", "tool.z", "tool.qw", "tool.qx", "tool.qy", "tool.qz")
"""Tool pose columns: position [m] and unit quaternion (w, x, y, z), robot base frame."""

_FORMAT_ID = "fiveaxis-planner trajectory"
_FORMAT_VERSION = 1


@dataclass(frozen=True, eq=False)
class TrajectoryTable:
    """A trajectory resampled at ``fps``: what the files hold.

    Attributes:
        robot: robot name.
        fps: frames per second.
        timestamp: (K,) [s].
        joint_columns: the LeRobot action names of the five joints.
        q: (K, 5) joint positions [rad].
        tool_position: (K, 3) tool point in the robot base frame [m].
        tool_quat: (K, 4) tool orientation in the base frame, unit quaternion (w, x, y, z).
        phase: (K,) the phase each frame belongs to.
        base_frame: name of the robot base frame.
    """

    robot: str
    fps: float
    timestamp: np.ndarray = field(repr=False)
    joint_columns: tuple[str, ...]
    q: np.ndarray = field(repr=False)
    tool_position: np.ndarray = field(repr=False)
    tool_quat: np.ndarray = field(repr=False)
    phase: np.ndarray = field(repr=False)
    base_frame: str

    def __post_init__(self) -> None:
        for name in ("timestamp", "q", "tool_position", "tool_quat"):
            a = np.array(getattr(self, name), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        p = np.array(self.phase, dtype=str)
        p.setflags(write=False)
        object.__setattr__(self, "phase", p)

    @property
    def q_deg(self) -> np.ndarray:
        """(K, 5) joint positions in LeRobot degrees."""
        return np.degrees(self.q)

    @property
    def columns(self) -> tuple[str, ...]:
        """The CSV columns, in order."""
        return ("timestamp", "frame_index") + self.joint_columns + TOOL_COLUMNS

    def matrix(self) -> np.ndarray:
        """(K, len(columns)) the numeric table of the CSV."""
        K = len(self.timestamp)
        return np.column_stack(
            [self.timestamp, np.arange(K), self.q_deg, self.tool_position, self.tool_quat]
        )

    def phase_ranges(self) -> list[dict]:
        """[{name, start_frame, stop_frame}] over the exported frames (stop inclusive)."""
        out: list[dict] = []
        for k, name in enumerate(self.phase.tolist()):
            if out and out[-1]["name"] == name:
                out[-1]["stop_frame"] = k
            else:
                out.append({"name": name, "start_frame": k, "stop_frame": k})
        return out


def _check_fps(fps: float) -> float:
    try:
        f = float(fps)
    except (TypeError, ValueError):
        raise InputError(f"fps must be a number of frames per second, got {fps!r}") from None
    if not math.isfinite(f) or f <= 0:
        raise InputError(f"fps must be > 0, got {fps!r}")
    if f > MAX_FPS:
        raise InputError(f"fps must be at most {MAX_FPS:g}, got {fps!r}")
    return f


MAX_FPS = 1000.0
"""Highest export rate [frames/s] (servo buses run at a few hundred Hz; 1e9 filled the
memory)."""


def tabulate(sm: SceneModel, traj: Trajectory, fps: float = DEFAULT_FPS) -> TrajectoryTable:
    """Resample a trajectory at ``fps`` and compute the tool pose of every frame in MuJoCo.

    Raises:
        InputError: fps is not a positive number.
    """
    fps = _check_fps(fps)
    T = traj.duration
    K = int(math.ceil(T * fps - 1e-9)) + 1
    t = np.arange(K) / fps
    s = np.clip(t / traj.dt, 0.0, len(traj.q) - 1)
    lo = np.minimum(np.floor(s).astype(int), len(traj.q) - 1)
    hi = np.minimum(lo + 1, len(traj.q) - 1)
    w = (s - lo)[:, None]
    q = (1.0 - w) * traj.q[lo] + w * traj.q[hi]
    # A frame between samples i and i + 1 belongs to the phase of sample i + 1 (boundary
    # samples belong to the later phase), one on a sample to that sample's phase.
    names = traj.phase_names()
    on_sample = np.abs(s - np.round(s)) < 1e-9
    phase = np.where(on_sample, names[np.round(s).astype(int)], names[hi])

    model = sm.model
    data = mujoco.MjData(model)
    adr = list(sm.qpos_adr)
    pos = np.empty((K, 3))
    quat = np.empty((K, 4))
    for k in range(K):
        data.qpos[adr] = q[k]
        mujoco.mj_kinematics(model, data)
        T_base_tool = sm.tool_pose(data)
        pos[k] = T_base_tool[:3, 3]
        mujoco.mju_mat2Quat(quat[k], T_base_tool[:3, :3].reshape(-1))
    joint_columns = tuple(f"{n}.pos" for n in motor_names(sm.robot)[:5])
    return TrajectoryTable(
        robot=traj.robot,
        fps=fps,
        timestamp=t,
        joint_columns=joint_columns,
        q=q,
        tool_position=pos,
        tool_quat=quat,
        phase=phase,
        base_frame=sm.robot.base_frame,
    )


def check_output_path(path: str | os.PathLike, force: bool = False) -> tuple[Path, str]:
    """(path, format) for a trajectory file, or a one-line error: unknown extension,
    missing folder, a folder in the way, or an existing file without ``force``."""
    p = check_output_file(path, tuple(EXPORT_FORMATS), "output", force)
    return p, EXPORT_FORMATS[p.suffix.lower()]


def _csv_bytes(table: TrajectoryTable) -> bytes:
    buf = io.StringIO()
    buf.write(",".join(table.columns) + "\n")
    # 15 significant digits: round trips to ~1e-15 relative (the replay check is 1e-6 m).
    np.savetxt(buf, table.matrix(), delimiter=",", fmt="%.15g")
    return buf.getvalue().encode()


def _json_bytes(table: TrajectoryTable, metadata: dict | None) -> bytes:
    doc = {
        "format": _FORMAT_ID,
        "version": _FORMAT_VERSION,
        "robot": table.robot,
        "fps": table.fps,
        "frame": f"robot base ({table.base_frame})",
        "units": {
            "timestamp": "s",
            "joints": "deg (LeRobot degree mode)",
            "tool position": "m",
            "tool quaternion": "w, x, y, z",
        },
        "columns": list(table.columns),
        "phases": table.phase_ranges(),
        "frames": {
            "timestamp": table.timestamp.tolist(),
            "frame_index": list(range(len(table.timestamp))),
            **{c: table.q_deg[:, i].tolist() for i, c in enumerate(table.joint_columns)},
            **{c: v.tolist() for c, v in zip(TOOL_COLUMNS, _tool_columns(table), strict=True)},
        },
    }
    if metadata:
        doc.update(metadata)
    return (json.dumps(doc, indent=1, allow_nan=False) + "\n").encode()


def _tool_columns(table: TrajectoryTable) -> list[np.ndarray]:
    return [table.tool_position[:, i] for i in range(3)] + [table.tool_quat[:, i] for i in range(4)]


def _npz_bytes(table: TrajectoryTable) -> bytes:
    buf = io.BytesIO()
    np.savez(
        buf,
        timestamp=table.timestamp,
        q_rad=table.q,
        q_deg=table.q_deg,
        joint_columns=np.array(table.joint_columns),
        tool_position=table.tool_position,
        tool_quat_wxyz=table.tool_quat,
        phase=table.phase,
        fps=np.array(table.fps),
        robot=np.array(table.robot),
    )
    return buf.getvalue()


def write_trajectory(
    table: TrajectoryTable,
    path: str | os.PathLike,
    *,
    force: bool = False,
    metadata: dict | None = None,
) -> Path:
    """Write the table as CSV, JSON or NPZ (by the extension), atomically.

    Args:
        table: from :func:`tabulate`.
        path: ``.csv``, ``.json`` or ``.npz``.
        force: replace an existing file.
        metadata: extra top-level keys for the JSON file (e.g. the replay figures).

    Returns:
        The path written.

    Raises:
        InputError: unknown extension or missing folder.
        OutputExistsError: the file exists and ``force`` is False.
    """
    p, fmt = check_output_path(path, force)
    if fmt == "csv":
        payload = _csv_bytes(table)
    elif fmt == "json":
        payload = _json_bytes(table, metadata)
    else:
        payload = _npz_bytes(table)
    return atomic_write(p, payload, force)
