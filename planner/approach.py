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
from dataclasses import dataclass, field

import numpy as np

from .analytic import TWO_PI, PlanarArm, planar_arm, roll_roots, tool_axis, wrap_into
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


def _pan_pieces(arm: PlanarArm, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pan angles (inside the pan limits) at which the tool point can reach each point's
    lateral position: ``|D(q0)| <= amp`` with ``D(q0) = c0 + H cos(q0 - phase)`` the
    lateral offset (see :func:`planner.analytic.pan_intervals`), for points P (Q, 3).

    Returns lo, hi (Q, 6): up to six pieces per point, NaN where there is none.
    """
    Q = len(P)
    K0, Kc, Ks = arm.lateral_coeffs
    amp = math.hypot(Kc, Ks)
    off = arm.u[2] + arm.v[2] + K0
    f0 = arm.J1_point(np.zeros(Q), P)[:, 2] - off
    f1 = arm.J1_point(np.full(Q, math.pi / 2), P)[:, 2] - off
    f2 = arm.J1_point(np.full(Q, math.pi), P)[:, 2] - off
    c0 = 0.5 * (f0 + f2)
    cc, cs = f0 - c0, f1 - c0
    H = np.hypot(cc, cs)
    phase = np.arctan2(cs, cc)
    L, U = float(arm.lower[0]), float(arm.upper[0])
    with np.errstate(invalid="ignore", divide="ignore"):
        lo_c = np.maximum((-amp - c0) / H, -1.0)
        hi_c = np.minimum((amp - c0) / H, 1.0)
    exists = lo_c <= hi_c
    a_hi = np.arccos(np.clip(hi_c, -1, 1))
    a_lo = np.arccos(np.clip(lo_c, -1, 1))
    arcs = np.stack([np.stack([-a_lo, -a_hi], -1), np.stack([a_hi, a_lo], -1)], 1)  # (Q,2,2)
    arcs = arcs + phase[:, None, None]
    lo = np.full((Q, 6), np.nan)
    hi = np.full((Q, 6), np.nan)
    for i in range(2):
        for j, k in enumerate((-1, 0, 1)):
            a = np.maximum(arcs[:, i, 0] + k * TWO_PI, L)
            b = np.minimum(arcs[:, i, 1] + k * TWO_PI, U)
            good = exists & (b > a)
            lo[:, 3 * i + j] = np.where(good, a, np.nan)
            hi[:, 3 * i + j] = np.where(good, b, np.nan)
    on_axis = H < 1e-15  # the lateral offset does not depend on pan
    whole = on_axis & (np.abs(c0) <= amp)
    lo[on_axis], hi[on_axis] = np.nan, np.nan
    lo[whole, 0], hi[whole, 0] = L, U
    return lo, hi


def _azimuth_errors(arm: PlanarArm, lo_band, hi_band, centres, plo, phi) -> np.ndarray:
    """Smallest angle between each query's set and the great circles of its reachable arm
    planes (what remains whatever the pitch), less the sampling step."""
    n = 65
    t = np.linspace(0.0, 1.0, n)
    Q = len(centres)
    best = np.full(Q, np.inf)
    for k in range(plo.shape[1]):
        valid = ~np.isnan(plo[:, k])
        if not valid.any():
            continue
        idx = np.nonzero(valid)[0]
        q0 = plo[idx, k, None] + t * (phi[idx, k] - plo[idx, k])[:, None]  # (m, n)
        R = arm.R_base_J1(q0.reshape(-1))  # (m n, 3, 3)
        normal = R[:, :, 2].reshape(len(idx), n, 3)  # J1 z is the plane normal
        ang = np.arcsin(np.clip(np.abs(np.einsum("mnj,mj->mn", normal, centres[idx])), 0, 1))
        d = np.maximum(
            0.0, np.maximum(ang - hi_band[idx, None], lo_band[idx, None] - (math.pi - ang))
        )
        step = (phi[idx, k] - plo[idx, k]) / (n - 1)
        best[idx] = np.minimum(best[idx], d.min(axis=1) - step)
    return np.maximum(0.0, best)


def _group_argmin(groups: np.ndarray, values: np.ndarray, n_groups: int) -> np.ndarray:
    """Index of the smallest finite value in each group (-1 where none)."""
    out = np.full(n_groups, -1)
    fin = np.isfinite(values)
    if not fin.any():
        return out
    idx = np.nonzero(fin)[0]
    order = idx[np.lexsort((values[idx], groups[idx]))]
    first = np.ones(len(order), bool)
    first[1:] = groups[order][1:] != groups[order][:-1]
    out[groups[order][first]] = order[first]
    return out


def best_approaches(
    robot: Robot | PlanarArm,
    P: np.ndarray,
    sets: Sequence[ApproachSet] | ApproachSet,
    *,
    pan_samples: int = _N_PAN,
    seeds: bool = True,
) -> list[ExactApproach]:
    """:func:`best_approach` for many queries at once: point ``P[i]`` with ``sets[i]`` (one
    set is used for every point).

    Args:
        P: (Q, 3) tool points [m], base frame.
        sets: Q approach sets, or one.
        pan_samples: pan samples per reachable pan piece before zooming in.
        seeds: also return every branch's best configuration (for the weighted IK).
    """
    arm = robot if isinstance(robot, PlanarArm) else planar_arm(robot)
    P = np.asarray(P, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or not np.all(np.isfinite(P)):
        raise InputError(f"target points must be finite (Q, 3), got shape {P.shape}")
    Q = len(P)
    if isinstance(sets, ApproachSet):
        sets = [sets] * Q
    sets = list(sets)
    if len(sets) != Q:
        raise InputError(f"{Q} points but {len(sets)} approach sets")
    centres = np.array([st.centre for st in sets]).reshape(Q, 3)
    los = np.array([st.min_angle_rad for st in sets], dtype=float)
    his = np.array([st.max_angle_rad for st in sets], dtype=float)
    plo, phi = _pan_pieces(arm, P)
    azimuth = _azimuth_errors(arm, los, his, centres, plo, phi)
    arc_slack = [0.0]

    def evaluate(qi, q0, root=None):
        roots, valid = roll_roots(arm, P[qi], q0)
        if root is not None:
            valid = valid & (np.arange(2)[None, :] == root[:, None])
        rr, cc = np.nonzero(valid)
        k = qi[rr]
        d, b = _best_on_circles(
            arm,
            P[k],
            q0[rr],
            roots[rr, cc],
            centres[k],
            los[k],
            his[k],
            group=k,
            slack_out=arc_slack,
        )
        return rr, cc, roots[rr, cc], d, b

    # the pan grid over every piece of every query
    n = max(3, int(pan_samples))
    t = np.linspace(0.0, 1.0, n)
    qi_list, pc_list, q0_list = [], [], []
    for k in range(6):
        valid = np.nonzero(~np.isnan(plo[:, k]))[0]
        if len(valid):
            q0k = plo[valid, k, None] + t * (phi[valid, k] - plo[valid, k])[:, None]
            qi_list.append(np.repeat(valid, n))
            pc_list.append(np.full(len(valid) * n, k))
            q0_list.append(q0k.reshape(-1))
    unreachable = [
        ExactApproach(
            False, math.inf, math.inf, None, None, float(azimuth[i]), _pieces_of(plo[i], phi[i])
        )
        for i in range(Q)
    ]
    if not qi_list:
        return unreachable
    qi = np.concatenate(qi_list)
    pc = np.concatenate(pc_list)
    q0 = np.concatenate(q0_list)
    rr, root, q4, D, Bt = evaluate(qi, q0)
    rows_q, rows_p, rows_q0 = qi[rr], pc[rr], q0[rr]

    best = _group_argmin(rows_q, D, Q)
    live = np.nonzero(best >= 0)[0]
    val = np.full(Q, np.inf)
    bq0, bq4, bb = np.zeros(Q), np.zeros(Q), np.zeros(Q)
    broot, bpiece = np.zeros(Q, int), np.zeros(Q, int)
    j = best[live]
    val[live], bq0[live], bq4[live], bb[live] = D[j], rows_q0[j], q4[j], Bt[j]
    broot[live], bpiece[live] = root[j], rows_p[j]
    width = (phi[live, bpiece[live]] - plo[live, bpiece[live]]) / (n - 1)
    blo, bhi = np.full(Q, np.nan), np.full(Q, np.nan)
    blo[live] = np.maximum(plo[live, bpiece[live]], bq0[live] - width)
    bhi[live] = np.minimum(phi[live, bpiece[live]], bq0[live] + width)

    branch_seeds: list[list[np.ndarray]] = [[] for _ in range(Q)]
    if seeds:
        groups = (rows_q * 6 + rows_p) * 2 + root
        g_best = _group_argmin(groups, D, Q * 12)
        for gidx in np.nonzero(g_best >= 0)[0]:
            r = g_best[gidx]
            branch_seeds[int(rows_q[r])].extend(
                _configurations(arm, P[rows_q[r]], float(rows_q0[r]), float(q4[r]), float(Bt[r]))
            )

    tz = np.linspace(0.0, 1.0, _ZOOM_POINTS)
    for _ in range(_ZOOM_ROUNDS):
        live = live[(bhi[live] - blo[live]) > _PAN_TOL]
        if len(live) == 0:
            break
        qz = (blo[live, None] + tz * (bhi[live] - blo[live])[:, None]).reshape(-1)
        qiz = np.repeat(live, _ZOOM_POINTS)
        rz, _, q4z, Dz, Bz = evaluate(qiz, qz, np.repeat(broot[live], _ZOOM_POINTS))
        jz = _group_argmin(qiz[rz], Dz, Q)[live]
        for_live = jz >= 0
        ok_rows = jz[for_live]
        tgt = live[for_live]
        better = Dz[ok_rows] <= val[tgt]
        tgt, ok_rows = tgt[better], ok_rows[better]
        val[tgt], bq0[tgt], bq4[tgt], bb[tgt] = (
            Dz[ok_rows],
            qz[rz[ok_rows]],
            q4z[ok_rows],
            Bz[ok_rows],
        )
        w = (bhi[live] - blo[live]) / (_ZOOM_POINTS - 1)
        blo[live] = np.maximum(plo[live, bpiece[live]], bq0[live] - w)
        bhi[live] = np.minimum(phi[live, bpiece[live]], bq0[live] + w)

    reach = np.isfinite(val)
    qs, axes = _configurations_many(arm, P, bq0, bq4, bb)
    results = []
    for i in range(Q):
        if not reach[i] or qs[i] is None:
            results.append(unreachable[i])
            continue
        slack = (bhi[i] - blo[i]) + arc_slack[0]
        results.append(
            ExactApproach(
                reachable=True,
                error_rad=float(sets[i].distance(axes[i])),
                lower_bound_rad=max(0.0, float(val[i]) - slack),
                q=qs[i],
                axis=axes[i],
                azimuth_error_rad=float(azimuth[i]),
                pan_intervals_rad=_pieces_of(plo[i], phi[i]),
                seeds=tuple([qs[i]] + branch_seeds[i]),
            )
        )
    return results


def _pieces_of(lo: np.ndarray, hi: np.ndarray) -> tuple[tuple[float, float], ...]:
    """The valid pieces of one point, merged where they touch."""
    pieces = sorted((float(a), float(b)) for a, b in zip(lo, hi, strict=True) if not np.isnan(a))
    merged: list[tuple[float, float]] = []
    for a, b in pieces:
        if merged and a <= merged[-1][1] + 1e-12:
            merged[-1] = (merged[-1][0], max(merged[-1][1], b))
        else:
            merged.append((a, b))
    return tuple(merged)


def _configurations_many(arm: PlanarArm, P, q0, q4, beta):
    """Configurations (elbow with the larger margin) and tool axes for rows of (point,
    pan, roll, beta); None where no elbow branch is inside the limits."""
    p1 = arm.J1_point(q0, P)
    g = arm.g(q4)
    mm, qq = _margins(arm, p1, g, beta)
    e = np.argmax(mm, axis=1)
    rows = np.arange(len(q0))
    ok = mm[rows, e] >= -1e-12
    q = np.empty((len(q0), 5))
    q[:, 0], _ = wrap_into(q0, float(arm.lower[0]), float(arm.upper[0]))
    q[:, 1:4] = qq[rows, e]
    q[:, 4], _ = wrap_into(q4, float(arm.lower[4]), float(arm.upper[4]))
    axes = tool_axis(arm, q0, q4, beta)
    return [q[i] if ok[i] else None for i in range(len(q0))], axes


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
    sets_l = [sets] if single else list(sets)
    p = np.asarray(p, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError(f"target point must be three finite numbers, got {p!r}")
    out = best_approaches(robot, np.broadcast_to(p, (len(sets_l), 3)), sets_l)
    return out[0] if single else out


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
