"""Loading robots: built-ins, users' URDF/MJCF files, limit overrides, the LeKiwi base, and
every kind of bad input."""

from __future__ import annotations

import math
import re

import mujoco
import numpy as np
import pytest
from utils import URDF_WITH_FIVE_JOINTS, write_urdf

from planner import (
    BUILTIN_ROBOTS,
    JOINT_ROLES,
    ConventionNote,
    JointLimitError,
    NoToolFrame,
    PlannerError,
    RobotFileError,
    TopologyError,
    UnknownFrame,
    UnknownRobot,
    builtin_robot_names,
    fk,
    load_robot,
)

N = 10_000  # random configurations per FK comparison
POS_TOL_M = 1e-9


def _mjcf_reference(reference_dir):
    return reference_dir / "so101" / "so101_new_calib.xml"


def _urdf_reference(reference_dir):
    return reference_dir / "so101" / "so101_new_calib.urdf"


# ---------------------------------------------------------------- built-ins


def test_builtin_names():
    assert builtin_robot_names() == ("so101", "so100", "koch", "lekiwi")
    assert set(BUILTIN_ROBOTS) == set(builtin_robot_names())


@pytest.mark.parametrize("name", ["so101", "so100", "koch"])
def test_builtins_use_lerobot_names_and_middle_zero(name, request):
    robot = request.getfixturevalue(name)
    assert robot.joint_names == JOINT_ROLES
    assert robot.name == name
    assert robot.source == f"builtin:{name}"
    assert robot.tool_frame == "tool"
    assert robot.base_pose is None
    assert np.abs(robot.T_world_base - np.eye(4)).max() == 0.0
    # LeRobot's degree-mode zero is the middle of the range, except SO-101's wrist_roll,
    # whose reference range is itself off-centre (-2.74385 .. 2.84121 rad).
    middle = (robot.lower + robot.upper) / 2
    if name == "so101":
        middle[4] -= (2.84121 - 2.74385) / 2
    assert np.abs(middle).max() <= 1e-12


def test_builtin_travel_matches_reference_figures(so101, so100):
    """Travel widths from reference/README.md [deg], rounded as there."""
    assert np.round(np.degrees(so101.upper - so101.lower)).tolist() == [220, 200, 194, 190, 320]
    assert np.round(np.degrees(so100.upper - so100.lower)).tolist() == [229, 201, 180, 212, 360]


def test_random_configurations_inside_limits(koch):
    q = koch.random_configurations(1000, seed=3)
    assert q.shape == (1000, 5)
    assert koch.within_limits(q).all()
    assert np.array_equal(q, koch.random_configurations(1000, seed=3))
    assert not koch.within_limits(koch.upper + 1e-6)
    assert koch.within_limits(koch.upper + 1e-10)  # inside the 1e-9 rad default tolerance


def test_joint_index_by_name_or_role(lekiwi):
    assert lekiwi.joint_index("arm_elbow_flex") == 2
    assert lekiwi.joint_index("elbow_flex") == 2
    with pytest.raises(JointLimitError, match="joints are: arm_shoulder_pan"):
        lekiwi.joint_index("elbow")


# ---------------------------------------------------------------- users' files


def test_reference_urdf_gives_builtin_fk(so101, reference_dir):
    robot = load_robot(_urdf_reference(reference_dir), tool_frame="gripper_frame_link")
    assert robot.joint_names == JOINT_ROLES
    assert robot.base_frame == "base_link"
    assert robot.name == "so101_new_calib"
    assert np.abs(robot.lower - so101.lower).max() <= 1e-12
    assert np.abs(robot.upper - so101.upper).max() <= 1e-12
    q = so101.random_configurations(N, seed=10)
    T, T_builtin = fk(robot.chain, q), fk(so101.chain, q)
    assert np.abs(T[:, :3, 3] - T_builtin[:, :3, 3]).max() <= POS_TOL_M
    assert np.abs(T[:, :3, :3] - T_builtin[:, :3, :3]).max() <= 1e-9


def test_reference_urdf_default_tool_frame(reference_dir):
    robot = load_robot(str(_urdf_reference(reference_dir)))
    assert robot.tool_frame == "gripper_frame_link"


