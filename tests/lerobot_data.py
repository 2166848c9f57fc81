"""Small LeRobot datasets in the real layout, written with pyarrow, for tests and benchmarks.

The joint values come from known poses: a grasp configuration is solved for a chosen tool
point and approach axis, the approach runs straight along that axis into the point with
the axis held, the gripper closes at a known frame, then the tool lifts. planner.kinematics
gives the tool pose of every frame, so the truth of each episode (grasp frame, tool point,
approach axis, approach error against a required axis) is known exactly.

Two layouts, as the lerobot releases write them:

- v3.0 (lerobot 0.4.x): ``meta/info.json`` (LeRobot's ``create_empty_dataset_info`` with the
  totals filled in), ``meta/tasks.parquet``, ``meta/episodes/chunk-000/file-000.parquet``,
  ``meta/stats.json`` and ``data/chunk-XXX/file-YYY.parquet`` (several episodes a file);
- v2.1 (lerobot 0.3.x): ``meta/info.json`` (with ``total_chunks``, ``total_videos``),
  ``meta/episodes.jsonl``, ``meta/episodes_stats.jsonl``, ``meta/tasks.jsonl`` and one
  ``data/chunk-000/episode_NNNNNN.parquet`` per episode.

Both hold fixed-size list columns ``observation.state`` and ``action`` (float32) and the
scalar columns ``timestamp`` (float32), ``frame_index``, ``episode_index``, ``index``,
``task_index`` (int64). The robot types are each release's (``so_follower`` from 0.4.3,
``so101_follower``/``so100_follower`` before; ``bi_so_follower``/``bi_so100_follower`` for
two SO arms, their names prefixed ``left_``/``right_``). With ``servo_steps`` the values are
what servos report: whole encoder steps turned into the unit mode. pyarrow is imported
only to write.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planner import Robot
from planner.lerobot import LeRobotUnits, motor_names, raw_to_value, value_to_raw

ROBOT_TYPES = {  # what lerobot 0.4.4 writes
    "so101": "so_follower",
    "so100": "so_follower",
    "koch": "koch_follower",
    "lekiwi": "lekiwi_client",
}
ROBOT_TYPES_03 = {  # what lerobot 0.3.x (v2.1) and 0.4.0-0.4.2 write
    "so101": "so101_follower",
    "so100": "so100_follower",
    "koch": "koch_follower",
    "lekiwi": "lekiwi_client",
}

# A typical SO-101 follower calibration (the shape of a lerobot-calibrate file).
SO101_CALIBRATION = {
    "shoulder_pan": {
        "id": 1,
        "drive_mode": 0,
        "homing_offset": -1436,
        "range_min": 757,
        "range_max": 3320,
    },
    "shoulder_lift": {
        "id": 2,
        "drive_mode": 0,
        "homing_offset": 1206,
        "range_min": 866,
        "range_max": 3176,
    },
    "elbow_flex": {
        "id": 3,
        "drive_mode": 0,
        "homing_offset": -1035,
        "range_min": 877,
        "range_max": 3088,
    },
    "wrist_flex": {
        "id": 4,
        "drive_mode": 0,
        "homing_offset": 1419,
        "range_min": 901,
        "range_max": 3219,
    },
    "wrist_roll": {
        "id": 5,
        "drive_mode": 0,
        "homing_offset": -1578,
        "range_min": 0,
        "range_max": 4095,
    },
    "gripper": {
        "id": 6,
        "drive_mode": 0,
        "homing_offset": 1250,
        "range_min": 2040,
        "range_max": 3455,
    },
}


def lekiwi_calibration() -> dict:
    cal = {f"arm_{k}": dict(v) for k, v in SO101_CALIBRATION.items()}
    for i, wheel in enumerate(("base_left_wheel", "base_back_wheel", "base_right_wheel")):
        cal[wheel] = {
            "id": 7 + i,
            "drive_mode": 0,
            "homing_offset": 0,
            "range_min": 0,
            "range_max": 4095,
        }
    return cal


def koch_calibration() -> dict:
    cal = {k: dict(v) for k, v in SO101_CALIBRATION.items()}
    cal["shoulder_lift"]["drive_mode"] = 1
    cal["elbow_flex"]["drive_mode"] = 1
    return cal


def write_calibration(path: Path, cal: dict) -> Path:
    path.write_text(json.dumps(cal, indent=4))
    return path


# --------------------------------------------------------------------------- poses


def _pose_residual(robot: Robot, q: np.ndarray, p: np.ndarray, a: np.ndarray) -> np.ndarray:
    pos, axis = robot.fk_position_axis(q)
    return np.concatenate([(pos - p) * 1000.0, (axis - a) * 57.29577951308232])


def solve_pose(
    robot: Robot,
    p: np.ndarray,
    a: np.ndarray,
    q0: np.ndarray,
    iters: int = 60,
    tol_mm: float = 1e-6,
) -> np.ndarray:
    """Gauss-Newton on tool point [mm] and axis [~deg]; finite-difference Jacobian from one
    batched FK call. Test-data only: the planner's exact IK lives elsewhere."""
    q = np.array(q0, dtype=float)
    h = 1e-7
    for _ in range(iters):
        r = _pose_residual(robot, q, p, a)
        if np.linalg.norm(r) < tol_mm:
            break
        Q = q + h * np.eye(5)
        pos, axis = robot.fk_position_axis(Q)
        R = np.concatenate([(pos - p) * 1000.0, (axis - a) * 57.29577951308232], axis=1)
        J = (R - r).T / h
        step, *_ = np.linalg.lstsq(J, -r, rcond=None)
        q = np.clip(q + step, robot.lower, robot.upper)
    return q


