"""The best approach at an exact position and its certificate.

Properties over random targets and approach sets of every kind (the attained error meets
the certified lower bound within 0.01 deg; the returned configuration really puts the tool
point on the target with the axis it reports), invariance under turning the scene about the
pan axis, known answers at the SO-101 reference target, and the bound against an
exact-position brute force (scipy SLSQP with p = p* as an equality constraint, independent
FK in ``tests/brute_force.py``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from brute_force import exact_multistart, poe_arm

from planner.analytic import planar_arm
from planner.approach import ApproachSet, best_approach, best_approaches

ROBOTS = ("so101", "so100", "koch")
N_TARGETS = 40  # random reachable targets per robot, six sets each
CERT_TOL_RAD = math.radians(0.01)  # error_rad - lower_bound_rad in [0, 0.01 deg]
POS_TOL_M = 1e-9  # FK of the returned q vs the target [m]
AXIS_TOL = 1e-9  # FK tool axis of q vs the reported axis (vector difference) [-]
# error_rad is an arccos of a dot product: near 0 rad it carries up to sqrt(2 eps) ~ 2e-8
ERROR_TOL_RAD = 3e-8
LIMIT_TOL = 1e-9  # [rad]
# Turning the scene about the pan axis leaves the problem the same; the attained errors can
# differ only within the certificate's resolution (both lie in [true, true + 0.01 deg]).
TURN_TOL_RAD = CERT_TOL_RAD
DOWN = np.array([0.0, 0.0, -1.0])
SO101_TARGET = np.array([0.3388, 0.0, 0.15])


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _angle(a, b) -> float:
    """Angle between unit vectors, well conditioned near 0 and pi."""
    return math.atan2(float(np.linalg.norm(np.cross(a, b))), float(a @ b))


def _sets(rng):
    """One set of every kind with random axes; (label, set, distance function)."""
    axis, about, jaw = (_unit(rng.normal(size=3)) for _ in range(3))
    half = float(rng.uniform(5.0, 60.0))
    tilt = _angle(axis, about)
    h = math.radians(half)
    return [
        ("axis", ApproachSet.single(axis), lambda a: _angle(a, axis)),
        ("axis+jaw", ApproachSet.single(axis, jaw=jaw), lambda a: _angle(a, axis)),
        ("free_roll", ApproachSet.free_roll_axis(axis), lambda a: _angle(a, axis)),
        ("vertical", ApproachSet.vertical(), lambda a: _angle(a, DOWN)),
        (
            "symmetric",
            ApproachSet.symmetric_about(axis, about),
            lambda a: abs(_angle(a, about) - tilt),
        ),
        ("cone", ApproachSet.within_cone(axis, half), lambda a: max(0.0, _angle(a, axis) - h)),
    ]


@pytest.mark.parametrize("name", ROBOTS)
def test_error_meets_certified_bound_and_q_attains_it(request, name):
    robot = request.getfixturevalue(name)
    arm, poe = planar_arm(robot), poe_arm(robot)
    rng = np.random.default_rng(30)
    targets = poe_targets(robot, poe, N_TARGETS, seed=31)
    gaps = []
    for p in targets:
        sets = _sets(rng)
        results = best_approach(arm, p, [s for _, s, _ in sets])
        assert len(results) == len(sets)
        for (label, _, dist), ex in zip(sets, results, strict=True):
            assert ex.reachable, (label, p)
            gap = ex.error_rad - ex.lower_bound_rad
            assert -1e-12 <= gap <= CERT_TOL_RAD, (label, p, math.degrees(gap))
            gaps.append(gap)
            assert ex.lower_bound_rad >= 0.0
            assert ex.azimuth_error_rad <= ex.error_rad + 1e-9, (label, p)
            assert robot.within_limits(ex.q, LIMIT_TOL)
            pq, aq = poe.position_axis(ex.q)
            assert np.linalg.norm(pq - p) <= POS_TOL_M, (label, p)
            assert np.linalg.norm(aq - ex.axis) <= AXIS_TOL, (label, p)
            assert abs(dist(aq) - ex.error_rad) <= ERROR_TOL_RAD, (label, p)
    assert max(gaps) > 0.0  # the certificate is not trivially the attained value


def poe_targets(robot, poe, n: int, seed: int) -> np.ndarray:
    """Tool points of random configurations inside the limits (so reachable)."""
    return np.array([poe.position_axis(q)[0] for q in robot.random_configurations(n, seed)])


def test_unreachable_target(so101):
    ex = best_approach(so101, np.array([1.0, 0.0, 0.1]), ApproachSet.single([1.0, 0.0, 0.0]))
    assert not ex.reachable
    assert ex.q is None
    assert math.isinf(ex.error_rad) and math.isinf(ex.lower_bound_rad)


def test_several_sets_at_once_equal_one_at_a_time(so101):
    rng = np.random.default_rng(32)
    p = poe_targets(so101, poe_arm(so101), 1, seed=33)[0]
    sets = [s for _, s, _ in _sets(rng)]
    together = best_approach(so101, p, sets)
    for s, ex in zip(sets, together, strict=True):
        alone = best_approach(so101, p, s)
        assert abs(alone.error_rad - ex.error_rad) <= CERT_TOL_RAD
        assert alone.lower_bound_rad <= ex.error_rad + 1e-12
        assert ex.lower_bound_rad <= alone.error_rad + 1e-12


# ------------------------------------------------------------------- turning the scene


def _turn(w: np.ndarray, angle: float) -> np.ndarray:
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * (K @ K)


@pytest.mark.parametrize(
    "name",
    [
        "so101",
        "so100",
        "koch",
    ],
)
def test_turning_about_the_pan_axis_leaves_errors_unchanged(request, name):
    """Target and required axes turned by +-30 deg about the pan axis (MuJoCo's axis line,
    not assumed vertical: the SO-101's is 2.7e-6 rad off). The targets start within 0.3 rad
    of the middle of the pan range, so every pan the arm uses stays inside the limits.
    ``vertical`` is left out: straight down is not turned with the scene, and the pan axis
    is not exactly vertical. Tolerances: attained errors within the certificate resolution
    (0.01 deg); each result's lower bound is a bound for the other (to 1e-9 rad)."""
    robot = request.getfixturevalue(name)
    arm, poe = planar_arm(robot), poe_arm(robot)
    w, c = poe.w[0], poe.r[0]
    mid = 0.5 * (robot.lower[0] + robot.upper[0])
    rng = np.random.default_rng(34)
    checked = 0
    for q in robot.random_configurations(60, seed=35):
        q[0] = mid + rng.uniform(-0.3, 0.3)
        p = poe.position_axis(q)[0]
        if np.linalg.norm(np.cross(w, p - c)) < 0.08:  # close to the pan axis: skip
            continue
        if checked == 10:
            break
        axis, about = _unit(rng.normal(size=3)), _unit(rng.normal(size=3))

        def sets(R, axis=axis, about=about):
            return [
                ApproachSet.single(R @ axis),
                ApproachSet.free_roll_axis(R @ axis),
                ApproachSet.symmetric_about(R @ axis, R @ about),
                ApproachSet.within_cone(R @ axis, 20.0),
            ]

        base = best_approach(arm, p, sets(np.eye(3)))
        for angle in (math.radians(-30.0), math.radians(30.0)):
            R = _turn(w, angle)
            turned = best_approach(arm, c + R @ (p - c), sets(R))
            for x, y in zip(base, turned, strict=True):
                assert x.reachable and y.reachable
                assert abs(x.error_rad - y.error_rad) <= TURN_TOL_RAD, (p, angle)
                assert y.lower_bound_rad <= x.error_rad + 1e-9
                assert x.lower_bound_rad <= y.error_rad + 1e-9
                assert abs(x.azimuth_error_rad - y.azimuth_error_rad) <= TURN_TOL_RAD
        checked += 1
    assert checked >= 8


# ------------------------------------------------------------------ known answers


def _offset_axis(offset_deg: float) -> np.ndarray:
    """Horizontal axis turned by offset_deg from radial at SO101_TARGET (radial is +x: the
    target lies on the x axis and the SO-101's pan axis at x = 0.0388 m, y = 0)."""
    o = math.radians(offset_deg)
    return np.array([math.cos(o), math.sin(o), 0.0])


def test_known_answers_so101(so101):
    """At (0.3388, 0, 0.15) m: the radial horizontal approach is exact; 30 deg off radial the
    arm plane can turn only ~1.5 deg toward it (asin(7.9 mm / 300 mm) = 1.51 deg, the
    tool point's offset from the roll axis), leaving 28.456 deg. The value 28.45595 deg is
    the exact-position SLSQP brute force of test_bound_below_brute_force_at_reference_target
    (60 starts); tolerance 0.001 deg."""
    radial, off30 = best_approach(
        so101,
        SO101_TARGET,
        [ApproachSet.single(_offset_axis(0)), ApproachSet.single(_offset_axis(30))],
    )
    assert radial.reachable and off30.reachable
    assert math.degrees(radial.error_rad) <= 0.01
    assert radial.lower_bound_rad == pytest.approx(0.0, abs=1e-12)
    assert math.degrees(off30.error_rad) == pytest.approx(28.45595, abs=1e-3)
    assert off30.lower_bound_rad <= off30.error_rad
    assert math.degrees(off30.pan_half_width_rad) == pytest.approx(1.51, abs=0.01)
    # nearly all of it is azimuth: the part no pitch can remove
    assert math.degrees(off30.error_rad - off30.azimuth_error_rad) < 0.05


# ------------------------------------------------------------ against brute force


def _axis_cost(c: np.ndarray):
    """|a - c|^2 (smooth, monotone in the angle: angle = 2 asin(|a - c| / 2))."""

    def f(a):
        d = a - c
        return float(d @ d), 2.0 * d

    return f


def _chord_to_angle(v: float) -> float:
    return 2.0 * math.asin(min(1.0, math.sqrt(max(v, 0.0)) / 2.0))


def _symmetric_cost(about: np.ndarray, tilt: float):
    """(angle(a, about) - tilt)^2 with its gradient."""

    def f(a):
        t = float(np.clip(a @ about, -1.0, 1.0))
        th = math.acos(t)
        s = max(math.sqrt(1.0 - t * t), 1e-12)
        return (th - tilt) ** 2, -2.0 * (th - tilt) / s * about

    return f


# the brute force is feasible to 1e-9 m: on a 0.1 m lever that moves the axis <= 1e-8 rad
BRUTE_FEAS_M = 1e-9
BRUTE_TOL_RAD = 1e-7


@pytest.mark.slow
def test_bound_below_brute_force_at_reference_target(so101):
    """The certified bound is never above what SLSQP finds with p = p* from 60 starts, and
    the attained error is the brute force's within the certificate (0.01 deg)."""
    poe = poe_arm(so101)
    for offset in (0.0, 30.0, 90.0):
        c = _offset_axis(offset)
        v, q, _ = exact_multistart(poe, SO101_TARGET, _axis_cost(c), starts=60, seed=40)
        assert q is not None
        brute = _chord_to_angle(v)
        ex = best_approach(so101, SO101_TARGET, ApproachSet.single(c))
        assert ex.lower_bound_rad <= brute + BRUTE_TOL_RAD, offset
        assert ex.error_rad <= brute + CERT_TOL_RAD, offset
    assert math.degrees(brute) == pytest.approx(88.45595, abs=1e-3)  # 90 deg row


@pytest.mark.slow
def test_bound_below_brute_force_random(so101):
    """Random targets and axes: the certified bound is never above the exact-position brute
    force (SLSQP from 30 starts), for a single axis and a symmetric set. (Six targets keep
    it short; with these seeds the first and the sixth show the defect.)"""
    poe = poe_arm(so101)
    rng = np.random.default_rng(41)
    failures = []
    for p in poe_targets(so101, poe, 6, seed=42):
        axis, about = _unit(rng.normal(size=3)), _unit(rng.normal(size=3))
        sym = ApproachSet.symmetric_about(axis, about)
        tilt = _angle(axis, about)
        single_ex, sym_ex = best_approach(so101, p, [ApproachSet.single(axis), sym])
        v, q, _ = exact_multistart(poe, p, _axis_cost(axis), starts=30, seed=43)
        if q is not None and single_ex.lower_bound_rad > _chord_to_angle(v) + BRUTE_TOL_RAD:
            failures.append(("axis", p.round(4).tolist(), math.degrees(_chord_to_angle(v))))
        v, q, _ = exact_multistart(poe, p, _symmetric_cost(about, tilt), starts=30, seed=44)
        if q is not None and sym_ex.lower_bound_rad > math.sqrt(v) + BRUTE_TOL_RAD:
            failures.append(("symmetric", p.round(4).tolist(), math.degrees(math.sqrt(v))))
    assert not failures, failures


def test_closed_form_pose_first_against_the_scan(so101):
    """Where the arm attains the required axis exactly, the closed-form pose solve
    answers at once (pose_first, the default). On 200 random exact poses (tool point and
    axis of random configurations), 200 random axes at random reachable points and
    points along the arm plane: the answer is never worse than the full scan's
    (pose_first=False) by more than 1e-6 deg, an exact pose gives an error below 1e-5
    deg with the bound 0, the bound never exceeds the error, and the configuration
    attains the reported error with the tool point on the target."""
    rng = np.random.default_rng(5)
    Q = so101.random_configurations(200, seed=6)
    P, A_exact = so101.fk_position_axis(Q)
    A_rand = rng.normal(size=(200, 3))
    A_rand /= np.linalg.norm(A_rand, axis=1)[:, None]
    for axes, exact_pose in ((A_exact, True), (A_rand, False)):
        sets = [ApproachSet.single(a) for a in axes]
        fast = best_approaches(so101, P, sets)
        slow = best_approaches(so101, P, sets, pose_first=False)
        for f, s, st, p in zip(fast, slow, sets, P, strict=True):
            assert f.reachable == s.reachable
            if not f.reachable:
                continue
            assert math.degrees(f.error_rad - s.error_rad) <= 1e-6
            assert f.lower_bound_rad <= f.error_rad + 1e-12
            pos, ax = so101.fk_position_axis(f.q)
            assert np.linalg.norm(pos - p) <= 1e-9
            assert float(st.distance(ax)) == pytest.approx(f.error_rad, abs=1e-9)
            if exact_pose:  # a configuration inside the limits attains it
                assert math.degrees(f.error_rad) <= 1e-5
                assert f.lower_bound_rad == 0.0


@pytest.mark.parametrize("name", ROBOTS)
def test_pan_search_against_a_four_times_denser_scan(request, name):
    """The pan search (17 samples per pan interval and roll root, each local minimum
    refined) against the same search from 4 x 17 samples, on random targets near the
    reach and random axes and bands: reachability the same, the attained errors within
    2e-3 deg of each other, and each bound at most the other's attained error."""
    robot = request.getfixturevalue(name)
    arm = planar_arm(robot)
    rng = np.random.default_rng(31)
    n = 300
    q = rng.uniform(robot.lower, robot.upper, (n, 5))
    P = robot.fk_position_axis(q)[0] + rng.uniform(-0.01, 0.01, (n, 3))
    sets = []
    for _ in range(n):
        axis = _unit(rng.normal(size=3))
        sets.append(
            ApproachSet.single(axis)
            if rng.random() < 0.5
            else ApproachSet.symmetric_about(axis, _unit(rng.normal(size=3)))
        )
    fast = best_approaches(arm, P, sets, seeds=False)
    dense = best_approaches(arm, P, sets, seeds=False, pan_samples=68)
    compared = 0
    for f, d in zip(fast, dense, strict=True):
        assert f.reachable == d.reachable
        if not f.reachable:
            continue
        assert abs(f.error_rad - d.error_rad) <= math.radians(2e-3)
        assert f.lower_bound_rad <= d.error_rad + 1e-9
        assert d.lower_bound_rad <= f.error_rad + 1e-9
        compared += 1
    assert compared > n // 2


@pytest.mark.parametrize("name", ROBOTS)
def test_pan_search_on_map_grids_against_a_denser_one(request, name):
    """The same on the arm-plane maps' cells (2 cm grid, down, radial, pitch 30 and 60):
    there the best approach often lies at a roll limit, where a refinement that let the
    floor hide the circles' values missed it by 0.04 deg."""
    from planner.maps import map_approach, map_plane

    robot = request.getfixturevalue(name)
    arm = planar_arm(robot)
    pan_point, u = map_plane(robot)
    R, Z = np.meshgrid(np.arange(0.0, 0.45, 0.02), np.arange(-0.1, 0.4, 0.02))
    P = pan_point + R.reshape(-1, 1) * u + Z.reshape(-1, 1) * np.array([0.0, 0.0, 1.0])
    for pitch in (0.0, 30.0, 60.0, 90.0):
        s = ApproachSet.single(map_approach(robot, pitch))
        fast = best_approaches(arm, P, s, seeds=False)
        dense = best_approaches(arm, P, s, seeds=False, pan_samples=68)
        for f, d in zip(fast, dense, strict=True):
            assert f.reachable == d.reachable
            if f.reachable:
                assert abs(f.error_rad - d.error_rad) <= math.radians(2e-3), (pitch, f, d)


@pytest.mark.parametrize(
    ("name", "index", "attained_deg"), [("so101", 485, 76.4570), ("koch", 452, 20.0530)]
)
def test_narrow_feasible_pans_are_not_missed(request, name, index, attained_deg):
    """Two targets where the pans with any feasible beta form a window narrower than the
    pan samples' step (Koch: 5 % of the pan interval, between two samples), or where the
    least error lies just before feasibility ends (SO-101: 86.1 deg at the last feasible
    sample, 76.5 at the edge). The 17-sample search reported 153.1 and 85.1 deg there;
    the configurations attaining the errors given were checked by forward kinematics
    (tool point on the target, inside the limits). Now: at most those errors (0.01 deg),
    attained by the configuration returned (forward kinematics, 1e-9 m)."""
    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(1)
    q = rng.uniform(robot.lower, robot.upper, (3000, 5))
    P = robot.fk_position_axis(q)[0]
    A = rng.normal(size=(3000, 3))
    A /= np.linalg.norm(A, axis=1)[:, None]
    p, a = P[index], A[index]
    ex = best_approaches(planar_arm(robot), p[None], ApproachSet.single(a))[0]
    assert ex.reachable
    assert math.degrees(ex.error_rad) <= attained_deg + 0.01
    pos, ax = robot.fk_position_axis(ex.q[None])
    assert np.linalg.norm(pos[0] - p) <= 1e-9 and robot.within_limits(ex.q)
    assert math.degrees(math.acos(min(1.0, float(ax[0] @ a)))) == pytest.approx(
        math.degrees(ex.error_rad), abs=1e-5
    )
    assert ex.lower_bound_rad <= ex.error_rad


@pytest.mark.parametrize("name", ROBOTS)
def test_pan_search_against_a_denser_one_on_many_targets(request, name):
    """3,000 random tool points of each arm with random axes (seeds 1 and 11), against the
    search from 8 x 17 samples: reachability the same, errors within 2e-3 deg. (Without
    the probes of the infeasible steps the search failed on seed 1 on the SO-101 and the
    Koch, once each, by 8.6 and 133 deg; without the bisection of the feasibility edges,
    on seed 11 on the SO-101, by 11.4 deg.)"""
    robot = request.getfixturevalue(name)
    arm = planar_arm(robot)
    for seed in (1, 11):
        _against_denser(robot, arm, seed)


def _against_denser(robot, arm, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.lower, robot.upper, (3000, 5))
    P = robot.fk_position_axis(q)[0]
    A = rng.normal(size=(3000, 3))
    A /= np.linalg.norm(A, axis=1)[:, None]
    sets = [ApproachSet.single(a) for a in A]
    fast = best_approaches(arm, P, sets, seeds=False)
    dense = best_approaches(arm, P, sets, seeds=False, pan_samples=136)
    worst = max(abs(f.error_rad - d.error_rad) for f, d in zip(fast, dense, strict=True))
    assert all(f.reachable == d.reachable for f, d in zip(fast, dense, strict=True))
    assert math.degrees(worst) <= 2e-3


@pytest.mark.parametrize("name", ("so101", "koch"))
def test_analysis_against_multistart_ipopt(request, name):
    """An independent optimiser: IPOPT on the exact-position NLP (tool point constrained
    onto the target, the approach error minimised) from 12 starts, one of them the pose
    the target came from. On 40 random tool points and axes its best on-target answer
    inside the limits (forward kinematics, 1e-9 m) is never more than 0.01 deg below the
    analysis, and never below the certified bound (1e-9 rad)."""
    from planner.ik.nlp import solve_ipopt

    robot = request.getfixturevalue(name)
    arm = planar_arm(robot)
    rng = np.random.default_rng(8)
    n = 40
    q = rng.uniform(robot.lower, robot.upper, (n, 5))
    P = robot.fk_position_axis(q)[0]
    A = rng.normal(size=(n, 3))
    A /= np.linalg.norm(A, axis=1)[:, None]
    exs = best_approaches(arm, P, [ApproachSet.single(a) for a in A], seeds=False)
    for i in range(n):
        starts = np.vstack([q[i : i + 1], rng.uniform(robot.lower, robot.upper, (11, 5))])
        Q, _, _ = solve_ipopt(robot, starts, P[i], A[i], np.zeros(3), 0.0, 1.0, 0.0, True)
        tp, ta = robot.fk_position_axis(Q)
        on = (np.linalg.norm(tp - P[i], axis=1) <= 1e-9) & robot.within_limits(Q, tol=1e-12)
        assert exs[i].reachable  # the pose the target came from reaches it
        if on.any():
            e = float(
                np.min(np.arctan2(np.linalg.norm(np.cross(ta[on], A[i]), axis=1), ta[on] @ A[i]))
            )
            assert exs[i].error_rad <= e + math.radians(0.01), (i, math.degrees(e))
            assert exs[i].lower_bound_rad <= e + 1e-9, (i, math.degrees(e))
