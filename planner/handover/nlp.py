"""The hand-over problem as a CasADi NLP, and IPOPT on it.

Variables ``x = [q_h (5), q_w[0] (5), ..., q_w[M-1] (5), t_j, t_c]``: the helper's joints,
the working arm's joints at each of the M targets on the held part, and two epigraph
variables. With ``T_world_part(q_h) = T_world_helper T_helper_tool(q_h) T_tool_part``,

    maximise    t_j + W_C t_c  (- a small pull of every joint towards its middle)
    subject to  p_w(q_w[i]) = T_world_part(q_h) p_i                  (tool point on target)
                a_w(q_w[i]) in the approach set of target i, turned with the part:
                    one axis c:  a . u = 0, a . v = 0, a . c >= 0     (u, v ⊥ c)
                    with a jaw line j too: also x . w = 0  (x the tool x, w = c × j)
                    symmetric:   a . c = cos(theta)
                    cone:        a . c >= cos(half angle)
                t_j <= (q - lower) / (upper - lower), t_j <= (upper - q) / (upper - lower)
                                                 for every joint of both arms, every target
                |s_h - s_w| - r_h - r_w - d_min >= CLEARANCE_SCALE t_c,   0 <= t_c <= 1
                                                 for every pair of collision spheres
                z(s) - r >= table height for the spheres past each shoulder, and the
                held part's obstacle corners above the table
                |s_a - s_b| - r_a - r_b >= SELF_CLEARANCE_M for an arm's own self pairs
                joint limits as bounds.

The sphere pairs enter through slots (parameters: which frame, which centre): the
N_SLOTS closest pairs between the arms per target and the N_SELF closest self pairs per
arm configuration, chosen at the start and renewed at the answer until no other pair is
too close (:func:`planner.handover.solve_nlp`).

t_j is the smallest joint margin (a fraction of each joint's range, at most 0.5), t_c the
arms' sphere clearance beyond ``d_min``, counted up to ``CLEARANCE_SCALE``. Numbers that
change between problems (the poses, the grasp, the targets, the limits) are parameters,
so one solver serves every problem with the same robots and target kinds.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from planner.approach import ApproachSet
from planner.handover.spheres import ArmSpheres
from planner.kinematics import joint_frames_casadi
from planner.model import Robot

__all__ = [
    "CLEARANCE_SCALE_M",
    "HANDOVER_IPOPT_OPTIONS",
    "W_CLEARANCE",
    "HandoverNLP",
    "N_SELF",
    "N_SLOTS",
    "SELF_CLEARANCE_M",
    "build_handover_nlp",
    "cached_nlp",
    "clearance_slots",
    "idle_slots",
    "margin_objective",
    "setup_nlp",
    "setup_parameters",
    "nlp_parameters",
    "self_slots_of",
    "set_kind",
]

W_CLEARANCE = 0.5
"""Weight of the clearance term t_c against the joint margin t_j."""
CLEARANCE_SCALE_M = 0.05
"""Clearance beyond d_min [m] that counts fully (t_c = 1); more earns nothing."""
REGULARISER = 1e-4
"""Weight of the pull of every joint towards the middle of its range."""

HANDOVER_IPOPT_OPTIONS: dict[str, Any] = {
    "ipopt.print_level": 0,
    "print_time": 0,
    "ipopt.sb": "yes",
    "ipopt.tol": 1e-9,
    "ipopt.constr_viol_tol": 1e-10,
    "ipopt.max_iter": 100,  # answers took 20-90 iterations; starts that fail take more
    "ipopt.bound_relax_factor": 0.0,
    # the starts are close to an answer already: a small first barrier parameter and the
    # adaptive update took 16-22 iterations instead of 20-30
    "ipopt.mu_strategy": "adaptive",
    "ipopt.mu_init": 1e-3,
    # MUMPS's own scaling and permutation of the tiny KKT system cost a tenth of a solve
    # and changed no answer of the shipped files
    "ipopt.mumps_permuting_scaling": 0,
    "ipopt.mumps_scaling": 0,
}
"""IPOPT's options for the hand-over NLP."""

_PER_TARGET = 17  # p (3), c (3), u (3), v (3), fixed (1), cos (1), w (3)
N_SLOTS = 12
"""Sphere pairs per target the NLP keeps apart: the closest ones at the start, renewed
from the answer until no other pair is closer (see :func:`clearance_slots`)."""
N_SELF = 4
"""The same for each arm's own self pairs, per configuration."""
SELF_CLEARANCE_M = 0.002
"""The gap an arm's own self pairs keep [m] (the one-arm planner asks for 1 mm)."""
_PER_SLOT = 19  # helper frame one-hot (6), centre (3), working one-hot (6), centre (3), radii


