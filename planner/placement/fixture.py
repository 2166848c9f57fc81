"""Fixture placement: where to put a workpiece on the table and how to turn it.

Decision: the workpiece pose (x, y, yaw) in the world. Write ``y`` for the position of the
pan axis in the workpiece frame and ``theta`` for the yaw; the origin then stands at
``o = c - R(theta) y`` (c: the pan axis in the world). In those variables:

- every target condition is linear in ``y`` and independent of ``theta``: a radial target
  (approach direction ``e`` in the workpiece frame, left normal ``n``, point ``p``) needs
  ``rho = e . (p - y)`` inside its reachable interval and ``l = n . (p - y)`` inside the
  band the roll offset allows (:mod:`planner.placement.reach`); a top-down target needs
  ``|p - y|`` inside its reachable interval (a cone for the outer bound, a tangent line
  for the inner one);
- a placement error (``|dp| <= error_mm``, ``|dyaw| <= error_deg``) moves ``y`` by
  ``-R^T dp - dyaw J y``, so it changes ``rho`` by at most ``e_p + e_yaw |n . y|`` and
  ``l`` by at most ``e_p + e_yaw |e . y|``: linear margins (two rows each);
- pan is linear in ``theta``;
- the region (a convex piece ``A o <= b``) and the keep-outs (one separating edge each,
  of the keep-out or of the footprint) are linear in ``y`` for a fixed ``theta``.

So for a fixed yaw the problem is a small SOCP (:mod:`planner.placement.program`, Clarabel).
The yaw is handled by sequential convex programming: ``R(theta_k + d) y ~ R_k y + d J R_k
y_k`` with a trust region on ``d``, the step accepted on the exact merit, then a final solve
at the fixed yaw found, which has no linearisation error. A scan of fixed-yaw programs over
the yaw range gives the starting yaws (solved in pairs from the highest of cheap upper
bounds on their merit down, until no program left can change the seeds), and the scan's points turned through a fine
grid of yaws and judged by the exact merit add the yaws between (a narrow window where a
large footprint clears the keep-outs); the discrete
choices (region piece, option per target: approach sign and interval) are enumerated in the
scan, and the keep-out sides by best-first branch and bound at the chosen yaw. That
search is the outer loop the base placement shares (:mod:`planner.placement.outer`);
:class:`FixtureSearch` is this module's side of it.

Objective (maximised): the smallest reach margin ``t`` [m] after the placement error,
+ 0.1 x the lateral margin, - 0.01 x the distance moved [m] - 0.002 x the turn [rad] (ties
go to the smaller move). Every hard row carries a slack that costs 1000 per metre, so each
program is feasible and an infeasible placement shows up as slack, with its group named.

The winner is checked with exact IK (:func:`planner.approach.best_approach`) at the
target positions that :func:`planner.problem.resolve_targets` gives for the new pose.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from planner.errors import InputError
from planner.model import Robot, require_robot
from planner.placement.convex import (
    convex_pieces,
    halfplanes,
    signed_distance,
)
from planner.placement.keepouts import KeepOuts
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
from planner.placement.results import FixturePlacement, SolverLog, TargetCheck
from planner.placement.verify import check_targets
from planner.problem import Problem, require_problem, resolve_targets, robot_for
from planner.settings import PlacementStatus

__all__ = [
    "FixtureModel",
    "FixtureSearch",
    "build_fixture_model",
    "place_fixture",
    "fixture_merit",
    "PAN_MARGIN_RAD",
]

PAN_MARGIN_RAD = math.radians(5.0)
"""Pan is kept this far inside its limits (plus the yaw error)."""
KEEP_OUT_REACH_M = 0.02
"""[m] A keep-out piece whose bounding circle stays this far beyond the footprint's
radius plus the clearance asked for counts as clear of the footprint at that pose (it is
at least this far from it); nearer pieces are judged by their separating-axis gap, and
get an edge in the SCP's programs."""

W_LAT = 0.1
W_MOVE = 0.01
W_TURN = 0.002
BIG_M = 1000.0
T_CAP = 0.25
TL_CAP = 0.02
N_SCAN = 18
J = np.array([[0.0, -1.0], [1.0, 0.0]])


def rot2(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True, eq=False)
class _Movable:
    name: str
    index: int
    options: tuple[TargetOption, ...]


@dataclass(eq=False)
class FixtureModel:
    """The placement problem of one workpiece, built (not solved).

    Attributes:
        problem, robot, frame: the problem, the arm, its pan-axis frame.
        workpiece: the workpiece's name.
        c_world: (2,) the pan axis in the world [m].
        yaw_world_base: yaw of the robot base frame in the world [rad].
        current: (x, y, yaw) now [m, m, rad].
        region: (V, 2) the region polygon; region_pieces: [(A, b, V)] its convex pieces.
        keep_outs: the keep-outs' convex pieces (:class:`~planner.placement.keepouts.
            KeepOuts`), those that cannot touch the footprint anywhere in the region
            dropped; every_keep_out: all of them (for the reported clearance).
        footprint: convex pieces of the footprint in the workpiece frame, or None (its
            origin only); footprint_radius: the largest distance of a footprint vertex
            from the origin [m].
        yaw_range: (lo, hi) [rad] about the current yaw, or None (any yaw).
        error_m, error_rad: the placement error.
        movable: the targets in the workpiece frame, with their options.
        fixed: names of targets that do not move with the workpiece.
    """

    problem: Problem
    robot: Robot
    frame: ArmFrame
    workpiece: str
    c_world: np.ndarray
    yaw_world_base: float
    current: tuple[float, float, float]
    region: np.ndarray
    region_pieces: list
    keep_outs: KeepOuts
    every_keep_out: KeepOuts
    footprint: list | None
    footprint_radius: float
    yaw_range: tuple[float, float] | None
    error_m: float
    error_rad: float
    movable: tuple[_Movable, ...]
    fixed: tuple[str, ...]
    precompute_s: float = 0.0
    band_fraction: float = LATERAL_BAND
    _stats: dict = field(default_factory=dict)
    _static: dict = field(default_factory=dict)

    def program_names(self, keep: tuple[int, ...] = ()) -> tuple[tuple[str, ...], np.ndarray]:
        """The variables of a program whose keep-out rows belong to the keep-outs ``keep``
        (one slack each), and the indices of its slack variables."""
        got = self._static.get(("names", keep))
        if got is None:
            names = _names(self, keep)
            slack = np.array([i for i, n in enumerate(names) if n.startswith("s_")])
            got = self._static[("names", keep)] = (names, slack)
        return got

    @cached_property
    def foot_vertices(self) -> np.ndarray:
        """(m, 2) the footprint's vertices in the workpiece frame (the origin if none)."""
        if self.footprint is None:
            return np.zeros((1, 2))
        return np.unique(np.vstack(self.footprint), axis=0)

    @cached_property
    def footprint_planes(self) -> list:
        return [halfplanes(F) for F in (self.footprint or [])]

    @property
    def y_current(self) -> np.ndarray:
        x, y, yaw = self.current
        return rot2(-yaw) @ (self.c_world - np.array([x, y]))

    def origin(self, y: np.ndarray, theta) -> np.ndarray:
        """World origin(s) for pan-axis position(s) y (..., 2) in the workpiece frame."""
        y = np.asarray(y, dtype=float)
        th = np.asarray(theta, dtype=float)
        c, s = np.cos(th), np.sin(th)
        ry = np.stack([c * y[..., 0] - s * y[..., 1], s * y[..., 0] + c * y[..., 1]], -1)
        return self.c_world - ry

    def y_of(self, origin: np.ndarray, theta) -> np.ndarray:
        o = np.asarray(origin, dtype=float)
        th = np.asarray(theta, dtype=float)
        d = self.c_world - o
        c, s = np.cos(th), np.sin(th)
        return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], -1)

    def pan_of_direction(self, az_F, theta) -> np.ndarray:
        """Pan [rad] that aims the arm plane along workpiece-frame azimuth az_F."""
        return self.frame.pan_for_azimuth(
            np.asarray(az_F) + np.asarray(theta) - self.yaw_world_base
        )

    def combos(self) -> list[tuple[int, tuple[int, ...]]]:
        """The discrete choices (region piece, option per target) the scan tries: all,
        or the MAX_COMBOS with the widest narrowest interval
        (:func:`planner.placement.outer.best_combos`)."""
        widths = [[o.interval[1] - o.interval[0] for o in m.options] for m in self.movable]
        return best_combos(widths, len(self.region_pieces))


