"""How far the helper leaves the targets out of the working arm's reach: :func:`reach_gap`.

When the scan (:func:`planner.handover.handover_seeds`) finds no hold that brings every
target inside the working arm's reach, the figure the planner gives is measured on the
two arms themselves: over both arms' joints within their limits and both grasp variants,
with the held part's obstacle corners above the table,

    minimise    s
    subject to  |p_w(q_w[i]) - T_world_part(q_h) p_i|^2 <= s      for every target i
                z(corner) >= table height                         for the part's corners
                joint limits as bounds

so ``sqrt(s)`` is the largest distance [m] between a target and the working arm's tool
point, at the hold that makes it least. A CasADi NLP (:func:`build_reach_nlp`), solved by
IPOPT from the scan's nearest holds (:attr:`planner.handover.SeedScan.nearest_holds`),
the working arm at each start at its configuration nearest each target (exact-position
:func:`planner.ik.solve_ik_batch`, out of reach: nearest the target). The approach, the
arms' collisions and the arms' own clearance of the table are not counted: the figure is
the reach alone, so no hold does better.

The scan's own test (:class:`planner.handover.WorkingReach`) is conservative and on its
grid of holds only: on ``problems/handover_out_of_reach.toml`` it puts the nearest
scanned hold 11 mm beyond the reach, where the arms leave 2.5 mm. When this NLP closes
the gap (a hold between the grid's holds), :func:`planner.handover.plan_handover` starts
the hand-over NLP from its answer.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from planner.handover.grasp import Grasp
from planner.handover.setup import HandoverSetup
from planner.kinematics import fk_casadi
from planner.model import Robot

__all__ = ["REACH_IPOPT_OPTIONS", "ReachGap", "ReachNLP", "build_reach_nlp", "reach_gap"]

REACH_IPOPT_OPTIONS: dict[str, Any] = {
    "ipopt.print_level": 0,
    "print_time": 0,
    "ipopt.sb": "yes",
    "ipopt.tol": 1e-12,
    "ipopt.constr_viol_tol": 1e-12,
    "ipopt.max_iter": 200,
    "ipopt.bound_relax_factor": 0.0,
}
"""IPOPT's options for the reach NLP (s is a distance squared: 1e-12 is a micrometre)."""

_STARTS = 4  # IPOPT runs, from the starts whose working arm is nearest its targets


@dataclass(frozen=True, eq=False)
class ReachNLP:
    """A built reach NLP.

    Attributes:
        solver: the CasADi ``nlpsol`` (IPOPT); variables ``[q_h (5), q_w (5 M), s]``,
            parameters ``[T_world_helper (16), T_tool_part (16), table height, points
            (3 M), corners (3 C)]`` (matrices column by column).
        lbg, ubg: (G,) the constraints' bounds.
        n_targets, n_corners: M and C.
    """

    solver: Any
    lbg: np.ndarray
    ubg: np.ndarray
    n_targets: int
    n_corners: int


def build_reach_nlp(working: Robot, helper: Robot, n_targets: int, n_corners: int) -> ReachNLP:
    """Build the reach NLP of the module docstring for M = ``n_targets`` targets on the
    part and C = ``n_corners`` corners of its obstacles."""
    M, C = int(n_targets), int(n_corners)
    x = ca.SX.sym("x", 5 + 5 * M + 1)
    p = ca.SX.sym("p", 16 + 16 + 1 + 3 * M + 3 * C)
    fh, fw = fk_casadi(helper.chain, "helper_fk"), fk_casadi(working.chain, "working_fk")
    T_wh = ca.reshape(p[0:16], 4, 4)
    T_tp = ca.reshape(p[16:32], 4, 4)
    table = p[32]
    T_wp = T_wh @ fh(x[0:5]) @ T_tp
    T_ww = ca.SX(np.asarray(working.T_world_base))
    s = x[5 + 5 * M]
    g, lbg, ubg = [], [], []
    for i in range(M):
        tool = (T_ww @ fw(x[5 + 5 * i : 10 + 5 * i]))[:3, 3]
        target = (T_wp @ ca.vertcat(p[33 + 3 * i : 36 + 3 * i], 1.0))[:3]
        g.append(ca.sumsqr(tool - target) - s)
        lbg.append(-ca.inf)
        ubg.append(0.0)
    for k in range(C):
        corner = T_wp @ ca.vertcat(p[33 + 3 * M + 3 * k : 36 + 3 * M + 3 * k], 1.0)
        g.append(corner[2] - table)
        lbg.append(0.0)
        ubg.append(ca.inf)
    nlp = {"x": x, "p": p, "f": s, "g": ca.vertcat(*g)}
    solver = ca.nlpsol("handover_reach", "ipopt", nlp, dict(REACH_IPOPT_OPTIONS))
    return ReachNLP(solver, np.array(lbg, dtype=float), np.array(ubg, dtype=float), M, C)


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _cached(setup: HandoverSetup) -> ReachNLP:
    per_chain = _CACHE.setdefault(setup.working.chain, {})
    key = (setup.helper.chain.A.tobytes(), len(setup.part_targets), len(setup.part_corners))
    if key not in per_chain:
        per_chain[key] = build_reach_nlp(setup.working, setup.helper, key[1], key[2])
    return per_chain[key]


