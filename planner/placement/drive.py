"""LeKiwi's drive: a holonomic path (x, y, yaw) from where the base stands to its planned
pose, with its footprint clear of the floor's keep-outs and obstacles.

**The footprint** during the drive is a disc about the base centre: the larger of the
base's own radius (:func:`planner.placement.footprint_radius`, from the model's wheels
and plates) and the horizontal reach of the arm folded in its travel pose
(:data:`TRAVEL_POSE_DEG`, checked in :func:`travel_envelope`). Because it is a disc, the
yaw does not change what the base touches, and the path is planned for its centre.

**The obstacles** (:func:`floor_obstacles`): every keep-out of ``[scene.mobile_base]``,
and the floor outline of every scene obstacle and of the table whose lowest point is
below the top of the robot in its travel pose (obstacles in the robot's base frame ride
along and are left out). Each is grown by the footprint radius plus a margin (default
50 mm).

**The scene at a height** (:func:`scene_sections`): the floor-plan polygons where a
point at a given height lies inside the table or an obstacle fixed in the world (the
rule of :func:`planner.verdict.inside_scene`); the base placement keeps a target given
in the robot's base frame, which moves with the base, out of them.

**The path** is the shortest one in the visibility graph of the grown obstacles (the
classic exact method for a disc among polygons, Lozano-Perez and Wesley 1979): its nodes
are the start, the goal and points on arcs about every convex corner of the obstacles,
placed on the circumscribed polygon of the grown corner so that the straight line between
two neighbours never cuts into it; an edge joins two nodes when the segment's exact
distance from every obstacle piece is at least the grown radius (and it stays inside the
floor region). The graph is searched with A* (Euclidean heuristic), edges evaluated when
a node is expanded (lazily), so only the part of the graph towards the goal is built.
Near the start and the goal the margin is what those poses have when they stand closer
than the margin (never less than touching).

**The profile** is time-optimal for a path with corners: the base stops at each corner
(a holonomic base can, and must, to turn a corner without leaving the path) and drives
each straight piece with a trapezoidal (or triangular) speed profile under the speed and
acceleration limits; the turn from the start yaw to the goal yaw is shared among the
pieces in proportion to their length and follows the same profile, so its rate and
acceleration limits bound the piece's duration too.

**Commands** (:meth:`DrivePlan.commands`) are LeKiwi's body-frame velocities
``x.vel``, ``y.vel`` [m/s], ``theta.vel`` [rad/s here, deg/s in exports], one per frame,
each the constant twist that carries the base from the pose of its frame to the pose of
the next in one frame time (the SE(2) logarithm), so the commands integrated, as the
driver holds each for a frame, end exactly on the planned poses.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np
from scipy.spatial import ConvexHull

from planner.errors import InputError
from planner.model import Robot
from planner.placement.keepouts import KeepOuts
from planner.problem import Problem
from planner.problem.polygon import point_in_polygon

__all__ = [
    "BLEND_M",
    "DEFAULT_MARGIN_M",
    "DrivePiece",
    "MIN_COMMAND_FPS",
    "segments_clear",
    "segments_clearance",
    "DriveLimits",
    "DrivePlan",
    "FloorObstacles",
    "MAX_DRIVE_NODES",
    "TRAVEL_POSE_DEG",
    "floor_obstacles",
    "plan_drive",
    "se2_exp",
    "scene_sections",
    "se2_log",
    "travel_envelope",
]

DEFAULT_MARGIN_M = 0.05
"""[m] Clearance of the footprint from every obstacle along the drive (default)."""
TRAVEL_POSE_DEG = (0.0, -95.0, 45.0, -90.0, 0.0)
"""The arm during the drive, LeRobot degrees: upper arm back against its stop, forearm
and wrist folded up over the base; within the base's footprint and 26 mm clear of its own
links on the built-in LeKiwi."""
MAX_DRIVE_NODES = 4000
"""Most nodes of the visibility graph (corner arc points clear of every obstacle and
inside the region); a scene past it is refused."""
BLEND_M = 0.005
"""[m] How far a corner's blend may leave the corner (less where the blend would come
closer to an obstacle than the margin: then a quarter, a sixteenth, then a stop)."""
MIN_COMMAND_FPS = 10.0
"""Command rates from this up keep the per-frame twists within the speed limit."""
_ARC_STEP = math.radians(30.0)
_NODE_OUT = 1e-3  # [m] nodes sit this far outside the grown obstacles
_CHUNK = 4_000_000


@dataclass(frozen=True)
class DriveLimits:
    """Speed and acceleration limits of the drive.

    Defaults: LeRobot's fastest LeKiwi teleoperation level (0.3 m/s, 90 deg/s); the
    accelerations (0.5 m/s^2, 180 deg/s^2) bring either to full speed in a third or half
    of a second. The speed bounds the norm of (x.vel, y.vel).
    """

    speed_m_s: float = 0.3
    yaw_rate_rad_s: float = math.radians(90.0)
    accel_m_s2: float = 0.5
    yaw_accel_rad_s2: float = math.radians(180.0)

    def __post_init__(self) -> None:
        bounds = {
            "speed_m_s": 3.0,
            "yaw_rate_rad_s": math.radians(720.0),
            "accel_m_s2": 10.0,
            "yaw_accel_rad_s2": math.radians(3600.0),
        }
        for name, most in bounds.items():
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0 < v <= most):
                raise InputError(f"drive limit {name} must be > 0 and at most {most:g}, got {v!r}")


@dataclass(frozen=True, eq=False)
class FloorObstacles:
    """What the base must keep clear of on the floor.

    Attributes:
        names: one per polygon (``keep_out[0]`` ..., an obstacle's name, ``table``).
        polygons: floor polygons [m], world.
        pieces: their convex pieces (:class:`~planner.placement.keepouts.KeepOuts`;
            ``owner`` indexes ``names``).
        travel_height_m: the robot's top in its travel pose; obstacles wholly above it
            are left out.
    """

    names: tuple[str, ...]
    polygons: tuple[np.ndarray, ...] = field(repr=False)
    pieces: KeepOuts = field(repr=False)
    travel_height_m: float = 0.0

    def clearance(self, points: np.ndarray) -> np.ndarray:
        """(N,) signed distance [m] of points (N, 2) from the nearest obstacle piece."""
        P = np.atleast_2d(np.asarray(points, dtype=float))
        if not len(self.pieces):
            return np.full(len(P), math.inf)
        return self.pieces.point_distances(P, np.arange(len(self.pieces))).min(axis=1)


def travel_envelope(robot: Robot, q_deg: Sequence[float] = TRAVEL_POSE_DEG) -> tuple[float, float]:
    """(radius [m], height [m]): the arm's horizontal reach from the base centre and its
    top above the floor, folded at ``q_deg``, from the model's collision geometry (capsule
    and box ends, other geoms' bounding spheres)."""
    model = robot.model
    if robot.base_pose is None:
        raise InputError(f"robot {robot.name!r} has no mobile base")
    data = mujoco.MjData(model)
    adr = [model.joint(n).qposadr[0] for n in robot.joint_names]
    data.qpos[adr] = np.radians(np.asarray(q_deg, dtype=float))
    mujoco.mj_kinematics(model, data)
    root = model.body("lekiwi_base").id
    R0, p0 = data.xmat[root].reshape(3, 3), data.xpos[root]
    arm = model.body(robot.chain.base_body).id
    radius = height = 0.0
    for g in range(model.ngeom):
        b = int(model.geom_bodyid[g])
        k = b
        while k not in (0, arm):
            k = int(model.body_parentid[k])
        if k != arm:
            continue
        c, R, s = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3), model.geom_size[g]
        typ = model.geom_type[g]
        if typ in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
            pts, r = np.array([c + R[:, 2] * s[1], c - R[:, 2] * s[1]]), float(s[0])
        elif typ == mujoco.mjtGeom.mjGEOM_BOX:
            corners = np.array(list(itertools.product(*[(-a, a) for a in s[:3]])))
            pts, r = corners @ R.T + c, 0.0
        else:
            pts, r = c[None], float(model.geom_rbound[g])
        local = (pts - p0) @ R0
        radius = max(radius, float(np.max(np.hypot(local[:, 0], local[:, 1]))) + r)
        height = max(height, float(np.max(local[:, 2])) + r)
    return radius, height


