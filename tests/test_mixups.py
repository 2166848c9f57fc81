"""Mix-ups caught: LeRobot's robot names, radians for degrees, millimetres for metres.
Each gives its message (planner.model.mixups states the rules)."""

from __future__ import annotations

import pathlib
import warnings

import pytest

from planner import PlannerError, load_robot
from planner.cli import main
from planner.model import (
    MAX_TARGET_DISTANCE_M,
    ConventionNote,
    UnitsWarning,
    millimetres_hint,
    radian_angles_hint,
    radians_hint,
    resolve_robot_name,
)

ROOT = pathlib.Path(__file__).resolve().parents[1]
TASK = """\
robot = "{robot}"
{limits}
[[targets]]
name = "socket"
frame = "base"
point = {point}
approach = {{ kind = "axis", axis = [1.0, 0.0, 0.0] }}
tolerance_deg = 5.0
tolerance_mm = 2.0
"""


def _task(tmp_path, robot="so101", point="[0.25, 0.0, 0.1]", limits="") -> str:
    path = tmp_path / "task.toml"
    path.write_text(TASK.format(robot=robot, point=point, limits=limits))
    return str(path)


@pytest.mark.parametrize(
    "name, builtin",
    [
        ("so101_follower", "so101"),
        ("SO-101", "so101"),
        ("so-101", "so101"),
        ("SO101", "so101"),
        ("so100_follower", "so100"),
        ("koch_follower", "koch"),
        ("Koch v1.1", "koch"),
        ("lekiwi_client", "lekiwi"),
        ("LeKiwi", "lekiwi"),
    ],
)
def test_lerobot_names_are_read_as_the_builtin(name, builtin):
    assert resolve_robot_name(name) == (builtin, f"robot {name!r} read as the built-in {builtin!r}")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = load_robot(name)
    assert robot.name == builtin
    notes = [str(w.message) for w in caught if issubclass(w.category, ConventionNote)]
    assert notes == [f"robot {name!r} read as the built-in {builtin!r}"]


def test_builtin_names_give_no_note():
    assert resolve_robot_name("so101") == ("so101", None)
    assert resolve_robot_name("lekiwi") == ("lekiwi", None)
    assert resolve_robot_name("so102") == (None, None)


def test_robot_option_takes_lerobot_names(capsys):
    assert main(["describe", "--robot", "koch_follower", "--json"]) == 0
    err = capsys.readouterr().err
    assert err == "planner describe: note: robot 'koch_follower' read as the built-in 'koch'\n"


