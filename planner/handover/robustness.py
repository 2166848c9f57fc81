"""How the hand-over stands up to the grasp error: linearised, and a seeded Monte Carlo
run through both arms' models.

The part sits in the helper's gripper up to ``error_mm`` and ``error_deg`` off the stated
grasp. A shift d and a small turn w (both in the part frame) move a target at ``p`` (part
frame) by ``d + w x (p - g)`` and turn its approach by ``|w|`` at most, with g the grasp
point; so the worst case is ``error_mm + error_rad |p - g|`` in position and ``error_deg``
in approach (linearised). The Monte Carlo run draws grasps within the error
(:func:`planner.handover.grasp.perturbed_grasps`), poses the part through the helper's
forward kinematics at the planned hold, and measures, per target, (a) the working arm's
planned configuration against the moved target (open loop: what the arm does if nobody
looks) and (b) the working arm's exact IK at the moved target (re-aimed: what it can do
if the part's pose is measured), within the target's tolerances or not. Where a target
requires a jaw line, both count its error the way the rest of the hand-over does
(:attr:`planner.handover.Residual.error_rad`, the larger of the approach and jaw errors):
open loop the planned configuration's, re-aimed the best pose for both with the tool point
on the moved target (:func:`planner.ik.best_jaw_pose`, from the planned configuration and
the exact analysis' branches). That pose is solved only for the draws that decide the
success rate and the percentile (:func:`planner.handover.bracketed_figures`), each draw
bracketed from below by the exact analysis' certified bound on the approach error alone
and from above by a few batched Newton poses on the target
(:func:`planner.ik.jaw_error_upper_bounds`): the figures are those of every draw solved,
at a few solves instead of one per draw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.analytic import planar_arm
from planner.approach import best_approaches
from planner.handover.brackets import bracketed_figures
from planner.handover.grasp import Grasp, perturbed_grasps
from planner.handover.setup import HandoverSetup
from planner.ik import best_jaw_pose, jaw_error_rad, jaw_error_upper_bounds

__all__ = ["GraspRobustness", "grasp_robustness"]


@dataclass(frozen=True)
class GraspRobustness:
    """The hand-over's sensitivity to the grasp error.

    Attributes:
        error_mm, error_deg: the stated grasp error.
        linear_position_mm: (M,) worst-case tool-point miss per target, linearised.
        linear_approach_deg: worst-case approach error, linearised (= error_deg).
        samples, seed: the Monte Carlo run.
        open_loop_position_p95_mm, open_loop_approach_p95_deg: (M,) 95th percentiles of
            the planned configuration's errors against the moved targets (the approach
            error, or with a jaw line the larger of the approach and jaw errors).
        open_loop_success: fraction of draws with every target within tolerance, open loop.
        reaimed_approach_p95_deg: (M,) 95th percentile of the exact-IK approach error at
            the moved targets (with a jaw line: the larger of the approach and jaw errors
            of the best pose for both).
        reaimed_success: fraction of draws with every target within tolerance after
            re-aiming with exact IK.
    """

    error_mm: float
    error_deg: float
    linear_position_mm: tuple[float, ...]
    linear_approach_deg: float
    samples: int
    seed: int
    open_loop_position_p95_mm: tuple[float, ...]
    open_loop_approach_p95_deg: tuple[float, ...]
    open_loop_success: float
    reaimed_approach_p95_deg: tuple[float, ...]
    reaimed_success: float

    @property
    def robust(self) -> bool:
        """Every draw within tolerance after re-aiming (True without draws: not judged)."""
        return self.samples == 0 or self.reaimed_success >= 1.0

    def to_dict(self, names: tuple[str, ...]) -> dict:
        def per(v):
            return {n: round(float(x), 4) for n, x in zip(names, v, strict=True)}

        return {
            "grasp_error": {"position_mm": self.error_mm, "rotation_deg": self.error_deg},
            "linearised": {
                "position_error_mm": per(self.linear_position_mm),
                "approach_error_deg": round(self.linear_approach_deg, 4),
            },
            "monte_carlo": None
            if self.samples == 0
            else {
                "samples": self.samples,
                "seed": self.seed,
                "open_loop_position_p95_mm": per(self.open_loop_position_p95_mm),
                "open_loop_approach_p95_deg": per(self.open_loop_approach_p95_deg),
                "open_loop_success_rate": round(self.open_loop_success, 4),
                "reaimed_approach_p95_deg": per(self.reaimed_approach_p95_deg),
                "reaimed_success_rate": round(self.reaimed_success, 4),
            },
        }


def grasp_robustness(
    setup: HandoverSetup,
    grasp: Grasp,
    q_helper: np.ndarray,
    q_working: np.ndarray,
    samples: int = 100,
    seed: int = 0,
) -> GraspRobustness:
    """The hold's robustness to the grasp error (see the module docstring).

    Args:
        setup: the problem.
        grasp: the grasp variant planned with.
        q_helper: (5,) the planned hold [rad].
        q_working: (M, 5) the working arm's planned configuration per target [rad].
        samples: Monte Carlo draws.
        seed: their seed.
    """
    g = grasp.T_part_tool[:3, 3]
    lever = np.linalg.norm(setup.part_points - g, axis=1)
    lin_p = 1000.0 * (grasp.error_m + grasp.error_rad * lever)
    M = len(setup.part_targets)
    if samples <= 0:
        nan = tuple(math.nan for _ in range(M))
        return GraspRobustness(
            1000.0 * grasp.error_m,
            math.degrees(grasp.error_rad),
            tuple(float(v) for v in lin_p),
            math.degrees(grasp.error_rad),
            0,
            seed,
            nan,
            nan,
            math.nan,
            nan,
            math.nan,
        )
    Ts = perturbed_grasps(grasp, samples, seed)
    T_tool = setup.T_world_helper @ setup.helper.fk(np.asarray(q_helper, dtype=float))
    pos_w, axis_w = setup.working.fk_position_axis(np.asarray(q_working, dtype=float))
    ol_p = np.empty((samples, M))
    ol_a = np.empty((samples, M))
    ol_ok = np.ones(samples, dtype=bool)
    P = np.empty((samples * M, 3))
    sets = []
    tol = []
    qw = np.asarray(q_working, dtype=float).reshape(M, 5)
    for k in range(samples):
        resolved = setup.resolve(T_tool @ Ts[k])
        for m, ti in enumerate(setup.part_targets):
            t = resolved[ti]
            ol_p[k, m] = 1000.0 * float(np.linalg.norm(pos_w[m] - t.point))
            e = float(t.approach.distance(axis_w[m]))
            if t.approach.jaw is not None:
                e = max(e, jaw_error_rad(setup.working, qw[m], t.approach))
            ol_a[k, m] = math.degrees(e)
            ol_ok[k] &= ol_p[k, m] <= t.tolerance_mm and ol_a[k, m] <= t.tolerance_deg
            P[k * M + m] = t.point
            sets.append(t.approach)
            tol.append(t.tolerance_deg)
    # the branches' configurations are starts of the jaw-pose search
    exact = best_approaches(
        planar_arm(setup.working), P, sets, seeds=any(s.jaw is not None for s in sets)
    )
    lower, upper = _reaimed_brackets(setup, P, sets, exact, qw)

    def solve(k: int, m: int) -> float:
        i = k * M + m
        jp = best_jaw_pose(
            setup.working, P[i], sets[i], 0.0, exact=exact[i], seeds=[qw[m]], search=False
        )
        return math.inf if jp is None else math.degrees(jp.error_rad)

    re = bracketed_figures(
        lower.reshape(samples, M), upper.reshape(samples, M), np.reshape(tol, (samples, M)), solve
    )
    return GraspRobustness(
        error_mm=1000.0 * grasp.error_m,
        error_deg=math.degrees(grasp.error_rad),
        linear_position_mm=tuple(float(v) for v in lin_p),
        linear_approach_deg=math.degrees(grasp.error_rad),
        samples=samples,
        seed=seed,
        open_loop_position_p95_mm=tuple(float(v) for v in np.percentile(ol_p, 95, axis=0)),
        open_loop_approach_p95_deg=tuple(float(v) for v in np.percentile(ol_a, 95, axis=0)),
        open_loop_success=float(ol_ok.mean()),
        reaimed_approach_p95_deg=tuple(float(v) for v in re.percentile),
        reaimed_success=re.success,
    )


def _reaimed_brackets(setup: HandoverSetup, P, sets, exact, qw: np.ndarray):
    """Bounds [deg] on each draw's re-aimed error, (N,) each. Roll free, the exact
    analysis' error (lower = upper). With a jaw line, below the certified bound on the
    approach error alone (the larger of axis and jaw errors is never less, with the tool
    point on the target) and above the error of the best of a few batched Newton poses on
    the target (:func:`planner.ik.jaw_error_upper_bounds`, from the planned configuration
    and the exact branches, the starts of :func:`planner.ik.best_jaw_pose`). Out of reach,
    inf."""
    M = len(qw)
    lower = np.array([e.error_rad if e.reachable else math.inf for e in exact])
    upper = lower.copy()
    jawed = [
        i
        for i, (s, e) in enumerate(zip(sets, exact, strict=True))
        if s.jaw is not None and e.reachable
    ]
    if jawed:
        starts = [[qw[i % M], *exact[i].seeds] for i in jawed]
        lower[jawed] = [max(exact[i].lower_bound_rad - _SLACK_RAD, 0.0) for i in jawed]
        upper[jawed] = jaw_error_upper_bounds(
            setup.working, P[jawed], [sets[i] for i in jawed], starts
        )
    return np.degrees(lower), np.degrees(upper)


_SLACK_RAD = 1e-9
"""[rad] The lower bounds lowered by this: the jaw pose's tool point is on the target to
IPOPT's tolerance, not exactly, so its axis error may fall short of the exact bound by a
rounding."""