def yaw_frame_check(T: np.ndarray, what: str) -> float:
    if abs(T[2, 2] - 1.0) > 1e-6:
        raise InputError(
            f"{what} is not level (its z axis is not vertical); placement needs it level"
        )
    return math.atan2(T[1, 0], T[0, 0])


def build_fixture_model(
    problem: Problem,
    workpiece: str | None = None,
    robot: Robot | None = None,
    band_fraction: float = LATERAL_BAND,
) -> FixtureModel:
    """Build the placement problem of one workpiece that has a placement table
    (``band_fraction``: see :func:`planner.placement.options.target_options`).

    Raises:
        InputError: no workpiece with a placement table, an unknown name, or a
            workpiece without targets.
    """
    movable_names = [n for n, w in problem.workpieces.items() if w.placement is not None]
    if workpiece is None:
        if not movable_names:
            raise InputError(
                f"{problem.source}: no workpiece has a placement table "
                "([workpieces.NAME.placement]); nothing to place"
            )
        workpiece = movable_names[0]
    elif workpiece not in movable_names:
        raise InputError(
            f"{problem.source}: workpiece {workpiece!r} has no placement table; "
            f"movable workpieces: {', '.join(movable_names) or '(none)'}"
        )
    t0 = time.perf_counter()
    robot = robot or robot_for(problem)
    frame = arm_frame(robot)
    w = problem.workpieces[workpiece]
    pl = w.placement
    if pl is None:  # listed as movable above
        raise InputError(f"{problem.source}: workpiece {workpiece!r} has no placement table")
    T_wb = robot.T_world_base
    yaw_wb = yaw_frame_check(T_wb, "the robot base")
    pan3 = T_wb @ np.array([*frame.pan_point, 0.0, 1.0])
    c_world = pan3[:2]
    current = (float(w.x), float(w.y), math.radians(w.yaw_deg))
    resolved = resolve_targets(problem, robot)
    check_target_count(
        sum(t.frame == workpiece for t in resolved), f"{problem.source}: workpiece {workpiece!r}"
    )
    movable, fixed = [], []
    for t in resolved:
        if t.frame != workpiece:
            fixed.append(t.name)
            continue
        T_base_F = np.asarray(t.T_base_frame)
        yaw_frame_check(T_base_F, f"workpiece {workpiece!r}")
        T_F_base = np.linalg.inv(T_base_F)
        R = T_F_base[:3, :3]
        pF = T_F_base[:3, :3] @ t.point + T_F_base[:3, 3]
        aset_F = t.approach.rotated(R)
        opts = target_options(
            robot,
            t.name,
            t.index,
            pF,
            aset_F,
            float(t.point[2]),
            t.tolerance_rad,
            t.tolerance_m,
            band_fraction,
        )
        movable.append(_Movable(t.name, t.index, tuple(opts)))
    if not movable:
        raise InputError(
            f"{problem.source}: workpiece {workpiece!r} carries no targets; give targets "
            f'with frame = "{workpiece}"'
        )
    region = np.array(pl.region, dtype=float)
    pieces = [(*halfplanes(P), P) for P in convex_pieces(region)]
    foot = None
    r_foot = 0.0
    if w.footprint is not None:
        F = np.array(w.footprint, dtype=float)
        foot = convex_pieces(F)
        r_foot = float(np.max(np.linalg.norm(F, axis=1)))
    error_m, error_rad = pl.error_mm / 1000.0, math.radians(pl.error_deg)
    every_keep_out = KeepOuts.from_polygons(pl.keep_outs)
    keep = every_keep_out.pruned(
        [P for *_, P in pieces], r_foot + error_m + error_rad * r_foot + KEEP_OUT_REACH_M
    )
    yaw_range = None
    if pl.yaw_range_deg is not None:
        lo, hi = (math.radians(v) for v in pl.yaw_range_deg)
        # the representative of the range nearest the current yaw
        k = math.floor((current[2] - lo) / (2 * math.pi))
        lo, hi = lo + 2 * math.pi * k, hi + 2 * math.pi * k
        yaw_range = (lo, hi)
    return FixtureModel(
        problem=problem,
        robot=robot,
        frame=frame,
        workpiece=workpiece,
        c_world=c_world,
        yaw_world_base=yaw_wb,
        current=current,
        region=region,
        region_pieces=pieces,
        keep_outs=keep,
        every_keep_out=every_keep_out,
        footprint=foot,
        footprint_radius=r_foot,
        yaw_range=yaw_range,
        error_m=error_m,
        error_rad=error_rad,
        movable=tuple(movable),
        fixed=tuple(fixed),
        precompute_s=time.perf_counter() - t0,
        band_fraction=band_fraction,
    )


# ----------------------------------------------------------------------------- program


def _names(model: FixtureModel, keep: tuple[int, ...]) -> tuple[str, ...]:
    names = ["y0", "y1", "d", "t", "tl", "mv", "tu", "s_region"]
    for m in model.movable:
        names += [f"s_reach:{m.name}", f"s_lat:{m.name}", f"s_pan:{m.name}", f"s_rob:{m.name}"]
    names += [f"s_keep:{k}" for k in keep]
    return tuple(names)


class _Rows:
    """Rows over the program's variables with the pan-axis position y as a 2-vector."""

    def __init__(self, P: Program):
        self.P = P
        self.iy = [P.index["y0"], P.index["y1"]]

    def add(self, Y, h, label, **extra) -> None:
        """Rows ``Y y + sum(extra[name] * x[name]) <= h`` (Y: (k, 2))."""
        Y = np.atleast_2d(np.asarray(Y, dtype=float))
        G = np.zeros((len(Y), self.P.n))
        G[:, self.iy] = Y
        for name, coef in extra.items():
            G[:, self.P.index[name]] += coef
        self.P.le(G, h, label)


def build_program(
    model: FixtureModel,
    combo: tuple[int, tuple[int, ...]],
    theta_k: float,
    y_k: np.ndarray,
    trust: float,
    kappa: float,
    edges: dict | None = None,
    pan_cones: bool = True,
) -> Program:
    """The convex program at yaw theta_k + d (|d| <= trust, linearised about y_k).

    Args:
        model: the built problem.
        combo: (region piece, option index per movable target).
        theta_k: the yaw linearised about [rad]; y_k: (2,) the pan-axis position there.
        trust: the trust region on d [rad] (0: the yaw is fixed and the program exact).
        kappa: 1 to require robustness to the placement error, 0 for the nominal pose.
        edges: {keep-out piece index: ("K", edge) | ("F", footprint piece, edge)}.
        pan_cones: add the (linearised) pan-limit cones of top-down targets.
    """
    return build_programs(model, combo, theta_k, y_k, trust, kappa, [edges or {}], pan_cones)[0]