@dataclass(frozen=True)
class ReachGap:
    """How far out of the working arm's reach the helper leaves the targets, at best.

    Attributes:
        distance_m: the largest distance of a target from the working arm's tool point
            at the best hold [m] (0 up to the solver's tolerance: a hold brings every
            target within reach).
        q_helper: (5,) that hold [rad].
        q_working: (M, 5) the working arm's configuration nearest each target there [rad].
        grasp: the grasp variant of that hold.
        starts: IPOPT runs.
        converged: of those, how many converged.
    """

    distance_m: float
    q_helper: np.ndarray
    q_working: np.ndarray
    grasp: Grasp
    starts: int
    converged: int


def _column_major(T: np.ndarray) -> np.ndarray:
    return np.asarray(T, dtype=float).reshape(-1, order="F")


def _distance(setup: HandoverSetup, grasp: Grasp, qh: np.ndarray, qw: np.ndarray) -> float:
    """The largest target-to-tool distance [m] of a configuration, by forward kinematics."""
    T_wp = setup.T_world_part(qh, grasp)
    targets = setup.part_points @ T_wp[:3, :3].T + T_wp[:3, 3]
    tools = (np.asarray(setup.working.T_world_base) @ setup.working.fk(qw))[:, :3, 3]
    return float(np.linalg.norm(tools - targets, axis=1).max())


def reach_gap(setup: HandoverSetup, starts: list[tuple[Grasp, np.ndarray]]) -> ReachGap | None:
    """The least, over holds, of the largest distance between a target on the part and
    the working arm's reach (see the module docstring).

    Args:
        setup: the problem.
        starts: (grasp variant, helper configuration (5,) [rad]) pairs to start from
            (the scans' :attr:`~planner.handover.SeedScan.nearest_holds`).

    Returns:
        The best answer, its figures checked by forward kinematics of both arms (numpy);
        None without starts.
    """
    from planner.ik import solve_ik_batch

    if not starts:
        return None
    M = len(setup.part_targets)
    w = setup.working
    # the working arm nearest each target at every start, in one batch
    points, sets = [], []
    for grasp, qh in starts:
        resolved = setup.resolve(setup.T_world_part(qh, grasp))
        for ti in setup.part_targets:
            points.append(resolved[ti].point)
            sets.append(resolved[ti].approach)
    ik = solve_ik_batch(w, np.array(points), sets, exact_position=True)
    qw_all = np.asarray(ik.q, dtype=float).reshape(len(starts), M, 5)
    far = np.asarray(ik.distance_to_reach_m, dtype=float).reshape(len(starts), M).max(axis=1)
    nlp = _cached(setup)
    lbx = np.concatenate([setup.helper.lower, np.tile(w.lower, M), [0.0]])
    ubx = np.concatenate([setup.helper.upper, np.tile(w.upper, M), [np.inf]])
    best: tuple[float, np.ndarray, np.ndarray, Grasp] | None = None
    runs = converged = 0
    for k in np.argsort(far, kind="stable")[:_STARTS]:
        grasp, qh = starts[int(k)]
        qw = qw_all[int(k)]
        candidates = [(np.asarray(qh, dtype=float), qw)]  # the start itself stands too
        par = np.concatenate(
            [
                _column_major(setup.T_world_helper),
                _column_major(grasp.T_tool_part),
                [setup.table_height],
                setup.part_points.reshape(-1),
                setup.part_corners.reshape(-1),
            ]
        )
        d0 = _distance(setup, grasp, qh, qw)
        x0 = np.concatenate([qh, qw.reshape(-1), [d0 * d0]])
        sol = nlp.solver(
            x0=np.clip(x0, lbx, ubx), p=par, lbx=lbx, ubx=ubx, lbg=nlp.lbg, ubg=nlp.ubg
        )
        runs += 1
        converged += bool(nlp.solver.stats().get("success", False))
        x = np.clip(np.array(sol["x"]).reshape(-1), lbx, ubx)
        candidates.append((x[:5], x[5 : 5 + 5 * M].reshape(M, 5)))
        for qh_c, qw_c in candidates:
            T_wp = setup.T_world_part(qh_c, grasp)
            low = setup.part_corners @ T_wp[2, :3] + T_wp[2, 3] - setup.table_height
            if len(low) and float(low.min()) < -1e-9:
                continue  # the part through the table: not a hold
            d = _distance(setup, grasp, qh_c, qw_c)
            if best is None or d < best[0]:
                best = (d, qh_c.copy(), qw_c.copy(), grasp)
    if best is None:
        return None
    d, qh, qw, grasp = best
    return ReachGap(d if math.isfinite(d) else math.inf, qh, qw, grasp, runs, converged)
