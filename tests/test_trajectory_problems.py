"""Every shipped problem target that the exact IK reaches within its tolerances gets a
trajectory that passes the acceptance figures in the replay, or a one-line reason naming
what stops it (an obstacle, a joint limit on the straight line)."""

from __future__ import annotations

from pathlib import Path

import pytest

import planner.trajectory as trajectory
from planner.errors import PlannerError
from planner.problem import load_problem
from planner.trajectory import (
    ObstacleError,
    UnreachablePoseError,
    build_scene,
    plan_trajectory,
    replay,
    request_from_problem,
)

PROBLEMS = sorted((Path(__file__).resolve().parents[1] / "problems").glob("*.toml"))


def _targets():
    for path in PROBLEMS:
        try:
            problem = load_problem(path)
        except PlannerError:  # another module's concern; test_problem covers the files
            continue
        for t in problem.targets:
            yield pytest.param(path, t.name, id=f"{path.stem}:{t.name}")


def test_public_names_exist():
    for name in trajectory.__all__:
        assert hasattr(trajectory, name), name


@pytest.mark.skipif(not PROBLEMS, reason="no shipped problems")
@pytest.mark.parametrize("path, target", list(_targets()))
def test_shipped_targets(path, target):
    request = request_from_problem(load_problem(path), target)
    if request.ik.approach_error_deg > request.target.tolerance_deg:
        pytest.skip("not feasible as the file stands (needs a fix: placement, turntable, base)")
    sm = build_scene(request.robot, request.scene)
    try:
        traj = plan_trajectory(sm, request.task, q_goal=request.q_goal)
    except (ObstacleError, UnreachablePoseError) as exc:
        message = str(exc)
        assert "\n" not in message
        assert ("'" in message) or ("limit" in message)  # names the obstacle or the joint
        pytest.xfail(
            f"no straight {request.task.pre_grasp_distance * 1000:.0f} mm approach: {message}"
        )
    rep = replay(sm, traj)
    assert rep.approach_max_lateral_deviation_m <= 1e-3
    assert rep.approach_near_max_axis_deviation_deg <= 1.0
    assert rep.min_clearance_m >= 5e-3
    assert rep.max_speed_ratio <= 1.0 + 1e-9
    assert rep.meets_tolerances and rep.passed, rep.failures


def test_a_placement_fix_makes_the_side_socket_plannable():
    """The side-wall USB socket is impossible where the hub stands (the approach would be
    tangential); turned so that the socket faces the arm (a placement fix), the same task
    plans and replays clean, the hub's own box moving with it."""
    import math

    path = Path(__file__).resolve().parents[1] / "problems" / "fix_placement_usb_side_socket.toml"
    if not path.exists():
        pytest.skip("problem file not shipped")
    problem = load_problem(path)
    as_is = request_from_problem(problem)
    assert as_is.ik.approach_error_deg > 45
    fixed = request_from_problem(problem, workpiece_poses={"hub": (0.40, 0.0, math.pi / 2)})
    assert fixed.ik.approach_error_deg < 0.01
    hub = next(o for o in fixed.scene.obstacles if o.name == "hub")
    assert hub.role == "workpiece"  # the target is in the hub's frame
    assert hub.position[0] == pytest.approx(0.40) and hub.rpy[2] == pytest.approx(math.pi / 2)
    sm = build_scene(fixed.robot, fixed.scene)
    rep = replay(sm, plan_trajectory(sm, fixed.task, q_goal=fixed.q_goal))
    assert rep.passed, rep.failures


def test_goal_self_collision_is_named(so101):
    """A goal whose forearm runs into the shoulder servo is reported as the arm itself."""
    path = Path(__file__).resolve().parents[1] / "problems" / "fix_placement_usb_side_socket.toml"
    if not path.exists():
        pytest.skip("problem file not shipped")
    import math

    req = request_from_problem(
        load_problem(path), workpiece_poses={"hub": (0.32, 0.0, math.pi / 2)}
    )
    sm = build_scene(req.robot, req.scene)
    with pytest.raises(ObstacleError, match="the arm's own shoulder is in the way") as info:
        plan_trajectory(sm, req.task, q_goal=req.q_goal)
    assert info.value.phase == "goal" and info.value.distance_m < 0