def build_programs(
    model: FixtureModel,
    combo: tuple[int, tuple[int, ...]],
    theta_k: float,
    y_k: np.ndarray,
    trust: float,
    kappa: float,
    edges_list: list[dict],
    pan_cones: bool = True,
) -> list[Program]:
    """:func:`build_program` for several keep-out edge choices at one linearisation
    (branch and bound's children), their keep-out rows computed together."""
    Rk = rot2(theta_k)
    clr = kappa * (model.error_m + model.error_rad * model.footprint_radius)
    y_k = np.asarray(y_k, dtype=float)
    pairs = list(dict.fromkeys((i, e[i]) for e in edges_list for i in sorted(e)))
    parts = _keep_out_parts(model, pairs, Rk, y_k, clr) if pairs else {}
    out = []
    for edges in edges_list:
        names, slack = model.program_names(
            tuple(sorted({int(model.keep_outs.owner[i]) for i in edges}))
        )
        key = ("base", combo, float(theta_k), y_k.tobytes(), trust, kappa, pan_cones, names)
        lru = model._static.setdefault("programs", {})
        base = lru.get(key)
        if base is None:  # the rows every keep-out choice shares (branch and bound's children)
            base = _base_program(model, names, slack, combo, theta_k, y_k, trust, kappa, pan_cones)
            if len(lru) >= 8:
                lru.clear()
            lru[key] = base
        P = Program(names, list(base.blocks), list(base.cones), base.c.copy())
        if edges:
            _keep_out_rows(model, P, edges, parts)
        out.append(P)
    return out


def _base_program(model, names, slack, combo, theta_k, y_k, trust, kappa, pan_cones) -> Program:
    """build_program without the keep-out rows."""
    key = ("fixed", names)
    fixed = model._static.get(key)
    if fixed is None:  # the rows and objective that depend on the variables alone
        P = Program(names)
        I = P.index
        G = np.zeros((len(slack), P.n))
        G[np.arange(len(slack)), slack] = -1.0
        P.le(G, 0.0, "slack")
        P.c[slack] = -BIG_M
        P.c[I["t"]], P.c[I["tl"]], P.c[I["mv"]], P.c[I["tu"]] = 1.0, W_LAT, -W_MOVE, -W_TURN
        _Rows(P).add(
            np.zeros((6, 2)),
            np.zeros(6),
            "bounds",
            t=np.array([1, 0, 0, 0, 0, 0.0]),
            tl=np.array([0, 1, 0, 0, 0, 0.0]),
            d=np.array([0, 0, 1, -1, 1, -1.0]),
            tu=np.array([0, 0, 0, 0, -1, -1.0]),
        )
        fixed = model._static[key] = (P.blocks[0], P.blocks[1][0], P.c)
    P = Program(names, [fixed[0]], [], fixed[2].copy())
    I = P.index
    R = _Rows(P)
    Rk = rot2(theta_k)
    gk = J @ Rk @ y_k
    ep, eth = kappa * model.error_m, kappa * model.error_rad
    hi_d = lo_d = trust
    if model.yaw_range is not None:
        hi_d = min(hi_d, model.yaw_range[1] - theta_k)
        lo_d = min(lo_d, theta_k - model.yaw_range[0])
    dth = theta_k - model.current[2]
    h = np.array([T_CAP, TL_CAP, max(hi_d, 0.0), max(lo_d, 0.0), -dth, dth], dtype=float)
    P.blocks.append((fixed[1], h, "bounds"))
    Vm = np.zeros((2, P.n))
    Vm[:, R.iy] = -Rk
    Vm[:, I["d"]] = -gk
    P.cone(np.eye(P.n)[I["mv"]], 0.0, Vm, model.c_world - np.array(model.current[:2]))
    # region: A o <= b with o = c - R_k y - d g_k
    A, b, _ = model.region_pieces[combo[0]]
    R.add(-(A @ Rk), b - A @ model.c_world, "region", d=-(A @ gk), s_region=-1.0)
    for m, oi in zip(model.movable, combo[1], strict=True):
        _target_rows(model, R, m, m.options[oi], theta_k, y_k, trust, ep, eth, kappa, pan_cones)
    return P


def _keep_out_parts(model, pairs: list, Rk, y_k, clr) -> dict:
    """The keep-out rows of (piece, edge) pairs, (Y (r, 2), h (r,), d (r,)) each: the
    footprint's vertices on the far side of the piece's edge ("K"), or the piece's vertices
    on the far side of the footprint's edge ("F"), by the clearance; linear in y and the
    yaw step d (R(theta_k + d) ~ R_k + d J R_k). Computed together for every pair."""
    keep = model.keep_outs
    feet = model.foot_vertices
    JR = J @ Rk
    out = {}
    kp = [(i, e) for i, e in pairs if e[0] == "K"]
    if kp:  # the footprint's vertices beyond edge j of piece i
        kk = np.array([i for i, _ in kp], dtype=int)
        jj = np.array([e[1] for _, e in kp], dtype=int)
        M, beta = keep.A[kk, jj], keep.b[kk, jj]  # (E, 2), (E,)
        mR = M @ Rk
        Y = np.repeat(mR[:, None, :], len(feet), axis=1)
        h = (M @ model.c_world - beta - clr)[:, None] + mR @ feet.T
        d = M @ ((y_k[None, :] - feet) @ JR.T).T
        for r, pair in enumerate(kp):
            out[pair] = (Y[r], h[r], d[r])
    fp = [(i, e) for i, e in pairs if e[0] == "F"]
    if fp:  # the piece's vertices beyond edge j of footprint piece f
        ff = np.array([i for i, _ in fp], dtype=int)
        counts = keep.counts[ff]
        rows = np.repeat(ff, counts)
        verts = np.concatenate([np.arange(c) for c in counts])
        mu = np.array([model.footprint_planes[e[1]][0][e[2]] for _, e in fp])
        phi = np.array([model.footprint_planes[e[1]][1][e[2]] for _, e in fp])
        mu, phi = np.repeat(mu, counts, axis=0), np.repeat(phi, counts)
        W = (keep.V[rows, verts] - model.c_world) @ Rk  # rows: R_k^T (v - c)
        h = np.einsum("rk,rk->r", W, mu) - phi - clr
        d = np.einsum("rk,rk->r", W @ J.T, mu)
        ends = np.cumsum(counts)
        for r, pair in enumerate(fp):
            sl = slice(ends[r] - counts[r], ends[r])
            out[pair] = (-mu[sl], h[sl], d[sl])
    return out


