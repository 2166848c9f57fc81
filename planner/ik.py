"""Exact weighted inverse kinematics: the CasADi NLP, its solvers, and the result.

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
import weakref
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from . import _kernels as K
from .analytic import PlanarArm, planar_arm
from .approach import ApproachSet, ExactApproach, best_approach
from .errors import InputError, SolverError
from .kinematics import fk_casadi, joint_frames
from .robot import Robot

__all__ = ["IKResult", "solve_ik", "build_ik_nlp", "DEFAULT_WEIGHTS"]

DEFAULT_WEIGHTS = (1000.0, 1.0)
"""(w_p [1/m^2], w_a): 1 mm of position costs as much as 1.8 deg of approach."""

_LIMIT_TOL = 1e-9
_MAX_COORDINATE = 1e6
_KKT_TOL = 1e-9
_BOX_STEPS = 6  # Newton steps for each box seed before the best few are kept
_BOX_KEEP = 6


@dataclass(frozen=True)
class IKResult:
    """The answer of :func:`solve_ik`.

    Attributes:
        q: (5,) joint angles [rad], LeRobot motor order.
        joint_names: the robot's names of those joints.
        tool_point: (3,) [m] and tool_axis (3,) attained, base frame.
        position_error_m: |p(q) - p*|.
        approach_error_rad: angle from the attained axis to the required set.
        lower_bound_rad: certified lower bound on the approach error with the tool point
            exactly on the target (inf when no configuration reaches it).
        exact_error_rad: the approach error attained with the tool point exactly on target.
        azimuth_error_rad: the part of the exact-position error that no pitch removes.
        reachable: whether the tool point can be put exactly on the target.
        pan_half_width_rad: how far the arm plane can turn either side of the radial
            direction with the tool point on the target.
        distance_to_reach_m: how far the target is from the closest reachable point
            (0 when reachable).
        active_limits: joints at a limit, as "name.min" / "name.max".
        status: "optimal", "out_of_reach" (the best the arm can do, the target being out of
            reach), or "inaccurate" (the optimality check did not pass; best verified
            answer).
        solver: "newton" or "ipopt".
        cost: the objective value.
        solve_time_s: wall time of the solve.
    """

    q: np.ndarray
    joint_names: tuple[str, ...]
    tool_point: np.ndarray
    tool_axis: np.ndarray
    position_error_m: float
    approach_error_rad: float
    lower_bound_rad: float
    exact_error_rad: float
    azimuth_error_rad: float
    reachable: bool
    pan_half_width_rad: float
    distance_to_reach_m: float
    active_limits: tuple[str, ...]
    status: str
    solver: str
    cost: float
    solve_time_s: float

    @property
    def approach_error_deg(self) -> float:
        return math.degrees(self.approach_error_rad)

    @property
    def lower_bound_deg(self) -> float:
        return math.degrees(self.lower_bound_rad)

    @property
    def position_error_mm(self) -> float:
        return 1000.0 * self.position_error_m


# ----------------------------------------------------------------------------- helpers

_ARMS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _arm(robot: Robot) -> PlanarArm:
    arm = _ARMS.get(robot)
    if arm is None:
        arm = planar_arm(robot)
        _ARMS[robot] = arm
    return arm


def _vec3(v, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.isfinite(a).all():
        raise InputError(f"{name} must be three finite numbers, got {v!r}")
    if float(np.abs(a).max()) > _MAX_COORDINATE:  # squares overflow to inf beyond ~1e154
        raise InputError(f"{name} {a.tolist()} is too large; coordinates are at most 1e6")
    return a


def _as_set(approach) -> ApproachSet:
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


# ----------------------------------------------------------------------- the NLP itself


def build_ik_nlp(robot: Robot, exact_position: bool = False) -> dict:
    """The weighted IK problem as a CasADi NLP with parameters.

    Parameters ``P`` (16,): p* (3), a* (3), x* (3), q_ref (5), then w_p, w_a... packed as
    ``[p*, a*, x*, q_ref, w_p, w_a, w_r, w_q]`` (17 values in all). In exact mode the
    constraint ``p(q) - p* = 0`` is added and w_p is unused.

    Returns:
        dict with ``nlp`` (x, p, f, g), ``lbg``/``ubg`` and the bounds ``lbx``/``ubx``.
    """
    f = fk_casadi(robot.chain)
    q = ca.SX.sym("q", 5)
    P = ca.SX.sym("P", 17)
    T = f(q)
    p, a, x = T[:3, 3], T[:3, 2], T[:3, 0]
    ps, as_, xs, qref = P[0:3], P[3:6], P[6:9], P[9:14]
    wp, wa, wr, wq = P[14], P[15], P[16], 0
    cost = wa * ca.sumsqr(a - as_) + wr * ca.sumsqr(x - xs)
    nlp = {"x": q, "p": P}
    if exact_position:
        nlp["g"] = p - ps
        lbg = ubg = np.zeros(3)
    else:
        cost = cost + wp * ca.sumsqr(p - ps)
        lbg = ubg = np.zeros(0)
    del wq, qref
    nlp["f"] = cost
    return {
        "nlp": nlp,
        "lbg": lbg,
        "ubg": ubg,
        "lbx": robot.lower.copy(),
        "ubx": robot.upper.copy(),
    }


_IPOPT: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


IPOPT_OPTIONS: dict[str, Any] = {
    "ipopt.print_level": 0,
    "print_time": 0,
    "ipopt.sb": "yes",
    "ipopt.tol": 1e-12,
    "ipopt.acceptable_tol": 1e-9,
    "ipopt.max_iter": 300,
    # IPOPT relaxes bounds by 1e-8 by default: its answers left the joint limits by up to
    # 3e-8 rad (and so beat the limits-respecting optimum by ~1e-8 in cost)
    "ipopt.bound_relax_factor": 0.0,
}
"""IPOPT's options for the IK NLP (read when a robot's solver is first built)."""


def _ipopt_solver(robot: Robot, exact_position: bool):
    cache = _IPOPT.setdefault(robot, {})
    if exact_position not in cache:
        prob = build_ik_nlp(robot, exact_position)
        opts = dict(IPOPT_OPTIONS)
        cache[exact_position] = (ca.nlpsol("ik", "ipopt", prob["nlp"], opts), prob)
    return cache[exact_position]


# ------------------------------------------------------------------ the Newton solver


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis with broadcasting (np.cross is slow on small
    arrays)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], -1)


def _terms(robot: Robot, Q: np.ndarray, ps, as_, xs, wp, wa, wr):
    """Cost, gradient and exact Hessian of the weighted cost for a batch Q (B, 5)."""
    F = joint_frames(robot.chain, Q)  # (B, 6, 4, 4)
    z = F[:, :5, :3, 2]  # joint axes
    o = F[:, :5, :3, 3]  # joint origins
    p = F[:, 5, :3, 3]
    a = F[:, 5, :3, 2]
    x = F[:, 5, :3, 0]
    rp, ra, rx = p - ps, a - as_, x - xs
    cost = wp * np.einsum("bi,bi->b", rp, rp) + wa * np.einsum("bi,bi->b", ra, ra)
    Jp = _cross(z, p[:, None, :] - o)  # (B, 5, 3): column i is dp/dq_i
    Ja = _cross(z, a[:, None, :])
    grad = 2 * wp * np.einsum("bij,bj->bi", Jp, rp) + 2 * wa * np.einsum("bij,bj->bi", Ja, ra)
    # second-order terms: for i <= j, d2v/dq_i dq_j = z_i x (dv/dq_j), so
    # r . d2v/dq_i dq_j = (r x z_i) . dv/dq_j.
    Sp = np.einsum("bik,bjk->bij", _cross(rp[:, None, :], z), Jp)
    Sa = np.einsum("bik,bjk->bij", _cross(ra[:, None, :], z), Ja)
    iu = np.triu(np.ones((5, 5), bool))
    H = 2 * wp * (np.einsum("bik,bjk->bij", Jp, Jp)) + 2 * wa * np.einsum("bik,bjk->bij", Ja, Ja)
    S = 2 * wp * Sp + 2 * wa * Sa
    S = np.where(iu, S, np.swapaxes(S, 1, 2))
    H = H + S
    if wr > 0:
        Jx = _cross(z, x[:, None, :])
        cost = cost + wr * np.einsum("bi,bi->b", rx, rx)
        grad = grad + 2 * wr * np.einsum("bij,bj->bi", Jx, rx)
        Sx = np.einsum("bik,bjk->bij", _cross(rx[:, None, :], z), Jx)
        Sx = np.where(iu, Sx, np.swapaxes(Sx, 1, 2))
        H = H + 2 * wr * (np.einsum("bik,bjk->bij", Jx, Jx) + Sx)
    return cost, grad, H


def _cost(robot, Q, ps, as_, xs, wp, wa, wr):
    F = joint_frames(robot.chain, Q)
    p, a, x = F[:, 5, :3, 3], F[:, 5, :3, 2], F[:, 5, :3, 0]
    c = wp * np.sum((p - ps) ** 2, 1) + wa * np.sum((a - as_) ** 2, 1)
    if wr > 0:
        c = c + wr * np.sum((x - xs) ** 2, 1)
    return c


def _projected_gradient(g, Q, lo, hi):
    at_lo = (Q <= lo + _LIMIT_TOL) & (g > 0)
    at_hi = (Q >= hi - _LIMIT_TOL) & (g < 0)
    return np.where(at_lo | at_hi, 0.0, g)


def _newton(robot, Q, ps, as_, xs, wp, wa, wr, iters=60):
    """Projected Newton with exact Hessian and backtracking, on a batch of seeds
    (compiled: :func:`planner._kernels.newton`).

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


