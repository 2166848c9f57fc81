"""Validation by replay: the plan stepped through MuJoCo's kinematics, measured afresh.

Nothing here reads the planner's bookkeeping: the figures come from ``mj_kinematics`` on
the sampled joint angles (and ``substeps`` points on the straight joint-space segment
between every two samples, which is how a position-controlled servo moves between
set-points) and from ``mj_geomDistance`` between the collision pairs of the scene model.
The reference is the goal configuration's own pose (the static optimum): the approach line
runs through its tool point along its tool z.

Clearance is exact below ``clearance_cap`` (default 50 mm): a pair is measured with
``mj_geomDistance`` wherever a cheap lower bound (the arm geom's bounding sphere against the
scene box or cylinder itself, or two bounding spheres) says it could be closer than the
cap; a figure equal to the cap means "at least the cap".

The gripper may touch the workpiece it works on in the contact phases only (the straight
approach, the dwell and the retreat: :data:`~planner.trajectory.assembly.CONTACT_PHASES`).
So a workpiece part's clearance is the closest approach of the gripper to it outside those
phases (the transfer from the start to the pre-grasp configuration, both ends included)
and of the rest of the arm throughout; it counts against ``min_clearance`` like any other.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import weakref
from dataclasses import dataclass, field

import mujoco
import numpy as np

from planner.settings import ReplayStatus
from planner.trajectory.assembly import CONTACT_PHASES, SceneModel
from planner.trajectory.result import Trajectory

__all__ = ["AcceptanceCriteria", "ObjectClearance", "ReplayReport", "replay"]

_CLEARANCE_RESOLUTION = 5e-5
"""Clearances are exact to this [m] (see :func:`_clearances`)."""


@dataclass(frozen=True)
class AcceptanceCriteria:
    """What a trajectory must achieve in the replay (defaults: the project's acceptance).

    Attributes:
        max_lateral_deviation: largest distance from the approach line on the final
            approach [m].
        max_axis_deviation_deg: largest angle between the tool z and the static optimum's
            axis over the last ``near_distance`` of the approach [deg].
        near_distance: the stretch before the grasp the axis criterion covers [m].
        min_clearance: smallest distance from the arm to the scene [m].
        max_speed_ratio: largest joint speed over its limit.
    """

    max_lateral_deviation: float = 0.001
    max_axis_deviation_deg: float = 1.0
    near_distance: float = 0.02
    min_clearance: float = 0.005
    max_speed_ratio: float = 1.0 + 1e-6


@dataclass(frozen=True)
class ObjectClearance:
    """The closest the arm comes to one scene object (or, for self pairs, a robot part).

    For a part of the workpiece being grasped (``workpiece``), the closest approach of the
    gripper outside the contact phases (the approach, the dwell and the retreat, where it
    may touch it) and of the rest of the arm throughout."""

    object: str
    arm_geom: str
    clearance_m: float
    time_s: float
    workpiece: bool = False


@dataclass(frozen=True, eq=False)
class ReplayReport:
    """Figures measured on the replayed trajectory (SI units; degrees where named).

    Attributes:
        points: configurations replayed (samples and the points between them).
        grasp_position: (3,) tool point at the goal configuration, base frame [m].
        approach_axis: (3,) tool z at the goal configuration (the static optimum).
        approach_max_lateral_deviation_m: largest distance of the tool point from the
            approach line during the final approach.
        approach_max_axis_deviation_deg: largest angle between the tool z and the approach
            axis during the final approach.
        approach_near_max_axis_deviation_deg: the same over the last ``near_distance``.
        approach_overshoot_m: how far the tool point goes past the grasp along the axis.
        pre_grasp_error_m: distance of the approach's first tool point from the pre-grasp
            point ``grasp - pre_grasp_distance * axis``.
        retreat_max_lateral_deviation_m: the same on the retreat, or None without one.
        min_clearance_m: smallest arm-to-scene distance (at most ``clearance_cap_m``); for
            the workpiece's parts, the gripper counts outside the contact phases only.
        min_clearance: where it happens, or None for an empty scene.
        clearances: the closest approach to each scene object (:class:`ObjectClearance`).
        min_self_clearance_m: smallest distance between non-adjacent robot links.
        min_self_clearance: where it happens, or None.
        clearance_cap_m: distances at or above this are reported as this.
        max_joint_speed_rad_s: (5,) largest |dq/dt| per joint between samples.
        joint_speed_limit_rad_s: (5,) the limits.
        max_speed_ratio: largest speed over its limit.
        within_joint_limits: every sample inside the joint limits.
        final_position_error_m: tool point at the end of the approach vs the task's point.
        final_axis_error_deg: tool z there vs the task's approach axis.
        final_jaw_error_deg: the jaw line (tool x) there vs the task's jaw line, or None
            where the task leaves the roll free.
        meets_tolerances: all within the task's tolerances (the jaw's the axis' angle).
        failures: the acceptance criteria that are not met, one sentence each.
    """

    points: int
    grasp_position: np.ndarray = field(repr=False)
    approach_axis: np.ndarray = field(repr=False)
    approach_max_lateral_deviation_m: float
    approach_max_axis_deviation_deg: float
    approach_near_max_axis_deviation_deg: float
    approach_overshoot_m: float
    pre_grasp_error_m: float
    retreat_max_lateral_deviation_m: float | None
    min_clearance_m: float
    min_clearance: ObjectClearance | None
    clearances: tuple[ObjectClearance, ...]
    min_self_clearance_m: float
    min_self_clearance: ObjectClearance | None
    clearance_cap_m: float
    max_joint_speed_rad_s: np.ndarray = field(repr=False)
    joint_speed_limit_rad_s: np.ndarray = field(repr=False)
    max_speed_ratio: float
    within_joint_limits: bool
    final_position_error_m: float
    final_axis_error_deg: float
    meets_tolerances: bool
    failures: tuple[str, ...]
    criteria: AcceptanceCriteria = field(repr=False)
    final_jaw_error_deg: float | None = None

    def __post_init__(self) -> None:
        for name in (
            "grasp_position",
            "approach_axis",
            "max_joint_speed_rad_s",
            "joint_speed_limit_rad_s",
        ):
            a = np.array(getattr(self, name), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @property
    def passed(self) -> bool:
        """Every acceptance criterion holds and the final pose meets the tolerances."""
        return not self.failures

    @property
    def status(self) -> ReplayStatus:
        """ "ok"; "outside_tolerance" (a clean trajectory to a final pose that misses the
        task's tolerances, e.g. a static optimum with an unavoidable error); "failed"."""
        if not self.failures:
            return ReplayStatus.OK
        only_pose = all(f.startswith("final pose") for f in self.failures)
        return ReplayStatus.OUTSIDE_TOLERANCE if only_pose else ReplayStatus.FAILED

    def to_dict(self) -> dict:
        """JSON-ready figures (lists for vectors; degrees and millimetres named)."""
        d = {
            "status": self.status,
            "points": self.points,
            "grasp_position_m": self.grasp_position.tolist(),
            "approach_axis": self.approach_axis.tolist(),
            "approach_max_lateral_deviation_mm": self.approach_max_lateral_deviation_m * 1e3,
            "approach_max_axis_deviation_deg": self.approach_max_axis_deviation_deg,
            "approach_near_max_axis_deviation_deg": self.approach_near_max_axis_deviation_deg,
            "approach_near_distance_m": self.criteria.near_distance,
            "approach_overshoot_mm": self.approach_overshoot_m * 1e3,
            "pre_grasp_error_mm": self.pre_grasp_error_m * 1e3,
            "retreat_max_lateral_deviation_mm": None
            if self.retreat_max_lateral_deviation_m is None
            else self.retreat_max_lateral_deviation_m * 1e3,
            "min_clearance_mm": self.min_clearance_m * 1e3,
            "min_clearance": _clearance_dict(self.min_clearance),
            "clearances": [_clearance_dict(c) for c in self.clearances],
            "min_self_clearance_mm": self.min_self_clearance_m * 1e3,
            "min_self_clearance": _clearance_dict(self.min_self_clearance),
            "clearance_cap_mm": self.clearance_cap_m * 1e3,
            "max_joint_speed_rad_s": self.max_joint_speed_rad_s.tolist(),
            "joint_speed_limit_rad_s": self.joint_speed_limit_rad_s.tolist(),
            "max_speed_ratio": self.max_speed_ratio,
            "within_joint_limits": self.within_joint_limits,
            "final_position_error_mm": self.final_position_error_m * 1e3,
            "final_axis_error_deg": self.final_axis_error_deg,
            "final_jaw_error_deg": self.final_jaw_error_deg,
            "meets_tolerances": self.meets_tolerances,
            "failures": list(self.failures),
        }
        return d


def _clearance_dict(c: ObjectClearance | None) -> dict | None:
    """JSON-ready, in the units every --json uses (mm, ms)."""
    if c is None:
        return None
    return {
        "object": c.object,
        "arm_geom": c.arm_geom,
        "clearance_mm": 1000.0 * c.clearance_m,
        "time_ms": 1000.0 * c.time_s,
        "workpiece": c.workpiece,
    }


def _angles(Z: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Angles [rad] between the rows of Z (M, 3) and the unit vector a."""
    cross = np.linalg.norm(np.cross(Z, a), axis=1)
    return np.arctan2(cross, Z @ a)


def _interpolate(q: np.ndarray, substeps: int) -> tuple[np.ndarray, np.ndarray]:
    """Samples and ``substeps`` evenly spaced points between each two: (M, 5) and the
    fractional sample index (M,) of each point."""
    if substeps <= 0 or len(q) < 2:
        return q.copy(), np.arange(len(q), dtype=float)
    fr = np.arange(substeps + 1) / (substeps + 1)
    idx = (np.arange(len(q) - 1)[:, None] + fr[None, :]).reshape(-1)
    idx = np.append(idx, len(q) - 1)
    lo = np.floor(idx).astype(int)
    hi = np.minimum(lo + 1, len(q) - 1)
    w = (idx - lo)[:, None]
    return (1 - w) * q[lo] + w * q[hi], idx


def _static_distance_to(model: mujoco.MjModel, g: int, centres: np.ndarray) -> np.ndarray:
    """Distance (...,) from points (..., 3) to a static box or cylinder geom (else to its
    bounding sphere), 0 inside."""
    c = model.geom_pos[g]
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, model.geom_quat[g])
    shape = centres.shape[:-1]
    local = np.abs((centres.reshape(-1, 3) - c) @ R.reshape(3, 3))
    size = model.geom_size[g]
    gtype = model.geom_type[g]
    if gtype == mujoco.mjtGeom.mjGEOM_BOX:
        gap = np.maximum(local - size, 0.0)
    elif gtype == mujoco.mjtGeom.mjGEOM_CYLINDER:
        gap = np.empty((len(local), 2))
        gap[:, 0] = np.maximum(np.sqrt(local[:, 0] ** 2 + local[:, 1] ** 2) - size[0], 0.0)
        gap[:, 1] = np.maximum(local[:, 2] - size[1], 0.0)
    else:
        d = np.sqrt(np.einsum("ij,ij->i", local, local)) - model.geom_rbound[g]
        return np.maximum(d, 0.0).reshape(shape)
    return np.sqrt(np.einsum("ij,ij->i", gap, gap)).reshape(shape)


def _clearances(
    sm: SceneModel,
    Q: np.ndarray,
    is_sample: np.ndarray,
    xpos: np.ndarray,
    motion: np.ndarray,
    times: np.ndarray,
    pairs: tuple[tuple[int, int], ...],
    scene: bool,
    cap: float,
    data: mujoco.MjData,
) -> tuple[float, ObjectClearance | None, tuple[ObjectClearance, ...]]:
    """Smallest distance over the replay points, exact to ``_CLEARANCE_RESOLUTION`` below
    ``cap``: for scene pairs per scene object (and so overall), for self pairs overall
    (the per-object tuple is then empty).

    Every point and pair has a lower bound ``L``: first the cheap one (the arm geom's
    bounding sphere against the scene solid, or two bounding spheres), and where the pair
    was measured with ``mj_geomDistance``, the distance. Points are taken coarse to fine
    (every fourth sample, then every sample, then every point). A point new on a level is
    at least ``L(k') - |C(k) - C(k')|`` away for its neighbours k' on the coarser level,
    C the cumulative bound on how far the pair's geoms move along the replay; it is
    measured only when its bound is below the cap and below the best distance measured so
    far for the pair's object less the resolution. The best only goes down, so whatever is
    left unmeasured is at least the final best less the resolution.
    """
    model = sm.model
    if not pairs:
        return cap, None, ()
    rb = model.geom_rbound
    arm = set(sm.arm_geoms)
    M, n = len(Q), len(pairs)
    A = np.array([a for a, _ in pairs], dtype=int)
    B = np.array([b for _, b in pairs], dtype=int)
    cum = np.concatenate([np.zeros((1, motion.shape[1])), np.cumsum(motion, axis=0)])
    if scene:  # a: arm geom (moving), b: a static scene solid
        lower = np.empty((M, n))
        for b in np.unique(B).tolist():
            cols = np.flatnonzero(B == b)
            lower[:, cols] = _static_distance_to(model, b, xpos[:, A[cols]]) - rb[A[cols]]
        C = cum[:, A]
    else:
        lower = np.linalg.norm(xpos[:, A] - xpos[:, B], axis=2) - rb[A] - rb[B]
        C = cum[:, A] + cum[:, B]
    # Groups whose minimum must be exact: one per scene object, one for all self pairs.
    labels = [sm.geom_label(b) for b in B.tolist()] if scene else [""] * n
    names = sorted(set(labels))
    group = np.array([names.index(x) for x in labels], dtype=int)

    dist = np.full((M, n), cap)  # measured distances (capped); cap where not measured
    measured = np.zeros((M, n), dtype=bool)
    L = lower.copy()
    fromto = np.empty(6)
    adr = list(sm.qpos_adr)

    def measure(rows: np.ndarray, cols: np.ndarray) -> None:
        qpos, last = data.qpos, -1
        kinematics, distance = mujoco.mj_kinematics, mujoco.mj_geomDistance
        out = np.empty(len(rows))
        for i, (k, j) in enumerate(zip(rows.tolist(), cols.tolist(), strict=True)):
            if k != last:
                qpos[adr] = Q[k]
                kinematics(model, data)
                last = k
            a, b = pairs[j]
            out[i] = distance(model, data, a, b, cap, fromto)
        dist[rows, cols] = out
        measured[rows, cols] = True
        L[rows, cols] = dist[rows, cols]

    below_cap = lower < cap
    samples = np.flatnonzero(is_sample)
    stride = max(1, int(samples[1] - samples[0])) if len(samples) > 1 else 1
    grid = None
    for step in (4 * stride, stride, 1):
        on = np.arange(0, M, step)
        if on[-1] != M - 1:
            on = np.append(on, M - 1)
        if grid is None:
            rows, cols = np.nonzero(below_cap[on])
            measure(on[rows], cols)
            grid = on
            continue
        new = np.setdiff1d(on, grid, assume_unique=True)
        if not len(new):
            continue
        i = np.searchsorted(grid, new)  # grid[i - 1] < k < grid[i]
        k0, k1 = grid[i - 1], grid[i]
        bound = np.maximum(
            L[new],
            np.maximum(L[k0] - (C[new] - C[k0]), L[k1] - (C[k1] - C[new])),
        )
        L[new] = bound
        col_best = np.where(measured, dist, cap).min(axis=0)
        best = np.full(len(names), cap)
        np.minimum.at(best, group, col_best)
        rows, cols = np.nonzero(below_cap[new] & (bound < best[group] - _CLEARANCE_RESOLUTION))
        measure(new[rows], cols)
        grid = on
    dist = np.minimum(dist, cap)

    col_min, col_arg = dist.min(axis=0), dist.argmin(axis=0)
    per_object: dict[str, ObjectClearance] = {}
    for j, (a, b) in enumerate(pairs):
        if not scene and (
            a not in arm or (b in arm and model.geom_bodyid[b] > model.geom_bodyid[a])
        ):
            a, b = b, a
        obj, arm_geom = sm.geom_label(b), sm.geom_label(a)
        key = obj if scene else ""
        d = float(col_min[j])
        if key not in per_object or d < per_object[key].clearance_m:
            per_object[key] = ObjectClearance(obj, arm_geom, d, float(times[col_arg[j]]))
    overall = min(per_object.values(), key=lambda c: c.clearance_m)
    if not scene:
        return overall.clearance_m, overall, ()
    ordered = tuple(sorted(per_object.values(), key=lambda c: c.clearance_m))
    return overall.clearance_m, overall, ordered


def _merge(clearances: tuple[ObjectClearance, ...]) -> tuple[ObjectClearance, ...]:
    """The smallest figure per object, the closest object first."""
    best: dict[str, ObjectClearance] = {}
    for c in clearances:
        if c.object not in best or c.clearance_m < best[c.object].clearance_m:
            best[c.object] = c
    return tuple(sorted(best.values(), key=lambda c: c.clearance_m))


def _geom_motion(xpos: np.ndarray, xmat: np.ndarray, rbound: np.ndarray) -> np.ndarray:
    """(M - 1, ngeom) bound on how far any point of each geom moves between two replay
    points: |dc| + theta * rbound, theta the geom's rotation angle between them [m]."""
    dc = np.linalg.norm(np.diff(xpos, axis=0), axis=2)
    tr = np.einsum("kgi,kgi->kg", xmat[:-1], xmat[1:])
    theta = np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))
    return dc + theta * rbound[None, :]


def replay(
    sm: SceneModel,
    traj: Trajectory,
    *,
    substeps: int = 3,
    clearance_cap: float = 0.05,
    criteria: AcceptanceCriteria | None = None,
) -> ReplayReport:
    """Replay a trajectory in MuJoCo and measure it.

    Args:
        sm: the scene model the trajectory was planned in (or another scene to check it in).
        traj: the trajectory.
        substeps: points replayed on the straight joint-space segment between two samples.
        clearance_cap: distances at or above this [m] are reported as this.
        criteria: the acceptance thresholds (the project's defaults when None).

    Returns:
        A frozen :class:`ReplayReport`.
    """
    criteria = AcceptanceCriteria() if criteria is None else criteria
    data = _take_data(sm)
    try:
        return _replay(sm, traj, data, substeps, clearance_cap, criteria)
    finally:
        give_back(sm, data)


_DATA_CACHE: weakref.WeakKeyDictionary[SceneModel, list[mujoco.MjData]] = (
    weakref.WeakKeyDictionary()
)
_DATA_LOCK = threading.Lock()


def _take_data(sm: SceneModel) -> mujoco.MjData:
    """A free MjData of the scene model from an earlier replay (a new one costs ~0.5 ms);
    every field the replay reads is recomputed from qpos."""
    with _DATA_LOCK:
        free = _DATA_CACHE.get(sm)
        if free:
            return free.pop()
    return mujoco.MjData(sm.model)


def give_back(sm: SceneModel, data: mujoco.MjData) -> None:
    with _DATA_LOCK:
        free = _DATA_CACHE.setdefault(sm, [])
        if len(free) < 2:
            free.append(data)


def _replay(
    sm: SceneModel,
    traj: Trajectory,
    data: mujoco.MjData,
    substeps: int,
    clearance_cap: float,
    criteria: AcceptanceCriteria,
) -> ReplayReport:
    model = sm.model
    adr = list(sm.qpos_adr)
    task = traj.task

    Q, frac = _interpolate(np.asarray(traj.q), int(substeps))
    times = frac * traj.dt
    M = len(Q)
    P = np.empty((M, 3))
    Z = np.empty((M, 3))
    xpos = np.empty((M, model.ngeom, 3))
    xmat = np.empty((M, model.ngeom, 9))
    tool_site = sm.tool_frame_type == "site"
    tool_id = model.site(sm.tool_frame).id if tool_site else model.body(sm.tool_frame).id
    R_tool = np.empty((M, 9))
    QP = np.tile(model.qpos0, (M, 1))
    QP[:, adr] = Q
    # The bindings build a new array view on every attribute access: take them once.
    qpos, gpos, gmat = data.qpos, data.geom_xpos, data.geom_xmat
    tpos, tmat = (data.site_xpos, data.site_xmat) if tool_site else (data.xpos, data.xmat)
    kinematics = mujoco.mj_kinematics
    for k in range(M):
        qpos[:] = QP[k]
        kinematics(model, data)
        P[k] = tpos[tool_id]
        R_tool[k] = tmat[tool_id]
        xpos[k] = gpos
        xmat[k] = gmat
    # World to base frame, in one batch.
    R_bw = sm.T_world_base[:3, :3].T
    P = (P - sm.T_world_base[:3, 3]) @ R_bw.T
    Z = R_tool.reshape(M, 3, 3)[:, :, 2] @ R_bw.T

    data.qpos[adr] = traj.q_goal
    mujoco.mj_kinematics(model, data)
    T_goal = sm.tool_pose(data)
    p_g, a_g = T_goal[:3, 3].copy(), T_goal[:3, 2].copy()

    def phase_mask(name: str) -> np.ndarray | None:
        for ph in traj.phases:
            if ph.name == name:
                return (frac >= ph.start - 1e-9) & (frac <= ph.stop + 1e-9)
        return None

    app = phase_mask("approach")
    assert app is not None
    rel = P[app] - p_g
    along = rel @ a_g
    lateral = np.linalg.norm(rel - along[:, None] * a_g, axis=1)
    axis_dev = np.degrees(_angles(Z[app], a_g))
    near = along >= -criteria.near_distance - 1e-12
    app_start = traj.phase("approach").start
    pre_grasp = p_g - task.pre_grasp_distance * a_g
    pre_err = float(np.linalg.norm(P[np.argmax(frac >= app_start - 1e-9)] - pre_grasp))

    ret = phase_mask("retreat")
    retreat_lat = None
    if ret is not None:
        rr = P[ret] - p_g
        ra = rr @ a_g
        retreat_lat = float(np.max(np.linalg.norm(rr - ra[:, None] * a_g, axis=1)))

    motion = _geom_motion(xpos, xmat, model.geom_rbound)
    is_sample = np.abs(frac - np.round(frac)) < 1e-9
    _, _, per_object = _clearances(
        sm, Q, is_sample, xpos, motion, times, sm.scene_pairs, True, clearance_cap, data
    )
    # The gripper against its workpiece: on the points of the phases where it may not
    # touch it (the transfer, its ends included).
    counted = np.zeros(M, dtype=bool)
    for ph in traj.phases:
        if ph.name not in CONTACT_PHASES:
            counted |= (frac >= ph.start - 1e-9) & (frac <= ph.stop + 1e-9)
    if sm.contact_pairs and counted.any():
        cum = np.concatenate([np.zeros((1, motion.shape[1])), np.cumsum(motion, axis=0)])
        _, _, contact = _clearances(
            sm,
            Q[counted],
            is_sample[counted],
            xpos[counted],
            np.diff(cum[counted], axis=0),  # how far the geoms move between kept points
            times[counted],
            sm.contact_pairs,
            True,
            clearance_cap,
            data,
        )
        per_object = _merge(per_object + contact)
    per_object = tuple(
        dataclasses.replace(c, workpiece=True) if sm.is_workpiece(c.object) else c
        for c in per_object
    )
    scene_where = per_object[0] if per_object else None
    scene_min = scene_where.clearance_m if scene_where is not None else clearance_cap
    self_min, self_where, _ = _clearances(
        sm, Q, is_sample, xpos, motion, times, sm.self_pairs, False, clearance_cap, data
    )

    q = np.asarray(traj.q)
    if len(q) > 1:
        speed = np.max(np.abs(np.diff(q, axis=0)), axis=0) / traj.dt
    else:
        speed = np.zeros(5)
    limit = np.asarray(traj.speed_limit)
    ratio = float(np.max(speed / limit))
    inside = bool(np.all((q >= sm.lower - 1e-9) & (q <= sm.upper + 1e-9)))

    i_end = traj.phase("approach").stop
    data.qpos[adr] = q[i_end]
    mujoco.mj_kinematics(model, data)
    T_end = sm.tool_pose(data)
    pos_err = float(np.linalg.norm(T_end[:3, 3] - task.position))
    ax_err = math.degrees(float(_angles(T_end[None, :3, 2], task.approach)[0]))
    meets = pos_err <= task.position_tolerance and ax_err <= task.axis_tolerance_deg
    jaw_err = None
    if task.jaw is not None:  # a line: the angle to it either way round
        x = T_end[:3, 0]
        jaw_err = math.degrees(
            math.atan2(float(np.linalg.norm(np.cross(x, task.jaw))), abs(float(x @ task.jaw)))
        )
        meets = meets and jaw_err <= task.axis_tolerance_deg

    max_lat = float(np.max(lateral))
    near_axis = float(np.max(axis_dev[near])) if np.any(near) else 0.0
    failures = []
    if max_lat > criteria.max_lateral_deviation:
        failures.append(
            f"approach leaves the line by {max_lat * 1e3:.3f} mm "
            f"(allowed {criteria.max_lateral_deviation * 1e3:.3f} mm)"
        )
    if near_axis > criteria.max_axis_deviation_deg:
        failures.append(
            f"approach axis {near_axis:.3f} deg off over the last "
            f"{criteria.near_distance * 100:.1f} cm (allowed {criteria.max_axis_deviation_deg} deg)"
        )
    if scene_min < criteria.min_clearance:
        assert scene_where is not None
        part = (
            ", a part of the workpiece, which the gripper may touch only on the approach, "
            "the dwell and the retreat,"
            if scene_where.workpiece
            else ""
        )
        failures.append(
            f"clearance {scene_min * 1e3:.2f} mm between {scene_where.arm_geom} and "
            f"{scene_where.object!r}{part} at t = {scene_where.time_s:.2f} s "
            f"(needs {criteria.min_clearance * 1e3:.1f} mm)"
        )
    if self_min < 0.0:
        assert self_where is not None
        failures.append(
            f"self-collision between {self_where.arm_geom} and {self_where.object} at "
            f"t = {self_where.time_s:.2f} s"
        )
    if ratio > criteria.max_speed_ratio:
        j = int(np.argmax(speed / limit))
        failures.append(
            f"{traj.joint_names[j]} moves at {speed[j]:.3f} rad/s, above its limit "
            f"{limit[j]:.3f} rad/s"
        )
    if not inside:
        failures.append("a sample lies outside the joint limits")
    if not meets:
        jaw_text = "" if jaw_err is None else f", jaw line {jaw_err:.3f} deg"
        failures.append(
            f"final pose misses the task: {pos_err * 1e3:.3f} mm and {ax_err:.3f} deg"
            f"{jaw_text} (tolerances {task.position_tolerance * 1e3:.3f} mm, "
            f"{task.axis_tolerance_deg} deg)"
        )

    return ReplayReport(
        points=M,
        grasp_position=p_g,
        approach_axis=a_g,
        approach_max_lateral_deviation_m=max_lat,
        approach_max_axis_deviation_deg=float(np.max(axis_dev)),
        approach_near_max_axis_deviation_deg=near_axis,
        approach_overshoot_m=max(0.0, float(np.max(along))),
        pre_grasp_error_m=pre_err,
        retreat_max_lateral_deviation_m=retreat_lat,
        min_clearance_m=scene_min,
        min_clearance=scene_where,
        clearances=per_object,
        min_self_clearance_m=self_min,
        min_self_clearance=self_where,
        clearance_cap_m=float(clearance_cap),
        max_joint_speed_rad_s=speed,
        joint_speed_limit_rad_s=limit,
        max_speed_ratio=ratio,
        within_joint_limits=inside,
        final_position_error_m=pos_err,
        final_axis_error_deg=ax_err,
        meets_tolerances=meets,
        failures=tuple(failures),
        criteria=criteria,
        final_jaw_error_deg=jaw_err,
    )
