"""The default start, home (every joint at LeRobot's 0), against limits that exclude 0: it
is refused as an explicit start outside the limits is (it used to be moved into them
without a word), in the library, in ``planner trajectory`` and in ``planner handover
--trajectory``; and a helper arm's start outside its limits names the joint."""

from __future__ import annotations

import csv
import math
import pathlib

import numpy as np
import pytest

from planner.cli import main
from planner.errors import JointLimitError, ProblemFileError
from planner.problem import load_problem, parse_problem, robot_for
from planner.problem.held import helper_robot, helper_start
from planner.trajectory import build_scene, plan_trajectory, request_from_problem
from planner.trajectory.plan import home_start

ROOT = pathlib.Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"
CUBE = str(PROBLEMS / "pick_cube_into_bin.toml")
HANDOVER = PROBLEMS / "handover_usb_side_socket.toml"
NAMES = ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll")


@pytest.fixture
def no_zero_pan(tmp_path):
    """A --limits file whose shoulder_pan range, [10, 100] deg, excludes 0."""
    path = tmp_path / "limits.toml"
    path.write_text("[joints]\nshoulder_pan = [10.0, 100.0]\n")
    return str(path)


def test_home_start_refuses_limits_that_exclude_zero():
    lo = np.radians([-110.0, -100.0, -96.0, -95.0, -157.0])
    hi = np.radians([110.0, 100.0, 96.0, 95.0, 163.0])
    assert home_start(lo, hi, NAMES) == pytest.approx(np.zeros(5), abs=0.0)
    lo[2] = math.radians(-80.0)
    hi[2] = math.radians(-20.0)
    with pytest.raises(JointLimitError) as err:
        home_start(lo, hi, NAMES)
    assert str(err.value) == (
        "start configuration: the default start is home (every joint at 0 deg), but "
        "elbow_flex = 0.00 deg is outside its limits [-80.00, -20.00] deg; give a start "
        "configuration within them (q_start)"
    )


def test_plan_trajectory_does_not_move_home_into_the_limits():
    problem = load_problem(CUBE)
    robot = robot_for(problem).with_limits({"shoulder_pan": (10.0, 100.0)})
    request = request_from_problem(problem, robot=robot)
    sm = build_scene(request.robot, request.scene)
    with pytest.raises(JointLimitError, match=r"shoulder_pan = 0\.00 deg is outside its limits "):
        plan_trajectory(sm, request.task, q_goal=request.q_goal)
    # an explicit start within the limits plans, and the plan starts there
    q0 = np.radians([20.0, 0.0, 0.0, 0.0, 0.0])
    traj = plan_trajectory(sm, request.task, q_start=q0, q_goal=request.q_goal)
    assert traj.q[0] == pytest.approx(q0, abs=1e-9)