def _snap_rpy(text: str) -> str:
    """Replace rpy angles within 1e-4 rad of a multiple of pi/2 by the exact multiple."""

    def snap(match: re.Match) -> str:
        out = []
        for v in (float(x) for x in match.group(1).split()):
            k = round(v / (math.pi / 2))
            out.append(repr(k * math.pi / 2) if abs(v - k * math.pi / 2) < 1e-4 else repr(v))
        return f'rpy="{" ".join(out)}"'

    return re.sub(r'rpy="([^"]*)"', snap, text)


def test_reference_mjcf_loads_without_its_meshes(so101, reference_dir, tmp_path):
    """The MJCF reference names mesh files that are absent; the loader strips them.

    It is the same arm, but it was exported with exact right angles where the URDF writes
    rpy values rounded to 1.5708 and 3.14159 (3.7e-6 and 2.7e-6 rad off): the tool points
    agree to 1e-9 m with the URDF once those values are exact, and to 1e-5 m with the
    rounded URDF the built-in so101 follows. Its site 'gripperframe' has the approach
    axis along x where gripper_frame_link has it along z: with tool_axis x the planner's
    tool frame is gripper_frame_link's, jaw line included.
    """
    mjcf = load_robot(_mjcf_reference(reference_dir), tool_frame="gripperframe", tool_axis="x")
    assert mjcf.joint_names == JOINT_ROLES
    assert mjcf.base_frame == "base"
    snapped = tmp_path / "so101_exact_angles.urdf"
    snapped.write_text(_snap_rpy(_urdf_reference(reference_dir).read_text()))
    exact = load_robot(snapped, tool_frame="gripper_frame_link")

    q = so101.random_configurations(N, seed=11)
    T_mj, T_exact, T_builtin = fk(mjcf.chain, q), fk(exact.chain, q), fk(so101.chain, q)
    assert np.abs(T_mj[:, :3, 3] - T_exact[:, :3, 3]).max() <= POS_TOL_M
    assert np.abs(T_mj[:, :3, 2] - T_exact[:, :3, 2]).max() <= 1e-9
    # the jaw line: within the rounding of the MJCF's six-digit quaternions (1.5e-8)
    assert np.abs(T_mj[:, :3, :3] - T_exact[:, :3, :3]).max() <= 1e-7
    assert np.abs(T_mj[:, :3, 3] - T_builtin[:, :3, 3]).max() <= 1e-5
    assert np.abs(T_mj[:, :3, :3] - T_builtin[:, :3, :3]).max() <= 5e-5
    assert np.abs(mjcf.lower - so101.lower).max() <= 1e-5  # the URDF's 6-digit limits


def test_mjcf_loader_strips_meshes_from_a_copy(reference_dir):
    """Loading must not edit the user's file."""
    path = _mjcf_reference(reference_dir)
    before = path.read_bytes()
    robot = load_robot(path, tool_frame="gripperframe", tool_axis="x")
    assert path.read_bytes() == before
    assert all(robot.model.geom_type != mujoco.mjtGeom.mjGEOM_MESH)


def test_own_urdf_joints_get_lerobot_names_by_their_place(tmp_path):
    with pytest.warns(ConventionNote, match="by their place in the chain .*: pan = shoulder_pan, "):
        robot = load_robot(write_urdf(tmp_path / "toy.urdf"), tool_frame="tool")
    assert robot.joint_names == JOINT_ROLES
    assert robot.conventions.file_joint_names == ("pan", "lift", "elbow", "wrist", "roll")
    assert robot.joint_index("elbow") == 2  # the file's names still name the joints
    # the toy arm at zero: tool 0.05 + 0.05 up, 0.1 + 0.1 + 0.03 + 0.05 out, approach +x
    T = fk(robot.chain, np.zeros(5))
    assert np.abs(T[:3, 3] - [0.28, 0.0, 0.1]).max() <= 1e-12
    assert np.abs(T[:3, 2] - [1.0, 0.0, 0.0]).max() <= 1e-12


# ---------------------------------------------------------------- limit overrides


