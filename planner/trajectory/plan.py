"""Trajectory generation with mink: start -> pre-grasp -> straight approach -> (retreat).

One mink step is one sample of the plan (``dt = 1 / rate_hz``) on the straight lines, one
per two samples on the joint-space transfer (the QP's time step then spans both, and the
sample between is the midpoint of the straight joint-space segment the step integrates
along, checked like the others): each step solves mink's differential-IK QP

    min_dq  sum_i |W_i (J_i dq + e_i)|^2 + damping |dq|^2
    s.t.    ConfigurationLimit, VelocityLimit (|dq_j| <= v_j dt),
            CollisionAvoidanceLimit (arm vs scene, arm vs itself)

and integrates ``dq``. The velocity limit is therefore exact for the sampled plan. mink's
collision bound is ``gain * (d - d_min) / dt`` on a displacement, so its gain is scaled by
``dt`` (half the remaining gap per step), and every step's result is checked against the
hard clearance (a linearised bound can cut into a box corner): a step that cuts in is
retaken with half the reach, or refused.

Phases:

1. Goal. The final configuration ``q_goal`` is the caller's (exact IK gives it) or, when
   none is given, mink's own static solution (several seeds, the weighted cost
   ``1000 |p - p*|^2 + |a - a*|^2``). It must be clear of the scene.
2. Approach, planned backwards: from ``q_goal`` the tool target moves out along the
   achieved approach axis ``a_g`` (the tool z at ``q_goal``, the static optimum) by the
   pre-grasp distance, on a minimum-jerk time law; the reversed samples are the approach,
   so the plan ends exactly at ``q_goal`` and the pre-grasp configuration is on the same
   IK branch. The tool task is a FrameTask with full position cost and an orientation
   target that is the current orientation turned by the smallest rotation taking the tool z
   onto ``a_g``: its error has no component about the tool z, and with the roll weight at
   zero the jaw's roll is left free (a PostureTask towards ``q_goal`` settles it). When the
   task holds the roll, the target is ``q_goal``'s full orientation instead. (mink 1.3's
   AxisAlignTask is the same rank-two task; the FrameTask form works with older mink too.)
3. Transfer: from the start configuration to the pre-grasp configuration along a
   minimum-jerk joint-space reference whose peak speed is 90 % of the limit, tracked by a
   PostureTask under the same limits (one mink step per two samples), so obstacles
   deflect it; then it settles on the pre-grasp configuration (one step per sample).
4. Optional dwell at the grasp (where the gripper closes) and straight retreat (the
   approach's tracking, outward).

When the goal configuration fails (an obstacle, a line out of reach), the other
configurations with the same tool pose are tried (another roll about a roll-free axis,
another elbow) before the first failure is raised.

Failures raise: :class:`ObstacleError` (an obstacle at the goal or in the way, named),
:class:`UnreachablePoseError` (the pre-grasp or the grasp out of reach),
:class:`NoProgressError` (mink stalls for another reason).
"""

from __future__ import annotations

import math
import threading
import time
import weakref
from dataclasses import dataclass, field

import mink
import mujoco
import numpy as np

from planner.errors import InputError, JointLimitError
from planner.trajectory.assembly import SceneModel
from planner.trajectory.errors import NoProgressError, ObstacleError, UnreachablePoseError
from planner.trajectory.speed import PLANNING_SPEED_FRACTION, joint_speed_limits
from planner.trajectory.task import GraspTask

__all__ = ["PlannerSettings", "Phase", "PlanStats", "Trajectory", "plan_trajectory", "build_limits"]

# Task weights: mink's cost multiplies the error, so these square into the weighted-IK
# objective 1000 |p - p*|^2 [m] + |a - a*|^2 that the rest of the planner uses.
_POSITION_COST = math.sqrt(1000.0)
_AXIS_COST = 1.0
_POSTURE_COST = 1e-3
_TRANSFER_POSTURE_COST = 1.0
_DAMPING = 1e-9
_COLLISION_DAMPING = 0.5  # share of the gap to the clearance a step may close

_TRACK_LATERAL_TOL = 5e-4  # the planner's own line-tracking check [m] (acceptance: 1 mm)
_TRACK_ALONG_TOL = 1e-3  # lag or lead along the line [m]
_TRACK_AXIS_TOL = math.radians(0.5)
_MIN_TRANSFER_S = 0.5
_TRANSFER_REFERENCE_SPEED = 0.9  # share of the joint speed limit the reference may use
_MAX_RETIMES = 3
_TRANSFER_SPAN = 2  # samples per mink step on the transfer (free space: joint-space tracking)


MAX_RATE_HZ = 1000.0
"""Highest plan rate [Hz]."""
MAX_PHASE_S = 60.0
"""Longest straight approach (or dwell) [s]: 20 mm in a minute is already a crawl."""


