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
  (:func:`planner.approach.best_approach`) with its certified lower bound, computed once.

Verdicts per episode:

- ``fine``: within both tolerances;
- ``compensating``: at the task point, but the approach is off by more than the tolerance
  and the certified bound says no demonstration can do better than the tolerance: the
  demonstration is consistent and more data will not help (change the setup);
- ``off-target``: the tool point misses the task point, or the approach misses a task the
  arm could do (a better demonstration would help).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from planner.approach import ApproachSet, ExactApproach, best_approach
from planner.errors import InputError
from planner.lerobot.batch_fk import tool_track
from planner.lerobot.dataset import Dataset, Episode
from planner.model import JOINT_ROLES, Robot
from planner.settings import DemoVerdict

__all__ = [
    "VERDICTS",
    "GraspMoment",
    "EpisodeDiagnosis",
    "DatasetDiagnosis",
    "detect_grasp",
    "diagnose_episode",
    "diagnose_dataset",
    "plot_diagnosis",
]

VERDICTS = DemoVerdict.words()
MIN_CLOSING = 10.0
"""Smallest gripper closing [LeRobot 0..100 units] that counts as a grasp."""
_GAP = 2  # frames of a pause that still belong to one closing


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


@dataclass(frozen=True)
class EpisodeDiagnosis:
    """One episode against the task.

    Attributes:
        episode: its ``episode_index``.
        n_frames: frames in the episode.
        grasp_frame: ``frame_index`` of the grasp moment.
        grasp_time_s: its timestamp [s].
        detection: ``"gripper"`` or ``"nearest"`` (see :class:`GraspMoment`).
        tool_point_m: (3,) tool point at the grasp [m], base frame.
        approach_axis: (3,) tool axis at the grasp (the demonstrated approach).
        position_error_mm: distance from the task point [mm].
        approach_error_deg: angle from the task's approach set [deg].
        verdict: one of :data:`VERDICTS`.
        reason: why, in a sentence.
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

    def to_dict(self) -> dict:
        return {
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
) -> EpisodeDiagnosis:
    """Diagnose one episode from its tool track (``positions``, ``axes``: (N, 3))."""
    p_star = np.asarray(point, dtype=float)
    moment = detect_grasp(positions, p_star, episode.state.gripper, closes=closes)
    i = moment.index
    pos, axis = np.array(positions[i]), np.array(axes[i])
    pos_mm = float(np.linalg.norm(pos - p_star)) * 1000.0
    err_deg = math.degrees(float(approach.distance(axis)))
    bound_deg = _deg(exact.lower_bound_rad)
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
            f"{bound_deg:.1f} deg (certified): the setup has to change, not the data"
        )
    else:
        verdict = DemoVerdict.OFF_TARGET
        reason = (
            f"approach {err_deg:.1f} deg off where the arm can reach "
            f"{_deg(exact.error_rad):.1f} deg: a better demonstration would meet the task"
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
        dataset: from :func:`planner.lerobot.read_dataset`.
        point: (3,) task point [m], base frame.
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
    ex = exact if exact is not None else best_approach(robot, p, approach)
    positions, axes = tool_track(robot, dataset.q, workers=workers)
    out = []
    for ep, a, b in zip(dataset.episodes, dataset.starts[:-1], dataset.starts[1:], strict=True):
        sl = slice(int(a), int(b))
        out.append(
            diagnose_episode(
                ep, positions[sl], axes[sl], p, approach, tol_deg, tol_mm, ex, closes=closes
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
