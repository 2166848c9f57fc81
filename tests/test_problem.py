"""Problem files: the shipped library loads, targets resolve into the base frame, and every
kind of bad input gives one line naming the file and the key."""

from __future__ import annotations

import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from planner import PlannerError, ProblemFileError
from planner.problem import load_problem, parse_problem, resolve_targets, robot_for

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
SHIPPED = sorted(PROBLEMS.glob("*.toml"))
TOL = 1e-12  # [m] and unit-vector components: resolution is a few exact products

GOOD = """\
robot = "so101"

[[targets]]
name = "grasp"
point = [0.25, 0.0, 0.02]
approach = { kind = "axis", axis = [1.0, 0.0, 0.0] }
tolerance_deg = 5.0
tolerance_mm = 3.0
"""


def write(tmp_path: Path, text: str, name: str = "task.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def error_of(path: Path) -> str:
    """The message of the ProblemFileError that loading ``path`` raises (one line)."""
    with pytest.raises(ProblemFileError) as info:
        load_problem(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: ")
    return message


# --------------------------------------------------------------------------- library


def test_the_library_is_there():
    names = {p.stem for p in SHIPPED}
    for task in (
        "pick_cube_into_bin",
        "stack_blocks",
        "marker_in_cup",
        "mug_handle_toward_base",
        "mug_handle_sideways",
        "usb_socket_facing_arm",
        "usb_socket_side_wall",
        "door_handle_facing_arm",
        "valve_tangential",
        "bottle_cap_upright",
        "wipe_radial_wall",
        "fold_cloth",
        "fix_placement_usb_side_socket",
        "fix_turntable_mug_sideways",
        "fix_lekiwi_valve",
        "fix_lekiwi_wall_socket",
        "fix_lekiwi_around_sofa",
        "fix_lekiwi_tight_socket",
    ):
        assert task in names


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_file_loads_and_resolves(path):
    problem = load_problem(path)
    assert problem.source == str(path)
    assert problem.description
    robot = robot_for(problem)
    targets = resolve_targets(problem, robot)
    assert [t.name for t in targets] == [t.name for t in problem.targets]
    for t in targets:
        assert t.point.shape == (3,) and np.all(np.isfinite(t.point))
        for v in (t.approach.axis, t.approach.centre):
            assert abs(np.linalg.norm(v) - 1.0) < 1e-12
        if t.approach.jaw is not None:
            assert abs(t.approach.jaw @ t.approach.axis) < 1e-12
        assert 0 < t.tolerance_deg < 180 and t.tolerance_mm > 0
        # on the desk in front of the arm: 0.1 to 0.4 m from the pan axis, above the table
        # (a part held by a helper arm starts where the helper's start pose holds it)
        r = math.hypot(t.point[0] - 0.0388, t.point[1])
        assert 0.10 < r < 0.40 or problem.scene.mobile_base is not None or problem.helper_arm
        assert t.point[2] >= -1e-9 or problem.scene.mobile_base is not None


def test_shipped_files_state_no_verdicts():
    for path in SHIPPED:
        text = path.read_text().lower()
        for word in ("verdict", "works", "marginal", "impossible"):
            assert word not in text, f"{path.name} mentions {word!r}"


def test_fix_files_are_marked_and_carry_their_freedom():
    placement = load_problem(PROBLEMS / "fix_placement_usb_side_socket.toml")
    assert placement.workpieces["hub"].placement is not None
    turntable = load_problem(PROBLEMS / "fix_turntable_mug_sideways.toml")
    assert turntable.scene.turntable is not None
    assert turntable.scene.turntable.carries == ("mug",)
    for name in (
        "fix_lekiwi_valve",
        "fix_lekiwi_wall_socket",
        "fix_lekiwi_around_sofa",
        "fix_lekiwi_tight_socket",
    ):
        p = load_problem(PROBLEMS / f"{name}.toml")
        assert p.robot.name == "lekiwi"
        assert p.scene.mobile_base is not None and p.scene.mobile_base.odometry_std is not None
        assert all(t.frame == "world" for t in p.targets)
    for path in PROBLEMS.glob("fix_*.toml"):
        assert path.read_text().startswith("# A fix to find")


def test_readme_example_loads(tmp_path):
    readme = (PROBLEMS / "README.md").read_text()
    blocks = re.findall(r"```toml\n(.*?)```", readme, flags=re.S)
    assert blocks, "problems/README.md has no toml example"
    problem = load_problem(write(tmp_path, blocks[0]))
    robot = robot_for(problem)
    assert math.degrees(robot.upper[0]) == pytest.approx(100.0, abs=1e-9)
    (t,) = resolve_targets(problem, robot)
    assert t.approach.kind == "axis" and t.approach.jaw is not None


# --------------------------------------------------------------------------- resolution


def _rz(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_workpiece_frame_resolves_by_its_pose(tmp_path):
    path = write(
        tmp_path,
        """\
robot = "so101"

[workpieces.fixture]
x = 0.30
y = 0.10
yaw_deg = 90.0

[[targets]]
name = "side"
frame = "fixture"
point = [0.05, 0.0, 0.03]
approach = { kind = "axis", axis = [2.0, 0.0, 0.0], jaw = [0.0, 0.0, 1.0] }
tolerance_deg = 5.0
tolerance_mm = 3.0

[[targets]]
name = "general"
frame = "fixture"
point = [0.01, -0.02, 0.04]
approach = { kind = "symmetric", axis = [1.0, 0.0, -1.0], about = [0.0, 1.0, 0.0] }
tolerance_deg = 5.0
tolerance_mm = 3.0

[[targets]]
name = "down"
frame = "fixture"
point = [0.0, 0.0, 0.0]
approach = { kind = "vertical_any_yaw" }
tolerance_deg = 5.0
tolerance_mm = 3.0

[scene.table]
height = 0.02
""",
    )
    problem = load_problem(path)
    side, general, down = resolve_targets(problem)
    # yaw 90 deg: the fixture's x is the base's y; origin on the table top (z = 0.02)
    np.testing.assert_allclose(side.point, [0.30, 0.15, 0.05], atol=TOL)
    np.testing.assert_allclose(side.approach.axis, [0.0, 1.0, 0.0], atol=TOL)
    np.testing.assert_allclose(side.approach.jaw, [0.0, 0.0, 1.0], atol=TOL)
    expected_T = np.eye(4)
    expected_T[:3, :3] = _rz(90.0)
    expected_T[:3, 3] = [0.30, 0.10, 0.02]
    np.testing.assert_allclose(side.T_base_frame, expected_T, atol=TOL)
    # a general point and a symmetric set: rotated and translated the same way
    np.testing.assert_allclose(
        general.point, _rz(90.0) @ [0.01, -0.02, 0.04] + [0.30, 0.10, 0.02], atol=TOL
    )
    np.testing.assert_allclose(
        general.approach.axis, _rz(90.0) @ (np.array([1.0, 0.0, -1.0]) / math.sqrt(2)), atol=TOL
    )
    np.testing.assert_allclose(general.approach.centre, [-1.0, 0.0, 0.0], atol=TOL)
    assert general.approach.min_angle_rad == pytest.approx(math.pi / 2, abs=1e-12)
    assert general.approach.max_angle_rad == pytest.approx(math.pi / 2, abs=1e-12)
    np.testing.assert_allclose(down.approach.axis, [0.0, 0.0, -1.0], atol=TOL)
    assert down.approach.roll_free


def test_workpiece_pose_override_and_other_yaw():
    problem = parse_problem(
        {
            "robot": "so101",
            "workpieces": {"w": {"x": 0.2, "y": -0.1, "yaw_deg": 30.0, "z": 0.01}},
            "targets": [
                {
                    "name": "t",
                    "frame": "w",
                    "point": [0.1, 0.0, 0.0],
                    "approach": {"kind": "axis_free_roll", "axis": [0.0, 1.0, 0.0]},
                    "tolerance_deg": 5.0,
                    "tolerance_mm": 3.0,
                }
            ],
        }
    )
    (t,) = resolve_targets(problem)
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    np.testing.assert_allclose(t.point, [0.2 + 0.1 * c, -0.1 + 0.1 * s, 0.01], atol=TOL)
    np.testing.assert_allclose(t.approach.axis, [-s, c, 0.0], atol=TOL)
    (moved,) = resolve_targets(problem, workpiece_poses={"w": (0.3, 0.0, math.pi)})
    np.testing.assert_allclose(moved.point, [0.2, 0.0, 0.01], atol=TOL)
    np.testing.assert_allclose(moved.approach.axis, [0.0, -1.0, 0.0], atol=TOL)
    with pytest.raises(PlannerError, match="no workpiece 'v'"):
        resolve_targets(problem, workpiece_poses={"v": (0.0, 0.0, 0.0)})


def test_world_frame_with_a_mobile_base():
    problem = parse_problem(
        {
            "robot": "lekiwi",
            "scene": {"mobile_base": {"x": 1.0, "y": 2.0, "yaw_deg": 90.0}},
            "targets": [
                {
                    "name": "t",
                    "frame": "world",
                    "point": [1.0, 2.3, 0.2],
                    "approach": {"kind": "axis", "axis": [0.0, 1.0, 0.0]},
                    "tolerance_deg": 5.0,
                    "tolerance_mm": 3.0,
                }
            ],
        }
    )
    robot = robot_for(problem)
    assert robot.base_pose == pytest.approx((1.0, 2.0, math.pi / 2), abs=1e-12)
    (t,) = resolve_targets(problem, robot)
    # 0.3 m ahead of the base centre, 0.2 m up; the arm's base link sits 0.0281647 m ahead
    # of the centre and 0.0894 m above the floor (planner/model/builtin/lekiwi.xml, arm_mount)
    np.testing.assert_allclose(t.point, [0.3 - 0.0281647, 0.0, 0.2 - 0.0894], atol=1e-9)
    np.testing.assert_allclose(t.approach.axis, [1.0, 0.0, 0.0], atol=1e-9)


def test_approach_sets_measure_distance_and_turn_the_jaw():
    problem = parse_problem(
        {
            "robot": "so101",
            "targets": [
                {
                    "name": "cone",
                    "point": [0.2, 0.0, 0.0],
                    "approach": {"kind": "cone", "axis": [0, 0, -1], "half_angle_deg": 20.0},
                    "tolerance_deg": 5.0,
                    "tolerance_mm": 3.0,
                },
                {
                    "name": "cup",
                    "point": [0.2, 0.0, 0.1],
                    "approach": {
                        "kind": "symmetric",
                        "axis": [1, 0, 0],
                        "about": [0, 0, 1],
                        "jaw": [0, 1, 0],
                    },
                    "tolerance_deg": 5.0,
                    "tolerance_mm": 3.0,
                },
            ],
        }
    )
    cone, cup = resolve_targets(problem)
    tilted = np.array([math.sin(math.radians(30)), 0.0, -math.cos(math.radians(30))])
    assert math.degrees(cone.approach.error(tilted)) == pytest.approx(10.0, abs=1e-9)
    assert cone.approach.error(np.array([0.0, 0.0, -1.0])) == pytest.approx(0.0, abs=1e-12)
    # every horizontal axis is in the cup's set, and the jaw turns with it
    sideways = np.array([0.0, 1.0, 0.0])
    assert cup.approach.error(sideways) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(cup.approach.jaw_for(sideways), [-1.0, 0.0, 0.0], atol=1e-12)
    assert math.degrees(cup.approach.error(np.array([0.0, 0.0, -1.0]))) == pytest.approx(
        90.0, abs=1e-9
    )


def test_turntable_carries_poses_and_sets_height():
    problem = parse_problem(
        {
            "robot": "so101",
            "workpieces": {"mug": {"x": 0.35, "y": 0.05, "yaw_deg": 90.0}},
            "targets": [
                {
                    "name": "t",
                    "frame": "mug",
                    "point": [0.0, 0.0, 0.0],
                    "approach": {"kind": "vertical_any_yaw"},
                    "tolerance_deg": 5.0,
                    "tolerance_mm": 3.0,
                }
            ],
            "scene": {
                "turntable": {
                    "centre": [0.35, 0.0],
                    "radius": 0.1,
                    "height": 0.015,
                    "angle_deg": 10.0,
                    "range_deg": [-90.0, 90.0],
                    "carries": ["mug"],
                }
            },
        }
    )
    (t,) = resolve_targets(problem)
    np.testing.assert_allclose(t.point, [0.35, 0.05, 0.015], atol=TOL)
    x, y, yaw = problem.scene.turntable.carry(0.35, 0.05, math.pi / 2, angle_deg=100.0)
    assert (x, y, yaw) == pytest.approx((0.30, 0.0, math.pi), abs=1e-12)


def test_problems_are_frozen():
    problem = load_problem(SHIPPED[0])
    with pytest.raises(ValidationError):
        problem.targets[0].tolerance_mm = 1.0  # type: ignore[misc]


def test_urdf_robot_relative_to_the_file(tmp_path, reference_dir):
    sub = tmp_path / "cell"
    sub.mkdir()
    shutil.copy(reference_dir / "so101" / "so101_new_calib.urdf", sub / "arm.urdf")
    text = GOOD.replace(
        'robot = "so101"', 'robot = { urdf = "arm.urdf", tool_frame = "gripper_frame_link" }'
    )
    problem = load_problem(write(sub, text))
    assert problem.robot.urdf == sub / "arm.urdf"
    robot = robot_for(problem)
    assert robot.tool_frame == "gripper_frame_link"
    bad = write(sub, text.replace("gripper_frame_link", "gripper_frame"), "bad.toml")
    with pytest.raises(ProblemFileError, match=r"bad\.toml: robot: unknown frame 'gripper_frame'"):
        robot_for(load_problem(bad))


# --------------------------------------------------------------------------- bad input


def test_missing_and_unreadable_files(tmp_path):
    assert error_of(tmp_path / "nope.toml").endswith("no such file")
    assert "not a regular file" in error_of(tmp_path)
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"robot = \xff\xfe\n")
    assert "not UTF-8" in error_of(binary)


def test_malformed_toml(tmp_path):
    message = error_of(write(tmp_path, 'robot = "so101"\n[[targets]\nname = "x"\n'))
    assert "malformed TOML" in message and "(at line 2, column" in message
    message = error_of(write(tmp_path, 'robot = "so101"\ntargets = [1, 2\n'))
    assert "malformed TOML: Unclosed array" in message


def test_duplicate_key_is_malformed_toml(tmp_path):
    message = error_of(write(tmp_path, 'robot = "koch"\n' + GOOD))
    assert "malformed TOML" in message


@pytest.mark.parametrize(
    ("drop", "key", "words"),
    [
        ('robot = "so101"\n', "robot", "built-in robot name"),
        ("tolerance_mm = 3.0\n", "targets[0].tolerance_mm", "millimetres"),
        ("tolerance_deg = 5.0\n", "targets[0].tolerance_deg", "degrees"),
        ("point = [0.25, 0.0, 0.02]\n", "targets[0].point", "metres"),
        ('name = "grasp"\n', "targets[0].name", "name"),
    ],
)
def test_missing_keys(tmp_path, drop, key, words):
    message = error_of(write(tmp_path, GOOD.replace(drop, "")))
    assert f": {key}: missing required key" in message
    assert words in message


def test_missing_targets(tmp_path):
    message = error_of(write(tmp_path, 'robot = "so101"\n'))
    assert ": targets: missing required key" in message and "[[targets]]" in message
    message = error_of(write(tmp_path, 'robot = "so101"\ntargets = []\n'))
    assert ": targets: expected at least 1 entry, got 0" in message


def test_missing_approach_key_for_its_kind(tmp_path):
    text = GOOD.replace('kind = "axis", axis = [1.0, 0.0, 0.0]', 'kind = "cone", axis = [1, 0, 0]')
    message = error_of(write(tmp_path, text))
    assert ": targets[0].approach.half_angle_deg: missing" in message
    assert "needs axis and half_angle_deg" in message


@pytest.mark.parametrize(
    ("old", "new", "key", "suggestion"),
    [
        ("tolerance_deg = 5.0", "tolerence_deg = 5.0", "targets[0].tolerence_deg", "tolerance_deg"),
        ("axis = [1.0", "axes = [1.0", "targets[0].approach.axes", "axis"),
        ('robot = "so101"', 'robot = "so101"\ndescripton = "x"', "descripton", "description"),
        ('robot = "so101"', 'robot = "so101"\n[scene.tabel]\nheight = 0.0', "scene.tabel", "table"),
    ],
)
def test_unknown_keys_with_a_suggestion(tmp_path, old, new, key, suggestion):
    message = error_of(write(tmp_path, GOOD.replace(old, new, 1)))
    assert f": {key}: unknown key (did you mean {suggestion!r}?)" in message
    assert "keys here:" in message


def test_unknown_key_without_a_near_miss(tmp_path):
    message = error_of(write(tmp_path, GOOD + "colour = 3\n"))
    assert ": targets[0].colour: unknown key; keys here: name, point, frame" in message
    assert "did you mean" not in message


@pytest.mark.parametrize(
    ("old", "new", "key", "words"),
    [
        (
            "point = [0.25, 0.0, 0.02]",
            'point = [0.25, "0", 0.02]',
            "targets[0].point[1]",
            'expected a number, got "0"',
        ),
        (
            "point = [0.25, 0.0, 0.02]",
            "point = [0.25, 0.0]",
            "targets[0].point",
            "expected 3 numbers [x, y, z], got 2 values",
        ),
        (
            "point = [0.25, 0.0, 0.02]",
            "point = 0.25",
            "targets[0].point",
            "expected 3 numbers [x, y, z], got 0.25",
        ),
        (
            "tolerance_mm = 3.0",
            "tolerance_mm = true",
            "targets[0].tolerance_mm",
            "expected a number, got true",
        ),
        (
            "tolerance_mm = 3.0",
            'tolerance_mm = "3"',
            "targets[0].tolerance_mm",
            'expected a number, got "3"',
        ),
        ('name = "grasp"', "name = 7", "targets[0].name", "expected a string, got 7"),
        ('name = "grasp"', 'name = "a grasp"', "targets[0].name", "expected a name of letters"),
        (
            'name = "grasp"',
            'name = "' + "g" * 101 + '"',
            "targets[0].name",
            "a name is at most 100 characters, got one of 101",
        ),
        ('robot = "so101"', "robot = 3", "robot", "expected a built-in robot name"),
        (
            'approach = { kind = "axis", axis = [1.0, 0.0, 0.0] }',
            'approach = "down"',
            "targets[0].approach",
            "expected an approach table",
        ),
        (
            'kind = "axis"',
            'kind = "vertical"',
            "targets[0].approach.kind",
            "did you mean 'vertical_any_yaw'?",
        ),
    ],
)
def test_wrong_types(tmp_path, old, new, key, words):
    text = GOOD.replace(old, new, 1)
    assert text != GOOD
    message = error_of(write(tmp_path, text))
    assert f": {key}: " in message
    assert words in message


def test_targets_must_be_an_array_of_tables(tmp_path):
    message = error_of(write(tmp_path, 'robot = "so101"\n[targets]\nname = "x"\n'))
    assert (
        ": targets: expected one or more [[targets]] tables (at most 100), got a table" in message
    )


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("axis = [1.0, 0.0, 0.0]", "axis = [0.0, 0.0, 0.0]", "targets[0].approach.axis"),
        ("axis = [1.0, 0.0, 0.0]", "axis = [1e-12, 0.0, 0.0]", "targets[0].approach.axis"),
        (
            "axis = [1.0, 0.0, 0.0]",
            "axis = [1.0, 0.0, 0.0], jaw = [0, 0, 0]",
            "targets[0].approach.jaw",
        ),
        (
            'kind = "axis", axis = [1.0, 0.0, 0.0]',
            'kind = "symmetric", axis = [1, 0, 0], about = [0, 0, 0]',
            "targets[0].approach.about",
        ),
    ],
)
def test_zero_vectors(tmp_path, old, new, key):
    message = error_of(write(tmp_path, GOOD.replace(old, new, 1)))
    assert f": {key}: must not be the zero vector" in message