def _keep_out_rows(model, P: Program, edges: dict, parts: dict) -> None:
    """The keep-out rows of a program (:func:`_keep_out_parts`), one block: the "K" pieces
    then the "F" pieces, each in piece order, each row with its keep-out's slack."""
    keep = model.keep_outs
    pieces = sorted(edges)
    order = [i for i in pieces if edges[i][0] == "K"] + [i for i in pieces if edges[i][0] == "F"]
    got = [parts[(i, edges[i])] for i in order]
    Y = np.concatenate([g[0] for g in got])
    G = np.zeros((len(Y), P.n))
    G[:, [P.index["y0"], P.index["y1"]]] = Y
    G[:, P.index["d"]] = np.concatenate([g[2] for g in got])
    slack = [P.index[f"s_keep:{int(keep.owner[i])}"] for i in order]
    G[np.arange(len(Y)), np.repeat(slack, [len(g[1]) for g in got])] = -1.0
    P.le(G, np.concatenate([g[1] for g in got]), "keep_out")


def _target_rows(model, R: _Rows, m, opt, theta_k, y_k, trust, ep, eth, kappa, pan_cones):
    P = R.P
    sr, sl, spn, srb = (f"s_{g}:{m.name}" for g in ("reach", "lat", "pan", "rob"))
    p = opt.point
    lo, hi = opt.interval
    if opt.kind == "radial":
        key = (m.name, id(opt), kappa, P.n)  # the keep-out slacks come last: n varies
        static = model._static.get(key)
        if static is None:
            before = len(P.blocks)
            _radial_static_rows(R, opt, ep, eth, kappa, sr, sl, srb)
            model._static[key] = P.blocks[before:]
        else:
            P.blocks.extend(static)
        e = opt.e
        # pan: linear in d
        pan_k = float(model.pan_of_direction(math.atan2(e[1], e[0]), theta_k))
        s = model.frame.pan_sign  # d(pan) / d(theta)
        plo, phi = model.frame.pan_limits_rad
        off_lo, off_hi = opt.pan_offset
        mp = PAN_MARGIN_RAD + eth
        key = ("pan", m.name, P.names)
        G = model._static.get(key)
        if G is None:
            G = np.zeros((2, P.n))
            G[:, P.index["d"]] += np.array([s, -s])
            G[:, P.index[spn]] += -1.0
            model._static[key] = G
        h = np.array([phi - mp - off_hi - pan_k, pan_k + off_lo - plo - mp], dtype=float)
        P.blocks.append((G, h, "pan"))
        return
    _annulus_rows(model, R, opt, p, lo, hi, y_k, theta_k, trust, ep, eth, pan_cones, sr, spn)


def _radial_static_rows(R: _Rows, opt, ep, eth, kappa, sr, sl, srb):
    """The rows of a radial target that depend on neither the yaw nor the iterate."""
    p = opt.point
    lo, hi = opt.interval
    if True:
        e, n = opt.e, opt.n
        ep_, np_ = float(e @ p), float(n @ p)
        bl, bh = opt.lateral_band
        tan_tol = math.tan(min(opt.tolerance_rad, math.radians(45.0)))
        # nominal reach (hard), then the margin t after the placement error
        R.add(np.array([e, -e]), [ep_ - lo, hi - ep_], "reach", **{sr: -1.0})
        R.add(
            np.array([e + eth * n, e - eth * n, -e + eth * n, -e - eth * n]),
            [ep_ - lo - ep, ep_ - lo - ep, hi - ep_ - ep, hi - ep_ - ep],
            "margin",
            t=1.0,
        )
        # the lateral band (hard) and the lateral margin
        R.add(np.array([-n, n]), [bh - np_, np_ - bl], "lateral", **{sl: -1.0})
        R.add(np.array([n, -n]), [np_ - bl, bh - np_], "lateral_margin", tl=1.0)
        if kappa > 0:  # within tolerance under the placement error
            R.add(
                np.array(
                    [
                        -n + (eth + tan_tol) * e,
                        -n + (-eth + tan_tol) * e,
                        n + (eth + tan_tol) * e,
                        n + (-eth + tan_tol) * e,
                    ]
                ),
                [bh - np_ + tan_tol * ep_ - ep] * 2 + [np_ - bl + tan_tol * ep_ - ep] * 2,
                "robust",
                **{srb: -1.0},
            )


def _annulus_rows(model, R, opt, p, lo, hi, y_k, theta_k, trust, ep, eth, pan_cones, sr, spn):
    P = R.P
    rob = ep + eth * float(np.linalg.norm(p))
    Vm = np.zeros((2, P.n))
    Vm[:, R.iy] = -np.eye(2)
    a_t = np.zeros(P.n)
    a_t[P.index["t"]] = -1.0
    a_s = np.zeros(P.n)
    a_s[P.index[sr]] = 1.0
    P.cone(a_t, hi - rob, Vm, p)  # |p - y| <= hi - rob - t
    P.cone(a_s, hi, Vm, p)  # |p - y| <= hi + s
    u = _annulus_direction(model, p, y_k, theta_k)  # inner bound: a tangent line
    R.add(u, float(u @ p) - lo - rob, "margin", t=1.0)
    R.add(u, float(u @ p) - lo, "reach", **{sr: -1.0})
    if pan_cones:
        d_lo, d_hi = _pan_cone(model, opt, p, y_k, theta_k, trust, eth)
        R.add(
            np.array([[-d_lo[1], d_lo[0]], [d_hi[1], -d_hi[0]]]),
            [d_lo[0] * p[1] - d_lo[1] * p[0], p[0] * d_hi[1] - p[1] * d_hi[0]],
            "pan",
            **{spn: -1.0},
        )


def _annulus_direction(model, p, y_k, theta_k) -> np.ndarray:
    v = p - y_k
    if np.linalg.norm(v) < 1e-6:
        v = np.array([1.0, 0.0])
    return v / np.linalg.norm(v)


def _pan_cone(model, opt, p, y_k, theta_k, trust, eth):
    """Unit directions (workpiece frame) bounding the azimuths of p - y that keep pan
    inside its limits, clipped to +-80 deg about the current direction (so the cone is
    convex) and shrunk by the trust region."""
    fr = model.frame
    plo, phi = fr.pan_limits_rad
    off_lo, off_hi = opt.pan_offset
    mp = PAN_MARGIN_RAD + eth
    # pan = pan_mid + s (az_base - az_mid): allowed az_base interval
    a1 = fr.azimuth_mid_rad + (plo + mp - off_lo - fr.pan_mid_rad) / fr.pan_sign
    a2 = fr.azimuth_mid_rad + (phi - mp - off_hi - fr.pan_mid_rad) / fr.pan_sign
    lo_b, hi_b = min(a1, a2), max(a1, a2)
    shift = model.yaw_world_base - theta_k  # az_F = az_base + yaw_wb - theta
    lo_f, hi_f = lo_b + shift + trust, hi_b + shift - trust
    v = p - y_k
    az = math.atan2(v[1], v[0])
    # the representative of az nearest the allowed interval's middle
    midf = 0.5 * (lo_f + hi_f)
    az = midf + math.remainder(az - midf, 2 * math.pi)
    lo_c = max(lo_f, az - math.radians(80.0))
    hi_c = min(hi_f, az + math.radians(80.0))
    if hi_c < lo_c:  # the current direction is far outside: aim at the nearer end
        lo_c = hi_c = lo_f if abs(az - lo_f) < abs(az - hi_f) else hi_f
    return np.array([math.cos(lo_c), math.sin(lo_c)]), np.array([math.cos(hi_c), math.sin(hi_c)])


# ----------------------------------------------------------------------------- merit


