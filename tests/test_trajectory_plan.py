"""Trajectory planning with mink, checked by replay in MuJoCo (not by the planner's notes).

Acceptance figures (from the replay): the final approach within 1 mm of the line, the
approach axis within 1 deg of the static optimum over the last 2 cm, clearance to the scene
at least 5 mm, joint speeds within their limits, the final pose within the task's
tolerances.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from planner import InputError, JointLimitError
from planner.ik import solve_ik
from planner.trajectory import (
    PLANNING_SPEED_FRACTION,
    STS3215_NO_LOAD_SPEED_RAD_S,
    GraspTask,
    Obstacle,
    ObstacleError,
    PlannerSettings,
    Scene,
    UnreachablePoseError,
    build_limits,
    build_scene,
    plan_trajectory,
    replay,
)

TOP_DOWN = ((0.25, 0.0, 0.05), (0.0, 0.0, -1.0))
RADIAL = ((0.30, 0.0, 0.15), (1.0, 0.0, 0.0))


def _exact_q(robot, target):
    p, a = target
    res = solve_ik(robot, np.array(p), np.array(a), exact_position=True)
    assert res.status == "optimal"
    return res.q


def _assert_acceptance(rep, robot_speed_limit=None):
    assert rep.approach_max_lateral_deviation_m <= 1e-3
    assert rep.approach_near_max_axis_deviation_deg <= 1.0
    assert rep.min_clearance_m >= 5e-3
    assert rep.min_self_clearance_m >= 0.0
    assert rep.max_speed_ratio <= 1.0 + 1e-9
    if robot_speed_limit is not None:
        assert np.all(rep.max_joint_speed_rad_s <= robot_speed_limit + 1e-9)
    assert rep.within_joint_limits
    assert rep.meets_tolerances
    assert rep.passed and rep.status == "ok", rep.failures


@pytest.fixture(scope="module")
def table_scene(so101):
    return build_scene(so101, Scene())


@pytest.mark.parametrize(
    "target, distance, retreat",
    [(TOP_DOWN, 0.025, None), (RADIAL, 0.05, 0.05), (RADIAL, 0.04, 0.02)],
    ids=["top-down", "radial+retreat", "radial+short-retreat"],
)
def test_acceptance_with_exact_goal(so101, table_scene, target, distance, retreat):
    q_goal = _exact_q(so101, target)
    task = GraspTask(*target, pre_grasp_distance=distance, retreat_distance=retreat)
    traj = plan_trajectory(table_scene, task, q_goal=q_goal)
    rep = replay(table_scene, traj)
    _assert_acceptance(rep, PLANNING_SPEED_FRACTION * STS3215_NO_LOAD_SPEED_RAD_S)
    # The plan ends the approach exactly on the exact-IK configuration.
    np.testing.assert_allclose(traj.q[traj.phase("approach").stop], q_goal, atol=1e-12)
    np.testing.assert_allclose(traj.q[0], np.zeros(5), atol=1e-12)
    assert rep.pre_grasp_error_m < 1e-4
    # The replay's line is the exact-IK pose itself.
    p, a = so101.fk_position_axis(q_goal)
    np.testing.assert_allclose(rep.grasp_position, p, atol=1e-12)
    np.testing.assert_allclose(rep.approach_axis, a, atol=1e-12)
    names = [ph.name for ph in traj.phases]
    assert names == (["transfer", "approach"] + (["retreat"] if retreat else []))
    if retreat:
        assert rep.retreat_max_lateral_deviation_m <= 1e-3


def test_goal_from_mink_when_none_is_given(so101, table_scene):
    task = GraspTask(*RADIAL, pre_grasp_distance=0.03)
    traj = plan_trajectory(table_scene, task)
    assert traj.stats.goal_source == "mink"
    rep = replay(table_scene, traj)
    _assert_acceptance(rep)
    assert rep.final_position_error_m < 1e-5 and rep.final_axis_error_deg < 0.01


def test_roll_held(so101, table_scene):
    q_goal = _exact_q(so101, RADIAL)
    task = GraspTask(*RADIAL, pre_grasp_distance=0.04, roll_free=False)
    traj = plan_trajectory(table_scene, task, q_goal=q_goal)
    _assert_acceptance(replay(table_scene, traj))


def test_start_given_and_dwell(so101, table_scene):
    q_goal = _exact_q(so101, RADIAL)
    start = np.array([0.3, -0.5, 0.6, 0.2, 0.4])
    task = GraspTask(*RADIAL, pre_grasp_distance=0.04, retreat_distance=0.04)
    traj = plan_trajectory(
        table_scene, task, q_start=start, q_goal=q_goal, settings=PlannerSettings(dwell=0.5)
    )
    np.testing.assert_allclose(traj.q[0], start)
    dwell = traj.phase("dwell")
    assert dwell.stop - dwell.start == 15
    np.testing.assert_allclose(traj.q[dwell.start : dwell.stop + 1], q_goal[None].repeat(16, 0))
    _assert_acceptance(replay(table_scene, traj))


def test_obstacle_in_the_transfer_is_avoided(so101):
    # A bar across the joint-space path from home down to the top-down pre-grasp.
    bar = Obstacle.box("bar", (0.04, 0.3, 0.02), (0.33, 0.0, 0.16))
    sm = build_scene(so101, Scene(obstacles=(bar,)))
    q_goal = _exact_q(so101, TOP_DOWN)
    traj = plan_trajectory(sm, GraspTask(*TOP_DOWN, pre_grasp_distance=0.025), q_goal=q_goal)
    rep = replay(sm, traj)
    _assert_acceptance(rep)
    bar_clearance = next(c for c in rep.clearances if c.object == "bar")
    assert 5e-3 <= bar_clearance.clearance_m < 0.02  # it came close and kept its distance
    # Without collision avoidance the same plan goes through the bar.
    free = plan_trajectory(
        sm,
        GraspTask(*TOP_DOWN, pre_grasp_distance=0.025),
        q_goal=q_goal,
        settings=PlannerSettings(collision_avoidance=False),
    )
    rep_free = replay(sm, free)
    assert rep_free.min_clearance_m < 5e-3 and not rep_free.passed
    assert any("'bar'" in f for f in rep_free.failures)


def test_obstacle_blocking_the_transfer_is_named(so101):
    # Start turned to the left (pan -1.5 rad); a tall wall runs out from the base between
    # there and the grasp. mink slides along it and stalls; the wall is named, and the arm
    # never came closer than the clearance on the way.
    wall = Obstacle.box("wall", (0.4, 0.02, 0.5), (0.32, 0.13, 0.25))
    sm = build_scene(so101, Scene(obstacles=(wall,)))
    with pytest.raises(ObstacleError, match="transfer: 'wall' blocks the way") as info:
        plan_trajectory(
            sm,
            GraspTask(*RADIAL, 0.02),
            q_start=np.array([-1.5, 0.0, 0.0, 0.0, 0.0]),
            q_goal=_exact_q(so101, RADIAL),
        )
    assert info.value.phase == "transfer" and info.value.obstacle == "wall"
    assert info.value.distance_m >= 5e-3 - 1e-9


@pytest.mark.parametrize("front", [-0.01, -0.03, -0.05])
def test_obstacle_blocking_the_approach_is_named(so101, front):
    # A wall behind the arm: clear of the goal pose, but the radial approach's pre-grasp
    # pose swings the upper arm back into it.
    wall = Obstacle.box("wall", (0.04, 0.4, 0.3), (front - 0.02, 0.0, 0.2))
    sm = build_scene(so101, Scene(obstacles=(wall,)))
    with pytest.raises(ObstacleError, match="'wall' blocks the straight approach") as info:
        plan_trajectory(sm, GraspTask(*RADIAL, 0.05), q_goal=_exact_q(so101, RADIAL))
    assert info.value.obstacle == "wall" and info.value.phase == "approach"
    assert info.value.arm_geom == "upper_arm"


def test_obstacle_at_the_goal_is_named(so101):
    post = Obstacle.cylinder("post", 0.015, 0.16, (0.2, 0.0, 0.08))
    sm = build_scene(so101, Scene(obstacles=(post,)))
    with pytest.raises(ObstacleError, match="'post'") as info:
        plan_trajectory(sm, GraspTask(*RADIAL, 0.05), q_goal=_exact_q(so101, RADIAL))
    assert info.value.phase == "goal" and info.value.obstacle == "post"
    assert info.value.distance_m < 0  # the forearm passes through it


def test_another_configuration_with_the_same_pose(so101):
    # A post beside the jaws at the exact-IK roll: the top-down grasp is roll free, so the
    # planner turns the jaws (another configuration, same tool point and axis).
    q_goal = _exact_q(so101, TOP_DOWN)
    post = Obstacle.cylinder("post", 0.006, 0.09, (0.25, -0.034, 0.045))
    sm = build_scene(so101, Scene(obstacles=(post,)))
    traj = plan_trajectory(sm, GraspTask(*TOP_DOWN, 0.02), q_goal=q_goal)
    assert "another configuration" in traj.stats.goal_source
    assert abs(traj.q_goal[4] - q_goal[4]) > 0.5
    rep = replay(sm, traj)
    _assert_acceptance(rep)
    p, a = so101.fk_position_axis(q_goal)
    np.testing.assert_allclose(rep.grasp_position, p, atol=1e-5)
    assert np.degrees(np.arccos(min(1.0, rep.approach_axis @ a))) < 0.06
    # Holding the roll leaves no other configuration: the post is named.
    held = GraspTask(*TOP_DOWN, 0.02, roll_free=False)
    with pytest.raises(ObstacleError, match="'post'"):
        plan_trajectory(sm, held, q_goal=q_goal)


def test_workpiece_may_touch_the_gripper_only(so101):
    # The part being grasped sits around the grasp point: the jaws may touch it.
    part = Obstacle.cylinder("part", 0.012, 0.04, (0.25, 0.0, 0.03), role="workpiece")
    sm = build_scene(so101, Scene(obstacles=(part,)))
    traj = plan_trajectory(sm, GraspTask(*TOP_DOWN, 0.025), q_goal=_exact_q(so101, TOP_DOWN))
    _assert_acceptance(replay(sm, traj))


def test_lekiwi_with_a_base_pose(lekiwi):
    robot = lekiwi.with_base_pose(0.4, -0.1, 0.6)
    table = Scene().table
    sm = build_scene(robot, Scene(table=dataclasses.replace(table, top_z=-0.09)))
    traj = plan_trajectory(sm, GraspTask(*RADIAL, 0.04), q_goal=_exact_q(robot, RADIAL))
    rep = replay(sm, traj)
    _assert_acceptance(rep)
    np.testing.assert_allclose(rep.grasp_position, RADIAL[0], atol=1e-6)


def test_collision_broadphase_keeps_minks_constraint(so101):
    """The planner's collision limits skip the distance queries their pair bounds rule out;
    the rows they give are those of mink's CollisionAvoidanceLimit without a broadphase."""
    import mink

    from planner.trajectory import joint_speed_limits
    from planner.trajectory.limits import ActiveRows
    from planner.trajectory.mink_session import MinkSession

    scene = Scene(
        obstacles=(
            Obstacle.box("bin", (0.08, 0.08, 0.06), (0.18, 0.16, 0.03)),
            Obstacle.cylinder("post", 0.015, 0.12, (0.20, -0.14, 0.06)),
        )
    )
    sm = build_scene(so101, scene)
    settings = PlannerSettings()
    mk = MinkSession(sm, settings, joint_speed_limits(so101))
    checked = {}
    for name, pairs in (("scene_collision", sm.scene_pairs), ("self_collision", sm.self_pairs)):
        lim = mk.limits[name]
        plain = mink.CollisionAvoidanceLimit(
            sm.model,
            [([a], [b]) for a, b in pairs],
            gain=lim.gain,
            minimum_distance_from_collisions=lim.minimum_distance_from_collisions,
            collision_detection_distance=lim.collision_detection_distance,
            broadphase=False,
        )
        wrapped = next(w for w in mk.all_limits if isinstance(w, ActiveRows) and w.inner is lim)
        checked[name] = (plain, wrapped)

    def rows(G, h):
        if G is None:
            return np.zeros((0, 6))
        m = np.column_stack([G, h])
        return m[np.lexsort(m.T[::-1])]

    rng = np.random.default_rng(3)
    n_rows = 0
    for q in rng.uniform(so101.lower, so101.upper, size=(300, 5)):
        mk.set_q(q)
        for plain, wrapped in checked.values():
            ref = plain.compute_qp_inequalities(mk.cfg, 1 / 30)
            got = wrapped.compute_qp_inequalities(mk.cfg, 1 / 30)
            keep = np.isfinite(ref.h)
            want = rows(ref.G[keep], ref.h[keep]) if keep.any() else rows(None, None)
            np.testing.assert_array_equal(rows(got.G, got.h), want)
            n_rows += len(want)
    assert n_rows > 100