@pytest.mark.parametrize(
    ("old", "new", "key", "shown"),
    [
        ("point = [0.25, 0.0, 0.02]", "point = [0.25, nan, 0.02]", "targets[0].point[1]", "nan"),
        ("point = [0.25, 0.0, 0.02]", "point = [0.25, 0.0, inf]", "targets[0].point[2]", "inf"),
        ("axis = [1.0, 0.0, 0.0]", "axis = [nan, 0.0, 0.0]", "targets[0].approach.axis[0]", "nan"),
        ("tolerance_deg = 5.0", "tolerance_deg = nan", "targets[0].tolerance_deg", "nan"),
        ("tolerance_mm = 3.0", "tolerance_mm = -inf", "targets[0].tolerance_mm", "-inf"),
    ],
)
def test_nan_and_inf(tmp_path, old, new, key, shown):
    message = error_of(write(tmp_path, GOOD.replace(old, new, 1)))
    assert f": {key}: expected a finite number, got {shown}" in message


@pytest.mark.parametrize(
    ("old", "new", "key", "words"),
    [
        (
            "tolerance_deg = 5.0",
            "tolerance_deg = 0.0",
            "targets[0].tolerance_deg",
            "must be >= 0.001, got 0",
        ),
        (  # the smallest float: it gave NaN warnings from the NLP
            "tolerance_deg = 5.0",
            "tolerance_deg = 5e-324",
            "targets[0].tolerance_deg",
            "must be >= 0.001, got 4.94066e-324",
        ),
        (
            "tolerance_deg = 5.0",
            "tolerance_deg = -2",
            "targets[0].tolerance_deg",
            "must be >= 0.001, got -2",
        ),
        (
            "tolerance_deg = 5.0",
            "tolerance_deg = 180",
            "targets[0].tolerance_deg",
            "must be < 180, got 180",
        ),
        (
            "tolerance_mm = 3.0",
            "tolerance_mm = 0",
            "targets[0].tolerance_mm",
            "must be >= 0.001, got 0",
        ),
        (
            "tolerance_mm = 3.0",
            "tolerance_mm = 5e-324",
            "targets[0].tolerance_mm",
            "must be >= 0.001, got 4.94066e-324",
        ),
        (
            "tolerance_mm = 3.0",
            "tolerance_mm = -0.5",
            "targets[0].tolerance_mm",
            "must be >= 0.001, got -0.5",
        ),
    ],
)
def test_tolerances_must_be_positive(tmp_path, old, new, key, words):
    message = error_of(write(tmp_path, GOOD.replace(old, new, 1)))
    assert f": {key}: {words}" in message


