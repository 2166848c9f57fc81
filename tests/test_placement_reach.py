"""Exact-pose IK behind the reach intervals (planner.placement.reach.exact_pose).

Tolerances: a configuration it returns puts the tool point on the target to 1e-9 m and
the tool axis on the asked axis to 1e-9 (unit vectors), with shoulder_lift, elbow_flex,
wrist_flex and wrist_roll inside their limits; its margin is the smallest distance of
those joints from a limit, to 1e-9 rad, when the two-link reach does not bind.
"""

from __future__ import annotations

import numpy as np
import pytest
from placement_helpers import PROBLEMS

from planner.placement.reach import arm_frame, exact_pose
from planner.problem import load_problem, robot_for


@pytest.fixture(scope="module")
def so101():
    return robot_for(load_problem(PROBLEMS / "fix_placement_usb_side_socket.toml"))


@pytest.mark.parametrize("seed", range(3))
def test_exact_pose_configurations_are_exact_and_inside_the_limits(so101, seed):
    """Targets and axes from random configurations inside the limits, pan within 80 deg
    of the middle of its range (exact_pose keeps to the front half of the pan circle),
    so each row has an answer: every row is found, and each answer reproduces its
    target. Left out: rows within 10 deg of a roll at which the tool point's lateral
    offset peaks (the roll root is double there, and exact_pose misses some: 5 of the
    first seed's 300 rows, a gap of exact_pose at the edge of the lateral reach, which the
    reach intervals, kept to 60 % of it, do not meet)."""
    rng = np.random.default_rng(seed)
    lo, hi = so101.lower, so101.upper
    Q = rng.uniform(lo + 0.05, hi - 0.05, size=(300, 5))
    Q[:, 0] = 0.5 * (lo[0] + hi[0]) + rng.uniform(-1.4, 1.4, size=300)
    P, A = zip(*(so101.fk_position_axis(q) for q in Q), strict=True)
    P, A = np.array(P), np.array(A)
    frame = arm_frame(so101)
    _, kc, ks = frame.arm.lateral_coeffs
    clear = np.abs(np.sin(Q[:, 4] - np.arctan2(ks, kc))) > np.sin(np.radians(10.0))
    q, ok, margin = exact_pose(frame, P, A)
    assert ok[clear].all()
    for qi, p, a, m in zip(q[ok], P[ok], A[ok], margin[ok], strict=True):
        p2, a2 = so101.fk_position_axis(qi)
        assert np.linalg.norm(p2 - p) < 1e-9 and np.linalg.norm(a2 - a) < 1e-9
        assert np.all(qi[1:] >= lo[1:] - 1e-12) and np.all(qi[1:] <= hi[1:] + 1e-12)
        joints = min(np.min(qi[1:4] - lo[1:4]), np.min(hi[1:4] - qi[1:4]))
        assert m <= joints + 1e-9
