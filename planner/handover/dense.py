"""The baseline the NLP is measured against: a dense grid over the helper's joints.

Every grid hold is posed through the helper's forward kinematics; at each, the working arm's
exact IK (:func:`planner.approach.best_approaches`) gives its configuration per target;
holds whose targets are all within ``max_error_deg`` (default: each target's tolerance,
which is looser than the NLP's exact targets) are scored with the NLP's own objective
(:func:`hold_objective`), and the best is kept.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from planner.analytic import planar_arm
from planner.approach import best_approaches
from planner.handover.grasp import Grasp
from planner.handover.nlp import margin_objective, setup_nlp, setup_parameters
from planner.handover.setup import HandoverSetup

__all__ = ["DenseResult", "dense_search", "hold_objective"]


def _nlp_and_parameters(setup: HandoverSetup, grasp: Grasp, d_min: float, slots, selfs):
    return setup_nlp(setup), setup_parameters(setup, grasp, d_min, slots, selfs)


def hold_objective(
    setup: HandoverSetup,
    grasp: Grasp,
    q_helper: np.ndarray,
    q_working: np.ndarray,
    d_min: float = 0.005,
) -> float:
    """The NLP's objective of a hold (:func:`planner.handover.margin_objective` of its
    margins, evaluated by the NLP's own expressions); -inf when an arm or the part's
    obstacles go below the table, the arms' spheres come closer than ``d_min``, or an
    arm's own spheres do (its self pairs). The
    targets' exactness is not part of it (the caller checks that)."""
    from planner.handover.solve import hold_slots

    slots, _, selfs, _ = hold_slots(setup, q_helper, q_working)
    nlp, p = _nlp_and_parameters(setup, grasp, d_min, slots, selfs)
    x = np.concatenate([q_helper, np.asarray(q_working).reshape(-1), [0.0, 0.0]])
    j, c, t = (float(v) for v in nlp.margins(x, p))
    return -math.inf if t < -1e-9 else margin_objective(j, c)


@dataclass(frozen=True)
class DenseResult:
    """The best hold of the grid.

    Attributes:
        objective: its objective (-inf when no grid hold qualifies).
        q_helper: (5,) [rad] or None; q_working: (M, 5) or None; grasp: its variant.
        max_error_deg: the largest exact-IK approach error over its targets.
        points: grid holds evaluated; qualified: how many met the error limit.
        time_s: wall-clock time.
    """

    objective: float
    q_helper: np.ndarray | None
    q_working: np.ndarray | None
    grasp: Grasp | None
    max_error_deg: float
    points: int
    qualified: int
    time_s: float


def dense_search(
    setup: HandoverSetup,
    n: int,
    *,
    max_error_deg: float | None = None,
    d_min: float = 0.005,
    around: np.ndarray | None = None,
    half_width_deg: float = 5.0,
    grasps=None,
) -> DenseResult:
    """The best hold on an ``n``-per-joint grid over the helper's five joints, ends of each
    range included: the whole joint box, or with ``around`` (5,) [rad] the box of
    ``half_width_deg`` about it (inside the limits); both grasp variants, or ``grasps``.
    Each hold is scored by the working arm's exact-position approach error with the roll
    free: a target's jaw line is not scored (compare with a problem without one)."""
    t0 = time.perf_counter()
    h = setup.helper
    lo, hi = np.array(h.lower), np.array(h.upper)
    if around is not None:
        w = np.radians(half_width_deg)
        lo = np.maximum(lo, np.asarray(around, dtype=float) - w)
        hi = np.minimum(hi, np.asarray(around, dtype=float) + w)
    axes = [np.linspace(lo[j], hi[j], n) for j in range(5)]
    Q = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 5)
    M = len(setup.part_targets)
    arm = planar_arm(setup.working)
    best = (-math.inf, None, None, None, math.inf)
    qualified = 0
    grasps = setup.grasps if grasps is None else tuple(grasps)
    for grasp in grasps:
        Ts = setup.T_world_helper @ h.fk(Q) @ grasp.T_tool_part
        P = np.empty((len(Q) * M, 3))
        sets, tol = [], []
        for i in range(len(Q)):
            resolved = setup.resolve(Ts[i])
            for m, ti in enumerate(setup.part_targets):
                t = resolved[ti]
                P[i * M + m] = t.point
                sets.append(t.approach)
                tol.append(t.tolerance_deg if max_error_deg is None else max_error_deg)
        exact = best_approaches(arm, P, sets, seeds=False)
        err = np.array([math.degrees(e.error_rad) if e.reachable else math.inf for e in exact])
        ok = (err <= np.array(tol)).reshape(len(Q), M).all(axis=1)
        qualified += int(ok.sum())
        for i in np.flatnonzero(ok):
            qw = np.array([exact[i * M + m].q for m in range(M)])
            obj = hold_objective(setup, grasp, Q[i], qw, d_min)
            if obj > best[0]:
                best = (obj, Q[i].copy(), qw, grasp, float(err[i * M : (i + 1) * M].max()))
    return DenseResult(
        best[0],
        best[1],
        best[2],
        best[3],
        best[4],
        len(grasps) * len(Q),
        qualified,
        time.perf_counter() - t0,
    )