def test_unknown_robot_names(tmp_path):
    message = error_of(write(tmp_path, GOOD.replace('"so101"', '"so10"')))
    assert ": robot: unknown robot 'so10' (did you mean 'so101'?)" in message
    assert "built-in robots are: so101, so100, koch, lekiwi" in message
    message = error_of(write(tmp_path, GOOD.replace('"so101"', '"ur5"')))
    assert (
        ": robot: unknown robot 'ur5'; built-in robots are: so101, so100, koch, lekiwi" in message
    )


def test_missing_urdf_path_is_relative_to_the_file(tmp_path):
    sub = tmp_path / "cells"
    sub.mkdir()
    path = write(sub, GOOD.replace('robot = "so101"', 'robot = { urdf = "arms/my_so101.urdf" }'))
    message = error_of(path)
    assert f": robot.urdf: no such file: {sub / 'arms' / 'my_so101.urdf'}" in message
    assert "relative to the problem file" in message


def test_robot_table_rules(tmp_path):
    both = GOOD.replace('robot = "so101"', 'robot = { name = "so101", urdf = "x.urdf" }')
    assert ": robot.urdf: " in error_of(write(tmp_path, both))
    tool = GOOD.replace('robot = "so101"', 'robot = { name = "so101", tool_frame = "tool" }')
    assert ": robot.tool_frame: goes with urdf" in error_of(write(tmp_path, tool))
    empty = GOOD.replace('robot = "so101"', "robot = {}")
    assert ": robot: give a built-in name" in error_of(write(tmp_path, empty))