def test_robot_option_suggests_for_a_name_that_is_two_robots(capsys):
    assert main(["describe", "--robot", "so_follower"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "unknown robot 'so_follower' (LeRobot's so_follower is the SO-101 or the SO-100: " in err
    assert "give so101 or so100)" in err


def test_robot_option_suggests_the_nearest_name(capsys):
    assert main(["describe", "--robot", "so-102"]) == 2
    assert "unknown robot 'so-102' (did you mean 'so101'?)" in capsys.readouterr().err


def test_task_file_takes_lerobot_spellings(tmp_path, capsys):
    assert main(["check", _task(tmp_path, robot="SO-101"), "--json"]) == 0
    err = capsys.readouterr().err
    assert "planner check: note: robot 'SO-101' read as the built-in 'so101'\n" in err


def test_task_file_suggests_for_a_leader_arm(tmp_path, capsys):
    assert main(["check", _task(tmp_path, robot="so101_leader")]) == 2
    err = capsys.readouterr().err
    assert "robot: unknown robot 'so101_leader' (so101_leader is the leader (teleoperation) " in err
    assert err.count("\n") == 1


def test_joint_limits_in_radians_are_warned_about(tmp_path, capsys):
    limits = "[joint_limits_deg]\nshoulder_pan = [-1.9, 1.9]\nelbow_flex = [-1.6, 1.6]\n"
    path = _task(tmp_path, limits=limits)
    assert main(["check", path, "--json"]) == 0
    err = capsys.readouterr().err
    line = next(x for x in err.splitlines() if "warning" in x)
    assert line.startswith(
        f"planner check: warning: {path}: joint_limits_deg (-1.9 1.9 -1.6 1.6) look like "
        "radians: every value is within +-3.2 while the joints' ranges span up to"
    )
    assert line.endswith(
        "read as LeRobot degrees (in degrees they would be -108.9 108.9 -91.7 91.7)"
    )


def test_joint_limits_in_degrees_are_not_warned_about(tmp_path, capsys):
    limits = "[joint_limits_deg]\nshoulder_pan = [-90.0, 90.0]\nwrist_roll = [-2.0, 2.0]\n"
    assert main(["check", _task(tmp_path, limits=limits), "--json"]) == 0
    assert "radians" not in capsys.readouterr().err


def test_measured_limits_in_radians_are_warned_about(tmp_path, capsys):
    path = tmp_path / "limits.toml"
    path.write_text('units = "degrees"\n[joints]\nshoulder_lift = [-1.7, 1.7]\n')
    assert main(["describe", "--robot", "so101", "--limits", str(path), "--json"]) == 0
    err = capsys.readouterr().err
    assert f"planner describe: warning: limits {path} (-1.7 1.7) look like radians" in err


def test_start_in_radians_is_warned_about(capsys):
    argv = ["trajectory", "problems/pick_cube_into_bin.toml", "--json"]
    assert main([*argv, "--start", "0", "-0.6", "0.9", "0.3", "0"]) in (0, 1)
    err = capsys.readouterr().err
    assert (
        "planner trajectory: warning: --start (0 -0.6 0.9 0.3 0) look like radians: every "
        "value is within +-3.2"
    ) in err


@pytest.mark.parametrize(
    "values, lower, upper, flagged",
    [
        ([0.0, -1.5, 1.5, 0.5, 0.0], [-110] * 5, [110] * 5, True),
        ([0.0, 0.0, 0.0, 0.0, 0.0], [-110] * 5, [110] * 5, False),  # home
        ([0.0, 0.2, 0.0, 0.0, 0.0], [-110] * 5, [110] * 5, False),  # under 0.5 everywhere
        ([0.0, -10.0, 20.0, 0.0, 0.0], [-110] * 5, [110] * 5, False),
        ([-1.0, 1.0], [-20.0, -20.0], [20.0, 20.0], False),  # the model's ranges are narrow
    ],
)
def test_the_radians_rule(values, lower, upper, flagged):
    assert (radians_hint(values, lower, upper, "q") is not None) == flagged


@pytest.mark.parametrize(
    "values, flagged",
    [
        ([-3.1416, 3.1416], True),  # +-pi
        ([-3.14, 3.14], True),
        ([0.0, 1.5708], True),
        ([-1.57], True),
        ([6.28], True),
        ([0.785], True),
        ([-3.0, 3.0], False),  # a small yaw allowance in degrees
        ([0.0], False),
        ([-180.0, 180.0], False),
        ([90.0], False),
        ([2.0, 7.0], False),  # beyond 2 pi: degrees
        ([0.349], False),  # 20 deg in radians, but no multiple of pi/4
    ],
)
def test_the_radian_angles_rule(values, flagged):
    assert (radian_angles_hint(values, "yaw") is not None) == flagged


def test_radian_angles_in_a_task_file_are_warned_about(tmp_path, capsys):
    """A turntable range of [-3.1416, 3.1416] read as degrees: "no turntable angle works"
    without a word; now said, and still read as degrees."""
    text = (ROOT / "problems" / "fix_turntable_mug_sideways.toml").read_text()
    assert text.count("range_deg = [-180.0, 180.0]") == 1
    path = tmp_path / "tt.toml"
    path.write_text(text.replace("range_deg = [-180.0, 180.0]", "range_deg = [-3.1416, 3.1416]"))
    assert main(["check", str(path), "--json"]) == 0
    err = capsys.readouterr().err
    assert (
        f"planner check: warning: {path}: scene.turntable.range_deg (-3.1416 3.1416) look like "
        "radians (multiples of pi/4); they are read as degrees (were they radians, in "
        "degrees: -180.0 180.0)"
    ) in err


def test_a_target_in_millimetres_is_refused(capsys):
    assert main(["ik", "--target", "260", "100", "50", "--approach", "1", "0", "0"]) == 2
    err = capsys.readouterr().err
    assert err == (
        "planner ik: error: --target 260 100 50 is 283.0 m from the robot base, beyond any "
        "reach (at most 5 m here); positions are in metres: are these millimetres? "
        "(0.26 0.1 0.05 in metres)\n"
    )


def test_a_task_point_in_millimetres_is_refused(tmp_path, capsys):
    path = _task(tmp_path, point="[260.0, 100.0, 50.0]")
    assert main(["check", path]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"planner check: error: {path}: targets[0].point: point 260 100 50 is 283.0 m from "
        "the robot base, beyond any reach (at most 5 m here); positions are in metres: are "
        "these millimetres? (0.26 0.1 0.05 in metres)\n"
    )


def test_the_millimetres_rule():
    assert millimetres_hint([0.3, 0.0, 0.1], 0.32, "p") is None
    assert millimetres_hint([5.0, 0.0, 0.0], MAX_TARGET_DISTANCE_M, "p") is None  # at most 5 m
    assert millimetres_hint([5.01, 0.0, 0.0], 5.01, "p") is not None


def test_units_warning_is_a_user_warning():
    assert issubclass(UnitsWarning, UserWarning)


def test_the_millimetres_hint_converts_only_the_values_out_of_scale():
    """A workpiece at x 0.3191, y -0.0348 m with z = 20 (millimetres): the hint divided the
    right x and y too, and a user pasting it got a new wrong file."""
    hint = millimetres_hint((0.3191, -0.0348, 20.0), 20.0, "workpiece 'hub' at")
    assert hint is not None and hint.endswith("(0.3191 -0.0348 0.02 in metres)")
    hint = millimetres_hint((260.0, 100.0, 0.0), 278.6, "--target")
    assert hint is not None and hint.endswith("(0.26 0.1 0 in metres)")


@pytest.mark.parametrize(
    "old, new, key, words",
    [
        (
            "region = [[-0.10, -0.45], [0.60, -0.45], [0.60, 0.45], [-0.10, 0.45]]",
            "region = [[-100, -450], [600, -450], [600, 450], [-100, 450]]",
            "scene.table.region",
            "vertex 0 -100 -450 is 461.0 m from the world origin",
        ),
        ("radius = 0.10\n", "radius = 100.0\n", "scene.turntable.radius", "100 m is larger than"),
        (
            "centre = [0.3888, 0.0]",
            "centre = [388.8, 0.0]",
            "scene.turntable.centre",
            "(0.3888 0 in metres)",
        ),
    ],
)
def test_millimetres_in_the_table_and_turntable_are_refused(tmp_path, old, new, key, words):
    from planner.problem import load_problem

    text = (ROOT / "problems" / "fix_turntable_mug_sideways.toml").read_text()
    assert text.count(old) == 1, old
    path = tmp_path / "mm.toml"
    path.write_text(text.replace(old, new))
    with pytest.raises(PlannerError) as e:
        load_problem(path)
    message = str(e.value)
    assert f": {key}: " in message and words in message and "millimetres?" in message
    assert "\n" not in message