def fixture_merit(
    model: FixtureModel,
    combo: tuple[int, tuple[int, ...]] | None,
    origin: np.ndarray,
    theta,
    kappa: float,
    keep_outs: bool = True,
) -> dict:
    """The exact objective and constraint violations at poses (vectorised).

    Args:
        model: the built problem.
        combo: the discrete choice, or None for the best option of every target and the
            best region piece at each pose (what a grid search over poses evaluates).
        origin: (N, 2) workpiece origins [m]; theta: (N,) yaws [rad].
        kappa: 1 robust, 0 nominal.
        keep_outs: False leaves the keep-outs out (an upper bound on the merit, cheap
            among many keep-outs).

    Returns:
        dict of (N,) arrays: ``merit`` (the objective less 1000 x the violations),
        ``t`` (reach margin), ``tl`` (lateral margin), ``violation`` (summed),
        ``groups`` {name: (N,) violation} (keep-outs only where one is violated), ``move``,
        ``turn``.
    """
    o = np.atleast_2d(np.asarray(origin, dtype=float))
    th = np.broadcast_to(np.asarray(theta, dtype=float), (len(o),)).copy()
    y = model.y_of(o, th)
    ep, eth = kappa * model.error_m, kappa * model.error_rad
    groups: dict[str, np.ndarray] = {}
    t_all = np.full(len(o), T_CAP)
    tl_all = np.full(len(o), TL_CAP)
    for mi, m in enumerate(model.movable):
        choices = range(len(m.options)) if combo is None else [combo[1][mi]]
        best = None
        for oi in choices:
            opt = m.options[oi]
            lo, hi = opt.interval
            v = opt.point - y
            if opt.kind == "radial":
                rho = v @ opt.e
                lat = v @ opt.n
                bl, bh = opt.lateral_band
                t = np.minimum(rho - lo, hi - rho) - ep - eth * np.abs(y @ opt.n)
                reach_v = np.maximum(0, np.maximum(lo - rho, rho - hi))
                lat_v = np.maximum(0, np.maximum(lat - bh, bl - lat))
                tl = np.minimum(lat - bl, bh - lat)
                pan = model.pan_of_direction(math.atan2(opt.e[1], opt.e[0]), th)
                rob_v = np.zeros(len(o))
                if kappa > 0:
                    tan_tol = math.tan(min(opt.tolerance_rad, math.radians(45.0)))
                    wob = ep + eth * np.abs(y @ opt.e)
                    rob_v = np.maximum(
                        0,
                        np.maximum(lat + wob - bh - tan_tol * rho, bl - tan_tol * rho - lat + wob),
                    )
            else:
                r = np.linalg.norm(v, axis=-1)
                rob = ep + eth * float(np.linalg.norm(opt.point))
                t = np.minimum(r - lo, hi - r) - rob
                reach_v = np.maximum(0, np.maximum(lo - r, r - hi))
                lat_v = np.zeros(len(o))
                tl = np.full(len(o), TL_CAP)
                pan = model.pan_of_direction(np.arctan2(v[:, 1], v[:, 0]), th)
                rob_v = np.zeros(len(o))
            pan_v = pan_violation(model, opt, pan, eth)
            if len(choices) == 1:  # nothing to choose between
                best = (None, t, tl, reach_v, lat_v, pan_v, rob_v)
                continue
            viol = reach_v + lat_v + pan_v + rob_v
            score = np.minimum(t, T_CAP) + W_LAT * np.minimum(tl, TL_CAP) - BIG_M * viol
            cand = (score, t, tl, reach_v, lat_v, pan_v, rob_v)
            if best is None:
                best = cand
            else:
                better = score > best[0]
                best = tuple(np.where(better, c, b) for c, b in zip(cand, best, strict=True))
        if best is None:  # no option: no pose makes this target exact (a grid over
            # poses judged so would otherwise count it met)
            groups[f"reach:{m.name}"] = np.full(len(o), np.inf)
            continue
        _, t, tl, reach_v, lat_v, pan_v, rob_v = best
        t_all = np.minimum(t_all, t)
        tl_all = np.minimum(tl_all, tl)
        groups[f"reach:{m.name}"] = reach_v
        groups[f"lateral:{m.name}"] = lat_v
        groups[f"pan:{m.name}"] = pan_v
        groups[f"robust:{m.name}"] = rob_v
    # region
    if combo is None:
        reg = np.min([np.max(o @ A.T - b, axis=1) for A, b, _ in model.region_pieces], axis=0)
    else:
        A, b, _ = model.region_pieces[combo[0]]
        reg = np.max(o @ A.T - b, axis=1)
    groups["region"] = np.maximum(0, reg)
    # keep-outs: separating-axis gap of each footprint piece
    clr = ep + eth * model.footprint_radius
    owners, gaps = _keep_out_gaps(model, o, th, clr) if keep_outs else ((), None)
    if len(owners):
        short = np.maximum(0.0, clr - gaps)
        for j in np.nonzero(short.max(axis=0) > 0)[0]:  # keep-outs clear everywhere add 0
            groups[f"keep_out:{owners[j]}"] = short[:, j]
    move = np.linalg.norm(o - np.array(model.current[:2]), axis=1)
    turn = np.abs(th - model.current[2])
    violation = sum(groups.values())
    merit = (
        np.minimum(t_all, T_CAP)
        + W_LAT * np.minimum(tl_all, TL_CAP)
        - W_MOVE * move
        - W_TURN * turn
        - BIG_M * violation
    )
    return {
        "merit": merit,
        "t": t_all,
        "tl": tl_all,
        "violation": violation,
        "groups": groups,
        "move": move,
        "turn": turn,
        "region_depth": -reg,
    }


def pan_violation(model, opt: TargetOption, pan, eth: float) -> np.ndarray:
    """How far [rad] pan (aiming the arm plane at the option's target) and the option's
    pan offsets go beyond the limits less the margin and the yaw error (model: a fixture
    or base model: its ``frame``)."""
    plo, phi = model.frame.pan_limits_rad
    mp = PAN_MARGIN_RAD + eth
    off_lo, off_hi = opt.pan_offset
    return np.maximum(0, np.maximum(pan + off_hi - (phi - mp), (plo + mp) - (pan + off_lo)))


def _feet(model: FixtureModel) -> list:
    return model.footprint if model.footprint is not None else [np.zeros((1, 2))]


def _keep_out_gaps(model: FixtureModel, o: np.ndarray, th: np.ndarray, clr: float):
    """The keep-outs (K,) with a piece whose bounding circle comes within the footprint's
    radius + ``clr`` + KEEP_OUT_REACH_M of an origin, and their smallest separating-axis
    gap over their pieces and the footprint's pieces (N, K) [m] (positive: clear by at
    least that much). A piece farther from an origin counts as clear there (it is at
    least KEEP_OUT_REACH_M from the footprint), whatever else is evaluated with it."""
    keep = model.keep_outs
    reach = model.footprint_radius + clr + KEEP_OUT_REACH_M
    idx = keep.near(o, reach)
    if not len(idx):
        return np.zeros(0, dtype=int), np.zeros((len(o), 0))
    if len(o) == 1:  # near() of one origin is already the test of _near_gaps
        g = keep.polygon_gaps(_feet(model), o, th, idx)
    else:
        g = _near_gaps(model, o, th, idx, reach)
    return keep.per_keep_out(g, idx)


GAP_CELL_ORIGINS = 4096
"""Origins per block of :func:`_near_gaps` at most (a cell with more is cut up)."""