@pytest.mark.parametrize(
    ("polygon", "words"),
    [
        ("[[0, 0], [1, 1], [1, 0], [0, 1]]", "self-intersecting polygon"),
        ("[[0, 0], [1, 0]]", "not a closed polygon: it needs at least 3"),
        ("[[0, 0], [1, 0], [2, 0]]", "degenerate polygon: area 0"),
        ("[[0, 0], [1, 0], [1, 0], [0, 1]]", "degenerate polygon: vertices 1 and 2 coincide"),
        ("[[0, 0], [0.001, 0], [0, 0.001]]", "degenerate polygon: area"),
        ("[[0, 0], [1, 0], [1, 1], [1, 0.5]]", "self-intersecting polygon"),
    ],
)
def test_bad_polygons(tmp_path, polygon, words):
    text = GOOD + f"\n[scene.table]\nregion = {polygon}\n"
    message = error_of(write(tmp_path, text))
    assert ": scene.table.region: " in message and words in message


def test_bad_polygon_entries(tmp_path):
    text = GOOD + '\n[scene.table]\nregion = [[0, 0], [1, "a"], [0, 1]]\n'
    assert ': scene.table.region[1][1]: expected a number, got "a"' in error_of(
        write(tmp_path, text)
    )
    text = GOOD + "\n[scene.table]\nregion = 5\n"
    assert ": scene.table.region: expected a polygon" in error_of(write(tmp_path, text))


