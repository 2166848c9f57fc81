"""Where a target is reachable with its approach exact: intervals along the radial line.

Turning the arm about the pan axis turns everything past it rigidly, so whether a target
can be reached with its tool point exactly on it and its tool axis exactly a given axis
depends only on where the target sits relative to the arm plane that contains that axis:
its distance ``rho`` from the pan axis along the plane's horizontal direction ``e``, its
lateral offset ``l`` from the vertical plane through the pan axis along ``e`` (the tool
point's 7.9 mm offset from the roll axis lets the roll reach a few millimetres either
side), its height ``z`` and the axis' components ``(a_r, a_z)`` along ``e`` and up. For a
fixed axis, height and lateral offset, the feasible ``rho`` form a union of intervals whose
ends are where a joint reaches its limit or the two-link part runs out of reach.

:func:`exact_pose` is the vectorised exact solve behind it (the lateral equations of
:mod:`planner.analytic` for pan and roll, then the closed-form planar part with both
elbows); :func:`radial_reach` sweeps ``rho`` on a grid and bisects every change of
feasibility down to 1e-7 m. A vertical (top-down) axis lies in every arm plane, so for it
the lateral offset is free and the answer is an annulus of horizontal distances.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np

from planner.analytic import PlanarArm, planar_arm, rot_z, wrap_into
from planner.analytic import kernels as K
from planner.model import Robot

__all__ = [
    "RadialReach",
    "ArmFrame",
    "arm_frame",
    "exact_pose",
    "radial_reach",
    "LATERAL_BAND",
    "VERTICAL_TOL",
    "WIDE_BAND",
]

VERTICAL_TOL = 1e-5
"""An axis within this angle [rad] of the pan axis counts as vertical (the SO-101's pan
axis itself is 2.7e-6 rad off the base frame's z)."""

_STEP = 0.002  # [m] grid step of the radial sweep
_SECTIONS, _ROUNDS = 16, 3  # brackets cut into 16, three times: 2 mm / 16**3 = 0.5 um
_LATERAL_FRACTIONS = (-0.6, 0.0, 0.6)  # of the roll offset, for vertical axes (any works)
LATERAL_BAND = 0.6
"""The lateral band used for horizontal axes, of its full half width: the reach intervals
hold across it with room to spare."""
WIDE_BAND = 0.95
"""The lateral band [of its full half width] of a second search where the usual one
(:data:`LATERAL_BAND`) finds no pose: two targets 10 mm apart side by side need more than
0.6 x 2 x 7.9 mm. Its answers hold only once exact IK has checked them."""


@dataclass(frozen=True, eq=False)
class ArmFrame:
    """Where the arm's pan axis is and which way the arm plane points at mid pan.

    Attributes:
        arm: the closed-form constants.
        pan_point: (2,) the pan axis' (x, y) in the base frame [m].
        e_mid: (2,) unit horizontal direction of the arm plane at the middle of the pan
            range, base frame.
        pan_mid_rad: the middle of the pan range.
        pan_sign: +1 when the pan angle grows with the plane's azimuth about +z (pan axis
            up), -1 when it shrinks (pan axis down, as on the SO-101).
        pan_limits_rad: (lower, upper).
        lateral_amplitude_m: how far the roll can swing the tool point out of the plane.
    """

    arm: PlanarArm
    pan_point: np.ndarray
    e_mid: np.ndarray
    pan_mid_rad: float
    pan_sign: float
    pan_limits_rad: tuple[float, float]
    lateral_amplitude_m: float

    @property
    def azimuth_mid_rad(self) -> float:
        return math.atan2(float(self.e_mid[1]), float(self.e_mid[0]))

    def pan_for_azimuth(self, azimuth_rad):
        """The pan angle [rad] that turns the arm plane to a horizontal direction at
        ``azimuth_rad`` (base frame), wrapped to within pi of the middle of the range."""
        d = np.asarray(azimuth_rad, dtype=float) - self.azimuth_mid_rad
        d = np.mod(d + math.pi, 2 * math.pi) - math.pi
        return self.pan_mid_rad + self.pan_sign * d


_FRAMES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def arm_frame(robot: Robot) -> ArmFrame:
    """The :class:`ArmFrame` of a robot (cached per robot object)."""
    frame = _FRAMES.get(robot)
    if frame is not None:
        return frame
    arm = planar_arm(robot)
    R0, t0 = arm.A0[:3, :3], arm.A0[:3, 3]
    k = R0[:, 2]
    mid = 0.5 * (robot.lower + robot.upper)
    q = mid.copy()
    q[1:4] = 0.0 if np.all((robot.lower[1:4] < 0) & (robot.upper[1:4] > 0)) else mid[1:4]
    p, _ = robot.fk_position_axis(q)
    d = np.array([p[0] - t0[0], p[1] - t0[1]])
    if np.linalg.norm(d) < 1e-6:  # folded over the pan axis: use the plane's own axes
        x = (R0 @ rot_z(mid[0]) @ arm.A1[:3, :3])[:, 0]
        d = x[:2]
    e_mid = d / np.linalg.norm(d)
    K0, Kc, Ks = arm.lateral_coeffs
    frame = ArmFrame(
        arm=arm,
        pan_point=np.array(t0[:2], dtype=float),
        e_mid=e_mid,
        pan_mid_rad=float(mid[0]),
        pan_sign=float(np.sign(k[2])) if abs(k[2]) > 0.5 else 1.0,
        pan_limits_rad=(float(robot.lower[0]), float(robot.upper[0])),
        lateral_amplitude_m=math.hypot(Kc, Ks),
    )
    _FRAMES[robot] = frame
    return frame


def exact_pose(
    frame: ArmFrame, P: np.ndarray, A: np.ndarray, lateral_fraction=0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact-pose IK for many targets at once, pan in the front half of its circle.

    The lateral equations are solved by :func:`planner.analytic.kernels.lateral_many`
    (the analytic IK's own kernel: right with and without the tool point's offset from
    the roll axis), then the planar part in closed form with both elbows.

    Args:
        frame: the arm (see :func:`arm_frame`).
        P: (N, 3) tool points [m], base frame.
        A: (N, 3) unit tool axes, base frame. Rows whose axis is along the pan axis
            (vertical) are solved with the tool point's lateral offset from the arm plane
            set to ``lateral_fraction`` of the roll offset (any value works for them).
        lateral_fraction: see A, in [-1, 1]; a number or one per row (N,).

    Returns:
        q (N, 5) [rad] (the branch with the largest joint-limit margin; NaN where none),
        ok (N,) whether a configuration exists with every joint but pan inside its limits
        (pan is left to the caller: the answer is the same at every pan angle),
        margin (N,) that configuration's smallest distance from a joint limit or from the
        two-link reach boundary (as :func:`planner.approach` measures it) [rad].
    """
    arm = frame.arm
    # writeable copies: numba compiles a read-only array as another type, another kernel
    P = np.array(np.atleast_2d(np.asarray(P, dtype=float)), order="C")
    A = np.array(np.broadcast_to(np.asarray(A, dtype=float), P.shape), order="C")
    n = len(P)
    R0, t0 = arm.A0[:3, :3], arm.A0[:3, 3]
    Mi, ti = arm.A1inv[:3, :3], arm.A1inv[:3, 3]
    x0 = (P - t0) @ R0
    a0 = A @ R0
    f = np.clip(np.broadcast_to(np.asarray(lateral_fraction, dtype=float), (n,)), -1, 1)
    q0, q4, good, _ = K.lateral_many(arm.packed, P, A, np.ascontiguousarray(f), 8)
    # pan: the front half of the circle about the middle of the range (the other half
    # points the arm plane away from the target)
    dq0 = np.mod(np.nan_to_num(q0) - frame.pan_mid_rad + math.pi, 2 * math.pi) - math.pi
    good &= np.abs(dq0) < math.pi / 2
    q0 = frame.pan_mid_rad + dq0
    q4w, inside4 = wrap_into(np.nan_to_num(q4), float(arm.lower[4]), float(arm.upper[4]))
    good &= inside4
    # planar part
    Q0, Q4 = q0.reshape(-1), q4w.reshape(-1)
    c, s = np.cos(Q0), np.sin(Q0)
    X = np.repeat(x0, 4, 0)
    Aa = np.repeat(a0, 4, 0)
    xr = np.stack([c * X[:, 0] + s * X[:, 1], -s * X[:, 0] + c * X[:, 1], X[:, 2]], -1)
    ar = np.stack([c * Aa[:, 0] + s * Aa[:, 1], -s * Aa[:, 0] + c * Aa[:, 1], Aa[:, 2]], -1)
    p1 = xr @ Mi.T + ti
    a1 = ar @ Mi.T
    h = arm.h(Q4)
    g = arm.g(Q4)
    beta = np.arctan2(a1[:, 1], a1[:, 0]) - np.arctan2(h[:, 1], h[:, 0])
    # both elbow branches' limit margins and q1..q3 (the compiled planar solve)
    mm, qq = K.margins_many(arm.packed, p1, g, beta)
    mm = mm.reshape(n, 4, 2)
    qq = qq.reshape(n, 4, 2, 3)
    mm = np.where(good[..., None], mm, -np.inf)
    flat = mm.reshape(n, 8)
    j = np.argmax(flat, axis=1)
    margin = flat[np.arange(n), j]
    ok = margin >= 0
    b, e = j // 2, j % 2
    q = np.full((n, 5), np.nan)
    rows = np.arange(n)
    q[:, 0] = q0[rows, b]
    q[:, 1:4] = qq[rows, b, e]
    q[:, 4] = q4w[rows, b]
    q[~ok] = np.nan
    return q, ok, margin


@dataclass(frozen=True)
class RadialReach:
    """The distances from the pan axis at which a target is reachable, approach exact.

    Attributes:
        z_m: the target's height in the base frame [m].
        axis_radial, axis_up: the tool axis' components along the arm plane's horizontal
            direction (positive: pointing away from the pan axis) and up.
        vertical: the axis is (anti)parallel to the pan axis; ``intervals_m`` are then
            horizontal distances in any direction (an annulus).
        intervals_m: ((lo, hi), ...) of feasible distances [m], sorted.
        lateral_band_m: (lo, hi) the lateral offsets [m] from the vertical plane through
            the pan axis for which ``intervals_m`` hold (horizontal axes; for vertical
            axes the offset is free and this is (-inf, inf)).
        lateral_centre_m: the middle of the full lateral range the roll allows.
        pan_offset_rad: (lo, hi) how far the pan turns from the plane's nominal direction
            to put the tool point on the target, over the samples (about +-asin(7.9 mm/rho)).
    """

    z_m: float
    axis_radial: float
    axis_up: float
    vertical: bool
    intervals_m: tuple[tuple[float, float], ...]
    lateral_band_m: tuple[float, float]
    lateral_centre_m: float
    pan_offset_rad: tuple[float, float]

    @property
    def empty(self) -> bool:
        return not self.intervals_m

    def contains(self, rho: float) -> bool:
        return any(lo <= rho <= hi for lo, hi in self.intervals_m)

    def margin(self, rho: float) -> float:
        """Signed distance [m] of rho inside the nearest interval (negative outside)."""
        if not self.intervals_m:
            return -math.inf
        return max(min(rho - lo, hi - rho) for lo, hi in self.intervals_m)


def _rows(frame: ArmFrame, rho: np.ndarray, lateral, z: float, a_r: float, a_z: float):
    e = frame.e_mid
    n = np.array([-e[1], e[0]])
    lateral = np.broadcast_to(np.asarray(lateral, dtype=float), rho.shape)
    xy = frame.pan_point + rho[:, None] * e + lateral[:, None] * n
    P = np.column_stack([xy, np.full(len(rho), z)])
    A = np.array([a_r * e[0], a_r * e[1], a_z])
    return P, A


def _feasible(frame, rho, configs, z, a_r, a_z):
    """ok (len(configs), n) and pan (len(configs), n) for rho (n,) and every config
    (lateral offset [m], lateral fraction for vertical axes), in one solve."""
    k, n = len(configs), len(rho)
    lat = np.repeat([c[0] for c in configs], n)
    frac = np.repeat([c[1] for c in configs], n)
    P, A = _rows(frame, np.tile(rho, k), lat, z, a_r, a_z)
    q, ok, _ = exact_pose(frame, P, A, frac)
    return ok.reshape(k, n), q[:, 0].reshape(k, n)


def _intervals(frame, configs, z, a_r, a_z, r_max, combine):
    """Feasible rho intervals on [0, r_max]: for a list of configs, combined with
    ``combine`` ("all": feasible for every config, "any": for at least one)."""
    grid = np.arange(0.0, r_max + _STEP, _STEP)

    def feas(rho):
        ok, _ = _feasible(frame, rho, configs, z, a_r, a_z)
        return ok.all(axis=0) if combine == "all" else ok.any(axis=0)

    ok = feas(grid)
    if not ok.any():
        return []
    change = np.nonzero(ok[1:] != ok[:-1])[0]
    lo, hi = grid[change].copy(), grid[change + 1].copy()
    lo_ok = ok[change]
    if len(change):
        # multisection: every bracket cut into 16 in one vectorised solve, three times
        # (2 mm / 16**3 = 0.5 um), instead of eleven sequential bisections
        t = np.linspace(0.0, 1.0, _SECTIONS + 1)[1:-1]
        for _ in range(_ROUNDS):
            pts = lo[:, None] + t[None, :] * (hi - lo)[:, None]
            same = feas(pts.reshape(-1)).reshape(pts.shape) == lo_ok[:, None]
            # the first cut whose feasibility differs from the bracket's low end
            first = np.where((~same).any(axis=1), np.argmax(~same, axis=1), len(t))
            new_lo = np.where(first > 0, pts[np.arange(len(lo)), np.maximum(first - 1, 0)], lo)
            new_hi = np.where(
                first < len(t), pts[np.arange(len(lo)), np.minimum(first, len(t) - 1)], hi
            )
            lo, hi = new_lo, new_hi
    edges = np.where(lo_ok, lo, hi)  # the feasible side of each change
    out = []
    start = 0.0 if ok[0] else None
    for x, rising in zip(edges, ~lo_ok, strict=True):
        if rising:
            start = float(x)
        elif start is not None:
            out.append((start, float(x)))
            start = None
    if start is not None:
        out.append((start, float(grid[-1])))
    return [(a, b) for a, b in out if b - a > 1e-6]


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def radial_reach(
    robot: Robot,
    z: float,
    axis_radial: float,
    axis_up: float,
    band_fraction: float = LATERAL_BAND,
) -> RadialReach:
    """The feasible distances from the pan axis for a target at height z with a tool axis
    (axis_radial along the arm plane's horizontal direction, axis_up along +z).

    For a horizontal (non-vertical) axis the intervals hold at every lateral offset in
    the returned band (the middle ``band_fraction`` of what the roll allows: 60 % by
    default, :data:`WIDE_BAND` for the second search); for a vertical axis they are the
    distances at which some roll works.

    Results are cached per robot, (z, axis) to 1e-9 and band.

    Args:
        robot: the arm.
        z: the target's height in the base frame [m].
        axis_radial, axis_up: the axis components (normalised here).

    Returns:
        :class:`RadialReach`.
    """
    frame = arm_frame(robot)
    nrm = math.hypot(axis_radial, axis_up)
    a_r, a_z = axis_radial / nrm, axis_up / nrm
    key = (round(z, 9), round(a_r, 9), round(a_z, 9), band_fraction)
    cache = _CACHE.setdefault(robot, {})
    if key in cache:
        return cache[key]
    reach = _sum_of_links(frame)
    if abs(a_r) < VERTICAL_TOL:
        a_z = math.copysign(1.0, a_z)
        configs = [(0.0, f) for f in _LATERAL_FRACTIONS]
        iv = _intervals(frame, configs, z, 0.0, a_z, reach, "any")
        result = RadialReach(z, 0.0, a_z, True, tuple(iv), (-math.inf, math.inf), 0.0, (0.0, 0.0))
        result = _with_pan_offsets(frame, result, configs)
    else:
        lateral = _lateral_range(frame, z, a_r, a_z, reach)
        if lateral is None:
            result = RadialReach(z, a_r, a_z, False, (), (0.0, 0.0), 0.0, (0.0, 0.0))
        else:
            centre, half = lateral
            w = band_fraction * half
            band = (centre - w, centre + w)
            configs = list(dict.fromkeys([(band[0], 0.0), (centre, 0.0), (band[1], 0.0)]))
            iv = _intervals(frame, configs, z, a_r, a_z, reach, "all")
            result = RadialReach(z, a_r, a_z, False, tuple(iv), band, centre, (0.0, 0.0))
            result = _with_pan_offsets(frame, result, configs)
    cache[key] = result
    return result


def _sum_of_links(frame: ArmFrame) -> float:
    arm = frame.arm
    lu, lv = float(np.hypot(*arm.u[:2])), float(np.hypot(*arm.v[:2]))
    tool = float(np.linalg.norm(arm.w[:2])) + float(np.linalg.norm(arm.t5))
    a1 = float(np.linalg.norm(arm.A1[:2, 3]))
    return lu + lv + tool + a1 + 0.02


def plane_offset(frame: ArmFrame, z: float, a_r: float, a_z: float) -> float:
    """The lateral offset [m] from the vertical plane through the pan axis along the arm
    plane's direction at which a tool point with a horizontal-ish axis (a_r, a_z) lies in
    the arm plane that holds that axis (the middle of what the roll allows; for an arm
    whose tool point lies on the roll axis, the one offset it can have).

    The axis equation of :func:`planner.analytic.kernels.lateral_terms` gives the pan
    (the front root), then the position equation's residual there is the distance, along
    the plane's normal, from the plane to a point on the radial line."""
    arm = frame.arm
    P, A = _rows(frame, np.array([0.2]), 0.0, z, a_r, a_z)
    A = A / np.linalg.norm(A)
    e0, ec, es, d0, dc, ds = K.lateral_terms(arm.packed, *P[0], *A)
    H0 = arm.axis_lateral_coeffs[0]
    amp = math.hypot(ec, es)
    if amp < 1e-300:
        return 0.0
    d = math.acos(min(1.0, max(-1.0, (H0 - e0) / amp)))
    best = None
    for q0 in (math.atan2(es, ec) + d, math.atan2(es, ec) - d):
        front = abs(math.remainder(q0 - frame.pan_mid_rad, 2 * math.pi))
        if best is None or front < best[0]:
            best = (front, q0)
    q0 = best[1]
    D = d0 + dc * math.cos(q0) + ds * math.sin(q0)
    normal = np.array(K.plane_normal(arm.packed, q0))
    e = frame.e_mid
    along = float(normal[0] * -e[1] + normal[1] * e[0])  # d(D) / d(lateral offset)
    return -D / along if abs(along) > 1e-9 else 0.0


def _lateral_range(frame, z, a_r, a_z, reach) -> tuple[float, float] | None:
    """Centre and half width [m] of the lateral offsets reachable with the axis exact at
    every sampled radial distance of the widest in-plane interval; None when there are
    none. An arm whose tool point lies on the roll axis (no lateral reach) has half width
    0 at :func:`plane_offset`."""
    amp = frame.lateral_amplitude_m
    if amp < K.LATERAL_ZERO:
        centre = plane_offset(frame, z, a_r, a_z)
        iv = _intervals(frame, [(centre, 0.0)], z, a_r, a_z, reach, "all")
        return (centre, 0.0) if iv else None
    iv = []
    for lat in (0.0, 0.5 * amp, -0.5 * amp):  # the band need not contain 0
        iv = _intervals(frame, [(lat, 0.0)], z, a_r, a_z, reach, "all")
        if iv:
            break
    if not iv:
        return None
    lo, hi = max(iv, key=lambda t: t[1] - t[0])
    rho = np.linspace(lo, hi, 7)[1:-1]
    lats = np.linspace(-1.6 * amp, 1.6 * amp, 97)
    ok, _ = _feasible(frame, rho, [(v, 0.0) for v in lats], z, a_r, a_z)
    col = ok.all(axis=1)
    if not col.any():
        col = ok.any(axis=1)
        if not col.any():
            return None
    idx = np.nonzero(col)[0]
    runs = np.split(idx, np.nonzero(np.diff(idx) > 1)[0] + 1)
    run = max(runs, key=len)
    a, b = lats[run[0]], lats[run[-1]]
    return 0.5 * (a + b), 0.5 * (b - a)


def _with_pan_offsets(frame, result: RadialReach, configs) -> RadialReach:
    """Fill in how far pan departs from the nominal plane direction over the intervals."""
    if result.empty:
        return result
    rho = np.concatenate([np.linspace(lo, hi, 7) for lo, hi in result.intervals_m])
    ok, pan = _feasible(frame, rho, configs, result.z_m, result.axis_radial, result.axis_up)
    if not ok.any():
        return result
    o = pan[ok] - frame.pan_mid_rad
    return RadialReach(
        result.z_m,
        result.axis_radial,
        result.axis_up,
        result.vertical,
        result.intervals_m,
        result.lateral_band_m,
        result.lateral_centre_m,
        (float(o.min()), float(o.max())),
    )
