"""Exact-pose IK behind the reach intervals (planner.placement.reach.exact_pose), and the
reach intervals themselves, on the SO-101 and on an arm whose tool point lies on the roll
axis (no lateral offset).

Tolerances: a configuration it returns puts the tool point on the target to 1e-9 m and
the tool axis on the asked axis to 1e-9 (unit vectors), with shoulder_lift, elbow_flex,
wrist_flex and wrist_roll inside their limits; its margin is the smallest distance of
those joints from a limit, to 1e-9 rad, when the two-link reach does not bind.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from placement_helpers import PROBLEMS
from utils import write_urdf

from planner import load_robot
from planner.analytic import analytic_ik_many, planar_arm
from planner.approach import ApproachSet, best_approach
from planner.placement import place_fixture
from planner.placement.reach import arm_frame, exact_pose, radial_reach
from planner.problem import load_problem, robot_for


@pytest.fixture(scope="module")
def so101():
    return robot_for(load_problem(PROBLEMS / "fix_placement_usb_side_socket.toml"))


@pytest.mark.parametrize("seed", range(3))
def test_exact_pose_configurations_are_exact_and_inside_the_limits(so101, seed):
    """Targets and axes from random configurations inside the limits, pan within 80 deg
    of the middle of its range (exact_pose keeps to the front half of the pan circle),
    so each row has an answer: every row is found (those near a roll at which the tool
    point's lateral offset peaks, where the roll root is double, too: the lateral
    equations are the analytic IK's kernel), and each answer reproduces its target."""
    rng = np.random.default_rng(seed)
    lo, hi = so101.lower, so101.upper
    Q = rng.uniform(lo + 0.05, hi - 0.05, size=(300, 5))
    Q[:, 0] = 0.5 * (lo[0] + hi[0]) + rng.uniform(-1.4, 1.4, size=300)
    P, A = zip(*(so101.fk_position_axis(q) for q in Q), strict=True)
    P, A = np.array(P), np.array(A)
    q, ok, margin = exact_pose(arm_frame(so101), P, A)
    assert ok.all()
    for qi, p, a, m in zip(q[ok], P[ok], A[ok], margin[ok], strict=True):
        p2, a2 = so101.fk_position_axis(qi)
        assert np.linalg.norm(p2 - p) < 1e-9 and np.linalg.norm(a2 - a) < 1e-9
        assert np.all(qi[1:] >= lo[1:] - 1e-12) and np.all(qi[1:] <= hi[1:] + 1e-12)
        joints = min(np.min(qi[1:4] - lo[1:4]), np.min(hi[1:4] - qi[1:4]))
        assert m <= joints + 1e-9


# ------------------------------------------- an arm whose tool point lies on the roll axis


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    """The toy arm of tests/utils.py: its tool point lies on the roll axis (no lateral
    offset: the roll moves neither the tool point nor the tool axis)."""
    return load_robot(write_urdf(tmp_path_factory.mktemp("toy") / "toy.urdf"), tool_frame="tool")


def _toy_poses(toy, seed, n=200):
    rng = np.random.default_rng(seed)
    lo, hi = toy.lower, toy.upper
    Q = rng.uniform(lo + 0.05, hi - 0.05, size=(n, 5))
    P, A = zip(*(toy.fk_position_axis(q) for q in Q), strict=True)
    return Q, np.array(P), np.array(A)


def test_the_toy_has_no_lateral_offset(toy):
    _, kc, ks = planar_arm(toy).lateral_coeffs
    assert math.hypot(kc, ks) == 0.0
    assert arm_frame(toy).lateral_amplitude_m == 0.0


@pytest.mark.parametrize("seed", range(2))
def test_exact_pose_without_a_tool_offset_solves_what_analytic_ik_solves(toy, seed):
    """200 random poses of the toy (pan within +-1.45 rad of the middle: the front half
    exact_pose keeps to): analytic_ik_many solves every one, and so does exact_pose, each
    answer reproducing its pose to 1e-9 m / 1e-9 with every joint inside its limits."""
    _, P, A = _toy_poses(toy, seed)
    _, count = analytic_ik_many(planar_arm(toy), P, A)
    assert (count > 0).all()
    q, ok, margin = exact_pose(arm_frame(toy), P, A)
    assert ok.all()
    lo, hi = toy.lower, toy.upper
    for qi, p, a, m in zip(q, P, A, margin, strict=True):
        p2, a2 = toy.fk_position_axis(qi)
        assert np.linalg.norm(p2 - p) < 1e-9 and np.linalg.norm(a2 - a) < 1e-9
        assert np.all(qi >= lo - 1e-12) and np.all(qi <= hi + 1e-12)
        assert 0.0 <= m <= min(np.min(qi[1:4] - lo[1:4]), np.min(hi[1:4] - qi[1:4])) + 1e-9


@pytest.mark.parametrize("seed", range(2))
def test_radial_reach_without_a_tool_offset_holds_what_best_approach_reaches(toy, seed):
    """Every random toy pose in front of the pan axis (its distance rho along the arm
    plane's forward direction > 0) is reached exactly by best_approach (error < 1e-7
    deg), and radial_reach for its height and axis contains its rho (to 1e-6 m, the
    bisection's tolerance), with a lateral band of zero width on the radial line."""
    Q, P, A = _toy_poses(toy, seed)
    frame = arm_frame(toy)
    arm = planar_arm(toy)
    tested = 0
    for q, p, a in zip(Q, P, A, strict=True):
        az = frame.azimuth_mid_rad + frame.pan_sign * (q[0] - frame.pan_mid_rad)
        e = np.array([math.cos(az), math.sin(az)])
        rho = float((p[:2] - frame.pan_point) @ e)
        if rho <= 0:
            continue
        tested += 1
        ex = best_approach(arm, p, ApproachSet.single(a))
        assert math.degrees(ex.error_rad) < 1e-7
        reach = radial_reach(toy, float(p[2]), float(a[:2] @ e), float(a[2]))
        assert reach.margin(rho) >= -1e-6, (rho, reach.intervals_m)
        lo, hi = reach.lateral_band_m
        assert hi - lo == 0.0 and abs(lo) < 1e-12
    assert tested >= 150


def test_top_down_radial_reach_without_a_tool_offset(toy):
    """Top-down poses of the toy (wrist set so the tool points straight down): their
    horizontal distance from the pan axis lies in radial_reach's annulus (to 1e-6 m)."""
    rng = np.random.default_rng(3)
    tested = 0
    for _ in range(400):
        q = rng.uniform(toy.lower + 0.05, toy.upper - 0.05)
        q[3] = math.pi / 2 - q[1] - q[2]  # the flex angles add up to the tool's pitch
        if not toy.lower[3] + 1e-3 <= q[3] <= toy.upper[3] - 1e-3:
            continue
        p, a = toy.fk_position_axis(q)
        assert a[2] < -1 + 1e-12
        tested += 1
        reach = radial_reach(toy, float(p[2]), 0.0, -1.0)
        assert reach.vertical
        assert reach.margin(float(np.linalg.norm(p[:2] - arm_frame(toy).pan_point))) >= -1e-6
    assert tested >= 50


TOY_FIXTURE = """\
description = "the toy arm: a socket on the side of a block that may be moved"
robot = { urdf = "toy.urdf", tool_frame = "tool" }

[workpieces.block]
x = 0.15
y = 0.0
footprint = [[-0.02, -0.02], [0.02, -0.02], [0.02, 0.02], [-0.02, 0.02]]

[workpieces.block.placement]
region = [[0.05, -0.2], [0.3, -0.2], [0.3, 0.2], [0.05, 0.2]]
error_mm = 1.0
error_deg = 1.0

[[targets]]
name = "side"
frame = "block"
point = [0.0, 0.025, 0.06]
approach = { kind = "axis", axis = [0.0, -1.0, 0.0] }
tolerance_deg = 2.0
tolerance_mm = 1.0
"""


def test_fixture_placement_on_an_arm_without_a_tool_offset(tmp_path):
    """The toy arm reaches a side socket once the block is turned (it was called
    unplaceable when the reach intervals divided by the roll's zero lateral reach): the
    placement is optimal and exact IK confirms it (approach error < 1e-6 deg, tool point
    within 1e-6 mm)."""
    write_urdf(tmp_path / "toy.urdf")
    (tmp_path / "toy_fix.toml").write_text(TOY_FIXTURE)
    problem = load_problem(tmp_path / "toy_fix.toml")
    r = place_fixture(problem)
    assert r.status == "optimal"
    (t,) = r.targets
    assert math.degrees(t.approach_error_rad) < 1e-6 and 1000 * t.position_error_m < 1e-6