def test_a_reused_planner_setup_plans_the_same(so101, table_scene):
    from planner.trajectory.mink_session import clear_sessions

    q_goal = _exact_q(so101, RADIAL)
    task = GraspTask(*RADIAL, pre_grasp_distance=0.05)
    clear_sessions()
    fresh = plan_trajectory(table_scene, task, q_goal=q_goal)
    with pytest.raises(UnreachablePoseError):  # a failure in between leaves nothing behind
        plan_trajectory(table_scene, GraspTask(*TOP_DOWN, 0.10), q_goal=_exact_q(so101, TOP_DOWN))
    again = plan_trajectory(table_scene, task, q_goal=q_goal)
    np.testing.assert_array_equal(again.q, fresh.q)
    assert again.stats.mink_steps == fresh.stats.mink_steps


def test_transfer_samples_between_steps_keep_the_limits(so101, table_scene):
    # One mink step per two transfer samples: each sample still moves at most v dt, and
    # the transfer ends exactly on the pre-grasp configuration.
    q_goal = _exact_q(so101, RADIAL)
    traj = plan_trajectory(table_scene, GraspTask(*RADIAL, 0.05), q_goal=q_goal)
    tr = traj.phase("transfer")
    q = traj.q[tr.start : tr.stop + 1]
    step = np.max(np.abs(np.diff(q, axis=0)), axis=0)
    assert np.all(step <= traj.speed_limit * traj.dt * (1 + 1e-9))
    np.testing.assert_array_equal(q[-1], traj.q_pre)
    assert traj.stats.mink_steps < len(traj.q) - 1


