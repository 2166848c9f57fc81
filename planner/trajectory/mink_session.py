"""mink's configuration, tasks and limits for one scene model, kept between plans: one
differential-IK step (:meth:`MinkSession.step`) with its clearance check, and the
queries the phases ask of the current configuration."""

from __future__ import annotations

import math
import threading
import weakref

import mink
import mujoco
import numpy as np

from planner.trajectory.assembly import CONTACT_PHASES, SceneModel
from planner.trajectory.errors import NoProgressError, ObstacleError
from planner.trajectory.limits import (
    ActiveRows,
    ClearanceGuard,
    CollisionLimit,
    FixedRows,
    PairBounds,
    build_limits,
    collision_gain,
)
from planner.trajectory.motion import cross, rotation_onto, segment
from planner.trajectory.settings import PlannerSettings

__all__ = ["DAMPING", "MinkSession", "clear_sessions", "give_back", "take_session"]


# Task weights: mink's cost multiplies the error, so these square into the weighted-IK
# objective 1000 |p - p*|^2 [m] + |a - a*|^2 that the rest of the planner uses.
_POSITION_COST = math.sqrt(1000.0)


_AXIS_COST = 1.0


_POSTURE_COST = 1e-3


_TRANSFER_POSTURE_COST = 1.0


DAMPING = 1e-9
"""mink's damping of the differential-IK QP."""


_MINK_CACHE: weakref.WeakKeyDictionary[SceneModel, dict[tuple, list[MinkSession]]] = (
    weakref.WeakKeyDictionary()
)


_MINK_CACHE_LOCK = threading.Lock()


def take_session(sm: SceneModel, settings: PlannerSettings, speed_limit: np.ndarray) -> MinkSession:
    """A :class:`MinkSession` for the scene model, the settings and the speed limit: one built
    for an earlier plan (building costs ~2 ms: mink's Configuration, the collision pairs)
    when one is free, else a new one."""
    key = (settings, speed_limit.tobytes())
    with _MINK_CACHE_LOCK:
        free = _MINK_CACHE.setdefault(sm, {}).get(key)
        mk = free.pop() if free else None
    if mk is None:
        return MinkSession(sm, settings, speed_limit)
    mk.reset()
    return mk


def clear_sessions() -> None:
    """Forget every kept session (the next plan builds its own)."""
    with _MINK_CACHE_LOCK:
        _MINK_CACHE.clear()


def give_back(mk: MinkSession) -> None:
    key = (mk.settings, mk.speed_limit.tobytes())
    with _MINK_CACHE_LOCK:
        free = _MINK_CACHE.setdefault(mk.sm, {}).setdefault(key, [])
        if len(free) < 2:
            free.append(mk)


