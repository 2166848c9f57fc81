"""The limits of a plan's QP: mink's configuration, velocity and collision limits, with the
scene's tighter broadphase (:class:`PairBounds`), the hard clearance check of every step
(:class:`ClearanceGuard`), and wrappers that hand the QP only the rows that matter."""

from __future__ import annotations

import mink
import mujoco
import numpy as np

from planner.trajectory.assembly import SceneModel
from planner.trajectory.settings import PlannerSettings

__all__ = [
    "ActiveRows",
    "ClearanceGuard",
    "CollisionLimit",
    "FixedRows",
    "PairBounds",
    "build_limits",
    "collision_gain",
]


_COLLISION_DAMPING = 0.5  # share of the gap to the clearance a step may close


def collision_gain(dt: float) -> float:
    """mink's CollisionAvoidanceLimit bounds the QP's displacement dq by
    ``gain * (d - d_min) / dt`` (a velocity-damper bound on a displacement), so its own
    gain must be scaled by dt for the approach per step to be ``_COLLISION_DAMPING`` of the
    remaining gap whatever the step length."""
    return _COLLISION_DAMPING * dt


def build_limits(
    sm: SceneModel, settings: PlannerSettings, speed_limit: np.ndarray
) -> dict[str, mink.Limit]:
    """The mink limits of a plan at ``dt = 1 / settings.rate_hz``, by name:
    ``configuration``, ``velocity`` and, with collision avoidance on, ``scene_collision``,
    ``contact_collision`` (the gripper against its workpiece: used outside the
    :data:`~planner.trajectory.assembly.CONTACT_PHASES` only) and ``self_collision``."""
    model = sm.model
    limits: dict[str, mink.Limit] = {
        "configuration": mink.ConfigurationLimit(model, gain=0.95),
        "velocity": mink.VelocityLimit(
            model, {n: float(v) for n, v in zip(sm.joint_names, speed_limit, strict=True)}
        ),
    }

    def collision(pairs, minimum: float) -> CollisionLimit:
        return CollisionLimit(
            model,
            [([g1], [g2]) for g1, g2 in pairs],
            gain=collision_gain(1.0 / settings.rate_hz),
            minimum_distance_from_collisions=minimum,
            collision_detection_distance=settings.detection_distance,
        )

    scene_min = settings.clearance + settings.collision_margin
    for name, pairs, minimum in (
        ("scene_collision", sm.scene_pairs, scene_min),
        ("contact_collision", sm.contact_pairs, scene_min),
        ("self_collision", sm.self_pairs, settings.self_clearance),
    ):
        if settings.collision_avoidance and pairs:
            limits[name] = collision(pairs, minimum)
    return limits


class PairBounds:
    """Cheap lower bounds (n,) on the distance of every collision pair of a scene model,
    scene pairs first, then contact pairs, then self pairs: the arm geom's bounding sphere against the static
    scene solid's own box (a cylinder's bounding box; other shapes are never bounded), or
    two bounding spheres. Memoised on ``data.qpos`` (mink's Configuration keeps the
    kinematics in step with it), so the guard's check after a step and the collision
    limits' broadphase before the next step share one computation."""

    def __init__(self, sm: SceneModel):
        model = sm.model
        rb = model.geom_rbound
        static = tuple(sm.scene_pairs) + tuple(sm.contact_pairs)  # arm geom, static solid
        self.n_scene = len(static)
        self.arm = np.array([a for a, _ in static], dtype=int)
        obj = np.array([b for _, b in static], dtype=int)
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
            (min(a, b), max(a, b)): j for j, (a, b) in enumerate(static + tuple(sm.self_pairs))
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


class ClearanceGuard:
    """Checks a step's result against the hard floor: no scene pair closer than
    ``clearance``, no self pair overlapping, unless that pair was already that close and
    did not get closer (a start near an obstacle may move away from it). The contact
    pairs (the gripper against its workpiece) are scene pairs here, except in the
    :data:`~planner.trajectory.assembly.CONTACT_PHASES` (``check(data, contact=False)``).

    ``pairs`` are the scene pairs, then the contact pairs, then the self pairs.

    mink's collision limit is a linearisation; around box corners and edges its witness
    points jump, and a step can cut into an obstacle while the QP believes it slides along.
    Pairs are measured with ``mj_geomDistance`` only where a cheap lower bound
    (:class:`PairBounds`) is below the floor."""

    def __init__(self, sm: SceneModel, clearance: float, bounds: PairBounds):
        self.sm = sm
        self.bounds = bounds
        n_static = len(sm.scene_pairs) + len(sm.contact_pairs)
        self.pairs = tuple(sm.scene_pairs) + tuple(sm.contact_pairs) + tuple(sm.self_pairs)
        self.need = np.array([clearance] * n_static + [0.0] * len(sm.self_pairs), dtype=float)
        self.contact = np.zeros(len(self.pairs), dtype=bool)
        self.contact[len(sm.scene_pairs) : n_static] = True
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

    def check(self, data: mujoco.MjData, contact: bool = True) -> tuple[int, float] | None:
        """None when the configuration in ``data`` is acceptable, else (pair index,
        distance) of the worst offender; remembers the distances for the next check.
        Without ``contact`` (in a contact phase) the contact pairs are not checked."""
        if not self.pairs:
            return None
        lower = self.bounds(data)
        near = lower < self.need
        if not contact:
            near &= ~self.contact
        cand = np.flatnonzero(near).tolist()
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


class CollisionLimit(mink.CollisionAvoidanceLimit):
    """mink's CollisionAvoidanceLimit with a tighter broadphase when the scene's
    :class:`PairBounds` are attached: a pair is skipped when its bound (for the scene's
    static boxes and cylinders, the solid itself rather than its bounding sphere, which for
    the table is most of the room) is at or beyond the detection distance, where
    ``mj_geomDistance`` would return the cap and mink adds no row. The constraint is the
    one mink builds without a broadphase; only the distance queries that cannot give a
    row are left out."""

    _bounds: PairBounds | None = None
    _rows: np.ndarray | None = None

    def attach(self, bounds: PairBounds) -> None:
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


class FixedRows(mink.Limit):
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


class ActiveRows(mink.Limit):
    """A CollisionAvoidanceLimit that passes on only its rows for pairs within the
    detection distance: mink returns one row per pair, with ``h = inf`` for the far ones,
    and the QP solver need not see those."""

    def __init__(self, inner: mink.CollisionAvoidanceLimit):
        self.inner = inner

    def compute_qp_inequalities(self, configuration, dt):
        inner = self.inner
        if isinstance(inner, CollisionLimit) and not inner.any_candidate(configuration.data):
            return mink.Constraint()  # no pair within the detection distance: no rows
        c = inner.compute_qp_inequalities(configuration, dt)
        if c.inactive:
            return c
        keep = np.isfinite(c.h)
        if not keep.any():
            return mink.Constraint()
        return mink.Constraint(G=c.G[keep], h=c.h[keep])
