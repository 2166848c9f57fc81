"""The exact-position analysis at the flex-limit corners, and one exact-position truth in
every mode.

With shoulder_lift, elbow_flex and wrist_flex all at a limit the arm can still turn pan
and roll, so the tool points of those poses form surfaces that no pan sample of the arm
plane meets; the analysis solves them in closed form
(:func:`planner.analytic.kernels.flex_corners_many`). The checks here rest on forward
kinematics alone: the configuration the analysis returns must put the tool point on the
target (1e-9 m) inside the limits, and do at least as well as the pose the target came
from.
"""

from __future__ import annotations

import numpy as np
import pytest

from planner import load_robot
from planner.analytic import kernels as K
from planner.analytic import planar_arm
from planner.approach import ApproachSet, best_approach_errors, best_approaches
from planner.ik import solve_ik, solve_ik_batch

ARMS = ("so101", "so100", "koch")


def _corner_poses(robot, n, seed):
    """n random configurations with the three flex joints each at a random limit."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(robot.lower, robot.upper, (n, 5))
    corner = rng.integers(0, 8, n)
    for j in range(3):
        q[:, 1 + j] = np.where((corner >> j) & 1, robot.upper[1 + j], robot.lower[1 + j])
    return q


def _angle(a, b):
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.einsum("ij,ij->i", a, b))


@pytest.mark.parametrize("name", ARMS)
def test_corner_poses_are_reached_and_beaten(name):
    robot = load_robot(name)
    q = _corner_poses(robot, 400, seed=1)
    P, own = robot.fk_position_axis(q)
    rng = np.random.default_rng(2)
    A = rng.normal(size=(len(q), 3))
    A /= np.linalg.norm(A, axis=1)[:, None]
    for axes, what in ((own, "own axis"), (A, "random axis")):
        exs = best_approaches(planar_arm(robot), P, [ApproachSet.single(a) for a in axes])
        assert all(e.reachable for e in exs), what
        Q = np.array([e.q for e in exs])
        assert robot.within_limits(Q, tol=1e-12).all(), what
        tp, ta = robot.fk_position_axis(Q)
        assert np.linalg.norm(tp - P, axis=1).max() <= 1e-9, what
        err = np.array([e.error_rad for e in exs])
        # the error is the returned configuration's own, and no worse than the pose's
        np.testing.assert_allclose(err, _angle(ta, axes), atol=1e-7)
        assert np.all(err <= _angle(own, axes) + 1e-7), what
        assert all(e.lower_bound_rad <= e.error_rad for e in exs), what
        # the figures-only face says the same
        ok, err2, _ = best_approach_errors(robot, P, axes, np.zeros(len(P)), np.zeros(len(P)))
        assert ok.all() and np.allclose(err2, err, atol=1e-12, rtol=0), what


@pytest.mark.parametrize("name", ARMS)
def test_the_corner_solve_against_forward_kinematics(name):
    """Every configuration the closed form returns puts the tool point within its 1e-10 m
    of the target (forward kinematics, 1e-9 m); tool points of random poses (off the
    corners' surfaces) get none."""
    robot = load_robot(name)
    arm = planar_arm(robot)
    args = (arm.packed, arm.flex_corners)
    for q, want in ((_corner_poses(robot, 300, seed=3), True), (None, False)):
        if q is None:
            q = np.random.default_rng(4).uniform(robot.lower, robot.upper, (300, 5))
        P, own = robot.fk_position_axis(q)
        z = np.zeros(len(P))
        qc, ac, found = K.flex_corners_many(*args, np.ascontiguousarray(P), own, z, z, 1e-10)
        assert found.all() if want else not found.any()
        if found.any():
            tp, ta = robot.fk_position_axis(qc[found])
            assert np.linalg.norm(tp - P[found], axis=1).max() <= 1e-9
            np.testing.assert_allclose(ta, ac[found], atol=1e-12)
            assert robot.within_limits(qc[found], tol=1e-12).all()


def test_one_exact_position_truth_in_both_modes(so101):
    """The exact-position fields of the weighted answer are the exact-position answer's:
    reachability, error and bound (1e-12), on random, flex-limit and unreachable targets."""
    rng = np.random.default_rng(5)
    q = np.vstack(
        [rng.uniform(so101.lower, so101.upper, (60, 5)), _corner_poses(so101, 30, seed=6)]
    )
    P = so101.fk_position_axis(q)[0]
    P = np.vstack([P, P[:20] + rng.normal(scale=0.05, size=(20, 3)), [[0.0, 0.0, 0.9]]])
    A = rng.normal(size=(len(P), 3))
    A /= np.linalg.norm(A, axis=1)[:, None]
    w = solve_ik_batch(so101, P, A, reach_distance=False)
    e = solve_ik_batch(so101, P, A, exact_position=True, reach_distance=False)
    assert (~e.reachable).sum() >= 2  # some targets are out of reach
    np.testing.assert_array_equal(w.reachable, e.reachable)
    r = e.reachable
    np.testing.assert_allclose(w.exact_error_rad[r], e.approach_error_rad[r], atol=1e-12)
    np.testing.assert_allclose(w.lower_bound_rad[r], e.lower_bound_rad[r], atol=1e-12)
    # out of reach without the distance: no configuration, and the analysis decided
    assert np.isnan(e.q[~r]).all() and set(e.solver[~r]) == {"analytic"}
    one = solve_ik(so101, P[-1], A[-1], exact_position=True)
    assert not one.reachable and one.distance_to_reach_m > 0.3
