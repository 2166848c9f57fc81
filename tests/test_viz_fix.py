"""The 'fix' button's data: the placement planner's fix as a path of the scene."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from planner.errors import InputError
from planner.problem import load_problem, resolve_targets, robot_for
from planner.viz import ViewRequest, view_state
from planner.viz.fix import find_fix, fix_markdown

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def _load(name: str):
    problem = load_problem(PROBLEMS / name)
    return problem, robot_for(problem)


def test_fixture_move_ends_where_the_planner_puts_it():
    problem, robot = _load("fix_placement_usb_side_socket.toml")
    move = find_fix(problem, robot)
    assert move.kind == "fixture" and move.feasible
    ((name, (start, goal)),) = move.workpieces.items()
    w = problem.workpieces[name]
    assert start == pytest.approx((w.x, w.y, math.radians(w.yaw_deg)), abs=1e-12)
    assert move.workpiece_poses(0.0)[name] == pytest.approx(start, abs=1e-12)
    assert move.workpiece_poses(1.0)[name] == pytest.approx(goal, abs=1e-12)
    assert move.base_pose(0.5) is None
    # the page's verdict after the move: the target works (the fix's own promise: < 0.5 deg)
    rt = resolve_targets(problem, robot, workpiece_poses={name: goal})[0]
    st = view_state(robot, ViewRequest(rt.point, rt.approach, tolerance_deg=rt.tolerance_deg))
    assert st.verdict_name == "works"
    assert math.degrees(st.verdict.approach_error_rad) < 0.5


def test_turntable_move_turns_about_the_centre():
    problem, robot = _load("fix_turntable_mug_sideways.toml")
    move = find_fix(problem, robot)
    assert move.kind == "turntable" and move.feasible
    tt = problem.scene.turntable
    for s in (0.0, 0.3, 1.0):
        for name, (x, y, _) in move.workpiece_poses(s).items():
            w = problem.workpieces[name]
            r0 = math.hypot(w.x - tt.centre[0], w.y - tt.centre[1])
            assert math.hypot(x - tt.centre[0], y - tt.centre[1]) == pytest.approx(r0, abs=1e-12)
    end = move.workpiece_poses(1.0)
    for name, pose in end.items():
        w = problem.workpieces[name]
        want = tt.carry(w.x, w.y, math.radians(w.yaw_deg), move.turntable_deg)
        assert pose == pytest.approx(want, abs=1e-12)
    # the panel's account: the new angle in numbers, then the planner's line
    (line,) = move.goal_lines()
    assert line.startswith(f"turntable to {move.turntable_deg:.2f} deg")
    assert fix_markdown(move).endswith(move.summary)


def test_base_move_and_a_problem_without_a_fix():
    problem, robot = _load("fix_lekiwi_wall_socket.toml")
    move = find_fix(problem, robot)
    assert move.kind == "base" and move.feasible
    np.testing.assert_allclose(move.base_pose(0.0), robot.base_pose, atol=1e-12)
    x, y, yaw = move.base_pose(1.0)
    assert move.goal_lines() == [
        f"base to x {x:.3f} m, y {y:.3f} m, yaw {math.degrees(yaw):.1f} deg"
    ]
    assert f"x {x:.3f} m" in fix_markdown(move)
    plain, plain_robot = _load("stack_blocks.toml")
    with pytest.raises(InputError, match="nothing may move"):
        find_fix(plain, plain_robot)
