"""The verdict on one target: works, marginal or impossible, and why.

A target asks for the tool point within ``tol_mm`` of a point and the approach within
``tol_deg`` of a set of axes. The verdict rests on the smallest approach error the arm can
reach with the tool point inside that position tolerance (an NLP with the position as a
ball constraint, solved with IPOPT from the analytic seeds), next to the certified
exact-position bound:

- ``works``: that error is within the task's tolerance;
- ``marginal``: within 10 deg (and the position tolerance) but outside the task's own;
- ``impossible``: more than 10 deg, or the point is out of reach by more than the position
  tolerance.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.analytic import planar_arm
from planner.approach import ApproachSet, ExactApproach, best_approach
from planner.errors import InputError
from planner.ik import IKResult, as_approach_set, solve_ik
from planner.kinematics import fk_casadi
from planner.model import Robot
from planner.settings import IKStatus, TargetVerdict

__all__ = ["Verdict", "judge_target", "MARGINAL_DEG", "REASONS"]

MARGINAL_DEG = 10.0
"""Errors up to this many degrees are 'marginal' rather than 'impossible'."""

REASONS = {
    "none": "within tolerance",
    "azimuth": "azimuth locked to the arm plane",
    "pitch": "pitch outside the wrist's range at that radius and height",
    "reach": "out of reach",
    "joint_limits": "joint limits",
    "jaw": "the jaw line: the roll that sets it also swings the tool point, or is at a limit",
    "inside": "the point lies inside the table or an obstacle of the scene",
}


@dataclass(frozen=True)
class Verdict:
    """The planner's answer for one target.

    Attributes:
        verdict: "works", "marginal" or "impossible".
        approach_error_rad: the best approach error with the tool point within tolerance.
        position_error_m: the tool point's distance from the target at that configuration.
        lower_bound_rad: certified lower bound with the tool point exactly on target.
        exact_error_rad: attained error with the tool point exactly on target.
        azimuth_error_rad: the part no pitch can remove (azimuth locked to the plane).
        reason: one of REASONS' keys; ``reason_text`` says it in words.
        q: (5,) the configuration [rad].
        ik: the weighted (1000 : 1) IK result at the same target.
        status: "optimal", or "inaccurate" when the solver did not converge (IPOPT on the
            position-tolerance problem, or the weighted IK): the figures are then those of
            the best configuration found, checked by forward kinematics, an upper bound on
            the best error; the verdict can only be too pessimistic.
        jaw_error_rad: where the set requires a jaw line, the angle between the jaw line
            at ``q`` and the required one (None: roll free). The verdict is then on the
            larger of the two errors, and ``q`` is the configuration that makes that
            larger error least (:func:`planner.ik.best_jaw_pose`).
    """

    verdict: str
    approach_error_rad: float
    position_error_m: float
    lower_bound_rad: float
    exact_error_rad: float
    azimuth_error_rad: float
    reason: str
    q: np.ndarray
    ik: IKResult
    status: str = "optimal"
    jaw_error_rad: float | None = None

    @property
    def reason_text(self) -> str:
        return REASONS[self.reason]

    @property
    def jaw_error_deg(self) -> float | None:
        return None if self.jaw_error_rad is None else math.degrees(self.jaw_error_rad)

    @property
    def error_rad(self) -> float:
        """What the verdict is judged on: the approach error, or with a required jaw line
        the larger of the approach and jaw errors."""
        if self.jaw_error_rad is None:
            return self.approach_error_rad
        return max(self.approach_error_rad, self.jaw_error_rad)

    @property
    def approach_error_deg(self) -> float:
        return math.degrees(self.approach_error_rad)


_BALL: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
BALL_IPOPT_OPTIONS: dict[str, Any] = {
    "ipopt.print_level": 0,
    "print_time": 0,
    "ipopt.sb": "yes",
    "ipopt.tol": 1e-12,
    "ipopt.constr_viol_tol": 1e-10,
    "ipopt.max_iter": 200,
}
"""IPOPT's options for the position-tolerance NLP (read when a robot's is first built)."""


def _ball_solver(robot: Robot):
    """min |a - a*|^2  s.t.  |p - p*|^2 <= r^2, bounds; parameters p* (3), a* (3), r^2."""
    if robot not in _BALL:
        import casadi as ca  # CasADi only when a target needs this NLP

        f = fk_casadi(robot.chain)
        q = ca.SX.sym("q", 5)
        P = ca.SX.sym("P", 7)
        T = f(q)
        p, a = T[:3, 3], T[:3, 2]
        # the ball constraint scaled to be dimensionless, so IPOPT's constraint tolerance
        # is relative to the radius
        nlp = {"x": q, "p": P, "f": ca.sumsqr(a - P[3:6]), "g": ca.sumsqr(p - P[0:3]) / P[6] - 1}
        _BALL[robot] = ca.nlpsol("ball", "ipopt", nlp, dict(BALL_IPOPT_OPTIONS))
    return _BALL[robot]


def _best_within_ball(
    robot: Robot, p, aset: ApproachSet, r: float, seeds
) -> tuple[np.ndarray | None, bool]:
    """The configuration with the smallest approach error and the tool point within r
    (checked by forward kinematics), and whether IPOPT converged to it (else it is the
    best configuration seen, not a local optimum)."""
    solver = _ball_solver(robot)
    best_q, best_d, best_ok = None, math.inf, False
    for q0 in seeds:
        q = np.array(q0, dtype=float)
        ok = False
        for _outer in range(1 if aset.is_single_axis else 6):
            a_now = robot.fk_position_axis(q)[1]
            target = aset.axis if aset.is_single_axis else aset.nearest(a_now)
            sol = solver(
                x0=q,
                p=np.concatenate([p, target, [r * r]]),
                lbx=robot.lower,
                ubx=robot.upper,
                lbg=-np.inf,
                ubg=0.0,
            )
            ok = bool(solver.stats().get("success", False))
            q_new = np.clip(np.array(sol["x"]).reshape(-1), robot.lower, robot.upper)
            moved = float(np.max(np.abs(q_new - q)))
            q = q_new
            if moved < 1e-10:
                break
        pos, ax = robot.fk_position_axis(q)
        if np.linalg.norm(pos - p) <= r * (1 + 1e-6) + 1e-9:
            d = float(aset.distance(ax))
            if d < best_d:
                best_q, best_d, best_ok = q, d, ok
    return best_q, best_ok


_LEAST_TOLERANCE = 1e-6
"""Smallest tolerance [deg] and [mm] the verdict takes: below it the NLP's tolerance ball
underflows (5e-324 mm gave NaN); task files and the page ask for at least 1e-3."""


def judge_target(
    robot: Robot,
    point,
    approach,
    tolerance_deg: float,
    tolerance_mm: float,
    exact: ExactApproach | None = None,
) -> Verdict:
    """The verdict for one target (tool point in the base frame [m], approach set)."""
    tol_deg, tol_mm = float(tolerance_deg), float(tolerance_mm)
    least = _LEAST_TOLERANCE
    if not (
        math.isfinite(tol_deg) and tol_deg >= least and math.isfinite(tol_mm) and tol_mm >= least
    ):
        raise InputError(
            f"tolerances must be finite and at least {least:g} deg and {least:g} mm, got "
            f"{tolerance_deg!r} deg and {tolerance_mm!r} mm"
        )
    p = np.asarray(point, dtype=float)
    aset = as_approach_set(approach)
    ex = exact if exact is not None else best_approach(planar_arm(robot), p, aset)
    ik = solve_ik(robot, p, aset, exact=ex)
    r = tol_mm / 1000.0
    if aset.jaw is not None:
        return _judge_with_jaw(robot, p, aset, tol_deg, r, ex, ik)
    if ex.reachable and math.degrees(ex.error_rad) <= tol_deg:  # works with the point exact
        return Verdict(
            TargetVerdict.WORKS,
            ex.error_rad,
            0.0,
            ex.lower_bound_rad,
            ex.error_rad,
            ex.azimuth_error_rad,
            "none",
            ex.q,
            ik,
        )
    seeds = list(ex.seeds) + [ik.q]
    q, converged = (
        _best_within_ball(robot, p, aset, r, seeds)
        if (ex.reachable or ik.distance_to_reach_m <= r)
        else (None, True)
    )
    status = IKStatus.OPTIMAL if converged else IKStatus.INACCURATE
    if q is None:  # nothing puts the tool point within tolerance
        return _out_of_reach(robot, p, aset, ex, ik, None)
    if ex.reachable and ex.error_rad < float(aset.distance(robot.fk_position_axis(q)[1])):
        q = ex.q  # the exact-position answer is better (the NLP stopped in a worse basin)
        status = IKStatus.OPTIMAL if converged else status
    pos, ax = robot.fk_position_axis(q)
    err = float(aset.distance(ax))
    pos_err = float(np.linalg.norm(pos - p))
    deg = math.degrees(err)
    if deg <= tol_deg:
        verdict, reason = TargetVerdict.WORKS, "none"
    else:
        verdict = TargetVerdict.MARGINAL if deg <= MARGINAL_DEG else TargetVerdict.IMPOSSIBLE
        reason = _reason(robot, ex, deg)
    return Verdict(
        verdict,
        err,
        pos_err,
        ex.lower_bound_rad,
        ex.error_rad,
        ex.azimuth_error_rad,
        reason,
        q,
        ik,
        status,
    )


def _out_of_reach(robot: Robot, p, aset: ApproachSet, ex: ExactApproach, ik, jaw) -> Verdict:
    """The verdict where nothing puts the tool point within tolerance: impossible, with the
    figures of the weighted IK's configuration (``jaw``: its jaw error, or None)."""
    pos, ax = robot.fk_position_axis(ik.q)
    return Verdict(
        TargetVerdict.IMPOSSIBLE,
        float(aset.distance(ax)),
        float(np.linalg.norm(pos - p)),
        ex.lower_bound_rad,
        ex.error_rad,
        ex.azimuth_error_rad,
        "reach",
        ik.q,
        ik,
        IKStatus.INACCURATE if ik.status == IKStatus.INACCURATE else IKStatus.OPTIMAL,
        jaw,
    )