def pan_axis_point(robot: Robot) -> np.ndarray:
    """(x, y) [m] of the (vertical) pan axis in the base frame."""
    F = robot.joint_frames(np.zeros(5))[0]
    o, z = F[:3, 3], F[:3, 2]
    return o[:2] - z[:2] * (o[2] / z[2])


def solve_pose_global(robot: Robot, p: np.ndarray, a: np.ndarray) -> np.ndarray:
    """:func:`solve_pose` from a few seeds (pan aimed at the point, elbow up or down);
    raises when none reaches the pose to 1e-6 mm."""
    c = pan_axis_point(robot)
    z = robot.joint_frames(np.zeros(5))[0][:3, 2]
    az = math.atan2(p[1] - c[1], p[0] - c[0])
    pan = az if z[2] > 0 else -az
    best_r = np.inf
    for lift, elbow in ((0.0, 0.0), (-0.6, 0.6), (0.6, -0.6), (-1.0, 1.2), (0.3, 0.8)):
        for wrist in (0.0, 0.8, -0.8):
            q0 = np.clip([pan, lift, elbow, wrist, 0.0], robot.lower, robot.upper)
            q = solve_pose(robot, p, a, q0)
            r = float(np.linalg.norm(_pose_residual(robot, q, p, a)))
            best_r = min(best_r, r)
            if r < 1e-6:
                return q
    raise ValueError(
        f"{robot.name}: no joint configuration puts the tool at {p} with axis {a} "
        f"(best residual {best_r:.3g})"
    )


def radial_axis(robot: Robot, p: np.ndarray, elevation_deg: float = 0.0) -> np.ndarray:
    """Unit approach axis pointing away from the pan axis through ``p`` (outwards, the way
    the tool travels into a part), tilted down by ``elevation_deg``."""
    c = pan_axis_point(robot)
    d = np.asarray(p[:2], float) - c
    d /= np.linalg.norm(d)
    e = math.radians(elevation_deg)
    return np.array([d[0] * math.cos(e), d[1] * math.cos(e), -math.sin(e)])


def turn_about_z(a: np.ndarray, deg: float) -> np.ndarray:
    t = math.radians(deg)
    c, s = math.cos(t), math.sin(t)
    return np.array([c * a[0] - s * a[1], s * a[0] + c * a[1], a[2]])


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return math.degrees(math.atan2(np.linalg.norm(np.cross(a, b)), float(np.dot(a, b))))


@dataclass(frozen=True)
class EpisodeData:
    """One episode's joint values in the planner's units (what write_dataset records).

    q: (N, 5) [rad]; gripper: (N,) 0..100; base_velocity: (N, 3) [m/s, m/s, rad/s] or None.
    """

    q: np.ndarray
    gripper: np.ndarray
    base_velocity: np.ndarray | None = None


