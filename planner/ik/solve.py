"""Exact weighted inverse kinematics: the global solve, seeds to answer.

The problem, for a target tool point p* [m] and a required approach a* (unit):

    minimise    w_p |p(q) - p*|^2 + w_a |a(q) - a*|^2 + w_r |x(q) - x*|^2 + w_q |q - q_ref|^2
    subject to  lower <= q <= upper                     (and p(q) = p* in exact mode)

with p(q) the tool point, a(q) the tool (approach) axis and x(q) the jaw direction (tool x),
the last two terms optional. :func:`build_ik_nlp` builds it as a CasADi NLP; IPOPT solves it.
The default solver runs a projected Newton method with the exact Hessian of the same cost
on all seeds at once (a few hundred microseconds), checks the first-order optimality
conditions of the result, and hands any seed that does not pass to IPOPT.

Seeds come from the analytic branches (:mod:`planner.approach`): the best exact-position
configuration of every pan/roll/elbow branch, which is where the weighted optimum lies for
any target the arm can reach; for targets out of reach, from a fixed spread of postures
aimed at the target.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from planner.analytic import planar_arm
from planner.approach import ApproachSet, ExactApproach, best_approach
from planner.errors import InputError, SolverError
from planner.ik import kernels as K
from planner.ik.nlp import solve_ipopt
from planner.ik.result import DEFAULT_WEIGHTS, IKResult
from planner.ik.seeds import box_seeds, global_seeds, spread_seeds
from planner.model import Robot

__all__ = [
    "as_approach_set",
    "corrected_exact",
    "newton",
    "pick_candidates",
    "solve_ik",
    "with_verified",
]

_MAX_COORDINATE = 1e6


_KKT_TOL = 1e-9


_BOX_STEPS = 6  # Newton steps for each box seed before the best few are kept


_BOX_KEEP = 6


def _vec3(v, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.isfinite(a).all():
        raise InputError(f"{name} must be three finite numbers, got {v!r}")
    if float(np.abs(a).max()) > _MAX_COORDINATE:  # squares overflow to inf beyond ~1e154
        raise InputError(f"{name} {a.tolist()} is too large; coordinates are at most 1e6")
    return a


def as_approach_set(approach) -> ApproachSet:
    """An :class:`ApproachSet` as given, or the single axis of a vector (3,)."""
    if isinstance(approach, ApproachSet):
        return approach
    a = _vec3(approach, "approach axis")
    if np.linalg.norm(a) < 1e-12:
        raise InputError("approach axis must not be the zero vector")
    return ApproachSet.single(a)


def _weights(weights) -> tuple[float, float]:
    try:
        wp, wa = (float(w) for w in weights)
    except (TypeError, ValueError):
        raise InputError(f"weights must be two numbers WP WA, got {weights!r}") from None
    if not (math.isfinite(wp) and math.isfinite(wa)) or wp <= 0 or wa <= 0:
        raise InputError(f"weights must be finite and > 0, got {wp:g} {wa:g}")
    return wp, wa


def newton(robot, Q, ps, as_, xs, wp, wa, wr, iters=60):
    """Projected Newton with exact Hessian and backtracking, on a batch of seeds
    (compiled: :func:`planner.analytic.kernels.newton`).

    ps, as_, xs: (3,) or (B, 3) targets (one per seed allowed). Returns the final
    configurations (B, 5), their costs and their scaled first-order optimality residuals
    (the largest projected-gradient component divided by the sum of weights).
    """
    Q = np.ascontiguousarray(np.atleast_2d(np.asarray(Q, dtype=float)))
    B = len(Q)
    ps, as_, xs = (
        np.ascontiguousarray(np.broadcast_to(v, (B, 3)), dtype=float) for v in (ps, as_, xs)
    )
    return K.newton_many(
        np.ascontiguousarray(robot.chain.A),
        robot.lower,
        robot.upper,
        Q,
        ps,
        as_,
        xs,
        float(wp),
        float(wa),
        float(wr),
        iters,
        _KKT_TOL,
    )


def _active(robot: Robot, q: np.ndarray) -> tuple[str, ...]:
    out = []
    for name, v, lo, hi in zip(robot.joint_names, q, robot.lower, robot.upper, strict=True):
        if v <= lo + 1e-7:
            out.append(f"{name}.min")
        elif v >= hi - 1e-7:
            out.append(f"{name}.max")
    return tuple(out)


def solve_ik(
    robot: Robot,
    target,
    approach,
    weights=DEFAULT_WEIGHTS,
    *,
    exact_position: bool = False,
    roll_weight: float = 0.0,
    solver: str = "auto",
    exact: ExactApproach | None = None,
) -> IKResult:
    """The best configuration for a target point and a required approach.

    Args:
        robot: the arm.
        target: (3,) tool point [m], base frame.
        approach: a unit axis (3,) or an :class:`ApproachSet`.
        weights: (w_p, w_a) of the weighted cost; ignored in exact mode but for w_a.
        exact_position: put the tool point exactly on the target (hard constraint) and
            minimise the approach error alone.
        roll_weight: weight w_r of the jaw-direction term (needs an approach set with
            ``jaw``).
        solver: "auto" (Newton with exact Hessian on all seeds, IPOPT for any that fails
            the optimality check), "ipopt" (IPOPT from every seed), or "newton".
        exact: a precomputed :func:`best_approach` result for this target and set.

    Returns:
        IKResult. A target out of reach gives status "out_of_reach" with the distance.
    """
    t0 = time.perf_counter()
    p = _vec3(target, "target")
    aset = as_approach_set(approach)
    wp, wa = _weights(weights)
    if solver not in ("auto", "ipopt", "newton"):
        raise InputError(f"unknown solver {solver!r}; use auto, ipopt or newton")
    wr = float(roll_weight)
    if not math.isfinite(wr) or wr < 0:
        raise InputError(f"roll weight must be finite and >= 0, got {roll_weight!r}")
    xs = aset.jaw if aset.jaw is not None else np.zeros(3)
    if aset.jaw is None:
        wr = 0.0
    arm = planar_arm(robot)
    ex = exact if exact is not None else best_approach(arm, p, aset)

    if exact_position:
        # the weighted optimum checks the analysis: it can put the tool point on the
        # target with a smaller error where the analysis's samples miss an isolated
        # feasible configuration (below), and it can be nearer when out of reach
        w = solve_ik(robot, p, aset, weights, roll_weight=roll_weight, solver=solver, exact=ex)
        ex = corrected_exact(robot, p, aset, ex, w.q)
        if not ex.reachable:
            q_near = _nearest_q(robot, p)
            if w.position_error_m < np.linalg.norm(robot.fk_position_axis(q_near)[0] - p):
                q_near = w.q
            dist = float(np.linalg.norm(robot.fk_position_axis(q_near)[0] - p))
            return _result(robot, p, aset, ex, q_near, "out_of_reach", "newton", math.nan, t0, dist)
        return _result(robot, p, aset, ex, ex.q, "optimal", "analytic", math.nan, t0, 0.0)

    # the exact-position branches hold the optimum whenever it stays near the target; a
    # fixed spread over the whole joint box finds the basins where it does not (pan or
    # roll at a limit, the tool point far off)
    if solver != "ipopt" and aset.is_single_axis:
        # one compiled pass: the box spread's few steps, then the Newton solves
        box = global_seeds(robot, p, aset.axis, wp, wa)
        S = np.array(ex.seeds) if ex.reachable else spread_seeds(robot, p)
        Q, _, kk = K.weighted_seeds(
            np.ascontiguousarray(robot.chain.A),
            robot.lower,
            robot.upper,
            np.ascontiguousarray(S, dtype=float),
            box,
            p,
            np.ascontiguousarray(aset.axis, dtype=float),
            np.ascontiguousarray(xs, dtype=float),
            wp,
            wa,
            wr,
            _BOX_STEPS,
            _BOX_KEEP,
            60,
            _KKT_TOL,
        )
        used = "newton"
        if solver == "auto":
            used = _ipopt_fallback(robot, Q, kk, p, aset.axis, xs, wp, wa, wr, used)
        return _finish(robot, p, aset, ex, Q, kk, used, t0, wp, wa)
    seeds = list(ex.seeds) if ex.reachable else list(spread_seeds(robot, p))
    if solver != "ipopt":
        # the box spread: a few Newton steps each, and only the most promising few go on
        a_box = aset.nearest(aset.axis)
        box = global_seeds(robot, p, a_box, wp, wa)
        Qb, cb, _ = newton(robot, box, p, a_box, xs, wp, wa, wr, iters=_BOX_STEPS)
        seeds.extend(Qb[np.argsort(cb)[:_BOX_KEEP]])
    else:
        seeds.extend(box_seeds(robot))
    Q = np.array(seeds)
    a_star = aset.axis if aset.is_single_axis else None
    used = "newton"
    for _outer in range(8):
        if a_star is not None:
            targets = np.broadcast_to(a_star, Q.shape[:1] + (3,))
        else:  # sets: the nearest member of the set to each seed's axis
            axes = robot.fk_position_axis(Q)[1]
            targets = np.array([aset.nearest(ax) for ax in axes])
        Qn = np.empty_like(Q)
        cn = np.empty(len(Q))
        kk = np.empty(len(Q))
        for i in range(len(Q)):  # each seed has its own target axis in the set case
            if solver == "ipopt":
                qq, cc, okk = solve_ipopt(robot, Q[i : i + 1], p, targets[i], xs, wp, wa, wr)
                Qn[i], cn[i], kk[i] = qq[0], cc[0], 0.0 if okk[0] else 1.0
                used = "ipopt"
        if solver != "ipopt":  # an approach set (a single axis went the way above)
            for i in range(len(Q)):
                qq, cc, k1 = newton(robot, Q[i : i + 1], p, targets[i], xs, wp, wa, wr)
                Qn[i], cn[i], kk[i] = qq[0], cc[0], k1[0]
            if solver == "auto":  # IPOPT aims at the first failing seed's member of the set
                first_bad = int(np.argmax(kk > _KKT_TOL * 10))
                used = _ipopt_fallback(robot, Qn, kk, p, targets[first_bad], xs, wp, wa, wr, used)
        moved = np.max(np.abs(Qn - Q)) if len(Q) else 0.0
        Q = Qn
        if a_star is not None or moved < 1e-12:
            break
    return _finish(robot, p, aset, ex, Q, kk, used, t0, wp, wa)


def _ipopt_fallback(robot, Q, kk, p, axis, xs, wp, wa, wr, used: str) -> str:
    """Hand every Newton answer that fails the optimality check (kk) to IPOPT, in place;
    returns the solver name to report."""
    bad = kk > _KKT_TOL * 10
    if not bad.any():
        return used
    qq, _, okk = solve_ipopt(robot, Q[bad], p, axis, xs, wp, wa, wr)
    Q[bad] = qq
    kk[bad] = np.where(okk, 0.0, kk[bad])
    return "newton+ipopt"


def _finish(robot, p, aset, ex, Q, kk, used, t0, wp, wa) -> IKResult:
    """The best of the solved candidates Q (N, 5) (kk: their scaled optimality
    residuals) by the true cost, the distance to the approach set included."""
    j, v, pos, axes, dset = pick_candidates(robot, p, aset, Q, wp, wa)
    ex = with_verified(ex, Q, v, dset, axes)
    status = "optimal" if kk[j] <= _KKT_TOL * 10 else "inaccurate"
    r = pos[j] - p
    position_error = math.sqrt(float(r @ r))
    dist = 0.0
    if not ex.reachable:
        status = "out_of_reach" if status == "optimal" else status
        # the answer's own tool point is inside the reach, so the target is at most that
        # far from it: near the reach boundary the nearest-point search stalls where the
        # arm stretches (its Jacobian loses rank; it stopped 0.86 um short of a point the
        # weighted answer reached to 2e-11 m)
        dist = min(_distance_to_reach(robot, p), position_error)
    cost = wp * float(r @ r) + wa * (2.0 - 2.0 * math.cos(float(dset[j])))
    return _result(
        robot, p, aset, ex, Q[j], status, used, cost, t0, dist, pos[j], axes[j], float(dset[j])
    )


_ON_TARGET_M = 1e-10
"""A configuration whose tool point is this close to the target [m] counts as on it."""


def pick_candidates(robot: Robot, p: np.ndarray, aset: ApproachSet, Q: np.ndarray, wp=1.0, wa=1.0):
    """Candidates Q (N, 5) scored (compiled :func:`planner.analytic.kernels.pick_weighted`): the
    index of least weighted cost, the index of least approach error among those inside
    the limits with the tool point on the target (-1: none), their tool points, axes and
    distances to the approach set."""
    return K.pick_weighted(
        np.ascontiguousarray(robot.chain.A),
        robot.lower,
        robot.upper,
        np.ascontiguousarray(np.atleast_2d(Q), dtype=float),
        np.ascontiguousarray(p, dtype=float),
        float(aset.centre[0]),
        float(aset.centre[1]),
        float(aset.centre[2]),
        aset.min_angle_rad,
        aset.max_angle_rad,
        float(wp),
        float(wa),
        _ON_TARGET_M,
    )


def with_verified(
    ex: ExactApproach, Q: np.ndarray, v: int, dist: np.ndarray, axes: np.ndarray
) -> ExactApproach:
    """The exact-position answer, corrected by the configuration Q[v] (v from
    :func:`_pick`: inside the limits, the tool point on the target, the least approach
    error dist[v] of those) when it does better than the analysis found.

    The analysis samples pan and the arm plane's pitch, so a feasible set of measure zero
    escapes it: the stretched arm at the edge of the reach, or shoulder_lift, elbow_flex
    and wrist_flex all at a limit together (it reported 69.4 deg, "certified", for a
    pose the arm holds exactly). A certified lower bound never exceeds an error some
    configuration attains, so the bound comes down with it.
    """
    if v < 0:
        return ex
    e = float(dist[v])
    if ex.reachable and e >= ex.error_rad:
        return ex
    q = np.array(Q[v], dtype=float)
    return dataclasses.replace(
        ex,
        reachable=True,
        error_rad=e,
        lower_bound_rad=min(ex.lower_bound_rad, e),
        q=q,
        axis=axes[v].copy(),
        azimuth_error_rad=min(ex.azimuth_error_rad, e),
        seeds=(q.copy(), *ex.seeds),
    )


def corrected_exact(
    robot: Robot, p: np.ndarray, aset: ApproachSet, ex: ExactApproach, q: np.ndarray
) -> ExactApproach:
    """The exact-position answer ex corrected by one configuration q (5,)
    (:func:`_with_verified`)."""
    Q = np.asarray(q, dtype=float).reshape(1, 5)
    _, v, _, axes, dset = pick_candidates(robot, p, aset, Q)
    return with_verified(ex, Q, v, dset, axes)


def _nearest_q(robot: Robot, p: np.ndarray) -> np.ndarray:
    """The configuration whose tool point is closest to p (position only), from the
    aimed postures and the spread over the whole joint box."""
    seeds = np.vstack([spread_seeds(robot, p), box_seeds(robot)])
    Q, c, _ = newton(robot, seeds, p, np.array([1.0, 0, 0]), np.zeros(3), 1.0, 1e-9, 0.0)
    return Q[int(np.argmin(c))]


def _distance_to_reach(robot: Robot, p: np.ndarray) -> float:
    q = _nearest_q(robot, p)
    return float(np.linalg.norm(robot.fk_position_axis(q)[0] - p))


def _result(
    robot, p, aset, ex, q, status, solver, cost, t0, dist, pos=None, axis=None, error=None
) -> IKResult:
    if pos is None or axis is None:
        pos, axis = (
            v[0]
            for v in K.tool_point_axis(
                np.ascontiguousarray(robot.chain.A), np.array([q], dtype=float)
            )
        )
        error = None
    r = pos - p
    return IKResult(
        q=np.array(q, dtype=float),
        joint_names=robot.joint_names,
        tool_point=pos,
        tool_axis=axis,
        position_error_m=math.sqrt(float(r @ r)),
        approach_error_rad=float(aset.distance(axis)) if error is None else error,
        lower_bound_rad=float(ex.lower_bound_rad),
        exact_error_rad=float(ex.error_rad),
        azimuth_error_rad=float(ex.azimuth_error_rad),
        reachable=bool(ex.reachable),
        pan_half_width_rad=float(ex.pan_half_width_rad),
        distance_to_reach_m=float(dist),
        active_limits=_active(robot, q),
        status=status,
        solver=solver,
        cost=float(cost),
        solve_time_s=time.perf_counter() - t0,
    )


def _check_solver_error(ok: bool, message: str) -> None:
    if not ok:
        raise SolverError(message)