def floor_obstacles(problem: Problem, travel_height_m: float) -> FloorObstacles:
    """The keep-outs, and the floor outlines of the scene's obstacles and table that
    reach below ``travel_height_m`` (world frame; the convex hull of each solid's
    corners, a cylinder's end circles on their circumscribed 24-gons)."""
    mb = problem.scene.mobile_base
    names: list[str] = []
    polys: list[np.ndarray] = []
    if mb is not None:
        for i, K in enumerate(mb.keep_outs):
            names.append(f"keep_out[{i}]")
            polys.append(np.asarray(K, dtype=float))
    sc = problem.scene
    for o in sc.obstacles:
        if o.frame == "base":
            continue  # rides along with the robot
        T_world_frame = np.eye(4) if o.frame == "world" else problem.T_world_workpiece(o.frame)
        T = T_world_frame @ o.T_frame_obstacle()
        if o.shape == "box":
            local = np.array(list(itertools.product(*[(-a / 2, a / 2) for a in o.size])))
        else:
            t = np.linspace(0.0, 2 * math.pi, 24, endpoint=False)
            rr = o.radius / math.cos(math.pi / 24)
            ring = np.column_stack([rr * np.cos(t), rr * np.sin(t)])
            local = np.vstack(
                [np.column_stack([ring, np.full(24, z)]) for z in (-o.length / 2, o.length / 2)]
            )
        W = local @ T[:3, :3].T + T[:3, 3]
        if W[:, 2].min() >= travel_height_m:
            continue
        polys.append(_hull(W[:, :2]))
        names.append(o.name)
    tb = sc.table
    if tb is not None and tb.region is not None and tb.height < travel_height_m:
        polys.append(np.asarray(tb.region, dtype=float))
        names.append("table")
    pieces = KeepOuts.from_polygons(polys) if polys else KeepOuts([], [])
    return FloorObstacles(tuple(names), tuple(polys), pieces, travel_height_m)


SECTION_SIDES = 32
"""Sides of the polygon a cylinder's circular ends are drawn on (circumscribed) when a
solid is cut at a height (:func:`scene_sections`)."""


def scene_sections(
    problem: Problem, z_m: float, tolerance_m: float
) -> tuple[tuple[str, ...], tuple[np.ndarray, ...]]:
    """(labels, polygons): where in the floor plan a point at height ``z_m`` [m] (world)
    lies inside a solid of the scene fixed in the world, by the rule of
    :func:`planner.verdict.inside_scene`: deeper than ``tolerance_m`` inside the table
    (below its top, over its region) or inside an obstacle given in the world or a
    workpiece frame.

    Each polygon (counter-clockwise, world [m]) holds the horizontal section at ``z_m`` of
    one solid shrunk by the tolerance: the table's region, where ``z_m`` lies more than
    the tolerance below its top; a box's section exactly; a cylinder's that of the prism
    on its ends' circumscribed :data:`SECTION_SIDES`-gons (a little larger, never
    smaller). A solid that does not reach the height, or whose section has no area, gives
    none. The labels are the words of ``inside_scene`` ("the table, 111 mm below its
    top", "obstacle 'box'"). Left out: a table without a region (it is everywhere) and
    obstacles in the robot's base frame (they ride along): a point that moves with the
    base meets those wherever the base stands.
    """
    z = float(z_m)
    tol = float(tolerance_m)
    labels: list[str] = []
    polys: list[np.ndarray] = []
    tb = problem.scene.table
    if tb is not None and tb.region is not None and z < tb.height - tol:
        labels.append(f"the table, {1000 * (tb.height - z):.0f} mm below its top")
        polys.append(np.asarray(tb.region, dtype=float))
    for o in problem.scene.obstacles:
        if o.frame == "base":
            continue  # rides along with the robot
        if o.shape == "box":
            half = 0.5 * np.asarray(o.size, dtype=float) - tol
            if np.any(half <= 0):
                continue
            local = np.array(list(itertools.product(*[(-a, a) for a in half])))
        else:
            r, h = o.radius - tol, 0.5 * o.length - tol
            if r <= 0 or h <= 0:
                continue
            t = np.linspace(0.0, 2 * math.pi, SECTION_SIDES, endpoint=False)
            rr = r / math.cos(math.pi / SECTION_SIDES)
            ring = np.column_stack([rr * np.cos(t), rr * np.sin(t)])
            local = np.vstack([np.column_stack([ring, np.full(len(t), e)]) for e in (-h, h)])
        T_world_frame = np.eye(4) if o.frame == "world" else problem.T_world_workpiece(o.frame)
        T = T_world_frame @ o.T_frame_obstacle()
        section = _section(local @ T[:3, :3].T + T[:3, 3], z)
        if section is not None:
            labels.append(f"obstacle {o.name!r}")
            polys.append(section)
    return tuple(labels), tuple(polys)