def _near_gaps(model: FixtureModel, o: np.ndarray, th: np.ndarray, idx, reach: float):
    """The gaps (N, S) of :func:`_keep_out_gaps` for many origins: the separating-axis
    gap where a piece's bounding circle comes within ``reach`` of the origin, inf
    elsewhere. Only those pairs are computed: the origins go by square cells ``reach``
    wide, each cell's block against the pieces near one of its origins, so the work is
    the origins times the pieces near them, not times every piece near any origin (each
    pair's gap is the same, whatever else is computed with it)."""
    keep = model.keep_outs
    far = np.linalg.norm(o[:, None, :] - keep.centre[idx][None], axis=2) - keep.radius[idx]
    near = ~(far > reach)
    g = np.full((len(o), len(idx)), np.inf)
    if not near.any():
        return g
    cell = np.floor((o - o.min(axis=0)) / max(reach, 1e-9)).astype(np.int64)
    _, which = np.unique(cell, axis=0, return_inverse=True)
    order = np.argsort(which.reshape(-1), kind="stable")
    ends = np.flatnonzero(np.diff(which.reshape(-1)[order])) + 1
    feet = _feet(model)
    for group in np.split(order, ends):
        for r0 in range(0, len(group), GAP_CELL_ORIGINS):
            rows = group[r0 : r0 + GAP_CELL_ORIGINS]
            cols = np.flatnonzero(near[rows].any(axis=0))
            if len(cols):
                g[np.ix_(rows, cols)] = keep.polygon_gaps(feet, o[rows], th[rows], idx[cols])
    g[~near] = np.inf  # the pairs of a block whose pieces are near another of its origins
    return g


# ----------------------------------------------------------------------------- solve


class FixtureSearch:
    """The fixture's side of the shared outer loop
    (:class:`planner.placement.outer.PlacementSearch`) at one ``kappa``: the point is the
    pan axis in the workpiece frame ``y``, the yaw the workpiece's ``theta``.

    Args:
        model: the built problem (its ``_stats`` collect the counters).
        kappa: 1 to require robustness to the placement error, 0 for the nominal pose.
        combos: the discrete choices to scan (default :meth:`FixtureModel.combos`).
    """

    scan_again = False
    """The scan takes each program's answer as it is (solved again at its own point, the
    500-keep-out file reached 94 ms; :attr:`planner.placement.base.BaseSearch.scan_again`)."""

    def __init__(self, model: FixtureModel, kappa: float, combos=None):
        self.model = model
        self.kappa = kappa
        self.combos = model.combos() if combos is None else combos
        self.stats = model._stats
        self._centroid = model.region.mean(axis=0)

    def scan_thetas(self) -> np.ndarray:
        """The scan's yaws: N_SCAN over the circle, or over the yaw range (and now)."""
        model = self.model
        if model.yaw_range is None:
            return model.current[2] + np.linspace(-math.pi, math.pi, N_SCAN, endpoint=False)
        lo, hi = model.yaw_range
        n = max(2, int(math.ceil((hi - lo) / (2 * math.pi / N_SCAN))) + 1)
        return np.unique(np.concatenate([np.linspace(lo, hi, n), [model.current[2]]]))

    def sweep_yaws(self, step: float) -> np.ndarray:
        """Yaws ``step`` [rad] apart over the circle, or over the yaw range."""
        model = self.model
        if model.yaw_range is None:
            n = int(math.ceil(2 * math.pi / step))
            return model.current[2] + np.linspace(-math.pi, math.pi, n, endpoint=False)
        lo, hi = model.yaw_range
        return np.linspace(lo, hi, max(2, int(math.ceil((hi - lo) / step)) + 1))

    def merits(self, combo, points, yaws, keep_outs: bool = True):
        """The exact merit and violation (:func:`fixture_merit`) at pan-axis positions y."""
        model = self.model
        o = model.origin(points, yaws)
        ev = fixture_merit(model, combo, o, yaws, self.kappa, keep_outs)
        return ev["merit"], ev["violation"]

    def scan_keys(self):
        thetas = self.scan_thetas()
        keys = [(combo, float(th)) for combo in self.combos for th in thetas]
        ub = np.concatenate([self.scan_bounds(combo, thetas) for combo in self.combos])
        return keys, ub

    def scan_bounds(self, combo, thetas: np.ndarray) -> np.ndarray:
        """(T,) upper bounds on the exact merit (:func:`fixture_merit`) of every pose at
        each yaw with this discrete choice: the caps of the margins, less the turn and
        1000 x a lower bound on the violation.

        A radial target's pan is fixed by the yaw, so its pan violation is exact. Its
        reach and lateral violations add up to at least the distance (L1 in e, n) of y
        from the box B where both hold; the region's rows being unit normals, the region
        violation moves by at most that distance, so every y violates by at least the
        region violation of the best point of B, which is at least
        ``max_i min_(corners v of B) A_i o(v) - b_i``. The largest such bound over the
        radial targets counts; top-down targets and the keep-outs add nothing (their
        violations are only known to be >= 0).
        """
        model = self.model
        eth = self.kappa * model.error_rad
        A, b, _ = model.region_pieces[combo[0]]
        pan_v = np.zeros(len(thetas))
        region_v = np.zeros(len(thetas))
        c, s = np.cos(thetas), np.sin(thetas)
        for m, oi in zip(model.movable, combo[1], strict=True):
            opt = m.options[oi]
            if opt.kind != "radial":
                continue
            pan = model.pan_of_direction(math.atan2(opt.e[1], opt.e[0]), thetas)
            pan_v = pan_v + pan_violation(model, opt, pan, eth)
            corners = np.array(
                [
                    opt.point - rho * opt.e - lat * opt.n
                    for rho in opt.interval
                    for lat in opt.lateral_band
                ]
            )  # (4, 2): y at the corners of B
            ox = model.c_world[0] - (c[:, None] * corners[:, 0] - s[:, None] * corners[:, 1])
            oy = model.c_world[1] - (s[:, None] * corners[:, 0] + c[:, None] * corners[:, 1])
            rows = ox[:, :, None] * A[:, 0] + oy[:, :, None] * A[:, 1] - b  # (T, 4, rows)
            region_v = np.maximum(region_v, rows.min(axis=1).max(axis=1))
        lb = pan_v + np.maximum(region_v, 0.0)
        turn = np.abs(thetas - model.current[2])
        return T_CAP + W_LAT * TL_CAP - W_TURN * turn - BIG_M * lb

    def scan_program(self, combo, yaw: float) -> Program:
        # the inner bounds of top-down targets linearised about the region's centroid
        y_k = self.model.y_of(self._centroid, yaw)
        return build_program(self.model, combo, yaw, y_k, 0.0, self.kappa, pan_cones=False)

    def program(self, combo, yaw, point, trust, edges) -> Program:
        return build_program(self.model, combo, yaw, point, trust, self.kappa, edges)

    def programs(self, combo, yaw, point, trust, edges) -> list[Program]:
        return build_programs(self.model, combo, yaw, point, trust, self.kappa, list(edges))

    def evaluate(self, combos, points, yaws, edges, bounds=None) -> list[Candidate]:
        """Candidates with their exact merit (one merit evaluation per discrete choice)."""
        model = self.model
        ys = np.atleast_2d(np.asarray(points, dtype=float))
        thetas = np.atleast_1d(np.asarray(yaws, dtype=float))
        if model.yaw_range is None:
            thetas = wrapped_yaws(thetas, model.current[2])
        out: list = [None] * len(combos)
        for combo in dict.fromkeys(combos):
            idx = [i for i, c in enumerate(combos) if c == combo]
            ev = fixture_merit(
                model, combo, model.origin(ys[idx], thetas[idx]), thetas[idx], self.kappa
            )
            for r, i in enumerate(idx):
                out[i] = Candidate(
                    combo,
                    float(thetas[i]),
                    ys[i].copy(),
                    float(ev["merit"][r]),
                    dict(edges[i]),
                    merit_row(ev, r),
                    math.inf if bounds is None else float(bounds[i]),
                )
        return out

    def _clearance(self) -> float:
        m = self.model
        return self.kappa * (m.error_m + m.error_rad * m.footprint_radius)

    def violated_keep_out(self, c: Candidate):
        """The keep-out piece the candidate violates most (not yet constrained), or None."""
        model = self.model
        clr = self._clearance()
        o = model.origin(c.point, c.yaw)
        keep = model.keep_outs
        idx = np.array(
            [
                i
                for i in keep.near(o, model.footprint_radius + clr + KEEP_OUT_REACH_M)
                if i not in c.edges
            ],
            dtype=int,
        )
        if not len(idx):
            return None
        short = clr - keep.polygon_gaps(_feet(model), o, np.array([c.yaw]), idx)[0]
        j = int(np.argmax(short))
        return int(idx[j]) if short[j] > FEAS_TOL else None

    def edge_choices(self, c: Candidate, piece: int) -> list:
        """Every edge of the keep-out piece, and every edge of each footprint piece."""
        choices: list[tuple] = [("K", j) for j in range(len(self.model.keep_outs.planes(piece)[0]))]
        for a, F in enumerate(self.model.footprint or []):
            choices += [("F", a, j) for j in range(len(F))]
        return choices

    def refresh_edges(self, c: Candidate) -> dict:
        """The separating edge of each keep-out piece near the iterate: the edge (of the
        piece or of the footprint) that separates them most at the iterate, for every piece
        already constrained or within 20 mm of the clearance asked for (the others cannot
        bind within a step)."""
        model = self.model
        keep = model.keep_outs
        if not len(keep):
            return c.edges
        clr = self._clearance()
        o = model.origin(c.point, c.yaw)
        near = keep.near(o, model.footprint_radius + clr + KEEP_OUT_REACH_M)
        idx = np.union1d(near, np.array(sorted(c.edges), dtype=int))
        out = dict(c.edges)
        for i, (best, choice) in zip(
            idx, keep.polygon_edges(_feet(model), o, c.yaw, idx), strict=True
        ):
            i = int(i)
            if i in out or best < clr + KEEP_OUT_REACH_M:
                if best > 0 or i not in out:
                    out[i] = choice
        return out


