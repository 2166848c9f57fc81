"""Demonstration diagnosis: which approach the human really used, against what the task needs.

For every episode of a recorded dataset the tool pose of every frame comes from batched FK
(:func:`planner.lerobot.tool_track`). The grasp (contact) moment is the start of the
gripper's largest closing that follows the approach; when the gripper never closes, the
frame where the tool point comes nearest the task point. At that frame:

- the demonstrated approach is the tool axis (tool z, the direction the gripper travels
  into the part);
- its error is its angle to the task's approach set, the position error the tool point's
  distance from the task point;
- the best the arm could have done is the exact-position optimum at the task point
  as ``planner ik --exact-position`` gives it (:func:`planner.ik.exact_position_answers`),
  with its certified lower bound, computed once.

Verdicts per episode:

- ``fine``: within both tolerances;
- ``compensating``: at the task point, but the approach is off by more than the tolerance
  and the certified bound says no demonstration can do better than the tolerance: the
  demonstration is consistent and more data will not help (change the setup);
- ``off-target``: the tool point misses the task point, or the approach misses a task the
  arm could do (a better demonstration would help).

A mobile base (LeKiwi) that drives during an episode is followed: its recorded
``observation.state`` velocities (``x.vel``, ``y.vel`` [m/s], ``theta.vel``, read in
rad/s; LeRobot's body frame, x forward, y left, turning counter-clockwise) are integrated
over the episode's timestamps from the task's base pose at its first frame
(:func:`integrate_base`: each frame's velocity held until the next frame, as LeRobot's
driver holds a command and as ``planner trajectory`` writes them, and integrated exactly,
the SE(2) exponential). Every frame's tool pose is then judged with the base where it is,
in the task's base frame (the arm's base frame with the base at the task's pose), and the
best approach and its certified bound are those with the base where it stood at the
grasp. :class:`BaseTravel` says how far it drove. A robot without a mobile base, or a
dataset without those columns, is judged with the base at the task's pose.

:func:`frozen_state` finds an ``observation.state`` whose arm joints hold one pose in every
frame of an episode while its ``action`` moves them (the state was not recorded, or the
follower did not follow): its verdicts would be of that pose, not of the demonstration.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from planner.approach import ApproachSet, ExactApproach
from planner.errors import InputError
from planner.ik import exact_position_answers
from planner.lerobot.batch_fk import tool_track
from planner.lerobot.dataset import Dataset, Episode
from planner.model import JOINT_ROLES, Robot, UnitsWarning
from planner.problem.poses import planar_pose
from planner.settings import DemoVerdict

__all__ = [
    "VERDICTS",
    "GraspMoment",
    "BaseTravel",
    "EpisodeDiagnosis",
    "DatasetDiagnosis",
    "FrozenState",
    "detect_grasp",
    "integrate_base",
    "start_frame_transforms",
    "diagnose_episode",
    "diagnose_dataset",
    "frozen_state",
    "plot_diagnosis",
]

VERDICTS = DemoVerdict.words()
MIN_CLOSING = 10.0
"""Smallest gripper closing [LeRobot 0..100 units] that counts as a grasp."""
_GAP = 2  # frames of a pause that still belong to one closing
STILL_M = 1e-6
"""[m] A base at the grasp within this of its start (and :data:`STILL_RAD` of its yaw)
stood still: the task's own best approach applies."""
STILL_RAD = 1e-6
TIMESTAMP_STEP_RATIO = 1.5
"""How far (a factor either way) an episode's median timestamp step may be from 1 / fps
when a base's drive is integrated over the timestamps (the reader warns beyond the same
factor): with the timestamps wrong the base would drive that many times too far or too
short, so either they or the fps are wrong and it is an error."""
FROZEN_ACTION_DEG = 1.0
"""[deg] How far ``action`` must move an arm joint in an episode whose ``observation.state``
holds one pose for the state to count as not recorded (a still leader arm's noise is a
fraction of a degree)."""