def _section(W: np.ndarray, z: float) -> np.ndarray | None:
    """The section at height z of the convex hull of the points W (N, 3): the convex hull
    of the points where the segments between points on either side of z cross it (with
    the points at z), counter-clockwise; None when it has no area."""
    dz = W[:, 2] - z
    on = np.abs(dz) <= 1e-12
    lo, hi = np.nonzero((dz < 0) & ~on)[0], np.nonzero((dz > 0) & ~on)[0]
    pts = [W[on, :2]]
    if len(lo) and len(hi):
        a, b = W[lo][:, None], W[hi][None]
        s = (z - a[..., 2]) / (b[..., 2] - a[..., 2])
        pts.append((a[..., :2] + s[..., None] * (b[..., :2] - a[..., :2])).reshape(-1, 2))
    xy = np.vstack(pts)
    if len(xy) < 3:
        return None
    try:
        h = ConvexHull(xy)
    except Exception:  # flat: the plane touches an edge or a face only
        return None
    if h.volume <= 1e-12:  # the hull's area, in 2-D
        return None
    return xy[h.vertices]


def _hull(xy: np.ndarray) -> np.ndarray:
    try:
        h = ConvexHull(xy)
        return xy[h.vertices]
    except Exception:  # a degenerate (flat) outline: thicken it by a millimetre
        lo, hi = xy.min(axis=0) - 5e-4, xy.max(axis=0) + 5e-4
        return np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])


# ----------------------------------------------------------------------------- SE(2)


def se2_exp(pose: np.ndarray, twist: np.ndarray, dt: float) -> np.ndarray:
    """The pose (x, y, yaw) after holding the body-frame twist (vx, vy, w) for dt."""
    x, y, th = (float(v) for v in pose)
    vx, vy, w = (float(v) * dt for v in twist)
    if abs(w) < 1e-9:
        a, b = 1.0 - w * w / 6.0, w / 2.0
    else:
        a, b = math.sin(w) / w, (1.0 - math.cos(w)) / w
    dx, dy = a * vx - b * vy, b * vx + a * vy
    c, s = math.cos(th), math.sin(th)
    return np.array([x + c * dx - s * dy, y + s * dx + c * dy, th + w])


def se2_log(p0: np.ndarray, p1: np.ndarray, dt: float) -> np.ndarray:
    """The body-frame twist (vx, vy, w) that carries pose p0 to p1 in dt
    (:func:`se2_exp` inverted)."""
    x0, y0, t0 = (float(v) for v in p0)
    x1, y1, t1 = (float(v) for v in p1)
    c, s = math.cos(t0), math.sin(t0)
    dxw, dyw = x1 - x0, y1 - y0
    dx, dy = c * dxw + s * dyw, -s * dxw + c * dyw
    w = t1 - t0
    if abs(w) < 1e-9:
        a, b = 1.0 - w * w / 6.0, w / 2.0
    else:
        a, b = math.sin(w) / w, (1.0 - math.cos(w)) / w
    det = a * a + b * b
    vx, vy = (a * dx + b * dy) / det, (-b * dx + a * dy) / det
    return np.array([vx, vy, w]) / dt


# ----------------------------------------------------------------------------- plan


@dataclass(frozen=True)
class DrivePiece:
    """One piece of a drive's path and its speed profile.

    Attributes:
        kind: ``line``, ``arc`` (a corner's blend, at constant speed) or ``turn`` (the
            base turning on the spot).
        p0: (2,) where it starts [m]; u: (2,) a line's unit direction; centre, radius,
            a0, sweep: an arc's centre [m], radius [m], start angle and signed sweep [rad].
        length: path length [m] (a turn's: the yaw turned [rad]); s0: path length before.
        v0, v1, vpeak: speeds at its ends and its top speed [m/s] (a turn's in rad/s);
            accel: the acceleration it uses.
        t0, duration: when it starts and how long it takes [s].
    """

    kind: str
    p0: tuple[float, float]
    length: float
    s0: float
    v0: float
    v1: float
    vpeak: float
    accel: float
    t0: float
    duration: float
    u: tuple[float, float] = (0.0, 0.0)
    corner: int = -1
    centre: tuple[float, float] = (0.0, 0.0)
    radius: float = 0.0
    a0: float = 0.0
    sweep: float = 0.0

    def distance(self, tau: np.ndarray) -> np.ndarray:
        """Path length covered [m] at local times tau (N,) [s]."""
        tau = np.clip(tau, 0.0, self.duration)
        if self.kind == "arc" or self.accel <= 0:
            return np.minimum(self.v0 * tau, self.length)
        a, v0, v1, vp = self.accel, self.v0, self.v1, self.vpeak
        ta, td = (vp - v0) / a, (vp - v1) / a
        da = (vp * vp - v0 * v0) / (2 * a)
        dd = (vp * vp - v1 * v1) / (2 * a)
        tc = max(0.0, self.duration - ta - td)
        t2 = tau - ta - tc
        s = np.where(
            tau < ta,
            v0 * tau + 0.5 * a * tau * tau,
            np.where(
                tau < ta + tc,
                da + vp * (tau - ta),
                self.length - dd + vp * t2 - 0.5 * a * t2 * t2,
            ),
        )
        return np.clip(s, 0.0, self.length)

    def points(self, d: np.ndarray) -> np.ndarray:
        """(N, 2) points at path lengths d (N,) from the piece's start."""
        if self.kind == "arc":
            ang = self.a0 + np.sign(self.sweep) * d / self.radius
            return np.column_stack(
                [
                    self.centre[0] + self.radius * np.cos(ang),
                    self.centre[1] + self.radius * np.sin(ang),
                ]
            )
        if self.kind == "turn":
            return np.repeat(np.array(self.p0)[None], len(d), axis=0)
        return np.array(self.p0)[None] + d[:, None] * np.array(self.u)[None]