def test_limit_overrides_in_lerobot_degrees(so101):
    robot = so101.with_limits({"wrist_flex": (-80, 70), "shoulder_pan": (-45.5, 45.5)})
    assert robot.lower[3] == pytest.approx(math.radians(-80), abs=1e-15)
    assert robot.upper[3] == pytest.approx(math.radians(70), abs=1e-15)
    assert robot.upper[0] == pytest.approx(math.radians(45.5), abs=1e-15)
    assert robot.lower[1:3].tolist() == so101.lower[1:3].tolist()  # the others unchanged
    assert so101.upper[3] == pytest.approx(1.65806, abs=1e-12)  # the original untouched
    via_load = load_robot("so101", limits={"wrist_flex": (-80, 70), "shoulder_pan": (-45.5, 45.5)})
    assert np.array_equal(via_load.lower, robot.lower)
    assert np.array_equal(via_load.upper, robot.upper)


@pytest.mark.parametrize(
    ("limits", "match"),
    [
        ({"elbow_flex": (30, -30)}, "min 30 deg must be below max -30 deg"),
        ({"elbow_flex": (10, 10)}, "must be below"),
        ({"elbow_flex": (-200, 200)}, "at most 360 deg"),
        ({"elbow_flex": (0, float("nan"))}, "must be finite"),
        ({"elbow_flex": (1,)}, "two numbers"),
        ({"elbow": (-10, 10)}, "unknown joint 'elbow'.*joints are: shoulder_pan"),
        # beyond a turn from zero, or wholly outside the joint's range on the model
        ({"wrist_roll": (-720, -360)}, "beyond a full turn"),
        ({"wrist_roll": (400, 500)}, "beyond a full turn"),
        ({"shoulder_pan": (179, 181)}, r"wholly outside the joint's range.*-110\.0\.\.110\.0"),
    ],
)
def test_bad_limit_overrides(so101, limits, match):
    with pytest.raises(JointLimitError, match=match):
        so101.with_limits(limits)
    with pytest.raises(JointLimitError, match=match):
        load_robot("so101", limits=limits)


def test_file_limits_min_above_max(tmp_path):
    bad = URDF_WITH_FIVE_JOINTS.replace(
        'name="elbow" type="revolute"><origin xyz="0.1 0 0"/><parent link="l2"/>\n'
        '    <child link="l3"/><axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5"',
        'name="elbow" type="revolute"><origin xyz="0.1 0 0"/><parent link="l2"/>\n'
        '    <child link="l3"/><axis xyz="0 1 0"/><limit lower="1.5" upper="-1.5"',
    )
    assert bad != URDF_WITH_FIVE_JOINTS
    with pytest.raises(JointLimitError, match="joint 'elbow' has its lower limit 1.5 above"):
        load_robot(write_urdf(tmp_path / "bad.urdf", bad), tool_frame="tool")


def test_file_limits_min_above_max_mjcf(tmp_path, reference_dir):
    text = _mjcf_reference(reference_dir).read_text()
    bad = text.replace('range="-1.69 1.69"', 'range="1.69 -1.69"')
    assert bad != text
    path = tmp_path / "bad.xml"
    path.write_text(bad)
    with pytest.raises(JointLimitError, match="joint 'elbow_flex' has its lower limit 1.69 above"):
        load_robot(path, tool_frame="gripperframe")


def test_file_limits_equal_on_an_arm_joint(tmp_path):
    locked = URDF_WITH_FIVE_JOINTS.replace('lower="-3" upper="3"', 'lower="0" upper="0"')
    assert locked != URDF_WITH_FIVE_JOINTS
    with pytest.raises(JointLimitError, match="joint 'roll' has equal lower and upper"):
        load_robot(write_urdf(tmp_path / "locked.urdf", locked), tool_frame="tool")


# ---------------------------------------------------------------- bad input


def _not_five_revolute(kind: str) -> str:
    if kind == "four joints":  # the roll joint made fixed
        return URDF_WITH_FIVE_JOINTS.replace(
            'name="roll" type="revolute"', 'name="roll" type="fixed"'
        )
    if kind == "prismatic":
        return URDF_WITH_FIVE_JOINTS.replace(
            'name="elbow" type="revolute"', 'name="elbow" type="prismatic"'
        )
    raise ValueError(kind)