PLACEMENT = """
[workpieces.hub]
x = 0.30
y = 0.00

[workpieces.hub.placement]
region = [[0.15, -0.2], [0.45, -0.2], [0.45, 0.2], [0.15, 0.2]]
keep_outs = [[[0.2, 0.1], [0.3, 0.1], [0.3, 0.2], [0.2, 0.2]]]
error_mm = 3.0
error_deg = 2.0
"""


def test_placement_checks(tmp_path):
    assert load_problem(write(tmp_path, GOOD + PLACEMENT)).workpieces["hub"].placement
    outside = PLACEMENT.replace("x = 0.30", "x = 0.50")
    message = error_of(write(tmp_path, GOOD + outside))
    assert ": workpieces.hub.placement.region: does not contain the workpiece's current" in message
    crossed = PLACEMENT.replace("[0.3, 0.1], [0.3, 0.2]", "[0.3, 0.2], [0.3, 0.1]")
    message = error_of(write(tmp_path, GOOD + crossed))
    assert ": workpieces.hub.placement.keep_outs[0]: self-intersecting polygon" in message
    negative = PLACEMENT.replace("error_mm = 3.0", "error_mm = -1.0")
    message = error_of(write(tmp_path, GOOD + negative))
    assert ": workpieces.hub.placement.error_mm: must be >= 0, got -1" in message
    yaw = PLACEMENT + "yaw_range_deg = [10.0, 60.0]\n"
    message = error_of(write(tmp_path, GOOD + yaw))
    assert ": workpieces.hub.placement.yaw_range_deg: [10, 60] does not contain" in message


