"""Result objects of the placement solvers: frozen, with a status vocabulary.

Statuses:

- ``optimal``: a pose was found, every target verified exact with exact IK, and the
  margins are robust to the stated placement error;
- ``not_robust``: as optimal, but no pose keeps every target within tolerance under the
  full stated error (the nominal pose is still exact); for a LeKiwi base also when fewer
  than :data:`~planner.placement.landing.SUCCESS_THRESHOLD` (95 %) of the sampled
  landings meet every tolerance;
- ``infeasible``: no pose makes every target exact; ``reason`` says which constraint
  stands in the way and by how much;
- ``unverified``: the optimiser found a pose but exact IK did not confirm a target (a
  bug or a knife-edge case: the check is reported as it came out).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planner.settings import PlacementStatus

__all__ = [
    "TargetCheck",
    "SolverLog",
    "FixturePlacement",
    "TurntableSolution",
    "BasePlacement",
    "OdometrySpread",
    "STATUSES",
    "heading_deg",
]

STATUSES = PlacementStatus.words()
_SOLVED = (PlacementStatus.OPTIMAL, PlacementStatus.NOT_ROBUST, PlacementStatus.UNVERIFIED)


@dataclass(frozen=True)
class TargetCheck:
    """One target checked with exact IK (:func:`planner.approach.best_approach`) at a pose.

    Attributes:
        name: the target.
        approach_error_rad: the attained approach error with the tool point on target.
        lower_bound_rad: the certified lower bound there.
        position_error_m: |FK(q) tool point - target|.
        q: (5,) the configuration [rad] (None when unreachable).
        within_tolerance: approach and position errors (and the jaw error, where the target
            requires a jaw line) within the target's tolerances.
        option: how the placement made it exact ("radial ..." / "top-down ..."), or
            "not moved" for a target fixed to the robot or the world.
        reach_margin_m: distance of the target inside its reachable interval [m].
        joint_margin_rad: the configuration's smallest distance from a joint limit.
        jaw_error_rad: where the target requires a jaw line, the angle from the jaw line at
            ``q`` to it, ``q`` being then the configuration with the tool point on the
            target whose larger error, axis or jaw, is least (None: roll free).
    """

    name: str
    approach_error_rad: float
    lower_bound_rad: float
    position_error_m: float
    q: np.ndarray | None
    within_tolerance: bool
    option: str
    reach_margin_m: float
    joint_margin_rad: float
    jaw_error_rad: float | None = None

    def to_dict(self, joint_names) -> dict:
        return {
            "target": self.name,
            "approach_error_deg": _deg(self.approach_error_rad),
            "jaw_error_deg": None if self.jaw_error_rad is None else _deg(self.jaw_error_rad),
            "lower_bound_deg": _deg(self.lower_bound_rad),
            "position_error_mm": _mm(self.position_error_m),
            "within_tolerance": bool(self.within_tolerance),
            "option": self.option,
            "reach_margin_mm": _mm(self.reach_margin_m),
            "joint_margin_deg": _deg(self.joint_margin_rad),
            "q_deg": None
            if self.q is None
            else {
                n: round(math.degrees(float(v)), 4)
                for n, v in zip(joint_names, self.q, strict=True)
            },
        }


@dataclass(frozen=True)
class SolverLog:
    """What the solvers did: the conic solver's statuses in order (cvxpy's words: optimal,
    optimal_inaccurate, user_limit, ...), counts and wall time."""

    statuses: tuple[str, ...]
    programs: int
    scp_iterations: int
    nodes: int
    time_s: float
    precompute_s: float = 0.0

    def to_dict(self) -> dict:
        counts: dict[str, int] = {}
        for s in self.statuses:
            counts[s] = counts.get(s, 0) + 1
        return {
            "solver": "CLARABEL",
            "statuses": counts,
            "programs": self.programs,
            "scp_iterations": self.scp_iterations,
            "branch_nodes": self.nodes,
            "time_ms": round(1000 * self.time_s, 2),
            "reach_precompute_ms": round(1000 * self.precompute_s, 2),
        }


@dataclass(frozen=True)
class FixturePlacement:
    """Where to put and how to turn a workpiece.

    Attributes:
        status: one of :data:`STATUSES`.
        workpiece: its name.
        current: (x [m], y [m], yaw [rad]) now; pose: the one found (None if infeasible).
        margins: named margins at the pose: ``reach_m`` (the smallest distance of a target
            inside its reachable interval), ``reach_after_error_m`` (the same after the
            worst placement error), ``lateral_m`` (inside the band the roll offset
            allows), ``pan_from_limits_rad``,
            ``keep_out_m`` (clearance of the footprint from the nearest keep-out),
            ``region_m`` (depth of the origin inside the region).
        targets: exact-IK checks after the move, in problem order.
        before: the same checks at the current pose.
        objective: the program's objective at the pose.
        reason: why there is no placement (infeasible), or what the margins mean.
        log: solver statistics.
    """

    status: str
    workpiece: str
    current: tuple[float, float, float]
    pose: tuple[float, float, float] | None
    margins: dict = field(default_factory=dict)
    targets: tuple[TargetCheck, ...] = ()
    before: tuple[TargetCheck, ...] = ()
    objective: float = -math.inf
    reason: str = ""
    log: SolverLog | None = None
    error_mm: float = 0.0
    error_deg: float = 0.0

    @property
    def feasible(self) -> bool:
        return self.status in _SOLVED and self.pose is not None

    @property
    def move_m(self) -> float:
        if self.pose is None:
            return math.nan
        return math.hypot(self.pose[0] - self.current[0], self.pose[1] - self.current[1])

    @property
    def turn_rad(self) -> float:
        if self.pose is None:
            return math.nan
        return _wrap(self.pose[2] - self.current[2])


@dataclass(frozen=True)
class TurntableSolution:
    """Which angle a turntable should show.

    Attributes:
        status: one of :data:`STATUSES`.
        current_deg: the angle it shows now.
        angle_deg: the chosen angle (None if infeasible): the feasible angle nearest the
            current one, kept a little inside its interval (see ``margin_deg``).
        intervals_deg: every feasible interval of angles inside the turntable's range.
        margin_deg: distance of the chosen angle from the ends of its interval.
        targets / before: exact-IK checks at the chosen and the current angle.
        margins: reach and pan margins at the chosen angle.
        reason: why there is no angle, or a note.
        log: solver statistics (the 1-D solve uses closed forms and bisection, no conic
            programs).
    """

    status: str
    current_deg: float
    angle_deg: float | None
    intervals_deg: tuple[tuple[float, float], ...]
    margin_deg: float
    targets: tuple[TargetCheck, ...] = ()
    before: tuple[TargetCheck, ...] = ()
    margins: dict = field(default_factory=dict)
    reason: str = ""
    log: SolverLog | None = None

    @property
    def feasible(self) -> bool:
        return self.angle_deg is not None

    @property
    def rotation_deg(self) -> float:
        return math.nan if self.angle_deg is None else self.angle_deg - self.current_deg


@dataclass(frozen=True)
class OdometrySpread:
    """The tool point's and the approach's spread when the base misses its pose.

    Linearised: ``dp = [dx, dy, 0] + dyaw z x (p - b)`` for a base at b, and the
    approach axis turns by dyaw about the vertical, so its error is
    ``|dyaw| |a_horizontal|``. Checked by a seeded Monte Carlo run through the kinematics
    (the base moved with the model's own transform, the planned joints held).

    Attributes:
        std_m: (3,) the odometry standard deviations (x [m], y [m], yaw [rad]).
        position_rms_m: predicted RMS tool-point error (linearised).
        position_std_m: (2,) predicted standard deviations of the tool point in x, y.
        approach_rms_rad: predicted RMS approach error.
        mc_position_rms_m, mc_approach_rms_rad: the same from the Monte Carlo run.
        mc_position_p95_m, mc_approach_p95_rad: 95th percentiles from the run.
        samples: Monte Carlo samples; seed: its seed.
        checked_with_model: samples that were also re-posed through
            ``Robot.with_base_pose`` (the rest reuse that transform, checked equal).
    """

    std: tuple[float, float, float]
    position_rms_m: float
    position_std_m: tuple[float, float]
    approach_rms_rad: float
    mc_position_rms_m: float
    mc_approach_rms_rad: float
    mc_position_p95_m: float
    mc_approach_p95_rad: float
    samples: int
    seed: int
    checked_with_model: int

    def to_dict(self) -> dict:
        return {
            "odometry_std": {
                "x_mm": _mm(self.std[0]),
                "y_mm": _mm(self.std[1]),
                "yaw_deg": _deg(self.std[2]),
            },
            "predicted": {
                "position_rms_mm": _mm(self.position_rms_m),
                "position_std_mm": [_mm(v) for v in self.position_std_m],
                "approach_rms_deg": _deg(self.approach_rms_rad),
            },
            "monte_carlo": {
                "samples": self.samples,
                "seed": self.seed,
                "position_rms_mm": _mm(self.mc_position_rms_m),
                "position_p95_mm": _mm(self.mc_position_p95_m),
                "approach_rms_deg": _deg(self.mc_approach_rms_rad),
                "approach_p95_deg": _deg(self.mc_approach_p95_rad),
                "checked_with_model": self.checked_with_model,
            },
        }


@dataclass(frozen=True)
class BasePlacement:
    """Where to park the LeKiwi base.

    Attributes:
        status: one of :data:`STATUSES`.
        current: (x [m], y [m], yaw [rad]) of the base centre now; pose: the one found.
        travel_m: the objective's travel: distance driven plus the wheel travel of the
            turn (base radius x |yaw change|).
        pan_rad: the pan angle of each target at the pose.
        margins: ``reach_m``, ``lateral_m``, ``pan_from_limits_rad``,
            ``pan_from_middle_rad``, ``keep_out_m`` (footprint clearance), ``region_m``.
        footprint_radius_m: the base's footprint radius (from the model's wheels).
        targets / before: exact-IK checks after and before the move.
        spread: odometry sensitivity (None without odometry standard deviations).
        reason, log: as for :class:`FixturePlacement`.
        drive: the :class:`~planner.placement.drive.DrivePlan` from the current pose.
        landing: the :class:`~planner.placement.landing.LandingStats` of the pose (with
            odometry standard deviations).
        screened: the poses along the radial line that were screened, rows of (pose,
            travel [m], drive length [m], success rate).
        margin_m: the clearance kept from the obstacles.
    """

    status: str
    current: tuple[float, float, float]
    pose: tuple[float, float, float] | None
    travel_m: float
    pan_rad: tuple[float, ...]
    margins: dict
    footprint_radius_m: float
    targets: tuple[TargetCheck, ...] = ()
    before: tuple[TargetCheck, ...] = ()
    spread: OdometrySpread | None = None
    reason: str = ""
    log: SolverLog | None = None
    drive: object | None = None
    landing: object | None = None
    screened: tuple = ()
    margin_m: float = 0.0

    @property
    def feasible(self) -> bool:
        return self.pose is not None and self.status in _SOLVED

    def drive_dict(self) -> dict | None:
        """The drive's figures (mm, deg, ms), or None when not planned."""
        d = self.drive
        if d is None:
            return None
        lim = d.limits
        return {
            "status": d.status,
            "reason": d.reason,
            "length_m": round(d.length_m, 5),
            "turn_deg": _deg(d.turn_rad),
            "duration_ms": round(1000 * d.duration_s, 1),
            "waypoints": [
                {
                    "x_m": round(float(w[0]), 5),
                    "y_m": round(float(w[1]), 5),
                    "yaw_deg": heading_deg(w[2]),
                }
                for w in d.waypoints
            ],
            "footprint_radius_mm": _mm(d.footprint_radius_m),
            "margin_mm": _mm(d.margin_m),
            "min_clearance_mm": _mm(d.min_clearance_m),
            "nearest_obstacle": d.nearest_obstacle or None,
            "limits": {
                "speed_m_s": lim.speed_m_s,
                "yaw_rate_deg_s": _deg(lim.yaw_rate_rad_s),
                "accel_m_s2": lim.accel_m_s2,
                "yaw_accel_deg_s2": _deg(lim.yaw_accel_rad_s2),
            },
        }


def heading_deg(yaw_rad: float, ndigits: int = 4) -> float:
    """A heading [rad] in degrees, rounded to ``ndigits`` and wrapped into (-180, 180]
    (after the rounding, so that -179.99999 shows as 180, not -180)."""
    d = round(math.degrees(float(yaw_rad)), ndigits)
    return round(d - 360.0 * math.ceil((d - 180.0) / 360.0), ndigits) + 0.0  # no -0.0


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _deg(v: float) -> float | None:
    return None if not math.isfinite(v) else round(math.degrees(v), 4)


def _mm(v: float) -> float | None:
    return None if not math.isfinite(v) else round(1000 * v, 4)
