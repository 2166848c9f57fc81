"""Result objects of the hand-over optimiser: frozen, with the placement's statuses.

Statuses (:data:`planner.settings`-style words, the same as the placement solvers'):

- ``optimal``: a hold was found, every target on the part verified exact with the
  working arm's exact IK, the arms apart and above the table, and every Monte Carlo draw
  of the grasp error still within tolerance after re-aiming;
- ``not_robust``: as optimal, but some draws of the grasp error fall out of tolerance;
- ``infeasible``: no hold makes every target exact; ``reason`` says why;
- ``unverified``: the NLP converged but a check on the models did not confirm it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planner.handover.robustness import GraspRobustness
from planner.settings import PlacementStatus

__all__ = ["HANDOVER_STATUSES", "HandoverPlan", "HandoverTarget", "SolverFigures"]

HANDOVER_STATUSES = tuple(s.value for s in PlacementStatus)


def _deg(v: float) -> float | None:
    return None if v is None or not math.isfinite(v) else round(math.degrees(v), 4)


def _mm(v: float) -> float | None:
    return None if v is None or not math.isfinite(v) else round(1000.0 * v, 4)


def _q(names, q) -> dict | None:
    if q is None:
        return None
    return {n: round(math.degrees(float(v)), 4) for n, v in zip(names, q, strict=True)}


@dataclass(frozen=True)
class Residual:
    """One target's errors at one hold, checked with the working arm's exact IK.

    Attributes:
        approach_error_rad: the approach error of the configuration reported.
        position_error_m: its tool point's distance from the target.
        lower_bound_rad: the certified lower bound with the tool point on the target.
        jaw_error_rad: where the target requires a jaw line, the angle from the jaw line
            of the configuration reported to it (None: roll free); the configuration is
            then the one whose larger error, axis or jaw, is least.
    """

    approach_error_rad: float
    position_error_m: float
    lower_bound_rad: float
    jaw_error_rad: float | None = None

    @property
    def error_rad(self) -> float:
        """The approach error, or with a jaw line the larger of the approach and jaw errors."""
        if self.jaw_error_rad is None:
            return self.approach_error_rad
        return max(self.approach_error_rad, self.jaw_error_rad)

    def to_dict(self) -> dict:
        return {
            "approach_error_deg": _deg(self.approach_error_rad),
            "jaw_error_deg": None if self.jaw_error_rad is None else _deg(self.jaw_error_rad),
            "position_error_mm": _mm(self.position_error_m),
            "lower_bound_deg": _deg(self.lower_bound_rad),
        }


@dataclass(frozen=True)
class HandoverTarget:
    """One target at the hold found.

    Attributes:
        name: the target.
        moved: True for targets on the held part (the others stay where they are).
        q: (5,) the working arm's configuration [rad] (None when unreachable).
        after: the errors at the hold (``q`` measured by forward kinematics; the bound
            from exact IK at the part's pose).
        exact_error_rad: the working arm's exact-IK approach error at the part's pose
            (equal to ``after.approach_error_rad`` within the solvers' tolerances).
        before: the errors with the helper at its start configuration.
        within_tolerance: ``after`` within the target's tolerances.
        joint_margin_rad: the configuration's smallest distance from a joint limit.
        reach_margin_m: how much further from the working arm's shoulder_lift axis point
            (at the pan of ``q``) the target could be before the arm is fully stretched:
            the longest shoulder-to-tool distance the arm attains less the target's
            (:meth:`planner.handover.WorkingReach.margin`).
        arm_clearance_m: the distance between the two arms' collision geoms (MuJoCo).
        closest_geoms: (working geom, helper geom) of that distance.
        scene_clearance_m: the smallest distance of either arm to the table or obstacles.
    """

    name: str
    moved: bool
    q: np.ndarray | None
    after: Residual
    exact_error_rad: float
    before: Residual
    within_tolerance: bool
    tolerance_deg: float
    tolerance_mm: float
    joint_margin_rad: float
    reach_margin_m: float
    arm_clearance_m: float
    closest_geoms: tuple[str, str]
    scene_clearance_m: float

    def to_dict(self, joint_names) -> dict:
        a = self.after.to_dict()
        return {
            "target": self.name,
            "moved_by_helper": self.moved,
            "q_deg": _q(joint_names, self.q),
            **a,
            "exact_error_deg": _deg(self.exact_error_rad),
            "within_tolerance": bool(self.within_tolerance),
            "tolerance_deg": self.tolerance_deg,
            "tolerance_mm": self.tolerance_mm,
            "residual_before": self.before.to_dict(),
            "residual_after": a,
            "joint_margin_deg": _deg(self.joint_margin_rad),
            "reach_margin_mm": _mm(self.reach_margin_m),
            "arm_clearance_mm": _mm(self.arm_clearance_m),
            "closest_geoms": list(self.closest_geoms),
            "scene_clearance_mm": _mm(self.scene_clearance_m),
        }


@dataclass(frozen=True)
class SolverFigures:
    """What the solvers did.

    Attributes:
        holds_scanned: helper configurations the analytic scan looked at.
        starts: NLP starts run; converged: how many IPOPT solved.
        statuses: IPOPT's return status per start.
        iterations: IPOPT's iterations per start.
        build_ms: building the NLP (0 when it was cached); scan_ms, nlp_ms, verify_ms,
            robustness_ms, before_ms (the figures with the helper at its start), total_ms:
            wall-clock times. The solve itself is scan + nlp + verify (:attr:`solve_ms`).
    """

    holds_scanned: int
    starts: int
    converged: int
    statuses: tuple[str, ...]
    iterations: tuple[int, ...]
    build_ms: float
    scan_ms: float
    nlp_ms: float
    verify_ms: float
    robustness_ms: float
    total_ms: float
    before_ms: float = 0.0

    @property
    def solve_ms(self) -> float:
        return self.scan_ms + self.nlp_ms + self.verify_ms

    def to_dict(self) -> dict:
        counts: dict[str, int] = {}
        for s in self.statuses:
            counts[s] = counts.get(s, 0) + 1
        return {
            "solver": "IPOPT",
            "holds_scanned": self.holds_scanned,
            "starts": self.starts,
            "converged": self.converged,
            "statuses": counts,
            "iterations": list(self.iterations),
            "build_ms": round(self.build_ms, 2),
            "scan_ms": round(self.scan_ms, 2),
            "nlp_ms": round(self.nlp_ms, 2),
            "verify_ms": round(self.verify_ms, 2),
            "robustness_ms": round(self.robustness_ms, 2),
            "before_ms": round(self.before_ms, 2),
            "solve_ms": round(self.solve_ms, 2),
            "total_ms": round(self.total_ms, 2),
        }


@dataclass(frozen=True)
class HandoverPlan:
    """The hand-over: where the helper holds the part, and the working arm per target.

    Attributes:
        status: one of :data:`HANDOVER_STATUSES`.
        reason: why there is no hold (infeasible), what is not robust, or "".
        workpiece: the held workpiece.
        helper_side, working_side: the LeRobot bimanual prefixes.
        q_helper: (5,) the helper's hold [rad] (None if infeasible).
        q_helper_start: (5,) the helper's start configuration [rad].
        jaw_reversed: True when the part sits with the grasp's jaw line reversed.
        T_world_part: (4, 4) the held part's pose, working arm's base frame (None if
            infeasible).
        helper_exact_error_rad: the helper's exact-IK approach error at the tool pose the
            hold needs (0 when the hold is within its reach).
        helper_joint_margin_rad: its smallest distance from a joint limit.
        targets: every target of the file, in order.
        objective: the NLP's objective (smallest joint margin as a fraction of its range,
            plus W_CLEARANCE times the clearance term), or -inf.
        robustness: the grasp-error figures (None if infeasible).
        solver: solver figures.
        helper_joint_names, working_joint_names: LeRobot motor names of each arm.
    """

    status: str
    reason: str
    workpiece: str
    helper_side: str
    working_side: str
    q_helper: np.ndarray | None
    q_helper_start: np.ndarray
    jaw_reversed: bool
    T_world_part: np.ndarray | None
    helper_exact_error_rad: float
    helper_joint_margin_rad: float
    targets: tuple[HandoverTarget, ...]
    objective: float
    robustness: GraspRobustness | None
    solver: SolverFigures
    helper_joint_names: tuple[str, ...] = field(default=(), repr=False)
    working_joint_names: tuple[str, ...] = field(default=(), repr=False)

    @property
    def feasible(self) -> bool:
        return self.q_helper is not None and self.status != PlacementStatus.INFEASIBLE

    def part_pose(self) -> dict | None:
        """The part's pose: x_m, y_m, z_m and rpy_deg (URDF convention)."""
        if self.T_world_part is None:
            return None
        from planner.handover.setup import rpy_deg_of

        T = self.T_world_part
        return {
            "x_m": round(float(T[0, 3]), 6),
            "y_m": round(float(T[1, 3]), 6),
            "z_m": round(float(T[2, 3]), 6),
            "rpy_deg": [round(a, 4) for a in rpy_deg_of(T[:3, :3])],
        }

    def worst(self, which: str) -> dict:
        """The largest errors over the moved targets, ``which`` = "after" or "before"."""
        rows = [getattr(t, which) for t in self.targets if t.moved]

        def mx(vals):
            vals = [v for v in vals if v is not None]
            return max(vals) if vals else None

        return {
            "approach_error_deg": mx([r.to_dict()["approach_error_deg"] for r in rows]),
            "jaw_error_deg": mx([r.to_dict()["jaw_error_deg"] for r in rows]),
            "position_error_mm": mx([r.to_dict()["position_error_mm"] for r in rows]),
            "lower_bound_deg": mx([r.to_dict()["lower_bound_deg"] for r in rows]),
        }

    def to_dict(self, file: str | None = None) -> dict:
        feasible = self.feasible
        names = tuple(t.name for t in self.targets if t.moved)
        clear = [t.arm_clearance_m for t in self.targets if t.moved]
        d = {
            "file": file,
            "status": self.status,
            "feasible": feasible,
            "reason": self.reason,
            "workpiece": self.workpiece,
            "helper": {
                "side": self.helper_side,
                "q_deg": _q(self.helper_joint_names, self.q_helper),
                "q_start_deg": _q(self.helper_joint_names, self.q_helper_start),
                "jaw_reversed": self.jaw_reversed,
                "exact_error_deg": _deg(self.helper_exact_error_rad),
                "joint_margin_deg": _deg(self.helper_joint_margin_rad),
            },
            "working_side": self.working_side,
            "part_pose": self.part_pose(),
            "objective": None if not math.isfinite(self.objective) else round(self.objective, 6),
            "residual_before": self.worst("before"),
            "residual_after": self.worst("after") if feasible else None,
            "margins": {
                "arm_clearance_mm": _mm(min(clear)) if feasible and clear else None,
                "joint_margin_deg": _deg(min(t.joint_margin_rad for t in self.targets if t.moved))
                if feasible
                else None,
                "helper_joint_margin_deg": _deg(self.helper_joint_margin_rad) if feasible else None,
                "reach_margin_mm": _mm(min(t.reach_margin_m for t in self.targets if t.moved))
                if feasible
                else None,
                "scene_clearance_mm": _mm(min(t.scene_clearance_m for t in self.targets if t.moved))
                if feasible
                else None,
            },
            "targets": [t.to_dict(self.working_joint_names) for t in self.targets],
            "robustness": None if self.robustness is None else self.robustness.to_dict(names),
            "solver": self.solver.to_dict(),
        }
        return d
