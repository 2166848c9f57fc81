"""Starting points of the hand-over NLP, from the arms' structure.

The working arm reaches a target exactly when its required approach lies in the arm
plane through the target (radial, or top-down, which lies in every such plane) and the
target is within reach. With the helper's first four joints fixed, its wrist_roll turns
the held part about the helper's tool axis, so the angle between each target's required
approach and the working arm's plane through the target is a function of that one angle.
:func:`handover_seeds` scans it on a grid of the helper's other joints (batched forward
kinematics), keeps the holds whose targets come closest to radial or top-down within the
working arm's reach, and maps the best of them through the working arm's exact IK
(:func:`map_holds`, :func:`planner.approach.best_approaches`, every branch) to full
starting configurations. "Within reach" is a conservative test (:class:`WorkingReach`):
it passes every hold the working arm reaches, and some it does not, which the exact IK
then drops.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planner.analytic import planar_arm
from planner.approach import best_approaches
from planner.handover.grasp import Grasp
from planner.handover.setup import HandoverSetup
from planner.kinematics import joint_frames
from planner.model import Robot

__all__ = ["Seed", "SeedScan", "WorkingReach", "handover_seeds", "map_holds", "working_reach"]

_GRID = (6, 4, 4, 4)  # helper pan, lift, elbow, wrist_flex samples
_ROLLS = 30
_EDGE = 0.08  # grid samples stay this fraction of each range inside the limits
_REACH_SLACK = 0.03  # starts prefer every target this fraction of the reach bound inside it
_NEAREST = 6  # holds kept for the reach measurement when none is in reach


@dataclass(frozen=True)
class Seed:
    """One start: the helper's joints, the working arm's per target, what the scan saw.

    Attributes:
        grasp: the grasp variant.
        q_helper: (5,) [rad].
        q_working: (M, 5) [rad], the working arm's exact-IK configuration per target.
        plane_error_rad: the scan's sum over targets of the angle between the set and the
            working arm's plane.
        exact_error_rad: (M,) the working arm's exact-IK approach error per target.
    """

    grasp: Grasp
    q_helper: np.ndarray
    q_working: np.ndarray
    plane_error_rad: float
    exact_error_rad: np.ndarray


@dataclass(frozen=True)
class SeedScan:
    """What the scan found, for the reasons when nothing works.

    Attributes:
        seeds: the starts, best first.
        holds: helper configurations scanned.
        in_reach: of those, how many the starts were drawn from: the holds whose targets
            all lie inside the working arm's reach by the conservative test
            (:meth:`WorkingReach.excess` <= 0, so no reachable hold is left out), with
            every target 3 % of the reach bound inside it where some hold has that.
        closest_reach_m: the smallest :meth:`WorkingReach.excess` of the part's targets
            over the scan (0 when some hold passes the test): a lower bound on how far
            the nearest scanned hold leaves a target out of reach.
        best_plane_error_rad: the smallest plane error among holds in reach (inf if none).
        nearest_holds: (K, 5) [rad] when the scan gives no start, the holds (part above
            the table, well apart) whose targets came nearest the reach, nearest first: the starts
            of :func:`planner.handover.reach_gap`, which measures how far out of reach
            the targets are on the arms themselves (between grid points a hold may still
            bring them in reach: the planner then starts the hand-over from its answer).
    """

    seeds: tuple[Seed, ...]
    holds: int
    in_reach: int
    closest_reach_m: float
    best_plane_error_rad: float
    nearest_holds: np.ndarray = field(default_factory=lambda: np.empty((0, 5)))


@dataclass(frozen=True)
class WorkingReach:
    """Where an arm's tool point can be, as the scan tests it (the arm's base frame).

    The shoulder_lift axis point L(pan) turns with the pan on a circle about the pan axis;
    the tool point's distance from it does not depend on the pan. Along the chain
    L -> elbow -> wrist_flex -> tool (each step fixed in one link, the last turned by the
    wrist roll), the triangle inequality bounds it:

        |tool - L| <= |E - L| + |W - E| + sqrt(a^2 + (rho_W + rho_tool)^2) = radius_bound_m

    (a: the tool's offset from W along the roll axis, rho: distances from that axis). So a
    reachable point lies within ``radius_bound_m`` of L at some pan, hence of the circle:
    :meth:`excess` <= 0 at every reachable point (a conservative test: it can pass a
    point out of reach, never reject one in reach).

    Attributes:
        pan_point: (3,) a point of the pan axis [m].
        pan_axis: (3,) its unit direction.
        lift_point: (3,) the shoulder_lift axis point at q = 0 [m].
        radius_bound_m: the bound above [m].
        radius_m: the largest |tool - L| over 20,000 seeded samples inside the limits
            [m], a distance the arm attains (for the SO-101, 1.3 mm under the bound).
    """

    pan_point: np.ndarray
    pan_axis: np.ndarray
    lift_point: np.ndarray
    radius_bound_m: float
    radius_m: float

    def excess(self, points: np.ndarray) -> np.ndarray:
        """(N,) [m] the distance of points (N, 3) [m] from the circle of the shoulder_lift
        point about the pan axis (every pan, the limits ignored), less
        ``radius_bound_m``: positive only for points no configuration reaches."""
        o, k = self.pan_point, self.pan_axis
        v0 = self.lift_point - o
        h0 = float(v0 @ k)
        r0 = float(np.linalg.norm(v0 - h0 * k))
        v = np.asarray(points, dtype=float) - o
        h = v @ k
        rho = np.linalg.norm(v - h[:, None] * k, axis=1)
        return np.hypot(rho - r0, h - h0) - self.radius_bound_m

    def margin(self, point: np.ndarray, q: np.ndarray) -> float:
        """[m] how far ``point`` (3,) lies inside the sphere of radius ``radius_m`` about
        the shoulder_lift point of the configuration ``q`` (5,) [rad] (its pan): how much
        further from the shoulder the tool point can go there (negative: beyond it)."""
        k, o = self.pan_axis, self.pan_point
        c, s_ = math.cos(float(q[0])), math.sin(float(q[0]))
        v = self.lift_point - o  # Rodrigues: the lift point turned by the pan about k
        lift = o + v * c + np.cross(k, v) * s_ + k * float(k @ v) * (1.0 - c)
        return self.radius_m - float(np.linalg.norm(np.asarray(point, dtype=float) - lift))


_REACH: dict[bytes, WorkingReach] = {}


def working_reach(robot: Robot) -> WorkingReach:
    """The :class:`WorkingReach` of an arm (cached per chain and limits)."""
    key = robot.chain.A.tobytes() + robot.lower.tobytes() + robot.upper.tobytes()
    if key not in _REACH:
        F0 = joint_frames(robot.chain, np.zeros(5))
        p = F0[:, :3, 3]
        tool = robot.fk(np.zeros(5))[:3, 3]
        u = F0[4, :3, 2]

        def off_roll(x):
            v = x - p[4]
            return float(np.linalg.norm(v - (v @ u) * u))

        wrist = math.hypot(float((tool - p[3]) @ u), off_roll(p[3]) + off_roll(tool))
        bound = float(np.linalg.norm(p[2] - p[1]) + np.linalg.norm(p[3] - p[2]) + wrist)
        Q = robot.random_configurations(20000, seed=1)
        P, _ = robot.fk_position_axis(Q)
        L = joint_frames(robot.chain, Q)[:, 1, :3, 3]
        _REACH[key] = WorkingReach(
            p[0].copy(),
            F0[0, :3, 2].copy(),
            p[1].copy(),
            bound,
            float(np.linalg.norm(P - L, axis=1).max()),
        )
    return _REACH[key]


def _plane_error(setup: HandoverSetup, T_wp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N,) summed plane error [rad] and (N,) reach excess [m] of the held part's targets
    for part poses (N, 4, 4)."""
    robot = setup.working
    reach = working_reach(robot)
    o, k = reach.pan_point, reach.pan_axis
    Tb = np.linalg.inv(robot.T_world_base)
    err = np.zeros(len(T_wp))
    excess = np.full(len(T_wp), -np.inf)
    for pt, s, fixed in zip(setup.part_points, setup.part_sets, setup.fixed_in_world, strict=True):
        t = T_wp[:, :3, :3] @ pt + T_wp[:, :3, 3]
        t = t @ Tb[:3, :3].T + Tb[:3, 3]
        rad = (t - o) - ((t - o) @ k)[:, None] * k
        rho = np.linalg.norm(rad, axis=1)
        n = np.cross(k, rad / np.maximum(rho, 1e-9)[:, None])
        c = np.broadcast_to(s.centre, t.shape) if fixed else T_wp[:, :3, :3] @ s.centre
        c = c @ Tb[:3, :3].T
        alpha = np.arcsin(np.clip(np.abs(np.sum(c * n, axis=1)), 0.0, 1.0))
        if s.is_single_axis:
            e = alpha
        else:
            theta = s.max_angle_rad if s.min_angle_rad == 0.0 else s.min_angle_rad
            theta = min(theta, math.pi - theta)
            e = np.maximum(0.0, alpha - theta)
        err += e
        excess = np.maximum(excess, reach.excess(t))
        excess = np.maximum(excess, 0.05 - rho)
    return err, excess


def _nearest(Q, excess, allowed, lo, hi) -> np.ndarray:
    """(K, 5) the allowed holds of least excess, each at least 15 % of a joint's range
    from those before it in some joint (distinct starts, not one basin K times)."""
    span = hi - lo
    picked: list[int] = []
    for i in np.argsort(np.where(allowed, excess, np.inf)):
        if not allowed[i] or len(picked) == _NEAREST:
            break
        if all(np.abs((Q[i] - Q[j]) / span).max() > 0.15 for j in picked):
            picked.append(int(i))
    return Q[picked].copy().reshape(-1, 5)


def handover_seeds(setup: HandoverSetup, grasp: Grasp, keep: int = 8) -> SeedScan:
    """Starts for the hand-over NLP with one grasp variant (see the module docstring).

    Args:
        setup: the problem.
        grasp: the grasp variant.
        keep: how many holds to map through the working arm's exact IK.
    """
    h = setup.helper
    lo, hi = h.lower, h.upper
    axes = []
    for j, n in enumerate(_GRID):
        span = hi[j] - lo[j]
        axes.append(np.linspace(lo[j] + _EDGE * span, hi[j] - _EDGE * span, n))
    axes.append(np.linspace(lo[4], hi[4], _ROLLS, endpoint=False))
    Q = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 5)
    T_wp = setup.T_world_helper @ h.fk(Q) @ grasp.T_tool_part
    err, excess = _plane_error(setup, T_wp)
    # the held part above the table (the arms' own spheres are the NLP's business)
    low = np.full(len(Q), np.inf)
    for c in setup.part_corners:
        low = np.minimum(low, T_wp[:, 2, :3] @ c + T_wp[:, 2, 3] - setup.table_height)
    above = low >= 0.0
    # every hold the conservative test passes may be in reach; the starts come from those
    # with every target well inside when there are any, else from the edge of reach
    ok = (excess <= 0.0) & above
    inside = ok & (excess <= -_REACH_SLACK * working_reach(setup.working).radius_bound_m)
    if inside.any():
        ok = inside
    in_reach = int(ok.sum())
    closest = float(max(0.0, excess[above].min())) if above.any() else math.inf
    if not in_reach:
        return SeedScan((), len(Q), 0, closest, math.inf, _nearest(Q, excess, above, lo, hi))
    # the best roll of each cell, then the best cells
    cells = np.where(ok, err, np.inf).reshape(-1, _ROLLS)
    best_roll = np.argmin(cells, axis=1)
    cell_err = cells[np.arange(len(cells)), best_roll]
    order = np.argsort(cell_err)[: 4 * keep]
    order = order[np.isfinite(cell_err[order])]
    span = hi - lo
    picked: list[int] = []
    for c in order:
        i = int(c) * _ROLLS + int(best_roll[c])
        if all(np.abs((Q[i] - Q[j]) / span).max() > 0.15 for j in picked):
            picked.append(i)
        if len(picked) == keep:
            break
    best_plane = float(cell_err[order[0]]) if len(order) else math.inf
    seeds = map_holds(setup, grasp, Q[picked], err[picked], T_wp[picked])
    if not seeds:  # the test passed holds the exact IK does not reach
        nearest = _nearest(Q, excess, above, lo, hi)
        return SeedScan((), len(Q), in_reach, 0.0, best_plane, nearest)
    return SeedScan(tuple(seeds), len(Q), in_reach, 0.0, best_plane)


