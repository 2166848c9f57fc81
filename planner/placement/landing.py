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
approach error within the target's ``tolerance_deg``, the base's footprint does not
overlap an obstacle, and no target given in the base frame lies inside the table or an
obstacle. ``success_rate`` is the share of landings that succeed; the **limiting error**
is the cause of most failures: ``azimuth`` (the approach is off the set because the arm
plane cannot be turned to it), ``pitch`` (the wrist cannot tilt the tool to it at that
distance and height), ``reach`` (a target out of reach), ``footprint`` (the base lands on
an obstacle) or ``scene`` (a target that rides with the base lands inside the table or an
obstacle). A landing that fails several ways counts once, by the first of: the targets in
file order, the footprint, the scene.

**Targets in the base frame** (``frame = "base"``) ride along: the landing moves them with
the arm, so the arm reaches them from every landing as planned (the same point and band
in its base frame), but it moves them through the room. At each landing such a target's
world point is judged by :func:`planner.verdict.inside_scene`, the one rule ``planner
check``, the base placement and ``planner trajectory`` use (deeper than its position
tolerance below the table's top over its region, or inside an obstacle); a landing where
it is inside fails by ``scene``. The base placement keeps such a target out of the table
and the obstacles at the pose it picks, but by as little as 1 mm, and a landing error of
that size puts it back in: the rate counts those landings. The check needs the problem
(``problem=``); the ``scene`` cause is reported only when a target in the base frame was
so checked.

For comparison, ``open_loop_success_rate`` replays the planned joints unchanged (the
exported plan as it is): the tool point then misses a target fixed in the world by the
landing's displacement of the tool (a target that rides along it does not miss), and a
success needs the position within ``tolerance_mm`` too.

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
LANDING_CAUSES = ("azimuth", "pitch", "reach", "footprint", "scene")
"""The causes a landing fails by (``scene`` only where a target given in the base frame is
checked against the scene)."""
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
        failures: share of landings failing by each cause (:data:`LANDING_CAUSES`;
            ``scene`` only where a target given in the base frame was checked against the
            table and obstacles).
        limiting: the cause of most failures, or "none".
        target_rates: {target: its own success rate} (for a target in the base frame,
            the landings where the arm reaches it and it is not inside the scene).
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
    problem=None,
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
        problem: the :class:`~planner.problem.Problem` the targets come from: at every
            landing each target given in the base frame is judged against its table and
            obstacles (:func:`planner.verdict.inside_scene`), and a landing where one
            lies inside fails by ``scene``. None: not checked (no ``scene`` cause).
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
    scene_hit = np.zeros(samples, dtype=bool)
    scene_where: dict[tuple[str, str], int] = {}
    checked = False
    for t, q in zip(targets, q_planned, strict=True):
        aset = t.approach
        tol_a, tol_p = float(t.tolerance_rad), float(t.tolerance_m)
        riding = t.frame == "base"
        if riding:
            # it rides along: from every landing the arm sees it where it was planned
            p1 = np.asarray(t.point, dtype=float)[None]
            c1 = np.asarray(aset.centre, dtype=float)[None]
            r1, e1, a1 = best_approach_errors(robot, p1, c1, aset.min_angle_rad, aset.max_angle_rad)
            reach, err, az = (np.repeat(v, samples) for v in (r1, e1, a1))
        else:
            Pw = Tw[:3, :3] @ np.asarray(t.point, dtype=float) + Tw[:3, 3]
            cw = Tw[:3, :3] @ np.asarray(aset.centre, dtype=float)
            # the target and its band as the landed base sees them
            P = np.einsum("nij,nj->ni", Rt, Pw[None] - T[:, :3, 3])
            C = np.einsum("nij,j->ni", Rt, cw)
            reach, err, az = best_approach_errors(
                robot, P, C, aset.min_angle_rad, aset.max_angle_rad
            )
        good = reach & (err <= tol_a)
        inside = np.zeros(samples, dtype=bool)
        if riding and problem is not None:
            checked = True
            where = _inside_scene_at(problem, T, t)
            inside = where != ""
            for label in where[inside]:
                scene_where[(t.name, label)] = scene_where.get((t.name, label), 0) + 1
            scene_hit |= inside  # the cause "scene", after the footprint's
        rates[t.name] = float((good & ~inside).mean())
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
        if riding:  # the replayed joints move with it: the same error at every landing
            p_b, a_b = Tt[:3, 3], Tt[:3, 2]
            c_b = np.asarray(aset.centre, dtype=float)
            pe = np.full(samples, float(np.linalg.norm(p_b - np.asarray(t.point, dtype=float))))
            ang = np.full(samples, math.atan2(float(np.linalg.norm(np.cross(a_b, c_b))), a_b @ c_b))
        else:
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
    if checked:
        cause = np.where(ok_all & scene_hit, "scene", cause)
        ok_all &= ~scene_hit
        ok_open &= ~scene_hit
    failures = {c: float(np.mean(cause == c)) for c in LANDING_CAUSES if c != "scene" or checked}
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
        suggestions=_suggestions(rate, limiting, (sx, sy, syaw), scene_where, samples),
        time_s=time.perf_counter() - t0,
    )
    return stats


