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

The gripper may touch the workpiece it works on (the scene model's contact pairs) only in
the goal configuration, on the straight approach, in the dwell and on the retreat
(:data:`~planner.trajectory.assembly.CONTACT_PHASES`): the lines are planned and checked
without those pairs. The start, the transfer and the pre-grasp configuration where it ends
keep the same clearance from the workpiece as from any obstacle (a start inside it is
refused; a start too close may only move away from it).

When the goal configuration fails (an obstacle, a line out of reach), the other
configurations with the same tool pose are tried (another roll about a roll-free axis,
another elbow) before the first failure is raised.

Failures raise: :class:`ObstacleError` (an obstacle at the goal or in the way, named),
:class:`UnreachablePoseError` (the pre-grasp or the grasp out of reach),
:class:`NoProgressError` (mink stalls for another reason).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from planner.errors import InputError, JointLimitError
from planner.trajectory.assembly import SceneModel
from planner.trajectory.errors import NoProgressError, ObstacleError, UnreachablePoseError
from planner.trajectory.limits import ActiveRows
from planner.trajectory.mink_session import MinkSession, give_back, take_session
from planner.trajectory.motion import angle, min_jerk
from planner.trajectory.result import Phase, PlanStats, Trajectory
from planner.trajectory.settings import PlannerSettings
from planner.trajectory.speed import joint_speed_limits
from planner.trajectory.task import GraspTask

__all__ = ["home_start", "plan_trajectory", "preset_start"]


_TRACK_LATERAL_TOL = 5e-4  # the planner's own line-tracking check [m] (acceptance: 1 mm)


_TRACK_ALONG_TOL = 1e-3  # lag or lead along the line [m]


_TRACK_AXIS_TOL = math.radians(0.5)


_MIN_TRANSFER_S = 0.5


_TRANSFER_REFERENCE_SPEED = 0.9  # share of the joint speed limit the reference may use


_MAX_RETIMES = 3


_TRANSFER_SPAN = 2  # samples per mink step on the transfer (free space: joint-space tracking)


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


def preset_start(
    q: np.ndarray, lower: np.ndarray, upper: np.ndarray, names, pose: str, fix: str
) -> np.ndarray:
    """A start the planner chooses itself (home, a mobile base's travel pose), (5,) [rad],
    as it is: a preset start outside the limits is not moved into them (a replay from the
    real pose would start with a jump the plan never checked, for collisions or speed)
    but refused, naming the pose, the joint, its value and its limits.

    Args:
        q: (5,) the preset start [rad].
        lower, upper: (5,) the joint limits [rad].
        names: the joints' names, for the message.
        pose: what the preset is, for the message ("the default start is home (...)").
        fix: what to do instead, for the message.

    Raises:
        JointLimitError: a joint's limits exclude its preset value.
    """
    q = np.asarray(q, dtype=float)
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    bad = np.where((q < lower - 1e-9) | (q > upper + 1e-9))[0]
    if bad.size:
        i = int(bad[0])
        raise JointLimitError(
            f"start configuration: {pose}, but {names[i]} = {math.degrees(q[i]):.2f} deg is "
            f"outside its limits [{math.degrees(lower[i]):.2f}, {math.degrees(upper[i]):.2f}] "
            f"deg; {fix}"
        )
    return q


def home_start(
    lower: np.ndarray,
    upper: np.ndarray,
    names,
    fix: str = "give a start configuration within them (q_start)",
) -> np.ndarray:
    """The default start, home: every joint at LeRobot's 0 [rad], (5,); limits that exclude
    0 are refused as an explicit start outside them is (:func:`preset_start`).

    Args:
        lower, upper: (5,) the joint limits [rad].
        names: the joints' names, for the message.
        fix: what to do instead, for the message (the CLI's: ``--start``).

    Raises:
        JointLimitError: a joint's limits exclude 0 (the joint, 0 and its limits named).
    """
    return preset_start(
        np.zeros(5),
        lower,
        upper,
        names,
        "the default start is home (every joint at 0 deg)",
        fix,
    )


def _static_solutions(
    mk: MinkSession, p_w: np.ndarray, a_w: np.ndarray, R_full: np.ndarray | None, seeds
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


def _solve_goal(mk: MinkSession, task: GraspTask, seeds: list[np.ndarray]) -> np.ndarray:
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
            f"{math.degrees(angle(R[:, 2], a_w)):.1f} deg off{why}",
            phase="goal",
            position_error_m=err,
            axis_error_deg=math.degrees(angle(R[:, 2], a_w)),
        )
    return best


_SAME_POSE_POSITION_M = 1e-5


_SAME_POSE_AXIS_RAD = 1e-3


_DISTINCT_Q_RAD = 0.05


def _alternative_goals(
    mk: MinkSession, q_goal: np.ndarray, hold_roll: bool, q_start: np.ndarray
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
        if angle(Rq[:, 2], a_w) > _SAME_POSE_AXIS_RAD:
            continue
        if hold_roll and angle(Rq[:, 0], R[:, 0]) > _SAME_POSE_AXIS_RAD:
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
    mk: MinkSession,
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
        s = min_jerk(k / K)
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
        axis_err = angle(R[:, 2], a)
        if watch_pairs and violation is None:
            hit = mk.pair_violation(phase)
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
    mk: MinkSession, q_goal: np.ndarray, distance: float, phase: str, hold_roll: bool
) -> tuple[np.ndarray, float, int]:
    """The straight line out of the goal (the approach reversed, or the retreat),
    slowed down when a joint reaches its speed limit; raises when it cannot be followed."""
    st = mk.settings
    duration = st.approach_duration
    if duration is None or phase == "retreat":
        duration = 1.875 * distance / st.approach_speed
    for retime in range(_MAX_RETIMES + 1):
        res = _track_line(mk, q_goal, distance, duration, hold_roll, mk.line_limits, phase)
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
        free = [lim for lim in mk.line_limits if not isinstance(lim, ActiveRows)]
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


def _transfer(mk: MinkSession, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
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
        mk.joint_posture.set_target(mk.qpos_of(q0 + min_jerk(k / K) * dq))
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
        q_start: (5,) start configuration [rad]; home (every joint at 0) if None, which
            limits that exclude 0 refuse (:func:`home_start`), as they refuse a start
            given outside them.
        q_goal: (5,) goal configuration [rad] from exact IK; mink's own static solution if
            None. The approach line is the tool z at ``q_goal`` (the static optimum).
        settings: planner settings.

    Returns:
        The :class:`Trajectory`; check it with :func:`~planner.trajectory.replay.replay`.

    Raises:
        JointLimitError: start or goal outside the joint limits (the default start, home,
            too).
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
    q_start = (
        home_start(robot.lower, robot.upper, names)
        if q_start is None
        else _check_q(q_start, robot.lower, robot.upper, names, "start configuration")
    )
    speed_limit = joint_speed_limits(robot, settings.speed_fraction, settings.max_joint_speed)
    mk = take_session(sm, settings, speed_limit)
    try:
        return _plan_with(mk, task, q_start, q_goal, t0)
    finally:
        give_back(mk)


def _plan_with(
    mk: MinkSession, task: GraspTask, q_start: np.ndarray, q_goal: np.ndarray | None, t0: float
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
        # The transfer ends at the pre-grasp configuration: clear of the workpiece too.
        mk.check_clear(approach[0], "pre-grasp", settings.clearance, self_pairs=False)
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
