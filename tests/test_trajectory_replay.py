"""The replay measures what the joint samples do, whatever the planner believed."""

from __future__ import annotations

import dataclasses
import itertools

import mujoco
import numpy as np
import pytest

from planner.ik import solve_ik
from planner.trajectory import GraspTask, Obstacle, Scene, build_scene, plan_trajectory, replay
from planner.trajectory.replay import _CLEARANCE_RESOLUTION

RADIAL = ((0.30, 0.0, 0.15), (1.0, 0.0, 0.0))


@pytest.fixture(scope="module")
def planned(so101):
    box = Obstacle.box("block", (0.04, 0.3, 0.02), (0.36, 0.0, 0.29))
    sm = build_scene(so101, Scene(obstacles=(box,)))
    q_goal = solve_ik(so101, np.array(RADIAL[0]), np.array(RADIAL[1]), exact_position=True).q
    traj = plan_trajectory(sm, GraspTask(*RADIAL, 0.05, retreat_distance=0.03), q_goal=q_goal)
    return sm, traj


def test_deviation_matches_an_independent_fk(so101, planned):
    sm, traj = planned
    rep = replay(sm, traj, substeps=0)
    ph = traj.phase("approach")
    p, a = so101.fk_position_axis(traj.q[ph.start : ph.stop + 1])
    p_g, a_g = so101.fk_position_axis(traj.q_goal)
    rel = p - p_g
    lateral = np.linalg.norm(rel - (rel @ a_g)[:, None] * a_g, axis=1)
    assert rep.approach_max_lateral_deviation_m == pytest.approx(lateral.max(), abs=1e-12)
    angles = np.degrees(np.arccos(np.clip(a @ a_g, -1, 1)))
    assert rep.approach_max_axis_deviation_deg == pytest.approx(angles.max(), abs=1e-5)


def test_a_corrupted_approach_is_caught(planned):
    sm, traj = planned
    ph = traj.phase("approach")
    q = np.array(traj.q)
    q[ph.start + 5 : ph.stop - 5, 0] += 0.005  # pan off by 0.29 deg: ~1.3 mm sideways
    rep = replay(sm, dataclasses.replace(traj, q=q))
    assert rep.approach_max_lateral_deviation_m > 1e-3
    assert any("leaves the line" in f for f in rep.failures)
    assert rep.max_speed_ratio < 1.0  # the step is small enough for the speed limit


def test_a_jump_breaks_the_speed_limit(planned):
    sm, traj = planned
    q = np.array(traj.q)
    q[10:, 1] += 0.2  # 0.2 rad in one 1/30 s step: 6 rad/s
    rep = replay(sm, dataclasses.replace(traj, q=q))
    assert rep.max_speed_ratio > 2.0
    assert any("shoulder_lift moves at" in f for f in rep.failures)
    assert rep.status == "failed"


def test_clearance_is_the_brute_force_minimum(planned):
    sm, traj = planned
    substeps = 3
    rep = replay(sm, traj, substeps=substeps)
    # Brute force: every pair at every replayed point.
    q = np.asarray(traj.q)
    fr = np.arange(substeps + 1) / (substeps + 1)
    points = [q[i] * (1 - f) + q[i + 1] * f for i in range(len(q) - 1) for f in fr] + [q[-1]]
    data = mujoco.MjData(sm.model)
    fromto = np.empty(6)
    best_scene, best_self = np.inf, np.inf
    per_object: dict[str, float] = {}
    for qi in points:
        data.qpos[:] = qi
        mujoco.mj_kinematics(sm.model, data)
        for a, b in sm.scene_pairs:
            d = mujoco.mj_geomDistance(sm.model, data, a, b, 1.0, fromto)
            best_scene = min(best_scene, d)
            name = sm.geom_label(b)
            per_object[name] = min(per_object.get(name, np.inf), d)
        for a, b in sm.self_pairs:
            best_self = min(best_self, mujoco.mj_geomDistance(sm.model, data, a, b, 1.0, fromto))
    assert rep.points == len(points)
    assert best_scene <= rep.min_clearance_m <= best_scene + _CLEARANCE_RESOLUTION
    # Each object's closest approach, not only the overall one (capped at 50 mm).
    assert {c.object for c in rep.clearances} == set(per_object)
    for c in rep.clearances:
        best = min(per_object[c.object], rep.clearance_cap_m)
        assert best <= c.clearance_m <= best + _CLEARANCE_RESOLUTION, c
    assert rep.min_clearance.object == "block"  # the box above the transfer
    assert best_self <= rep.min_self_clearance_m <= best_self + _CLEARANCE_RESOLUTION