def _feasible(c: Candidate | None, robust: bool) -> bool:
    if c is None:
        return False
    if c.info["violation"][0] > FEAS_TOL:
        return False
    return not robust or c.info["t"][0] >= -FEAS_TOL


def place_fixture(
    problem: Problem,
    workpiece: str | None = None,
    robot: Robot | None = None,
    *,
    verify: bool = True,
    model: FixtureModel | None = None,
) -> FixturePlacement:
    """Where to put and how to turn a workpiece so that every target on it is exact.

    Args:
        problem: a problem with a workpiece that has a placement table.
        workpiece: which one (default: the first with a placement table).
        robot: the arm (default: :func:`planner.problem.robot_for`).
        verify: check every target with exact IK at the new and the current pose.
        model: a model built by :func:`build_fixture_model` (skips building it again).

    Returns:
        :class:`~planner.placement.results.FixturePlacement`; status "infeasible" with a
        reason when no pose makes every target exact.
    """
    t0 = time.perf_counter()
    problem = require_problem(problem)
    if robot is not None:
        robot = require_robot(robot)
    model = model or build_fixture_model(problem, workpiece, robot)
    model._stats = new_stats()
    robot = model.robot
    empty = [m.name for m in model.movable if not m.options]
    if empty:
        return _infeasible(model, t0, _no_option_reason(model, empty[0]))
    robust_wanted = model.error_m > 0 or model.error_rad > 0
    best, status = _searched(model, robust_wanted)
    if status == PlacementStatus.INFEASIBLE:
        wide = _wide_search(problem, model, robust_wanted)
        if wide is not None:
            model, best, status = wide
    if best is None:
        raise unsolved(f"fixture placement of {model.workpiece!r}", model._stats["statuses"])
    if status == PlacementStatus.INFEASIBLE:
        return _infeasible(model, t0, _reason(model, best), best)
    kappa = 1.0 if status == PlacementStatus.OPTIMAL and robust_wanted else 0.0
    o = model.origin(best.point, best.yaw)
    pose = (float(o[0]), float(o[1]), float(best.yaw))
    margins = _margins(model, best, kappa)
    targets: tuple[TargetCheck, ...] = ()
    before: tuple[TargetCheck, ...] = ()
    if verify:
        notes = {}
        for m, oi in zip(model.movable, best.combo[1], strict=True):
            opt = m.options[oi]
            notes[m.name] = (opt.describe(), _option_margin(model, opt, best.point))
        after = resolve_targets(problem, robot, workpiece_poses={model.workpiece: pose})
        targets = check_targets(robot, after, notes)
        before = check_targets(robot, resolve_targets(problem, robot))
        if not all(t.within_tolerance for t in targets):
            status = PlacementStatus.UNVERIFIED
    log = _log(model, t0)
    reason = ""
    if status == PlacementStatus.NOT_ROBUST:
        reason = (
            f"no pose keeps every target within tolerance under the full placement error "
            f"({1000 * model.error_m:g} mm, {math.degrees(model.error_rad):g} deg); this pose "
            "is exact as placed, with the margins shown"
        )
    return FixturePlacement(
        status=status,
        workpiece=model.workpiece,
        current=model.current,
        pose=pose,
        margins=margins,
        targets=targets,
        before=before,
        objective=best.merit,
        reason=reason,
        log=log,
        error_mm=1000 * model.error_m,
        error_deg=math.degrees(model.error_rad),
    )


def _wide_search(problem: Problem, model: FixtureModel, robust_wanted: bool):
    """(model, candidate, status) of a search with the options over :data:`WIDE_BAND` of
    the lateral range, where it finds a pose at which exact IK puts every target within
    tolerance; else None. The options hold across the middle of the lateral range the
    roll allows; two targets side by side can need more of it (10 mm apart: infeasible by
    0.3 mm, where exact poses exist)."""
    if model.band_fraction >= WIDE_BAND:
        return None
    wide = build_fixture_model(problem, model.workpiece, model.robot, WIDE_BAND)
    wide._stats = model._stats
    if not all(m.options for m in wide.movable):
        return None
    best, status = _searched(wide, robust_wanted)
    if status == PlacementStatus.INFEASIBLE or best is None:
        return None
    o = wide.origin(best.point, best.yaw)
    pose = (float(o[0]), float(o[1]), float(best.yaw))
    after = resolve_targets(problem, model.robot, workpiece_poses={model.workpiece: pose})
    if not all(t.within_tolerance for t in check_targets(model.robot, after)):
        return None
    return wide, best, status


