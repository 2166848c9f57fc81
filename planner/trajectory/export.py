"""Export: a trajectory resampled at a chosen rate, as CSV, JSON or NPZ.

Every frame holds the time, the joint positions under LeRobot's action names
(``shoulder_pan.pos`` ... ``wrist_roll.pos``; ``arm_...`` on LeKiwi) in LeRobot's degree
mode, and the tool pose in the robot base frame computed by MuJoCo from those joint
values. The built-in models put each joint's zero at LeRobot's degree-mode zero and turn it
the same way, so ``deg = rad * 180 / pi`` (for a user's own description that holds only if
its zero is LeRobot's too). Replaying needs the arm in LeRobot's degree mode
(``use_degrees=True``: the default of the SO arms from lerobot 0.4.4 on; Koch and, before
lerobot 0.6, LeKiwi need it set). After the joints comes ``gripper.pos`` (``arm_gripper.pos``
on LeKiwi) in LeRobot's 0..100, scheduled by a :class:`~planner.trajectory.gripper.GripperPlan`
(open on the way in, closing at a grasp while the arm dwells, held for a contact); the JSON
file holds its timing.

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
from planner.lerobot import LeRobotEpisode, motor_names, robot_type_for, write_lerobot_dataset
from planner.lerobot.dataset import BASE_VELOCITY_NAMES
from planner.lerobot.robot_types import BIMANUAL_ARMS
from planner.trajectory.assembly import SceneModel
from planner.trajectory.gripper import GripperPlan, GripperSchedule, schedule_gripper
from planner.trajectory.result import Trajectory

__all__ = [
    "EXPORT_FORMATS",
    "DEFAULT_FPS",
    "TrajectoryTable",
    "tabulate",
    "write_trajectory",
    "check_output_path",
    "lerobot_names",
    "write_lerobot",
]

DEFAULT_FPS = 30.0
EXPORT_FORMATS = {".csv": "csv", ".json": "json", ".npz": "npz"}
TOOL_COLUMNS = ("tool.x", "tool.y", "tool.z", "tool.qw", "tool.qx", "tool.qy", "tool.qz")
"""Tool pose columns: position [m] and unit quaternion (w, x, y, z), robot base frame."""
BASE_POSE_COLUMNS = ("base.x", "base.y", "base.yaw")
"""LeKiwi's planned base pose per frame: x, y [m] and yaw [deg] in the world."""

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
        gripper_column: the LeRobot name of the gripper (``gripper.pos``).
        gripper: (K,) gripper command in LeRobot's 0..100 (0 closed).
        gripper_schedule: the gripper's timing.
        tool_position: (K, 3) tool point in the robot base frame [m].
        tool_quat: (K, 4) tool orientation in the base frame, unit quaternion (w, x, y, z).
        phase: (K,) the phase each frame belongs to.
        base_frame: name of the robot base frame.
        base_velocity_columns: LeKiwi's ``x.vel``, ``y.vel``, ``theta.vel``; empty for a
            fixed arm.
        base_velocity: (K, 3) LeKiwi's commands: x.vel, y.vel [m/s] and theta.vel
            [deg/s] in the base frame, as LeRobot's LeKiwi driver takes them (zero while
            the base is parked), or None for a fixed arm.
        base_pose: (K, 3) the planned base pose: base.x, base.y [m] and base.yaw [deg]
            in the world, or None for a fixed arm.
    """

    robot: str
    fps: float
    timestamp: np.ndarray = field(repr=False)
    joint_columns: tuple[str, ...]
    q: np.ndarray = field(repr=False)
    gripper_column: str
    gripper: np.ndarray = field(repr=False)
    gripper_schedule: GripperSchedule
    tool_position: np.ndarray = field(repr=False)
    tool_quat: np.ndarray = field(repr=False)
    phase: np.ndarray = field(repr=False)
    base_frame: str
    base_velocity_columns: tuple[str, ...] = ()
    base_velocity: np.ndarray | None = field(default=None, repr=False)
    base_pose: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        for name in ("timestamp", "q", "gripper", "tool_position", "tool_quat"):
            a = np.array(getattr(self, name), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        K = len(self.timestamp)
        for name in ("base_velocity", "base_pose"):
            v = getattr(self, name)
            if v is None:
                continue
            a = np.array(v, dtype=float)
            if a.shape != (K, 3):
                raise InputError(f"{name} must be ({K}, 3), got {a.shape}")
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
        return (
            ("timestamp", "frame_index")
            + self.joint_columns
            + (self.gripper_column,)
            + TOOL_COLUMNS
            + self._base_columns()
        )

    def _base_columns(self) -> tuple[str, ...]:
        if self.base_velocity is None:
            return ()
        return tuple(self.base_velocity_columns) + BASE_POSE_COLUMNS

    @property
    def action(self) -> np.ndarray:
        """(K, 6) the LeRobot action of every frame: five joints [deg], gripper [0..100]."""
        return np.column_stack([self.q_deg, self.gripper])

    def matrix(self) -> np.ndarray:
        """(K, len(columns)) the numeric table of the CSV."""
        K = len(self.timestamp)
        base = [] if self.base_velocity is None else [self.base_velocity, self.base_pose]
        return np.column_stack(
            [self.timestamp, np.arange(K), self.action, self.tool_position, self.tool_quat, *base]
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


def tabulate(
    sm: SceneModel,
    traj: Trajectory,
    fps: float = DEFAULT_FPS,
    gripper: GripperPlan | None = None,
) -> TrajectoryTable:
    """Resample a trajectory at ``fps`` and compute the tool pose of every frame in MuJoCo.

    Args:
        sm: the scene model the trajectory was planned in.
        traj: the trajectory.
        fps: frames per second.
        gripper: the gripper plan (default: ``GripperPlan("contact")``, held open at 50).

    Raises:
        InputError: fps is not a positive number; a grasp on a plan without a dwell long
            enough for the gripper to close.
    """
    fps = _check_fps(fps)
    schedule = schedule_gripper(traj, gripper if gripper is not None else GripperPlan("contact"))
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
    # MuJoCo's kinematics frame by frame (the tool in the world), then into the base frame
    # in one go: T_base_tool = inv(T_world_base) @ T_world_tool, as sm.tool_pose does.
    site = sm.tool_frame_type == "site"
    i = model.site(sm.tool_frame).id if site else model.body(sm.tool_frame).id
    xpos, xmat = (data.site_xpos, data.site_xmat) if site else (data.xpos, data.xmat)
    p_world = np.empty((K, 3))
    R_world = np.empty((K, 9))
    for k in range(K):
        data.qpos[adr] = q[k]
        mujoco.mj_kinematics(model, data)
        p_world[k] = xpos[i]
        R_world[k] = xmat[i]
    T_wb = np.asarray(sm.T_world_base)
    R_bw = T_wb[:3, :3].T
    pos = (p_world - T_wb[:3, 3]) @ R_bw.T
    R_base = np.einsum("ij,kjl->kil", R_bw, R_world.reshape(K, 3, 3))
    quat = np.empty((K, 4))
    for k in range(K):
        mujoco.mju_mat2Quat(quat[k], R_base[k].reshape(-1))
    motors = motor_names(sm.robot)
    bp = sm.robot.base_pose
    parked = None
    if bp is not None:
        parked = np.tile([bp[0], bp[1], math.degrees(bp[2])], (K, 1))
    return TrajectoryTable(
        robot=traj.robot,
        fps=fps,
        timestamp=t,
        joint_columns=tuple(f"{n}.pos" for n in motors[:5]),
        q=q,
        gripper_column=f"{motors[5]}.pos",
        gripper=schedule.values(t),
        gripper_schedule=schedule,
        tool_position=pos,
        tool_quat=quat,
        phase=phase,
        base_frame=sm.robot.base_frame,
        base_velocity_columns=BASE_VELOCITY_NAMES if bp is not None else (),
        base_velocity=None if bp is None else np.zeros((K, 3)),
        base_pose=parked,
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
            "gripper": "LeRobot range_0_100 (0 closed, 100 open)",
            "tool position": "m",
            "tool quaternion": "w, x, y, z",
            **(
                {
                    "base velocity": "x.vel, y.vel m/s, theta.vel deg/s (base frame)",
                    "base pose": "base.x, base.y m, base.yaw deg (world)",
                }
                if table.base_velocity is not None
                else {}
            ),
        },
        "columns": list(table.columns),
        "phases": table.phase_ranges(),
        "gripper": table.gripper_schedule.to_dict(),
        "frames": {
            "timestamp": table.timestamp.tolist(),
            "frame_index": list(range(len(table.timestamp))),
            **{c: table.q_deg[:, i].tolist() for i, c in enumerate(table.joint_columns)},
            table.gripper_column: table.gripper.tolist(),
            **{c: v.tolist() for c, v in zip(TOOL_COLUMNS, _tool_columns(table), strict=True)},
            **_base_frames(table),
        },
    }
    if metadata:
        doc.update(metadata)
    return (json.dumps(doc, indent=1, allow_nan=False) + "\n").encode()


def _base_frames(table: TrajectoryTable) -> dict:
    if table.base_velocity is None:
        return {}
    vals = np.column_stack([table.base_velocity, table.base_pose])
    return {c: vals[:, i].tolist() for i, c in enumerate(table._base_columns())}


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
        gripper=table.gripper,
        gripper_column=np.array(table.gripper_column),
        tool_position=table.tool_position,
        tool_quat_wxyz=table.tool_quat,
        phase=table.phase,
        fps=np.array(table.fps),
        robot=np.array(table.robot),
        **(
            {}
            if table.base_velocity is None
            else {
                "base_velocity": table.base_velocity,
                "base_velocity_columns": np.array(table.base_velocity_columns),
                "base_pose": table.base_pose,
                "base_pose_columns": np.array(BASE_POSE_COLUMNS),
            }
        ),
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


def lerobot_names(table: TrajectoryTable, arm: str | None = None) -> list[str]:
    """The names of the dataset's ``action`` and ``observation.state``, as the robot's
    LeRobot driver names them: the five joints and the gripper (``.pos``), then LeKiwi's
    base velocities; with ``arm`` (``left``/``right``) those of LeRobot's bimanual SO
    follower, both arms (``left_shoulder_pan.pos`` ... ``right_gripper.pos``)."""
    one = [*table.joint_columns, table.gripper_column, *table.base_velocity_columns]
    if arm is None:
        return one
    return [f"{side}_{n}" for side in BIMANUAL_ARMS for n in one]


def _bimanual_robot(table: TrajectoryTable, arm: str | None) -> None:
    if arm is None:
        return
    if arm not in BIMANUAL_ARMS:
        raise InputError(f"arm must be one of {', '.join(BIMANUAL_ARMS)}, got {arm!r}")
    if robot_type_for(table.robot, bimanual=True) != "bi_so_follower":
        raise InputError(
            f"LeRobot's bimanual robot is two SO arms (bi_so_follower); robot {table.robot!r} "
            "has none"
        )


def write_lerobot(
    tables: list[tuple[TrajectoryTable, str]],
    root: str | os.PathLike,
    *,
    arm: str | None = None,
    force: bool = False,
) -> Path:
    """Write plans as the episodes of one LeRobot v3.0 dataset (one episode per table).

    Each frame's ``action`` and ``observation.state`` are the plan's command: the joints
    in LeRobot degrees, ``gripper.pos`` in 0..100 (LeKiwi: then its base velocities
    ``x.vel``, ``y.vel`` [m/s], ``theta.vel`` [deg/s], zero while it is parked). With ``arm`` the dataset is LeRobot's bimanual SO follower's and the plan
    moves that arm; the other one holds its home pose (every joint at 0 deg, the gripper
    at the plan's opening).

    Args:
        tables: ``(table, task text)`` per episode; one robot and one fps for all.
        root: the dataset folder (its parent must exist).
        arm: ``left`` or ``right`` for a bimanual dataset, else None.
        force: replace an existing dataset folder.

    Raises:
        InputError: tables of different robots or rates, an fps that is not whole, a bad
            arm, a folder in the way.
        OutputExistsError: the folder exists and ``force`` is False.
    """
    if not tables:
        raise InputError("no trajectory to write")
    first = tables[0][0]
    for t, _ in tables[1:]:
        if t.robot != first.robot or t.fps != first.fps:
            raise InputError("the episodes of one dataset share their robot and fps")
    _bimanual_robot(first, arm)
    if first.fps != int(first.fps):
        raise InputError(f"a LeRobot dataset's fps is a whole number, got {first.fps:g}")
    episodes = []
    for t, task in tables:
        vel = (
            t.base_velocity
            if t.base_velocity is not None
            else np.zeros((len(t.timestamp), len(t.base_velocity_columns)))
        )
        values = np.column_stack([t.action, vel])
        if arm is not None:
            home = np.zeros_like(values)
            home[:, 5] = t.gripper_schedule.plan.open_pct
            values = np.column_stack([values, home] if arm == "left" else [home, values])
        episodes.append(LeRobotEpisode(task, values))
    return write_lerobot_dataset(
        root,
        episodes,
        names=lerobot_names(first, arm),
        fps=int(first.fps),
        robot_type=robot_type_for(first.robot, bimanual=arm is not None),
        force=force,
    )
