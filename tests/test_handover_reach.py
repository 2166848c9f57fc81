"""The scan's reach test and holds at the edge of the working arm's reach: the test never
rejects a point the arm reaches, the reach margin is the distance it says, and hand-overs
whose only holds lie at the edge of reach are found (they were reported infeasible while
the scan's test was a sphere about the shoulder at q = 0, 3 % inside it)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from placement_helpers import problem_from, toml_data

from planner.handover import handover_seeds, handover_setup, plan_handover, working_reach
from planner.kinematics import joint_frames
from planner.problem import load_problem
from planner.settings import PlacementStatus

POS_TOL_M = 1e-6  # tool point on the target [m]
AXIS_TOL_DEG = 1e-3  # approach in its set [deg]
EXACT_TOL_DEG = 0.01  # the NLP's error against the working arm's exact IK [deg]


@pytest.fixture(scope="module")
def usb_setup():
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "problems/handover_usb_side_socket.toml"
    return handover_setup(load_problem(path))


def test_reach_test_passes_every_reachable_point(usb_setup):
    """50,000 seeded configurations inside the limits: every tool point passes (excess
    <= 0); the bound is at most 2 mm above the largest shoulder-to-tool distance seen."""
    w = usb_setup.working
    reach = working_reach(w)
    P, _ = w.fk_position_axis(w.random_configurations(50000, seed=7))
    assert float(reach.excess(P).max()) <= 0.0
    assert reach.radius_m <= reach.radius_bound_m <= reach.radius_m + 0.002


def test_reach_margin_is_measured_from_the_turned_shoulder(usb_setup):
    """margin = radius_m - |p - L(q)|, L the shoulder_lift point of q's own frames
    (1e-12 m); the tool point of a configuration is never beyond it by more than the
    sampling's shortfall (0)."""
    w = usb_setup.working
    reach = working_reach(w)
    Q = w.random_configurations(500, seed=3)
    P, _ = w.fk_position_axis(Q)
    L = joint_frames(w.chain, Q)[:, 1, :3, 3]
    got = np.array([reach.margin(p, q) for p, q in zip(P, Q, strict=True)])
    np.testing.assert_allclose(got, reach.radius_m - np.linalg.norm(P - L, axis=1), atol=1e-12)
    assert float(got.min()) >= 0.0


def _edge_case(name: str, y: float):
    data = toml_data(name)
    data["helper_arm"]["base"]["y"] = y
    data["scene"]["table"]["region"] = [[-0.6, -1.2], [1.2, -1.2], [1.2, 1.6], [-0.6, 1.6]]
    return problem_from(data, f"{name} (helper at y = {y} m)")


# the three ways the old scan missed: at y 0.99 no scanned hold is in reach and the reach
# NLP's answer is (the hand-over now starts there); at 0.98 the scan's test passes holds
# the exact IK does not reach (the same); the mug at 0.92 as the first. Before: every
# one "no start found" (infeasible). An independent multistart least-squares search over
# both arms' joints (scipy, the public FK, MuJoCo's distances) found exact holds with the
# arms 119 mm (USB) apart in each.
@pytest.mark.parametrize(
    ("name", "y"),
    [
        ("handover_out_of_reach.toml", 0.99),
        ("handover_out_of_reach.toml", 0.98),
        ("handover_mug_sideways.toml", 0.92),
    ],
)
def test_holds_at_the_edge_of_reach_are_found(name, y):
    setup = handover_setup(_edge_case(name, y))
    scans = [handover_seeds(setup, g) for g in setup.grasps]
    assert not any(sc.seeds for sc in scans)  # the scan alone gives no start
    plan = plan_handover(setup, samples=0)
    assert plan.feasible, plan.reason
    assert plan.status in (PlacementStatus.OPTIMAL, PlacementStatus.NOT_ROBUST)
    for t in plan.targets:
        assert t.after.position_error_m <= POS_TOL_M
        assert math.degrees(t.after.approach_error_rad) <= AXIS_TOL_DEG
        assert math.degrees(t.exact_error_rad) <= EXACT_TOL_DEG
        assert t.arm_clearance_m >= 0.005 - 1e-4
        assert t.scene_clearance_m >= -1e-4
        assert -0.002 <= t.reach_margin_m  # at the edge: the target about at full stretch


def test_out_of_reach_stays_out_of_reach():
    """The shipped file 1.0 m away: still infeasible, 2.5 mm out (0.1 mm)."""
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "problems/handover_out_of_reach.toml"
    plan = plan_handover(load_problem(path), samples=0)
    assert plan.status == PlacementStatus.INFEASIBLE
    assert "2.5 mm out of it" in plan.reason