@pytest.mark.parametrize(
    ("kind", "match"),
    [
        ("four joints", r"has 4 revolute joints \(pan, lift, elbow, wrist\).*exactly five"),
        ("prismatic", "joint 'elbow' .* slide joint; the planner needs five revolute"),
    ],
)
def test_chain_not_five_revolute_joints(tmp_path, kind, match):
    path = write_urdf(tmp_path / "arm.urdf", _not_five_revolute(kind))
    with pytest.raises(TopologyError, match=match):
        load_robot(path, tool_frame="tool")


def test_six_joint_chain_to_the_moving_jaw(reference_dir):
    with pytest.raises(TopologyError, match="has 6 revolute joints"):
        load_robot(_urdf_reference(reference_dir), tool_frame="moving_jaw_so101_v1_link")


def test_missing_file(tmp_path):
    with pytest.raises(RobotFileError, match="robot file not found: .*nothing.urdf"):
        load_robot(tmp_path / "nothing.urdf")


def test_directory_is_not_a_file(tmp_path):
    with pytest.raises(RobotFileError, match="not a regular file"):
        load_robot(tmp_path)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("<robot name='x'><link name='a'></robot>", "malformed XML"),
        ("", "malformed XML"),
        ("<scene/>", r"neither <robot> \(URDF\) nor <mujoco> \(MJCF\)"),
        (
            '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY e "x">]><robot name="&e;"/>',
            "DTD, entities",
        ),
    ],
)
def test_malformed_xml(tmp_path, text, match):
    path = tmp_path / "broken.urdf"
    path.write_text(text)
    with pytest.raises(RobotFileError, match=match):
        load_robot(path)


def test_unknown_tool_frame_lists_the_frames(reference_dir):
    with pytest.raises(UnknownFrame) as info:
        load_robot(_urdf_reference(reference_dir), tool_frame="gripper_tip")
    message = str(info.value)
    assert "unknown frame 'gripper_tip'" in message
    for frame in ("base_link", "wrist_link", "gripper_link", "gripper_frame_link"):
        assert frame in message
    assert "gripper_frame_link" in info.value.known


def test_no_tool_frame_guessable(tmp_path):
    text = URDF_WITH_FIVE_JOINTS.replace('"tool"', '"flange"')
    with pytest.raises(NoToolFrame, match="no tool frame given.*frames in .*arm.urdf: .*flange"):
        load_robot(write_urdf(tmp_path / "arm.urdf", text))


def test_unknown_builtin_tool_frame():
    with pytest.raises(UnknownFrame, match="frames there are: .*tool"):
        load_robot("so101", tool_frame="flange")


def test_unknown_robot_name():
    with pytest.raises(
        UnknownRobot,
        match=r"unknown robot 'so102' \(did you mean 'so101'\?\); built-in robots are: so101",
    ):
        load_robot("so102")
    with pytest.raises(UnknownRobot, match="unknown robot 'ur5'; built-in robots are: so101"):
        load_robot("ur5")


def test_every_error_is_one_line_and_a_planner_error(tmp_path):
    cases = [
        lambda: load_robot("so102"),
        lambda: load_robot(tmp_path / "none.urdf"),
        lambda: load_robot(write_urdf(tmp_path / "a.urdf", _not_five_revolute("prismatic"))),
    ]
    for case in cases:
        with pytest.raises(PlannerError) as info:
            case()
        assert "\n" not in str(info.value)


# ---------------------------------------------------------------- LeKiwi


def test_lekiwi_arm_is_the_so101(lekiwi, so101):
    assert lekiwi.joint_names == tuple(f"arm_{n}" for n in JOINT_ROLES)
    assert lekiwi.base_frame == "arm_base_link"
    assert np.array_equal(lekiwi.lower, so101.lower)
    assert np.array_equal(lekiwi.upper, so101.upper)
    q = so101.random_configurations(N, seed=20)
    assert np.abs(fk(lekiwi.chain, q) - fk(so101.chain, q)).max() <= 1e-12


