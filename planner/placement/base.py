"""LeKiwi base pose: where to park the base so that every world-fixed target is exact.

Decision: the base pose (x, y, yaw) on the floor. Write ``c`` for the arm's pan axis in
the world; it stands ``R(yaw) c_b`` from the base centre ``b`` (``c_b``: the pan axis in
the base body's frame, 0.067 m ahead of the centre on the LeKiwi). A target fixed in the
world is exact when, for an option of :mod:`planner.placement.options` (in the world
frame), ``rho = e . (P - c)`` lies in its reachable interval and ``l = n . (P - c)`` in
the lateral band (radial), or ``|P - c|`` in its interval (top-down): all linear or
conic in ``c``. Pan is linear in the yaw for a radial target (linearised in ``c`` for a
top-down one).

Objective (minimised): the travel ``|b - b0| + r_base |yaw - yaw0|`` (r_base = 0.125 m,
LeRobot's base radius: the wheels' travel for the turn) + the largest
departure of pan from the middle of its range [rad] x 0.25 m/rad - 0.05 x the reach margin (up to 0.1 m). A
reach margin of at least two standard deviations of the odometry position error (or
20 mm, whichever is more) is asked for with a penalty of 10 per metre short. The base
footprint (a disc, radius from the model's wheels) stays clear of every keep-out by one
separating half-plane per keep-out: an edge of the keep-out chosen by branch and bound,
then in each SCP iteration the tangent to the keep-out at the point nearest the iterate
(so the disc can slide round corners). The base centre stays in the region if one is
given.

A target given in the robot's base frame rides along: moving the base does not change
how the arm reaches it, but it moves the point through the room, and where the base
stands it must not lie inside the table or an obstacle (:func:`planner.verdict.
inside_scene`, the rule ``planner check`` and ``planner trajectory`` judge it by). Its
height never changes, so the solids at that height are floor polygons
(:func:`~planner.placement.drive.scene_sections`) that the point ``b + R(yaw) q_b``
(``q_b``: the point in the base body's frame) is kept :data:`RIDING_CLEAR_M` out of,
like a keep-out of a disc of that radius at an offset from the base centre (the same
branch and bound over edges, then tangents). Where it lies inside a solid wherever the
base stands (a table without a region, an obstacle in the base frame), no pose helps and
the placement says so; the pose found is checked by that rule once more.

``b = c - R(yaw) c_b`` is the one non-convex relation; it is linearised in the yaw with a
trust region (SCP), after a scan of fixed-yaw programs, and the final program at the yaw
found is exact: the outer loop fixture placement shares (:mod:`planner.placement.outer`;
:class:`BaseSearch` is this module's side of it). The winner is checked with exact IK at the
moved base (``Robot.with_base_pose``), and the odometry spread is predicted and sampled
(:mod:`planner.placement.odometry`).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from planner.errors import InputError
from planner.model import Robot, require_robot
from planner.placement.convex import convex_pieces, halfplanes, signed_distance
from planner.placement.drive import (
    DEFAULT_MARGIN_M,
    DriveLimits,
    DrivePlan,
    FloorObstacles,
    floor_obstacles,
    plan_drive,
    scene_sections,
    travel_envelope,
)
from planner.placement.fixture import PAN_MARGIN_RAD, pan_violation, rot2, yaw_frame_check
from planner.placement.keepouts import KeepOuts
from planner.placement.landing import landing_success
from planner.placement.odometry import odometry_spread
from planner.placement.options import TargetOption, target_options
from planner.placement.outer import (
    FEAS_TOL,
    Candidate,
    best_combos,
    check_target_count,
    merit_row,
    new_stats,
    search,
    wrapped_yaws,
)
from planner.placement.program import Program, unsolved
from planner.placement.reach import LATERAL_BAND, WIDE_BAND, ArmFrame, arm_frame
from planner.placement.results import BasePlacement, SolverLog, TargetCheck
from planner.placement.verify import check_targets
from planner.problem import Problem, require_problem, resolve_targets, robot_for
from planner.settings import PlacementStatus

__all__ = [
    "BaseModel",
    "BaseSearch",
    "build_base_model",
    "place_base",
    "base_merit",
    "footprint_radius",
]

R_BASE = 0.125
W_PAN = 0.25
W_T = 0.05
W_SHORT = 10.0
T_MIN = 0.02
T_CAP = 0.1
TL_CAP = 0.02
W_LAT = 0.01
BIG_M = 1000.0
N_SCAN = 12
J = np.array([[0.0, -1.0], [1.0, 0.0]])
RIDING_CLEAR_M = 0.001
"""[m] How far a target given in the base frame is kept outside the floor polygon of a
solid it would otherwise lie inside (:func:`~planner.placement.drive.scene_sections`):
the boundary counts as inside, and the programs are solved to about 1e-6."""


def footprint_radius(robot: Robot) -> float:
    """The base footprint's radius [m]: the farthest horizontal extent from the base
    centre of any geom of the base and its wheels (not the arm), from the model."""
    model = robot.model
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "lekiwi_base") < 0:
        raise InputError(f"robot {robot.name!r} has no mobile base")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    root = model.body("lekiwi_base").id
    R0 = data.xmat[root].reshape(3, 3)
    p0 = data.xpos[root]
    arm = robot.chain.base_body
    arm_id = model.body(arm).id
    best = 0.0
    for g in range(model.ngeom):
        b = int(model.geom_bodyid[g])
        # the geom's body must hang from the base, not from the arm
        chain, k = [], b
        while k not in (0, root):
            chain.append(k)
            k = int(model.body_parentid[k])
        if k != root or arm_id in chain or b == arm_id or model.body(b).name.startswith("arm_"):
            continue
        R = data.geom_xmat[g].reshape(3, 3)
        c = data.geom_xpos[g]
        size = model.geom_size[g]
        typ = model.geom_type[g]
        if typ == mujoco.mjtGeom.mjGEOM_CYLINDER or typ == mujoco.mjtGeom.mjGEOM_CAPSULE:
            t = np.linspace(0, 2 * np.pi, 72, endpoint=False)
            ring = np.column_stack([size[0] * np.cos(t), size[0] * np.sin(t), np.zeros_like(t)])
            pts = np.vstack([ring + [0, 0, size[1]], ring - [0, 0, size[1]]])
            if typ == mujoco.mjtGeom.mjGEOM_CAPSULE:
                pts = np.vstack([pts, [[0, 0, size[1] + size[0]], [0, 0, -size[1] - size[0]]]])
        elif typ == mujoco.mjtGeom.mjGEOM_BOX:
            pts = np.array(list(itertools.product(*[(-s, s) for s in size[:3]])))
        elif typ == mujoco.mjtGeom.mjGEOM_SPHERE:
            t = np.linspace(0, 2 * np.pi, 72, endpoint=False)
            pts = np.column_stack([size[0] * np.cos(t), size[0] * np.sin(t), np.zeros_like(t)])
        else:
            pts = np.zeros((1, 3))
            pts += model.geom_rbound[g]
        w = pts @ R.T + c - p0
        local = w @ R0
        best = max(best, float(np.max(np.hypot(local[:, 0], local[:, 1]))))
    return best


@dataclass(frozen=True, eq=False)
class _Fixed:
    name: str
    index: int
    options: tuple[TargetOption, ...]


@dataclass(eq=False)
class BaseModel:
    """The base-pose problem, built (not solved).

    Attributes:
        problem, robot, frame: the problem, the robot at its current base pose, the arm.
        current: (x, y, yaw) of the base now [m, m, rad].
        c_body: (2,) the pan axis in the base body's frame [m].
        yaw_body_base: yaw of the arm's base frame in the base body's frame [rad].
        footprint_radius: the base footprint's radius [m].
        region_pieces: convex pieces of the region (or one huge square when none).
        keep_outs: the keep-outs' convex pieces (:class:`~planner.placement.keepouts.
            KeepOuts`), those the footprint cannot touch from the region dropped;
            every_keep_out: all of them (for the reported clearance).
        targets: the world-fixed targets and their options (world frame).
        riding: names of targets given in the robot base frame (they ride along).
        riding_offsets: (R, 2) those targets' points in the base body's frame (from its
            centre) [m]: at pose (b, yaw) the point stands at ``b + R(yaw) q`` in the world.
        riding_keep_outs: the convex pieces of the floor polygons each riding target
            must stay out of (:func:`~planner.placement.drive.scene_sections` at its
            height); their owners index ``riding_sections``, rows (riding target index,
            the solid in words). Edge keys past ``len(keep_outs)`` are these pieces.
        odometry: (x [m], y [m], yaw [rad]) standard deviations, or None (the
            constant part: the drive's drift is added once the drive is known).
        t_required: the reach margin asked for [m].
        base_radius: the base's own footprint radius [m]; margin: the clearance kept
            from every obstacle [m] (``footprint_radius`` is their sum: the disc kept
            clear); travel_radius: the drive's footprint radius (the base or the folded
            arm, whichever reaches further).
        obstacles: the floor's keep-outs and obstacles
            (:func:`~planner.placement.drive.floor_obstacles`); the keep-out pieces'
            owners index its names.
        inside: where a world-fixed target lies inside the table or an obstacle, or a
            target in the base frame does wherever the base stands, the reason no base
            pose helps (:func:`planner.verdict.inside_scene`), else None.
    """

    problem: Problem
    robot: Robot
    frame: ArmFrame
    current: tuple[float, float, float]
    c_body: np.ndarray
    yaw_body_base: float
    footprint_radius: float
    region: np.ndarray | None
    region_pieces: list
    keep_outs: KeepOuts
    every_keep_out: KeepOuts
    targets: tuple[_Fixed, ...]
    riding: tuple[str, ...]
    odometry: tuple[float, float, float] | None
    t_required: float
    precompute_s: float = 0.0
    base_radius: float = 0.0
    margin: float = 0.0
    obstacles: FloorObstacles | None = None
    travel_radius: float = 0.0
    band_fraction: float = LATERAL_BAND
    inside: str | None = None
    riding_offsets: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    riding_keep_outs: KeepOuts = field(default_factory=lambda: KeepOuts([], []))
    riding_sections: tuple[tuple[int, str], ...] = ()
    _stats: dict = field(default_factory=dict)
    _names: dict = field(default_factory=dict)
    _programs: dict = field(default_factory=dict)

    def program_names(self, keep: tuple[int, ...] = ()) -> tuple[tuple[str, ...], np.ndarray]:
        """The variables of a program whose keep-out rows belong to the keep-outs ``keep``
        (one slack each), and the indices of its slacks (all but ``s_short``)."""
        got = self._names.get(keep)
        if got is None:
            names = ["c0", "c1", "d", "t", "tl", "tr", "tu", "pm", "s_region", "s_short"]
            for m in self.targets:
                names += [f"s_reach:{m.name}", f"s_lat:{m.name}", f"s_pan:{m.name}"]
            names += [f"s_keep:{k}" for k in keep]
            slack = np.array(
                [i for i, n in enumerate(names) if n.startswith("s_") and n != "s_short"]
            )
            got = self._names[keep] = (tuple(names), slack)
        return got

    def slack_keys(self, edges) -> tuple:
        """The keep-outs whose rows ``edges`` (piece keys) brings, for
        :meth:`program_names`: the keep-outs' indices (sorted), then ``"rK"`` for each
        riding section K (:attr:`riding_sections`)."""
        n = len(self.keep_outs)
        ko = sorted({int(self.keep_outs.owner[i]) for i in edges if i < n})
        rd = sorted({int(self.riding_keep_outs.owner[i - n]) for i in edges if i >= n})
        return (*ko, *(f"r{k}" for k in rd))

    def riding_piece_target(self, j: int) -> int:
        """The riding target (index into :attr:`riding_offsets`) of riding piece j."""
        return self.riding_sections[int(self.riding_keep_outs.owner[j])][0]

    def riding_points(self, b: np.ndarray, yaw) -> np.ndarray:
        """(R, N, 2) the world x, y of each riding target with the base at b (N, 2), yaw
        (N,)."""
        b = np.atleast_2d(np.asarray(b, dtype=float))
        yaw = np.broadcast_to(np.asarray(yaw, dtype=float), (len(b),))
        co, si = np.cos(yaw), np.sin(yaw)
        q = self.riding_offsets
        return b[None] + np.stack(
            [
                co[None] * q[:, 0:1] - si[None] * q[:, 1:2],
                si[None] * q[:, 0:1] + co[None] * q[:, 1:2],
            ],
            axis=-1,
        )

    def riding_distances(self, b: np.ndarray, yaw, pieces=None) -> np.ndarray:
        """(N, P) signed distance [m] of each riding piece (all, or the keys ``pieces``
        index, 0-based among the riding pieces) from its target's point at the poses
        (negative: inside)."""
        keep = self.riding_keep_outs
        idx = np.arange(len(keep)) if pieces is None else np.asarray(pieces, dtype=int)
        W = self.riding_points(b, yaw)
        out = np.empty((W.shape[1], len(idx)))
        for k, j in enumerate(idx):
            out[:, k] = keep.point_distances(W[self.riding_piece_target(int(j))], [int(j)])[:, 0]
        return out

    def base_of(self, c: np.ndarray, yaw) -> np.ndarray:
        """Base centre(s) (N, 2) for pan-axis position(s) c (N, 2) at yaw(s)."""
        c = np.atleast_2d(c)
        yaw = np.broadcast_to(np.asarray(yaw, dtype=float), (len(c),))
        co, si = np.cos(yaw), np.sin(yaw)
        cb = self.c_body
        return c - np.column_stack([co * cb[0] - si * cb[1], si * cb[0] + co * cb[1]])

    def pan_axis_of(self, b: np.ndarray, yaw) -> np.ndarray:
        b = np.atleast_2d(b)
        yaw = np.broadcast_to(np.asarray(yaw, dtype=float), (len(b),))
        co, si = np.cos(yaw), np.sin(yaw)
        cb = self.c_body
        return b + np.column_stack([co * cb[0] - si * cb[1], si * cb[0] + co * cb[1]])

    def pan_of(self, az_world, yaw):
        """Pan [rad] that aims the arm plane along a world azimuth with the base at yaw."""
        return self.frame.pan_for_azimuth(
            np.asarray(az_world) - np.asarray(yaw) - self.yaw_body_base
        )

    def combos(self):
        """The discrete choices (region piece, option per target) the scan tries: all,
        or the MAX_COMBOS with the widest narrowest interval
        (:func:`planner.placement.outer.best_combos`)."""
        widths = [[o.interval[1] - o.interval[0] for o in m.options] for m in self.targets]
        return best_combos(widths, len(self.region_pieces))


def build_base_model(
    problem: Problem,
    robot: Robot | None = None,
    *,
    margin_m: float = DEFAULT_MARGIN_M,
    band_fraction: float = LATERAL_BAND,
) -> BaseModel:
    """Build the base-pose problem of a LeKiwi problem file (``band_fraction``: see
    :func:`planner.placement.options.target_options`).

    The base's footprint is kept ``margin_m`` clear of the keep-outs and of the scene's
    obstacles that reach below the robot's top in its travel pose (the same obstacles
    and margin as its drive, :mod:`planner.placement.drive`).

    Raises:
        InputError: no ``[scene.mobile_base]``, or no target fixed in the world.
    """
    mb = problem.scene.mobile_base
    if mb is None:
        raise InputError(
            f"{problem.source}: no [scene.mobile_base]; 'planner base' needs a LeKiwi problem "
            "with the base's current pose"
        )
    t0 = time.perf_counter()
    robot = robot or robot_for(problem)
    frame = arm_frame(robot)
    cur = (float(mb.x), float(mb.y), math.radians(mb.yaw_deg))
    c, s = math.cos(cur[2]), math.sin(cur[2])
    T_wbody = np.eye(4)
    T_wbody[:2, :2] = [[c, -s], [s, c]]
    T_wbody[:2, 3] = cur[:2]
    T_body_base = np.linalg.inv(T_wbody) @ robot.T_world_base
    yaw_bb = yaw_frame_check(T_body_base, "the arm on the base")
    c_body = (T_body_base @ np.array([*frame.pan_point, 0.0, 1.0]))[:2]
    T_wb = robot.T_world_base
    resolved = resolve_targets(problem, robot)
    check_target_count(
        sum(t.frame != "base" for t in resolved), f"{problem.source}: [scene.mobile_base]"
    )
    fixed, riding = [], []
    offsets, sections, section_polys = [], [], []
    for t in resolved:
        if t.frame == "base":
            # it rides along: at its (fixed) height, where it must not stand in the room
            riding.append(t.name)
            offsets.append((T_body_base @ np.array([*t.point, 1.0]))[:2])
            z = float((T_wb @ np.array([*t.point, 1.0]))[2])
            for label, P in zip(*scene_sections(problem, z, t.tolerance_m), strict=True):
                sections.append((len(riding) - 1, label))
                section_polys.append(P)
            continue
        Pw = T_wb[:3, :3] @ t.point + T_wb[:3, 3]
        opts = target_options(
            robot,
            t.name,
            t.index,
            Pw,
            t.approach.rotated(T_wb[:3, :3]),
            float(t.point[2]),
            t.tolerance_rad,
            t.tolerance_m,
            band_fraction,
        )
        fixed.append(_Fixed(t.name, t.index, tuple(opts)))
    if not fixed:
        raise InputError(
            f"{problem.source}: every target is given in the robot's base frame, so moving "
            'the base changes nothing; give the targets in frame = "world" (or a workpiece)'
        )
    region = None if mb.region is None else np.array(mb.region, dtype=float)
    if region is None:
        big = 1e3
        pieces_v = [np.array([[-big, -big], [big, -big], [big, big], [-big, big]])]
    else:
        pieces_v = convex_pieces(region)
    pieces = [(*halfplanes(P), P) for P in pieces_v]
    if not (math.isfinite(margin_m) and 0.0 <= margin_m <= 1.0):
        raise InputError(f"the drive margin must be from 0 to 1000 mm, got {1000 * margin_m:g} mm")
    base_radius = footprint_radius(robot)
    arm_radius, travel_height = travel_envelope(robot)
    obstacles = floor_obstacles(problem, travel_height)
    radius = base_radius + margin_m
    every_keep_out = obstacles.pieces
    keep = every_keep_out if region is None else every_keep_out.pruned(pieces_v, radius)
    odo = None
    t_req = T_MIN
    if mb.odometry_std is not None:
        o = mb.odometry_std
        odo = (o.x_mm / 1000.0, o.y_mm / 1000.0, math.radians(o.yaw_deg))
        t_req = max(T_MIN, 2.0 * math.hypot(odo[0], odo[1]))
    return BaseModel(
        problem=problem,
        robot=robot,
        frame=frame,
        current=cur,
        c_body=c_body,
        yaw_body_base=yaw_bb,
        footprint_radius=radius,
        region=region,
        region_pieces=pieces,
        keep_outs=keep,
        every_keep_out=every_keep_out,
        targets=tuple(fixed),
        riding=tuple(riding),
        odometry=odo,
        t_required=min(t_req, T_CAP),
        precompute_s=time.perf_counter() - t0,
        base_radius=base_radius,
        margin=float(margin_m),
        obstacles=obstacles,
        travel_radius=max(base_radius, arm_radius),
        band_fraction=band_fraction,
        inside=_inside_scene(problem, robot, resolved),
        riding_offsets=np.array(offsets, dtype=float).reshape(-1, 2),
        riding_keep_outs=KeepOuts.from_polygons(section_polys)
        if section_polys
        else KeepOuts([], []),
        riding_sections=tuple(sections),
    )


# ----------------------------------------------------------------------------- program


def _static_rows(model: BaseModel, combo, names: tuple[str, ...], sl: np.ndarray) -> dict:
    """The parts of :func:`build_base_program` that depend only on the discrete choice and
    the variables (cached on the model): the objective, the rows that do not move with
    the yaw or the linearisation point, and the coefficients of those whose right-hand
    sides (and yaw-step column) do."""
    key = (combo, names)
    got = model._programs.get(key)
    if got is not None:
        return got
    index = {nm: i for i, nm in enumerate(names)}
    n = len(names)
    ic = [index["c0"], index["c1"]]

    def rows(C2, label, **extra):
        C2 = np.atleast_2d(np.asarray(C2, dtype=float))
        G = np.zeros((len(C2), n))
        G[:, ic] = C2
        for name, coef in extra.items():
            G[:, index[name]] += coef
        return G

    c = np.zeros(n)
    c[sl] = -BIG_M
    c[index["s_short"]] = -W_SHORT
    c[index["tr"]], c[index["tu"]], c[index["pm"]] = -1.0, -R_BASE, -W_PAN
    c[index["t"]], c[index["tl"]] = W_T, W_LAT
    G = np.zeros((len(sl), n))
    G[np.arange(len(sl)), sl] = -1.0
    fixed = [(G, np.zeros(len(sl)), "slack")]
    fixed.append((np.eye(n)[index["s_short"]][None] * -1.0, np.zeros(1), "slack"))
    bounds = rows(
        np.zeros((7, 2)),
        "bounds",
        t=np.array([1, 0, 0, 0, 0, 0, -1.0]),
        tl=np.array([0, 1, 0, 0, 0, 0, 0.0]),
        d=np.array([0, 0, 1, -1, 1, -1, 0.0]),
        tu=np.array([0, 0, 0, 0, -1, -1, 0.0]),
        s_short=np.array([0, 0, 0, 0, 0, 0, -1.0]),
    )
    A, b, _ = model.region_pieces[combo[0]]
    region = rows(A, "region", s_region=-1.0)
    targets = []
    for m, oi in zip(model.targets, combo[1], strict=True):
        opt = m.options[oi]
        sr, sla, spn = f"s_reach:{m.name}", f"s_lat:{m.name}", f"s_pan:{m.name}"
        if opt.kind != "radial":
            targets.append(None)
            continue
        p = opt.point
        lo, hi = opt.interval
        e, nn = opt.e, opt.n
        ep, np_ = float(e @ p), float(nn @ p)
        bl, bh = opt.lateral_band
        blocks = [
            (rows(np.array([e, -e]), "", **{sr: -1.0}), [ep - lo, hi - ep], "reach"),
            (rows(np.array([e, -e]), "", t=1.0), [ep - lo, hi - ep], "margin"),
            (rows(np.array([-nn, nn]), "", **{sla: -1.0}), [bh - np_, np_ - bl], "lateral"),
            (rows(np.array([nn, -nn]), "", tl=1.0), [np_ - bl, bh - np_], "lateral_margin"),
        ]
        blocks = [(G, np.asarray(h, dtype=float), label) for G, h, label in blocks]
        dp = -model.frame.pan_sign
        pan = rows(
            np.zeros((4, 2)),
            "pan",
            d=np.array([dp, -dp, dp, -dp]),
            **{spn: np.array([-1.0, -1.0, 0, 0])},
            pm=np.array([0, 0, -1.0, -1.0]),
        )
        targets.append((blocks, pan, float(math.atan2(e[1], e[0]))))
    got = {
        "index": index,
        "c": c,
        "fixed": fixed,
        "bounds": bounds,
        "region": region,
        "targets": targets,
        "keep": {
            k: index[f"s_keep:{k}"] for k in (nm[7:] for nm in names if nm.startswith("s_keep:"))
        },
    }
    if len(model._programs) >= 64:
        model._programs.clear()
    model._programs[key] = got
    return got


def build_base_program(
    model: BaseModel,
    combo,
    yaw_k: float,
    c_k: np.ndarray,
    trust: float,
    edges: dict | None = None,
) -> Program:
    """The convex program at yaw yaw_k + d (|d| <= trust), linearised about c_k."""
    edges = edges or {}
    names, sl = model.program_names(model.slack_keys(edges))
    st = _static_rows(model, combo, names, sl)
    P = Program(names, list(st["fixed"]), [], st["c"].copy())
    I = P.index
    n = P.n
    ic = [I["c0"], I["c1"]]

    def add(C2, h, label, **extra):
        C2 = np.atleast_2d(np.asarray(C2, dtype=float))
        G = np.zeros((len(C2), n))
        G[:, ic] = C2
        for name, coef in extra.items():
            G[:, I[name]] += coef
        P.le(G, h, label)

    Rk = rot2(yaw_k)
    rcb = Rk @ model.c_body
    g = J @ rcb  # d(R c_b)/d(yaw)
    dyaw = yaw_k - model.current[2]
    P.blocks.append(
        (
            st["bounds"],
            np.array([T_CAP, TL_CAP, trust, trust, -dyaw, dyaw, -model.t_required], dtype=float),
            "bounds",
        )
    )
    # b = c - R_k c_b - d g;  travel |b - b0| <= tr
    V = np.zeros((2, n))
    V[:, ic] = np.eye(2)
    V[:, I["d"]] = -g
    P.cone(np.eye(n)[I["tr"]], 0.0, V, -rcb - np.array(model.current[:2]))
    A, b, _ = model.region_pieces[combo[0]]
    G = st["region"].copy()
    G[:, I["d"]] += -(A @ g)
    P.blocks.append((G, np.asarray(b + A @ rcb, dtype=float), "region"))
    plo, phi = model.frame.pan_limits_rad
    s_pan = model.frame.pan_sign
    pmid = model.frame.pan_mid_rad
    for m, oi, fixed in zip(model.targets, combo[1], st["targets"], strict=True):
        opt = m.options[oi]
        sr, spn = f"s_reach:{m.name}", f"s_pan:{m.name}"
        p = opt.point
        lo, hi = opt.interval
        off_lo, off_hi = opt.pan_offset
        if fixed is not None:
            blocks, pan_G, az = fixed
            P.blocks.extend(blocks)
            pan_k = float(model.pan_of(az, yaw_k))
            h = [
                phi - PAN_MARGIN_RAD - off_hi - pan_k,
                pan_k + off_lo - plo - PAN_MARGIN_RAD,
                pmid - pan_k,
                pan_k - pmid,
            ]
            P.blocks.append((pan_G, np.array(h, dtype=float), "pan"))
        else:
            Vm = np.zeros((2, n))
            Vm[:, ic] = -np.eye(2)
            a_t = np.zeros(n)
            a_t[I["t"]] = -1.0
            a_s = np.zeros(n)
            a_s[I[sr]] = 1.0
            P.cone(a_t, hi, Vm, p)
            P.cone(a_s, hi, Vm, p)
            v = p - c_k
            r = float(np.linalg.norm(v))
            u = v / r if r > 1e-9 else np.array([1.0, 0.0])
            add(u, float(u @ p) - lo, "margin", t=1.0)
            add(u, float(u @ p) - lo, "reach", **{sr: -1.0})
            # pan, linearised in c about c_k: az(p - c), d az / d c = -(-v_y, v_x) / r^2
            az = math.atan2(v[1], v[0])
            pan_k = float(model.pan_of(az, yaw_k))
            grad = -np.array([-v[1], v[0]]) / max(r * r, 1e-12) * s_pan
            dp = -s_pan
            cst = pan_k - grad @ c_k  # pan ~ cst + grad . c + dp d
            add(
                np.array([grad, -grad, grad, -grad]),
                [
                    phi - PAN_MARGIN_RAD - off_hi - cst,
                    cst + off_lo - plo - PAN_MARGIN_RAD,
                    pmid - cst,
                    cst - pmid,
                ],
                "pan",
                d=np.array([dp, -dp, dp, -dp]),
                **{spn: np.array([-1.0, -1.0, 0, 0])},
                pm=np.array([0, 0, -1.0, -1.0]),
            )
    # keep-outs: n . b >= beta + radius, one row per piece:
    # -n . (c - R_k c_b - d g) <= -beta - rad
    # a riding target's piece alike for its point b + R q = c - R (c_b - q), radius
    # RIDING_CLEAR_M
    if edges:
        n_keep = len(model.keep_outs)
        order = sorted(edges)
        G = np.zeros((len(order), n))
        h = np.empty(len(order))
        for r, ki in enumerate(order):
            ch = edges[ki]
            if ki < n_keep:
                pieces, j, rad = model.keep_outs, ki, model.footprint_radius
                slack, lever, gl = str(int(model.keep_outs.owner[ki])), rcb, g
            else:
                pieces, j, rad = model.riding_keep_outs, ki - n_keep, RIDING_CLEAR_M
                slack = f"r{int(pieces.owner[j])}"
                lever = Rk @ (model.c_body - model.riding_offsets[model.riding_piece_target(j)])
                gl = J @ lever
            if ch[0] == "K":
                AK, bK = pieces.planes(j)
                nv, beta = AK[ch[1]], bK[ch[1]]
            else:
                nv, beta = np.asarray(ch[1]), ch[2]
            G[r, ic] = -nv
            G[r, I["d"]] = float(nv @ gl)
            G[r, st["keep"][slack]] = -1.0
            h[r] = -beta - rad - nv @ lever
        P.blocks.append((G, h, "keep_out"))
    return P


# ----------------------------------------------------------------------------- merit


def base_merit(model: BaseModel, combo, b: np.ndarray, yaw, keep_outs: bool = True) -> dict:
    """The exact objective (maximised: minus the cost) and violations at base poses.

    Args:
        combo: the discrete choice, or None for the best option of each target and the
            best region piece at each pose.
        b: (N, 2) base centres [m]; yaw: (N,) [rad].
        keep_outs: False leaves the keep-outs out (an upper bound on the merit, cheap
            among many keep-outs).
    """
    b = np.atleast_2d(np.asarray(b, dtype=float))
    yaw = np.broadcast_to(np.asarray(yaw, dtype=float), (len(b),)).copy()
    c = model.pan_axis_of(b, yaw)
    pmid = model.frame.pan_mid_rad
    groups: dict[str, np.ndarray] = {}
    t_all = np.full(len(b), T_CAP)
    tl_all = np.full(len(b), TL_CAP)
    pm_all = np.zeros(len(b))
    for mi, m in enumerate(model.targets):
        choices = range(len(m.options)) if combo is None else [combo[1][mi]]
        best = None
        for oi in choices:
            opt = m.options[oi]
            lo, hi = opt.interval
            v = opt.point - c
            if opt.kind == "radial":
                rho, lat = v @ opt.e, v @ opt.n
                bl, bh = opt.lateral_band
                t = np.minimum(rho - lo, hi - rho)
                reach_v = np.maximum(0, np.maximum(lo - rho, rho - hi))
                lat_v = np.maximum(0, np.maximum(lat - bh, bl - lat))
                tl = np.minimum(lat - bl, bh - lat)
                pan = model.pan_of(math.atan2(opt.e[1], opt.e[0]), yaw)
            else:
                r = np.linalg.norm(v, axis=1)
                t = np.minimum(r - lo, hi - r)
                reach_v = np.maximum(0, np.maximum(lo - r, r - hi))
                lat_v = np.zeros(len(b))
                tl = np.full(len(b), TL_CAP)
                pan = model.pan_of(np.arctan2(v[:, 1], v[:, 0]), yaw)
            pan_v = pan_violation(model, opt, pan, 0.0)
            pm = np.abs(pan - pmid)
            if len(choices) == 1:  # nothing to choose between
                best = (None, t, tl, pm, reach_v, lat_v, pan_v)
                continue
            viol = reach_v + lat_v + pan_v
            score = (
                W_T * np.minimum(t, T_CAP)
                + W_LAT * np.minimum(tl, TL_CAP)
                - W_PAN * pm
                - BIG_M * viol
            )
            cand = (score, t, tl, pm, reach_v, lat_v, pan_v)
            if best is None:
                best = cand
            else:
                better = score > best[0]
                best = tuple(np.where(better, x, y) for x, y in zip(cand, best, strict=True))
        if best is None:  # no option: no pose makes this target exact (a grid over
            # poses judged so would otherwise count it met)
            groups[f"reach:{m.name}"] = np.full(len(b), np.inf)
            continue
        _, t, tl, pm, reach_v, lat_v, pan_v = best
        t_all = np.minimum(t_all, t)
        tl_all = np.minimum(tl_all, tl)
        pm_all = np.maximum(pm_all, pm)
        groups[f"reach:{m.name}"] = reach_v
        groups[f"lateral:{m.name}"] = lat_v
        groups[f"pan:{m.name}"] = pan_v
    if combo is None:
        reg = np.min([np.max(b @ A.T - bb, axis=1) for A, bb, _ in model.region_pieces], axis=0)
    else:
        A, bb, _ = model.region_pieces[combo[0]]
        reg = np.max(b @ A.T - bb, axis=1)
    groups["region"] = np.maximum(0, reg)
    # keep-outs: the disc's overlap with each piece within its radius (the others are
    # farther than the radius from the centre: no overlap)
    keep = model.keep_outs
    rad = model.footprint_radius
    idx = keep.near(b, rad) if keep_outs else ()
    if len(idx):
        d = keep.point_distances(b, idx)
        if len(b) > 1:  # near() of one point is already the test below
            far = (
                np.linalg.norm(b[:, None, :] - keep.centre[idx][None], axis=2) - keep.radius[idx]
                > rad
            )
            d[far] = np.inf
        owners, dk = keep.per_keep_out(d, idx)
        short = np.maximum(0.0, rad - dk)
        for j in np.nonzero(short.max(axis=0) > 0)[0]:  # keep-outs clear everywhere add 0
            groups[f"keep_out:{owners[j]}"] = short[:, j]
    # targets in the base frame: each point out of the solids at its height
    if keep_outs and len(model.riding_keep_outs):
        riding = model.riding_keep_outs
        owners, dk = riding.per_keep_out(model.riding_distances(b, yaw), np.arange(len(riding)))
        short = np.maximum(0.0, RIDING_CLEAR_M - dk)
        for j in np.nonzero(short.max(axis=0) > 0)[0]:
            groups[f"scene:{owners[j]}"] = short[:, j]
    travel = np.linalg.norm(b - np.array(model.current[:2]), axis=1)
    turn = np.abs(yaw - model.current[2])
    violation = sum(groups.values())
    short = np.maximum(0, model.t_required - t_all)
    merit = (
        -travel
        - R_BASE * turn
        - W_PAN * pm_all
        + W_T * np.minimum(t_all, T_CAP)
        + W_LAT * np.minimum(tl_all, TL_CAP)
        - W_SHORT * short
        - BIG_M * violation
    )
    return {
        "merit": merit,
        "t": t_all,
        "tl": tl_all,
        "pm": pm_all,
        "travel": travel + R_BASE * turn,
        "violation": violation,
        "groups": groups,
    }


# ----------------------------------------------------------------------------- solve


class BaseSearch:
    """The base's side of the shared outer loop
    (:class:`planner.placement.outer.PlacementSearch`): the point is the pan axis in the
    world ``c``, the yaw the base's."""

    scan_again = True
    """The scan solves a program whose pose violates a row once more at its own point
    (:func:`planner.placement.outer.scan`; the fixture's 500-keep-out file would pass
    100 ms)."""

    def __init__(self, model: BaseModel):
        self.model = model
        self.stats = model._stats
        self.combos = model.combos()
        self._c_now = model.pan_axis_of(np.array(model.current[:2]), model.current[2])[0]

    def scan_yaws(self) -> np.ndarray:
        """A grid of yaws, and the yaws that put pan at the middle of its range for each
        radial option."""
        model = self.model
        yaws = model.current[2] + np.linspace(-math.pi, math.pi, N_SCAN, endpoint=False)
        for m in model.targets:
            for opt in m.options:
                if opt.kind == "radial":
                    az = math.atan2(opt.e[1], opt.e[0])
                    y = az - model.yaw_body_base - model.frame.azimuth_mid_rad
                    yaws = np.append(
                        yaws, model.current[2] + math.remainder(y - model.current[2], 2 * math.pi)
                    )
        return yaws

    def sweep_yaws(self, step: float) -> np.ndarray:
        """Yaws ``step`` [rad] apart over the circle."""
        n = int(math.ceil(2 * math.pi / step))
        return self.model.current[2] + np.linspace(-math.pi, math.pi, n, endpoint=False)

    def merits(self, combo, points, yaws, keep_outs: bool = True):
        """The exact merit and violation (:func:`base_merit`) at pan-axis positions c."""
        model = self.model
        ev = base_merit(model, combo, model.base_of(points, yaws), yaws, keep_outs)
        return ev["merit"], ev["violation"]

    def scan_keys(self):
        yaws = self.scan_yaws()
        keys = [(combo, float(y)) for combo in self.combos for y in yaws]
        ub = np.concatenate([self.scan_bounds(combo, yaws) for combo in self.combos])
        return keys, ub

    def scan_bounds(self, combo, yaws: np.ndarray) -> np.ndarray:
        """(Y,) upper bounds on the exact merit (:func:`base_merit`) of every base pose at
        each yaw with this discrete choice: the caps of the margins, less the turn, and
        for the radial targets (their pan is fixed by the yaw) the pan's departure from
        the middle and 1000 x its violation, and the travel to the nearest pose that
        brings a target's reach and lateral rows within reach.

        The travel is 1-Lipschitz in the pan-axis position c, and a radial target's reach
        and lateral violations add up to at least the distance (L1 in e, n) of c from the
        box B where both hold, so travel + 1000 x those violations is at least the
        distance from c0 (the pan axis with the base where it stands, turned to the yaw)
        to B.
        """
        model = self.model
        pan_v = np.zeros(len(yaws))
        pm = np.zeros(len(yaws))
        travel = np.zeros(len(yaws))
        c0 = model.pan_axis_of(np.repeat([model.current[:2]], len(yaws), axis=0), yaws)
        for m, oi in zip(model.targets, combo[1], strict=True):
            opt = m.options[oi]
            if opt.kind != "radial":
                continue
            pan = model.pan_of(math.atan2(opt.e[1], opt.e[0]), yaws)
            pan_v = pan_v + pan_violation(model, opt, pan, 0.0)
            pm = np.maximum(pm, np.abs(pan - model.frame.pan_mid_rad))
            v = opt.point - c0
            rho, lat = v @ opt.e, v @ opt.n
            (lo, hi), (bl, bh) = opt.interval, opt.lateral_band
            out_r = np.maximum(0, np.maximum(lo - rho, rho - hi))
            out_l = np.maximum(0, np.maximum(bl - lat, lat - bh))
            travel = np.maximum(travel, np.hypot(out_r, out_l))
        turn = np.abs(yaws - model.current[2])
        caps = W_T * T_CAP + W_LAT * TL_CAP
        return caps - R_BASE * turn - W_PAN * pm - BIG_M * pan_v - travel

    def scan_program(self, combo, yaw: float) -> Program:
        return build_base_program(self.model, combo, yaw, self._c_now, 0.0)

    def program(self, combo, yaw, point, trust, edges) -> Program:
        return build_base_program(self.model, combo, yaw, point, trust, edges)

    def programs(self, combo, yaw, point, trust, edges) -> list[Program]:
        return [build_base_program(self.model, combo, yaw, point, trust, e) for e in edges]

    def evaluate(self, combos, points, yaws, edges, bounds=None) -> list[Candidate]:
        """Candidates with their exact merit (one merit evaluation per discrete choice)."""
        model = self.model
        cs = np.atleast_2d(np.asarray(points, dtype=float))
        ys = wrapped_yaws(np.atleast_1d(np.asarray(yaws, dtype=float)), model.current[2])
        out: list = [None] * len(combos)
        for combo in dict.fromkeys(combos):
            idx = [i for i, c in enumerate(combos) if c == combo]
            ev = base_merit(model, combo, model.base_of(cs[idx], ys[idx]), ys[idx])
            for r, i in enumerate(idx):
                out[i] = Candidate(
                    combo,
                    float(ys[i]),
                    cs[i].copy(),
                    float(ev["merit"][r]),
                    dict(edges[i]),
                    merit_row(ev, r),
                    math.inf if bounds is None else float(bounds[i]),
                )
        return out

    def violated_keep_out(self, cand: Candidate):
        """The piece (a keep-out's, or past ``len(keep_outs)`` a riding target's) not in
        ``cand.edges`` that the pose overlaps most, or None."""
        model = self.model
        keep = model.keep_outs
        b = model.base_of(cand.point, cand.yaw)
        best, top = None, FEAS_TOL
        idx = np.array(
            [i for i in keep.near(b, model.footprint_radius) if i not in cand.edges], dtype=int
        )
        if len(idx):
            short = model.footprint_radius - keep.point_distances(b, idx)[0]
            j = int(np.argmax(short))
            if short[j] > top:
                best, top = int(idx[j]), float(short[j])
        n_keep = len(keep)
        free = [j for j in range(len(model.riding_keep_outs)) if n_keep + j not in cand.edges]
        if free:
            short = RIDING_CLEAR_M - model.riding_distances(b, cand.yaw, free)[0]
            j = int(np.argmax(short))
            if short[j] > top:
                best = n_keep + free[j]
        return best

    def edge_choices(self, cand: Candidate, piece: int) -> list:
        """Every edge of the keep-out piece (or riding piece)."""
        model = self.model
        n_keep = len(model.keep_outs)
        if piece >= n_keep:
            return [("K", j) for j in range(len(model.riding_keep_outs.planes(piece - n_keep)[0]))]
        return [("K", j) for j in range(len(model.keep_outs.planes(piece)[0]))]

    def refresh_edges(self, cand: Candidate) -> dict:
        """The tangent at the point nearest the base, for every keep-out piece already
        chosen or within 20 mm of touching the footprint (a separating line for a convex
        piece the base centre is outside of)."""
        model = self.model
        keep = model.keep_outs
        out = dict(cand.edges)
        b = model.base_of(cand.point, cand.yaw)[0]
        n_keep = len(keep)
        near = keep.near(b, model.footprint_radius + 0.02)
        idx = np.union1d(near, np.array(sorted(k for k in out if k < n_keep), dtype=int))
        if len(idx):
            dist = keep.point_distances(b, idx)[0]
            q = keep.nearest_points(b, idx)
            for i, d, qi in zip(idx, dist, q, strict=True):
                i = int(i)
                if d <= 1e-9 or (i not in out and d > model.footprint_radius + 0.02):
                    continue  # inside (branch and bound's business) or too far to bind
                nv = (b - qi) / np.linalg.norm(b - qi)
                out[i] = ("N", (float(nv[0]), float(nv[1])), float(nv @ qi))
        riding = model.riding_keep_outs
        if len(riding):
            W = model.riding_points(b, cand.yaw)[:, 0]
            dist = model.riding_distances(b, cand.yaw)[0]
            for j, d in enumerate(dist):
                key = n_keep + j
                if d <= 1e-9 or (key not in out and d > RIDING_CLEAR_M + 0.02):
                    continue
                w = W[model.riding_piece_target(j)]
                qi = riding.nearest_points(w, [j])[0]
                nv = (w - qi) / np.linalg.norm(w - qi)
                out[key] = ("N", (float(nv[0]), float(nv[1])), float(nv @ qi))
        return out


def _wide_search(problem: Problem, model: BaseModel):
    """(model, candidate) of a search with the options over :data:`WIDE_BAND` of the
    lateral range, where it finds a pose at which exact IK puts every target within
    tolerance; else None."""
    if model.band_fraction >= WIDE_BAND:
        return None
    wide = build_base_model(problem, model.robot, margin_m=model.margin, band_fraction=WIDE_BAND)
    wide._stats = model._stats
    if not all(m.options for m in wide.targets):
        return None
    best = search(BaseSearch(wide))
    if best is None or best.info["violation"][0] > FEAS_TOL:
        return None
    b = wide.base_of(best.point, best.yaw)[0]
    moved = wide.robot.with_base_pose(float(b[0]), float(b[1]), float(best.yaw))
    if not all(t.within_tolerance for t in check_targets(moved, resolve_targets(problem, moved))):
        return None
    return wide, best


def place_base(
    problem: Problem,
    robot: Robot | None = None,
    *,
    verify: bool = True,
    model: BaseModel | None = None,
    samples: int = 2000,
    seed: int = 0,
    drive_limits: DriveLimits | None = None,
) -> BasePlacement:
    """Where to park the LeKiwi base so that every world-fixed target is exact, the drive
    there, and how often the plan works.

    The search (:func:`~planner.placement.outer.search`) finds the pose of least travel.
    When the file gives ``odometry_std``, the poses that keep the first radial target
    radial (the pan axis slid along its radial line through the reachable interval,
    :data:`N_RADIAL` of them, each checked against every constraint) are each given a
    drive (:func:`~planner.placement.drive.plan_drive`) and a screening Monte Carlo run
    of :data:`SCREEN_SAMPLES` landings (:func:`~planner.placement.landing.
    landing_success`, the odometry grown with that drive); the one with the highest
    success rate wins (ties within half a percent: the least travel), and is run again
    with ``samples`` landings.

    Args:
        problem: a LeKiwi problem with ``[scene.mobile_base]``.
        robot: the robot at its current base pose (default :func:`robot_for`).
        verify: check every target with exact IK at the new pose, plan the drive, and run
            the odometry Monte Carlo when the file gives standard deviations.
        model: a model from :func:`build_base_model` (skips building it again).
        samples, seed: the Monte Carlo run.
        drive_limits: speed and acceleration limits of the drive (default
            :class:`~planner.placement.drive.DriveLimits`).

    Returns:
        :class:`~planner.placement.results.BasePlacement`.
    """
    t0 = time.perf_counter()
    problem = require_problem(problem)
    if robot is not None:
        robot = require_robot(robot)
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise InputError(f"samples must be a whole number >= 1, got {samples!r}")
    model = model or build_base_model(problem, robot)
    model._stats = new_stats()
    limits = drive_limits or DriveLimits()
    empty = [m.name for m in model.targets if not m.options]
    if empty:
        return _infeasible(
            model,
            t0,
            f"target {empty[0]!r}: at its height the arm cannot reach it with that approach at "
            "any distance from the pan axis, wherever the base stands",
        )
    if model.inside is not None:
        return _infeasible(model, t0, model.inside)
    best = search(BaseSearch(model))
    if best is None:
        raise unsolved("LeKiwi base placement", model._stats["statuses"])
    if best.info["violation"][0] > FEAS_TOL:
        # as for fixtures (planner.placement.fixture.place_fixture): a second search over
        # a wider lateral band, taken only where exact IK confirms every target
        wide = _wide_search(problem, model)
        if wide is None:
            return _infeasible(model, t0, _reason(model, best))
        model, best = wide
    odo = problem.scene.mobile_base.odometry_std
    screened: tuple = ()
    drive = None
    if verify:
        if odo is not None:
            best, drive, screened = _most_reliable(model, best, odo, limits, seed)
        else:
            drive = _drive_to(model, best, limits)
        if not drive.feasible:
            return _infeasible(model, t0, f"the base cannot drive there: {drive.reason}")
    b = model.base_of(best.point, best.yaw)[0]
    pose = (float(b[0]), float(b[1]), float(best.yaw))
    where = _riding_inside(model, pose)
    if where is not None:  # the planner's own rule, once more at the pose found
        return _infeasible(model, t0, where)
    ev = best.info
    pans = []
    for m, oi in zip(model.targets, best.combo[1], strict=True):
        opt = m.options[oi]
        if opt.kind == "radial":
            pans.append(float(model.pan_of(math.atan2(opt.e[1], opt.e[0]), best.yaw)))
        else:
            v = opt.point - best.point
            pans.append(float(model.pan_of(math.atan2(v[1], v[0]), best.yaw)))
    plo, phi = model.frame.pan_limits_rad
    depth = -math.inf
    for _A, _b, Vp in model.region_pieces:
        depth = max(depth, -signed_distance(b, Vp))
    margins = {
        "reach_m": float(ev["t"][0]),
        "reach_required_m": model.t_required,
        "lateral_m": float(ev["tl"][0]),
        "pan_from_limits_rad": float(min(min(p - plo, phi - p) for p in pans)),
        "pan_from_middle_rad": float(ev["pm"][0]),
        "keep_out_m": _clearance(model, b),
        "region_m": float(depth) if model.region is not None else math.inf,
    }
    robust = ev["t"][0] >= model.t_required - 1e-6
    status = PlacementStatus.OPTIMAL if robust else PlacementStatus.NOT_ROBUST
    targets: tuple[TargetCheck, ...] = ()
    before: tuple[TargetCheck, ...] = ()
    spread = None
    landing = None
    if verify:
        moved = model.robot.with_base_pose(*pose)
        after = resolve_targets(problem, moved)
        notes = {}
        for m, oi in zip(model.targets, best.combo[1], strict=True):
            opt = m.options[oi]
            v = opt.point - best.point
            r = float(v @ opt.e) if opt.kind == "radial" else float(np.linalg.norm(v))
            notes[m.name] = (opt.describe(), min(r - opt.interval[0], opt.interval[1] - r))
        notes.update(_riding_notes(model, b, best.yaw))
        targets = check_targets(moved, after, notes)
        before = check_targets(model.robot, resolve_targets(problem, model.robot))
        if not all(t.within_tolerance for t in targets):
            status = PlacementStatus.UNVERIFIED
        if odo is not None:
            std = odo.for_drive(drive.length_m, drive.turn_rad)
            qs = [t.q for t in targets]
            spread = odometry_spread(moved, after, qs, std, samples=samples, seed=seed)
            landing = landing_success(
                moved,
                after,
                qs,
                std,
                samples=samples,
                seed=seed,
                obstacles=model.obstacles,
                footprint_radius_m=model.base_radius,
                drive_m=drive.length_m,
                turn_rad=drive.turn_rad,
                problem=problem,
            )
    if landing is not None and landing.suggestions:
        landing = _fit_suggestions(model, best, landing)
    why = []
    if status == PlacementStatus.NOT_ROBUST:
        why.append(
            f"the best pose keeps only {1000 * ev['t'][0]:.1f} mm of reach margin, less than the "
            f"{1000 * model.t_required:.0f} mm asked for (two standard deviations of the odometry)"
        )
    if landing is not None and not landing.reliable:
        # exact as planned, but the odometry makes the plan miss too often
        if status == PlacementStatus.OPTIMAL:
            status = PlacementStatus.NOT_ROBUST
        why.insert(0, landing.shortfall_text())
    reason = "; ".join(why)
    return BasePlacement(
        status=status,
        current=model.current,
        pose=pose,
        travel_m=float(ev["travel"][0]),
        pan_rad=tuple(pans),
        margins=margins,
        footprint_radius_m=model.base_radius,
        targets=targets,
        before=before,
        spread=spread,
        reason=reason,
        log=_log(model, t0),
        drive=drive,
        landing=landing,
        screened=screened,
        margin_m=model.margin,
    )


def _fit_suggestions(model: BaseModel, best: Candidate, landing):
    """Drop the suggestion of a pose farther out when the pose is already as far out as
    the reach margin asked for allows (within 5 mm)."""
    from dataclasses import replace

    for m, oi in zip(model.targets, best.combo[1], strict=True):
        opt = m.options[oi]
        if opt.kind == "radial":
            rho = float(opt.e @ (opt.point - best.point))
            if opt.interval[1] - rho < model.t_required + 0.005:
                kept = tuple(t for t in landing.suggestions if not t.startswith("a pose farther"))
                return replace(landing, suggestions=kept)
    return landing


N_RADIAL = 7
"""Poses along the radial line the success rate is screened at (besides the best one)."""
SCREEN_SAMPLES = 400
"""Landings per screened pose (the same seed for every pose)."""
_TIE = 0.005


def _drive_to(model: BaseModel, cand: Candidate, limits: DriveLimits) -> DrivePlan:
    b = model.base_of(cand.point, cand.yaw)[0]
    return plan_drive(
        model.current,
        (float(b[0]), float(b[1]), float(cand.yaw)),
        model.obstacles,
        model.travel_radius,
        region=model.region,
        margin_m=model.margin,
        limits=limits,
    )


def _most_reliable(model: BaseModel, best: Candidate, odo, limits: DriveLimits, seed: int):
    """(candidate, its drive, screened rows): among the poses along the radial line of
    the first radial target that meet every constraint, the one whose landings succeed
    most often. Rows: (pose, travel [m], drive length [m], success rate)."""
    from dataclasses import replace

    cands = [best]
    for m, oi in zip(model.targets, best.combo[1], strict=True):
        opt = m.options[oi]
        if opt.kind != "radial":
            continue
        lo, hi = opt.interval
        rho = float(opt.e @ (opt.point - best.point))
        rhos = np.linspace(lo, hi, N_RADIAL + 2)[1:-1]
        pts = best.point[None] - (rhos - rho)[:, None] * opt.e[None]
        ev = base_merit(
            model, best.combo, model.base_of(pts, best.yaw), np.full(len(pts), best.yaw)
        )
        for i in np.nonzero(ev["violation"] <= FEAS_TOL)[0]:
            cands.append(
                replace(
                    best,
                    point=pts[i].copy(),
                    merit=float(ev["merit"][i]),
                    info=merit_row(ev, int(i)),
                )
            )
        break
    rows = []
    scored = []
    for c in cands:
        drive = _drive_to(model, c, limits)
        b = model.base_of(c.point, c.yaw)[0]
        pose = (float(b[0]), float(b[1]), float(c.yaw))
        if not drive.feasible:
            rows.append((pose, float(c.info["travel"][0]), math.nan, math.nan))
            continue
        moved = model.robot.with_base_pose(*pose)
        after = resolve_targets(model.problem, moved)
        std = odo.for_drive(drive.length_m, drive.turn_rad)
        st = landing_success(
            moved,
            after,
            [None] * len(after),
            std,
            samples=SCREEN_SAMPLES,
            seed=seed,
            obstacles=model.obstacles,
            footprint_radius_m=model.base_radius,
            problem=model.problem,
        )
        rows.append((pose, float(c.info["travel"][0]), drive.length_m, st.success_rate))
        scored.append((st.success_rate, -float(c.info["travel"][0]), c, drive))
    if not scored:
        return best, _drive_to(model, best, limits), tuple(rows)
    top = max(r for r, *_ in scored)
    near = [x for x in scored if x[0] >= top - _TIE]
    _, _, c, drive = max(near, key=lambda x: x[1])
    return c, drive, tuple(rows)


def _clearance(model: BaseModel, b: np.ndarray) -> float:
    """[m] The footprint's clearance from the nearest keep-out (negative: overlap)."""
    keep = model.every_keep_out
    if not len(keep):
        return math.inf
    return float(keep.point_distances(b, np.arange(len(keep))).min()) - model.base_radius


def _log(model, t0) -> SolverLog:
    st = model._stats
    return SolverLog(
        tuple(st["statuses"]),
        st["programs"],
        st["scp"],
        st["nodes"],
        time.perf_counter() - t0,
        model.precompute_s,
    )


def _inside_scene(problem: Problem, robot: Robot, resolved) -> str | None:
    """The reason no base pose helps, where a target (of ``resolved``, the problem's
    targets at the current pose) lies inside the table or an obstacle
    (:func:`planner.verdict.inside_scene`; ``planner check`` calls it impossible)
    wherever the base stands, else None: a target fixed in the world inside any of them;
    a target in the base frame (it moves with the base) inside what is there at every
    pose, a table without a region or an obstacle in the base frame (the others are its
    floor polygons, :func:`~planner.placement.drive.scene_sections`)."""
    from planner.verdict import inside_scene  # the verdicts import the fixes

    everywhere = None
    for t in resolved:
        if t.frame != "base":
            where = inside_scene(problem, robot, t)
            if where is not None:
                return f"target {t.name!r} lies inside {where}"
            continue
        if everywhere is None:
            everywhere = _everywhere(problem)
        where = inside_scene(everywhere, robot, t)
        if where is not None:
            return (
                f"target {t.name!r} lies inside {where} wherever the base stands (it is given "
                "in the base frame, so it moves with the base)"
            )
    return None


def _everywhere(problem: Problem) -> Problem:
    """The problem with only the solids a point that moves with the base meets at every
    base pose, where it meets them at one: a table without a region, the obstacles given
    in the base frame."""
    sc = problem.scene
    table = sc.table if sc.table is not None and sc.table.region is None else None
    obstacles = tuple(o for o in sc.obstacles if o.frame == "base")
    scene = sc.model_copy(update={"table": table, "obstacles": obstacles})
    return problem.model_copy(update={"scene": scene})


def _riding_inside(model: BaseModel, pose) -> str | None:
    """Where a target given in the base frame lies inside the table or an obstacle with
    the base at ``pose`` (x, y, yaw) by :func:`planner.verdict.inside_scene`, the reason
    in words, else None."""
    if not model.riding:
        return None
    from planner.verdict import inside_scene

    moved = model.robot.with_base_pose(*pose)
    for t in resolve_targets(model.problem, moved):
        if t.frame != "base":
            continue
        where = inside_scene(model.problem, moved, t)
        if where is not None:
            return (
                f"target {t.name!r}, given in the base frame, lies inside {where} at the best "
                "base pose found"
            )
    return None


def _riding_notes(model: BaseModel, b: np.ndarray, yaw: float) -> dict:
    """``{name: (option text, nan)}`` for each target in the base frame that a solid at its
    height could hold (:func:`~planner.placement.drive.scene_sections`): how far out of
    the nearest one's floor outline the base at (b, yaw) puts it."""
    riding = model.riding_keep_outs
    if not len(riding):
        return {}
    owners, dk = riding.per_keep_out(model.riding_distances(b, yaw), np.arange(len(riding)))
    near: dict = {}
    for k, d in zip(owners, dk[0], strict=True):
        ti, what = model.riding_sections[int(k)]
        if ti not in near or d < near[ti][0]:
            near[ti] = (float(d), what)
    return {
        model.riding[ti]: (
            f"moves with the base; in plan {1000 * d:.1f} mm outside {what}",
            math.nan,
        )
        for ti, (d, what) in near.items()
    }


def _infeasible(model, t0, reason) -> BasePlacement:
    return BasePlacement(
        status=PlacementStatus.INFEASIBLE,
        current=model.current,
        pose=None,
        travel_m=math.nan,
        pan_rad=(),
        margins={},
        footprint_radius_m=model.base_radius,
        reason=f"no base pose works: {reason}",
        log=_log(model, t0),
    )


_GROUP_TEXT = {
    "region": "the base poses that make every target exact lie outside the floor region",
    "reach": "target {n!r} cannot be brought inside its reachable distance together with the others",
    "lateral": "target {n!r} cannot be put on the arm's radial line together with the others",
    "pan": "target {n!r} would need shoulder_pan beyond its limits",
    "keep_out": "{n} blocks every base pose from which the targets are exact (footprint radius {r:.0f} mm and a {m:.0f} mm margin)",
}


def _reason(model, c: Candidate) -> str:
    name, v = max(((k, float(a[0])) for k, a in c.info["groups"].items()), key=lambda kv: kv[1])
    kind, _, who = name.partition(":")
    if kind == "scene":  # a target in the base frame, inside a solid
        ti, what = model.riding_sections[int(who)]
        return (
            f"target {model.riding[ti]!r} is given in the base frame and moves with the base: "
            f"from every base pose that makes the other targets exact it lies inside {what} "
            f"({1000 * (v - RIDING_CLEAR_M):.1f} mm inside its floor outline at the best pose found)"
        )
    if kind == "keep_out" and model.obstacles is not None and who.isdigit():
        who = model.obstacles.names[int(who)]
    text = _GROUP_TEXT.get(kind, name).format(
        n=who, r=1000 * model.base_radius, m=1000 * model.margin
    )
    if kind in ("reach", "lateral") and len(model.targets) == 1:
        # the base's yaw makes one target radial and in reach from somewhere: what stands
        # in the way is where the base may stand
        text = (
            f"target {who!r} cannot be made radial and in reach from any base pose inside "
            "the floor region with the footprint clear of the keep-outs and obstacles"
        )
    unit, amount = ("deg", math.degrees(v)) if kind == "pan" else ("mm", 1000 * v)
    return f"{text} (short by {amount:.1f} {unit} at the best pose found)"