def test_a_collision_between_samples_is_caught(so101):
    # Two samples clear of a thin post; the straight joint-space move between them
    # sweeps the forearm through it.
    post = Obstacle.cylinder("post", 0.004, 0.4, (0.18, 0.0, 0.2))
    sm = build_scene(so101, Scene(obstacles=(post,)))
    q_goal = solve_ik(so101, np.array(RADIAL[0]), np.array(RADIAL[1]), exact_position=True).q
    base = plan_trajectory(build_scene(so101, Scene()), GraspTask(*RADIAL, 0.03), q_goal=q_goal)
    q0 = np.array(q_goal)
    q0[0] = -0.6
    q1 = np.array(q_goal)
    q1[0] = 0.6
    # Both samples clear, the middle of the sweep through the post.
    data = mujoco.MjData(sm.model)
    pairs = [(a, b) for a, b in sm.scene_pairs if sm.geom_label(b) == "post"]
    for qq in (q0, q1):
        data.qpos[:] = qq
        mujoco.mj_kinematics(sm.model, data)
        assert min(sm.distances(data, tuple(pairs))) > 0.01
    q = np.array([q0, q1, q1, q1])
    traj = dataclasses.replace(
        base,
        q=q,
        q_goal=q1,
        t=np.arange(4) * base.dt,
        phases=(
            base.phases[0].__class__("transfer", 0, 2),
            base.phases[1].__class__("approach", 2, 3),
        ),
    )
    assert replay(sm, traj, substeps=0).min_clearance_m > 0.01
    rep = replay(sm, traj, substeps=8)
    assert rep.min_clearance_m < 0.0 and rep.min_clearance.object == "post"


def test_report_to_dict_is_json_ready(planned):
    import json

    sm, traj = planned
    d = replay(sm, traj).to_dict()
    text = json.dumps(d, allow_nan=False)
    assert '"status": "ok"' in text
    for key in itertools.chain(
        ["approach_max_lateral_deviation_mm", "min_clearance_mm", "max_speed_ratio"],
        ["final_position_error_mm", "final_axis_error_deg", "meets_tolerances"],
    ):
        assert key in d


def _brute_force(sm, traj, name, substeps=3):
    """The closest approach to scene object ``name``: the rest of the arm over every
    replayed point, the gripper over the transfer's points (its ends included)."""
    q = np.asarray(traj.q)
    fr = np.arange(substeps + 1) / (substeps + 1)
    idx = [i + f for i in range(len(q) - 1) for f in fr] + [len(q) - 1.0]
    stop = traj.phase("transfer").stop
    data = mujoco.MjData(sm.model)
    fromto = np.empty(6)
    g = sm.object_geoms[name]
    best = np.inf
    for x in idx:
        i, f = int(x), x - int(x)
        data.qpos[:] = q[i] if f == 0 else q[i] * (1 - f) + q[i + 1] * f
        mujoco.mj_kinematics(sm.model, data)
        pairs = [p for p in sm.scene_pairs if p[1] == g]
        if x <= stop + 1e-9:
            pairs += [p for p in sm.contact_pairs if p[1] == g]
        for a, b in pairs:
            best = min(best, mujoco.mj_geomDistance(sm.model, data, a, b, 1.0, fromto))
    return best


def test_a_workpiece_crossed_on_the_transfer_is_caught(so101):
    """The gripper may touch its workpiece on the approach only: a plan whose transfer
    sweeps the jaws through a workpiece part fails the replay, and the part's figure is
    the true closest approach (it was the 50 mm cap), not the contact at the grasp."""
    top_down = ((0.25, 0.0, 0.05), (0.0, 0.0, -1.0))
    q_goal = solve_ik(so101, np.array(top_down[0]), np.array(top_down[1]), exact_position=True).q
    free = build_scene(so101, Scene())
    traj = plan_trajectory(free, GraspTask(*top_down, 0.025), q_goal=q_goal)
    data = mujoco.MjData(free.model)
    data.qpos[:] = traj.q[traj.phase("transfer").stop // 2]
    mujoco.mj_kinematics(free.model, data)
    c = tuple(float(v) for v in data.geom_xpos[free.model.geom("fixed_jaw").id])
    crossed = Obstacle.box("housing", (0.02, 0.02, 0.02), c, role="workpiece")
    # A part around the grasp, entered on the approach only: no failure of its own.
    held = Obstacle.cylinder("part", 0.012, 0.04, (0.25, 0.0, 0.03), role="workpiece")
    sm = build_scene(so101, Scene(obstacles=(crossed, held)))
    rep = replay(sm, traj)
    figures = {c.object: c for c in rep.clearances}
    assert figures["housing"].workpiece and figures["part"].workpiece
    assert not figures["table"].workpiece
    assert figures["housing"].clearance_m < 0 and figures["housing"].arm_geom in (
        "fixed_jaw",
        "moving_jaw",
        "gripper_body",
    )
    assert rep.min_clearance.object == "housing" and rep.status == "failed"
    assert any("'housing', a part of the workpiece" in f for f in rep.failures)
    for name in ("housing", "part"):
        best = min(_brute_force(sm, traj, name), rep.clearance_cap_m)
        assert best <= figures[name].clearance_m <= best + _CLEARANCE_RESOLUTION
    assert figures["part"].clearance_m >= 5e-3  # the grasp's contact does not count
    # Without the crossed part the same plan replays clean.
    assert replay(build_scene(so101, Scene(obstacles=(held,))), traj).passed