def _ipopt(robot, Q, ps, as_, xs, wp, wa, wr, exact_position=False):
    solver, prob = _ipopt_solver(robot, exact_position)
    P = np.concatenate([ps, as_, xs, np.zeros(5), [wp, wa, wr]])
    out_q, out_c, out_ok = [], [], []
    for q0 in Q:
        sol = solver(x0=q0, p=P, lbx=prob["lbx"], ubx=prob["ubx"], lbg=prob["lbg"], ubg=prob["ubg"])
        st = solver.stats()
        out_q.append(np.array(sol["x"]).reshape(-1))
        out_c.append(float(sol["f"]))
        out_ok.append(bool(st.get("success", False)))
    return np.array(out_q), np.array(out_c), np.array(out_ok)


_AIM: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_CORNERS = np.array(np.meshgrid(*[(0.0, 1.0)] * 3, indexing="ij")).reshape(3, -1).T


def _aim_table(robot: Robot) -> tuple[np.ndarray, ...]:
    """Per robot: pan samples over the range, the azimuth of the tool point about the pan
    axis at each with the flex joints at zero, the pan axis point, a coarse spread of
    flex postures (64, 3) and the flex-limit corner postures (8, 5)."""
    table = _AIM.get(robot)
    if table is None:
        lo, hi = robot.lower, robot.upper
        pan_pt = _arm(robot).A0[:3, 3]
        pans = np.linspace(lo[0], hi[0], 73)
        Q = np.zeros((len(pans), 5))
        Q[:, 0] = pans
        pos = robot.fk_position_axis(Q)[0] - pan_pt
        azimuth = np.arctan2(pos[:, 1], pos[:, 0])
        fr = np.linspace(0.15, 0.85, 4)
        grid = np.array(np.meshgrid(fr, fr, fr, indexing="ij")).reshape(3, -1).T
        flex = lo[1:4] + grid * (hi[1:4] - lo[1:4])
        corners = np.empty((len(_CORNERS), 5))  # the flex-limit corners, pan filled later
        corners[:, 0] = 0.0
        corners[:, 1:4] = lo[1:4] + _CORNERS * (hi[1:4] - lo[1:4])
        corners[:, 4] = 0.5 * (lo[4] + hi[4])
        table = (pans, azimuth, pan_pt, flex, corners)
        _AIM[robot] = table
    return table