@dataclass(frozen=True)
class EpisodeTruth:
    """What was built into an episode.

    grasp_frame: the frame the tool reaches the grasp point and the gripper starts closing.
    point_m / axis: the tool point [m] and approach axis at the grasp (base frame).
    required_axis: the approach the task asks for; approach_error_deg the angle between the
    two; target_m the point the task asks for; label: fine, compensating or off-target.
    """

    index: int
    grasp_frame: int
    q_grasp: np.ndarray
    point_m: np.ndarray
    axis: np.ndarray
    target_m: np.ndarray
    required_axis: np.ndarray
    approach_error_deg: float
    label: str


def _smoothstep(n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)
    return s * s * (3.0 - 2.0 * s)


def grasp_episode(
    robot: Robot,
    q_grasp: np.ndarray,
    *,
    n_approach: int = 40,
    n_close: int = 6,
    n_lift: int = 20,
    approach_m: float = 0.06,
    lift_m: float = 0.05,
    open_pct: float = 80.0,
    closed_pct: float = 12.0,
) -> tuple[EpisodeData, int]:
    """An approach straight along the grasp's tool axis, a grasp, a lift.

    Returns the episode and its grasp frame (the last frame of the approach, where the
    gripper starts to close).
    """
    p_g, a_g = robot.fk_position_axis(np.asarray(q_grasp, float))
    qs = []
    q = np.asarray(q_grasp, float)
    for s in _smoothstep(n_approach)[::-1]:  # from the grasp backwards, warm-started
        q = solve_pose(robot, p_g - a_g * approach_m * (1.0 - s), a_g, q)
        qs.append(q)
    approach = np.array(qs[::-1])
    approach[-1] = q_grasp
    hold = np.repeat(approach[-1:], n_close, axis=0)
    lift = []
    q = np.asarray(q_grasp, float)
    for s in _smoothstep(n_lift + 1)[1:]:
        q = solve_pose(robot, p_g + np.array([0.0, 0.0, lift_m * s]), a_g, q)
        lift.append(q)
    q_all = np.concatenate([approach, hold, np.array(lift)])
    grasp_frame = n_approach - 1
    g = np.full(q_all.shape[0], closed_pct)
    g[: grasp_frame + 1] = open_pct
    g[grasp_frame : grasp_frame + n_close + 1] = np.linspace(open_pct, closed_pct, n_close + 1)
    return EpisodeData(q_all, g), grasp_frame


def demo_episodes(
    robot: Robot,
    *,
    offset_deg: float = 30.0,
    radius_m: float = 0.30,
    height_m: float = 0.15,
    labels: Sequence[str] = ("fine", "compensating", "fine", "compensating", "off-target"),
) -> tuple[list[EpisodeData], list[EpisodeTruth]]:
    """Grasp episodes at points around the arm's zero direction, ``radius_m`` out from the pan axis and
    ``height_m`` up (defaults 0.30 m and 0.15 m, inside the SO arms' reach).

    - fine: the task asks for the radial horizontal approach and the human used it;
    - compensating: the task asks for a horizontal approach ``offset_deg`` off radial (the
      arm cannot do it); the human reached the point with the radial approach instead;
    - off-target: the radial approach, but 40 mm beside the task point.
    """
    c = pan_axis_point(robot)
    p0, _ = robot.fk_position_axis(np.zeros(5))
    forward = math.atan2(p0[1] - c[1], p0[0] - c[0])  # where the arm points at q = 0
    episodes, truths = [], []
    for k, label in enumerate(labels):
        az = forward + math.radians(-35.0 + 17.5 * k)
        target = np.array(
            [c[0] + radius_m * math.cos(az), c[1] + radius_m * math.sin(az), height_m]
        )
        radial = radial_axis(robot, target)
        required = radial if label == "fine" else turn_about_z(radial, offset_deg)
        if label == "off-target":
            required = radial
            point = target + 0.04 * turn_about_z(radial, 90.0)
        else:
            point = target
        demo_axis = radial_axis(robot, point)
        q_grasp = solve_pose_global(robot, point, demo_axis)
        ep, gf = grasp_episode(robot, q_grasp)
        p_fk, a_fk = robot.fk_position_axis(q_grasp)
        episodes.append(ep)
        truths.append(
            EpisodeTruth(
                index=k,
                grasp_frame=gf,
                q_grasp=q_grasp,
                point_m=p_fk,
                axis=a_fk,
                target_m=target,
                required_axis=required,
                approach_error_deg=angle_deg(a_fk, required),
                label=label,
            )
        )
    return episodes, truths