def _line_profile(L: float, v0: float, v1: float, vmax: float, a: float) -> tuple[float, float]:
    """(duration [s], top speed) of a straight run of length L from speed v0 to v1 with
    acceleration a and speed at most vmax (|v1^2 - v0^2| <= 2 a L)."""
    if L <= 0:
        return 0.0, max(v0, v1)
    vp = min(vmax, math.sqrt(max(0.0, (2 * a * L + v0 * v0 + v1 * v1) / 2)))
    vp = max(vp, v0, v1)
    da = (vp * vp - v0 * v0) / (2 * a)
    dd = (vp * vp - v1 * v1) / (2 * a)
    dc = max(0.0, L - da - dd)
    T = (vp - v0) / a + (vp - v1) / a + (dc / vp if vp > 0 else 0.0)
    return T, vp


def _blend(prev, c, nxt, delta, cap):
    """The circular blend of the corner c between prev and nxt that leaves the corner by
    at most delta [m] with tangent lengths at most cap: (t1, t2, centre, radius, a0,
    sweep), or None (collinear, a reversal, or no room)."""
    u1, u2 = c - prev, nxt - c
    l1, l2 = float(np.linalg.norm(u1)), float(np.linalg.norm(u2))
    if l1 < 1e-12 or l2 < 1e-12 or delta <= 0:
        return None
    u1, u2 = u1 / l1, u2 / l2
    cr = float(_cross(u1, u2))
    th = math.atan2(abs(cr), float(u1 @ u2))
    if th < 1e-9 or th > math.pi - 1e-3:
        return None
    half = th / 2
    r = delta * math.cos(half) / (1 - math.cos(half))
    lt = r * math.tan(half)
    if lt > cap:
        lt = cap
        r = lt / math.tan(half)
    if r < 1e-6:
        return None
    sgn = 1.0 if cr > 0 else -1.0
    t1, t2 = c - lt * u1, c + lt * u2
    n1 = sgn * np.array([-u1[1], u1[0]])
    centre = t1 + r * n1
    a0 = math.atan2(t1[1] - centre[1], t1[0] - centre[0])
    return t1, t2, centre, r, a0, sgn * th


def _build_pieces(W: np.ndarray, deltas: Sequence[float], lim: DriveLimits) -> list[DrivePiece]:
    """The pieces of the path through the corners W (K, 3) with blends of deviation
    deltas[i] at inner corner i, and the time-optimal speed profile along them: a speed
    cap from the speed, turn-rate and arc (centripetal) limits, a forward and a backward
    pass over the pieces' end speeds, then the fastest profile on each line."""
    xy = W[:, :2]
    S_poly = float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()) if len(W) > 1 else 0.0
    dyaw = float(W[-1, 2] - W[0, 2])
    if S_poly < 1e-9:
        if abs(dyaw) < 1e-12:
            return []
        T, vp = _line_profile(abs(dyaw), 0.0, 0.0, lim.yaw_rate_rad_s, lim.yaw_accel_rad_s2)
        return [
            DrivePiece(
                "turn", tuple(xy[0]), abs(dyaw), 0.0, 0.0, 0.0, vp, lim.yaw_accel_rad_s2, 0.0, T
            )
        ]
    geo = []  # (kind, p0, p1 or arc data, length)
    cur = xy[0]
    n = len(xy)
    for i in range(1, n - 1):
        prev, c, nxt = xy[i - 1], xy[i], xy[i + 1]
        cap = 0.5 * min(np.linalg.norm(c - prev), np.linalg.norm(nxt - c))
        b = _blend(prev, c, nxt, deltas[i - 1], cap)
        if b is None:
            geo.append(("line", cur, c))
            geo.append(("stop", c, c))
            cur = c
            continue
        t1, t2, centre, r, a0, sweep = b
        geo.append(("line", cur, t1))
        geo.append(("arc", t1, (centre, r, a0, sweep, i - 1)))
        cur = t2
    geo.append(("line", cur, xy[-1]))
    lengths = []
    for kind, p0, x in geo:
        if kind == "line":
            lengths.append(float(np.linalg.norm(x - p0)))
        elif kind == "arc":
            lengths.append(abs(x[1] * x[3]))
        else:
            lengths.append(0.0)
    S = float(sum(lengths))
    k = abs(dyaw) / S
    vcap = min(lim.speed_m_s / _ARC_FACTOR(lim), lim.yaw_rate_rad_s / k if k > 0 else math.inf)
    acap = min(lim.accel_m_s2, lim.yaw_accel_rad_s2 / k if k > 0 else math.inf)
    # the speed at each piece's ends: arcs and stops hold one speed
    hold = []
    for (kind, _p0, x), _L in zip(geo, lengths, strict=True):
        if kind == "arc":
            hold.append(min(vcap, math.sqrt(acap * x[1])))
        elif kind == "stop":
            hold.append(0.0)
        else:
            hold.append(None)
    m = len(geo)
    v_in = [0.0] * m
    v_out = [0.0] * m
    for _ in range(2):  # forward then backward passes, twice for the arcs' coupling
        v = 0.0
        for i in range(m):
            if hold[i] is None:
                v_in[i] = v
                v = math.sqrt(v * v + 2 * acap * lengths[i])
                v_out[i] = v = min(v, _next_hold(hold, i, vcap))
            else:
                hold[i] = min(hold[i], v)
                v_in[i] = v_out[i] = v = hold[i]
        v = 0.0
        for i in range(m - 1, -1, -1):
            if hold[i] is None:
                v_out[i] = min(v_out[i], v)
                v = math.sqrt(v_out[i] ** 2 + 2 * acap * lengths[i])
                v_in[i] = v = min(v_in[i], v)
            else:
                hold[i] = min(hold[i], v)
                v_in[i] = v_out[i] = v = hold[i]
    pieces: list[DrivePiece] = []
    t = s0 = 0.0
    for i, (kind, p0, x) in enumerate(geo):
        L = lengths[i]
        if kind == "stop":
            continue
        if kind == "line":
            if L < 1e-12:
                continue
            T, vp = _line_profile(L, v_in[i], v_out[i], vcap, acap)
            u = (x - p0) / L
            pieces.append(
                DrivePiece("line", tuple(p0), L, s0, v_in[i], v_out[i], vp, acap, t, T, u=tuple(u))
            )
        else:
            centre, r, a0, sweep, _corner = x
            v = hold[i]
            T = L / v if v > 0 else 0.0
            pieces.append(
                DrivePiece(
                    "arc",
                    tuple(p0),
                    L,
                    s0,
                    v,
                    v,
                    v,
                    0.0,
                    t,
                    T,
                    corner=x[4],
                    centre=tuple(centre),
                    radius=r,
                    a0=a0,
                    sweep=sweep,
                )
            )
        t += pieces[-1].duration
        s0 += L
    return pieces