def _aimed_pan(robot: Robot, p: np.ndarray) -> float:
    """The pan sample (of 73 over the range) that puts the tool point at zero flex closest
    in azimuth to the target (model-agnostic)."""
    pans, azimuth, pan_pt = _aim_table(robot)[:3]
    return K.aimed_pan(pans, azimuth, math.atan2(p[1] - pan_pt[1], p[0] - pan_pt[0]))


def _spread_seeds(robot: Robot, p: np.ndarray) -> np.ndarray:
    """Postures aimed at the target's azimuth: a coarse spread over the flex joints."""
    flex = _aim_table(robot)[3]
    seeds = np.zeros((len(flex), 5))
    seeds[:, 0] = _aimed_pan(robot, p)
    seeds[:, 1:4] = flex
    seeds[:, 4] = 0.5 * (robot.lower[4] + robot.upper[4])
    return seeds


_BOX: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _box_seeds(robot: Robot, n: int = 24) -> np.ndarray:
    """n fixed quasi-random configurations (Halton) over the joint box, the pan's limits
    included."""
    cache = _BOX.setdefault(robot, {})
    if n not in cache:
        from scipy.stats import qmc

        u = qmc.Halton(d=5, scramble=False).random(n + 1)[1:]
        u[: n // 8, 0] = 0.0  # a few at each pan limit
        u[n // 8 : n // 4, 0] = 1.0
        cache[n] = robot.lower + u * (robot.upper - robot.lower)
    return cache[n]


_BOX_HALTON = 8  # quasi-random box seeds of the weighted solve


def _box_and_corners(robot: Robot, p: np.ndarray) -> np.ndarray:
    """The weighted solve's spread over the joint box, one (32, 5) array: eight
    quasi-random configurations, the eight flex corners aimed at p, and the sixteen
    corners of the pan and flex box (roll at mid-range).

    The flex corners have shoulder_lift, elbow_flex and wrist_flex each at a limit: where
    those joints meet their limits together the exact-position configurations can be a
    single isolated pose, which no sampling of the arm plane finds (the weighted solve
    from here does). Far from what the arm can do, the optimum has most joints at a limit
    (pan, shoulder_lift, elbow_flex and wrist_flex all four, 40 mm and 45 deg off, in
    one of 1,200 random problems), the basins the box corners start in: with them in
    place of sixteen more quasi-random seeds the planner's cost was never above
    120-start L-BFGS-B's on those 1,200 (above it on two without them).
    """
    box = _BOX_CORNERS.get(robot)
    if box is None:
        lo, hi = robot.lower, robot.upper
        bits = np.array(np.meshgrid(*[(0.0, 1.0)] * 4, indexing="ij")).reshape(4, -1).T
        full = np.empty((len(bits), 5))
        full[:, :4] = lo[:4] + bits * (hi[:4] - lo[:4])
        full[:, 4] = 0.5 * (lo[4] + hi[4])
        box = np.vstack([_box_seeds(robot, _BOX_HALTON), _aim_table(robot)[4], full])
        _BOX_CORNERS[robot] = box
    box = box.copy()
    box[_BOX_HALTON : _BOX_HALTON + len(_CORNERS), 0] = _aimed_pan(robot, p)
    return box


_BOX_CORNERS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_TABLE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_TABLE_SIZE = 4096  # configurations in the per-robot table the scan ranks
_SCAN_KEEP = 4  # distinct table configurations added to the box spread
_SCAN_SEP = 0.5  # [rad] how far apart (largest pan/flex difference) they must be


def _table(robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per robot: _TABLE_SIZE quasi-random configurations (Halton) over the joint box,
    with their tool points and axes."""
    table = _TABLE.get(robot)
    if table is None:
        from scipy.stats import qmc

        u = qmc.Halton(d=5, scramble=False).random(_TABLE_SIZE + 1)[1:]
        Q = np.ascontiguousarray(robot.lower + u * (robot.upper - robot.lower))
        pos, axes = K.tool_point_axis(np.ascontiguousarray(robot.chain.A), Q)
        table = (Q, pos, axes)
        _TABLE[robot] = table
    return table


def _global_seeds(robot: Robot, p: np.ndarray, axis: np.ndarray, wp: float, wa: float):
    """The starting points that look for the weighted optimum away from the
    exact-position branches: the box spread, the corner postures, and the few distinct
    configurations of a per-robot table of least cost for this target and axis (on 600
    random problems against 120-start L-BFGS-B the table's picks found the two optima
    the box spread alone missed: pan, shoulder_lift and wrist_flex at limits, the tool
    point 3-9 mm off)."""
    Dq, Dp, Da = _table(robot)
    picks = K.scan_seeds(
        Dq,
        Dp,
        Da,
        p,
        np.ascontiguousarray(axis, dtype=float),
        wp,
        wa,
        _SCAN_KEEP,
        _SCAN_SEP,
        64,
    )
    return np.vstack([_box_and_corners(robot, p), picks])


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
    aset = _as_set(approach)
    wp, wa = _weights(weights)
    if solver not in ("auto", "ipopt", "newton"):
        raise InputError(f"unknown solver {solver!r}; use auto, ipopt or newton")
    wr = float(roll_weight)
    if not math.isfinite(wr) or wr < 0:
        raise InputError(f"roll weight must be finite and >= 0, got {roll_weight!r}")
    xs = aset.jaw if aset.jaw is not None else np.zeros(3)
    if aset.jaw is None:
        wr = 0.0
    arm = _arm(robot)
    ex = exact if exact is not None else best_approach(arm, p, aset)

    if exact_position:
        # the weighted optimum checks the analysis: it can put the tool point on the
        # target with a smaller error where the analysis's samples miss an isolated
        # feasible configuration (below), and it can be nearer when out of reach
        w = solve_ik(robot, p, aset, weights, roll_weight=roll_weight, solver=solver, exact=ex)
        ex = _corrected(robot, p, aset, ex, w.q)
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
        box = _global_seeds(robot, p, aset.axis, wp, wa)
        S = np.array(ex.seeds) if ex.reachable else _spread_seeds(robot, p)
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
    seeds = list(ex.seeds) if ex.reachable else list(_spread_seeds(robot, p))
    if solver != "ipopt":
        # the box spread: a few Newton steps each, and only the most promising few go on
        a_box = aset.nearest(aset.axis)
        box = _global_seeds(robot, p, a_box, wp, wa)
        Qb, cb, _ = _newton(robot, box, p, a_box, xs, wp, wa, wr, iters=_BOX_STEPS)
        seeds.extend(Qb[np.argsort(cb)[:_BOX_KEEP]])
    else:
        seeds.extend(_box_seeds(robot))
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
                qq, cc, okk = _ipopt(robot, Q[i : i + 1], p, targets[i], xs, wp, wa, wr)
                Qn[i], cn[i], kk[i] = qq[0], cc[0], 0.0 if okk[0] else 1.0
                used = "ipopt"
        if solver != "ipopt":  # an approach set (a single axis went the way above)
            for i in range(len(Q)):
                qq, cc, k1 = _newton(robot, Q[i : i + 1], p, targets[i], xs, wp, wa, wr)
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
    qq, _, okk = _ipopt(robot, Q[bad], p, axis, xs, wp, wa, wr)
    Q[bad] = qq
    kk[bad] = np.where(okk, 0.0, kk[bad])
    return "newton+ipopt"


def _finish(robot, p, aset, ex, Q, kk, used, t0, wp, wa) -> IKResult:
    """The best of the solved candidates Q (N, 5) (kk: their scaled optimality
    residuals) by the true cost, the distance to the approach set included."""
    j, v, pos, axes, dset = _pick(robot, p, aset, Q, wp, wa)
    ex = _with_verified(ex, Q, v, dset, axes)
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


def _pick(robot: Robot, p: np.ndarray, aset: ApproachSet, Q: np.ndarray, wp=1.0, wa=1.0):
    """Candidates Q (N, 5) scored (compiled :func:`planner._kernels.pick_weighted`): the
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


def _with_verified(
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


def _corrected(
    robot: Robot, p: np.ndarray, aset: ApproachSet, ex: ExactApproach, q: np.ndarray
) -> ExactApproach:
    """The exact-position answer ex corrected by one configuration q (5,)
    (:func:`_with_verified`)."""
    Q = np.asarray(q, dtype=float).reshape(1, 5)
    _, v, _, axes, dset = _pick(robot, p, aset, Q)
    return _with_verified(ex, Q, v, dset, axes)


def _nearest_q(robot: Robot, p: np.ndarray) -> np.ndarray:
    """The configuration whose tool point is closest to p (position only), from the
    aimed postures and the spread over the whole joint box."""
    seeds = np.vstack([_spread_seeds(robot, p), _box_seeds(robot)])
    Q, c, _ = _newton(robot, seeds, p, np.array([1.0, 0, 0]), np.zeros(3), 1.0, 1e-9, 0.0)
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