def test_limits_are_built_from_the_servo_speed(table_scene):
    settings = PlannerSettings()
    limits = build_limits(table_scene, settings, np.full(5, 2.0))
    assert set(limits) == {"configuration", "velocity", "scene_collision", "self_collision"}
    np.testing.assert_allclose(limits["velocity"].limit, np.full(5, 2.0))
    assert math.isclose(STS3215_NO_LOAD_SPEED_RAD_S, math.radians(60) / 0.222)
    off = build_limits(table_scene, PlannerSettings(collision_avoidance=False), np.ones(5))
    assert set(off) == {"configuration", "velocity"}


# ------------------------------------------------------------------------------ bad input


def test_start_outside_the_limits(table_scene):
    with pytest.raises(JointLimitError, match="start configuration: wrist_flex = 100.00 deg"):
        plan_trajectory(table_scene, GraspTask(*RADIAL), q_start=np.radians([0, 0, 0, 100.0, 0]))


@pytest.mark.parametrize("distance", [0.0, -0.01, float("nan")])
def test_pre_grasp_distance_must_be_positive(distance):
    with pytest.raises(InputError, match="pre-grasp distance"):
        GraspTask(*RADIAL, pre_grasp_distance=distance)


def test_unreachable_pre_grasp(so101, table_scene):
    # Top-down is reachable only low down: 10 cm above this grasp the wrist runs out.
    with pytest.raises(UnreachablePoseError, match="pre-grasp point .* out of reach") as info:
        plan_trajectory(table_scene, GraspTask(*TOP_DOWN, 0.10), q_goal=_exact_q(so101, TOP_DOWN))
    assert info.value.phase == "approach"
    assert "wrist_flex at its upper limit" in str(info.value)