@dataclass(frozen=True)
class PlannerSettings:
    """How a trajectory is planned.

    Attributes:
        rate_hz: samples per second of the plan; one mink step per sample (two on the transfer).
        speed_fraction: share of the servos' no-load speed used as the joint speed limit
            (see :mod:`planner.trajectory.speed`).
        max_joint_speed: an explicit joint speed limit [rad/s] instead of the fraction.
        approach_speed: peak tool speed on the approach and retreat lines [m/s]; the
            minimum-jerk law reaches it half way (duration = 1.875 * distance / speed).
        approach_duration: duration of the approach [s], instead of ``approach_speed``.
        dwell: time held still at the grasp, before any retreat [s] (rounded up to whole
            samples); a grasp's gripper closes in it.
        clearance: smallest distance the arm keeps from the scene [m].
        collision_margin: extra distance mink keeps on top of ``clearance`` [m], for the
            motion between two samples.
        self_clearance: smallest distance between non-adjacent arm links [m].
        detection_distance: distance below which a geom pair enters the QP [m].
        collision_avoidance: False plans without CollisionAvoidanceLimit (benchmarks).
        solver: qpsolvers backend for mink's QP.
        max_settle_steps: steps allowed after the transfer reference ends.
    """

    rate_hz: float = 30.0
    speed_fraction: float = PLANNING_SPEED_FRACTION
    max_joint_speed: float | None = None
    approach_speed: float = 0.05
    approach_duration: float | None = None
    dwell: float = 0.0
    clearance: float = 0.005
    collision_margin: float = 0.002
    self_clearance: float = 0.001
    detection_distance: float = 0.04
    collision_avoidance: bool = True
    solver: str = "daqp"
    max_settle_steps: int = 150

    def __post_init__(self) -> None:
        for name in ("rate_hz", "approach_speed", "detection_distance"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise InputError(f"planner setting {name} must be > 0, got {v!r}")
        for name in ("dwell", "clearance", "collision_margin", "self_clearance"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise InputError(f"planner setting {name} must be >= 0, got {v!r}")
        if self.approach_duration is not None and not (
            math.isfinite(self.approach_duration) and self.approach_duration > 0
        ):
            raise InputError(f"approach duration must be > 0 s, got {self.approach_duration!r}")
        # one mink step per sample: the bounds keep a plan to minutes of work, not days
        for name, v, most in (
            ("rate_hz", self.rate_hz, MAX_RATE_HZ),
            ("approach_duration", self.approach_duration, MAX_PHASE_S),
            ("dwell", self.dwell, MAX_PHASE_S),
        ):
            if v is not None and v > most:
                raise InputError(f"planner setting {name} must be at most {most:g}, got {v!r}")
        if self.detection_distance <= self.clearance + self.collision_margin:
            raise InputError(
                "collision detection distance must exceed clearance + margin, got "
                f"{self.detection_distance} <= {self.clearance + self.collision_margin}"
            )
        if self.solver not in mink_solvers():
            raise InputError(
                f"unknown QP solver {self.solver!r}; installed: {', '.join(mink_solvers())}"
            )


def mink_solvers() -> tuple[str, ...]:
    import qpsolvers

    return tuple(qpsolvers.available_solvers)


@dataclass(frozen=True)
class Phase:
    """A stretch of the plan: samples ``start`` to ``stop`` inclusive (neighbouring phases
    share their boundary sample)."""

    name: str
    start: int
    stop: int


@dataclass(frozen=True)
class PlanStats:
    """Bookkeeping of the planner (what it did, not what the plan achieves).

    Attributes:
        mink_steps: QP steps taken, goal search included.
        goal_source: "given" or "mink".
        approach_duration: duration of the approach after any retiming [s].
        retimes: how often the approach was slowed down because a joint hit its speed limit.
        wall_time: planning time [s].
    """

    mink_steps: int
    goal_source: str
    approach_duration: float
    retimes: int
    wall_time: float


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A planned joint trajectory, uniformly sampled.

    Attributes:
        robot: robot name.
        joint_names: the chain joints (model names), LeRobot motor order.
        dt: sample period [s].
        t: (N,) sample times [s], ``t[i] = i * dt``.
        q: (N, 5) joint angles [rad].
        phases: transfer, approach, then dwell and retreat when planned.
        task: the grasp task.
        q_start, q_pre, q_goal: (5,) start, pre-grasp and goal configurations [rad].
        speed_limit: (5,) joint speed limits the plan respects [rad/s].
        settings: the planner settings used.
        stats: planner bookkeeping.
    """

    robot: str
    joint_names: tuple[str, ...]
    dt: float
    t: np.ndarray = field(repr=False)
    q: np.ndarray = field(repr=False)
    phases: tuple[Phase, ...]
    task: GraspTask = field(repr=False)
    q_start: np.ndarray = field(repr=False)
    q_pre: np.ndarray = field(repr=False)
    q_goal: np.ndarray = field(repr=False)
    speed_limit: np.ndarray = field(repr=False)
    settings: PlannerSettings = field(repr=False)
    stats: PlanStats

    def __post_init__(self) -> None:
        for name in ("t", "q", "q_start", "q_pre", "q_goal", "speed_limit"):
            a = np.array(getattr(self, name), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def phase(self, name: str) -> Phase:
        for p in self.phases:
            if p.name == name:
                return p
        raise InputError(
            f"no phase {name!r} in this trajectory; phases: {', '.join(p.name for p in self.phases)}"
        )

    def phase_names(self) -> np.ndarray:
        """(N,) the phase of each sample (a boundary sample belongs to the later phase)."""
        out = np.empty(len(self.t), dtype=object)
        for p in self.phases:
            out[p.start : p.stop + 1] = p.name
        return out


def _collision_gain(dt: float) -> float:
    """mink's CollisionAvoidanceLimit bounds the QP's displacement dq by
    ``gain * (d - d_min) / dt`` (a velocity-damper bound on a displacement), so its own
    gain must be scaled by dt for the approach per step to be ``_COLLISION_DAMPING`` of the
    remaining gap whatever the step length."""
    return _COLLISION_DAMPING * dt


def build_limits(
    sm: SceneModel, settings: PlannerSettings, speed_limit: np.ndarray
) -> dict[str, mink.Limit]:
    """The mink limits of a plan at ``dt = 1 / settings.rate_hz``, by name:
    ``configuration``, ``velocity`` and, with collision avoidance on, ``scene_collision``
    and ``self_collision``."""
    model = sm.model
    limits: dict[str, mink.Limit] = {
        "configuration": mink.ConfigurationLimit(model, gain=0.95),
        "velocity": mink.VelocityLimit(
            model, {n: float(v) for n, v in zip(sm.joint_names, speed_limit, strict=True)}
        ),
    }
    if settings.collision_avoidance and sm.scene_pairs:
        limits["scene_collision"] = _CollisionLimit(
            model,
            [([a], [b]) for a, b in sm.scene_pairs],
            gain=_collision_gain(1.0 / settings.rate_hz),
            minimum_distance_from_collisions=settings.clearance + settings.collision_margin,
            collision_detection_distance=settings.detection_distance,
        )
    if settings.collision_avoidance and sm.self_pairs:
        limits["self_collision"] = _CollisionLimit(
            model,
            [([a], [b]) for a, b in sm.self_pairs],
            gain=_collision_gain(1.0 / settings.rate_hz),
            minimum_distance_from_collisions=settings.self_clearance,
            collision_detection_distance=settings.detection_distance,
        )
    return limits


def _min_jerk(s: float) -> float:
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def _segment(q0: np.ndarray, q1: np.ndarray, m: int) -> np.ndarray:
    """(m, 5) the points 1/m, ..., (m - 1)/m of the straight segment q0 -> q1, then q1."""
    if m == 1:
        return q1[None]
    out = q0[None, :] + (np.arange(1, m + 1)[:, None] / m) * (q1 - q0)[None, :]
    out[-1] = q1
    return out


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    # np.cross costs ~10 us on 3-vectors; this is called a few times per mink step.
    return np.array(
        [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    )


def _rotation_onto(z: np.ndarray, a: np.ndarray) -> np.ndarray:
    """The smallest rotation (3, 3) that turns unit z onto unit a (Rodrigues)."""
    axis = _cross(z, a)
    s = math.sqrt(float(axis @ axis))
    c = max(-1.0, min(1.0, float(z @ a)))
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        # Opposite: turn by pi about any axis perpendicular to z.
        helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        axis = _cross(z, helper)
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    k = axis / s
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def _angle(u: np.ndarray, v: np.ndarray) -> float:
    w = _cross(u, v)
    return math.atan2(math.sqrt(float(w @ w)), float(u @ v))


class _PairBounds:
    """Cheap lower bounds (n,) on the distance of every collision pair of a scene model,
    scene pairs first, then self pairs: the arm geom's bounding sphere against the static
    scene solid's own box (a cylinder's bounding box; other shapes are never bounded), or
    two bounding spheres. Memoised on ``data.qpos`` (mink's Configuration keeps the
    kinematics in step with it), so the guard's check after a step and the collision
    limits' broadphase before the next step share one computation."""

    def __init__(self, sm: SceneModel):
        model = sm.model
        rb = model.geom_rbound
        self.n_scene = len(sm.scene_pairs)
        self.arm = np.array([a for a, _ in sm.scene_pairs], dtype=int)
        obj = np.array([b for _, b in sm.scene_pairs], dtype=int)
        self.obj_c = model.geom_pos[obj].reshape(-1, 3).copy()
        R = np.empty((len(obj), 3, 3))
        m = np.empty(9)
        for i, g in enumerate(obj.tolist()):
            mujoco.mju_quat2Mat(m, model.geom_quat[g])
            R[i] = m.reshape(3, 3)
        self.obj_R = R
        gtype = model.geom_type[obj]
        size = model.geom_size[obj].reshape(-1, 3).copy()
        cyl = gtype == mujoco.mjtGeom.mjGEOM_CYLINDER
        size[cyl] = np.column_stack([size[cyl, 0], size[cyl, 0], size[cyl, 1]])
        self.size = size
        unbounded = ~((gtype == mujoco.mjtGeom.mjGEOM_BOX) | cyl)
        self.unbounded = unbounded if unbounded.any() else None  # never pruned
        self.rb_arm = rb[self.arm]
        self.self_a = np.array([a for a, _ in sm.self_pairs], dtype=int)
        self.self_b = np.array([b for _, b in sm.self_pairs], dtype=int)
        self.rb_self = rb[self.self_a] + rb[self.self_b]
        self.index = {
            (min(a, b), max(a, b)): j
            for j, (a, b) in enumerate(tuple(sm.scene_pairs) + tuple(sm.self_pairs))
        }
        self._key: bytes | None = None
        self._value = np.zeros(0)
        self._data: mujoco.MjData | None = None
        self._data_qpos = self._data_xpos = np.zeros(0)

    def __call__(self, data: mujoco.MjData) -> np.ndarray:
        if data is not self._data:  # views taken once per data (each access builds one)
            self._data, self._data_qpos, self._data_xpos = data, data.qpos, data.geom_xpos
        key = self._data_qpos.tobytes()
        if key == self._key:
            return self._value
        xpos = self._data_xpos
        parts = []
        if self.n_scene:
            local = np.einsum("ni,nij->nj", xpos[self.arm] - self.obj_c, self.obj_R)
            gap = np.maximum(np.abs(local) - self.size, 0.0)
            lower = np.sqrt(np.einsum("ij,ij->i", gap, gap)) - self.rb_arm
            if self.unbounded is not None:
                lower[self.unbounded] = -np.inf
            parts.append(lower)
        if len(self.self_a):
            diff = xpos[self.self_a] - xpos[self.self_b]
            parts.append(np.sqrt(np.einsum("ij,ij->i", diff, diff)) - self.rb_self)
        value = np.concatenate(parts) if len(parts) > 1 else parts[0] if parts else np.zeros(0)
        self._key, self._value = key, value
        return value


class _ClearanceGuard:
    """Checks a step's result against the hard floor: no scene pair closer than
    ``clearance``, no self pair overlapping, unless that pair was already that close and
    did not get closer (a start near an obstacle may move away from it).

    mink's collision limit is a linearisation; around box corners and edges its witness
    points jump, and a step can cut into an obstacle while the QP believes it slides along.
    Pairs are measured with ``mj_geomDistance`` only where a cheap lower bound
    (:class:`_PairBounds`) is below the floor."""

    def __init__(self, sm: SceneModel, clearance: float, bounds: _PairBounds):
        self.sm = sm
        self.bounds = bounds
        self.pairs = tuple(sm.scene_pairs) + tuple(sm.self_pairs)
        self.need = np.array(
            [clearance] * len(sm.scene_pairs) + [0.0] * len(sm.self_pairs), dtype=float
        )
        self.prev = np.full(len(self.pairs), np.inf)
        self._fromto = np.empty(6)

    def remember(self, data: mujoco.MjData) -> None:
        """Take the configuration in ``data`` as the reference (a phase's start)."""
        if not self.pairs:
            return
        lower = self.bounds(data)
        self.prev[:] = np.inf
        for j in np.flatnonzero(lower < self.need).tolist():
            a, b = self.pairs[j]
            self.prev[j] = mujoco.mj_geomDistance(self.sm.model, data, a, b, 1.0, self._fromto)

    def check(self, data: mujoco.MjData) -> tuple[int, float] | None:
        """None when the configuration in ``data`` is acceptable, else (pair index,
        distance) of the worst offender; remembers the distances for the next check."""
        if not self.pairs:
            return None
        lower = self.bounds(data)
        cand = np.flatnonzero(lower < self.need).tolist()
        now = np.full(len(self.pairs), np.inf)
        worst = None
        model, fromto, need, prev = self.sm.model, self._fromto, self.need, self.prev
        for j in cand:
            a, b = self.pairs[j]
            d = mujoco.mj_geomDistance(model, data, a, b, 1.0, fromto)
            now[j] = d
            if d < need[j] - 1e-9 and d < prev[j] - 1e-7:
                if worst is None or d - need[j] < worst[1] - need[worst[0]]:
                    worst = (j, float(d))
        if worst is None:
            self.prev = now
        return worst


class _CollisionLimit(mink.CollisionAvoidanceLimit):
    """mink's CollisionAvoidanceLimit with a tighter broadphase when the scene's
    :class:`_PairBounds` are attached: a pair is skipped when its bound (for the scene's
    static boxes and cylinders, the solid itself rather than its bounding sphere, which for
    the table is most of the room) is at or beyond the detection distance, where
    ``mj_geomDistance`` would return the cap and mink adds no row. The constraint is the
    one mink builds without a broadphase; only the distance queries that cannot give a
    row are left out."""

    _bounds: _PairBounds | None = None
    _rows: np.ndarray | None = None

    def attach(self, bounds: _PairBounds) -> None:
        rows = [bounds.index.get((min(a, b), max(a, b))) for a, b in self.geom_id_pairs]
        if any(r is None for r in rows):
            return  # a pair the bounds do not know: keep mink's own broadphase
        self._bounds = bounds
        self._rows = np.array(rows, dtype=int)
        self.broadphase_min_pairs = 0

    _seen: np.ndarray | None = None
    _survivors: np.ndarray = np.zeros(0, dtype=int)

    def _from_bounds(self, data: mujoco.MjData) -> np.ndarray:
        assert self._bounds is not None and self._rows is not None
        lower = self._bounds(data)
        if lower is not self._seen:  # the bounds' memo hands out one array per qpos
            self._seen = lower
            self._survivors = np.flatnonzero(lower[self._rows] < self.collision_detection_distance)
        return self._survivors

    def any_candidate(self, data: mujoco.MjData) -> bool:
        """False when the bounds show every pair beyond the detection distance."""
        if self._bounds is None or not self.broadphase:
            return True
        return len(self._from_bounds(data)) > 0

    def _broadphase_survivors(self, data: mujoco.MjData) -> np.ndarray:
        if self._bounds is None:
            return super()._broadphase_survivors(data)
        return self._from_bounds(data)


class _FixedRows(mink.Limit):
    """A limit whose rows depend on dt only (mink's VelocityLimit): computed once per dt."""

    def __init__(self, inner: mink.Limit):
        self.inner = inner
        self._dt: float | None = None
        self._c: mink.Constraint | None = None

    def compute_qp_inequalities(self, configuration, dt):
        if self._c is None or dt != self._dt:
            self._c = self.inner.compute_qp_inequalities(configuration, dt)
            self._dt = dt
        return self._c


class _ActiveRows(mink.Limit):
    """A CollisionAvoidanceLimit that passes on only its rows for pairs within the
    detection distance: mink returns one row per pair, with ``h = inf`` for the far ones,
    and the QP solver need not see those."""

    def __init__(self, inner: mink.CollisionAvoidanceLimit):
        self.inner = inner

    def compute_qp_inequalities(self, configuration, dt):
        inner = self.inner
        if isinstance(inner, _CollisionLimit) and not inner.any_candidate(configuration.data):
            return mink.Constraint()  # no pair within the detection distance: no rows
        c = inner.compute_qp_inequalities(configuration, dt)
        if c.inactive:
            return c
        keep = np.isfinite(c.h)
        if not keep.any():
            return mink.Constraint()
        return mink.Constraint(G=c.G[keep], h=c.h[keep])


_MINK_CACHE: weakref.WeakKeyDictionary[SceneModel, dict[tuple, list[_Mink]]] = (
    weakref.WeakKeyDictionary()
)
_MINK_CACHE_LOCK = threading.Lock()


def _take_mink(sm: SceneModel, settings: PlannerSettings, speed_limit: np.ndarray) -> _Mink:
    """A :class:`_Mink` for the scene model, the settings and the speed limit: one built
    for an earlier plan (building costs ~2 ms: mink's Configuration, the collision pairs)
    when one is free, else a new one."""
    key = (settings, speed_limit.tobytes())
    with _MINK_CACHE_LOCK:
        free = _MINK_CACHE.setdefault(sm, {}).get(key)
        mk = free.pop() if free else None
    if mk is None:
        return _Mink(sm, settings, speed_limit)
    mk.reset()
    return mk


def _give_back(mk: _Mink) -> None:
    key = (mk.settings, mk.speed_limit.tobytes())
    with _MINK_CACHE_LOCK:
        free = _MINK_CACHE.setdefault(mk.sm, {}).setdefault(key, [])
        if len(free) < 2:
            free.append(mk)


class _Mink:
    """mink's configuration, tasks and limits for one scene model."""

    def __init__(self, sm: SceneModel, settings: PlannerSettings, speed_limit: np.ndarray):
        self.sm = sm
        self.settings = settings
        self.dt = 1.0 / settings.rate_hz
        self.speed_limit = speed_limit
        self.model = sm.model
        self.cfg = mink.Configuration(sm.model)
        self.adr = np.array(sm.qpos_adr)
        kind = (
            mujoco.mjtObj.mjOBJ_SITE if sm.tool_frame_type == "site" else mujoco.mjtObj.mjOBJ_BODY
        )
        tool_id = mujoco.mj_name2id(sm.model, kind, sm.tool_frame)
        self.tool_site = tool_id if sm.tool_frame_type == "site" else -1
        self.tool_body = tool_id
        self.frame = mink.FrameTask(
            sm.tool_frame,
            sm.tool_frame_type,
            position_cost=_POSITION_COST,
            orientation_cost=[_AXIS_COST, _AXIS_COST, 0.0],
        )
        self.posture = mink.PostureTask(sm.model, cost=_POSTURE_COST)
        self.joint_posture = mink.PostureTask(sm.model, cost=_TRANSFER_POSTURE_COST)
        self.limits = build_limits(sm, settings, speed_limit)
        self.bounds = _PairBounds(sm)
        for lim in self.limits.values():
            if isinstance(lim, _CollisionLimit):
                lim.attach(self.bounds)
        self.collision_limits = [
            lim for lim in self.limits.values() if isinstance(lim, mink.CollisionAvoidanceLimit)
        ]
        self.all_limits = [
            _ActiveRows(lim)
            if isinstance(lim, mink.CollisionAvoidanceLimit)
            else _FixedRows(lim)
            if isinstance(lim, mink.VelocityLimit)
            else lim
            for lim in self.limits.values()
        ]
        self.static_limits = [
            lim
            for lim in self.all_limits
            if lim is self.limits["configuration"]
            or (isinstance(lim, _ActiveRows) and lim.inner is self.limits.get("scene_collision"))
        ]
        self.steps = 0
        self.guard = (
            _ClearanceGuard(sm, settings.clearance, self.bounds)
            if settings.collision_avoidance
            else None
        )
        self.blocked: tuple[int, float] | None = None
        self.span_samples = np.zeros((0, 5))  # the samples of the last step
        self.T_base_world = np.linalg.inv(sm.T_world_base)
        # The bindings build a new array view on every attribute access: take them once
        # (cfg.data lives as long as cfg).
        d = self.cfg.data
        self._qpos = d.qpos
        self._tool_pos, self._tool_mat = (
            (d.site_xpos, d.site_xmat) if self.tool_site >= 0 else (d.xpos, d.xmat)
        )
        self._quat = np.empty(4)
        self._quat_now = np.empty(4)
        self._turn = np.empty(4)
        self._wxyz_xyz = np.empty(7)

    # -- state ---------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the last plan (the phases set the configuration and the task targets
        before they step)."""
        self.steps = 0
        self.blocked = None
        self.span_samples = np.zeros((0, 5))
        if self.guard is not None:
            self.guard.prev[:] = np.inf

    def set_q(self, q: np.ndarray) -> None:
        qpos = self.model.qpos0.copy()
        qpos[self.adr] = q
        self.cfg.update(qpos)
        if self.guard is not None:
            self.guard.remember(self.cfg.data)

    def q(self) -> np.ndarray:
        return self._qpos[self.adr]  # a fancy index: a copy

    def qpos_of(self, q: np.ndarray) -> np.ndarray:
        qpos = self.model.qpos0.copy()
        qpos[self.adr] = q
        return qpos

    def tool_world(self) -> tuple[np.ndarray, np.ndarray]:
        """Tool position (3,) and rotation (3, 3) in the world at the current configuration."""
        return self._tool_pos[self.tool_body].copy(), self._tool_mat[self.tool_body].reshape(3, 3)

    # -- one step --------------------------------------------------------------------------
    def step(self, tasks, limits, dt: float, phase: str, span: int = 1) -> np.ndarray:
        """One mink step. In the planned phases the result is checked against the hard
        clearance floor (:class:`_ClearanceGuard`); a step that cuts in is taken again with
        half the time step (half the reach), up to three times, and else not taken
        (``self.blocked`` says which pair stopped it).

        With ``span`` > 1 the step covers that many samples (``dt`` is their total time):
        the samples are the points ``1/span, 2/span, ..., 1`` of the straight joint-space
        segment the step integrates along, each one checked against the floor in turn;
        they are left in ``self.span_samples`` (span, 5)."""
        guard = self.guard if phase != "goal" else None
        qpos0 = self._qpos.copy()
        q_from = self.q()
        prev0 = guard.prev.copy() if guard is not None else None
        self.blocked = None
        h = dt
        samples = q_from[None]
        for attempt in range(4 if guard is not None else 1):
            for lim in self.collision_limits:
                lim.gain = _collision_gain(h)
            try:
                v = mink.solve_ik(
                    self.cfg, tasks, h, self.settings.solver, damping=_DAMPING, limits=limits
                )
            except mink.NoSolutionFound:
                self.raise_blocked(phase, "mink's QP has no solution")
            self.cfg.integrate_inplace(v, h)
            self.steps += 1
            samples = _segment(q_from, self.q(), span)
            if guard is None:
                break
            hit = None
            if span > 1:
                q_end = self._qpos.copy()
                for q in samples[:-1]:
                    self.cfg.update(self.qpos_of(q))
                    hit = guard.check(self.cfg.data)
                    if hit is not None:
                        break
                self.cfg.update(q_end)
            if hit is None:
                hit = guard.check(self.cfg.data)
            if hit is None:
                break
            self.blocked = hit
            assert prev0 is not None
            guard.prev = prev0.copy()
            self.cfg.update(qpos0)
            h /= 2.0
            if attempt == 3:  # refused: the step is not taken
                samples = np.repeat(q_from[None], span, axis=0)
        self.span_samples = samples
        return self.q()

    def set_tool_target(self, p_w: np.ndarray, a_w: np.ndarray, R_full: np.ndarray | None):
        # The FrameTask error is a body twist: its third rotation component is the turn
        # about the tool z. A roll-free target (the current orientation tilted onto a_w)
        # makes that component zero, and its zero weight leaves the roll to the posture.
        quat = self._quat
        if R_full is None:
            _, R = self.tool_world()
            self.frame.cost[5] = 0.0  # the roll weight (mink's cost vector: 3 position, 3 rotation)
            z = R[:, 2]
            c = float(z @ a_w)
            if c > -0.5:
                # The smallest rotation taking z onto a_w is the unit quaternion along
                # (1 + z.a, z x a); composed with the current orientation in quaternions
                # (the matrix form below costs ~25 us a step).
                turn = self._turn
                turn[0] = 1.0 + c
                turn[1:] = _cross(z, a_w)
                mujoco.mju_normalize4(turn)
                mujoco.mju_mat2Quat(self._quat_now, np.ascontiguousarray(R).reshape(-1))
                mujoco.mju_mulQuat(quat, turn, self._quat_now)
            else:
                R_t = _rotation_onto(z, a_w) @ R
                mujoco.mju_mat2Quat(quat, np.ascontiguousarray(R_t).reshape(-1))
        else:
            self.frame.cost[5] = _AXIS_COST
            mujoco.mju_mat2Quat(quat, np.ascontiguousarray(R_full).reshape(-1))
        self._wxyz_xyz[:4] = quat
        self._wxyz_xyz[4:] = p_w
        self.frame.set_target(mink.SE3(wxyz_xyz=self._wxyz_xyz))

    # -- diagnosis ---------------------------------------------------------------------------
    def closest_pair(self, margin: bool = True) -> tuple[float, int, int] | None:
        """(distance beyond what it must keep [m], arm geom, other geom) of the tightest
        collision pair at the current configuration, or None without pairs. ``margin``
        adds the planning margin to the scene clearance."""
        sm, st = self.sm, self.settings
        pairs = tuple(sm.scene_pairs) + tuple(sm.self_pairs)
        if not pairs:
            return None
        d = sm.distances(self.cfg.data, pairs, st.detection_distance)
        n_scene = len(sm.scene_pairs)
        need = np.full(len(pairs), st.self_clearance)
        need[:n_scene] = st.clearance + (st.collision_margin if margin else 0.0)
        i = int(np.argmin(d - need))
        g1, g2 = pairs[i]
        if i >= n_scene:  # a self pair: the arm geom further along the chain is "the arm"
            arm = set(sm.arm_geoms)
            if g1 not in arm or (g2 in arm and sm.model.geom_bodyid[g2] > sm.model.geom_bodyid[g1]):
                g1, g2 = g2, g1
        return float(d[i] - need[i]), g1, g2

    def blocking_obstacle(self, slack: float = 5e-4) -> tuple[str, str, float] | None:
        """(object, arm geom, distance [m]) of a collision constraint that is active, or None."""
        hit = self.closest_pair()
        if hit is None or hit[0] > slack:
            return None
        _, arm, other = hit
        dist = float(self.sm.distances(self.cfg.data, ((arm, other),), 1.0)[0])
        return self.sm.geom_label(other), self.sm.geom_label(arm), dist

    def raise_blocked(self, phase: str, what: str, remaining: float = math.nan) -> None:
        hit = self.blocking_obstacle()
        if hit is not None:
            obj, arm, dist = hit
            who = f"{obj!r}" if obj in self.sm.object_geoms else f"the arm's own {obj}"
            raise ObstacleError(
                f"{phase}: {who} blocks the way: the arm's {arm} stays {dist * 1000:.2f} mm "
                f"from it (clearance {self.clearance_for(obj) * 1000:.1f} mm) and mink cannot "
                f"get past ({what})",
                obstacle=obj,
                arm_geom=arm,
                phase=phase,
                distance_m=dist,
            )
        raise NoProgressError(
            f"{phase}: mink makes no progress ({what}); {remaining:.4f} rad still to go",
            phase=phase,
            remaining_rad=remaining,
        )

    def guard_labels(self, j: int) -> tuple[str, str]:
        """(other, arm geom) labels of the guard's pair j."""
        sm = self.sm
        g1, g2 = self.guard.pairs[j]
        if j >= len(sm.scene_pairs) and (
            g1 not in sm.arm_geoms
            or (g2 in sm.arm_geoms and sm.model.geom_bodyid[g2] > sm.model.geom_bodyid[g1])
        ):
            g1, g2 = g2, g1
        return sm.geom_label(g2), sm.geom_label(g1)

    def clearance_for(self, obj: str) -> float:
        """The clearance a scene object (or, for robot parts, the arm itself) must keep."""
        if obj in self.sm.object_geoms:
            return self.settings.clearance
        return self.settings.self_clearance

    def pair_violation(self) -> tuple[str, str, float] | None:
        """(object, arm geom, distance) of the pair furthest inside its clearance (scene
        pairs: ``clearance``, self pairs: ``self_clearance``) at the current configuration."""
        hit = self.closest_pair(margin=False)
        if hit is None or hit[0] >= 0.0:
            return None
        _, arm, other = hit
        dist = float(self.sm.distances(self.cfg.data, ((arm, other),), 1.0)[0])
        return self.sm.geom_label(other), self.sm.geom_label(arm), dist

    def joints_at_limit(self, tol: float = 2e-3) -> list[str]:
        q = self.q()
        lo, hi = self.sm.lower, self.sm.upper
        return [
            f"{n} at its {'lower' if q[i] - lo[i] < tol else 'upper'} limit "
            f"{math.degrees(lo[i] if q[i] - lo[i] < tol else hi[i]):.1f} deg"
            for i, n in enumerate(self.sm.joint_names)
            if q[i] - lo[i] < tol or hi[i] - q[i] < tol
        ]

    def check_clear(self, q: np.ndarray, phase: str, need: float) -> None:
        """Raise ObstacleError when the arm at q is closer than ``need`` to the scene, or
        when its own non-adjacent links overlap (the start) or come closer than
        ``self_clearance`` (the goal)."""
        sm = self.sm
        self.set_q(q)
        if sm.scene_pairs:
            d = sm.distances(self.cfg.data, sm.scene_pairs, 1.0)
            i = int(np.argmin(d))
            if d[i] < need - 1e-9:
                a, b = sm.scene_pairs[i]
                self._raise_at(
                    phase, f"{sm.geom_label(b)!r}", sm.geom_label(b), a, float(d[i]), need
                )
        if sm.self_pairs:
            need_self = 0.0 if phase == "start" else self.settings.self_clearance
            d = sm.distances(self.cfg.data, sm.self_pairs, 1.0)
            i = int(np.argmin(d))
            if d[i] < need_self - 1e-9:
                g1, g2 = sm.self_pairs[i]
                if g1 not in sm.arm_geoms or (
                    g2 in sm.arm_geoms and sm.model.geom_bodyid[g2] > sm.model.geom_bodyid[g1]
                ):
                    g1, g2 = g2, g1
                other = sm.geom_label(g2)
                self._raise_at(phase, f"the arm's own {other}", other, g1, float(d[i]), need_self)

    def _raise_at(self, phase, who, obj, arm_geom, d, need) -> None:
        arm = self.sm.geom_label(arm_geom)
        how = "overlaps it by" if d < 0 else "is only"
        near = "" if d < 0 else " from it"
        if phase == "start":
            tail = "; start from another configuration"
        elif d >= 0:
            tail = (
                f" (clearance {need * 1000:.1f} mm; if the grasp is meant to come this "
                "close, plan with a smaller clearance)"
            )
        else:
            tail = ""
        raise ObstacleError(
            f"{phase}: {who} is in the way: at the {phase} configuration the arm's {arm} "
            f"{how} {abs(d) * 1000:.1f} mm{near}{tail}",
            obstacle=obj,
            arm_geom=arm,
            phase=phase,
            distance_m=d,
        )


