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

__all__ = ["APPROACH_KINDS", "ApproachSet", "ExactApproach", "band_distance", "best_approach"]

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


def _rotate(v: np.ndarray, k: np.ndarray, angle: float) -> np.ndarray:
    """v turned about the unit axis k by angle (Rodrigues)."""
    c, s = math.cos(angle), math.sin(angle)
    return v * c + np.cross(k, v) * s + k * float(k @ v) * (1 - c)


def _any_perpendicular(v: np.ndarray) -> np.ndarray:
    helper = np.array([1.0, 0.0, 0.0]) if abs(v[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    w = helper - (helper @ v) * v
    return w / np.linalg.norm(w)


APPROACH_KINDS = ("axis", "axis_free_roll", "vertical_any_yaw", "symmetric", "cone")


@dataclass(frozen=True, eq=False)
class ApproachSet:
    """A required approach: the set of tool axes (approach directions) that do the task.

    Every kind is the band of unit axes ``a`` with
    ``min_angle_rad <= angle(a, centre) <= max_angle_rad``, plus a roll rule:

    ======================  ==========  ===============  ======================
    kind                    centre      angles [rad]     roll
    ======================  ==========  ===============  ======================
    axis                    axis        0, 0             jaw, or free
    axis_free_roll          axis        0, 0             free
    vertical_any_yaw        down        0, 0             free
    symmetric               about       theta, theta     jaw turned about centre, or free
    cone                    axis        0, half angle    free
    ======================  ==========  ===============  ======================

    The distance from a tool axis to the set is the great-circle distance
    ``max(0, min_angle - phi, phi - max_angle)`` with ``phi = angle(a, centre)``.

    Attributes:
        kind: one of :data:`APPROACH_KINDS`.
        axis: (3,) unit nominal axis: the one given (straight down for vertical_any_yaw).
        centre: (3,) unit axis the angles are measured from.
        min_angle_rad, max_angle_rad: the band's bounds [rad].
        jaw: (3,) unit jaw line (tool x) for ``axis``/``symmetric`` (perpendicular to the
            axis), or None (roll free).
    """

    kind: str
    axis: np.ndarray
    centre: np.ndarray
    min_angle_rad: float = 0.0
    max_angle_rad: float = 0.0
    jaw: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.kind not in APPROACH_KINDS:
            raise InputError(
                f"unknown approach kind {self.kind!r}; kinds are: {', '.join(APPROACH_KINDS)}"
            )
        axis = _unit(self.axis, "approach axis")
        centre = _unit(self.centre, "approach centre")
        lo, hi = float(self.min_angle_rad), float(self.max_angle_rad)
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo < 0 or hi > math.pi or lo > hi:
            raise InputError(
                f"approach angles must satisfy 0 <= min <= max <= 180 deg, got "
                f"{math.degrees(lo):g} and {math.degrees(hi):g}"
            )
        jaw = self.jaw
        if jaw is not None:
            jaw = _unit(jaw, "jaw direction")
            jaw = jaw - (jaw @ axis) * axis
            if np.linalg.norm(jaw) < 1e-9:
                raise InputError("the jaw direction must not be parallel to the approach axis")
            jaw = jaw / np.linalg.norm(jaw)
        for name, v in (("axis", axis), ("centre", centre), ("jaw", jaw)):
            if v is not None:
                v.setflags(write=False)
            object.__setattr__(self, name, v)
        object.__setattr__(self, "min_angle_rad", lo)
        object.__setattr__(self, "max_angle_rad", hi)

    # constructors -------------------------------------------------------------------
    @classmethod
    def single(cls, axis, jaw=None) -> ApproachSet:
        """One axis (and the jaw direction too, if given)."""
        return cls("axis", axis, axis, jaw=jaw)

    @classmethod
    def free_roll(cls, axis) -> ApproachSet:
        """One axis, any roll."""
        return cls("axis_free_roll", axis, axis)

    free_roll_axis = free_roll

    @classmethod
    def vertical(cls) -> ApproachSet:
        down = np.array([0.0, 0.0, -1.0])
        return cls("vertical_any_yaw", down, down)

    @classmethod
    def symmetric_about(cls, axis, about, jaw=None) -> ApproachSet:
        """Every axis at the angle ``axis`` makes with ``about``."""
        a, c = _unit(axis, "approach axis"), _unit(about, "symmetry axis")
        theta = math.acos(max(-1.0, min(1.0, float(a @ c))))
        return cls("symmetric", a, c, theta, theta, jaw=jaw)

    @classmethod
    def within_cone(cls, axis, half_angle_deg: float) -> ApproachSet:
        h = math.radians(float(half_angle_deg))
        if not math.isfinite(h) or h < 0 or h >= math.pi:
            raise InputError(f"cone half angle must be in [0, 180) deg, got {half_angle_deg!r}")
        return cls("cone", axis, axis, 0.0, h)

    # geometry -----------------------------------------------------------------------
    @property
    def is_single_axis(self) -> bool:
        """True when the set is one axis (whatever the roll rule)."""
        return self.max_angle_rad == 0.0

    @property
    def roll_free(self) -> bool:
        return self.jaw is None

    def distance(self, a: np.ndarray) -> np.ndarray:
        """Angle [rad] from unit tool axes a (..., 3) to the set (0 inside it)."""
        t = np.einsum("...i,i->...", np.asarray(a, dtype=float), self.centre)
        return band_distance(t, self.min_angle_rad, self.max_angle_rad)

    error = distance

    def nearest(self, axis: np.ndarray) -> np.ndarray:
        """(3,) the member of the set closest to a unit ``axis`` (3,)."""
        a = np.asarray(axis, dtype=float)
        phi = math.acos(float(np.clip(a @ self.centre, -1.0, 1.0)))
        target = min(max(phi, self.min_angle_rad), self.max_angle_rad)
        side = a - (a @ self.centre) * self.centre
        if np.linalg.norm(side) < 1e-12:  # on the centre line: any side will do
            side = _any_perpendicular(self.centre)
        side = side / np.linalg.norm(side)
        return math.cos(target) * self.centre + math.sin(target) * side

    def jaw_for(self, axis: np.ndarray) -> np.ndarray | None:
        """(3,) the jaw line required with a member ``axis`` of the set, or None (roll free).

        For ``symmetric`` the reference jaw turns about ``centre`` by the angle that takes
        the reference axis to ``axis``; the result is made exactly perpendicular to it.
        """
        if self.jaw is None:
            return None
        a = np.asarray(axis, dtype=float)
        jaw = np.array(self.jaw)
        if self.kind == "symmetric":
            u = self.axis - (self.axis @ self.centre) * self.centre
            w = a - (a @ self.centre) * self.centre
            if np.linalg.norm(w) > 1e-12 and np.linalg.norm(u) > 1e-12:
                angle = math.atan2(float(np.cross(u, w) @ self.centre), float(u @ w))
                jaw = _rotate(jaw, self.centre, angle)
        jaw = jaw - (jaw @ a) * a
        return jaw / np.linalg.norm(jaw)


def band_distance(t: np.ndarray, lo, hi) -> np.ndarray:
    """Distance [rad] to the band ``lo <= angle <= hi`` from t = a . centre."""
    phi = np.arccos(np.clip(t, -1.0, 1.0))
    return np.maximum(0.0, np.maximum(lo - phi, phi - hi))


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


def _best_on_circles(arm, p, q0, q4, c, lo, hi, group=None, slack_out=None):
    """Smallest distance to a set over the feasible part of each beta circle.

    One row per (pan, roll, set): q0, q4 (n,), the set centres c (n, 3) and band bounds
    lo, hi (n,).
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
    # candidates: the nearest and farthest points of the circle from the centre, and where
    # the circle crosses the band's two edges
    with np.errstate(invalid="ignore", divide="ignore"):
        r_lo = np.arccos((np.cos(lo) - C) / A)
        r_hi = np.arccos((np.cos(hi) - C) / A)
    cands = np.stack([b0, b0 + math.pi, b0 + r_lo, b0 - r_lo, b0 + r_hi, b0 - r_hi], -1)
    mm, _ = _margins(arm, p1[:, None], g[:, None], cands, want_q=False)
    ok = (mm.max(-1) >= 0) & ~np.isnan(cands)

    def dist(beta):
        t = C[:, None] + A[:, None] * np.cos(beta - b0[:, None])
        d = band_distance(t, lo[:, None], hi[:, None])
        return np.where(np.isnan(beta), np.inf, d)

    d_all = dist(cands)  # the circle's unconstrained minimum is among these
    d_free = d_all.min(axis=1)
    dc = np.where(ok, d_all, np.inf)
    j = np.argmin(dc, axis=1)
    rows = np.arange(len(q0))
    best_d, best_b = dc[rows, j], cands[rows, j]
    resolved = best_d <= d_free + 1e-15  # a feasible candidate attains the circle's minimum
    if group is not None:
        floor = np.full(int(group.max()) + 1, np.inf)
        np.minimum.at(floor, group[resolved], best_d[resolved])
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
            de = band_distance(t, lo[rows_t, None], hi[rows_t, None])[:, 0]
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
        ang = np.arcsin(np.clip(np.abs(n @ s.centre), 0.0, 1.0))
        # the plane's great circle holds the angles [ang, pi - ang] from the centre
        d = np.maximum(0.0, np.maximum(ang - s.max_angle_rad, s.min_angle_rad - (math.pi - ang)))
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
    los = np.array([st.min_angle_rad for st in sets])
    his = np.array([st.max_angle_rad for st in sets])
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
            los[k],
            his[k],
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