def test_reserved_and_unknown_frames(tmp_path):
    text = GOOD.replace('name = "grasp"', 'name = "grasp"\nframe = "hubb"') + PLACEMENT
    message = error_of(write(tmp_path, text))
    assert ": targets[0].frame: unknown frame 'hubb' (did you mean 'hub'?)" in message
    assert "frames are: base, world, hub" in message
    reserved = GOOD + "\n[workpieces.world]\nx = 0.1\ny = 0.0\n"
    assert ": workpieces.world: 'world' is a reserved frame name" in error_of(
        write(tmp_path, reserved)
    )


def test_duplicate_target_names(tmp_path):
    text = GOOD + GOOD.split("\n", 2)[2]
    message = error_of(write(tmp_path, text))
    assert ": targets[1].name: 'grasp' is already the name of targets[0]" in message


@pytest.mark.parametrize(
    ("approach", "key", "words"),
    [
        (
            '{ kind = "axis", axis = [1, 0, 0], jaw = [1, 0, 0.1] }',
            "jaw",
            "must be perpendicular to axis",
        ),
        (
            '{ kind = "symmetric", axis = [0, 0, -1], about = [0, 0, 1] }',
            "axis",
            "parallel to about",
        ),
        ('{ kind = "vertical_any_yaw", axis = [0, 0, -1] }', "axis", "always straight down"),
        (
            '{ kind = "axis_free_roll", axis = [1, 0, 0], jaw = [0, 0, 1] }',
            "jaw",
            "not used by approach kind 'axis_free_roll'",
        ),
        (
            '{ kind = "cone", axis = [1, 0, 0], half_angle_deg = 0 }',
            "half_angle_deg",
            "must be >= 0.001",
        ),
        (
            '{ kind = "cone", axis = [1, 0, 0], half_angle_deg = 180 }',
            "half_angle_deg",
            "must be < 180",
        ),
        ("{ axis = [1, 0, 0] }", "kind", "missing required key; expected one of axis"),
    ],
)
def test_approach_rules(tmp_path, approach, key, words):
    text = GOOD.replace('{ kind = "axis", axis = [1.0, 0.0, 0.0] }', approach)
    message = error_of(write(tmp_path, text))
    assert f": targets[0].approach.{key}: " in message and words in message


TURNTABLE = """
[workpieces.mug]
x = 0.35
y = 0.0

[scene.turntable]
centre = [0.35, 0.0]
radius = 0.1
angle_deg = 0.0
range_deg = [-90.0, 90.0]
carries = ["mug"]
"""


def test_turntable_checks(tmp_path):
    assert load_problem(write(tmp_path, GOOD + TURNTABLE)).scene.turntable.carries == ("mug",)
    message = error_of(write(tmp_path, GOOD + TURNTABLE.replace('["mug"]', '["mugg"]')))
    assert ": scene.turntable.carries[0]: unknown workpiece 'mugg' (did you mean 'mug'?)" in message
    message = error_of(
        write(tmp_path, GOOD + TURNTABLE.replace("angle_deg = 0.0", "angle_deg = 120.0"))
    )
    assert ": scene.turntable.angle_deg: 120 deg is outside range_deg [-90, 90]" in message
    message = error_of(write(tmp_path, GOOD + TURNTABLE.replace("centre", "center")))
    assert ": scene.turntable.center: unknown key (did you mean 'centre'?)" in message
    both = (
        GOOD
        + TURNTABLE
        + "\n[workpieces.mug.placement]\nregion = [[0.3, -0.1], [0.4, -0.1], [0.4, 0.1]]\n"
    )
    assert "cannot also have a placement table" in error_of(write(tmp_path, both))