def _check_q(q, robot_lower, robot_upper, names, what: str) -> np.ndarray:
    try:
        arr = np.array(q, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be five joint angles [rad], got {q!r}") from None
    if arr.shape != (5,) or not np.all(np.isfinite(arr)):
        raise InputError(f"{what} must be five finite joint angles [rad], got {q!r}")
    bad = np.where((arr < robot_lower - 1e-9) | (arr > robot_upper + 1e-9))[0]
    if bad.size:
        i = int(bad[0])
        raise JointLimitError(
            f"{what}: {names[i]} = {math.degrees(arr[i]):.2f} deg is outside its limits "
            f"[{math.degrees(robot_lower[i]):.2f}, {math.degrees(robot_upper[i]):.2f}] deg"
        )
    return arr


def _static_solutions(
    mk: _Mink, p_w: np.ndarray, a_w: np.ndarray, R_full: np.ndarray | None, seeds
) -> list[tuple[float, np.ndarray]]:
    """(weighted cost, q) from each seed: Gauss-Newton steps of mink (dt = 1, gain 1)
    under the joint limits and the scene's collision limit, a weak posture task towards the
    seed settling the free roll."""
    out = []
    for seed in seeds:
        mk.set_q(seed)
        mk.posture.set_target(mk.qpos_of(seed))
        prev = math.inf
        cost = math.inf
        for _ in range(60):
            mk.set_tool_target(p_w, a_w, R_full)
            mk.step([mk.frame, mk.posture], mk.static_limits, 1.0, "goal")
            p, R = mk.tool_world()
            cost = 1000.0 * float(np.sum((p - p_w) ** 2)) + float(np.sum((R[:, 2] - a_w) ** 2))
            if R_full is not None:
                cost += float(np.sum((R[:, 0] - R_full[:, 0]) ** 2))
            if prev - cost < 1e-14:
                break
            prev = cost
        out.append((cost, mk.q()))
    return out


def _solve_goal(mk: _Mink, task: GraspTask, seeds: list[np.ndarray]) -> np.ndarray:
    """mink's static solution of the grasp (no exact IK given): the best of the seeds by
    the weighted cost ``1000 |p - p*|^2 + |a - a*|^2``."""
    T_wb = mk.sm.T_world_base
    p_w = T_wb[:3, :3] @ task.position + T_wb[:3, 3]
    a_w = T_wb[:3, :3] @ task.approach
    _, best = min(_static_solutions(mk, p_w, a_w, None, seeds), key=lambda s: s[0])
    mk.set_q(best)
    p, R = mk.tool_world()
    err = float(np.linalg.norm(p - p_w))
    if err > task.position_tolerance:
        limits = mk.joints_at_limit()
        why = f" ({'; '.join(limits)})" if limits else ""
        raise UnreachablePoseError(
            f"goal: the grasp point ({', '.join(f'{v:.3f}' for v in task.position)}) m is out "
            f"of reach: the closest mink gets is {err * 1000:.1f} mm away with the axis "
            f"{math.degrees(_angle(R[:, 2], a_w)):.1f} deg off{why}",
            phase="goal",
            position_error_m=err,
            axis_error_deg=math.degrees(_angle(R[:, 2], a_w)),
        )
    return best


_SAME_POSE_POSITION_M = 1e-5
_SAME_POSE_AXIS_RAD = 1e-3
_DISTINCT_Q_RAD = 0.05


def _alternative_goals(
    mk: _Mink, q_goal: np.ndarray, hold_roll: bool, q_start: np.ndarray
) -> list[np.ndarray]:
    """Other configurations with the goal's tool pose (same point, same axis, and the same
    roll when it is held): other IK branches, other rolls about a roll-free axis. Seeds:
    the goal with wrist_roll turned, home, the start and a few fixed random configurations.
    Sorted by joint distance from the goal."""
    sm = mk.sm
    mk.set_q(q_goal)
    p_w, R = mk.tool_world()
    R = R.copy()
    a_w = R[:, 2].copy()
    lo, hi = sm.lower, sm.upper
    seeds = []
    for turn in (math.pi / 2, -math.pi / 2, math.pi, -math.pi):
        q = q_goal.copy()
        q[4] = q[4] + turn
        seeds.append(np.clip(q, lo, hi))
    seeds += [np.clip(np.zeros(5), lo, hi), q_start]
    rng = np.random.default_rng(0)
    seeds += list(rng.uniform(lo, hi, size=(6, 5)))
    found: list[np.ndarray] = []
    for _, q in _static_solutions(mk, p_w, a_w, R if hold_roll else None, seeds):
        mk.set_q(q)
        p, Rq = mk.tool_world()
        if float(np.linalg.norm(p - p_w)) > _SAME_POSE_POSITION_M:
            continue
        if _angle(Rq[:, 2], a_w) > _SAME_POSE_AXIS_RAD:
            continue
        if hold_roll and _angle(Rq[:, 0], R[:, 0]) > _SAME_POSE_AXIS_RAD:
            continue
        if any(np.max(np.abs(q - f)) < _DISTINCT_Q_RAD for f in [q_goal, *found]):
            continue
        found.append(q)
    found.sort(key=lambda q: float(np.max(np.abs(q - q_goal))))
    return found


@dataclass
class _LineResult:
    samples: np.ndarray  # (k + 1, 5) followed so far [rad]
    status: str  # "ok", "saturated" (a joint at its speed limit) or "off_line"
    back: float = 0.0  # how far along the line the tool got [m]
    lateral: float = 0.0
    axis_error: float = 0.0
    at_limit: tuple[str, ...] = ()
    violation: tuple[str, str, float, float] | None = None  # object, arm geom, d, back


def _track_line(
    mk: _Mink,
    q_from: np.ndarray,
    distance: float,
    duration: float,
    hold_roll: bool,
    limits: list,
    phase: str,
    watch_pairs: bool = False,
) -> _LineResult:
    """From q_from, move the tool straight back along its own z by ``distance`` on a
    minimum-jerk law over ``duration``, one mink step per sample.

    With ``watch_pairs`` (used without the collision limits, to find what blocks the
    line), the first sample where a collision pair comes closer than its clearance is
    recorded in ``violation``."""
    mk.set_q(q_from)
    p0, R0 = mk.tool_world()
    a = R0[:, 2].copy()
    R0 = R0.copy()
    mk.posture.set_target(mk.qpos_of(q_from))
    K = max(1, math.ceil(duration / mk.dt - 1e-9))
    dq_max = mk.speed_limit * mk.dt
    out = [q_from.copy()]
    tasks = [mk.frame, mk.posture]
    violation = None
    for k in range(1, K + 1):
        s = _min_jerk(k / K)
        p_t = p0 - s * distance * a
        mk.set_tool_target(p_t, a, R0 if hold_roll else None)
        q = mk.step(tasks, limits, mk.dt, phase)
        p, R = mk.tool_world()
        rel = p - p0
        back = float(-(rel @ a))
        if mk.blocked is not None and violation is None:
            obj, arm = mk.guard_labels(mk.blocked[0])
            violation = (obj, arm, mk.blocked[1], back)
        off = rel + back * a
        lateral = math.sqrt(float(off @ off))
        along = float(abs((p - p_t) @ a))
        axis_err = _angle(R[:, 2], a)
        if watch_pairs and violation is None:
            hit = mk.pair_violation()
            if hit is not None:
                violation = (*hit, back)
        if lateral > _TRACK_LATERAL_TOL or along > _TRACK_ALONG_TOL or axis_err > _TRACK_AXIS_TOL:
            if np.any(np.abs(q - out[-1]) >= 0.999 * dq_max):
                return _LineResult(np.array(out), "saturated", back)
            return _LineResult(
                np.array(out),
                "off_line",
                max(back, 0.0),
                lateral,
                axis_err,
                tuple(mk.joints_at_limit()),
                violation,
            )
        out.append(q)
    return _LineResult(np.array(out), "ok", distance, violation=violation)


def _plan_line(
    mk: _Mink, q_goal: np.ndarray, distance: float, phase: str, hold_roll: bool
) -> tuple[np.ndarray, float, int]:
    """The straight line out of the goal (the approach reversed, or the retreat),
    slowed down when a joint reaches its speed limit; raises when it cannot be followed."""
    st = mk.settings
    duration = st.approach_duration
    if duration is None or phase == "retreat":
        duration = 1.875 * distance / st.approach_speed
    for retime in range(_MAX_RETIMES + 1):
        res = _track_line(mk, q_goal, distance, duration, hold_roll, mk.all_limits, phase)
        if res.status == "ok":
            return res.samples, duration, retime
        if res.status == "off_line":
            break
        duration *= 2.0
    else:
        raise UnreachablePoseError(
            f"{phase}: the straight line needs joint speeds above the limit even over "
            f"{duration / 2:.1f} s (a singular configuration on the way?)",
            phase=phase,
            position_error_m=math.nan,
            axis_error_deg=math.nan,
        )
    # Off the line: is it an obstacle? One that stopped a step says so; else follow the
    # line again without collision avoidance and see which pair comes too close first.
    probe = res
    if res.violation is None and mk.collision_limits:
        free = [lim for lim in mk.all_limits if not isinstance(lim, _ActiveRows)]
        probe = _track_line(
            mk, q_goal, distance, duration, hold_roll, free, phase, watch_pairs=True
        )
    if probe.violation is not None and (
        probe.status == "ok" or probe.violation[3] <= probe.back + 1e-9
    ):
        obj, arm, dist, back = probe.violation
        what = f"{obj!r}" if obj in mk.sm.object_geoms else f"the arm's own {obj}"
        raise ObstacleError(
            f"{phase}: {what} blocks the straight {phase} line {back * 100:.1f} cm from "
            f"the grasp: keeping to the line would bring the arm's {arm} to "
            f"{dist * 1000:.2f} mm from it (clearance "
            f"{mk.clearance_for(obj) * 1000:.1f} mm)",
            obstacle=obj,
            arm_geom=arm,
            phase=phase,
            distance_m=dist,
        )
    why = "; ".join(res.at_limit) if res.at_limit else "the arm cannot keep to the line there"
    end = "pre-grasp" if phase == "approach" else "retreat end"
    mk.set_q(q_goal)
    p0, R0 = mk.tool_world()
    p_end = mk.T_base_world[:3, :3] @ (p0 - distance * R0[:, 2]) + mk.T_base_world[:3, 3]
    raise UnreachablePoseError(
        f"{phase}: the {end} point ({', '.join(f'{v:.3f}' for v in p_end)}) m, "
        f"{distance * 100:.1f} cm back along the approach axis, is out of reach: the tool "
        f"keeps to the line only for {res.back * 100:.1f} cm ({why})",
        phase=phase,
        position_error_m=res.lateral,
        axis_error_deg=math.degrees(res.axis_error),
    )


def _transfer(mk: _Mink, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    dq = q1 - q0
    T = max(
        _MIN_TRANSFER_S,
        float(np.max(1.875 * np.abs(dq) / (_TRANSFER_REFERENCE_SPEED * mk.speed_limit))),
    )
    K = max(1, math.ceil(T / mk.dt - 1e-9))
    mk.set_q(q0)
    out = [q0.copy()]
    tasks = [mk.joint_posture]
    k = 0
    while k < K:
        # One mink step per _TRANSFER_SPAN samples: the QP's time step is their total, so
        # VelocityLimit bounds the whole stretch and each sample within it moves at most
        # v dt; the samples between are on the segment, each checked by the guard.
        m = min(_TRANSFER_SPAN, K - k)
        k += m
        mk.joint_posture.set_target(mk.qpos_of(q0 + _min_jerk(k / K) * dq))
        mk.step(tasks, mk.all_limits, m * mk.dt, "transfer", span=m)
        out.extend(mk.span_samples)
    mk.joint_posture.set_target(mk.qpos_of(q1))
    remaining = float(np.max(np.abs(out[-1] - q1)))
    history = [remaining]
    for _ in range(mk.settings.max_settle_steps):
        if remaining < 1e-7:
            break
        out.append(mk.step(tasks, mk.all_limits, mk.dt, "transfer"))
        remaining = float(np.max(np.abs(out[-1] - q1)))
        history.append(remaining)
        if len(history) > 15 and history[-16] - remaining < 1e-3 * history[-16]:
            mk.raise_blocked("transfer", "stalled before the pre-grasp configuration", remaining)
    if remaining >= 1e-7:
        mk.raise_blocked("transfer", "the pre-grasp configuration is not reached", remaining)
    out[-1] = q1.copy()
    return np.array(out)


def plan_trajectory(
    sm: SceneModel,
    task: GraspTask,
    *,
    q_start: np.ndarray | None = None,
    q_goal: np.ndarray | None = None,
    settings: PlannerSettings | None = None,
) -> Trajectory:
    """Plan start -> pre-grasp -> straight approach -> (dwell, retreat) with mink.

    Args:
        sm: the robot and its scene (:func:`~planner.trajectory.assembly.build_scene`).
        task: grasp point, approach axis, pre-grasp and retreat distances, tolerances.
        q_start: (5,) start configuration [rad]; home (zeros, clipped to the limits) if None.
        q_goal: (5,) goal configuration [rad] from exact IK; mink's own static solution if
            None. The approach line is the tool z at ``q_goal`` (the static optimum).
        settings: planner settings.

    Returns:
        The :class:`Trajectory`; check it with :func:`~planner.trajectory.replay.replay`.

    Raises:
        JointLimitError: start or goal outside the joint limits.
        InputError: malformed input.
        ObstacleError: an obstacle at the goal or blocking a phase (named).
        UnreachablePoseError: the grasp or the pre-grasp point out of reach.
        NoProgressError: mink stalls.
    """
    t0 = time.perf_counter()
    settings = PlannerSettings() if settings is None else settings
    if not isinstance(task, GraspTask):
        raise InputError(f"task must be a GraspTask, got {type(task).__name__}")
    robot = sm.robot
    names = robot.joint_names
    home = np.clip(np.zeros(5), robot.lower, robot.upper)
    q_start = (
        home
        if q_start is None
        else _check_q(q_start, robot.lower, robot.upper, names, "start configuration")
    )
    speed_limit = joint_speed_limits(robot, settings.speed_fraction, settings.max_joint_speed)
    mk = _take_mink(sm, settings, speed_limit)
    try:
        return _plan_with(mk, task, q_start, q_goal, t0)
    finally:
        _give_back(mk)


def _plan_with(
    mk: _Mink, task: GraspTask, q_start: np.ndarray, q_goal: np.ndarray | None, t0: float
) -> Trajectory:
    sm, settings, speed_limit = mk.sm, mk.settings, mk.speed_limit
    robot = sm.robot
    names = robot.joint_names
    home = np.clip(np.zeros(5), robot.lower, robot.upper)

    # Start: it may be near the scene (mink then only moves away), not inside it.
    mk.check_clear(q_start, "start", 0.0)

    if q_goal is None:
        seeds = [
            q_start,
            home,
            np.clip(np.array([0.0, 0.5, 0.5, 1.0, 0.0]), robot.lower, robot.upper),
        ]
        q_goal_arr = _solve_goal(mk, task, seeds)
        goal_source = "mink"
    else:
        q_goal_arr = _check_q(q_goal, robot.lower, robot.upper, names, "goal configuration")
        goal_source = "given"

    def attempt(qg: np.ndarray):
        mk.check_clear(qg, "goal", settings.clearance)
        hold = not task.roll_free
        out, duration, retimes = _plan_line(mk, qg, task.pre_grasp_distance, "approach", hold)
        approach = out[::-1]
        transfer = _transfer(mk, q_start, approach[0].copy())
        pieces = [("transfer", transfer), ("approach", approach)]
        if task.retreat_distance is not None:
            if (
                task.retreat_distance == task.pre_grasp_distance
                and settings.approach_duration is None
            ):
                retreat = out
            else:
                retreat, _, _ = _plan_line(mk, qg, task.retreat_distance, "retreat", hold)
        if settings.dwell > 0:  # with or without a retreat (the gripper closes in it)
            n = max(1, math.ceil(settings.dwell * settings.rate_hz - 1e-9))
            pieces.append(("dwell", np.repeat(qg[None], n + 1, axis=0)))
        if task.retreat_distance is not None:
            pieces.append(("retreat", retreat))
        return pieces, duration, retimes

    # The goal configuration first; when it fails (an obstacle, a line out of reach), other
    # configurations with the same tool pose (another elbow branch, another roll about a
    # roll-free axis) before giving up with the first reason.
    failures = (ObstacleError, UnreachablePoseError, NoProgressError)
    try:
        pieces, approach_duration, retimes = attempt(q_goal_arr)
    except failures as first:
        alternatives = _alternative_goals(mk, q_goal_arr, not task.roll_free, q_start)
        for qg in alternatives:
            try:
                pieces, approach_duration, retimes = attempt(qg)
            except failures:
                continue
            q_goal_arr = qg
            goal_source += ", another configuration with the same tool pose"
            break
        else:
            if alternatives:
                n = len(alternatives)
                first.args = (
                    f"{first.args[0]}; {n} other configuration{'s' if n > 1 else ''} with the "
                    "same tool pose fail too",
                )
            raise first from None
    q_pre = pieces[1][1][0].copy()

    qs = [pieces[0][1]]
    phases = []
    start = 0
    for i, (name, seg) in enumerate(pieces):
        if i > 0:
            qs.append(seg[1:])
        stop = start + len(seg) - 1
        phases.append(Phase(name, start, stop))
        start = stop
    q = np.concatenate(qs)
    dt = 1.0 / settings.rate_hz
    return Trajectory(
        robot=robot.name,
        joint_names=names,
        dt=dt,
        t=np.arange(len(q)) * dt,
        q=q,
        phases=tuple(phases),
        task=task,
        q_start=q_start,
        q_pre=q_pre,
        q_goal=q_goal_arr,
        speed_limit=speed_limit,
        settings=settings,
        stats=PlanStats(
            mink_steps=mk.steps,
            goal_source=goal_source,
            approach_duration=approach_duration,
            retimes=retimes,
            wall_time=time.perf_counter() - t0,
        ),
    )