def _slot_centre(onehot, c, frames, T_world_base):
    """A slot's sphere centre in the world: frame ``onehot`` (base, joint 0..4) of an arm."""
    p = 0
    for w, F in zip(ca.vertsplit(onehot), frames, strict=True):
        p = p + w * (F[:3, :3] @ c + F[:3, 3])
    return T_world_base[:3, :3] @ p + T_world_base[:3, 3]


def set_kind(s: ApproachSet) -> str:
    """How an approach set enters the NLP: "axis" (one axis, roll free), "axis_jaw" (one
    axis and a jaw line), "symmetric" (a circle of axes) or "cone"."""
    if s.is_single_axis:
        return "axis" if s.jaw is None else "axis_jaw"
    if s.min_angle_rad == s.max_angle_rad:
        return "symmetric"
    return "cone"


@dataclass(frozen=True, eq=False)
class HandoverNLP:
    """A built hand-over NLP.

    Attributes:
        solver: the CasADi ``nlpsol`` (IPOPT).
        nlp: the problem itself: dict with x, p, f, g (CasADi SX).
        lbg, ubg: (G,) the constraints' bounds.
        kinds: the targets' set kinds.
        n_corners: held-part obstacle corners kept above the table.
        margins: CasADi function ``(x, p) -> (joint, clearance, table)``: the smallest
            joint margin (fraction of the range), the smallest sphere clearance beyond
            d_min [m] between the arms, and the smallest of the heights above the table
            and the self-clearances beyond SELF_CLEARANCE_M [m] of a configuration
            (the epigraph variables at their best for it are ``t_j = joint`` and
            ``t_c = clip(clearance / CLEARANCE_SCALE_M, 0, 1)``).
    """

    solver: Any
    nlp: dict
    lbg: np.ndarray
    ubg: np.ndarray
    kinds: tuple[str, ...]
    n_corners: int
    margins: Any

    @property
    def n_targets(self) -> int:
        return len(self.kinds)

    def bounds(self, working: Robot, helper: Robot) -> tuple[np.ndarray, np.ndarray]:
        """(lbx, ubx) of the variables: the joint limits, t_j free, 0 <= t_c <= 1."""
        lo = np.concatenate([helper.lower, np.tile(working.lower, self.n_targets), [-10.0, 0.0]])
        hi = np.concatenate([helper.upper, np.tile(working.upper, self.n_targets), [0.5, 1.0]])
        return lo, hi


def _pose(flat: ca.SX) -> ca.SX:
    """(4, 4) from 12 parameters: the rotation row by row, then the translation."""
    T = ca.SX.eye(4)
    for r in range(3):
        for c in range(3):
            T[r, c] = flat[3 * r + c]
        T[r, 3] = flat[9 + r]
    return T


def _flat(T: np.ndarray) -> np.ndarray:
    return np.concatenate([np.asarray(T)[:3, :3].reshape(-1), np.asarray(T)[:3, 3]])


def _centres(spheres: ArmSpheres, frames: list, T_world_base: ca.SX) -> list[ca.SX]:
    out = []
    for link, c in zip(spheres.link, spheres.centre, strict=True):
        p = ca.SX(np.append(c, 1.0))
        if link >= 0:
            p = frames[int(link)] @ p
        out.append((T_world_base @ p)[:3])
    return out