def target_episodes(
    robot: Robot,
    target: np.ndarray,
    required_axis: np.ndarray,
    demos: Sequence[tuple[np.ndarray, np.ndarray | None, str]],
    *,
    n_approach: Sequence[int] | None = None,
    noise_deg: float = 0.0,
    seed: int = 0,
) -> tuple[list[EpisodeData], list[EpisodeTruth]]:
    """Episodes that all try one task (``target`` point, ``required_axis``).

    Each demo is ``(axis, offset_m, label)``: the approach axis the human used (None: the
    radial horizontal one at the grasp point), an offset of the grasp point from the target
    (None: on it) and the label the data is built to have. ``n_approach`` gives each episode's approach length (its grasp frame + 1);
    ``noise_deg`` adds Gaussian joint noise (the truth is measured on the noisy data).
    """
    rng = np.random.default_rng(seed)
    episodes, truths = [], []
    for k, (axis, offset, label) in enumerate(demos):
        point = np.asarray(target, float) + (0.0 if offset is None else np.asarray(offset, float))
        axis = radial_axis(robot, point) if axis is None else np.asarray(axis, float)
        axis = axis / np.linalg.norm(axis)
        q_grasp = solve_pose_global(robot, point, axis)
        n = 40 if n_approach is None else int(n_approach[k])
        ep, gf = grasp_episode(robot, q_grasp, n_approach=n)
        q = ep.q
        if noise_deg:
            q = np.clip(
                q + np.radians(noise_deg) * rng.standard_normal(q.shape), robot.lower, robot.upper
            )
            ep = EpisodeData(q, ep.gripper + 0.3 * rng.standard_normal(q.shape[0]))
        p_fk, a_fk = robot.fk_position_axis(q[gf])
        episodes.append(ep)
        truths.append(
            EpisodeTruth(
                index=k,
                grasp_frame=gf,
                q_grasp=q[gf],
                point_m=p_fk,
                axis=a_fk,
                target_m=np.asarray(target, float),
                required_axis=np.asarray(required_axis, float),
                approach_error_deg=angle_deg(a_fk, required_axis),
                label=label,
            )
        )
    return episodes, truths