def _searched(model: FixtureModel, robust_wanted: bool) -> tuple[Candidate | None, str]:
    """The outer search, robust first when the placement has an error, then nominal:
    (the best candidate, its status)."""
    combos = model.combos()
    best, status = None, PlacementStatus.INFEASIBLE
    if robust_wanted:
        best = search(FixtureSearch(model, 1.0, combos))
        if _feasible(best, True):
            status = PlacementStatus.OPTIMAL
    if status == PlacementStatus.INFEASIBLE:
        nominal = search(FixtureSearch(model, 0.0, combos))
        if _feasible(nominal, False):
            best = nominal
            status = PlacementStatus.NOT_ROBUST if robust_wanted else PlacementStatus.OPTIMAL
        elif nominal is not None:
            best = nominal
    return best, status


def _option_margin(model, opt: TargetOption, y) -> float:
    lo, hi = opt.interval
    v = opt.point - y
    r = float(v @ opt.e) if opt.kind == "radial" else float(np.linalg.norm(v))
    return min(r - lo, hi - r)


def _margins(model, c: Candidate, kappa) -> dict:
    o = model.origin(c.point, c.yaw)
    ev = fixture_merit(model, c.combo, o[None], c.yaw, 0.0)
    pan_m = math.inf
    plo, phi = model.frame.pan_limits_rad
    for m, oi in zip(model.movable, c.combo[1], strict=True):
        opt = m.options[oi]
        if opt.kind == "radial":
            pan = float(model.pan_of_direction(math.atan2(opt.e[1], opt.e[0]), c.yaw))
        else:
            v = opt.point - c.point
            pan = float(model.pan_of_direction(math.atan2(v[1], v[0]), c.yaw))
        pan_m = min(pan_m, pan + opt.pan_offset[0] - plo, phi - pan - opt.pan_offset[1])
    keep = math.inf
    every = model.every_keep_out
    if len(every):
        # the clearance from a piece is at least its bounding circle's distance from the
        # footprint's (lb); the smallest is found among the pieces whose circles meet the
        # footprint's, the nearest few, and any other whose lb is below the best of those
        lb = np.linalg.norm(every.centre - o, axis=1) - every.radius - model.footprint_radius
        first = np.union1d(np.flatnonzero(lb <= 0.0), np.argsort(lb, kind="stable")[:8])
        keep = float(every.polygon_clearance(_feet(model), o, c.yaw, first).min())
        rest = np.setdiff1d(np.flatnonzero(lb < keep), first)
        if len(rest):
            keep = min(keep, float(every.polygon_clearance(_feet(model), o, c.yaw, rest).min()))
    depth = -math.inf
    for _A, _b, Vp in model.region_pieces:
        depth = max(depth, -signed_distance(o, Vp))
    return {
        "reach_m": float(ev["t"][0]),
        "reach_after_error_m": float(fixture_merit(model, c.combo, o[None], c.yaw, 1.0)["t"][0]),
        "lateral_m": float(ev["tl"][0]),
        "pan_from_limits_rad": float(pan_m),
        "keep_out_m": float(keep),
        "region_m": float(depth),
    }


def _log(model, t0) -> SolverLog:
    st = model._stats
    return SolverLog(
        statuses=tuple(st["statuses"]),
        programs=st["programs"],
        scp_iterations=st["scp"],
        nodes=st["nodes"],
        time_s=time.perf_counter() - t0,
        precompute_s=model.precompute_s,
    )


def _infeasible(model, t0, reason, best=None) -> FixturePlacement:
    return FixturePlacement(
        status=PlacementStatus.INFEASIBLE,
        workpiece=model.workpiece,
        current=model.current,
        pose=None,
        margins={},
        targets=(),
        before=(),
        objective=-math.inf if best is None else best.merit,
        reason=reason,
        log=_log(model, t0),
        error_mm=1000 * model.error_m,
        error_deg=math.degrees(model.error_rad),
    )


def _no_option_reason(model, name) -> str:
    return (
        f"target {name!r}: no pose of the workpiece makes it exact: at its height the arm "
        "cannot reach it with that approach at any distance from the pan axis (its pitch is "
        "outside what the wrist allows there)"
    )


_GROUP_TEXT = {
    "region": "the poses that make every target exact lie outside the placement region",
    "reach": "target {n!r} cannot be brought inside its reachable distance together with the others",
    "lateral": "target {n!r} cannot be put on the arm's radial line together with the others (their approach directions disagree)",
    "pan": "target {n!r} would need shoulder_pan beyond its limits (within the allowed yaws)",
    "robust": "target {n!r} does not stay within tolerance under the placement error",
    "keep_out": "keep-out {n} covers every pose that makes the targets exact",
}


_COVER_GRID = 40
"""Origins per side of the grid over the region, and yaws (over the allowed range), at
which the diagnosis looks for a footprint clear of the keep-outs."""


def _covered_reason(model) -> str:
    """When the keep-outs leave no room in the region (whatever the targets): the reason,
    else "". Looked for on a grid of origins inside the region and yaws; a gap narrower
    than the grid is missed, and then the targets' reason is given."""
    keep = model.keep_outs
    if not len(keep):
        return ""
    V = np.asarray(model.region, dtype=float)
    (x0, y0), (x1, y1) = V.min(axis=0), V.max(axis=0)
    gx, gy = np.meshgrid(np.linspace(x0, x1, _COVER_GRID), np.linspace(y0, y1, _COVER_GRID))
    o = np.column_stack([gx.ravel(), gy.ravel()])
    o = o[[any(np.all(A @ p - b <= 1e-9) for A, b, _ in model.region_pieces) for p in o]]
    if not len(o):
        return ""
    lo, hi = model.yaw_range or (0.0, 2 * math.pi)
    for th in np.linspace(lo, hi, _COVER_GRID):
        owners, gaps = _keep_out_gaps(model, o, np.full(len(o), th), 0.0)
        if not len(owners) or (gaps.min(axis=1) >= 0.0).any():
            return ""  # some pose clears every keep-out
    size = ""
    F = model.problem.workpieces[model.workpiece].footprint
    if F is not None:
        w, h = np.ptp(np.asarray(F, dtype=float), axis=0)
        if max(w, h) > max(x1 - x0, y1 - y0):
            size = (
                f" (its footprint, {w:.3g} x {h:.3g} m, is larger than the region; "
                "footprints are in metres)"
            )
    return (
        f"the keep-outs cover the placement region: {model.workpiece!r} overlaps a keep-out "
        f"wherever its origin stands in the region{size}"
    )


_ALONE_TEXT = (
    "target {n!r} cannot be made radial and in reach from any pose inside the placement "
    "region and clear of the keep-outs{yaws}"
)


def _reason(model, c: Candidate) -> str:
    covered = _covered_reason(model)
    if covered:
        return f"no placement exists: {covered}"
    groups = c.info["groups"]
    name, v = max(((k, float(a[0])) for k, a in groups.items()), key=lambda kv: kv[1])
    kind, _, who = name.partition(":")
    text = _GROUP_TEXT.get(kind, name).format(n=who)
    if kind in ("reach", "lateral") and len(model.movable) == 1:
        # one target alone can always be made radial and in reach by the pose: what stands
        # in the way is where the pose may go
        text = _ALONE_TEXT.format(n=who, yaws=" at the allowed yaws" if model.yaw_range else "")
    unit = "deg" if kind == "pan" else "mm"
    amount = math.degrees(v) if kind == "pan" else 1000 * v
    return f"no placement exists: {text} (short by {amount:.1f} {unit} at the best pose found)"
