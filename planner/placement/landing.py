"""How often a LeKiwi plan works: a seeded Monte Carlo run of the base's landings.

**The landing model.** After driving to its planned pose (x, y, yaw) the base stands at
``(x + dx, y + dy, yaw + dyaw)`` with independent normal errors whose standard deviations
grow with the drive (:meth:`planner.problem.OdometryStd.for_drive`):
``s_x = sqrt(x_mm^2 + (mm_per_m d)^2)``, ``s_y`` alike,
``s_yaw = sqrt(yaw_deg^2 + (yaw_deg_per_m d)^2 + (yaw_deg_per_rad |turn|)^2)`` for a drive
of length d that turns the base by ``turn`` (both from the planned drive).

**What the arm does there.** From each landing the arm re-solves its IK with the tool
point exactly on every target (the certified exact-position analysis,
:func:`planner.approach.best_approach_errors`, on the targets as the landed base sees
them). It can so correct any position error within its reach, but not the azimuth it
lost: the arm plane runs through the pan axis, so a landing that shifts the pan axis
sideways by ``e`` turns the only reachable radial approach by about ``e / r`` (r: the
target's distance from the pan axis; the tool point's 7.9 mm offset from the roll axis
absorbs a little of it). A landing **succeeds** when every target is reachable with its
approach error within the target's ``tolerance_deg`` and the base's footprint does not
overlap an obstacle. ``success_rate`` is the share of landings that succeed; the
**limiting error** is the cause of most failures: ``azimuth`` (the approach is off the
set because the arm plane cannot be turned to it), ``pitch`` (the wrist cannot tilt the
tool to it at that distance and height), ``reach`` (a target out of reach) or
``footprint`` (the base lands on an obstacle).

For comparison, ``open_loop_success_rate`` replays the planned joints unchanged (the
exported plan as it is): the tool point then misses by the landing's displacement of the
tool, and a success needs the position within ``tolerance_mm`` too.

Below :data:`SUCCESS_THRESHOLD` the base placement's status is ``not_robust`` and the
result carries suggestions for what would help.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from planner.approach import best_approach_errors
from planner.errors import InputError
from planner.model import Robot

__all__ = [
    "LANDING_CAUSES",
    "LandingStats",
    "SUCCESS_THRESHOLD",
    "landing_success",
    "landing_transforms",
]

SUCCESS_THRESHOLD = 0.95
"""Below this share of successful landings the plan is ``not_robust`` (the base placement's
status) and the result suggests what would help."""
LANDING_CAUSES = ("azimuth", "pitch", "reach", "footprint")
MAX_SAMPLES = 1_000_000


@dataclass(frozen=True)
class LandingStats:
    """The Monte Carlo run's figures.

    Attributes:
        success_rate: share of landings where every target is within tolerance, the arm
            re-solving its IK from where the base landed.
        open_loop_success_rate: the same with the planned joints replayed unchanged.
        samples, seed: the run.
        std: (x [m], y [m], yaw [rad]) standard deviations of the landing error used.
        drive_m, turn_rad: the drive they grew with.
        approach_p95_rad: 95th percentile of the re-solved approach error (worst target
            of each landing; unreachable landings count as infinite).
        open_loop_position_p95_m, open_loop_approach_p95_rad: 95th percentiles of the
            open-loop errors.
        failures: share of landings failing by each cause (:data:`LANDING_CAUSES`).
        limiting: the cause of most failures, or "none".
        target_rates: {target: its own success rate}.
        suggestions: what would help (below :data:`SUCCESS_THRESHOLD`).
        time_s: wall time of the run.
    """

    success_rate: float
    open_loop_success_rate: float
    samples: int
    seed: int
    std: tuple[float, float, float]
    drive_m: float
    turn_rad: float
    approach_p95_rad: float
    open_loop_position_p95_m: float
    open_loop_approach_p95_rad: float
    failures: dict = field(default_factory=dict)
    limiting: str = "none"
    target_rates: dict = field(default_factory=dict)
    suggestions: tuple[str, ...] = ()
    time_s: float = 0.0

    @property
    def reliable(self) -> bool:
        return self.success_rate >= SUCCESS_THRESHOLD

    def works_text(self) -> str:
        """'works in N % of landings' (one decimal below 99.95 %)."""
        pct = 100.0 * self.success_rate
        text = f"{pct:.0f}" if pct >= 99.95 or pct == 0 else f"{pct:.1f}"
        return f"works in {text} % of landings"

    def shortfall_text(self) -> str:
        """Below :data:`SUCCESS_THRESHOLD`, the shortfall in plain words ("most landings
        miss: the plan works in 46.3 % of landings, below the 95 % threshold (most fail by
        azimuth)"); "" at or above it."""
        if self.reliable:
            return ""
        if self.success_rate == 0.0:
            lead = "every landing misses"
        elif self.success_rate < 0.5:
            lead = "most landings miss"
        else:
            lead = "too many landings miss"
        text = (
            f"{lead}: the plan {self.works_text()}, below the "
            f"{100 * SUCCESS_THRESHOLD:g} % threshold"
        )
        if self.limiting != "none":
            text += f" (most fail by {self.limiting})"
        return text

    def to_dict(self) -> dict:
        def deg(v):
            return None if not math.isfinite(v) else round(math.degrees(v), 4)

        def mm(v):
            return None if not math.isfinite(v) else round(1000 * v, 3)

        return {
            "success_rate": round(self.success_rate, 4),
            "open_loop_success_rate": round(self.open_loop_success_rate, 4),
            "reliable": self.reliable,
            "threshold": SUCCESS_THRESHOLD,
            "samples": self.samples,
            "seed": self.seed,
            "landing_std": {
                "x_mm": mm(self.std[0]),
                "y_mm": mm(self.std[1]),
                "yaw_deg": deg(self.std[2]),
            },
            "drive_m": round(self.drive_m, 4),
            "turn_deg": deg(self.turn_rad),
            "approach_p95_deg": deg(self.approach_p95_rad),
            "open_loop_position_p95_mm": mm(self.open_loop_position_p95_m),
            "open_loop_approach_p95_deg": deg(self.open_loop_approach_p95_rad),
            "failures": {k: round(v, 4) for k, v in self.failures.items()},
            "limiting": self.limiting,
            "target_success_rates": {k: round(v, 4) for k, v in self.target_rates.items()},
            "suggestions": list(self.suggestions),
        }


def _planar(x, y, yaw) -> np.ndarray:
    """(N, 4, 4) planar poses."""
    x, y, yaw = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (x, y, yaw))
    T = np.zeros((len(x), 4, 4))
    c, s = np.cos(yaw), np.sin(yaw)
    T[:, 0, 0], T[:, 0, 1], T[:, 1, 0], T[:, 1, 1] = c, -s, s, c
    T[:, 0, 3], T[:, 1, 3] = x, y
    T[:, 2, 2] = T[:, 3, 3] = 1.0
    return T


