"""Numerical edge cases with known answers: where the arm plane is undefined, at the reach
boundary and a hair beyond, a vertical approach exactly and 1e-9 rad off it, joints
exactly at their limits, the fully stretched arm, the wrist-flex limit that decides a
top-down grasp, and tolerances exactly at the verdict thresholds.

Each expected value comes from geometry, not from the planner: closed-form planar IK of
the toy arm in ``tests/utils.py`` (exact axes, link lengths 0.1 m and 0.1 m, the tool 0.08
m past the wrist on the roll axis, no lateral offsets), a configuration's own forward
kinematics (the pose it reaches is reachable with error 0), the 1-Lipschitz bound
|error(a1) - error(a2)| <= angle(a1, a2), and the brute-force references of
``tests/brute_force.py``. Every tolerance is stated.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from brute_force import exact_multistart, poe_arm
from scipy.optimize import minimize
from utils import write_urdf

from planner import load_robot
from planner.analytic import planar_arm
from planner.approach import ApproachSet, best_approach
from planner.ik import solve_ik
from planner.verdict import MARGINAL_DEG, judge_target

DOWN = np.array([0.0, 0.0, -1.0])


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    return load_robot(write_urdf(tmp_path_factory.mktemp("toy") / "toy.urdf"), tool_frame="tool")


def _tilted(axis: np.ndarray, towards: np.ndarray, angle: float) -> np.ndarray:
    """``axis`` turned by ``angle`` [rad] towards the perpendicular ``towards``."""
    return math.cos(angle) * axis + math.sin(angle) * towards


# ------------------------------------------------------------ the toy arm in closed form

# pan about z at the origin, the shoulder 0.1 m up, upper arm and forearm 0.1 m, the tool
# 0.08 m past the wrist_flex axis on the roll axis; at q = 0 everything points along +x,
# and a positive flex angle turns +x towards -z (about +y)
TOY_SHOULDER_Z, TOY_L1, TOY_L2, TOY_TOOL = 0.1, 0.1, 0.1, 0.08
TOY_FLEX_LIMIT = 1.5  # [rad], every flex joint of the toy URDF


def toy_planar_ik(x: float, z: float, pitch: float, elbow: int) -> tuple[float, float, float]:
    """(lift, elbow, wrist) [rad] putting the toy's tool point at (x, 0, z) with the tool
    axis pitched ``pitch`` below horizontal (pi/2: straight down); elbow = +1 or -1."""
    wx = x - TOY_TOOL * math.cos(pitch)
    wz = z + TOY_TOOL * math.sin(pitch) - TOY_SHOULDER_Z
    c = (wx * wx + wz * wz - TOY_L1**2 - TOY_L2**2) / (2 * TOY_L1 * TOY_L2)
    qe = elbow * math.acos(max(-1.0, min(1.0, c)))
    alpha = math.atan2(-wz, wx)  # below horizontal
    ql = alpha - math.atan2(TOY_L2 * math.sin(qe), TOY_L1 + TOY_L2 * math.cos(qe))
    return ql, qe, pitch - ql - qe


def test_toy_closed_form_matches_its_forward_kinematics(toy):
    """The closed form above is right: FK of its answer is the requested pose (1e-12)."""
    for x, z, pitch in [(0.15, 0.05, math.pi / 2), (0.2, 0.1, 0.3), (0.12, -0.02, 1.0)]:
        ql, qe, qw = toy_planar_ik(x, z, pitch, +1)
        p, a = toy.fk_position_axis(np.array([[0.0, ql, qe, qw, 0.0]]))
        assert np.abs(p[0] - [x, 0.0, z]).max() <= 1e-12
        assert np.abs(a[0] - [math.cos(pitch), 0.0, -math.sin(pitch)]).max() <= 1e-12


# ------------------------------------------------------------------ on the pan axis


def test_target_on_the_pan_axis(so101):
    """On the pan axis the arm plane is undefined: every horizontal approach is radial, so
    the azimuth part of the error is 0 and turning the required axis about the pan axis
    (within the pan range) leaves the error unchanged; the pitch part is the brute-force
    optimum. A point 1e-9 m off the axis gives the same answer."""
    arm = planar_arm(so101)
    c = arm.A0[:3, 3]
    p = np.array([c[0], c[1], 0.35])
    reference = None
    for theta_deg in (-40.0, 0.0, 30.0, 60.0):
        t = math.radians(theta_deg)
        a = np.array([math.cos(t), math.sin(t), 0.0])
        ex = best_approach(arm, p, ApproachSet.single(a))
        assert ex.reachable
        assert ex.azimuth_error_rad == pytest.approx(0.0, abs=1e-9)
        assert 0.0 <= ex.lower_bound_rad <= ex.error_rad + 1e-12
        if reference is None:
            reference = ex.error_rad
        assert ex.error_rad == pytest.approx(reference, abs=math.radians(1e-3))
        ik = solve_ik(so101, p, a)
        assert np.all(np.isfinite(ik.q)) and so101.within_limits(ik.q, tol=0.0)
        assert math.isfinite(ik.position_error_m) and math.isfinite(ik.approach_error_rad)
    # the brute-force exact-position optimum (SLSQP from 40 starts) for the +x approach
    a0 = np.array([1.0, 0.0, 0.0])
    value, _, axis = exact_multistart(
        poe_arm(so101), p, lambda a: (float((a - a0) @ (a - a0)), 2 * (a - a0)), starts=40
    )
    assert axis is not None
    assert reference == pytest.approx(math.acos(float(axis @ a0)), abs=math.radians(1e-3))
    off = best_approach(arm, p + np.array([1e-9, 0.0, 0.0]), ApproachSet.single(a0))
    assert off.error_rad == pytest.approx(reference, abs=math.radians(1e-3))


# ------------------------------------------------------------ the reach boundary


@pytest.fixture(scope="module")
def max_reach(so101):
    """The configuration of largest horizontal reach from the pan axis (SLSQP on FK from
    30 seeded starts, independent of the planner's IK), its tool point and axis, and the
    outward radial direction there."""
    c = planar_arm(so101).A0[:3, 3]

    def minus_radius(q):
        p, _ = so101.fk_position_axis(np.asarray(q)[None])
        return -math.hypot(p[0, 0] - c[0], p[0, 1] - c[1])

    rng = np.random.default_rng(0)
    best = min(
        (
            minimize(
                minus_radius,
                q0,
                method="SLSQP",
                bounds=list(zip(so101.lower, so101.upper, strict=True)),
                options={"ftol": 1e-15, "maxiter": 500},
            )
            for q0 in rng.uniform(so101.lower, so101.upper, size=(30, 5))
        ),
        key=lambda r: r.fun,
    )
    p, a = (v[0] for v in so101.fk_position_axis(best.x[None]))
    radial = np.array([p[0] - c[0], p[1] - c[1], 0.0])
    return best.x, p, a, radial / np.linalg.norm(radial), -best.fun


def test_reach_boundary_is_reachable(so101, max_reach):
    """The farthest point the arm reaches (0.4408 m from the pan axis, as planner describe
    reports) is reachable: the weighted IK puts the tool point on it (1e-10 m) with its
    own axis (1e-6 rad), and says so (status optimal, distance to reach 0)."""
    q, p, a, _, radius = max_reach
    assert radius == pytest.approx(0.4408, abs=5e-5)
    assert so101.within_limits(q, tol=0.0)
    for exact_position in (False, True):
        ik = solve_ik(so101, p, a, exact_position=exact_position)
        assert ik.status == "optimal"
        assert ik.reachable
        assert ik.position_error_m <= 1e-10
        assert ik.distance_to_reach_m == 0.0
        assert ik.approach_error_rad <= 1e-6


@pytest.mark.parametrize("beyond_m", [1e-6, 1e-3])
def test_a_hair_beyond_the_reach(so101, max_reach, beyond_m):
    """A point beyond the farthest reach along the outward radial line is out of reach by
    exactly that much: the radius from the pan axis is 1-Lipschitz, so no reachable point
    is nearer than the distance in radius, and the farthest point is that near.
    Tolerance 1e-9 m."""
    _, p, a, radial, _ = max_reach
    target = p + beyond_m * radial
    for exact_position in (False, True):
        ik = solve_ik(so101, target, a, exact_position=exact_position)
        assert ik.status == "out_of_reach"
        assert not ik.reachable
        assert ik.distance_to_reach_m == pytest.approx(beyond_m, abs=1e-9)
        assert ik.position_error_m == pytest.approx(beyond_m, abs=1e-9)
        assert so101.within_limits(ik.q, tol=0.0)


def test_toy_reach_boundary_and_the_position_tolerance(toy):
    """The toy stretched straight out reaches x = 0.1 + 0.1 + 0.08 = 0.28 m at the shoulder
    height 0.1 m. A target 4 mm beyond is out of reach by 4 mm (1e-9 m); with a position
    tolerance of 4 mm + 1e-6 mm the verdict rests on the approach (here exact: works),
    with 4 mm - 1e-6 mm it is impossible, for reach."""
    a = np.array([1.0, 0.0, 0.0])
    edge = np.array([0.28, 0.0, TOY_SHOULDER_Z])
    ik = solve_ik(toy, edge, a)
    assert ik.reachable and ik.position_error_m <= 1e-10 and ik.approach_error_rad <= 1e-8
    far = edge + np.array([0.004, 0.0, 0.0])
    ik = solve_ik(toy, far, a)
    assert ik.status == "out_of_reach"
    assert ik.distance_to_reach_m == pytest.approx(0.004, abs=1e-9)
    inside = judge_target(toy, far, a, tolerance_deg=1.0, tolerance_mm=4.0 + 1e-6)
    assert inside.verdict == "works"
    assert inside.position_error_m == pytest.approx(0.004, abs=1e-8)
    assert inside.approach_error_deg <= 1e-6
    outside = judge_target(toy, far, a, tolerance_deg=1.0, tolerance_mm=4.0 - 1e-6)
    assert outside.verdict == "impossible" and outside.reason == "reach"


# --------------------------------------------------------------- vertical approaches


def test_vertical_exactly_and_1e_9_rad_off_on_the_toy(toy):
    """The toy holds its tool straight down at (0.15, 0, 0.05) (closed form: wrist 1.068
    rad, inside its 1.5 rad limit), so the error there is 0; tilted 1e-9 rad within the arm
    plane it is still 0; tilted 1e-9 rad sideways it is exactly 1e-9 rad: the toy's arm
    plane cannot turn at that point (no lateral offsets), and the sideways tilt is the
    azimuth error. Tolerance 1e-12 rad (the angle is computed with atan2; arccos would read
    1e-9 rad as 0)."""
    p = np.array([0.15, 0.0, 0.05])
    _, _, qw = toy_planar_ik(0.15, 0.05, math.pi / 2, +1)
    assert qw == pytest.approx(1.0682, abs=1e-4) and qw < TOY_FLEX_LIMIT
    arm = planar_arm(toy)
    expected = {
        "down": (DOWN, 0.0),
        "in-plane 1e-9": (_tilted(DOWN, np.array([1.0, 0.0, 0.0]), 1e-9), 0.0),
        "sideways 1e-9": (_tilted(DOWN, np.array([0.0, 1.0, 0.0]), 1e-9), 1e-9),
    }
    for name, (a, error) in expected.items():
        ex = best_approach(arm, p, ApproachSet.single(a))
        assert ex.reachable, name
        assert ex.error_rad == pytest.approx(error, abs=1e-12), name
        assert ex.lower_bound_rad <= ex.error_rad + 1e-15, name
        ik = solve_ik(toy, p, a)
        assert ik.approach_error_rad == pytest.approx(error, abs=1e-10), name
        assert ik.position_error_m <= 1e-12, name
    vertical = best_approach(arm, p, ApproachSet.vertical())
    assert vertical.error_rad == pytest.approx(0.0, abs=1e-12)


def test_vertical_exactly_and_1e_9_rad_off_on_the_so101(so101):
    """On the SO-101 (its tool axis leaves the arm plane by up to 6e-6, the rounding of the
    reference URDF's rpy) straight down at (0.25, 0, 0.05) is 3.67e-6 rad off at best (the
    brute-force optimum, 1e-8 rad). Tilting the required axis by 1e-9 rad changes the best
    error by at most 1e-9 rad (1-Lipschitz; slack 1e-11 rad for the solver)."""
    p = np.array([0.25, 0.0, 0.05])
    arm = planar_arm(so101)
    down = best_approach(arm, p, ApproachSet.single(DOWN))
    _, _, axis = exact_multistart(
        poe_arm(so101), p, lambda a: (float((a - DOWN) @ (a - DOWN)), 2 * (a - DOWN)), starts=40
    )
    assert down.error_rad == pytest.approx(math.acos(float(axis @ DOWN)), abs=1e-8)
    assert down.error_rad == pytest.approx(3.667e-6, abs=5e-9)
    for towards in ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]):
        a = _tilted(DOWN, np.array(towards), 1e-9)
        off = best_approach(arm, p, ApproachSet.single(a))
        assert abs(off.error_rad - down.error_rad) <= 1e-9 + 1e-11
        ik = solve_ik(so101, p, a)
        assert abs(ik.approach_error_rad - down.error_rad) <= 1e-9 + 1e-10


# ---------------------------------------------------------- joints at their limits


def _limit_poses(robot):
    mid = 0.5 * (robot.lower + robot.upper)
    return {
        "every joint at its upper limit": robot.upper.copy(),
        "every joint at its lower limit": robot.lower.copy(),
        "the three flex joints at their upper limits": np.r_[mid[0], robot.upper[1:4], mid[4]],
        "the three flex joints at their lower limits": np.r_[mid[0], robot.lower[1:4], mid[4]],
        "shoulder_pan at its upper limit": np.r_[robot.upper[0], mid[1:]],
        "wrist_roll at its lower limit": np.r_[mid[:4], robot.lower[4]],
    }


@pytest.mark.parametrize("pose", list(_limit_poses(load_robot("so101"))))
def test_joints_exactly_at_their_limits(so101, pose):
    """A pose with joints exactly at their limits reaches its own tool point and axis: the
    exact-position answer and the weighted IK find error 0 (1e-6 rad) with the tool point
    on the target (1e-9 m), never outside the limits (not by 1e-15 rad), and the certified
    lower bound is 0 (it can never exceed an error the arm attains: with the three flex
    joints at their upper limits the exact-position configurations are one isolated pose,
    which the analysis alone missed, reporting 69.4 deg "certified")."""
    q = _limit_poses(so101)[pose]
    p, a = (v[0] for v in so101.fk_position_axis(q[None]))
    for exact_position in (False, True):
        ik = solve_ik(so101, p, a, exact_position=exact_position)
        assert ik.status == "optimal", pose
        assert ik.approach_error_rad <= 1e-6, pose
        assert ik.position_error_m <= 1e-9, pose
        assert ik.lower_bound_rad <= ik.approach_error_rad + 1e-12, pose
        assert so101.within_limits(ik.q, tol=0.0), pose
    v = judge_target(so101, p, a, tolerance_deg=0.01, tolerance_mm=0.01)
    assert v.verdict == "works" and v.lower_bound_rad <= 1e-6, pose


def test_every_joint_at_its_upper_limit_is_reported_active(so101):
    """The weighted IK of the all-upper pose lists every joint as at its maximum."""
    p, a = (v[0] for v in so101.fk_position_axis(so101.upper[None]))
    ik = solve_ik(so101, p, a)
    assert set(ik.active_limits) == {f"{n}.max" for n in so101.joint_names}


# ------------------------------------------------------------ the stretched arm


def test_fully_stretched_arm(so101):
    """With the elbow at the angle that lines the forearm up with the upper arm, the
    shoulder_lift axis is upper arm + forearm = 116.00 + 135.00 = 251.00 mm from the
    wrist_flex axis (planner describe's link lengths; 1e-5 m), the largest it gets; the
    pose is singular (the Jacobian loses rank) and the IK still recovers it: error 0
    (1e-6 rad), tool point on target (1e-9 m)."""

    def span(qe: float) -> float:
        q = np.zeros((1, 5))
        q[0, 2] = qe
        F = so101.joint_frames(q)[0]
        d = F[3, :3, 3] - F[1, :3, 3]
        n = F[1, :3, 2]  # the flex axes are parallel: measure in the arm plane
        return float(np.linalg.norm(d - (d @ n) * n))

    lo, hi = float(so101.lower[2]), float(so101.upper[2])
    grid = np.linspace(lo, hi, 2001)
    k = int(np.argmax([span(v) for v in grid]))
    res = minimize(lambda v: -span(float(v[0])), [grid[k]], bounds=[(lo, hi)], method="L-BFGS-B")
    qe = float(res.x[0])
    assert span(qe) == pytest.approx(0.116 + 0.135, abs=1e-5)
    for lift_deg in (-60.0, 0.0, 45.0):
        q = np.array([0.0, math.radians(lift_deg), qe, 0.0, 0.0])
        p, a = (v[0] for v in so101.fk_position_axis(q[None]))
        for exact_position in (False, True):
            ik = solve_ik(so101, p, a, exact_position=exact_position)
            assert ik.approach_error_rad <= 1e-6, lift_deg
            assert ik.position_error_m <= 1e-9, lift_deg


# ------------------------------------------------ the wrist-flex limit and top-down


def _toy_best_pitch(x: float, z: float, wrist_upper: float) -> float:
    """The largest pitch <= pi/2 at which the toy reaches (x, 0, z) with wrist_flex at most
    ``wrist_upper`` (closed form and bisection; elbow branch +1, the one inside the limits
    here): the wrist angle grows with the pitch there."""
    lo, hi = 0.0, math.pi / 2
    if toy_planar_ik(x, z, hi, +1)[2] <= wrist_upper:
        return hi
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if toy_planar_ik(x, z, mid, +1)[2] <= wrist_upper:
            lo = mid
        else:
            hi = mid
    return lo


@pytest.mark.parametrize("margin_deg", [0.01, -0.01, -2.0, -4.0])
def test_wrist_flex_limit_decides_top_down(toy, margin_deg):
    """At (0.15, 0, 0.05) the toy needs wrist_flex = 61.204 deg for straight down. With its
    upper limit that much plus ``margin_deg``, straight down is exact when the margin is
    positive; otherwise the best is the closed-form largest pitch the limit allows, and the
    error is 90 deg less that pitch (1e-9 rad), with wrist_flex at its limit."""
    x, z = 0.15, 0.05
    w_star = toy_planar_ik(x, z, math.pi / 2, +1)[2]
    assert math.degrees(w_star) == pytest.approx(61.2038, abs=1e-4)
    upper = w_star + math.radians(margin_deg)
    robot = toy.with_limits({"wrist_flex": (-85.0, math.degrees(upper))})
    pitch = _toy_best_pitch(x, z, upper)
    expected = math.pi / 2 - pitch
    # the closed-form answer is inside every other limit too (the elbow's 1.5 rad binds
    # from about -6 deg on: then the answer is another story)
    ql, qe, qw = toy_planar_ik(x, z, pitch, +1)
    assert max(abs(ql), abs(qe)) < TOY_FLEX_LIMIT and qw <= upper + 1e-12
    if margin_deg > 0:
        assert expected == 0.0
    else:
        assert expected > 0.0
    p = np.array([x, 0.0, z])
    ex = best_approach(planar_arm(robot), p, ApproachSet.single(DOWN))
    assert ex.reachable
    assert ex.error_rad == pytest.approx(expected, abs=1e-9)
    assert ex.lower_bound_rad <= ex.error_rad + 1e-15
    ik = solve_ik(robot, p, DOWN, exact_position=True)
    assert ik.approach_error_rad == pytest.approx(expected, abs=1e-9)
    if margin_deg < 0:
        assert "wrist_flex.max" in ik.active_limits  # outputs use LeRobot's names
    verdict = judge_target(robot, p, DOWN, tolerance_deg=1.0, tolerance_mm=1e-6)
    expected_deg = math.degrees(expected)
    want = "works" if expected_deg <= 1.0 else "marginal" if expected_deg <= 10 else "impossible"
    assert verdict.verdict == want, (expected_deg, verdict)


# ------------------------------------------------------------ verdict thresholds


@pytest.mark.parametrize(
    "offset_deg,tolerance_deg,want",
    [
        (5.0, 5.0 + 1e-6, "works"),
        (5.0, 5.0 - 1e-6, "marginal"),
        (MARGINAL_DEG - 1e-6, 1.0, "marginal"),
        (MARGINAL_DEG, 1.0, "marginal"),
        (MARGINAL_DEG + 1e-6, 1.0, "impossible"),
    ],
)
def test_tolerances_at_the_verdict_thresholds(toy, offset_deg, tolerance_deg, want):
    """The toy cannot turn its arm plane at a point (no lateral offsets), so a horizontal
    approach turned ``offset_deg`` from radial at a point it reaches horizontally is off by
    exactly ``offset_deg`` (1e-9 deg; position tolerance 1e-6 mm, which frees the plane by
    7e-9 rad at most). 'works' up to the task's tolerance, 'marginal' up to and including
    MARGINAL_DEG = 10 deg, 'impossible' beyond."""
    p = np.array([0.25, 0.0, TOY_SHOULDER_Z])  # horizontal radial: elbow 63.6 deg, wrist -31.8
    t = math.radians(offset_deg)
    a = np.array([math.cos(t), math.sin(t), 0.0])
    ex = best_approach(planar_arm(toy), p, ApproachSet.single(a))
    assert math.degrees(ex.error_rad) == pytest.approx(offset_deg, abs=1e-9)
    assert math.degrees(ex.azimuth_error_rad) == pytest.approx(offset_deg, abs=1e-6)
    v = judge_target(toy, p, a, tolerance_deg=tolerance_deg, tolerance_mm=1e-6)
    assert v.approach_error_deg == pytest.approx(offset_deg, abs=1e-6)
    assert v.verdict == want
    if want != "works":
        assert v.reason == "azimuth"