def _next_hold(hold, i, vcap):
    return (
        hold[i + 1]
        if i + 1 < len(hold) and hold[i + 1] is not None
        else (0.0 if i + 1 == len(hold) else vcap)
    )


def _ARC_FACTOR(lim: DriveLimits) -> float:
    # the speed a shade under the limit: a frame's constant twist runs along an arc, a
    # factor of at most 1 + (w dt)^2 / 24 longer than the chord (1e-3 at 10 frames/s)
    return 1.0 + (lim.yaw_rate_rad_s / MIN_COMMAND_FPS) ** 2 / 24.0


@dataclass(frozen=True, eq=False)
class DrivePlan:
    """A planned drive.

    Attributes:
        status: ``ok`` (a path), ``no_path`` (``reason`` says why) or ``none`` (the base
            stands at its goal already).
        start, goal: (x [m], y [m], yaw [rad]).
        waypoints: (W, 3) the visibility graph's corners, start and goal included (the
            base rounds each corner on a blend, ``pieces``).
        pieces: the path's :class:`DrivePiece` (lines, corner blends, a turn on the spot).
        footprint_radius_m: the disc driven; margin_m: the clearance asked for.
        min_clearance_m: the footprint's smallest clearance from any obstacle along the
            path (exact on the lines, every 2 mm on the blends), ``inf`` without obstacles.
        nearest_obstacle: the obstacle it is nearest to ('' without).
        limits: the :class:`DriveLimits`.
        nodes, expanded: the visibility graph's size and the nodes A* expanded.
    """

    status: str
    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    waypoints: np.ndarray = field(repr=False)
    pieces: tuple[DrivePiece, ...] = field(repr=False)
    footprint_radius_m: float
    margin_m: float
    min_clearance_m: float
    nearest_obstacle: str
    limits: DriveLimits
    reason: str = ""
    nodes: int = 0
    expanded: int = 0

    @property
    def feasible(self) -> bool:
        return self.status in ("ok", "none")

    @property
    def duration_s(self) -> float:
        return self.pieces[-1].t0 + self.pieces[-1].duration if self.pieces else 0.0

    @property
    def length_m(self) -> float:
        return float(sum(p.length for p in self.pieces if p.kind != "turn"))

    @property
    def turn_rad(self) -> float:
        return float(self.goal[2] - self.start[2]) if self.status == "ok" else 0.0

    def pose_at(self, t) -> np.ndarray:
        """(N, 3) planned poses at times t [s] (held at the ends)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.empty((len(t), 3))
        s = np.array(self.start, dtype=float)
        out[:] = s
        if not self.pieces:
            return out
        g = np.array(self.goal, dtype=float)
        S = self.length_m
        t = np.clip(t, 0.0, self.duration_s)
        starts = np.array([p.t0 for p in self.pieces])
        idx = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.pieces) - 1)
        for i in np.unique(idx):
            m = idx == i
            p = self.pieces[i]
            d = p.distance(t[m] - p.t0)
            out[m, :2] = p.points(d)
            if p.kind == "turn":
                out[m, 2] = s[2] + np.sign(g[2] - s[2]) * d
            else:
                out[m, 2] = s[2] + (g[2] - s[2]) * (p.s0 + d) / S
        out[t >= self.duration_s] = g
        return out

    def frame_times(self, fps: float) -> np.ndarray:
        """(K,) frame times k / fps up to the first at or after the end."""
        K = int(math.ceil(self.duration_s * fps - 1e-9)) + 1
        return np.arange(K) / fps

    def commands(self, fps: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(times (K,), planned poses (K, 3), body twists (K, 3) [m/s, m/s, rad/s]): the
        command of frame k carries the pose of frame k to that of frame k + 1 in 1 / fps
        (the last frame's is zero: the base stands at its goal)."""
        t = self.frame_times(fps)
        poses = self.pose_at(t)
        poses[-1] = self.goal
        tw = np.zeros((len(t), 3))
        for k in range(len(t) - 1):
            tw[k] = se2_log(poses[k], poses[k + 1], 1.0 / fps)
        return t, poses, tw

    def path_points(self, step_m: float = 0.002) -> np.ndarray:
        """(N, 2) points along the path every ``step_m`` or closer (the ends included)."""
        pts = [np.array(self.start[:2])[None]]
        for p in self.pieces:
            n = max(1, int(math.ceil(p.length / step_m))) if p.kind != "turn" else 1
            pts.append(p.points(np.linspace(0.0, p.length if p.kind != "turn" else 0.0, n + 1)))
        return np.vstack(pts)