def landing_transforms(robot: Robot, errors: np.ndarray) -> np.ndarray:
    """(N, 4, 4) the arm's base frame in the world for landing errors (N, 3)
    (dx [m], dy [m], dyaw [rad]) about the robot's planned base pose."""
    if robot.base_pose is None:
        raise InputError(f"robot {robot.name!r} has no mobile base")
    bx, by, byaw = robot.base_pose
    T_body_base = np.linalg.inv(_planar(bx, by, byaw)[0]) @ robot.T_world_base
    E = np.atleast_2d(np.asarray(errors, dtype=float))
    return _planar(bx + E[:, 0], by + E[:, 1], byaw + E[:, 2]) @ T_body_base


def landing_success(
    robot: Robot,
    targets: Sequence,
    q_planned: Sequence[np.ndarray | None],
    std: tuple[float, float, float],
    *,
    samples: int = 2000,
    seed: int = 0,
    obstacles=None,
    footprint_radius_m: float = 0.0,
    drive_m: float = 0.0,
    turn_rad: float = 0.0,
) -> LandingStats:
    """The success rate of a LeKiwi plan over seeded landings (see the module docstring).

    Args:
        robot: the robot at its planned base pose (``robot.base_pose`` set).
        targets: the resolved targets at that pose (base frame).
        q_planned: the planned joints (5,) [rad] per target, for the open-loop figures
            (None: that target counts as failed open loop).
        std: (x [m], y [m], yaw [rad]) standard deviations of the landing error.
        samples, seed: the run (1 to 1,000,000 samples).
        obstacles: a :class:`~planner.placement.drive.FloorObstacles` the footprint must
            not land on, or None.
        footprint_radius_m: the base's footprint radius for that check.
        drive_m, turn_rad: the drive the standard deviations come from (reported).
    """
    t0 = time.perf_counter()
    sx, sy, syaw = (float(v) for v in std)
    if not all(math.isfinite(v) and v >= 0 for v in (sx, sy, syaw)):
        raise InputError(f"landing standard deviations must be finite and >= 0, got {std!r}")
    if not 1 <= int(samples) <= MAX_SAMPLES:
        raise InputError(f"samples must be from 1 to {MAX_SAMPLES}, got {samples}")
    samples = int(samples)
    rng = np.random.default_rng(seed)
    E = rng.standard_normal((samples, 3)) * np.array([sx, sy, syaw])
    T = landing_transforms(robot, E)  # (N, 4, 4) world <- landed arm base
    Tw = np.asarray(robot.T_world_base)
    ok_all = np.ones(samples, dtype=bool)
    ok_open = np.ones(samples, dtype=bool)
    worst_app = np.zeros(samples)
    open_pos = np.zeros(samples)
    open_app = np.zeros(samples)
    cause = np.full(samples, "", dtype=object)
    rates = {}
    Rt = np.transpose(T[:, :3, :3], (0, 2, 1))
    for t, q in zip(targets, q_planned, strict=True):
        aset = t.approach
        tol_a, tol_p = float(t.tolerance_rad), float(t.tolerance_m)
        Pw = Tw[:3, :3] @ np.asarray(t.point, dtype=float) + Tw[:3, 3]
        cw = Tw[:3, :3] @ np.asarray(aset.centre, dtype=float)
        # the target and its band as the landed base sees them
        P = np.einsum("nij,nj->ni", Rt, Pw[None] - T[:, :3, 3])
        C = np.einsum("nij,j->ni", Rt, cw)
        reach, err, az = best_approach_errors(robot, P, C, aset.min_angle_rad, aset.max_angle_rad)
        good = reach & (err <= tol_a)
        rates[t.name] = float(good.mean())
        why = np.where(~reach, "reach", np.where(az > tol_a, "azimuth", "pitch"))
        cause = np.where(ok_all & ~good, why, cause)
        ok_all &= good
        worst_app = np.maximum(worst_app, np.where(reach, err, np.inf))
        if q is None:
            ok_open[:] = False
            open_pos[:] = np.inf
            open_app[:] = np.inf
            continue
        Tt = robot.fk(np.asarray(q, dtype=float)[None])[0]
        p_w = np.einsum("nij,j->ni", T[:, :3, :3], Tt[:3, 3]) + T[:, :3, 3]
        a_w = np.einsum("nij,j->ni", T[:, :3, :3], Tt[:3, 2])
        pe = np.linalg.norm(p_w - Pw, axis=1)
        ang = np.arctan2(np.linalg.norm(np.cross(a_w, cw), axis=1), a_w @ cw)
        ae = np.maximum(0.0, np.maximum(aset.min_angle_rad - ang, ang - aset.max_angle_rad))
        ok_open &= (pe <= tol_p) & (ae <= tol_a)
        open_pos = np.maximum(open_pos, pe)
        open_app = np.maximum(open_app, ae)
    if obstacles is not None and len(obstacles.pieces):
        bx, by, _ = robot.base_pose
        centres = np.column_stack([bx + E[:, 0], by + E[:, 1]])
        hit = obstacles.clearance(centres) < footprint_radius_m
        cause = np.where(ok_all & hit, "footprint", cause)
        ok_all &= ~hit
        ok_open &= ~hit
    failures = {c: float(np.mean(cause == c)) for c in LANDING_CAUSES}
    limiting = max(failures, key=failures.get) if not ok_all.all() else "none"
    rate = float(ok_all.mean())
    stats = LandingStats(
        success_rate=rate,
        open_loop_success_rate=float(ok_open.mean()),
        samples=samples,
        seed=int(seed),
        std=(sx, sy, syaw),
        drive_m=float(drive_m),
        turn_rad=float(turn_rad),
        approach_p95_rad=float(np.percentile(worst_app, 95, method="higher")),
        open_loop_position_p95_m=float(np.percentile(open_pos, 95, method="higher")),
        open_loop_approach_p95_rad=float(np.percentile(open_app, 95, method="higher")),
        failures=failures,
        limiting=limiting,
        target_rates=rates,
        suggestions=_suggestions(rate, limiting, (sx, sy, syaw)),
        time_s=time.perf_counter() - t0,
    )
    return stats


def _suggestions(rate: float, limiting: str, std) -> tuple[str, ...]:
    if rate >= SUCCESS_THRESHOLD:
        return ()
    lateral = 1000 * math.hypot(std[0], std[1]) / math.sqrt(2)
    if limiting == "azimuth":
        return (
            "re-localise on a marker near the target before the reach: the arm can put the "
            f"tool on the point from anywhere in reach, but the base's sideways landing "
            f"error (about {lateral:.0f} mm) turns the only approach it can reach",
            "a slower final approach to the pose, or a shorter drive, so that the base "
            "lands closer to it",
            "a pose farther from the target along its approach line, if the reach allows: "
            "the same sideways error turns the approach less",
        )
    if limiting == "pitch":
        return (
            "a pose that puts the target nearer the middle of the arm's reach, where the "
            "wrist has room to tilt the tool",
            "re-localise on a marker before the reach, or a slower final approach",
        )
    if limiting == "reach":
        return (
            "a pose with more reach margin: the target nearer the middle of the arm's reach",
            "re-localise on a marker before the reach, or a slower final approach",
        )
    if limiting == "footprint":
        return ("a pose with more clearance from the obstacles around it",)
    return ()
