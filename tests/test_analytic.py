"""Analytic IK: every branch it returns reaches the target exactly, and the configuration
the target came from is among them. Checked with the independent product-of-exponentials FK
of ``tests/brute_force.py`` (MuJoCo's constants, no planner kinematics code)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from brute_force import poe_arm
from scipy.optimize import minimize_scalar

from planner.analytic import analytic_ik, planar_arm

ROBOTS = ("so101", "so100", "koch")
N_CONFIGS = 300  # random configurations per robot (seeded)
POS_TOL_M = 1e-9  # FK of a branch vs the target point [m]
AXIS_TOL = 1e-9  # FK tool axis of a branch vs the target axis (vector difference) [-]
LIMIT_TOL = 1e-9  # [rad] branches lie inside the joint limits
SAME_Q_TOL = 1e-7  # [rad] a branch "is" the original configuration (measured worst 4e-10)
VERTICAL_AXIS_TOL = 2e-5  # [rad] the arm's tool axis leaves its plane by up to ~1e-5
# (reference README: 1.0e-05 on the SO-101), so a vertical axis is met to that residual


def _robot(request, name):
    return request.getfixturevalue(name)


def _wrapped(d: np.ndarray) -> np.ndarray:
    return np.abs(np.remainder(d + math.pi, 2 * math.pi) - math.pi)


def _check_branches(robot, poe, branches, p, a, pos_tol, axis_angle_tol=None):
    assert branches.ndim == 2 and branches.shape[1] == 5
    assert np.all(robot.within_limits(branches, LIMIT_TOL))
    for q in branches:
        pq, aq = poe.position_axis(q)
        assert np.linalg.norm(pq - p) <= pos_tol
        if axis_angle_tol is None:
            assert np.linalg.norm(aq - a) <= AXIS_TOL
        else:
            angle = math.atan2(np.linalg.norm(np.cross(aq, a)), float(aq @ a))
            assert angle <= axis_angle_tol
    if len(branches) > 1:  # no duplicates
        for i in range(len(branches)):
            others = np.delete(branches, i, axis=0)
            assert np.min(np.max(_wrapped(others - branches[i]), axis=1)) > 1e-9


@pytest.mark.parametrize("name", ROBOTS)
def test_branches_reach_the_target_and_include_the_original(request, name):
    robot = _robot(request, name)
    arm, poe = planar_arm(robot), poe_arm(robot)
    Q = robot.random_configurations(N_CONFIGS, seed=20)
    counts = []
    for q in Q:
        p, a = poe.position_axis(q)
        branches = analytic_ik(arm, p, a)
        counts.append(len(branches))
        assert len(branches) >= 1, f"no branch for q = {q!r}"
        assert len(branches) <= 8
        _check_branches(robot, poe, branches, p, a, POS_TOL_M)
        nearest = np.min(np.max(_wrapped(branches - q), axis=1))
        assert nearest <= SAME_Q_TOL, f"q = {q!r} not among the branches ({nearest:.2e} rad)"
    # the elbow branch at least doubles some answers: several branches are common
    assert max(counts) >= 4


def _vertical_configuration(robot, poe, q: np.ndarray) -> np.ndarray | None:
    """q with wrist_flex turned so that the tool axis is as close to straight down as
    wrist_flex allows (None if that is not within the out-of-plane residual)."""
    down = np.array([0.0, 0.0, -1.0])

    def away(x):
        qq = q.copy()
        qq[3] = x
        return -float(poe.position_axis(qq)[1] @ down)

    lo, hi = robot.lower[3], robot.upper[3]
    xs = np.linspace(lo, hi, 91)
    x0 = xs[int(np.argmin([away(x) for x in xs]))]
    res = minimize_scalar(
        away,
        bounds=(max(lo, x0 - 0.1), min(hi, x0 + 0.1)),
        method="bounded",
        options={"xatol": 1e-12},
    )
    out = q.copy()
    out[3] = res.x
    a = poe.position_axis(out)[1]
    angle = math.atan2(np.linalg.norm(np.cross(a, down)), float(a @ down))
    return out if angle <= 0.5 * VERTICAL_AXIS_TOL else None


def _vertical_cases(robot, poe, n: int = 12, seed: int = 21):
    """Up to n tool points at which a configuration has the tool axis straight down."""
    cases = []
    for q in robot.random_configurations(200, seed=seed):
        qv = _vertical_configuration(robot, poe, q)
        if qv is not None:
            cases.append((qv, poe.position_axis(qv)[0]))
            if len(cases) == n:
                break
    return cases


@pytest.mark.parametrize("name", ROBOTS)
def test_vertical_axis_family_members_reach_the_target(request, name):
    """Straight down lies in every arm plane, so the solutions form a family over pan; every
    member returned reaches the point with the axis vertical (to the out-of-plane
    residual) inside the limits."""
    robot = _robot(request, name)
    arm, poe = planar_arm(robot), poe_arm(robot)
    down = np.array([0.0, 0.0, -1.0])
    cases = _vertical_cases(robot, poe)
    assert len(cases) >= 5, "too few configurations with a vertical tool axis to test"
    returned = 0
    for _, p in cases:
        branches = analytic_ik(arm, p, down)
        _check_branches(robot, poe, branches, p, down, POS_TOL_M, axis_angle_tol=VERTICAL_AXIS_TOL)
        returned += len(branches)
        if len(branches) >= 2:
            assert np.ptp(branches, axis=0).max() > 1e-6  # distinct members
    assert returned >= len(cases)


def test_vertical_axis_family_is_never_missed(so101, so100, koch):
    """Wherever some configuration puts the tool point there with the axis vertical, the
    family is found (at least one member)."""
    down = np.array([0.0, 0.0, -1.0])
    missed = []
    for robot in (so101, so100, koch):
        arm, poe = planar_arm(robot), poe_arm(robot)
        for qv, p in _vertical_cases(robot, poe, n=15):
            if len(analytic_ik(arm, p, down)) == 0:
                missed.append((robot.name, np.degrees(qv).round(2).tolist()))
    assert not missed, f"vertical family missed at {missed}"


def test_out_of_plane_axis_has_no_exact_solution(so101):
    """At 0.30 m out from the pan axis, a horizontal axis 30 deg off radial is outside every
    arm plane the SO-101 can turn to (the tool-point offset buys about 1.5 deg)."""
    arm = planar_arm(so101)
    p = np.array([0.3388, 0.0, 0.15])
    off = math.radians(30.0)
    assert len(analytic_ik(arm, p, np.array([math.cos(off), math.sin(off), 0.0]))) == 0
    radial = analytic_ik(arm, p, np.array([1.0, 0.0, 0.0]))
    assert len(radial) >= 1
    _check_branches(so101, poe_arm(so101), radial, p, np.array([1.0, 0.0, 0.0]), POS_TOL_M)


def test_batched_analytic_ik_matches_per_query(so101, so100, koch):
    """analytic_ik_many (compiled, batched) returns the same branches as analytic_ik,
    and every branch's FK returns the target (1e-9 m, 1e-9)."""
    from planner.analytic import analytic_ik_many

    for robot in (so101, so100, koch):
        arm = planar_arm(robot)
        q = robot.random_configurations(300, seed=11)
        T = robot.fk(q)
        P, A = T[:, :3, 3], T[:, :3, 2]
        out, count = analytic_ik_many(arm, P, A)
        for i in range(len(q)):
            sols = out[i, : count[i]]
            ref = analytic_ik(arm, P[i], A[i])
            assert count[i] == len(ref)
            assert np.min(np.max(np.abs(sols - q[i]), axis=1)) < 1e-6  # the original is there
            Ts = robot.fk(sols)
            assert np.max(np.abs(Ts[:, :3, 3] - P[i])) < 1e-9
            assert np.max(np.abs(Ts[:, :3, 2] - A[i])) < 1e-9
            for s in ref:  # the same set of branches
                assert np.min(np.max(np.abs(sols - s), axis=1)) < 1e-9