def _reason(robot: Robot, ex: ExactApproach, deg: float) -> str:
    """Why the approach error is ``deg``: reach, azimuth, joint limits or pitch."""
    az = math.degrees(ex.azimuth_error_rad) if math.isfinite(ex.azimuth_error_rad) else 0.0
    if not ex.reachable:
        return "reach"
    if az >= 0.5 * deg:
        return "azimuth"
    if _pan_limited(robot, ex):
        return "joint_limits"
    return "pitch"


def _judge_with_jaw(
    robot: Robot, p, aset: ApproachSet, tol_deg: float, r: float, ex: ExactApproach, ik
) -> Verdict:
    """The verdict where the jaw line is required too: on the larger of the approach and
    jaw errors, at the configuration that makes it least with the tool point within r."""
    from planner.ik import best_jaw_pose, jaw_error_rad

    jp = (
        best_jaw_pose(robot, p, aset, r, exact=ex, seeds=[ik.q])
        if (ex.reachable or ik.distance_to_reach_m <= r)
        else None
    )
    if jp is None:  # nothing puts the tool point within tolerance
        return _out_of_reach(robot, p, aset, ex, ik, jaw_error_rad(robot, ik.q, aset))
    deg = math.degrees(jp.error_rad)
    if deg <= tol_deg:
        verdict, reason = TargetVerdict.WORKS, "none"
    else:
        verdict = TargetVerdict.MARGINAL if deg <= MARGINAL_DEG else TargetVerdict.IMPOSSIBLE
        # the jaw is the cause where the axis alone (roll free) is within tolerance
        roll_free_ok = ex.reachable and math.degrees(ex.error_rad) <= tol_deg
        reason = "jaw" if roll_free_ok else _reason(robot, ex, deg)
    return Verdict(
        verdict,
        jp.axis_error_rad,
        jp.position_error_m,
        ex.lower_bound_rad,
        ex.error_rad,
        ex.azimuth_error_rad,
        reason,
        jp.q,
        ik,
        IKStatus.OPTIMAL if jp.converged else IKStatus.INACCURATE,
        jp.jaw_error_rad,
    )


def _pan_limited(robot: Robot, ex: ExactApproach) -> bool:
    """Whether the pan limits cut the pan interval the point would otherwise allow."""
    lo, hi = float(robot.lower[0]), float(robot.upper[0])
    return any(abs(a - lo) < 1e-9 or abs(b - hi) < 1e-9 for a, b in ex.pan_intervals_rad)