def smooth_random_episodes(
    robot: Robot, n_episodes: int, n_frames: int, seed: int = 0
) -> list[EpisodeData]:
    """Fast bulk data (no IK): smooth joint trajectories inside the limits."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_frames)[:, None] / 30.0
    mid = (robot.lower + robot.upper) / 2
    amp = (robot.upper - robot.lower) / 2 * 0.8
    out = []
    for _ in range(n_episodes):
        w = rng.uniform(0.2, 1.5, 5)
        ph = rng.uniform(0, 2 * np.pi, 5)
        q = mid + amp * np.sin(w * t + ph)
        g = 50.0 + 40.0 * np.sin(0.7 * t[:, 0] + ph[0])
        out.append(EpisodeData(q, g))
    return out


# --------------------------------------------------------------------------- writing


def feature_names(robot: Robot, prefix: str = "") -> list[str]:
    names = [f"{prefix}{m}.pos" for m in motor_names(robot)]
    if robot.base_pose is not None:
        names += ["x.vel", "y.vel", "theta.vel"]
    return names


def servo_values(units: LeRobotUnits, values: np.ndarray) -> np.ndarray:
    """The arm columns (..., :5) as servos report them: whole encoder steps in ``units``'
    mode (degrees: ``(raw - mid) * 360 / 4095`` with the calibration's mid, or mid 2047
    without one)."""
    out = np.array(values, dtype=float)
    if units.calibration is None:
        out[..., :5] = np.round(out[..., :5] * units.max_res / 360.0) * 360.0 / units.max_res
        return out
    kw = {"max_res": units.max_res, "apply_drive_mode": units.apply_drive_mode}
    for j, name in enumerate(units.motors):
        cal = units.calibration[name]
        raw = np.round(value_to_raw(out[..., j], cal, units.mode, **kw))
        out[..., j] = raw_to_value(raw, cal, units.mode, **kw)
    return out


def _values(robot: Robot, units: LeRobotUnits, ep: EpisodeData, servo_steps: bool) -> np.ndarray:
    cols = [units.from_radians(ep.q), np.asarray(ep.gripper, float)[:, None]]
    if robot.base_pose is not None:
        base = (
            np.zeros((ep.q.shape[0], 3))
            if ep.base_velocity is None
            else np.array(ep.base_velocity, float)
        )
        base[:, 2] = np.degrees(base[:, 2])  # LeRobot records theta.vel in deg/s
        cols.append(base)
    out = np.concatenate(cols, axis=1)
    return servo_values(units, out) if servo_steps else out


def _vector_column(values: np.ndarray):
    import pyarrow as pa

    flat = pa.array(np.ascontiguousarray(values, dtype=np.float32).ravel())
    return pa.FixedSizeListArray.from_arrays(flat, values.shape[1])


def _stats(values: np.ndarray) -> dict:
    return {
        "min": values.min(axis=0).tolist(),
        "max": values.max(axis=0).tolist(),
        "mean": values.mean(axis=0).tolist(),
        "std": values.std(axis=0).tolist(),
        "count": [int(values.shape[0])],
    }


def write_dataset(
    root: Path,
    robot: Robot,
    episodes: Sequence[EpisodeData],
    *,
    units: LeRobotUnits | None = None,
    fps: int = 30,
    frames_per_file: int = 1_000_000,
    action_lead: int = 1,
    with_action: bool = True,
    task: str = "pick up the part",
    names: Sequence[str] | None = None,
    robot_type: str | None = None,
    layout: str = "v3.0",
    servo_steps: bool = False,
) -> Path:
    """Write ``episodes`` as a LeRobot dataset folder at ``root``.

    The values are written in LeRobot units (``units``, default degrees for the robot).
    ``action`` is the state ``action_lead`` frames later (what the leader commanded).
    In v3.0 a new data file starts at the first episode boundary after ``frames_per_file``
    frames; v2.1 has a file per episode. ``names`` overrides the feature names written
    into info.json, ``robot_type`` the robot type (default: lerobot 0.4.4's for v3.0,
    0.3.x's for v2.1).
    """
    units = units or LeRobotUnits.for_robot(robot, "degrees")
    states = [_values(robot, units, ep, servo_steps) for ep in episodes]
    if robot_type is None:
        robot_type = (ROBOT_TYPES if layout.startswith("v3") else ROBOT_TYPES_03).get(
            robot.name, robot.name
        )
    return _write(
        Path(root),
        states,
        list(names) if names is not None else feature_names(robot),
        fps=fps,
        frames_per_file=frames_per_file,
        action_lead=action_lead,
        with_action=with_action,
        task=task,
        robot_type=robot_type,
        layout=layout,
    )


def write_bimanual_dataset(
    root: Path,
    robot: Robot,
    left: Sequence[EpisodeData],
    right: Sequence[EpisodeData],
    *,
    units: LeRobotUnits | None = None,
    robot_type: str = "bi_so_follower",
    layout: str = "v3.0",
    **kw,
) -> Path:
    """A bimanual SO follower's dataset: ``left_...`` then ``right_...`` entries, each arm
    recording its own episodes (``left[i]`` and ``right[i]`` have the same length)."""
    units = units or LeRobotUnits.for_robot(robot, "degrees")
    states = []
    for a, b in zip(left, right, strict=True):
        states.append(
            np.concatenate([_values(robot, units, a, False), _values(robot, units, b, False)], 1)
        )
    names = feature_names(robot, "left_") + feature_names(robot, "right_")
    return _write(Path(root), states, names, robot_type=robot_type, layout=layout, **kw)


def _write(
    root: Path,
    states: list[np.ndarray],
    names: list[str],
    *,
    fps: int = 30,
    frames_per_file: int = 1_000_000,
    action_lead: int = 1,
    with_action: bool = True,
    task: str = "pick up the part",
    robot_type: str | None,
    layout: str,
) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq

    if layout not in ("v3.0", "v2.1"):
        raise ValueError(f"layout is v3.0 or v2.1, got {layout!r}")
    v2 = layout == "v2.1"
    (root / "meta" / "episodes" / "chunk-000").mkdir(parents=True, exist_ok=True)
    width = len(names)
    files: list[list] = [[]]
    in_file = 0
    index = 0
    ep_rows = []
    all_state, all_action = [], []
    for e, state in enumerate(states):
        if state.shape[1] != width:
            raise ValueError(f"{width} names but {state.shape[1]} values per frame")
        n = state.shape[0]
        lead = np.minimum(np.arange(n) + action_lead, n - 1)
        action = state[lead]
        if in_file >= frames_per_file or (v2 and e > 0):
            files.append([])
            in_file = 0
        columns = {
            "observation.state": _vector_column(state),
            "timestamp": pa.array((np.arange(n) / fps).astype(np.float32)),
            "frame_index": pa.array(np.arange(n, dtype=np.int64)),
            "episode_index": pa.array(np.full(n, e, dtype=np.int64)),
            "index": pa.array(np.arange(index, index + n, dtype=np.int64)),
            "task_index": pa.array(np.zeros(n, dtype=np.int64)),
        }
        if with_action:
            columns = {"action": _vector_column(action), **columns}
        files[-1].append(pa.table(columns))
        ep_rows.append(
            {
                "episode_index": e,
                "tasks": [task],
                "length": n,
                "data/chunk_index": (len(files) - 1) // 1000,
                "data/file_index": (len(files) - 1) % 1000,
                "dataset_from_index": index,
                "dataset_to_index": index + n,
            }
        )
        all_state.append(state)
        all_action.append(action)
        in_file += n
        index += n

    for i, tables in enumerate(files):
        if v2:
            path = root / "data" / f"chunk-{i // 1000:03d}" / f"episode_{i:06d}.parquet"
        else:
            path = root / "data" / f"chunk-{i // 1000:03d}" / f"file-{i % 1000:03d}.parquet"
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(pa.concat_tables(tables), path)

    vector = {"dtype": "float32", "shape": [width], "names": names}
    features = {}
    if with_action:
        features["action"] = dict(vector)
    features["observation.state"] = dict(vector)
    for key, dtype in (
        ("timestamp", "float32"),
        ("frame_index", "int64"),
        ("episode_index", "int64"),
        ("index", "int64"),
        ("task_index", "int64"),
    ):
        features[key] = {"dtype": dtype, "shape": [1], "names": None}
    n_eps = len(states)
    if v2:
        info = {
            "codebase_version": "v2.1",
            "robot_type": robot_type,
            "total_episodes": n_eps,
            "total_frames": index,
            "total_tasks": 1,
            "total_videos": 0,
            "total_chunks": (n_eps - 1) // 1000 + 1,
            "chunks_size": 1000,
            "fps": fps,
            "splits": {"train": f"0:{n_eps}"},
            "data_path": "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet",
            "video_path": None,
            "features": features,
        }
        (root / "meta" / "episodes" / "chunk-000").rmdir()  # v2.1 has no meta/episodes/
        (root / "meta" / "episodes").rmdir()
        lines = [
            json.dumps({k: r[k] for k in ("episode_index", "tasks", "length")}) for r in ep_rows
        ]
        (root / "meta" / "episodes.jsonl").write_text("\n".join(lines) + "\n")
        stats_lines = []
        for e, (st, ac) in enumerate(zip(all_state, all_action, strict=True)):
            stats = {"observation.state": _stats(st)}
            if with_action:
                stats["action"] = _stats(ac)
            stats_lines.append(json.dumps({"episode_index": e, "stats": stats}))
        (root / "meta" / "episodes_stats.jsonl").write_text("\n".join(stats_lines) + "\n")
        (root / "meta" / "tasks.jsonl").write_text(
            json.dumps({"task_index": 0, "task": task}) + "\n"
        )
    else:
        pq.write_table(
            pa.Table.from_pylist(ep_rows),
            root / "meta" / "episodes" / "chunk-000" / "file-000.parquet",
        )
        pq.write_table(
            pa.table(
                {"task_index": pa.array([0], pa.int64()), "__index_level_0__": pa.array([task])}
            ),
            root / "meta" / "tasks.parquet",
        )
        info = {
            "codebase_version": "v3.0",
            "robot_type": robot_type,
            "total_episodes": n_eps,
            "total_frames": index,
            "total_tasks": 1,
            "chunks_size": 1000,
            "data_files_size_in_mb": 100,
            "video_files_size_in_mb": 200,
            "fps": fps,
            "splits": {"train": f"0:{n_eps}"},
            "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
            "video_path": None,
            "features": features,
        }
        stats = {"observation.state": _stats(np.concatenate(all_state))}
        if with_action:
            stats["action"] = _stats(np.concatenate(all_action))
        (root / "meta" / "stats.json").write_text(json.dumps(stats, indent=4))
    (root / "meta" / "info.json").write_text(json.dumps(info, indent=4))
    return root