@dataclass(frozen=True)
class GraspMoment:
    """Where in an episode the grasp (contact) happens.

    Attributes:
        index: row of the frame in the episode (0-based).
        method: ``"gripper"`` (start of the gripper's closing) or ``"nearest"`` (the
            frame nearest the task point: no closing found).
        closing: how far the gripper closed from there [0..100 units] (0 for nearest).
    """

    index: int
    method: str
    closing: float = 0.0


def _runs(mask: np.ndarray, gap: int) -> list[tuple[int, int]]:
    """(first, last) index of each run of True, runs separated by <= gap False merged."""
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(idx) > gap + 1)
    starts = np.concatenate([[idx[0]], idx[breaks + 1]])
    ends = np.concatenate([idx[breaks], [idx[-1]]])
    return [(int(a), int(b)) for a, b in zip(starts, ends, strict=True)]


def _onset(g: np.ndarray, a: int, drop: float) -> int:
    """The last frame of a closing run that is still at the open level: within 5 % of the
    drop (or three times the frame-to-frame noise) of where the run started, so that
    noise merged into the start of the run does not move the grasp earlier."""
    dg = np.diff(g)
    sigma = 1.4826 * float(np.median(np.abs(dg - np.median(dg)))) / math.sqrt(2.0)
    tol = max(0.05 * drop, 3.0 * sigma)
    i = a
    while i + 1 < g.shape[0] and g[i + 1] >= g[a] - tol:
        i += 1
    return i


def detect_grasp(
    positions: np.ndarray,
    target: np.ndarray,
    gripper: np.ndarray | None = None,
    *,
    closes: str = "down",
    min_closing: float = MIN_CLOSING,
) -> GraspMoment:
    """The grasp frame of one episode.

    The gripper's closings are the runs of frames where it moves toward closed by more than
    1 % of its travel in the episode (pauses of up to two frames included). Those closing
    by at least ``max(min_closing, half the largest closing)`` are grasp candidates; the
    grasp is the start of the candidate whose tool point is nearest the target: its last
    frame still within 5 % of the closing (or 3 sigma of the noise) of the open value.

    Args:
        positions: (N, 3) tool points [m].
        target: (3,) task point [m].
        gripper: (N,) gripper values (LeRobot 0..100), or None.
        closes: ``"down"`` when closing lowers the value (LeRobot's SO and Koch grippers),
            ``"up"`` otherwise.
        min_closing: smallest closing that counts as a grasp [0..100 units].
    """
    p = np.asarray(positions, dtype=float)
    d = np.linalg.norm(p - np.asarray(target, dtype=float), axis=1)
    if closes not in ("down", "up"):
        raise InputError(f"gripper closes 'down' or 'up', got {closes!r}")
    if gripper is not None and p.shape[0] >= 2:
        g = np.asarray(gripper, dtype=float) * (1.0 if closes == "down" else -1.0)
        span = float(g.max() - g.min())
        if span >= min_closing:
            runs = _runs(np.diff(g) < -0.01 * span, _GAP)
            drops = [float(g[a] - g[b + 1]) for a, b in runs]
            if drops:
                need = max(min_closing, 0.5 * max(drops))
                candidates = [
                    (a, drop) for (a, _), drop in zip(runs, drops, strict=True) if drop >= need
                ]
                if candidates:
                    a, drop = min(candidates, key=lambda c: d[c[0]])
                    return GraspMoment(_onset(g, a, drop), "gripper", drop)
    return GraspMoment(int(np.argmin(d)), "nearest")