def test_planner_trajectory_asks_for_start(no_zero_pan, tmp_path, capsys):
    out = tmp_path / "t.csv"
    code = main(["trajectory", CUBE, "--limits", no_zero_pan, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err == (
        "planner trajectory: error: start configuration: the default start is home (every "
        "joint at 0 deg), but shoulder_pan = 0.00 deg is outside its limits [10.00, 100.00] "
        "deg; give a start within the limits with --start (five joints in LeRobot degrees)\n"
    )
    assert not out.exists()
    # as an explicit start at home is
    code = main(["trajectory", CUBE, "--limits", no_zero_pan, "--start", "0", "0", "0", "0", "0"])
    assert code == 2
    assert "shoulder_pan = 0.00 deg is outside its limits [10.00, 100.00] deg" in (
        capsys.readouterr().err
    )
    # and the start the message asks for is taken as given (not clipped, not moved)
    code = main(
        ["trajectory", CUBE, "--limits", no_zero_pan, "--start", "20", "0", "0", "0", "0"]
        + ["--out", str(out)]
    )
    capsys.readouterr()
    assert code == 0
    with open(out, newline="") as f:
        first = next(csv.DictReader(f))
    assert float(first["shoulder_pan.pos"]) == pytest.approx(20.0, abs=1e-6)
    assert float(first["elbow_flex.pos"]) == pytest.approx(0.0, abs=1e-6)


def test_planner_handover_trajectory_refuses_a_clipped_home(no_zero_pan, tmp_path, capsys):
    out = tmp_path / "both.csv"
    code = main(
        ["handover", str(HANDOVER), "--limits", no_zero_pan, "--samples", "0"]
        + ["--trajectory", str(out)]
    )
    err = capsys.readouterr().err
    assert code == 2
    assert err == (
        "planner handover: error: start configuration: the default start is home (every "
        "joint at 0 deg), but shoulder_pan = 0.00 deg is outside its limits [10.00, 100.00] "
        "deg; the hand-over motion starts the working arm there: give it limits that "
        "contain 0 (--limits, joint_limits_deg)\n"
    )
    assert not out.exists()


def _helper_problem(start: str, limits: str = ""):
    text = HANDOVER.read_text()
    assert text.count("[helper_arm]\n") == 1
    extra = f"start_deg = {start}\n" + (f"joint_limits_deg = {limits}\n" if limits else "")
    data = text.replace("[helper_arm]\n", "[helper_arm]\n" + extra)
    from planner.io import parse_toml

    return parse_problem(parse_toml(data), source="h.toml", base_dir=PROBLEMS)


def test_a_helper_start_outside_its_limits_names_the_joint():
    problem = _helper_problem("{ shoulder_lift = 150.0 }")
    helper = helper_robot(problem)
    with pytest.raises(ProblemFileError) as err:
        helper_start(problem, helper)
    lo, hi = (math.degrees(v) for v in (helper.lower[1], helper.upper[1]))
    assert str(err.value) == (
        "h.toml: helper_arm.start_deg: the helper's start configuration: shoulder_lift = "
        f"150.00 deg is outside its limits [{lo:.2f}, {hi:.2f}] deg; give "
        "start_deg.shoulder_lift within them"
    )
    # a joint left at 0 that its limits exclude
    problem = _helper_problem("{ elbow_flex = 10.0 }", "{ shoulder_pan = [10.0, 100.0] }")
    with pytest.raises(ProblemFileError) as err:
        helper_start(problem, helper_robot(problem))
    assert str(err.value) == (
        "h.toml: helper_arm.start_deg: the helper's start configuration: shoulder_pan is not "
        "given, so 0 deg, which is outside its limits [10.00, 100.00] deg; give "
        "start_deg.shoulder_pan within them"
    )
    # within them: read in degrees
    problem = _helper_problem("{ shoulder_lift = 30.0 }")
    q = helper_start(problem, helper_robot(problem))
    assert q == pytest.approx(np.radians([0.0, 30.0, 0.0, 0.0, 0.0]), abs=1e-12)


def test_planner_handover_names_the_helper_joint(tmp_path, capsys):
    path = tmp_path / "h.toml"
    path.write_text(
        HANDOVER.read_text().replace(
            "[helper_arm]\n", "[helper_arm]\nstart_deg = { shoulder_lift = 150.0 }\n"
        )
    )
    code = main(["handover", str(path), "--samples", "0"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith(
        f"planner handover: error: {path}: helper_arm.start_deg: the helper's start "
        "configuration: shoulder_lift = 150.00 deg is outside its limits ["
    )
    assert err.endswith("deg; give start_deg.shoulder_lift within them\n")


def test_a_lekiwi_drive_names_the_travel_pose_its_reach_starts_from(tmp_path, capsys):
    """With a drive the reach starts from the travel pose, which no --start may replace:
    limits that exclude it are refused naming that pose (the message had named a start
    nobody gave)."""
    limits = tmp_path / "limits.toml"
    limits.write_text("[joints]\nshoulder_lift = [-80.0, 80.0]\n")
    out = tmp_path / "t.csv"
    lekiwi = str(PROBLEMS / "fix_lekiwi_wall_socket.toml")
    code = main(["trajectory", lekiwi, "--fix", "--limits", str(limits), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err == (
        "planner trajectory: error: start configuration: with a LeKiwi drive the reach "
        "starts from the arm's travel pose (0 -95 45 -90 0 deg), but arm_shoulder_lift = "
        "-95.00 deg is outside its limits [-80.00, 80.00] deg; give limits that hold the "
        "travel pose\n"
    )
    assert not out.exists()