def segments_clearance(
    a: np.ndarray, b: np.ndarray, pieces: KeepOuts, idx: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Exact distance [m] of segments a[i]-b[i] (E, 2) from the convex pieces (0 when
    they touch or overlap), and the piece that is nearest: ((E,), (E,) piece index)."""
    a = np.atleast_2d(np.asarray(a, dtype=float))
    b = np.atleast_2d(np.asarray(b, dtype=float))
    E = len(a)
    if idx is None:
        idx = np.arange(len(pieces))
    idx = np.asarray(idx, dtype=int)
    if not len(idx) or not E:
        return np.full(E, math.inf), np.full(E, -1)
    V = pieces.V[idx]  # (S, m, 2)
    A, bb = pieces.A[idx], pieces.b[idx]
    S, m = V.shape[:2]
    out = np.empty(E)
    arg = np.empty(E, dtype=int)
    step = max(1, _CHUNK // max(1, S * m))
    for r0 in range(0, E, step):
        d = _piece_distances(a[r0 : r0 + step, None], b[r0 : r0 + step, None], V, A, bb)
        j = np.argmin(d, axis=1)
        out[r0 : r0 + step] = d[np.arange(len(d)), j]
        arg[r0 : r0 + step] = idx[j]
    return out, arg


def segments_clear(a: np.ndarray, b: np.ndarray, pieces: KeepOuts, need: np.ndarray) -> np.ndarray:
    """(E,) whether each segment a[i]-b[i] (E, 2) keeps at least need[i] [m] from every
    piece: :func:`segments_clearance` >= need, measuring only the pairs whose bounding
    circles come that close, the nearest circle first (on a cluttered floor most segments
    that fail, fail there), so the work goes with the pieces near each segment."""
    a = np.atleast_2d(np.asarray(a, dtype=float))
    b = np.atleast_2d(np.asarray(b, dtype=float))
    need = np.broadcast_to(np.asarray(need, dtype=float), (len(a),))
    ok = np.ones(len(a), dtype=bool)
    if not len(pieces) or not len(a):
        return ok
    # a segment's distance from a piece is at least its distance from the bounding circle
    lb = _point_seg(pieces.centre[None], a[:, None], b[:, None]) - pieces.radius[None]
    near = lb < need[:, None]

    def fails(e, k):
        return _piece_distances(a[e], b[e], pieces.V[k], pieces.A[k], pieces.b[k]) < need[e]

    e = np.flatnonzero(near.any(axis=1))
    first = np.argmin(lb[e], axis=1)
    ok[e[fails(e, first)]] = False
    near[e, first] = False
    e, k = np.nonzero(near & ok[:, None])
    if len(e):
        ok[e[fails(e, k)]] = False
    return ok


def _piece_distances(a, b, V, A, bb):
    """Distance of segments a-b (..., 2) from convex pieces with vertices V (..., m, 2) and
    halfplanes A x <= bb (A (..., m, 2), bb (..., m)), broadcast over the leading axes; 0
    where they touch or overlap."""
    p0, p1 = a[..., None, :], b[..., None, :]
    d = _seg_seg(p0, p1, V, np.roll(V, -1, axis=-2)).min(axis=-1)
    # a segment wholly inside a piece crosses no edge: its end is inside
    inside = ((p0 * A).sum(axis=-1) - bb).max(axis=-1) <= 0
    return np.where(inside, 0.0, d)


def _point_seg(x, p0, p1):
    dx, dy = p1[..., 0] - p0[..., 0], p1[..., 1] - p0[..., 1]
    rx, ry = x[..., 0] - p0[..., 0], x[..., 1] - p0[..., 1]
    L2 = np.maximum(dx * dx + dy * dy, 1e-300)
    t = np.clip((rx * dx + ry * dy) / L2, 0.0, 1.0)
    ex, ey = rx - t * dx, ry - t * dy
    return np.sqrt(ex * ex + ey * ey)


def _cross(u, v):
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _seg_seg(p0, p1, q0, q1):
    """Distance between segments p0-p1 and q0-q1 (broadcast over leading axes)."""
    r, s = p1 - p0, q1 - q0
    o1, o2 = _cross(r, q0 - p0), _cross(r, q1 - p0)
    o3, o4 = _cross(s, p0 - q0), _cross(s, p1 - q0)
    crossing = (o1 * o2 < 0) & (o3 * o4 < 0)
    d = np.minimum(
        np.minimum(_point_seg(p0, q0, q1), _point_seg(p1, q0, q1)),
        np.minimum(_point_seg(q0, p0, p1), _point_seg(q1, p0, p1)),
    )
    return np.where(crossing, 0.0, d)


def _corner_nodes(polygons: Sequence[np.ndarray], grow: float) -> np.ndarray:
    """Points about every convex corner of the polygons, on the circumscribed polygon of
    the arc of radius ``grow`` (so the chords between neighbours stay outside it)."""
    out = []
    for P in polygons:
        v = np.asarray(P, dtype=float)
        if _signed_area(v) < 0:
            v = v[::-1]
        n = len(v)
        for i in range(n):
            prev, cur, nxt = v[i - 1], v[i], v[(i + 1) % n]
            e0, e1 = cur - prev, nxt - cur
            if _cross(e0, e1) <= 0:  # reflex or flat: a shortest path never bends there
                continue
            a0 = math.atan2(-e0[0], e0[1])  # outward normals (the polygon is CCW)
            a1 = math.atan2(-e1[0], e1[1])
            span = (a1 - a0) % (2 * math.pi)
            k = max(1, math.ceil(span / _ARC_STEP))
            step = span / k
            rho = grow / math.cos(step / 2) + _NODE_OUT
            for j in range(k + 1):
                th = a0 + j * step
                out.append(cur + rho * np.array([math.cos(th), math.sin(th)]))
    return np.array(out).reshape(-1, 2)


def _signed_area(v: np.ndarray) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _region_nodes(region: np.ndarray | None) -> np.ndarray:
    """The region's reflex corners (where a path inside it bends), a millimetre in."""
    if region is None:
        return np.zeros((0, 2))
    v = np.asarray(region, dtype=float)
    if _signed_area(v) < 0:
        v = v[::-1]
    out = []
    n = len(v)
    for i in range(n):
        prev, cur, nxt = v[i - 1], v[i], v[(i + 1) % n]
        e0, e1 = cur - prev, nxt - cur
        if _cross(e0, e1) < 0:  # reflex: bend inwards around it
            u0 = e0 / np.linalg.norm(e0)
            u1 = e1 / np.linalg.norm(e1)
            inward = (u1 - u0) / max(np.linalg.norm(u1 - u0), 1e-12)
            out.append(cur + 1e-3 * inward)
    return np.array(out).reshape(-1, 2)


def _in_region(a: np.ndarray, b: np.ndarray, region: np.ndarray | None) -> np.ndarray:
    """(E,) whether segments a-b, whose ends lie inside the region, stay inside it (cross
    none of its edges)."""
    E = len(a)
    if region is None:
        return np.ones(E, dtype=bool)
    v = np.asarray(region, dtype=float)
    q0, q1 = v, np.roll(v, -1, axis=0)
    r, s = b - a, q1 - q0
    o1 = _cross(r[:, None], q0[None] - a[:, None])
    o2 = _cross(r[:, None], q1[None] - a[:, None])
    o3 = _cross(s[None], a[:, None] - q0[None])
    o4 = _cross(s[None], b[:, None] - q0[None])
    return ~((o1 * o2 < 0) & (o3 * o4 < 0)).any(axis=1)


def plan_drive(
    start: Sequence[float],
    goal: Sequence[float],
    obstacles: FloorObstacles,
    footprint_radius_m: float,
    *,
    region: np.ndarray | None = None,
    margin_m: float = DEFAULT_MARGIN_M,
    limits: DriveLimits | None = None,
) -> DrivePlan:
    """The shortest drive from ``start`` to ``goal`` (x [m], y [m], yaw [rad]) with the
    footprint disc clear of the obstacles by ``margin_m``, and its time-optimal profile.

    Raises:
        InputError: a bad margin, or a scene with more than :data:`MAX_DRIVE_NODES` corner
            points.
    """
    limits = limits or DriveLimits()
    if not (math.isfinite(margin_m) and 0.0 <= margin_m <= 1.0):
        raise InputError(f"the drive margin must be from 0 to 1000 mm, got {1000 * margin_m:g} mm")
    s = np.array(start, dtype=float)
    g = np.array(goal, dtype=float)
    g[2] = s[2] + math.remainder(g[2] - s[2], 2 * math.pi)  # the shorter way round
    R = float(footprint_radius_m)
    grow = R + margin_m
    pieces = obstacles.pieces
    names = obstacles.names

    def clearance_of(pcs):
        """(smallest clearance of the footprint [m], nearest obstacle, per arc piece its
        smallest centre clearance [m])."""
        if not len(pieces):
            return math.inf, "", {}
        best, who, arcs = math.inf, "", {}
        lines = [p for p in pcs if p.kind == "line"]
        if lines:
            a0 = np.array([p.p0 for p in lines])
            a1 = a0 + np.array([p.u for p in lines]) * np.array([p.length for p in lines])[:, None]
            c, j = segments_clearance(a0, a1, pieces)
            k = int(np.argmin(c))
            best, who = float(c[k]), names[int(pieces.owner[j[k]])]
        for i, p in enumerate(pcs):
            if p.kind != "line":
                n = max(2, int(math.ceil(p.length / 0.002)) + 1)
                P = p.points(np.linspace(0.0, p.length if p.kind == "arc" else 0.0, n))
                d = pieces.point_distances(P, np.arange(len(pieces)))
                kk = np.unravel_index(int(np.argmin(d)), d.shape)
                arcs[i] = float(d[kk])
                if d[kk] < best:
                    best, who = float(d[kk]), names[int(pieces.owner[kk[1]])]
        if not pcs:
            d = pieces.point_distances(s[None, :2], np.arange(len(pieces)))[0]
            k = int(np.argmin(d))
            best, who = float(d[k]), names[int(pieces.owner[k])]
        return best, who, arcs

    def result(status, W, reason="", nodes=0, expanded=0):
        W = np.asarray(W, dtype=float).reshape(-1, 3)
        pcs: list = []
        if status == "ok":
            deltas = [BLEND_M] * max(0, len(W) - 2)
            for attempt in range(4):
                pcs = _build_pieces(W, deltas, limits)
                _, _, arcs = clearance_of(pcs)
                bad = [pcs[i].corner for i, c in arcs.items() if c < grow - 1e-9]
                if not bad:
                    break
                for c in bad:
                    deltas[c] = 0.0 if attempt >= 2 else deltas[c] / 4
        clear, who, _ = clearance_of(pcs)
        return DrivePlan(
            status,
            tuple(s.tolist()),
            tuple(g.tolist()),
            W,
            tuple(pcs),
            R,
            margin_m,
            clear - R,
            who,
            limits,
            reason,
            nodes,
            expanded,
        )

    for label, p in (("start", s), ("goal", g)):
        if region is not None and not point_in_polygon(p[:2], np.asarray(region)):
            return result(
                "no_path",
                [s],
                f"the {label} pose ({p[0]:.3f}, {p[1]:.3f}) m is outside the floor region",
            )
        if len(pieces):
            d = pieces.point_distances(p[None, :2], np.arange(len(pieces)))[0]
            k = int(np.argmin(d))
            if d[k] < R - 1e-9:
                return result(
                    "no_path",
                    [s],
                    f"at the {label} pose the footprint (radius {1000 * R:.0f} mm) overlaps "
                    f"{names[int(pieces.owner[k])]} by {1000 * (R - d[k]):.1f} mm",
                )
    if np.hypot(*(g[:2] - s[:2])) < 1e-9 and abs(g[2] - s[2]) < 1e-9:
        return result("none", [s])
    # nodes: start, goal, then the corners
    corners = _corner_nodes(obstacles.polygons, grow)
    extra = _region_nodes(region)
    nodes_all = np.vstack([corners, extra])
    # a corner inside another obstacle's grown outline, or off the floor region, is on no
    # path: dropped before the node bound is counted (in clutter most of them are)
    if len(pieces) and len(nodes_all):
        nodes_all = nodes_all[~pieces.any_within(nodes_all, grow - 1e-9)]
    if region is not None and len(nodes_all):
        rg = np.asarray(region)
        nodes_all = nodes_all[[point_in_polygon(p, rg) for p in nodes_all]]
    # Only corners inside the ellipse |x - s| + |x - g| <= bound can lie on a path no
    # longer than the bound; a path found among them that is no longer than the bound is
    # therefore the shortest of all (the shortest one's corners were all there). Else the
    # bound doubles, up to every corner.
    sums = np.linalg.norm(nodes_all - s[:2], axis=1) + np.linalg.norm(nodes_all - g[:2], axis=1)
    straight = float(np.linalg.norm(g[:2] - s[:2]))
    bound = max(2.0 * straight, straight + 4.0 * grow)

    def search(chosen):
        X = np.vstack([s[None, :2], g[None, :2], chosen])
        if len(X) > MAX_DRIVE_NODES:
            raise InputError(
                f"the floor's obstacles have {len(X)} usable corner points for the drive "
                f"planner; it takes at most {MAX_DRIVE_NODES} (merge or simplify keep-outs)"
            )
        node_clear = obstacles.clearance(X[:2]) if len(pieces) else np.full(2, math.inf)
        # near the start and the goal the clearance asked for is what they have
        need_end = [min(grow, float(node_clear[0])), min(grow, float(node_clear[1]))]
        n = len(X)
        dist = np.full(n, math.inf)
        prev = np.full(n, -1)
        dist[0] = 0.0
        done = np.zeros(n, dtype=bool)
        heap = [(float(np.linalg.norm(X[0] - X[1])), 0)]
        expanded = 0
        while heap:
            _, u = heapq.heappop(heap)
            if done[u]:
                continue
            done[u] = True
            expanded += 1
            if u == 1:
                break
            cand = np.nonzero(~done)[0]
            a = np.repeat(X[u][None], len(cand), axis=0)
            b = X[cand]
            L = np.linalg.norm(b - a, axis=1)
            better = dist[u] + L < dist[cand] - 1e-12
            cand, a, b, L = cand[better], a[better], b[better], L[better]
            if not len(cand):
                continue
            need = np.full(len(cand), grow - 1e-9)
            if u == 0:
                need[:] = need_end[0] - 1e-9
            need[cand == 1] = np.minimum(need[cand == 1], need_end[1] - 1e-9)
            if len(pieces):
                good = segments_clear(a, b, pieces, need)
            else:
                good = np.ones(len(cand), dtype=bool)
            good &= _in_region(a, b, region)
            for j, Lj in zip(cand[good], L[good], strict=True):
                nd = dist[u] + Lj
                if nd < dist[j]:
                    dist[j] = nd
                    prev[j] = u
                    heapq.heappush(heap, (nd + float(np.linalg.norm(X[j] - X[1])), int(j)))
        return X, dist, prev, n, expanded, node_clear

    while True:
        every = bool(np.all(sums <= bound))
        X, dist, prev, n, expanded, node_clear = search(
            nodes_all if every else nodes_all[sums <= bound]
        )
        if every or (math.isfinite(dist[1]) and dist[1] <= bound):
            break
        bound *= 2.0
    if not math.isfinite(dist[1]):
        blockers = _blockers(s, g, obstacles, grow)
        return result(
            "no_path",
            [s],
            f"no route keeps the footprint (radius {1000 * R:.0f} mm) {1000 * margin_m:.0f} mm "
            f"clear of the obstacles: every way from the start to the goal passes between "
            f"obstacles closer than {2000 * grow:.0f} mm apart or leaves the floor region"
            + (f" (near: {', '.join(blockers)})" if blockers else ""),
            n,
            expanded,
        )
    path = [1]
    while path[-1] != 0:
        path.append(int(prev[path[-1]]))
    pts = X[path[::-1]]
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    frac = np.concatenate([[0.0], np.cumsum(seg)]) / max(seg.sum(), 1e-300)
    if seg.sum() < 1e-12:
        frac = np.linspace(0.0, 1.0, len(pts))
    yaw = s[2] + frac * (g[2] - s[2])
    W = np.column_stack([pts, yaw])
    W[-1] = g
    return result("ok", W, "", n, expanded)


def _blockers(s, g, obstacles: FloorObstacles, grow: float) -> list[str]:
    """Obstacles within two grown radii of the straight line from start to goal."""
    if not len(obstacles.pieces):
        return []
    d = np.array(
        [
            segments_clearance(s[None, :2], g[None, :2], obstacles.pieces, np.array([i]))[0][0]
            for i in range(len(obstacles.pieces))
        ]
    )
    owners = sorted({int(obstacles.pieces.owner[i]) for i in np.nonzero(d < 2 * grow)[0]})
    return [obstacles.names[o] for o in owners[:20]]