def integrate_base(velocity: np.ndarray, timestamp: np.ndarray) -> np.ndarray:
    """The poses of a mobile base over an episode, from its body-frame velocities.

    Frame k's velocity (vx, vy [m/s], omega [rad/s], in the base's own frame: x forward,
    y left, omega counter-clockwise) is held from frame k's timestamp to frame k + 1's, as
    LeRobot's LeKiwi driver holds a command for its frame (and as ``planner trajectory``
    writes the drive); each such piece is integrated exactly (the SE(2) exponential: a
    straight line or a circular arc), so the world pose follows
    ``x += (vx cos th - vy sin th) dt``, ``y += (vx sin th + vy cos th) dt``,
    ``th += omega dt`` in the limit of short frames. The last frame's velocity moves
    nothing.

    Args:
        velocity: (N, 3) vx, vy [m/s], omega [rad/s].
        timestamp: (N,) [s], growing.

    Returns:
        (N, 3) x, y [m], yaw [rad] of the base at every frame in its own frame at the
        first frame (the first row is zeros).
    """
    v = np.asarray(velocity, dtype=float)
    t = np.asarray(timestamp, dtype=float)
    if v.ndim != 2 or v.shape[1] != 3 or t.shape != (v.shape[0],):
        raise InputError(
            f"base velocities must be (N, 3) with N timestamps, got {v.shape} and {t.shape}"
        )
    out = np.zeros((v.shape[0], 3))
    if v.shape[0] < 2:
        return out
    dt = np.diff(t)
    vx, vy, phi = v[:-1, 0], v[:-1, 1], v[:-1, 2] * dt
    s = np.sinc(phi / np.pi) * dt  # sin(phi) / omega
    c = 0.5 * phi * np.sinc(phi / (2.0 * np.pi)) ** 2 * dt  # (1 - cos(phi)) / omega
    dxb, dyb = vx * s - vy * c, vx * c + vy * s  # the piece in the base frame at its start
    th = np.concatenate([[0.0], np.cumsum(phi)])
    ct, st = np.cos(th[:-1]), np.sin(th[:-1])
    out[1:, 0] = np.cumsum(ct * dxb - st * dyb)
    out[1:, 1] = np.cumsum(st * dxb + ct * dyb)
    out[:, 2] = th
    return out


def _mount(robot: Robot) -> np.ndarray:
    """(4, 4) the arm's base frame in the mobile base's own frame (the base centre on the
    floor, x forward)."""
    x, y, yaw = robot.base_pose  # type: ignore[misc]
    return np.linalg.inv(planar_pose(x, y, 0.0, yaw)) @ robot.T_world_base