def build_handover_nlp(
    working: Robot,
    helper: Robot,
    working_spheres: ArmSpheres,
    helper_spheres: ArmSpheres,
    kinds: tuple[str, ...],
    n_corners: int,
) -> HandoverNLP:
    """Build the hand-over NLP (see the module docstring) for M = ``len(kinds)`` targets.

    Parameters ``p``, packed by :func:`nlp_parameters`: T_world_helper (12), T_tool_part
    (12), table height, d_min [m], the limits of both arms (20), then per target its point
    in the part frame, the set's centre c and two unit vectors u, v perpendicular to it
    (part frame, or world when fixed), the flag "fixed in the world" and the cosine of
    the set's angle (14), then the part's obstacle corners (3 each).
    """
    M = len(kinds)
    x = ca.SX.sym("x", 5 + 5 * M + 2)
    n_slots = N_SLOTS * _PER_SLOT * M
    n_self = N_SELF * _PER_SLOT * (M + 1)
    p = ca.SX.sym("p", 12 + 12 + 2 + 20 + _PER_TARGET * M + 3 * n_corners + n_slots + n_self)
    qh = x[0:5]
    tj, tc = x[5 + 5 * M], x[6 + 5 * M]
    T_wh = _pose(p[0:12])
    T_tp = _pose(p[12:24])
    table, dmin = p[24], p[25]
    lo_w, hi_w, lo_h, hi_h = p[26:31], p[31:36], p[36:41], p[41:46]
    off = 46

    Fh = joint_frames_casadi(helper.chain, qh)
    T_wp = T_wh @ Fh[5] @ T_tp
    R_wp = T_wp[:3, :3]
    sh = _centres(helper_spheres, Fh, T_wh)
    Fh_all = [ca.SX.eye(4), *Fh[:5]]
    T_ww = ca.SX(np.asarray(working.T_world_base))

    g, lbg, ubg = [], [], []
    joint_m, clear_m, table_m = [], [], []

    def add(expr, lo, hi):
        g.append(expr)
        lbg.append(lo)
        ubg.append(hi)

    def margins(q, lo, hi):
        for j in range(5):
            span = hi[j] - lo[j]
            for m in ((q[j] - lo[j]) / span, (hi[j] - q[j]) / span):
                joint_m.append(m)
                add(m - tj, 0.0, ca.inf)

    def above(expr):
        table_m.append(expr)
        add(expr, 0.0, ca.inf)

    margins(qh, lo_h, hi_h)
    for k, (link, c) in enumerate(zip(helper_spheres.link, sh, strict=True)):
        if link >= 1:
            above(c[2] - helper_spheres.radius[k] - table)
    corners = p[off + _PER_TARGET * M : off + _PER_TARGET * M + 3 * n_corners]
    slots = p[
        off + _PER_TARGET * M + 3 * n_corners : off + _PER_TARGET * M + 3 * n_corners + n_slots
    ]
    selfs = p[off + _PER_TARGET * M + 3 * n_corners + n_slots :]

    def self_apart(k0, frames, T):
        for k in range(N_SELF):
            sl = selfs[(k0 * N_SELF + k) * _PER_SLOT : (k0 * N_SELF + k + 1) * _PER_SLOT]
            d = ca.sqrt(
                ca.sumsqr(
                    _slot_centre(sl[0:6], sl[6:9], frames, T)
                    - _slot_centre(sl[9:15], sl[15:18], frames, T)
                )
                + 1e-12
            )
            above(d - sl[18] - SELF_CLEARANCE_M)

    self_apart(0, Fh_all, T_wh)
    for i in range(n_corners):
        pc = T_wp @ ca.vertcat(corners[3 * i : 3 * i + 3], 1.0)
        above(pc[2] - table)

    cost = 0.0
    for i, kind in enumerate(kinds):
        qw = x[5 + 5 * i : 10 + 5 * i]
        P = p[off + _PER_TARGET * i : off + _PER_TARGET * (i + 1)]
        pt, c, u, v, fixed, cosv, w = P[0:3], P[3:6], P[6:9], P[9:12], P[12], P[13], P[14:17]
        Fw = joint_frames_casadi(working.chain, qw)
        Fw_all = [ca.SX.eye(4), *Fw[:5]]
        T_tool = T_ww @ Fw[5]
        tool_p, a, jaw_x = T_tool[:3, 3], T_tool[:3, 2], T_tool[:3, 0]
        target = T_wp @ ca.vertcat(pt, 1.0)
        for r in range(3):
            add(tool_p[r] - target[r], 0.0, 0.0)

        def turned(w):
            return fixed * w + (1.0 - fixed) * (R_wp @ w)  # noqa: B023

        cw = turned(c)
        if kind in ("axis", "axis_jaw"):
            add(ca.dot(a, turned(u)), 0.0, 0.0)
            add(ca.dot(a, turned(v)), 0.0, 0.0)
            add(ca.dot(a, cw), 0.0, ca.inf)
            if kind == "axis_jaw":  # the jaw line along j: the tool x has no part along w
                add(ca.dot(jaw_x, turned(w)), 0.0, 0.0)
        elif kind == "symmetric":
            add(ca.dot(a, cw) - cosv, 0.0, 0.0)
        else:
            add(ca.dot(a, cw) - cosv, 0.0, ca.inf)
        margins(qw, lo_w, hi_w)
        sw = _centres(working_spheres, Fw, T_ww)
        for k, (link, cwk) in enumerate(zip(working_spheres.link, sw, strict=True)):
            if link >= 1:
                above(cwk[2] - working_spheres.radius[k] - table)
        self_apart(i + 1, Fw_all, T_ww)
        S = slots[i * N_SLOTS * _PER_SLOT : (i + 1) * N_SLOTS * _PER_SLOT]
        for k in range(N_SLOTS):
            sl = S[k * _PER_SLOT : (k + 1) * _PER_SLOT]
            ch = _slot_centre(sl[0:6], sl[6:9], Fh_all, T_wh)
            cw_ = _slot_centre(sl[9:15], sl[15:18], Fw_all, T_ww)
            d = ca.sqrt(ca.sumsqr(ch - cw_) + 1e-12)
            clear_m.append(d - sl[18] - dmin)
            add(clear_m[-1] - CLEARANCE_SCALE_M * tc, 0.0, ca.inf)
        mid = (lo_w + hi_w) / 2
        cost += ca.sumsqr((qw - mid) / (hi_w - lo_w))
    cost += ca.sumsqr((qh - (lo_h + hi_h) / 2) / (hi_h - lo_h))
    f = -(tj + W_CLEARANCE * tc) + REGULARISER * cost
    nlp = {"x": x, "p": p, "f": f, "g": ca.vertcat(*g)}
    solver = ca.nlpsol("handover", "ipopt", nlp, dict(HANDOVER_IPOPT_OPTIONS))
    margin_fn = ca.Function(
        "handover_margins",
        [x, p],
        [
            ca.mmin(ca.vertcat(*joint_m)),
            ca.mmin(ca.vertcat(*clear_m)),
            ca.mmin(ca.vertcat(*table_m)),
        ]
        if table_m
        else [ca.mmin(ca.vertcat(*joint_m)), ca.mmin(ca.vertcat(*clear_m)), ca.SX(np.inf)],
        ["x", "p"],
        ["joint", "clearance", "table"],
    )
    return HandoverNLP(
        solver=solver,
        nlp=nlp,
        lbg=np.array(lbg, dtype=float),
        ubg=np.array(ubg, dtype=float),
        kinds=tuple(kinds),
        n_corners=n_corners,
        margins=margin_fn,
    )


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def cached_nlp(
    working: Robot,
    helper: Robot,
    working_spheres: ArmSpheres,
    helper_spheres: ArmSpheres,
    kinds: tuple[str, ...],
    n_corners: int,
) -> HandoverNLP:
    """:func:`build_handover_nlp`, built once per pair of chains, target kinds and corner
    count (the limits and poses are parameters)."""
    per_chain = _CACHE.setdefault(working.chain, {})
    key = (id(helper.chain), helper.chain.A.tobytes(), tuple(kinds), int(n_corners))
    key += (working_spheres.centre.tobytes(), helper_spheres.centre.tobytes())
    if key not in per_chain:
        per_chain[key] = build_handover_nlp(
            working, helper, working_spheres, helper_spheres, kinds, n_corners
        )
    return per_chain[key]