class MinkSession:
    """mink's configuration, tasks and limits for one scene model."""

    def __init__(self, sm: SceneModel, settings: PlannerSettings, speed_limit: np.ndarray):
        self.sm = sm
        self.settings = settings
        self.dt = 1.0 / settings.rate_hz
        self.speed_limit = speed_limit
        self.model = sm.model
        self.cfg = mink.Configuration(sm.model)
        self.adr = np.array(sm.qpos_adr)
        # a mobile base's joints stand still while the arm moves
        self.frozen = (
            [mink.DofFreezingTask(sm.model, dof_indices=list(sm.base_dofs))]
            if sm.base_dofs
            else None
        )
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
        self.bounds = PairBounds(sm)
        for lim in self.limits.values():
            if isinstance(lim, CollisionLimit):
                lim.attach(self.bounds)
        self.collision_limits = [
            lim for lim in self.limits.values() if isinstance(lim, mink.CollisionAvoidanceLimit)
        ]
        self.all_limits = [
            ActiveRows(lim)
            if isinstance(lim, mink.CollisionAvoidanceLimit)
            else FixedRows(lim)
            if isinstance(lim, mink.VelocityLimit)
            else lim
            for lim in self.limits.values()
        ]
        # In the contact phases (the straight lines into and out of the goal) the gripper
        # may touch its workpiece: the contact pairs' limit is left out.
        contact = self.limits.get("contact_collision")
        self.line_limits = [
            lim
            for lim in self.all_limits
            if not (isinstance(lim, ActiveRows) and contact is not None and lim.inner is contact)
        ]
        self.static_limits = [
            lim
            for lim in self.all_limits
            if lim is self.limits["configuration"]
            or (isinstance(lim, ActiveRows) and lim.inner is self.limits.get("scene_collision"))
        ]
        self.steps = 0
        self.guard = (
            ClearanceGuard(sm, settings.clearance, self.bounds)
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
        clearance floor (:class:`ClearanceGuard`); a step that cuts in is taken again with
        half the time step (half the reach), up to three times, and else not taken
        (``self.blocked`` says which pair stopped it).

        With ``span`` > 1 the step covers that many samples (``dt`` is their total time):
        the samples are the points ``1/span, 2/span, ..., 1`` of the straight joint-space
        segment the step integrates along, each one checked against the floor in turn;
        they are left in ``self.span_samples`` (span, 5)."""
        guard = self.guard if phase != "goal" else None
        contact = phase not in CONTACT_PHASES  # the contact pairs count in this phase
        qpos0 = self._qpos.copy()
        q_from = self.q()
        prev0 = guard.prev.copy() if guard is not None else None
        self.blocked = None
        h = dt
        samples = q_from[None]
        for attempt in range(4 if guard is not None else 1):
            for lim in self.collision_limits:
                lim.gain = collision_gain(h)
            try:
                v = mink.solve_ik(
                    self.cfg,
                    tasks,
                    h,
                    self.settings.solver,
                    damping=DAMPING,
                    limits=limits,
                    constraints=self.frozen,
                )
            except mink.NoSolutionFound:
                self.raise_blocked(phase, "mink's QP has no solution")
            self.cfg.integrate_inplace(v, h)
            self.steps += 1
            samples = segment(q_from, self.q(), span)
            if guard is None:
                break
            hit = None
            if span > 1:
                q_end = self._qpos.copy()
                for q in samples[:-1]:
                    self.cfg.update(self.qpos_of(q))
                    hit = guard.check(self.cfg.data, contact)
                    if hit is not None:
                        break
                self.cfg.update(q_end)
            if hit is None:
                hit = guard.check(self.cfg.data, contact)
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
                turn[1:] = cross(z, a_w)
                mujoco.mju_normalize4(turn)
                mujoco.mju_mat2Quat(self._quat_now, np.ascontiguousarray(R).reshape(-1))
                mujoco.mju_mulQuat(quat, turn, self._quat_now)
            else:
                R_t = rotation_onto(z, a_w) @ R
                mujoco.mju_mat2Quat(quat, np.ascontiguousarray(R_t).reshape(-1))
        else:
            self.frame.cost[5] = _AXIS_COST
            mujoco.mju_mat2Quat(quat, np.ascontiguousarray(R_full).reshape(-1))
        self._wxyz_xyz[:4] = quat
        self._wxyz_xyz[4:] = p_w
        self.frame.set_target(mink.SE3(wxyz_xyz=self._wxyz_xyz))

    # -- diagnosis ---------------------------------------------------------------------------
    def closest_pair(self, phase: str, margin: bool = True) -> tuple[float, int, int] | None:
        """(distance beyond what it must keep [m], arm geom, other geom) of the tightest
        collision pair that counts in ``phase`` at the current configuration, or None
        without pairs. ``margin`` adds the planning margin to the scene clearance."""
        sm, st = self.sm, self.settings
        scene = sm.counted_scene_pairs(phase)
        pairs = tuple(scene) + tuple(sm.self_pairs)
        if not pairs:
            return None
        d = sm.distances(self.cfg.data, pairs, st.detection_distance)
        n_scene = len(scene)
        need = np.full(len(pairs), st.self_clearance)
        need[:n_scene] = st.clearance + (st.collision_margin if margin else 0.0)
        i = int(np.argmin(d - need))
        g1, g2 = pairs[i]
        if i >= n_scene:  # a self pair: the arm geom further along the chain is "the arm"
            arm = set(sm.arm_geoms)
            if g1 not in arm or (g2 in arm and sm.model.geom_bodyid[g2] > sm.model.geom_bodyid[g1]):
                g1, g2 = g2, g1
        return float(d[i] - need[i]), g1, g2

    def blocking_obstacle(self, phase: str, slack: float = 5e-4) -> tuple[str, str, float] | None:
        """(object, arm geom, distance [m]) of a collision constraint of ``phase`` that is
        active, or None."""
        hit = self.closest_pair(phase)
        if hit is None or hit[0] > slack:
            return None
        _, arm, other = hit
        dist = float(self.sm.distances(self.cfg.data, ((arm, other),), 1.0)[0])
        return self.sm.geom_label(other), self.sm.geom_label(arm), dist

    def raise_blocked(self, phase: str, what: str, remaining: float = math.nan) -> None:
        hit = self.blocking_obstacle(phase)
        if hit is not None:
            obj, arm, dist = hit
            who = self.describe(obj, phase)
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

    def describe(self, obj: str, phase: str) -> str:
        """A scene object's or robot part's name for a message about ``phase``."""
        if obj not in self.sm.object_geoms:
            return f"the arm's own {obj}"
        if phase not in CONTACT_PHASES and self.sm.is_workpiece(obj):
            return (
                f"{obj!r} (a part of the workpiece, which the gripper may touch only on the "
                "straight approach, the dwell and the retreat)"
            )
        return f"{obj!r}"

    def guard_labels(self, j: int) -> tuple[str, str]:
        """(other, arm geom) labels of the guard's pair j."""
        sm = self.sm
        g1, g2 = self.guard.pairs[j]
        if j >= len(sm.scene_pairs) + len(sm.contact_pairs) and (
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

    def pair_violation(self, phase: str) -> tuple[str, str, float] | None:
        """(object, arm geom, distance) of the pair of ``phase`` furthest inside its
        clearance (scene pairs: ``clearance``, self pairs: ``self_clearance``) at the
        current configuration."""
        hit = self.closest_pair(phase, margin=False)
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

    def check_clear(self, q: np.ndarray, phase: str, need: float, self_pairs: bool = True) -> None:
        """Raise ObstacleError when the arm at q is closer than ``need`` to the scene (the
        pairs that count in ``phase``: a start inside the workpiece is refused like a start
        inside any obstacle), or, with ``self_pairs``, when its own non-adjacent links
        overlap (the start) or come closer than ``self_clearance`` (the goal)."""
        sm = self.sm
        self.set_q(q)
        scene = sm.counted_scene_pairs(phase)
        if scene:
            d = sm.distances(self.cfg.data, scene, 1.0)
            i = int(np.argmin(d))
            if d[i] < need - 1e-9:
                a, b = scene[i]
                obj = sm.geom_label(b)
                self._raise_at(phase, self.describe(obj, phase), obj, a, float(d[i]), need)
        if self_pairs and sm.self_pairs:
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
        elif phase == "pre-grasp":
            tail = (
                f" (clearance {need * 1000:.1f} mm; the transfer ends there, so with a longer "
                "pre-grasp distance it may end clear of it)"
            )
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