@dataclass(frozen=True)
class _Landed:
    """The arm's base frame at one landing, all :func:`planner.verdict.inside_scene` reads
    of a robot (a robot re-posed for each landing would copy its MuJoCo model)."""

    T_world_base: np.ndarray


_SLACK_M = 1e-9


def _inside_scene_at(problem, T: np.ndarray, t) -> np.ndarray:
    """(N,) for a target given in the base frame, with the arm's base frame at T
    (N, 4, 4): where :func:`planner.verdict.inside_scene` puts its point at each landing
    (its words), or "" where it is clear.

    The rule is asked only about the landings that could be inside a solid, a superset:
    the point below the table's top by more than the tolerance and within the bounding
    box of its region (every landing for a table without one), within the bounding
    sphere of an obstacle fixed in the world or a workpiece, or any landing at all for an
    obstacle given in the base frame (it rides along too).
    """
    from planner.verdict import inside_scene  # the verdicts import the placements

    n = len(T)
    W = np.einsum("nij,j->ni", T[:, :3, :3], np.asarray(t.point, dtype=float)) + T[:, :3, 3]
    tol = float(t.tolerance_m)
    may = np.zeros(n, dtype=bool)
    table = problem.scene.table
    if table is not None:
        below = W[:, 2] < table.height - tol
        if table.region is None:
            may |= below
        else:
            V = np.asarray(table.region, dtype=float)
            lo, hi = V.min(axis=0) - _SLACK_M, V.max(axis=0) + _SLACK_M
            may |= below & np.all((W[:, :2] >= lo) & (W[:, :2] <= hi), axis=1)
    for o in problem.scene.obstacles:
        if o.frame == "base":
            may[:] = True
            break
        T_wo = problem.T_world_frame(o.frame, T[0]) @ o.T_frame_obstacle()
        if o.shape == "box":
            bound = 0.5 * float(np.linalg.norm(np.asarray(o.size, dtype=float)))
        else:
            bound = math.hypot(float(o.radius), 0.5 * float(o.length))
        may |= np.linalg.norm(W - T_wo[:3, 3], axis=1) <= bound + _SLACK_M
    out = np.full(n, "", dtype=object)
    for i in np.nonzero(may)[0]:
        where = inside_scene(problem, _Landed(T[i]), t)
        if where is not None:
            out[i] = where
    return out


def _suggestions(
    rate: float, limiting: str, std, scene_where: dict | None = None, samples: int = 1
) -> tuple[str, ...]:
    if rate >= SUCCESS_THRESHOLD:
        return ()
    if limiting == "scene" and scene_where:
        (name, where), k = max(scene_where.items(), key=lambda kv: kv[1])
        return (
            f"a pose that keeps target {name!r} farther from {_solid(where)}: it is given in "
            f"the base frame and moves with the base, and {100 * k / samples:.1f} % of the "
            f"landings put it inside ({where})",
            "re-localise on a marker before the reach, or a slower final approach, so "
            "that the base lands closer to its pose",
        )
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


def _solid(where: str) -> str:
    """'the table' or "obstacle 'box'" from inside_scene's words."""
    return "the table" if where.startswith("the table,") else where