def test_mobile_base_checks(tmp_path):
    base = "\n[scene.mobile_base]\nx = 0.0\ny = 0.0\n"
    message = error_of(write(tmp_path, GOOD + base))
    assert ": scene.mobile_base: robot 'so101' has no mobile base" in message
    lekiwi = GOOD.replace('"so101"', '"lekiwi"')
    std = base + "\n[scene.mobile_base.odometry_std]\nx_mm = 10.0\nyaw_deg = -1.0\n"
    message = error_of(write(tmp_path, lekiwi + std))
    assert ": scene.mobile_base.odometry_std.yaw_deg: must be >= 0, got -1" in message
    region = base + "region = [[1, 1], [2, 1], [2, 2], [1, 2]]\n"
    message = error_of(write(tmp_path, lekiwi + region))
    assert ": scene.mobile_base.region: does not contain the base's current position" in message
    keep = base + "keep_outs = [[[1, 1], [2, 2], [2, 1], [1, 2]]]\n"
    message = error_of(write(tmp_path, lekiwi + keep))
    assert ": scene.mobile_base.keep_outs[0]: self-intersecting polygon" in message


def test_obstacle_checks(tmp_path):
    box = '\n[[scene.obstacles]]\nname = "b"\nshape = "box"\nposition = [0.3, 0, 0.05]\n'
    message = error_of(write(tmp_path, GOOD + box))
    assert ": scene.obstacles[0].size: missing; a box needs size" in message
    message = error_of(write(tmp_path, GOOD + box + "size = [0.1, 0.0, 0.1]\n"))
    assert ": scene.obstacles[0].size[1]: must be >= 1e-06, got 0" in message
    message = error_of(write(tmp_path, GOOD + box + "size = [0.1, 0.1, 0.1]\nradius = 0.1\n"))
    assert ": scene.obstacles[0].radius: not used by a box" in message
    message = error_of(write(tmp_path, GOOD + box.replace('"box"', '"sphere"')))
    assert ': scene.obstacles[0].shape: expected one of box, cylinder, got "sphere"' in message
    twice = GOOD + (box + "size = [0.1, 0.1, 0.1]\n") * 2
    assert ": scene.obstacles[1].name: 'b' is already the name" in error_of(write(tmp_path, twice))
    framed = GOOD + box + 'size = [0.1, 0.1, 0.1]\nframe = "fixture"\n'
    assert ": scene.obstacles[0].frame: unknown frame 'fixture'" in error_of(
        write(tmp_path, framed)
    )


def test_obstacle_pose_in_its_frame(tmp_path):
    box = (
        '\n[[scene.obstacles]]\nname = "pipe"\nshape = "cylinder"\nposition = [0.3, 0, 0.1]\n'
        "rpy_deg = [0.0, 90.0, 0.0]\nradius = 0.01\nlength = 0.2\n"
    )
    obstacle = load_problem(write(tmp_path, GOOD + box)).scene.obstacles[0]
    T = obstacle.T_frame_obstacle()
    np.testing.assert_allclose(T[:3, 2], [1.0, 0.0, 0.0], atol=1e-12)  # its axis along x
    np.testing.assert_allclose(T[:3, 3], [0.3, 0.0, 0.1], atol=1e-12)


def test_joint_limit_overrides(tmp_path):
    limits = "\n[joint_limits_deg]\nshoulder_pan = [-90.0, 90.0]\n"
    robot = robot_for(load_problem(write(tmp_path, GOOD + limits)))
    assert math.degrees(robot.lower[0]) == pytest.approx(-90.0, abs=1e-9)
    assert math.degrees(robot.upper[0]) == pytest.approx(90.0, abs=1e-9)
    message = error_of(write(tmp_path, GOOD + limits.replace("shoulder_pan", "shoulder_pann")))
    assert (
        ": joint_limits_deg.shoulder_pann: unknown joint (did you mean 'shoulder_pan'?)" in message
    )
    message = error_of(write(tmp_path, GOOD + limits.replace("[-90.0, 90.0]", "[90.0, -90.0]")))
    assert ": joint_limits_deg.shoulder_pan: expected [min, max] with min < max" in message
    message = error_of(write(tmp_path, GOOD + limits.replace("[-90.0, 90.0]", "[-200.0, 200.0]")))
    assert ": joint_limits_deg.shoulder_pan: spans 400 deg" in message


def test_more_than_one_problem_is_counted(tmp_path):
    text = GOOD.replace("tolerance_mm = 3.0", "tolerance_mm = -3.0").replace(
        "tolerance_deg = 5.0", "tolerance_deg = 0"
    )
    message = error_of(write(tmp_path, text))
    assert message.endswith("(and 1 more problem)")


def test_problem_errors_are_planner_errors():
    assert issubclass(ProblemFileError, PlannerError)
    err = ProblemFileError("a.toml", "targets[0].point", "expected 3 numbers\nnot 2")
    assert str(err) == "a.toml: targets[0].point: expected 3 numbers not 2"
    assert (err.file, err.key) == ("a.toml", "targets[0].point")


# ------------------------------------------------------------ bounds of placement inputs

_LEKIWI = GOOD.replace('"so101"', '"lekiwi"') + "\n[scene.mobile_base]\nx = 0.0\ny = 0.0\n"