def _to_start(
    mount: np.ndarray, poses: np.ndarray, positions: np.ndarray, axes: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Tool points and axes in the arm base frame of each frame, with the base at
    ``poses`` (N, 3) relative to its start, into the arm base frame at the start."""
    Rm, tm = mount[:3, :3], mount[:3, 3]
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])

    def turn(v: np.ndarray) -> np.ndarray:  # about the base's vertical, frame by frame
        return np.column_stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1], v[:, 2]])

    q = turn(positions @ Rm.T + tm)
    q[:, :2] += poses[:, :2]
    return (q - tm) @ Rm, turn(axes @ Rm.T) @ Rm


def start_frame_transforms(robot: Robot, poses: np.ndarray) -> np.ndarray:
    """(N, 4, 4) the arm base frame of each frame, with the mobile base at ``poses`` (N, 3:
    x, y [m], yaw [rad] relative to its start, :func:`integrate_base`), in the arm base
    frame at the start: what turns a frame's tool point, or its arm, into the frame the
    task is judged in.

    Raises:
        InputError: a robot without a mobile base.
    """
    if robot.base_pose is None:
        raise InputError(f"robot {robot.name!r} has no mobile base")
    mount = _mount(robot)
    inv = np.linalg.inv(mount)
    P = np.asarray(poses, dtype=float).reshape(-1, 3)
    out = np.empty((len(P), 4, 4))
    for k, (x, y, yaw) in enumerate(P):
        out[k] = inv @ planar_pose(float(x), float(y), 0.0, float(yaw)) @ mount
    return out


def _from_start(
    mount: np.ndarray, pose: np.ndarray, point: np.ndarray, approach: ApproachSet
) -> tuple[np.ndarray, ApproachSet]:
    """The task point and approach set (in the arm base frame at the start) in the arm
    base frame with the base at ``pose`` (3,) relative to its start."""
    D = planar_pose(float(pose[0]), float(pose[1]), 0.0, float(pose[2]))
    M = np.linalg.inv(mount) @ D @ mount  # arm frame there -> arm frame at the start
    Mi = np.linalg.inv(M)
    return Mi[:3, :3] @ point + Mi[:3, 3], approach.rotated(Mi[:3, :3])


@dataclass(frozen=True)
class BaseTravel:
    """How a mobile base drove in one episode (integrated from its recorded velocities,
    :func:`integrate_base`).

    Attributes:
        travel_m: the length of the base centre's path over the episode [m].
        turn_deg: how far it turned over the episode, both ways counted [deg].
        at_grasp: (x [m], y [m], yaw [rad]) the base pose at the grasp in the task
            file's world frame (it starts at the task's pose).
        moved_m: how far the base centre was at the grasp from where it started [m].
        exact_error_deg: the best approach error at the task point with the base where it
            stood at the grasp (inf where the arm cannot reach it from there).
        lower_bound_deg: its certified lower bound.
        moved: whether the base stood elsewhere at the grasp than at the start (beyond
            :data:`STILL_M` or :data:`STILL_RAD`): the verdict then uses those two figures
            instead of the task's own.
    """

    travel_m: float
    turn_deg: float
    at_grasp: tuple[float, float, float]
    moved_m: float
    exact_error_deg: float
    lower_bound_deg: float
    moved: bool = False

    def to_dict(self) -> dict:
        x, y, yaw = self.at_grasp
        return {
            "travel_m": round(self.travel_m, 6),
            "turn_deg": round(self.turn_deg, 4),
            "at_grasp": {
                "x_m": round(x, 6),
                "y_m": round(y, 6),
                "yaw_deg": round(math.degrees(math.remainder(yaw, 2.0 * math.pi)), 4),
            },
            "moved_mm": round(1000.0 * self.moved_m, 3),
            "exact_error_deg": _json_float(self.exact_error_deg),
            "lower_bound_deg": _json_float(self.lower_bound_deg),
        }


@dataclass(frozen=True)
class EpisodeDiagnosis:
    """One episode against the task.

    Attributes:
        episode: its ``episode_index``.
        n_frames: frames in the episode.
        grasp_frame: ``frame_index`` of the grasp moment.
        grasp_time_s: its timestamp [s].
        detection: ``"gripper"`` or ``"nearest"`` (see :class:`GraspMoment`).
        tool_point_m: (3,) tool point at the grasp [m], in the task's base frame (for a
            base that drives: with the base at the task's pose, where the episode starts).
        approach_axis: (3,) tool axis at the grasp (the demonstrated approach), the same
            frame.
        position_error_mm: distance from the task point [mm].
        approach_error_deg: angle from the task's approach set [deg].
        verdict: one of :data:`VERDICTS`.
        reason: why, in a sentence.
        base: how the mobile base drove (a dataset with a base's velocities, a robot with
            a mobile base), else None.
    """

    episode: int
    n_frames: int
    grasp_frame: int
    grasp_time_s: float
    detection: str
    tool_point_m: np.ndarray = field(repr=False)
    approach_axis: np.ndarray = field(repr=False)
    position_error_mm: float
    approach_error_deg: float
    verdict: str
    reason: str
    base: BaseTravel | None = None

    def to_dict(self) -> dict:
        out = {
            "episode": self.episode,
            "n_frames": self.n_frames,
            "grasp_frame": self.grasp_frame,
            "grasp_time_ms": round(1000.0 * self.grasp_time_s, 3),
            "detection": self.detection,
            "tool_point_m": [round(float(v), 6) for v in self.tool_point_m],
            "approach_axis": [round(float(v), 6) for v in self.approach_axis],
            "position_error_mm": round(self.position_error_mm, 3),
            "approach_error_deg": round(self.approach_error_deg, 3),
            "verdict": self.verdict,
            "reason": self.reason,
        }
        if self.base is not None:
            out["base"] = self.base.to_dict()
        return out


def _deg(rad: float) -> float:
    return math.degrees(rad) if math.isfinite(rad) else math.inf


def diagnose_episode(
    episode: Episode,
    positions: np.ndarray,
    axes: np.ndarray,
    point: np.ndarray,
    approach: ApproachSet,
    tolerance_deg: float,
    tolerance_mm: float,
    exact: ExactApproach,
    *,
    closes: str = "down",
    moment: GraspMoment | None = None,
    base: BaseTravel | None = None,
) -> EpisodeDiagnosis:
    """Diagnose one episode from its tool track (``positions``, ``axes``: (N, 3), in the
    frame of ``point``).

    Args:
        exact: the exact-position optimum at the task point, with the base where it stood
            at the grasp.
        moment: the grasp moment, if already found (default: :func:`detect_grasp`).
        base: how a mobile base drove in the episode (reported, and named in the reason).
    """
    p_star = np.asarray(point, dtype=float)
    if moment is None:
        moment = detect_grasp(positions, p_star, episode.state.gripper, closes=closes)
    i = moment.index
    pos, axis = np.array(positions[i]), np.array(axes[i])
    pos_mm = float(np.linalg.norm(pos - p_star)) * 1000.0
    err_deg = math.degrees(float(approach.distance(axis)))
    bound_deg = _deg(exact.lower_bound_rad)
    there = " with the base where it stood then" if base is not None and base.moved else ""
    if pos_mm > tolerance_mm:
        verdict = DemoVerdict.OFF_TARGET
        reason = f"the grasp is {pos_mm:.1f} mm from the task point (tolerance {tolerance_mm:g} mm)"
    elif err_deg <= tolerance_deg:
        verdict = DemoVerdict.FINE
        reason = "meets the task's approach and position"
    elif bound_deg > tolerance_deg:
        verdict = DemoVerdict.COMPENSATING
        reason = (
            f"approach {err_deg:.1f} deg off, and no approach at this point gets within "
            f"{bound_deg:.1f} deg{there} (certified): the setup has to change, not the data"
        )
    else:
        verdict = DemoVerdict.OFF_TARGET
        reason = (
            f"approach {err_deg:.1f} deg off where the arm can reach "
            f"{_deg(exact.error_rad):.1f} deg{there}: a better demonstration would meet the task"
        )
    return EpisodeDiagnosis(
        episode=episode.index,
        n_frames=episode.n_frames,
        grasp_frame=int(episode.frame_index[i]),
        grasp_time_s=float(episode.timestamp[i]),
        detection=moment.method,
        tool_point_m=pos,
        approach_axis=axis,
        position_error_mm=pos_mm,
        approach_error_deg=err_deg,
        verdict=verdict,
        reason=reason,
        base=base,
    )


@dataclass(frozen=True)
class DatasetDiagnosis:
    """Every episode against one task target, and the summary.

    Attributes:
        point_m: (3,) the task point [m], base frame.
        approach: the task's approach set.
        tolerance_deg, tolerance_mm: the task's tolerances.
        reachable: whether the arm can put the tool point exactly on the task point.
        best_error_deg: the best approach error there (exact IK; inf when unreachable).
        certified_bound_deg: the certified lower bound on it.
        best_q: (5,) [rad] the configuration attaining it, or None.
        episodes: one diagnosis per episode, by episode index.
    """

    point_m: np.ndarray = field(repr=False)
    approach: ApproachSet = field(repr=False)
    tolerance_deg: float
    tolerance_mm: float
    reachable: bool
    best_error_deg: float
    certified_bound_deg: float
    best_q: np.ndarray | None = field(repr=False)
    episodes: tuple[EpisodeDiagnosis, ...] = field(repr=False)

    @property
    def counts(self) -> dict[str, int]:
        return {v: sum(e.verdict == v for e in self.episodes) for v in VERDICTS}

    @property
    def summary(self) -> str:
        """One sentence on the whole dataset."""
        n = len(self.episodes)
        c = self.counts
        if n == 0:
            return "no episodes"
        if c["compensating"] and c["compensating"] >= max(c["fine"], 1):
            return (
                f"{c['compensating']} of {n} episodes compensate: the task asks for an approach "
                f"the arm cannot make at this point (best {self.best_error_deg:.1f} deg, "
                f"certified >= {self.certified_bound_deg:.1f} deg, tolerance "
                f"{self.tolerance_deg:g} deg); more demonstrations will not help: turn the "
                "part, use a turntable or move the base"
            )
        if c["fine"] == n:
            return f"all {n} episodes meet the task"
        return (
            f"{c['fine']} of {n} episodes meet the task, {c['compensating']} compensate, "
            f"{c['off-target']} miss it"
        )

    def to_dict(self, joint_names: Sequence[str] | None = None) -> dict:
        """JSON-ready; ``exact_q_deg`` keyed by ``joint_names`` (LeRobot's motor names;
        default ``shoulder_pan`` ... ``wrist_roll``)."""
        errors = [e.approach_error_deg for e in self.episodes]
        names = tuple(joint_names) if joint_names is not None else JOINT_ROLES
        return {
            "target_point_m": [round(float(v), 6) for v in self.point_m],
            "approach_kind": self.approach.kind,
            "approach_axis": [round(float(v), 6) for v in self.approach.axis],
            "tolerance_deg": self.tolerance_deg,
            "tolerance_mm": self.tolerance_mm,
            "reachable": self.reachable,
            "exact_error_deg": _json_float(self.best_error_deg),
            "lower_bound_deg": _json_float(self.certified_bound_deg),
            "exact_q_deg": None
            if self.best_q is None
            else {n: round(math.degrees(v), 4) for n, v in zip(names, self.best_q, strict=True)},
            "episodes": [e.to_dict() for e in self.episodes],
            "summary": {
                "episodes": len(self.episodes),
                **{v.replace("-", "_"): n for v, n in self.counts.items()},
                "approach_error_deg_median": _json_float(float(np.median(errors)))
                if errors
                else None,
                "approach_error_deg_max": _json_float(max(errors)) if errors else None,
                "text": self.summary,
            },
        }


def _json_float(v: float) -> float | None:
    return round(float(v), 4) if math.isfinite(v) else None


def _check_steps(dataset: Dataset, episode: Episode) -> None:
    """A one-line error when an episode whose base drives has timestamps that do not step
    at about 1 / fps (:data:`TIMESTAMP_STEP_RATIO`): its drive is integrated over them, and
    one of the two is wrong."""
    if episode.n_frames < 2:
        return
    fps = float(dataset.info.fps)
    step = float(np.median(np.diff(np.asarray(episode.timestamp, dtype=float))))
    ratio = step * fps
    if not (1.0 / TIMESTAMP_STEP_RATIO <= ratio <= TIMESTAMP_STEP_RATIO):
        raise InputError(
            f"{dataset.info.root}: episode {episode.index}'s timestamps step {step:.4g} s a "
            f"frame (median) where info.json's fps {fps:g} gives {1.0 / fps:.4g} s, and its "
            f"base's drive is integrated over them ({ratio:.3g} times as far as at that fps): "
            "fix the timestamp column (LeRobot writes frame_index / fps) or the fps"
        )


def diagnose_dataset(
    robot: Robot,
    dataset: Dataset,
    point: Sequence[float] | np.ndarray,
    approach: ApproachSet,
    tolerance_deg: float,
    tolerance_mm: float,
    *,
    exact: ExactApproach | None = None,
    closes: str = "down",
    workers: int | None = None,
) -> DatasetDiagnosis:
    """Diagnose every episode of ``dataset`` against one target.

    Args:
        robot: the arm the dataset was recorded with (its base frame is the task's).
        dataset: from :func:`planner.lerobot.read_dataset`; a mobile base's recorded
            velocities are followed (see the module docstring).
        point: (3,) task point [m], base frame (with a mobile base at the task's pose).
        approach: the task's approach set.
        tolerance_deg, tolerance_mm: the task's tolerances (> 0).
        exact: the exact-position optimum at ``point``, if already computed.
        closes: the gripper's closing direction (see :func:`detect_grasp`).
        workers: FK threads (default: every core).
    """
    tol_deg, tol_mm = float(tolerance_deg), float(tolerance_mm)
    if not (math.isfinite(tol_deg) and tol_deg > 0 and math.isfinite(tol_mm) and tol_mm > 0):
        raise InputError(
            f"tolerances must be finite and > 0, got {tolerance_deg!r} deg and {tolerance_mm!r} mm"
        )
    p = np.asarray(point, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError(f"target point must be three finite numbers, got {point!r}")
    ex = exact if exact is not None else exact_position_answers(robot, p[None], approach)[0]
    positions, axes = tool_track(robot, dataset.q, workers=workers)
    mount = _mount(robot) if robot.base_pose is not None else None
    ignored = []  # episodes whose base drives, for a robot without a mobile base
    tracks = []  # per episode: positions, axes, grasp moment, base travel and pose there
    for ep, a, b in zip(dataset.episodes, dataset.starts[:-1], dataset.starts[1:], strict=True):
        sl = slice(int(a), int(b))
        pos, ax = positions[sl], axes[sl]
        v = ep.state.base_velocity
        drives = v is not None and bool(np.any(v[:-1] != 0.0))
        if drives and mount is None:
            ignored.append(ep.index)
        travel = rel = None
        if v is not None and mount is not None:
            if drives:
                _check_steps(dataset, ep)
            poses = integrate_base(v, ep.timestamp)
            if drives:
                pos, ax = _to_start(mount, poses, pos, ax)
            moment = detect_grasp(pos, p, ep.state.gripper, closes=closes)
            rel = poses[moment.index]
            dt = np.diff(np.asarray(ep.timestamp, dtype=float))
            travel = (
                float(np.sum(np.hypot(v[:-1, 0], v[:-1, 1]) * dt)),
                math.degrees(float(np.sum(np.abs(v[:-1, 2]) * dt))),
            )
        else:
            moment = detect_grasp(pos, p, ep.state.gripper, closes=closes)
        tracks.append((ep, pos, ax, moment, travel, rel))
    if ignored:
        warnings.warn(
            UnitsWarning(
                f"{dataset.info.root}: observation.state's x.vel, y.vel, theta.vel drive a base "
                f"in {len(ignored)} episodes (the first {ignored[0]}), but robot "
                f"{robot.name!r} has no mobile base: they are judged as if it stood still"
            ),
            stacklevel=2,
        )
    moved = [
        k
        for k, t in enumerate(tracks)
        if t[5] is not None and (math.hypot(t[5][0], t[5][1]) > STILL_M or abs(t[5][2]) > STILL_RAD)
    ]
    moved_set = set(moved)
    exacts = [ex] * len(tracks)
    if moved:  # the best approach with the base where it stood at each grasp
        there = [_from_start(mount, tracks[k][5], p, approach) for k in moved]  # type: ignore[arg-type]
        answers = exact_position_answers(
            robot, np.array([t[0] for t in there]), [t[1] for t in there]
        )
        for k, answer in zip(moved, answers, strict=True):
            exacts[k] = answer
    out = []
    for k, (ep, pos, ax, moment, travel, rel) in enumerate(tracks):
        base = None
        if travel is not None:
            x0, y0, yaw0 = robot.base_pose  # type: ignore[misc]
            c0, s0 = math.cos(yaw0), math.sin(yaw0)
            base = BaseTravel(
                travel_m=travel[0],
                turn_deg=travel[1],
                at_grasp=(
                    x0 + c0 * float(rel[0]) - s0 * float(rel[1]),
                    y0 + s0 * float(rel[0]) + c0 * float(rel[1]),
                    yaw0 + float(rel[2]),
                ),
                moved_m=math.hypot(float(rel[0]), float(rel[1])),
                exact_error_deg=_deg(exacts[k].error_rad),
                lower_bound_deg=_deg(exacts[k].lower_bound_rad),
                moved=k in moved_set,
            )
        out.append(
            diagnose_episode(
                ep,
                pos,
                ax,
                p,
                approach,
                tol_deg,
                tol_mm,
                exacts[k],
                closes=closes,
                moment=moment,
                base=base,
            )
        )
    return DatasetDiagnosis(
        point_m=p,
        approach=approach,
        tolerance_deg=tol_deg,
        tolerance_mm=tol_mm,
        reachable=bool(ex.reachable),
        best_error_deg=_deg(ex.error_rad),
        certified_bound_deg=_deg(ex.lower_bound_rad),
        best_q=None if ex.q is None else np.array(ex.q),
        episodes=tuple(out),
    )


@dataclass(frozen=True)
class FrozenState:
    """Episodes whose ``observation.state`` arm joints hold one pose in every frame while
    their ``action`` moves them by more than :data:`FROZEN_ACTION_DEG`.

    Attributes:
        episodes: their ``episode_index``.
        every_episode: True when every episode read holds one pose in its state (whether or
            not its action moves): the state moves in none of them.
        all_zero: True when every episode whose state holds one pose holds 0 (every arm
            value, in the dataset's units).
        action_deg: the largest travel of an arm joint in their action [deg].
        joint: the index (chain order) of that joint.
        where: the episode of that travel.
    """

    episodes: tuple[int, ...]
    every_episode: bool
    all_zero: bool
    action_deg: float
    joint: int
    where: int


def frozen_state(dataset: Dataset) -> FrozenState | None:
    """The episodes whose recorded state does not move while their action does (see
    :class:`FrozenState`), or None. An episode still in both (a recording at rest) is not
    one of them, nor one without ``action``."""
    frozen, every, zero = [], True, True
    best, joint, where = 0.0, 0, -1
    for ep in dataset.episodes:
        q = np.asarray(ep.state.q)
        still = q.shape[0] > 0 and bool(np.all(q == q[:1]))
        every = every and still
        if not still:
            continue
        zero = zero and bool(np.allclose(dataset.units.from_radians(q[:1]), 0.0, atol=1e-6))
        if ep.action is None or q.shape[0] < 2:
            continue
        span = np.ptp(np.asarray(ep.action.q), axis=0)
        j = int(np.argmax(span))
        deg = math.degrees(float(span[j]))
        if deg <= FROZEN_ACTION_DEG:
            continue
        frozen.append(ep.index)
        if deg > best:
            best, joint, where = deg, j, ep.index
    if not frozen:
        return None
    return FrozenState(tuple(frozen), every, zero, best, joint, where)


def plot_diagnosis(path, diagnosis: DatasetDiagnosis, title: str = "") -> None:
    """Approach error per episode against the tolerance and the certified limit (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from planner.io.plots import save_figure

    d = diagnosis
    colours = {"fine": "tab:green", "compensating": "tab:orange", "off-target": "tab:red"}
    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    x = np.arange(len(d.episodes))
    for verdict in VERDICTS:
        idx = [i for i, e in enumerate(d.episodes) if e.verdict == verdict]
        if idx:
            ax.bar(
                x[idx],
                [d.episodes[i].approach_error_deg for i in idx],
                color=colours[verdict],
                label=verdict,
            )
    ax.axhline(
        d.tolerance_deg, color="k", ls="--", lw=1, label=f"tolerance {d.tolerance_deg:g} deg"
    )
    if math.isfinite(d.certified_bound_deg):
        ax.axhline(
            d.certified_bound_deg,
            color="tab:purple",
            ls=":",
            lw=1.5,
            label=f"certified limit {d.certified_bound_deg:.1f} deg",
        )
    ax.set_xticks(x, [str(e.episode) for e in d.episodes], rotation=90 if len(x) > 30 else 0)
    ax.set_xlabel("episode")
    ax.set_ylabel("approach error at the grasp (deg)")
    ax.set_title(title or "demonstrated approach against the task")
    ax.legend(loc="best", fontsize=8)
    save_figure(fig, path)
    plt.close(fig)
