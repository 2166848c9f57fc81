"""Turntable angles: the closed form, the chosen angle, no-angle reports, invariances.

Tolerances: the closed form agrees with dense sampling to the sampling step (0.01 deg);
the chosen angle is the feasible one nearest the current angle to within the 2 deg kept
inside its interval; turning the scene about the pan axis leaves the angle unchanged to
0.05 deg; a 1 mm shift of the turntable moves it by less than 0.5 deg.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from placement_helpers import PROBLEMS, exact_residuals, problem_from, rotate_xy, toml_data

from planner.placement import choose_turntable_angle
from planner.placement.turntable import MARGIN_DEG, sinusoid_at_least
from planner.placement.verify import check_targets
from planner.problem import load_problem, resolve_targets, robot_for

MUG = "fix_turntable_mug_sideways.toml"
PAN_AXIS = (0.0388353, 0.0)


@pytest.fixture(scope="module")
def mug():
    problem = load_problem(PROBLEMS / MUG)
    robot = robot_for(problem)
    return problem, robot, choose_turntable_angle(problem, robot)


@pytest.mark.parametrize("seed", range(6))
def test_sinusoid_intervals_match_sampling(seed):
    rng = np.random.default_rng(seed)
    a, b, c = rng.normal(size=3)
    lo, hi = -math.pi, math.pi
    iv = sinusoid_at_least(a, b, c, lo, hi)
    x = np.linspace(lo, hi, 36001)
    f = a + b * np.cos(x) + c * np.sin(x)
    inside = np.zeros_like(x, dtype=bool)
    for s, e in iv:
        inside |= (x >= s) & (x <= e)
    step = x[1] - x[0]
    wrong = inside != (f >= 0)
    if wrong.any():  # disagreements only within one sample of an interval end
        ends = np.array([v for s, e in iv for v in (s, e)])
        assert np.all(np.min(np.abs(x[wrong][:, None] - ends[None, :]), axis=1) <= step)


def test_mug_angle_makes_the_handle_radial(mug):
    problem, robot, r = mug
    assert r.status == "optimal"
    assert any(a <= r.angle_deg <= b for a, b in r.intervals_deg)
    # the handle points sideways now: a quarter turn puts it on the radial line
    assert abs(abs(r.angle_deg) - 90.0) < 3.0
    tt = problem.scene.turntable
    w = problem.workpieces["mug"]
    pose = tt.carry(w.x, w.y, math.radians(w.yaw_deg), r.angle_deg)
    after = resolve_targets(problem, robot, workpiece_poses={"mug": pose})
    for err, pos in exact_residuals(robot, after):
        assert err < 0.5 and pos < 0.5


def test_chosen_angle_is_the_smallest_turn(mug):
    _p, _r, r = mug
    best = min(
        (0.0 if a <= r.current_deg <= b else min(abs(a - r.current_deg), abs(b - r.current_deg)))
        for a, b in r.intervals_deg
    )
    assert abs(r.rotation_deg) <= best + MARGIN_DEG + 1e-9


def test_no_angle_is_reported_when_the_turntable_is_out_of_reach(mug):
    data = toml_data(MUG)
    data["scene"]["turntable"]["centre"] = [0.62, 0.0]
    data["workpieces"]["mug"]["x"] = 0.62
    r = choose_turntable_angle(problem_from(data), mug[1])
    assert r.status == "infeasible" and r.angle_deg is None
    assert r.reason.startswith("no turntable angle works")


@pytest.mark.parametrize("angle_deg", [-20.0, 25.0])
def test_turning_the_scene_about_the_pan_axis_keeps_the_angle(mug, angle_deg):
    _p, robot, r0 = mug
    a = math.radians(angle_deg)
    data = toml_data(MUG)
    tt = data["scene"]["turntable"]
    tt["centre"] = rotate_xy(tt["centre"], a, PAN_AXIS)
    w = data["workpieces"]["mug"]
    w["x"], w["y"] = rotate_xy((w["x"], w["y"]), a, PAN_AXIS)
    w["yaw_deg"] += angle_deg
    r = choose_turntable_angle(problem_from(data), robot)
    assert abs(r.angle_deg - r0.angle_deg) < 0.05


def test_a_small_shift_gives_a_small_change(mug):
    _p, robot, r0 = mug
    data = toml_data(MUG)
    data["scene"]["turntable"]["centre"][1] += 0.001
    data["workpieces"]["mug"]["y"] += 0.001
    r = choose_turntable_angle(problem_from(data), robot)
    assert abs(r.angle_deg - r0.angle_deg) < 0.5


@pytest.mark.parametrize("top_deg,works", [(85.0, True), (60.0, False)])
def test_best_angle_in_range_when_none_is_exact(top_deg, works):
    """The exact angles (88.7..91.3 deg) lie outside a range [0, 85]: the range's best
    angle (its end, 4.4 deg off against an 8 deg tolerance) is the answer, said not exact;
    [0, 60] leaves 30 deg at best, and no angle works."""
    data = toml_data("fix_turntable_mug_sideways.toml")
    data["scene"]["turntable"]["range_deg"] = [0.0, top_deg]
    problem = problem_from(data)
    robot = robot_for(problem)
    sol = choose_turntable_angle(problem, robot)
    if not works:
        assert not sol.feasible and "outside the turntable's range" in sol.reason
        return
    assert sol.feasible and sol.status == "optimal" and sol.intervals_deg == ()
    assert sol.angle_deg == pytest.approx(top_deg, abs=0.05)
    assert "exact" in sol.reason
    (t,) = sol.targets
    assert (
        t.within_tolerance and 2.0 < math.degrees(max(t.approach_error_rad, t.jaw_error_rad)) < 8.0
    )
    # no angle of the range does better (a scan of its last 10 deg)
    for a in np.linspace(top_deg - 10.0, top_deg, 11):
        poses = {
            n: problem.scene.turntable.carry(
                problem.workpieces[n].x, problem.workpieces[n].y, 0.0, float(a)
            )
            for n in problem.scene.turntable.carries
        }
        (c,) = check_targets(robot, resolve_targets(problem, robot, workpiece_poses=poses))
        assert (
            max(c.approach_error_rad, c.jaw_error_rad)
            >= max(t.approach_error_rad, t.jaw_error_rad) - 1e-6
        )