def test_lekiwi_arm_mount(lekiwi):
    """Pan axis 0.067 m forward of the base centre, pan joint 0.1518 m above the floor."""
    assert lekiwi.base_pose == (0.0, 0.0, 0.0)
    T0 = lekiwi.T_world_base
    assert np.abs(T0[:3, :3] - np.eye(3)).max() <= 1e-15
    p_pan = T0[:3, 3] + [0.0388353, 0.0, 0.0624]
    assert p_pan[0] == pytest.approx(0.067, abs=1e-6)
    assert p_pan[1] == pytest.approx(0.0, abs=1e-12)
    assert p_pan[2] == pytest.approx(0.1518, abs=1e-6)


@pytest.mark.parametrize("pose", [(0.5, -0.2, 0.0), (0.0, 0.0, math.pi / 2), (-1.3, 0.4, -2.5)])
def test_lekiwi_base_pose(lekiwi, pose):
    x, y, yaw = pose
    moved = lekiwi.with_base_pose(x, y, yaw)
    assert moved.base_pose == pose
    assert lekiwi.base_pose == (0.0, 0.0, 0.0)  # the original untouched
    T_world_lekiwi = np.eye(4)
    T_world_lekiwi[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
    T_world_lekiwi[:2, 3] = [x, y]
    expected = T_world_lekiwi @ lekiwi.T_world_base  # T_lekiwi_armbase at the origin pose
    assert np.abs(moved.T_world_base - expected).max() <= 1e-12

    # MuJoCo's own FK of the moved model, at a random arm configuration
    q = lekiwi.random_configurations(1, seed=21)[0]
    data = mujoco.MjData(moved.model)
    data.qpos[list(moved.chain.qpos_adr)] = q
    mujoco.mj_kinematics(moved.model, data)
    bid = moved.model.body("arm_base_link").id
    assert np.abs(data.xpos[bid] - moved.T_world_base[:3, 3]).max() <= 1e-12
    assert np.abs(data.xmat[bid].reshape(3, 3) - moved.T_world_base[:3, :3]).max() <= 1e-12
    sid = moved.model.site(moved.tool_frame).id
    p_world = moved.T_world_base @ np.append(fk(moved.chain, q)[:3, 3], 1.0)
    assert np.abs(data.site_xpos[sid] - p_world[:3]).max() <= 1e-12
    # via load_robot too
    loaded = load_robot("lekiwi", base_pose=pose)
    assert np.abs(loaded.T_world_base - expected).max() <= 1e-12


def test_base_pose_needs_a_mobile_base(so101, lekiwi):
    with pytest.raises(TopologyError, match="has no mobile base"):
        so101.with_base_pose(0.1, 0.0, 0.0)
    with pytest.raises(JointLimitError, match="yaw must be finite"):
        lekiwi.with_base_pose(0.0, 0.0, float("inf"))


def test_a_joint_named_twice_is_refused():
    """A LeKiwi joint by its role and by its prefixed name: the last one used to win."""
    lekiwi = load_robot("lekiwi")
    limits = {"shoulder_pan": (-5.0, 5.0), "arm_shoulder_pan": (-100.0, 100.0)}
    with pytest.raises(
        JointLimitError, match="given twice, as 'shoulder_pan' and 'arm_shoulder_pan'"
    ):
        lekiwi.with_limits(limits)
    narrow = lekiwi.with_limits({"arm_shoulder_pan": (-5.0, 5.0)})
    assert math.degrees(narrow.upper[0]) == pytest.approx(5.0, abs=1e-12)


@pytest.mark.parametrize(
    "pose, words",
    [
        ((0.5, 0.2, -89.9), "yaw -89.9 is more than a turn in radians"),  # planner base's degrees
        ((500.0, 200.0, 0.3), "are these millimetres? (0.5 0.2 in metres)"),
        ((1.0, 2.0), "base_pose must be three numbers"),
    ],
)
def test_a_base_pose_in_other_units_is_refused(pose, words):
    """load_robot's base_pose is (x [m], y [m], yaw [rad]): planner base prints the yaw in
    degrees, and its -89.9 read as radians turned the base by -110.9 deg without a word."""
    with pytest.raises(JointLimitError) as e:
        load_robot("lekiwi", base_pose=pose)
    assert words in str(e.value) and "\n" not in str(e.value)
    assert load_robot("lekiwi", base_pose=(0.5, 0.2, -1.569)).base_pose == (0.5, 0.2, -1.569)
