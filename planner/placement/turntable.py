"""Turntable: the angle (and the set of angles) that makes every carried target exact.

Turning the turntable by ``D`` from the angle it shows now carries each workpiece about
the turntable's centre ``C``: in the workpiece's own frame the pan axis then sits at

    y(D) = y_c + R(-yaw0 - D) w,     w = c - C,  y_c = -R(-yaw0) (o0 - C)

(c: the pan axis, o0 and yaw0: the workpiece's pose now). Every target condition of
:mod:`planner.placement.fixture` is linear in ``y`` (radial distance and lateral offset)
or in ``|p - y|^2`` (top-down), so along the turn each is ``a + b cos D + c sin D >= 0``:
its solution set is found in closed form (two arccosines). Pan is linear in D for a
radial target. Intersecting those arcs over a target's conditions, taking the union over
its options and intersecting over the targets gives the feasible angles of the model.

The model's lateral band is the conservative middle of what the roll allows, so each end
of every interval is then moved to where exact feasibility really changes: bisection on
the exact-pose IK (:func:`planner.placement.reach.exact_pose`, every target, pan limits
included) between the closed-form end and a few degrees beyond it. The chosen angle is the
feasible one nearest the current angle, kept ``MARGIN_DEG`` inside its interval (or at the
middle of an interval narrower than twice that), verified with exact IK
(:func:`planner.approach.best_approach`).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from planner.errors import InputError, SolverError
from planner.model import Robot
from planner.placement.fixture import PAN_MARGIN_RAD, yaw_frame_check
from planner.placement.options import TargetOption, target_options
from planner.placement.reach import arm_frame, exact_pose
from planner.placement.results import SolverLog, TargetCheck, TurntableSolution
from planner.placement.verify import check_targets
from planner.problem import Problem, resolve_targets, robot_for
from planner.settings import PlacementStatus

__all__ = [
    "turntable_angles",
    "choose_turntable_angle",
    "exact_feasible",
    "MARGIN_DEG",
    "sinusoid_at_least",
]

MARGIN_DEG = 2.0
"""The chosen angle stays this far inside its feasible interval (when it is wide enough)."""

_REFINE_DEG = 4.0  # how far beyond a closed-form end the exact boundary is looked for
_REFINE_POINTS = 24
_REFINE_ROUNDS = 4  # 4 deg / 25**4: 1e-5 deg
_SCAN_DEG = 1.0  # exact scan step for intervals the closed form missed


def sinusoid_at_least(
    a: float, b: float, c: float, lo: float, hi: float
) -> list[tuple[float, float]]:
    """Sub-intervals of [lo, hi] where ``a + b cos x + c sin x >= 0`` (closed form).

    With ``b cos x + c sin x = A cos(x - phi)``: ``cos(x - phi) >= -a / A``.
    """
    A = math.hypot(b, c)
    if A < 1e-15:
        return [(lo, hi)] if a >= 0 else []
    r = -a / A
    if r <= -1:
        return [(lo, hi)]
    if r > 1:
        return []
    phi = math.atan2(c, b)
    half = math.acos(r)
    out = []
    # x - phi in [-half, half] + 2 pi k
    k0 = math.floor((lo - phi - half) / (2 * math.pi)) - 1
    k1 = math.ceil((hi - phi + half) / (2 * math.pi)) + 1
    for k in range(k0, k1 + 1):
        s, e = phi - half + 2 * math.pi * k, phi + half + 2 * math.pi * k
        s, e = max(s, lo), min(e, hi)
        if e > s:
            out.append((s, e))
    return _merge(out)


def _merge(iv):
    iv = sorted(iv)
    out: list[tuple[float, float]] = []
    for a, b in iv:
        if out and a <= out[-1][1] + 1e-12:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return out


def _intersect(A, B):
    out = []
    for a0, a1 in A:
        for b0, b1 in B:
            s, e = max(a0, b0), min(a1, b1)
            if e > s:
                out.append((s, e))
    return _merge(out)


class _Carried:
    """One target on a carried workpiece, with its options and the turn geometry."""

    def __init__(self, name, index, options, y_c, w, yaw0, resolved):
        self.name = name
        self.index = index
        self.options: list[TargetOption] = options
        self.y_c = y_c  # (2,)
        self.w = w  # (2,)
        self.yaw0 = yaw0
        self.resolved = resolved

    def y(self, D):
        D = np.asarray(D, dtype=float)
        a = -self.yaw0 - D
        c, s = np.cos(a), np.sin(a)
        wx, wy = self.w
        return np.stack([self.y_c[0] + c * wx - s * wy, self.y_c[1] + s * wx + c * wy], -1)

    def linear(self, v: np.ndarray) -> tuple[float, float, float]:
        """(a, b, c) with v . (p - y(D)) = a + b cos D + c sin D, less v . p (the caller
        adds it): v . y(D) = v . y_c + v . R(-yaw0 - D) w."""
        # R(-yaw0 - D) w = R(-D) R(-yaw0) w =: R(-D) u
        c0, s0 = math.cos(-self.yaw0), math.sin(-self.yaw0)
        u = np.array([c0 * self.w[0] - s0 * self.w[1], s0 * self.w[0] + c0 * self.w[1]])
        # R(-D) u = (cos D u0 + sin D u1, -sin D u0 + cos D u1)
        vb = v[0] * u[0] + v[1] * u[1]
        vc = v[0] * u[1] - v[1] * u[0]
        return float(v @ self.y_c), vb, vc


def turntable_angles(problem: Problem, robot: Robot | None = None):
    """The feasible turntable angles of the model (closed form), before refinement.

    Returns:
        (model dict, intervals in D [rad] relative to the current angle).
    """
    tt = problem.scene.turntable
    if tt is None:
        raise InputError(f"{problem.source}: no [scene.turntable]; nothing to turn")
    robot = robot or robot_for(problem)
    frame = arm_frame(robot)
    T_wb = robot.T_world_base
    yaw_wb = yaw_frame_check(T_wb, "the robot base")
    c_world = (T_wb @ np.array([*frame.pan_point, 0.0, 1.0]))[:2]
    C = np.array(tt.centre, dtype=float)
    resolved = resolve_targets(problem, robot)
    carried, fixed = [], []
    for t in resolved:
        if t.frame not in tt.carries:
            fixed.append(t)
            continue
        wp = problem.workpieces[t.frame]
        o0 = np.array([wp.x, wp.y])
        yaw0 = math.radians(wp.yaw_deg)
        T_base_F = np.asarray(t.T_base_frame)
        yaw_frame_check(T_base_F, f"workpiece {t.frame!r}")
        T_F_base = np.linalg.inv(T_base_F)
        pF = T_F_base[:3, :3] @ t.point + T_F_base[:3, 3]
        opts = target_options(
            robot,
            t.name,
            t.index,
            pF,
            t.approach.rotated(T_F_base[:3, :3]),
            float(t.point[2]),
            t.tolerance_rad,
            t.tolerance_m,
        )
        c0, s0 = math.cos(-yaw0), math.sin(-yaw0)
        Rm = np.array([[c0, -s0], [s0, c0]])
        y_c = -Rm @ (o0 - C)
        carried.append(_Carried(t.name, t.index, opts, y_c, c_world - C, yaw0, t))
    if not carried:
        raise InputError(
            f"{problem.source}: the turntable carries {', '.join(tt.carries)}, but no target "
            "is given in their frames"
        )
    lo = math.radians(tt.range_deg[0] - tt.angle_deg)
    hi = math.radians(tt.range_deg[1] - tt.angle_deg)
    model = {
        "robot": robot,
        "frame": frame,
        "yaw_world_base": yaw_wb,
        "carried": carried,
        "fixed": fixed,
        "range": (lo, hi),
        "turntable": tt,
    }
    total = [(lo, hi)]
    for ct in carried:
        total = _intersect(total, _target_intervals(model, ct))
    return model, total


def _option_intervals(model, ct: _Carried, opt: TargetOption):
    lo_r, hi_r = model["range"]
    lo, hi = opt.interval
    frame = model["frame"]
    if opt.kind == "radial":
        e, n, p = opt.e, opt.n, opt.point
        ae, be, ce = ct.linear(e)
        an, bn, cn = ct.linear(n)
        ep, np_ = float(e @ p), float(n @ p)
        bl, bh = opt.lateral_band
        # rho = ep - (ae + be cos D + ce sin D), l = np - (an + ...)
        conds = [
            (ep - ae - lo, -be, -ce),  # rho >= lo
            (hi - ep + ae, be, ce),  # rho <= hi
            (np_ - an - bl, -bn, -cn),  # l >= bl
            (bh - np_ + an, bn, cn),  # l <= bh
        ]
        out = [(lo_r, hi_r)]
        for a, b, c in conds:
            out = _intersect(out, sinusoid_at_least(a, b, c, lo_r, hi_r))
        # pan: pan(D) = pan_for_azimuth(az(e) + yaw0 + D - yaw_wb), slope pan_sign
        plo, phi = frame.pan_limits_rad
        az = math.atan2(e[1], e[0]) + ct.yaw0 - model["yaw_world_base"]
        base = az - frame.azimuth_mid_rad
        pans = []
        for k in range(-2, 3):  # every representative of the direction inside the range
            # pan = pan_mid + s (base + D + 2 pi k); need plo + m - off_lo <= pan <= phi - m - off_hi
            s = frame.pan_sign
            p_lo = plo + PAN_MARGIN_RAD - opt.pan_offset[0]
            p_hi = phi - PAN_MARGIN_RAD - opt.pan_offset[1]
            d1 = (p_lo - frame.pan_mid_rad) / s - base - 2 * math.pi * k
            d2 = (p_hi - frame.pan_mid_rad) / s - base - 2 * math.pi * k
            a, b = min(d1, d2), max(d1, d2)
            # pan_for_azimuth wraps to within pi of the middle
            a = max(a, -math.pi - base - 2 * math.pi * k)
            b = min(b, math.pi - base - 2 * math.pi * k)
            if b > a:
                pans.append((a, b))
        return _intersect(out, _merge(pans))
    # annulus: r^2 = |p - y|^2 = |p - y_c|^2 + |w|^2 - 2 (p - y_c) . R(-yaw0 - D) w
    p = opt.point
    d = p - ct.y_c
    _, b, c = ct.linear(d)  # d . R(-yaw0 - D) w = b cos D + c sin D
    r0 = float(d @ d + ct.w @ ct.w)
    out = _intersect(
        sinusoid_at_least(r0 - lo * lo, -2 * b, -2 * c, lo_r, hi_r),
        sinusoid_at_least(hi * hi - r0, 2 * b, 2 * c, lo_r, hi_r),
    )
    return out  # pan is checked by the exact refinement


def _target_intervals(model, ct: _Carried):
    out = []
    for opt in ct.options:
        out += _option_intervals(model, ct, opt)
    return _merge(out)


def exact_feasible(model, D: np.ndarray) -> np.ndarray:
    """Exact feasibility (every carried target, some option, pan inside its limits) at
    turns D (n,) [rad]."""
    D = np.atleast_1d(np.asarray(D, dtype=float))
    frame = model["frame"]
    plo, phi = frame.pan_limits_rad
    ok_all = np.ones(len(D), bool)
    for ct in model["carried"]:
        t = ct.resolved
        # the target and its set in the base frame after the turn: rotate about C by D
        tt = model["turntable"]
        C = np.array(tt.centre, dtype=float)
        robot = model["robot"]
        T_bw = np.linalg.inv(robot.T_world_base)
        T_wb = robot.T_world_base
        pw = T_wb[:3, :3] @ t.point + T_wb[:3, 3]
        c, s = np.cos(D), np.sin(D)
        rel = pw[:2] - C
        P = np.column_stack(
            [C[0] + c * rel[0] - s * rel[1], C[1] + s * rel[0] + c * rel[1], np.full(len(D), pw[2])]
        )
        Pb = P @ T_bw[:3, :3].T + T_bw[:3, 3]
        ok_t = np.zeros(len(D), bool)
        R_Fb = np.linalg.inv(np.asarray(t.T_base_frame))[:3, :3]
        R_bF0 = np.asarray(t.T_base_frame)[:3, :3]
        for opt in ct.options:
            aF = np.asarray(opt.axis, dtype=float)
            if opt.kind == "annulus" and not opt.reach.vertical:
                # the member that points along the arm plane: turn it towards the target
                pass
            a0 = R_bF0 @ aF
            A = np.column_stack(
                [c * a0[0] - s * a0[1], s * a0[0] + c * a0[1], np.full(len(D), a0[2])]
            )
            if opt.kind == "annulus" and not opt.reach.vertical:
                A = _annulus_axis(frame, Pb, opt)
            fr = [0.0] if not opt.reach.vertical else [-0.6, 0.0, 0.6]
            for f in fr:
                q, ok, _ = exact_pose(frame, Pb, A, f)
                pan_ok = (q[:, 0] >= plo) & (q[:, 0] <= phi)
                ok_t |= ok & pan_ok
        del R_Fb
        ok_all &= ok_t
    return ok_all


def _annulus_axis(frame, Pb, opt):
    """Axes (n, 3) of a band-about-the-vertical member turned to point along the arm
    plane through each target (its horizontal part radial)."""
    d = Pb[:, :2] - frame.pan_point
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    a = opt.axis
    h = math.hypot(a[0], a[1]) * (1.0 if opt.reach.axis_radial >= 0 else -1.0)
    return np.column_stack([h * d, np.full(len(d), a[2])])


def _refine(model, intervals, lo_r, hi_r):
    """Move every end to where exact feasibility changes (bisection, all ends at once),
    and add what an exact scan finds that the model missed."""
    step = math.radians(_SCAN_DEG)
    grid = np.arange(lo_r, hi_r + 1e-12, step)
    okg = exact_feasible(model, grid)
    found = []
    if okg.any():
        idx = np.nonzero(okg)[0]
        for r in np.split(idx, np.nonzero(np.diff(idx) > 1)[0] + 1):
            found.append((grid[r[0]], grid[r[-1]]))
    ivs = _merge(list(intervals) + found)
    if not ivs:
        return []
    mids = np.array([0.5 * (a + b) for a, b in ivs])
    keep = exact_feasible(model, mids)
    ivs = [iv for iv, k in zip(ivs, keep, strict=True) if k]
    if not ivs:
        return []
    mids = mids[keep]
    reach = math.radians(_REFINE_DEG)
    inside = np.array([v for a, b in ivs for v in (a, b)])
    outside = np.array([v for a, b in ivs for v in (max(lo_r, a - reach), min(hi_r, b + reach))])
    fin = exact_feasible(model, inside)
    fout = exact_feasible(model, outside)
    # an end the exact test rejects: bracket it from the interval's middle instead
    a = np.where(fin, inside, np.repeat(mids, 2))
    b = np.where(fin, outside, inside)
    todo = ~(fin & fout)
    k = _REFINE_POINTS
    frac = np.arange(1, k + 1) / (k + 1)
    for _ in range(_REFINE_ROUNDS):  # k points per bracket per round, every end at once
        pts = a[:, None] + (b - a)[:, None] * frac[None, :]
        okp = exact_feasible(model, pts.reshape(-1)).reshape(pts.shape)
        # the first infeasible sample going out from a (a stays feasible)
        bad = ~okp
        first = np.where(bad.any(axis=1), np.argmax(bad, axis=1), k)
        rows = np.arange(len(a))
        new_a = np.where(first > 0, pts[rows, np.maximum(first - 1, 0)], a)
        new_b = np.where(first < k, pts[rows, np.minimum(first, k - 1)], b)
        a = np.where(todo, new_a, a)
        b = np.where(todo, new_b, b)
    ends = np.where(fin & fout, outside, a)
    return _merge([(ends[2 * i], ends[2 * i + 1]) for i in range(len(ivs))])


def choose_turntable_angle(
    problem: Problem, robot: Robot | None = None, *, verify: bool = True
) -> TurntableSolution:
    """The turntable angle that makes every carried target exact, nearest the current one.

    Returns:
        :class:`~planner.placement.results.TurntableSolution` (status "infeasible" with a
        reason when no angle in the range works).
    """
    t0 = time.perf_counter()
    model, model_iv = turntable_angles(problem, robot)
    t_pre = time.perf_counter() - t0
    tt = model["turntable"]
    robot = model["robot"]
    lo_r, hi_r = model["range"]
    empty = [ct.name for ct in model["carried"] if not ct.options]
    ivs = [] if empty else _refine(model, model_iv, lo_r, hi_r)
    log = SolverLog(("closed_form+bisection",), 0, 0, 0, time.perf_counter() - t0, t_pre)
    if not ivs:
        if empty:
            why = (
                f"target {empty[0]!r}: at its height no distance from the pan axis lets the arm "
                "reach it with that approach, whatever the turn"
            )
        else:
            why = _outside_range_reason(model) or _infeasible_reason(model)
            near = _within_tolerance_in_range(problem, model, t0, t_pre) if verify else None
            if near is not None:
                return replace(
                    near, reason=f"no angle in the range makes every target exact ({why})"
                )
        return TurntableSolution(
            PlacementStatus.INFEASIBLE,
            tt.angle_deg,
            None,
            (),
            0.0,
            (),
            (),
            {},
            f"no turntable angle works: {why}",
            log,
        )
    m = math.radians(MARGIN_DEG)
    best: float | None = None
    best_margin = 0.0
    for a, b in ivs:
        half = 0.5 * (b - a)
        mm = min(m, half)
        x = min(max(0.0, a + mm), b - mm)
        if best is None or abs(x) < abs(best) - 1e-12:
            best, best_margin = x, min(x - a, b - x)
    if best is None:  # ivs is not empty
        raise SolverError("no turntable angle chosen from non-empty intervals")
    angle = tt.angle_deg + math.degrees(best)
    margins = _margins_at(model, best)
    targets: tuple[TargetCheck, ...] = ()
    before: tuple[TargetCheck, ...] = ()
    status = PlacementStatus.OPTIMAL
    if verify:
        poses = {}
        for name in tt.carries:
            w = problem.workpieces[name]
            poses[name] = tt.carry(w.x, w.y, math.radians(w.yaw_deg), angle)
        after = resolve_targets(problem, robot, workpiece_poses=poses)
        notes = {
            ct.name: (_note(model, ct, best), margins["reach_by_target_m"].get(ct.name, math.nan))
            for ct in model["carried"]
        }
        targets = check_targets(robot, after, notes)
        before = check_targets(robot, resolve_targets(problem, robot))
        if not all(t.within_tolerance for t in targets):
            status = PlacementStatus.UNVERIFIED
    log = SolverLog(("closed_form+bisection",), 0, 0, 0, time.perf_counter() - t0, t_pre)
    return TurntableSolution(
        status=status,
        current_deg=tt.angle_deg,
        angle_deg=angle,
        intervals_deg=tuple(
            (tt.angle_deg + math.degrees(a), tt.angle_deg + math.degrees(b)) for a, b in ivs
        ),
        margin_deg=math.degrees(best_margin),
        targets=targets,
        before=before,
        margins={k: v for k, v in margins.items() if k != "reach_by_target_m"},
        reason="",
        log=log,
    )


def _option_value(ct: _Carried, opt: TargetOption, D: float):
    y = ct.y(D)
    v = opt.point - y
    if opt.kind == "radial":
        rho, lat = float(v @ opt.e), float(v @ opt.n)
        bl, bh = opt.lateral_band
        return min(rho - opt.interval[0], opt.interval[1] - rho), min(lat - bl, bh - lat)
    r = float(np.linalg.norm(v))
    return min(r - opt.interval[0], opt.interval[1] - r), math.inf


def _best_option(ct, D):
    best, val = None, -math.inf
    for opt in ct.options:
        r, lat = _option_value(ct, opt, D)
        v = min(r, 10 * lat)
        if v > val:
            best, val = opt, v
    return best


def _note(model, ct, D) -> str:
    opt = _best_option(ct, D)
    return opt.describe() if opt is not None else ""


def _margins_at(model, D) -> dict:
    reach = {}
    lat = math.inf
    for ct in model["carried"]:
        opt = _best_option(ct, D)
        if opt is None:
            continue
        r, l_ = _option_value(ct, opt, D)
        reach[ct.name] = r
        lat = min(lat, l_)
    return {
        "reach_m": min(reach.values()) if reach else math.nan,
        "lateral_m": lat,
        "reach_by_target_m": reach,
    }


def _outside_range_reason(model) -> str:
    """When angles outside ``range_deg`` would work: which (the exact intervals over the
    whole turn, in the turntable's degrees), else ""."""
    tt = model["turntable"]
    lo_r, hi_r = -math.pi, math.pi
    full = {**model, "range": (lo_r, hi_r)}
    total = [(lo_r, hi_r)]
    for ct in model["carried"]:
        total = _intersect(total, _target_intervals(full, ct))
    ivs = _refine(full, total, lo_r, hi_r)
    if not ivs:
        return ""
    shown = ", ".join(
        f"{tt.angle_deg + math.degrees(a):.1f}..{tt.angle_deg + math.degrees(b):.1f}"
        for a, b in ivs
    )
    lo, hi = tt.range_deg
    return (
        f"the angles that make every target exact ({shown} deg) lie outside the turntable's "
        f"range_deg [{lo:g}, {hi:g}]; widen the range to include them"
    )


def _infeasible_reason(model) -> str:
    names = []
    for ct in model["carried"]:
        if not _target_intervals(model, ct):
            names.append(ct.name)
    if names:
        return (
            f"target {names[0]!r} is never radial and in reach as the turntable turns (the "
            "circle its approach line sweeps misses the pan axis by more than the roll "
            "offset allows, or its distance leaves the reachable interval)"
        )
    return "each target works at some angle, but no angle suits all of them at once"


_SCAN = 181  # angles over the range for the best one within tolerance


def _within_tolerance_in_range(problem, model, t0: float, t_pre: float):
    """Where no angle in the range makes every target exact: the angle of the range whose
    worst target (its exact-position approach error over its tolerance) is least, by a
    scan of the range and Brent's bounded search about the best sample, returned as the
    solution when exact IK there (with any jaw line) puts every target within tolerance;
    else None."""
    from planner.ik import exact_position_answers

    tt = model["turntable"]
    robot = model["robot"]
    lo_r, hi_r = model["range"]

    def resolved_at(d: float):
        angle = tt.angle_deg + math.degrees(d)
        poses = {}
        for name in tt.carries:
            w = problem.workpieces[name]
            poses[name] = tt.carry(w.x, w.y, math.radians(w.yaw_deg), angle)
        return resolve_targets(problem, robot, workpiece_poses=poses)

    def worst(d: float) -> float:
        after = resolved_at(d)
        exs = exact_position_answers(
            robot, np.array([t.point for t in after]), [t.approach for t in after]
        )
        return max(
            (ex.error_rad / math.radians(t.tolerance_deg)) if ex.reachable else math.inf
            for t, ex in zip(after, exs, strict=True)
        )

    ds = np.linspace(lo_r, hi_r, _SCAN)
    vals = [worst(float(d)) for d in ds]
    k = int(np.argmin(vals))
    if not math.isfinite(vals[k]):
        return None
    from scipy.optimize import minimize_scalar

    a, b = float(ds[max(k - 1, 0)]), float(ds[min(k + 1, len(ds) - 1)])
    best_d, best_v = float(ds[k]), vals[k]
    # Brent's bounded search on the bracket of the best sample (out of reach counts as a
    # huge finite value: inf would make its parabolic steps NaN)
    res = minimize_scalar(
        lambda d: min(worst(float(d)), 1e300),
        bounds=(a, b),
        method="bounded",
        options={"xatol": 1e-9},
    )
    if float(res.fun) < best_v:
        best_d, best_v = float(res.x), float(res.fun)
    notes = {ct.name: ("best in range, not exact", math.nan) for ct in model["carried"]}
    targets = check_targets(robot, resolved_at(best_d), notes)
    if not all(t.within_tolerance for t in targets):
        return None
    angle = tt.angle_deg + math.degrees(best_d)
    log = SolverLog(("closed_form+bisection",), 0, 0, 0, time.perf_counter() - t0, t_pre)
    return TurntableSolution(
        status=PlacementStatus.OPTIMAL,
        current_deg=tt.angle_deg,
        angle_deg=angle,
        intervals_deg=(),
        margin_deg=0.0,
        targets=targets,
        before=check_targets(robot, resolve_targets(problem, robot)),
        margins={k: v for k, v in _margins_at(model, best_d).items() if k != "reach_by_target_m"},
        reason="",
        log=log,
    )
