"""Scene assembly: the robot and its table and obstacles in one MuJoCo model."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from planner import InputError, load_robot
from planner.trajectory import Obstacle, Scene, Table, build_scene
from planner.trajectory.scene import rpy_to_matrix


def _tool_pose(sm, q):
    data = mujoco.MjData(sm.model)
    data.qpos[:] = sm.qpos(q)
    mujoco.mj_kinematics(sm.model, data)
    return sm.tool_pose(data)


@pytest.mark.parametrize("name", ["so101", "so100", "koch", "lekiwi"])
def test_scene_model_fk_matches_chain(name):
    robot = load_robot(name)
    if name == "lekiwi":
        robot = robot.with_base_pose(0.3, -0.2, 0.7)
    sm = build_scene(
        robot, Scene(obstacles=(Obstacle.box("block", (0.05, 0.05, 0.1), (0.2, 0.1, 0.05)),))
    )
    # gripper and wheel joints frozen out; a mobile base is three joints, held still
    assert sm.model.nq == 5 + (3 if name == "lekiwi" else 0) == 5 + len(sm.base_dofs)
    np.testing.assert_allclose(sm.T_world_base, robot.T_world_base, atol=1e-12)
    for q in robot.random_configurations(30, seed=1):
        np.testing.assert_allclose(_tool_pose(sm, q), robot.fk(q), atol=1e-12)


def test_joint_limits_follow_the_robot(so101):
    robot = so101.with_limits({"wrist_flex": (-60.0, 70.0)})
    sm = build_scene(robot)
    j = sm.model.joint("wrist_flex").id
    np.testing.assert_allclose(sm.model.jnt_range[j], np.radians([-60.0, 70.0]))
    assert sm.model.jnt_limited[j]


def test_obstacles_are_placed_in_the_base_frame(lekiwi):
    robot = lekiwi.with_base_pose(0.5, 0.2, 1.0)
    box = Obstacle.box("crate", (0.1, 0.2, 0.3), (0.25, 0.05, 0.1), rpy=(0.1, -0.2, 0.3))
    cyl = Obstacle.cylinder("post", 0.02, 0.2, (0.2, -0.15, 0.1))
    sm = build_scene(robot, Scene(table=None, obstacles=(box, cyl)))
    g = sm.object_geoms["crate"]
    T = robot.T_world_base @ box.T_base_obstacle
    np.testing.assert_allclose(sm.model.geom_pos[g], T[:3, 3], atol=1e-12)
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, sm.model.geom_quat[g])
    np.testing.assert_allclose(R.reshape(3, 3), T[:3, :3], atol=1e-9)
    np.testing.assert_allclose(sm.model.geom_size[g], [0.05, 0.1, 0.15])
    c = sm.object_geoms["post"]
    np.testing.assert_allclose(sm.model.geom_size[c][:2], [0.02, 0.1])
    assert sm.geom_label(g) == "crate" and sm.is_scene_geom(c)


def test_rpy_is_the_urdf_convention():
    r, p, y = 0.3, -0.4, 1.1
    Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    Ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    Rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    np.testing.assert_allclose(rpy_to_matrix((r, p, y)), Rz @ Ry @ Rx, atol=1e-15)


def test_collision_pairs(so101):
    part = Obstacle.cylinder("part", 0.02, 0.04, (0.25, 0.0, 0.02), role="workpiece")
    sm = build_scene(so101, Scene(obstacles=(part,)))
    labels = {(sm.geom_label(a), sm.geom_label(b)) for a, b in sm.scene_pairs}
    # Every moving arm geom against the table, the pan link included.
    arm_names = {sm.geom_label(g) for g in sm.arm_geoms}
    assert {a for a, b in labels if b == "table"} == arm_names
    assert "base" not in arm_names
    # The gripper may touch the workpiece; the rest of the arm may not.
    gripper = {sm.geom_label(g) for g in sm.gripper_geoms}
    assert gripper == {"gripper_body", "fixed_jaw", "moving_jaw"}
    assert {a for a, b in labels if b == "part"} == arm_names - gripper
    # ... and only in the contact phases: outside them its pairs count like the others.
    contact = {(sm.geom_label(a), sm.geom_label(b)) for a, b in sm.contact_pairs}
    assert contact == {(g, "part") for g in gripper}
    assert sm.counted_scene_pairs("approach") == sm.scene_pairs
    assert sm.counted_scene_pairs("transfer") == sm.scene_pairs + sm.contact_pairs
    assert sm.counted_scene_pairs("start") == sm.scene_pairs + sm.contact_pairs
    # No self pair on one body or on a parent-child pair; far links are paired.
    self_labels = {frozenset((sm.geom_label(a), sm.geom_label(b))) for a, b in sm.self_pairs}
    assert frozenset(("shoulder", "upper_arm")) not in self_labels
    assert frozenset(("gripper_body", "fixed_jaw")) not in self_labels
    assert frozenset(("gripper_body", "moving_jaw")) not in self_labels
    assert frozenset(("base", "gripper_body")) in self_labels
    assert frozenset(("upper_arm", "gripper_body")) in self_labels


def test_pairs_touching_at_zero_are_not_self_pairs(koch):
    # Koch's simplified pan servo box and upper-arm capsule sit 1.4 mm apart at zero.
    sm = build_scene(koch)
    self_labels = {frozenset((sm.geom_label(a), sm.geom_label(b))) for a, b in sm.self_pairs}
    assert frozenset(("pan_servo", "upper_arm")) not in self_labels


def test_user_urdf_without_collision_geometry(reference_dir):
    robot = load_robot(reference_dir / "so101" / "so101_new_calib.urdf")
    sm = build_scene(robot)
    assert sm.model.nq == 5 and sm.tool_frame_type == "body"
    assert sm.scene_pairs == () and sm.arm_geoms == ()
    q = robot.random_configurations(5, seed=2)
    for qi in q:
        np.testing.assert_allclose(_tool_pose(sm, qi), robot.fk(qi), atol=1e-12)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: Obstacle.box("b", (0.1, -0.1, 0.1), (0, 0, 0)), "positive"),
        (lambda: Obstacle.box("b", (0.1, 0.1), (0, 0, 0)), "3 numbers"),
        (lambda: Obstacle("b", "sphere", (0.1,), (0, 0, 0)), "box' or 'cylinder"),
        (lambda: Obstacle.cylinder("", 0.1, 0.1, (0, 0, 0)), "non-empty name"),
        (lambda: Obstacle.box("b", (0.1, 0.1, 0.1), (0, float("nan"), 0)), "finite"),
        (lambda: Obstacle.box("b", (0.1, 0.1, 0.1), (0, 0, 0), role="tool"), "role"),
        (lambda: Table(size=(0.0, 1.0)), "positive"),
        (
            lambda: Scene(obstacles=(Obstacle.box("table", (0.1, 0.1, 0.1), (0, 0, 0)),)),
            "used twice",
        ),
    ],
)
def test_bad_scene_descriptions(make, match):
    with pytest.raises(InputError, match=match):
        make()