def test_unreachable_grasp(table_scene):
    with pytest.raises(UnreachablePoseError, match="goal: the grasp point") as info:
        plan_trajectory(table_scene, GraspTask((0.6, 0.0, 0.1), (1, 0, 0)))
    assert info.value.position_error_m > 0.1


def test_bad_goal_and_settings(table_scene):
    with pytest.raises(InputError, match="five"):
        plan_trajectory(table_scene, GraspTask(*RADIAL), q_goal=[0, 0, 0])
    with pytest.raises(JointLimitError, match="goal configuration"):
        plan_trajectory(table_scene, GraspTask(*RADIAL), q_goal=[0, 0, 0, 0, 3.0])
    with pytest.raises(InputError, match="rate_hz"):
        PlannerSettings(rate_hz=0)
    with pytest.raises(InputError, match="unknown QP solver"):
        PlannerSettings(solver="nope")
    with pytest.raises(InputError, match="approach axis"):
        GraspTask((0.3, 0, 0.1), (0, 0, 0))


def test_mink_has_the_broadphase_hook_the_collision_limit_narrows():
    """trajectory/limits.py overrides mink's broadphase hook: pyproject pins the mink
    versions that have it, and this fails loudly on one that does not."""
    import inspect

    import mink

    from planner.trajectory.limits import CollisionLimit

    hook = mink.CollisionAvoidanceLimit._broadphase_survivors
    assert list(inspect.signature(hook).parameters) == ["self", "data"]
    assert CollisionLimit._broadphase_survivors is not hook
    assert "broadphase_min_pairs" in inspect.getsource(mink.CollisionAvoidanceLimit.__init__)