def map_holds(
    setup: HandoverSetup,
    grasp: Grasp,
    Q: np.ndarray,
    plane_error_rad: np.ndarray | None = None,
    Ts_world_part: np.ndarray | None = None,
) -> list[Seed]:
    """Holds mapped through the working arm's exact IK (every branch) into starts.

    Args:
        setup: the problem.
        grasp: the grasp variant.
        Q: (K, 5) helper configurations [rad].
        plane_error_rad: (K,) the scan's plane errors (nan when not scanned).
        Ts_world_part: (K, 4, 4) the part's poses there (computed when not given).

    Returns:
        The starts, least summed exact-IK approach error first; a hold where some target
        has no exact-IK configuration gives none.
    """
    Q = np.asarray(Q, dtype=float).reshape(-1, 5)
    if plane_error_rad is None:
        plane_error_rad = np.full(len(Q), math.nan)
    if Ts_world_part is None:
        Ts_world_part = setup.T_world_helper @ setup.helper.fk(Q) @ grasp.T_tool_part
    M = len(setup.part_points)
    P = np.empty((len(Q) * M, 3))
    sets = []
    for a in range(len(Q)):
        resolved = setup.resolve(Ts_world_part[a])
        for m, ti in enumerate(setup.part_targets):
            t = resolved[ti]
            P[a * M + m] = t.point
            sets.append(t.approach)
    # every branch's best, not only the exact poses: the hold is chosen among branches
    exact = best_approaches(planar_arm(setup.working), P, sets, pose_first=False)
    w = setup.working
    # every branch of every target in one batch of forward kinematics
    cands_of = [
        [np.asarray(ex.q)] + [np.asarray(s) for s in ex.seeds] if ex.q is not None else []
        for ex in exact
    ]
    flat = [q for cands in cands_of for q in cands]
    axes_all = w.fk_position_axis(np.array(flat).reshape(-1, 5))[1] if flat else np.empty((0, 3))
    first = np.cumsum([0] + [len(c) for c in cands_of])
    seeds = []
    for a in range(len(Q)):
        qs, errs = [], []
        for m in range(M):
            k = a * M + m
            if exact[k].q is None:
                break
            # among branches as good as the best (within 1 deg), the most inside the limits
            cands = cands_of[k]
            e = [float(v) for v in sets[k].distance(axes_all[first[k] : first[k + 1]])]
            best = min(e)
            good = [q for q, ee in zip(cands, e, strict=True) if ee <= best + math.radians(1.0)]
            qs.append(max(good, key=lambda q: float(np.min(np.minimum(q - w.lower, w.upper - q)))))
            errs.append(best)
        if len(qs) < M:
            continue
        seeds.append(
            Seed(grasp, Q[a].copy(), np.array(qs), float(plane_error_rad[a]), np.array(errs))
        )
    seeds.sort(key=lambda s: float(s.exact_error_rad.sum()))
    return seeds
