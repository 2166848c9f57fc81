"""Targets that require a jaw line: the best pose for axis and jaw together, the verdict on
the larger error, and the trajectory's goal and final check."""

from __future__ import annotations

import math

import numpy as np
import pytest
from placement_helpers import PROBLEMS, problem_from, toml_data
from scipy.optimize import minimize

from planner import load_robot
from planner.approach import ApproachSet, best_approach
from planner.ik import best_jaw_pose, jaw_error_rad
from planner.problem import load_problem, resolve_targets, robot_for
from planner.trajectory import request_from_problem
from planner.verdict import check_problem, judge_target


def _line_angle(x, j) -> float:
    return math.atan2(float(np.linalg.norm(np.cross(x, j))), abs(float(x @ j)))


def _brute(robot, p, axis, jaw, radius, rng, starts=16) -> float:
    """SLSQP from random starts on min t s.t. chord^2(axis), chord^2(jaw line) <= t and
    the tool point on p (or within radius): the least larger angle found."""
    best = math.inf
    for _ in range(starts):
        q0 = robot.lower + rng.random(5) * (robot.upper - robot.lower)

        def orient(z):
            T = robot.fk(z[:5])
            a, x = T[:3, 2], T[:3, 0]
            return np.array(
                [
                    z[5] - np.sum((a - axis) ** 2),
                    z[5] - min(np.sum((x - jaw) ** 2), np.sum((x + jaw) ** 2)),
                ]
            )

        def place(z):
            d = robot.fk(z[:5])[:3, 3] - p
            return d if radius == 0 else np.array([radius**2 - d @ d])

        res = minimize(
            lambda z: z[5],
            np.r_[q0, 4.0],
            method="SLSQP",
            bounds=[*zip(robot.lower, robot.upper, strict=True), (0.0, 4.0)],
            constraints=[
                {"type": "ineq", "fun": orient},
                {"type": "eq" if radius == 0 else "ineq", "fun": place},
            ],
            options={"maxiter": 300, "ftol": 1e-14},
        )
        T = robot.fk(res.x[:5])
        if np.linalg.norm(T[:3, 3] - p) <= radius * (1 + 1e-6) + 1e-8:
            a, x = T[:3, 2], T[:3, 0]
            e = max(
                _line_angle(a, axis) if a @ axis > 0 else math.pi - _line_angle(a, axis),
                _line_angle(x, jaw),
            )
            best = min(best, e)
    return best


@pytest.mark.parametrize("name", ["so101", "koch"])
def test_best_jaw_pose_is_never_above_a_multistart_brute_force(name):
    """Random reachable points, axes near and far from the arm's, random jaw lines, the
    tool point exact or within 3 mm: the planner's larger error is never above SLSQP's
    from 16 random starts (an independent optimiser on the same forward kinematics), and
    its figures are those of its configuration."""
    robot = load_robot(name)
    rng = np.random.default_rng(5)
    for k in range(4):
        q = robot.lower + rng.random(5) * (robot.upper - robot.lower)
        T = robot.fk(q)
        p = T[:3, 3]
        axis = T[:3, 2] + rng.normal(size=3) * (0.0, 0.1, 0.5, 0.2)[k]
        axis /= np.linalg.norm(axis)
        jaw = rng.normal(size=3)
        jaw -= (jaw @ axis) * axis
        jaw /= np.linalg.norm(jaw)
        aset = ApproachSet.single(axis, jaw=jaw)
        radius = (0.0, 0.003)[k % 2]
        jp = best_jaw_pose(robot, p, aset, radius, exact=best_approach(robot, p, aset))
        assert jp is not None
        brute = _brute(robot, p, axis, jaw, radius, rng)
        assert jp.error_rad <= brute + 1e-6, (k, math.degrees(jp.error_rad), math.degrees(brute))
        Tq = robot.fk(jp.q)
        assert np.linalg.norm(Tq[:3, 3] - p) == pytest.approx(jp.position_error_m, abs=1e-12)
        assert jp.position_error_m <= radius + 1e-8
        assert _line_angle(Tq[:3, 0], jaw) == pytest.approx(jp.jaw_error_rad, abs=1e-9)
        assert float(aset.distance(Tq[:3, 2])) == pytest.approx(jp.axis_error_rad, abs=1e-12)


def test_verdict_counts_the_jaw_line_and_names_it():
    """The mug handle (axis radially outward, jaw across it): with the roll free the axis
    is exact; with the jaw line the best pose on the target leaves about 1.5 deg of each.
    Against a 0.5 deg tolerance and a 1 um ball the verdict is marginal, for the jaw."""
    problem = load_problem(PROBLEMS / "mug_handle_toward_base.toml")
    robot = robot_for(problem)
    (t,) = resolve_targets(problem, robot)
    assert t.approach.jaw is not None
    ex = best_approach(robot, t.point, t.approach)
    assert math.degrees(ex.error_rad) < 1e-6  # roll free: exact
    v = judge_target(robot, t.point, t.approach, 0.5, 0.001, exact=ex)
    assert v.verdict == "marginal" and v.reason == "jaw"
    assert 1.0 < v.jaw_error_deg < 2.0 and 1.0 < v.approach_error_deg < 2.0
    T = robot.fk(v.q)
    assert _line_angle(T[:3, 0], t.approach.jaw_for(t.approach.nearest(T[:3, 2]))) == pytest.approx(
        v.jaw_error_rad, abs=1e-9
    )
    assert jaw_error_rad(robot, v.q, t.approach) == pytest.approx(v.jaw_error_rad, abs=1e-12)
    # the shipped tolerance (8 deg, 4 mm): works, and the row says the jaw error
    (row,) = check_problem(problem, fix=False)
    d = row.to_dict()
    assert d["verdict"] == "works" and d["jaw_error_deg"] is not None
    assert max(d["approach_error_deg"], d["jaw_error_deg"]) <= 8.0


def test_roll_free_targets_have_no_jaw_figure():
    rows = check_problem(PROBLEMS / "pick_cube_into_bin.toml", fix=False)
    assert all(r.to_dict()["jaw_error_deg"] is None for r in rows)


def test_trajectory_goal_holds_the_jaw_line():
    """stack_blocks: the jaw along the block's x. The trajectory's goal is the best pose
    with the jaw line (the exact IK's roll-free goal had it 41 deg off), and its task
    checks the jaw line."""
    problem = load_problem(PROBLEMS / "stack_blocks.toml")
    req = request_from_problem(problem, "grasp_block_a")
    assert req.task.jaw is not None and not req.task.roll_free
    aset = req.target.approach
    assert math.degrees(jaw_error_rad(req.robot, req.q_goal, aset)) < 0.01
    T = req.robot.fk(req.q_goal)
    assert np.linalg.norm(T[:3, 3] - req.target.point) < 1e-8
    assert _line_angle(T[:3, 0], req.task.jaw) < math.radians(0.01)


def test_turntable_fix_reports_the_jaw_line():
    """The turntable mug: the angle makes the axis radial with the roll free; the jaw line
    (across the handle) then leaves a residual, reported and within tolerance."""
    data = toml_data("fix_turntable_mug_sideways.toml")
    (row,) = check_problem(problem_from(data), fix=True)
    fix = row.to_dict()["fix"]
    res = fix["residuals"]
    assert res["jaw_error_deg"] is not None and res["all_within_tolerance"]
    assert "jaw error" in fix["text"]
