"""Measured limits files (lerobot-find-joint-limits) and the --limits option."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from lerobot_data import SO101_CALIBRATION

from planner import JOINT_ROLES, ConventionNote, load_robot
from planner.cli import main
from planner.lerobot import LimitsFileError, MeasuredLimits, NormMode, load_limits, parse_limits

# What lerobot-find-joint-limits prints at the end, pasted as it is (valid TOML).
PASTED = """\
# End Effector Bounds (x, y, z):
max_ee = [0.4213, 0.3102, 0.4017]
min_ee = [-0.0831, -0.3098, 0.0112]

# Joint Position Limits (radians):
max_pos = [97.1, 95.3, 96.2, 99.0, 158.2, 43.1]
min_pos = [-98.5, -101.0, -96.9, -97.3, -160.0, 1.2]
"""

NAMED = """\
units = "degrees"

[joints]
shoulder_pan = [-98.5, 97.1]
shoulder_lift = [-101.0, 95.3]
elbow_flex = [-96.9, 96.2]
wrist_flex = [-97.3, 99.0]
wrist_roll = [-160.0, 158.2]
gripper = [1.2, 43.1]

[tool]
min = [-0.0831, -0.3098, 0.0112]
max = [0.4213, 0.3102, 0.4017]
frame = "gripper_frame_link"
"""

LO = [-98.5, -101.0, -96.9, -97.3, -160.0]
HI = [97.1, 95.3, 96.2, 99.0, 158.2]


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_pasted_output_applies_to_the_model(so101, tmp_path):
    limits = load_limits(_write(tmp_path, "limits.toml", PASTED))
    assert limits.units is NormMode.DEGREES
    assert limits.gripper == (1.2, 43.1)
    np.testing.assert_allclose(limits.tool_min_m, [-0.0831, -0.3098, 0.0112], atol=0)
    np.testing.assert_allclose(limits.tool_max_m, [0.4213, 0.3102, 0.4017], atol=0)
    robot = limits.apply(so101)
    np.testing.assert_allclose(robot.lower, np.radians(LO), rtol=0, atol=1e-15)
    np.testing.assert_allclose(robot.upper, np.radians(HI), rtol=0, atol=1e-15)
    assert so101.lower[0] == pytest.approx(-1.91986, abs=1e-5)  # apply() returned a copy


def test_named_toml_and_json_agree(so101, tmp_path):
    a = load_limits(_write(tmp_path, "a.toml", NAMED))
    as_json = {
        "units": "degrees",
        "joints": {
            n: [lo, hi]
            for n, lo, hi in zip(
                ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll"),
                LO,
                HI,
                strict=True,
            )
        },
        "tool": {"min": [-0.0831, -0.3098, 0.0112], "max": [0.4213, 0.3102, 0.4017]},
    }
    b = load_limits(_write(tmp_path, "b.json", json.dumps(as_json)))
    assert a.tool_frame == "gripper_frame_link" and b.tool_frame is None
    ra, rb = a.apply(so101), b.apply(so101)
    np.testing.assert_array_equal(ra.lower, rb.lower)
    np.testing.assert_array_equal(ra.upper, rb.upper)


def test_some_joints_only_and_lekiwi_roles(so101, lekiwi, tmp_path):
    limits = load_limits(_write(tmp_path, "l.toml", "[joints]\nelbow_flex = [-80, 70]\n"))
    robot = limits.apply(so101)
    assert robot.lower[2] == pytest.approx(math.radians(-80), abs=1e-15)
    np.testing.assert_array_equal(robot.lower[[0, 1, 3, 4]], so101.lower[[0, 1, 3, 4]])
    kiwi = load_limits(_write(tmp_path, "k.toml", "[joints]\narm_elbow_flex = [-80, 70]\n")).apply(
        lekiwi
    )
    assert kiwi.upper[2] == pytest.approx(math.radians(70), abs=1e-15)
    assert limits.apply(lekiwi).upper[2] == pytest.approx(math.radians(70), abs=1e-15)


def test_normalised_limits_go_through_the_calibration(so101, tmp_path):
    cal = json.loads(json.dumps(SO101_CALIBRATION))
    cal["wrist_flex"]["drive_mode"] = 1
    (tmp_path / "cal.json").write_text(json.dumps(cal))
    text = 'units = "range_m100_100"\ncalibration = "cal.json"\n[joints]\nshoulder_lift = [-50, 100]\nwrist_flex = [-50, 100]\n'
    limits = load_limits(_write(tmp_path, "n.toml", text))
    deg = limits.joints_deg(so101)
    c = SO101_CALIBRATION["shoulder_lift"]
    per_unit = (c["range_max"] - c["range_min"]) * 1.8 / 4095  # deg = n * (M - m) * 1.8 / max_res
    assert deg["shoulder_lift"] == pytest.approx((-50 * per_unit, 100 * per_unit), abs=1e-12)
    w = SO101_CALIBRATION["wrist_flex"]
    per_unit_w = (w["range_max"] - w["range_min"]) * 1.8 / 4095
    # an inverted Feetech motor mirrors the range
    assert deg["wrist_flex"] == pytest.approx((-100 * per_unit_w, 50 * per_unit_w), abs=1e-12)
    robot = limits.apply(so101)
    assert robot.upper[1] == pytest.approx(math.radians(100 * per_unit), abs=1e-12)


def test_normalised_without_calibration_is_refused(tmp_path):
    with pytest.raises(LimitsFileError, match='add calibration = "FILE.json"'):
        load_limits(_write(tmp_path, "n.toml", 'units = "range_m100_100"\n' + PASTED))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("unit = 'degrees'\n" + PASTED, "unknown key 'unit'"),
        ("max_pos = [1, 2, 3]\nmin_pos = [0, 0, 0]\n", "list of 5 or 6 numbers"),
        ("max_pos = [1, 2, 3, 4, 5]\n", "min_pos and max_pos go together"),
        ("[joints]\nelbow_flex = [10, -10]\n", "min 10 is above max -10"),
        ("[joints]\nelbow_flex = [10]\n", r"must be \[min, max\]"),
        ("[joints]\nelbow_flex = [0, 'a']\n", "finite numbers"),
        ("[joints]\nelbow_flex = [0, 1]\n[tool]\nmin = [0, 0, 0]\n", "needs min"),
        (
            "[joints]\nelbow_flex = [0, 1]\n[tool]\nmin = [0, 0, 1]\nmax = [1, 1, 0]\n",
            "tool z min 1 m is above max 0 m",
        ),
        ('units = "range_0_100"\n[joints]\nelbow_flex = [0, 1]\n', "degrees or range_m100_100"),
        ('units = "furlongs"\n[joints]\nelbow_flex = [0, 1]\n', "unknown LeRobot unit mode"),
        ("# nothing\n", "has no joint limits"),
        (
            PASTED + "[joints]\nelbow_flex = [0, 1]\n",
            "either a \\[joints\\] table or min_pos/max_pos",
        ),
        ("max_pos = [", "malformed TOML"),
    ],
)
def test_bad_limits_files(tmp_path, text, match):
    with pytest.raises(LimitsFileError, match=match) as exc:
        load_limits(_write(tmp_path, "bad.toml", text))
    assert "\n" not in str(exc.value)


def test_file_level_errors(so101, tmp_path):
    with pytest.raises(LimitsFileError, match="not found"):
        load_limits(tmp_path / "none.toml")
    with pytest.raises(LimitsFileError, match=r"\.toml or \.json"):
        load_limits(_write(tmp_path, "limits.yaml", PASTED))
    with pytest.raises(LimitsFileError, match="not valid JSON"):
        load_limits(_write(tmp_path, "limits.json", "{"))
    unknown = load_limits(_write(tmp_path, "u.toml", "[joints]\nelbow = [0, 1]\n"))
    with pytest.raises(LimitsFileError, match="unknown joint 'elbow' for robot 'so101'"):
        unknown.apply(so101)
    wide = parse_limits({"joints": {"wrist_roll": [-200, 200]}})
    with pytest.raises(LimitsFileError, match="at most 360 deg"):
        wide.apply(so101)


def test_measured_limits_is_frozen_with_read_only_arrays():
    limits = MeasuredLimits({"elbow_flex": (0.0, 1.0)}, tool_min_m=[0, 0, 0], tool_max_m=[1, 1, 1])
    with pytest.raises(ValueError):
        limits.tool_min_m[0] = 2.0


def test_cli_limits_option(tmp_path, capsys):
    from planner.cli import build_parser
    from planner.cli._common import robot_from_args

    path = _write(tmp_path, "limits.toml", PASTED)
    args = build_parser().parse_args(["describe", "--robot", "so101", "--limits", str(path)])
    robot = robot_from_args(args)
    np.testing.assert_allclose(np.degrees(robot.lower), LO, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.degrees(robot.upper), HI, rtol=0, atol=1e-12)
    bad = _write(tmp_path, "bad.toml", "[joints]\nelbow = [0, 1]\n")
    assert main(["describe", "--robot", "so101", "--limits", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown joint 'elbow'" in err


def test_limits_over_a_problem_files_limits_are_noted(tmp_path, capsys):
    """--limits replaces the problem file's joint_limits_deg for the joints it names: said
    on stderr, not silently (the verdict changed with no word)."""
    from pathlib import Path

    src = Path(__file__).resolve().parents[1] / "problems" / "usb_socket_facing_arm.toml"
    problem = tmp_path / "p.toml"
    problem.write_text(src.read_text() + "\n[joint_limits_deg]\nshoulder_pan = [-100.0, 100.0]\n")
    limits = tmp_path / "l.toml"
    limits.write_text("[joints]\nshoulder_pan = [-90, 90]\n")
    assert main(["check", str(problem), "--limits", str(limits)]) == 0
    err = capsys.readouterr().err
    assert "sets shoulder_pan: its limits replace those of the problem file's" in err
    other = tmp_path / "o.toml"
    other.write_text("[joints]\nelbow_flex = [-90, 90]\n")
    assert main(["check", str(problem), "--limits", str(other)]) == 0
    assert "replace" not in capsys.readouterr().err


def test_a_calibration_file_given_as_limits_names_the_fix(tmp_path, capsys):
    """A LeRobot calibration file is no limits file; it was refused as "unknown key
    'shoulder_pan'"."""
    path = _write(tmp_path, "my_follower.json", json.dumps(SO101_CALIBRATION))
    with pytest.raises(LimitsFileError) as info:
        load_limits(path)
    assert str(info.value) == (
        f"limits {path} is a LeRobot calibration file (id, drive_mode, homing_offset, "
        "range_min, range_max per motor), not joint limits: give limits in degrees (a "
        "[joints] table, or the lines lerobot-find-joint-limits prints), or for limits in "
        '-100..100 a limits file with units = "range_m100_100", calibration = '
        '"my_follower.json" and a [joints] table'
    )
    argv = ["ik", "--robot", "so101", "--limits", str(path), "--target", "0.2", "0", "0.1"]
    assert main([*argv, "--approach", "1", "0", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a LeRobot calibration file" in err


@pytest.mark.parametrize(
    ("name", "text"),
    [
        ("bare.json", '{"shoulder_pan": [-100, 100], "elbow_flex": [-90, 90]}'),
        ("bare.toml", "shoulder_pan = [-100, 100]\nelbow_flex = [-90, 90]\n"),
    ],
)
def test_limits_without_their_joints_table_name_the_fix(tmp_path, name, text):
    with pytest.raises(LimitsFileError) as info:
        load_limits(_write(tmp_path, name, text))
    assert str(info.value).endswith(
        ": shoulder_pan, elbow_flex at the top level; joint limits go in a joints table: a "
        '[joints] line above them in TOML, {"joints": {"shoulder_pan": [min, max], ...}} in JSON'
    )
    wrapped = {"joints": json.loads(text) if name.endswith(".json") else None}
    if wrapped["joints"] is not None:  # the fix the message names is a file that loads
        assert load_limits(_write(tmp_path, "ok.json", json.dumps(wrapped))).joints == {
            "shoulder_pan": (-100.0, 100.0),
            "elbow_flex": (-90.0, 90.0),
        }


def test_limits_given_for_a_full_turn_joint_take_its_note_away(tmp_path, capsys):
    """A file's joint without limits is noted as taken to be -180..180 deg; the note stood
    when --limits then replaced that joint's limits."""
    from utils import URDF_WITH_FIVE_JOINTS

    no_pan_roll = URDF_WITH_FIVE_JOINTS
    for joint in ("pan", "roll"):
        no_pan_roll = no_pan_roll.replace(
            f'name="{joint}" type="revolute"', f'name="{joint}" type="continuous"'
        )
    urdf = _write(tmp_path, "arm.urdf", no_pan_roll)
    pan = _write(tmp_path, "pan.toml", "[joints]\nshoulder_pan = [-100, 100]\n")
    both = _write(tmp_path, "both.toml", "[joints]\npan = [-100, 100]\nroll = [-150, 150]\n")
    argv = ["describe", "--urdf", str(urdf), "--tool-frame", "tool", "--json"]

    def notes(*extra: str) -> list[str]:
        assert main([*argv, *extra]) == 0
        return [line for line in capsys.readouterr().err.splitlines() if "-180 to 180" in line]

    assert len(notes()) == 1 and ": shoulder_pan, wrist_roll have no limits" in notes()[0]
    said = notes("--limits", str(pan))
    assert len(said) == 1 and f"{urdf}: wrist_roll has no limits (or a range" in said[0]
    assert notes("--limits", str(both)) == []


def _koch_limits(tmp_path, robot_key: str) -> Path:
    """Normalised limits of a Koch whose shoulder_lift motor has drive_mode 1 (Dynamixel:
    LeRobot does not invert it; the Feetech bus of the SO arms would)."""
    cal = {
        name: {"id": i + 1, "drive_mode": int(name == "shoulder_lift"), "homing_offset": 0}
        | {"range_min": 1000, "range_max": 3000}
        for i, name in enumerate((*JOINT_ROLES, "gripper"))
    }
    (tmp_path / "koch_cal.json").write_text(json.dumps(cal))
    text = f'{robot_key}units = "range_m100_100"\ncalibration = "koch_cal.json"\n'
    return _write(tmp_path, "koch.toml", text + "[joints]\nshoulder_lift = [-90, 30]\n")


def test_the_limits_file_names_the_robot_type_of_a_robot_file(koch, reference_dir, tmp_path):
    """The bus convention came from the robot's name: a Koch URDF file (not named koch) got
    the SO arms' and mirrored shoulder_lift limits against the built-in koch."""
    urdf = reference_dir / "koch_v1_1" / "follower_arm_v1.1_kinematics.urdf"
    with pytest.warns(UserWarning):
        file_robot = load_robot(urdf, tool_axis="-z")
    builtin = load_limits(_koch_limits(tmp_path, "")).apply(koch).upper[1]
    typed = load_limits(_koch_limits(tmp_path, 'robot = "koch_follower"\n'))
    assert typed.apply(file_robot).upper[1] == pytest.approx(builtin, abs=1e-12)
    untyped = load_limits(_koch_limits(tmp_path, ""))
    with pytest.warns(ConventionNote, match='Feetech bus .* add robot = "koch" to the limits'):
        mirrored = untyped.apply(file_robot).upper[1]
    assert mirrored != pytest.approx(builtin, abs=1e-3)  # said, as it was not before
    with pytest.raises(LimitsFileError, match="are for robot 'koch' .*, not 'so101'"):
        typed.apply(load_robot("so101"))
    with pytest.raises(LimitsFileError, match="robot must be a built-in robot type"):
        load_limits(_koch_limits(tmp_path, 'robot = "ur5"\n'))


def test_a_degrees_file_measured_on_another_robot_is_refused(tmp_path):
    """The robot check held only for normalised files: a degrees file with robot = "koch"
    replaced an SO-101's pan range with the Koch's without a word."""
    path = _write(
        tmp_path,
        "koch_deg.toml",
        'units = "degrees"\nrobot = "koch"\n[joints]\nshoulder_pan = [-5.0, 5.0]\n',
    )
    limits = load_limits(path)
    with pytest.raises(LimitsFileError, match="are for robot 'koch' .*, not 'so101'"):
        limits.apply(load_robot("so101"))
    koch = load_robot("koch")
    assert math.degrees(limits.apply(koch).upper[0]) == pytest.approx(5.0, abs=1e-9)