@pytest.mark.parametrize(
    ("line", "key", "words"),
    [
        ("x_mm = 1e6", "x_mm", "must be <= 1000, got 1e+06"),
        ("y_mm = 1000.5", "y_mm", "must be <= 1000, got 1000.5"),
        ("yaw_deg = 91", "yaw_deg", "must be <= 90, got 91"),
        ("mm_per_m = 5000", "mm_per_m", "must be <= 1000, got 5000"),
        ("yaw_deg_per_m = 100", "yaw_deg_per_m", "must be <= 90, got 100"),
        ("yaw_deg_per_rad = 1e5", "yaw_deg_per_rad", "must be <= 90, got 100000"),
        ("x_mm = nan", "x_mm", "expected a finite number, got nan"),
        ("y_mm = -0.1", "y_mm", "must be >= 0, got -0.1"),
    ],
)
def test_odometry_std_is_bounded(tmp_path, line, key, words):
    text = _LEKIWI + f"\n[scene.mobile_base.odometry_std]\n{line}\n"
    message = error_of(write(tmp_path, text))
    assert f": scene.mobile_base.odometry_std.{key}: {words}" in message


def test_odometry_std_at_its_bounds_loads(tmp_path):
    text = _LEKIWI + (
        "\n[scene.mobile_base.odometry_std]\nx_mm = 1000\ny_mm = 0\nyaw_deg = 90\n"
        "mm_per_m = 1000\nyaw_deg_per_m = 90\nyaw_deg_per_rad = 90\n"
    )
    o = load_problem(write(tmp_path, text)).scene.mobile_base.odometry_std
    assert (o.x_mm, o.yaw_deg, o.yaw_deg_per_rad) == (1000.0, 90.0, 90.0)


def test_placement_and_grasp_yaw_errors_are_at_most_a_half_turn(tmp_path):
    placed = GOOD + (
        "\n[workpieces.hub]\nx = 0.3\ny = 0.0\n\n[workpieces.hub.placement]\n"
        "region = [[0.2, -0.1], [0.4, -0.1], [0.4, 0.1], [0.2, 0.1]]\nerror_deg = V\n"
    )
    assert load_problem(write(tmp_path, placed.replace("= V", "= 180"))).workpieces["hub"]
    message = error_of(write(tmp_path, placed.replace("= V", "= 1e5")))
    assert ": workpieces.hub.placement.error_deg: must be <= 180, got 100000" in message
    held = (PROBLEMS / "handover_mug_sideways.toml").read_text()
    at = held.index("[workpieces.mug.held_by_helper]")
    assert "error_deg = 3.0" in held[at:]
    held = held[:at] + held[at:].replace("error_deg = 3.0", "error_deg = 181.0", 1)
    message = error_of(write(tmp_path, held))
    assert ": workpieces.mug.held_by_helper.error_deg: must be <= 180, got 181" in message


def test_turntable_radius_covers_what_it_carries(tmp_path):
    """A target 50 mm from the centre on a turntable of radius 1 mm: refused, the key and
    the distance named (the shipped turntable's radius is 100 mm)."""
    mug = (PROBLEMS / "fix_turntable_mug_sideways.toml").read_text()
    assert load_problem(write(tmp_path, mug)).scene.turntable.radius == 0.10
    small = mug.replace("radius = 0.10\n", "radius = 0.001\n", 1)
    message = error_of(write(tmp_path, small))
    assert ": scene.turntable.radius: 1 mm, but target 'grasp_handle' on workpiece 'mug'" in message
    assert "is 50.0 mm from the turntable's centre" in message
    off = GOOD + TURNTABLE.replace("x = 0.35", "x = 0.5")  # the origin 150 mm out
    message = error_of(write(tmp_path, off))
    assert "scene.turntable.radius: 100 mm, but workpiece 'mug''s origin is 150.0 mm" in message


def test_an_empty_urdf_path_is_named(tmp_path):
    """An empty path is the problem file's own folder to pathlib: 'not a regular file: .'"""
    src = Path(__file__).resolve().parents[1] / "problems" / "usb_socket_facing_arm.toml"
    text = src.read_text().replace('robot = "so101"', 'robot = { urdf = "" }')
    assert 'urdf = ""' in text
    path = tmp_path / "p.toml"
    path.write_text(text)
    with pytest.raises(ProblemFileError, match=r"robot\.urdf: is empty: give the path"):
        load_problem(path)


@pytest.mark.parametrize(
    ("table", "refused"),
    [
        ("height = 0.4", True),  # the table's height above the floor, in the world frame
        ("height = 0.75", True),
        ("height = 0.02", False),  # a board under the workpieces
        ("height = 0.1", False),  # within 10 cm of the base plate
        ("height = 0.11", True),
        ("height = -0.3", False),  # the arm on a riser above the table top
        # the arm beside a higher table, not on it
        ("height = 0.4\nregion = [[0.2, -0.3], [0.6, -0.3], [0.6, 0.3], [0.2, 0.3]]", False),
        ("height = 0.4\nregion = [[-0.2, -0.3], [0.6, -0.3], [0.6, 0.3], [-0.2, 0.3]]", True),
    ],
)
def test_a_table_top_above_a_fixed_arms_base_is_refused(tmp_path, table, refused):
    """check found every target of such a file inside the table, while the trajectory's
    3 cm table top let the arm move under it ("replay ok"): one line names the mix-up."""
    problem = load_problem(write(tmp_path, GOOD + f"\n[scene.table]\n{table}\n"))
    robot = robot_for(problem)
    if not refused:
        assert len(resolve_targets(problem, robot)) == 1
        return
    with pytest.raises(ProblemFileError, match="scene.table.height: the table top at z = ") as e:
        resolve_targets(problem, robot)
    assert "mm above the base plate of the arm" in str(e.value) and "\n" not in str(e.value)
