"""Required approaches as sets of axes, and the best approach at an exact position.

At a fixed tool point the arm can still choose pan (inside an interval: the tool point's
offset from the roll axis lets the arm plane turn a little, up to asin(7.9 mm / r) on the
SO-101), the roll angle that goes with it (two roots), the planar angle beta of the wrist
and the elbow branch. The tool axis is then ``R_base_J1(q0) Rz(beta) h(q4)`` (see
:mod:`planner.analytic`). For a fixed pan and roll the axis sweeps a circle as beta turns,
so its distance to a required axis is a closed-form function of beta; the joint limits cut
that circle into arcs, whose ends are found by bisection. Minimising over pan (a grid, then
zooming in on the best bracket) gives the smallest approach error reachable with the tool
point exactly on the target, together with a configuration that attains it.

The certified lower bound is that minimum over the reachable-axis set, less the width of
the last pan bracket and the bisection tolerance (each bounds how much the sampled minimum
can exceed the true one, since the axis moves at most one radian per radian of pan or
beta). The attained error is measured on the returned configuration.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from .analytic import TWO_PI, PlanarArm, _rz, pan_intervals, planar_arm, roll_roots, wrap_into
from .errors import InputError
from .robot import Robot

__all__ = ["ApproachSet", "ExactApproach", "best_approach", "axis_distance"]

_N_PAN = 33  # pan samples per reachable pan interval
_N_BETA = 90  # beta samples on a circle, to find the arcs the joint limits leave
_ZOOM_ROUNDS = 12
_ZOOM_POINTS = 9
_PAN_TOL = 2e-5  # [rad] final width of the pan bracket
_BISECT = 40  # most steps on an arc end (false position first, then bisection to 1e-10 rad)
_FALSE_POSITION = 5
_BISECT_FIRST = 6


def _unit(v, name: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise InputError(f"{name} must be three finite numbers, got {v!r}")
    n = float(np.linalg.norm(a))
    if n < 1e-12:
        raise InputError(f"{name} must not be the zero vector")
    return a / n


@dataclass(frozen=True)
class ApproachSet:
    """A required approach: the set of tool axes (approach directions) that do the task.

    Kinds:
        ``axis``: one axis; ``jaw`` optionally asks for the jaw direction (tool x) too.
        ``free_roll``: one axis, any roll.
        ``vertical_any_yaw``: straight down (0, 0, -1), any jaw yaw.
        ``symmetric``: every axis at the same angle from ``about`` as ``axis`` (a cup's
            rim approached from any side at that tilt).
        ``cone``: any axis within ``half_angle`` [rad] of ``axis``.

    The distance from a tool axis a to the set is ``max(0, angle(a, c) - alpha)`` for a
    cone of half angle alpha about c (an axis is a cone of half angle 0) and
    ``|angle(a, about) - alpha|`` for a symmetric set with alpha = angle(axis, about).
    """

    kind: str
    axis: np.ndarray
    about: np.ndarray | None = None
    half_angle: float = 0.0
    jaw: np.ndarray | None = None

    KINDS = ("axis", "free_roll", "vertical_any_yaw", "symmetric", "cone")

    def __post_init__(self) -> None:
        if self.kind not in self.KINDS:
            raise InputError(
                f"unknown approach kind {self.kind!r}; kinds are: {', '.join(self.KINDS)}"
            )
        object.__setattr__(self, "axis", _unit(self.axis, "approach axis"))
        if self.about is not None:
            object.__setattr__(self, "about", _unit(self.about, "symmetry axis"))
        if self.kind == "symmetric" and self.about is None:
            raise InputError("a symmetric approach needs the axis it is symmetric about")
        if self.jaw is not None:
            jaw = _unit(self.jaw, "jaw direction")
            jaw = jaw - (jaw @ self.axis) * self.axis
            if np.linalg.norm(jaw) < 1e-9:
                raise InputError("the jaw direction must not be parallel to the approach axis")
            object.__setattr__(self, "jaw", jaw / np.linalg.norm(jaw))
        h = float(self.half_angle)
        if not math.isfinite(h) or h < 0 or h >= math.pi:
            raise InputError(f"cone half angle must be in [0, 180) deg, got {math.degrees(h):g}")

    # constructors -------------------------------------------------------------------
    @classmethod
    def single(cls, axis, jaw=None) -> ApproachSet:
        return cls("axis", axis, jaw=jaw)

    @classmethod
    def free_roll_axis(cls, axis) -> ApproachSet:
        return cls("free_roll", axis)

    @classmethod
    def vertical(cls) -> ApproachSet:
        return cls("vertical_any_yaw", np.array([0.0, 0.0, -1.0]))

    @classmethod
    def symmetric_about(cls, axis, about) -> ApproachSet:
        return cls("symmetric", axis, about=about)

    @classmethod
    def within_cone(cls, axis, half_angle_deg: float) -> ApproachSet:
        return cls("cone", axis, half_angle=math.radians(float(half_angle_deg)))

    # geometry -----------------------------------------------------------------------
    @property
    def centre(self) -> np.ndarray:
        return self.about if self.kind == "symmetric" else self.axis

    @property
    def alpha(self) -> float:
        if self.kind == "symmetric":
            return float(math.acos(max(-1.0, min(1.0, float(self.axis @ self.about)))))
        return float(self.half_angle) if self.kind == "cone" else 0.0

    @property
    def symmetric(self) -> bool:
        return self.kind == "symmetric"

    def distance(self, a: np.ndarray) -> np.ndarray:
        """Angle [rad] from tool axes a (..., 3) to the set."""
        return axis_distance(np.einsum("...i,i->...", a, self.centre), self.alpha, self.symmetric)

    def nearest(self, a: np.ndarray) -> np.ndarray:
        """The member of the set nearest to the unit vector a (3,)."""
        c, alpha = self.centre, self.alpha
        theta = math.acos(max(-1.0, min(1.0, float(a @ c))))
        if not self.symmetric and theta <= alpha:
            return np.array(a, dtype=float)
        perp = a - (a @ c) * c
        n = np.linalg.norm(perp)
        if n < 1e-12:  # a along the centre: any member will do; pick a stable one
            return self.axis.copy()
        perp /= n
        return math.cos(alpha) * c + math.sin(alpha) * perp


def axis_distance(t: np.ndarray, alpha: float, symmetric: bool) -> np.ndarray:
    """Distance to a set from t = a . centre (see :class:`ApproachSet`)."""
    theta = np.arccos(np.clip(t, -1.0, 1.0))
    return np.abs(theta - alpha) if symmetric else np.maximum(0.0, theta - alpha)


@dataclass(frozen=True)
class ExactApproach:
    """The best approach with the tool point exactly on the target.

    Attributes:
        reachable: whether any configuration inside the limits puts the tool point there.
        error_rad: approach error of ``q`` (measured on q) [rad]; inf when unreachable.
        lower_bound_rad: certified lower bound on the approach error at this position.
        q: (5,) the configuration [rad], or None.
        axis: (3,) the tool axis it attains, or None.
        azimuth_error_rad: the part that no pitch can remove: the smallest angle between
            the required set and any arm plane the arm can turn to at this point.
        pan_intervals_rad: the pan intervals that reach the point laterally.
        seeds: the best exact-position configuration of every branch (pan interval, roll
            root, elbow): the starting points for the weighted problem.
    """

    reachable: bool
    error_rad: float
    lower_bound_rad: float
    q: np.ndarray | None
    axis: np.ndarray | None
    azimuth_error_rad: float
    pan_intervals_rad: tuple[tuple[float, float], ...] = field(default=())
    seeds: tuple[np.ndarray, ...] = field(default=(), repr=False)

    @property
    def pan_half_width_rad(self) -> float:
        """Half the widest reachable pan interval: how far the arm plane can turn about
        the radial direction with the tool point on the target."""
        return (
            max((b - a) / 2 for a, b in self.pan_intervals_rad) if self.pan_intervals_rad else 0.0
        )


_ELBOWS = np.array([1.0, -1.0])


def _margins(arm: PlanarArm, p1: np.ndarray, g: np.ndarray, beta: np.ndarray, want_q=True):
    """Limit margins (..., 2) for both elbow branches, and the configurations' q1..q3
    (..., 2, 3) when ``want_q``.

    p1, g: (..., 3) the target in J1 and the wrist-to-tool vector at beta = 0, broadcast
    against beta (...). A margin is >= 0 exactly when the branch is real and inside limits.
    """
    cb, sb = np.cos(beta), np.sin(beta)
    Wx = p1[..., 0] - (cb * g[..., 0] - sb * g[..., 1])
    Wy = p1[..., 1] - (sb * g[..., 0] + cb * g[..., 1])
    k = arm._planar_constants
    c = (Wx * Wx + Wy * Wy - k[0]) * k[1]
    real_margin = 1.0 - np.abs(c)
    phi = np.arccos(np.clip(c, -1.0, 1.0))[..., None] * _ELBOWS - k[2]
    cp, sp = np.cos(phi), np.sin(phi)
    ux, uy, vx, vy = k[3], k[4], k[5], k[6]
    q1 = np.arctan2(Wy, Wx)[..., None] - np.arctan2(uy + sp * vx + cp * vy, ux + cp * vx - sp * vy)
    q3 = arm.s3 * (np.asarray(beta)[..., None] - q1 - phi)
    lo, hi = arm.lower, arm.upper
    m = real_margin[..., None]
    qs = []
    mid = 0.5 * (lo + hi)
    for i, qi in ((1, q1), (2, arm.s2 * phi), (3, q3)):
        # the representative nearest the middle of the range: the margin is then
        # continuous in beta (its 2 pi jump falls outside the range)
        y = mid[i] + np.mod(qi - mid[i] + math.pi, TWO_PI) - math.pi
        m = np.minimum(m, np.minimum(y - lo[i], hi[i] - y))
        qs.append(y)
    return m, (np.stack(qs, -1) if want_q else None)


def _arc_ends(arm, p1, g, a, b, a_feas):
    """Shrink brackets [a, b] of the beta where feasibility changes (a feasible iff
    a_feas) to below 1e-10 rad: Illinois false position on the largest margin (which is
    continuous in beta, with kinks where the limiting joint changes: a few bisection
    steps first bring each bracket inside one smooth piece), a probe that closes the bracket round its estimate, and
    bisection for any bracket still open. Returns the final brackets."""

    def f(beta):
        m, _ = _margins(arm, p1, g, beta, want_q=False)
        return m.max(-1)

    for _ in range(_BISECT_FIRST):  # into one smooth piece of the margin
        c = 0.5 * (a + b)
        same = (f(c) >= 0) == a_feas
        a, b = np.where(same, c, a), np.where(same, b, c)
    fa, fb = f(a), f(b)
    side = np.zeros(len(a))
    last = 0.5 * (a + b)
    for _ in range(_FALSE_POSITION):
        with np.errstate(invalid="ignore", divide="ignore"):
            c = b - fb * (b - a) / (fb - fa)
        bad = ~np.isfinite(c) | (c <= np.minimum(a, b)) | (c >= np.maximum(a, b))
        c = np.where(bad, 0.5 * (a + b), c)
        fc = f(c)
        same = (fc >= 0) == a_feas
        fb = np.where(same & (side == 1), 0.5 * fb, fb)
        fa = np.where(~same & (side == -1), 0.5 * fa, fa)
        a, fa = np.where(same, c, a), np.where(same, fc, fa)
        b, fb = np.where(same, b, c), np.where(same, fb, fc)
        side = np.where(same, 1, -1)
        last = c
        if np.all(np.abs(b - a) < 1e-10):
            return a, b
    # probe just past the last estimate, towards whichever end is farther
    open_ = np.abs(b - a) >= 1e-10
    toward_b = np.abs(b - last) > np.abs(a - last)
    probe = last + np.where(toward_b, 1.0, -1.0) * np.sign(b - a) * 5e-11
    probe = np.clip(probe, np.minimum(a, b), np.maximum(a, b))
    same = (f(probe) >= 0) == a_feas
    # 'last' is an endpoint already; the probe replaces the other one when it crosses
    at_a = last == a
    new_a = np.where(open_ & ~at_a & same, probe, a)
    new_b = np.where(open_ & at_a & ~same, probe, b)
    a, b = new_a, new_b
    for _ in range(_BISECT):
        if np.all(np.abs(b - a) < 1e-10):
            break
        c = 0.5 * (a + b)
        same = (f(c) >= 0) == a_feas
        a, b = np.where(same, c, a), np.where(same, b, c)
    return a, b


def _best_on_circles(arm, p, q0, q4, c, alpha, sym, group=None, slack_out=None):
    """Smallest distance to a set over the feasible part of each beta circle.

    One row per (pan, roll, set): q0, q4, alpha, sym (n,) and the set centres c (n, 3).
    Returns the distance (n,) (inf where no beta is feasible) and the beta attaining it.
    The unconstrained best beta (closed form) is tried first; only rows where it is
    infeasible pay for the arc ends (grid, then bisection), and of those only the rows whose
    unconstrained distance (a lower bound for the row) could beat the best resolved row of
    the same ``group`` (n,) (rows that are not needed come back as inf).
    """
    p1 = arm.J1_point(q0, p)
    g = arm.g(q4)
    h = arm.h(q4)
    c1 = arm.J1_vector(q0, c)
    C = c1[:, 2] * h[:, 2]
    P = c1[:, 0] * h[:, 0] + c1[:, 1] * h[:, 1]
    Q = c1[:, 1] * h[:, 0] - c1[:, 0] * h[:, 1]
    A = np.hypot(P, Q)
    b0 = np.arctan2(Q, P)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = (np.cos(alpha) - C) / A
    has_roots = (sym | (alpha > 0)) & (np.abs(ratio) <= 1.0)
    r = np.arccos(np.clip(ratio, -1.0, 1.0))
    cands = np.stack([b0, b0 + math.pi, b0 + r, b0 - r], -1)
    cands[:, 2:] = np.where(has_roots[:, None], cands[:, 2:], np.nan)
    mm, _ = _margins(arm, p1[:, None], g[:, None], cands, want_q=False)
    ok = (mm.max(-1) >= 0) & ~np.isnan(cands)

    def dist(beta):
        t = C[:, None] + A[:, None] * np.cos(beta - b0[:, None])
        d = np.where(
            sym[:, None],
            np.abs(np.arccos(np.clip(t, -1, 1)) - alpha[:, None]),
            np.maximum(0.0, np.arccos(np.clip(t, -1, 1)) - alpha[:, None]),
        )
        return np.where(np.isnan(beta), np.inf, d)

    dc = np.where(ok, dist(cands), np.inf)
    j = np.argmin(dc, axis=1)
    rows = np.arange(len(q0))
    best_d, best_b = dc[rows, j], cands[rows, j]
    # resolved: the global minimiser on the circle is feasible
    resolved = ok[:, 0] | (has_roots & (ok[:, 2] | ok[:, 3]))
    if group is not None:
        floor = np.full(int(group.max()) + 1, np.inf)
        np.minimum.at(floor, group[resolved], best_d[resolved])
        d_free = dist(cands[:, :1])[:, 0]  # unconstrained: a lower bound for the row
        hopeless = ~resolved & (d_free >= floor[group])
        best_d[hopeless] = np.inf
        resolved = resolved | hopeless
    if slack_out is None:
        slack_out = [0.0]
    todo = np.nonzero(~resolved)[0]
    if len(todo):
        grid = np.linspace(-math.pi, math.pi, _N_BETA, endpoint=False)
        M, _ = _margins(arm, p1[todo, None], g[todo, None], grid[None, :], want_q=False)
        feas = M.max(-1) >= 0
        ii, jj = np.nonzero(feas != np.roll(feas, -1, axis=1))
        if len(ii):
            a_beta = grid[jj]
            b_beta = a_beta + 2 * math.pi / _N_BETA
            a_feas = feas[ii, jj]
            rows_t = todo[ii]
            a_beta, b_beta = _arc_ends(arm, p1[rows_t], g[rows_t], a_beta, b_beta, a_feas)
            nonlocal_slack = float(np.max(np.abs(b_beta - a_beta)))
            slack_out[0] = max(slack_out[0], nonlocal_slack)
            edge = np.where(a_feas, a_beta, b_beta)[:, None]
            t = C[rows_t, None] + A[rows_t, None] * np.cos(edge - b0[rows_t, None])
            th = np.arccos(np.clip(t, -1, 1))[:, 0]
            de = np.where(
                sym[rows_t], np.abs(th - alpha[rows_t]), np.maximum(0.0, th - alpha[rows_t])
            )
            # scatter-min into the rows
            order = np.lexsort((de, rows_t))
            first = np.ones(len(order), bool)
            first[1:] = rows_t[order][1:] != rows_t[order][:-1]
            sel = order[first]
            better = de[sel] < best_d[rows_t[sel]]
            best_d[rows_t[sel][better]] = de[sel][better]
            best_b[rows_t[sel][better]] = edge[sel, 0][better]
    return best_d, best_b


def _pairs(arm, p, q0):
    roots, valid = roll_roots(arm, p, q0)
    Q0 = np.repeat(q0, 2)
    Q4 = roots.reshape(-1)
    V = valid.reshape(-1)
    return Q0[V], Q4[V], np.tile([0, 1], len(q0))[V]


def _azimuth_error(arm: PlanarArm, s: ApproachSet, intervals) -> float:
    """Smallest angle between the set and the great circles of the reachable arm planes
    (the distance that remains whatever the pitch)."""
    best = math.inf
    n_axis = np.array([0.0, 0.0, 1.0])  # J1 z is the plane normal
    for lo, hi in intervals:
        q0 = np.linspace(lo, hi, 257)
        R = arm.R_base_J1(q0)
        n = R @ n_axis  # (k, 3) plane normals in the base frame
        sn = np.abs(n @ s.centre)  # sin of the centre's angle to the plane
        ang = np.arcsin(np.clip(sn, 0.0, 1.0))
        if s.symmetric:
            # the plane's great circle meets the set's circle when ang <= alpha
            d = np.maximum(0.0, ang - np.minimum(s.alpha, math.pi - s.alpha))
        else:
            d = np.maximum(0.0, ang - s.alpha)
        best = min(best, float(d.min()) - (hi - lo) / 256)
    return max(0.0, best)


def best_approach(
    robot: Robot | PlanarArm, p: np.ndarray, sets: Sequence[ApproachSet] | ApproachSet
) -> list[ExactApproach] | ExactApproach:
    """The smallest approach error with the tool point exactly at p, for each set.

    Args:
        robot: the arm (or its :class:`~planner.analytic.PlanarArm`).
        p: (3,) tool point [m], base frame.
        sets: one approach set or several (they share the work for the point).

    Returns:
        One :class:`ExactApproach` per set (or a single one for a single set).
    """
    single = isinstance(sets, ApproachSet)
    sets = [sets] if single else list(sets)
    arm = robot if isinstance(robot, PlanarArm) else planar_arm(robot)
    p = np.asarray(p, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError(f"target point must be three finite numbers, got {p!r}")
    K = len(sets)
    intervals = pan_intervals(arm, p)
    centres = np.array([st.centre for st in sets])
    alphas = np.array([st.alpha for st in sets])
    syms = np.array([st.symmetric for st in sets])
    azimuth = [_azimuth_error(arm, st, intervals) if intervals else math.inf for st in sets]

    arc_slack = [0.0]

    def evaluate(q0, set_idx, root_idx=None):
        """Rows for every (pan sample, valid roll root) of each set; returns the rows and
        their best distances and betas."""
        roots, valid = roll_roots(arm, p, q0)
        if root_idx is not None:  # keep one root per row
            keep = np.zeros_like(valid)
            keep[np.arange(len(q0)), root_idx] = True
            valid = valid & keep
        rr, cc = np.nonzero(valid)
        k = set_idx[rr]
        d, b = _best_on_circles(
            arm,
            p,
            q0[rr],
            roots[rr, cc],
            centres[k],
            alphas[k],
            syms[k],
            group=k,
            slack_out=arc_slack,
        )
        return q0[rr], roots[rr, cc], cc, k, d, b

    unreachable = ExactApproach(False, math.inf, math.inf, None, None, math.inf, tuple(intervals))
    if not intervals:
        out = [unreachable] * K
        return out[0] if single else out
    grid = np.concatenate([np.linspace(lo, hi, _N_PAN) for lo, hi in intervals])
    q0s = np.tile(grid, K)
    ks = np.repeat(np.arange(K), len(grid))
    Q0, Q4, RT, KS, D, B = evaluate(q0s, ks)
    seeds: list[list[np.ndarray]] = [[] for _ in range(K)]
    iv_of = np.searchsorted(np.array([iv[0] for iv in intervals]), Q0 + 1e-12) - 1
    for k in range(K):
        for ivi in range(len(intervals)):
            for root in (0, 1):
                rows = np.nonzero((KS == k) & (RT == root) & (iv_of == ivi) & np.isfinite(D))[0]
                if len(rows):
                    j = rows[int(np.argmin(D[rows]))]
                    seeds[k].extend(
                        _configurations(arm, p, float(Q0[j]), float(Q4[j]), float(B[j]))
                    )
    best = []  # per set: (value, q0, q4, beta, root, interval, bracket lo, bracket hi)
    for k in range(K):
        rows = np.nonzero((KS == k) & np.isfinite(D))[0]
        if len(rows) == 0:
            best.append(None)
            continue
        j = rows[int(np.argmin(D[rows]))]
        q0b = float(Q0[j])
        iv = next(iv for iv in intervals if iv[0] - 1e-12 <= q0b <= iv[1] + 1e-12)
        w = (iv[1] - iv[0]) / (_N_PAN - 1)
        best.append(
            [
                float(D[j]),
                q0b,
                float(Q4[j]),
                float(B[j]),
                int(RT[j]),
                iv,
                max(iv[0], q0b - w),
                min(iv[1], q0b + w),
            ]
        )
    live = [k for k in range(K) if best[k] is not None]
    for _ in range(_ZOOM_ROUNDS):
        live = [k for k in live if best[k][7] - best[k][6] > _PAN_TOL]
        if not live:
            break
        qz = np.concatenate([np.linspace(best[k][6], best[k][7], _ZOOM_POINTS) for k in live])
        kz = np.repeat(np.array(live), _ZOOM_POINTS)
        rz = np.repeat(np.array([best[k][4] for k in live]), _ZOOM_POINTS)
        Z0, Z4, _, ZK, ZD, ZB = evaluate(qz, kz, rz)
        for k in live:
            rows = np.nonzero((ZK == k) & np.isfinite(ZD))[0]
            bk = best[k]
            w = (bk[7] - bk[6]) / (_ZOOM_POINTS - 1)
            if len(rows):
                j = rows[int(np.argmin(ZD[rows]))]
                if ZD[j] <= bk[0]:
                    bk[0:4] = [float(ZD[j]), float(Z0[j]), float(Z4[j]), float(ZB[j])]
            bk[6], bk[7] = max(bk[5][0], bk[1] - w), min(bk[5][1], bk[1] + w)

    results = []
    for k, st in enumerate(sets):
        if best[k] is None:
            results.append(replace(unreachable, azimuth_error_rad=azimuth[k]))
            continue
        val, q0b, q4b, bb = best[k][0:4]
        slack = (best[k][7] - best[k][6]) + arc_slack[0]
        q, axis = _configuration(arm, p, q0b, q4b, bb)
        results.append(
            ExactApproach(
                reachable=q is not None,
                error_rad=float(st.distance(axis)) if axis is not None else math.inf,
                lower_bound_rad=max(0.0, val - slack),
                q=q,
                axis=axis,
                azimuth_error_rad=azimuth[k],
                pan_intervals_rad=tuple(intervals),
                seeds=tuple(([q] if q is not None else []) + seeds[k]),
            )
        )
    return results[0] if single else results


def _configurations(arm: PlanarArm, p, q0: float, q4: float, beta: float) -> list[np.ndarray]:
    """Every elbow branch's configuration (inside the limits) for a pan, roll and beta."""
    p1 = arm.J1_point(np.array([q0]), p)
    g = arm.g(np.array([q4]))
    mm, qq = _margins(arm, p1, g, np.array([beta]))
    out = []
    for e in (0, 1):
        if mm[0, e] >= -1e-12:
            q = np.empty(5)
            q[0], _ = wrap_into(np.array(q0), float(arm.lower[0]), float(arm.upper[0]))
            q[1:4] = qq[0, e]
            q[4], _ = wrap_into(np.array(q4), float(arm.lower[4]), float(arm.upper[4]))
            out.append(q)
    return out


def _configuration(arm: PlanarArm, p, q0: float, q4: float, beta: float):
    """The configuration (and tool axis) for a pan, roll and beta; the elbow branch with the
    larger limit margin."""
    p1 = arm.J1_point(np.array([q0]), p)
    g = arm.g(np.array([q4]))
    mm, qq = _margins(arm, p1, g, np.array([beta]))
    e = int(np.argmax(mm[0]))
    if mm[0, e] < -1e-12:
        return None, None
    q = np.empty(5)
    q[0], _ = wrap_into(np.array(q0), float(arm.lower[0]), float(arm.upper[0]))
    q[1:4] = qq[0, e]
    q[4], _ = wrap_into(np.array(q4), float(arm.lower[4]), float(arm.upper[4]))
    h = arm.h(np.array([q4]))[0]
    a1 = _rz(np.array(beta)) @ h
    axis = arm.R_base_J1(np.array([q0]))[0] @ a1
    return q, axis