def _gripper_box_at(sm, q, name, half=0.015):
    """A workpiece box of side 2 * half [m] centred on the fixed jaw at q."""
    import mujoco

    data = mujoco.MjData(sm.model)
    data.qpos[list(sm.qpos_adr)] = q
    mujoco.mj_kinematics(sm.model, data)
    c = data.geom_xpos[sm.model.geom("fixed_jaw").id]
    return Obstacle.box(name, (2 * half,) * 3, tuple(float(v) for v in c), role="workpiece")


def test_start_inside_the_workpiece_is_refused(so101):
    """The gripper may touch its workpiece only on the approach, the dwell and the
    retreat: a start with the jaw inside a workpiece part is refused like a start inside
    any obstacle."""
    sm0 = build_scene(so101, Scene())
    part = _gripper_box_at(sm0, np.zeros(5), "panel")
    sm = build_scene(so101, Scene(obstacles=(part,)))
    with pytest.raises(ObstacleError, match="start: 'panel' \\(a part of the workpiece") as info:
        plan_trajectory(sm, GraspTask(*TOP_DOWN, 0.025), q_goal=_exact_q(so101, TOP_DOWN))
    assert info.value.phase == "start" and info.value.distance_m < 0


def test_workpiece_on_the_transfer_is_avoided_or_named(so101):
    """A workpiece part across the transfer (far from the grasp) is an obstacle there:
    the plan goes round it with the clearance, or the part is named; it never passes
    through (before: the gripper swept through it and the replay said ok)."""
    q_goal = _exact_q(so101, TOP_DOWN)
    task = GraspTask(*TOP_DOWN, 0.025)
    free = plan_trajectory(build_scene(so101, Scene()), task, q_goal=q_goal)
    mid = free.phase("transfer").stop // 2
    sm0 = build_scene(so101, Scene())
    part = _gripper_box_at(sm0, free.q[mid], "housing", half=0.01)
    sm = build_scene(so101, Scene(obstacles=(part,)))
    try:
        traj = plan_trajectory(sm, task, q_goal=q_goal)
    except ObstacleError as exc:
        assert exc.obstacle == "housing" and exc.phase in ("transfer", "pre-grasp")
        return
    rep = replay(sm, traj)
    _assert_acceptance(rep)
    housing = next(c for c in rep.clearances if c.object == "housing")
    assert housing.workpiece and 5e-3 <= housing.clearance_m < rep.clearance_cap_m
    # The same as the same box given as an ordinary obstacle (it is nowhere near the
    # approach line, where the two differ).
    plain = build_scene(so101, Scene(obstacles=(dataclasses.replace(part, role="obstacle"),)))
    other = plan_trajectory(plain, task, q_goal=q_goal)
    np.testing.assert_allclose(other.q, traj.q, atol=1e-9)
    assert replay(plain, other).min_clearance_m == pytest.approx(housing.clearance_m, abs=1e-9)