def _basis(c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    h = np.array([1.0, 0.0, 0.0]) if abs(c[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = h - (h @ c) * c
    u /= np.linalg.norm(u)
    return u, np.cross(c, u)


def nlp_parameters(
    T_world_helper: np.ndarray,
    T_tool_part: np.ndarray,
    table_height: float,
    d_min: float,
    working: Robot,
    helper: Robot,
    points: np.ndarray,
    sets: tuple[ApproachSet, ...],
    fixed: np.ndarray,
    corners: np.ndarray,
    slots: np.ndarray | None = None,
    self_slots: np.ndarray | None = None,
) -> np.ndarray:
    """The parameter vector of :func:`build_handover_nlp`; ``slots`` (M, N_SLOTS, 19) from
    :func:`clearance_slots` and ``self_slots`` (M + 1, N_SELF, 19) from
    :func:`self_slots_of` (the helper's first; default: every slot idle)."""
    parts = [
        _flat(T_world_helper),
        _flat(T_tool_part),
        [table_height, d_min],
        working.lower,
        working.upper,
        helper.lower,
        helper.upper,
    ]
    for pt, s, fx in zip(points, sets, fixed, strict=True):
        c = np.asarray(s.centre, dtype=float)
        u, v = _basis(c)
        angle = s.max_angle_rad if set_kind(s) == "cone" else s.min_angle_rad
        w = np.zeros(3)
        if s.jaw is not None and s.is_single_axis:
            w = np.cross(c, s.jaw_for(c))
        parts += [pt, c, u, v, [1.0 if fx else 0.0, np.cos(angle)], w]
    parts.append(np.asarray(corners, dtype=float).reshape(-1))
    if slots is None:
        slots = idle_slots(len(sets))
    parts.append(np.asarray(slots, dtype=float).reshape(-1))
    if self_slots is None:
        self_slots = idle_slots(len(sets) + 1, N_SELF)
    parts.append(np.asarray(self_slots, dtype=float).reshape(-1))
    return np.concatenate([np.asarray(a, dtype=float).reshape(-1) for a in parts])


def margin_objective(joint: float, clearance_m: float) -> float:
    """The NLP's objective for a configuration's margins: ``t_j + W_C t_c`` with
    ``t_j = joint`` and ``t_c = clip(clearance / CLEARANCE_SCALE_M, 0, 1)``; -inf when
    the clearance is below d_min (the configuration is not allowed)."""
    if not np.isfinite(clearance_m) or clearance_m < -1e-9:
        return -np.inf
    return float(joint) + W_CLEARANCE * min(1.0, max(0.0, clearance_m / CLEARANCE_SCALE_M))


def idle_slots(n: int, per: int = N_SLOTS) -> np.ndarray:
    """(n, per, 19) slots that constrain nothing (their radii sum is -1e3 m)."""
    out = np.zeros((n, per, _PER_SLOT))
    out[:, :, 0] = out[:, :, 9] = 1.0
    out[:, :, 18] = -1e3
    return out


def clearance_slots(
    helper_spheres: ArmSpheres,
    working_spheres: ArmSpheres,
    gaps: np.ndarray,
) -> np.ndarray:
    """(N_SLOTS, 19) the slots of one target: the N_SLOTS sphere pairs with the smallest
    gaps (Kh, Kw) (:func:`planner.handover.spheres.pair_gaps`), closest first."""
    out = idle_slots(1)[0]
    flat = np.argsort(gaps, axis=None)[:N_SLOTS]
    for k, f in enumerate(flat):
        a, b = np.unravel_index(int(f), gaps.shape)
        if not np.isfinite(gaps[a, b]):
            break
        out[k, :] = 0.0
        out[k, 1 + int(helper_spheres.link[a])] = 1.0
        out[k, 6:9] = helper_spheres.centre[a]
        out[k, 9 + 1 + int(working_spheres.link[b])] = 1.0
        out[k, 15:18] = working_spheres.centre[b]
        out[k, 18] = helper_spheres.radius[a] + working_spheres.radius[b]
    return out


def self_slots_of(spheres: ArmSpheres, gaps: np.ndarray) -> np.ndarray:
    """(N_SELF, 19) the self slots of one arm configuration: its N_SELF self pairs with the
    smallest gaps (P,) (:func:`planner.handover.spheres.self_gaps`)."""
    out = idle_slots(1, N_SELF)[0]
    for k, f in enumerate(np.argsort(gaps)[:N_SELF]):
        a, b = spheres.self_pairs[int(f)]
        out[k, :] = 0.0
        out[k, 1 + int(spheres.link[a])] = 1.0
        out[k, 6:9] = spheres.centre[a]
        out[k, 9 + 1 + int(spheres.link[b])] = 1.0
        out[k, 15:18] = spheres.centre[b]
        out[k, 18] = spheres.radius[a] + spheres.radius[b]
    return out


def setup_nlp(setup) -> HandoverNLP:
    """The (cached) NLP of a :class:`~planner.handover.setup.HandoverSetup`: its two arms,
    their spheres, the kinds of its targets' approach sets and its part's corners."""
    return cached_nlp(
        setup.working,
        setup.helper,
        setup.working_spheres,
        setup.helper_spheres,
        tuple(set_kind(s) for s in setup.part_sets),
        len(setup.part_corners),
    )


def setup_parameters(
    setup,
    grasp,
    d_min: float,
    slots: np.ndarray | None = None,
    selfs: np.ndarray | None = None,
) -> np.ndarray:
    """:func:`nlp_parameters` of a hand-over setup, for one grasp (``grasp.T_tool_part``)."""
    return nlp_parameters(
        setup.T_world_helper,
        grasp.T_tool_part,
        setup.table_height,
        d_min,
        setup.working,
        setup.helper,
        setup.part_points,
        setup.part_sets,
        setup.fixed_in_world,
        setup.part_corners,
        slots,
        selfs,
    )
