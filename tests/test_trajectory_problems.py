"""Every shipped problem target that the exact IK reaches within its tolerances, as the
file stands or with the file's fix applied (the one ``planner check`` prints), gets a
trajectory that passes the acceptance figures in the replay, or a one-line reason naming
what stops it (an obstacle, a joint limit on the straight line)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import planner.trajectory as trajectory
from planner.errors import PlannerError
from planner.placement import fix_kinds
from planner.problem import load_problem
from planner.trajectory import (
    NoFixError,
    ObstacleError,
    UnreachablePoseError,
    build_scene,
    plan_trajectory,
    replay,
    request_from_problem,
)

ROOT = Path(__file__).resolve().parents[1] / "problems"
PROBLEMS = sorted(ROOT.glob("*.toml"))

TUCKED_DEG = (0.0, -80.0, -90.0, -90.0, 0.0)
"""A folded arm: the start when home (every joint at 0 deg, the arm stretched out) is
inside the scene, as on a LeKiwi driven up to a wall or a pipe, or in
door_handle_facing_arm, whose home pose has the fixed jaw inside the door panel."""


EXPECTED = {
    ("bottle_cap_upright", "grasp_cap"): "plans_as_is",
    ("door_handle_facing_arm", "grasp_knob"): "plans_as_is",
    ("fix_lekiwi_around_sofa", "plug_in"): "drives_to_fix",
    ("fix_lekiwi_tight_socket", "plug_in"): "drives_to_fix",
    ("fix_lekiwi_valve", "grasp_handwheel"): "plans_fix",
    ("fix_lekiwi_wall_socket", "plug_in"): "plans_fix",
    ("fix_placement_usb_side_socket", "plug_in"): "plans_fix",
    ("fix_turntable_mug_sideways", "grasp_handle"): "plans_fix",
    ("fold_cloth", "pinch_left_edge"): "plans_as_is",
    ("fold_cloth", "lay_on_right_edge"): "plans_as_is",
    ("handover_mug_sideways", "grasp_handle"): "handover",
    ("handover_out_of_reach", "plug_in"): "handover",
    ("handover_peg_tangential_pitched", "peg_entrance"): "handover",
    ("handover_peg_tangential_pitched", "peg_in"): "handover",
    ("handover_usb_side_socket", "plug_in"): "handover",
    ("marker_in_cup", "grasp_marker"): "plans_as_is",
    ("marker_in_cup", "marker_into_cup"): "plans_as_is",
    ("mug_handle_sideways", "grasp_handle"): "no_fix",
    ("mug_handle_toward_base", "grasp_handle"): "plans_as_is",
    ("pick_cube_into_bin", "grasp_cube"): "plans_as_is",
    ("pick_cube_into_bin", "release_over_bin"): "plans_as_is",
    ("stack_blocks", "grasp_block_a"): "plans_as_is",
    ("stack_blocks", "place_on_block_b"): "plans_as_is",
    ("usb_socket_facing_arm", "plug_in"): "plans_as_is",
    ("usb_socket_side_wall", "plug_in"): "no_fix",
    ("valve_tangential", "grasp_handwheel"): "no_fix",
    ("wipe_radial_wall", "wipe_near"): "no_fix",
    ("wipe_radial_wall", "wipe_middle"): "no_fix",
    ("wipe_radial_wall", "wipe_far"): "no_fix",
}
"""Each shipped target's outcome: "plans_as_is" (within its tolerances as the file stands,
and the trajectory replays clean), "plans_fix" (beyond them as the file stands; the fix
``planner check`` prints brings it within, and the trajectory then replays clean),
"drives_to_fix" (out of reach as the file stands: a LeKiwi across the room; its base fix
brings it within, as for "plans_fix"), "no_fix" (impossible as the file stands, and the
file allows no fix: the request with ``fix=True`` is a one-line NoFixError) or
"handover" (a helper arm holds the part: the
fix moves both arms, which ``planner handover`` plans; the one-arm request with
``fix=True`` is a one-line NoFixError that says so)."""


def _shipped_targets() -> set[tuple[str, str]]:
    return {(p.stem, t.name) for p in PROBLEMS for t in load_problem(p).targets}


def test_public_names_exist():
    for name in trajectory.__all__:
        assert hasattr(trajectory, name), name


def test_every_shipped_target_has_an_expected_outcome():
    assert set(EXPECTED) == _shipped_targets()


def _plan(sm, request):
    try:
        return plan_trajectory(sm, request.task, q_goal=request.q_goal)
    except ObstacleError as exc:
        if exc.phase != "start":
            raise
    return plan_trajectory(sm, request.task, q_start=np.radians(TUCKED_DEG), q_goal=request.q_goal)


@pytest.mark.parametrize(
    "stem, target, outcome", [pytest.param(*k, v, id=f"{k[0]}:{k[1]}") for k, v in EXPECTED.items()]
)
def test_shipped_targets(stem, target, outcome):
    problem = load_problem(ROOT / f"{stem}.toml")
    if outcome == "handover":
        assert fix_kinds(problem) == ["handover"]
        with pytest.raises(
            NoFixError, match="plan_handover_motion|handover fix is infeasible"
        ) as info:
            request_from_problem(problem, target, fix=True)
        assert "\n" not in str(info.value)
        return
    if outcome == "drives_to_fix":
        with pytest.raises(UnreachablePoseError, match="out of reach"):
            request_from_problem(problem, target)
        outcome = "plans_fix"
    else:
        request = request_from_problem(problem, target)
        within = request.ik.approach_error_deg <= request.target.tolerance_deg
        assert within == (outcome == "plans_as_is")
    if outcome == "no_fix":
        assert not fix_kinds(problem)
        with pytest.raises(NoFixError, match="allows no fix") as info:
            request_from_problem(problem, target, fix=True)
        assert "\n" not in str(info.value)
        return
    if outcome == "plans_fix":
        request = request_from_problem(problem, target, fix=True)
        assert request.fix is not None and request.fix.feasible
        assert request.ik.approach_error_deg <= request.target.tolerance_deg
    sm = build_scene(request.robot, request.scene)
    rep = replay(sm, _plan(sm, request))
    assert rep.approach_max_lateral_deviation_m <= 1e-3
    assert rep.approach_near_max_axis_deviation_deg <= 1.0
    assert rep.min_clearance_m >= 5e-3
    assert rep.max_speed_ratio <= 1.0 + 1e-9
    assert rep.meets_tolerances and rep.passed, rep.failures


def test_fix_poses_follow_the_fix():
    """``fix=True`` puts the workpiece (fixture), the carried workpieces (turntable) or the
    base where the fix says; a file without a fix is a one-line NoFixError."""
    import math

    root = Path(__file__).resolve().parents[1] / "problems"
    tt_path = root / "fix_turntable_mug_sideways.toml"
    none_path = root / "valve_tangential.toml"
    problem = load_problem(tt_path)
    fix, poses, base = trajectory.fix_poses(problem)
    tt = problem.scene.turntable
    assert fix.kind == "turntable" and base is None
    for name in tt.carries:
        w = problem.workpieces[name]
        assert poses[name] == pytest.approx(
            tt.carry(w.x, w.y, math.radians(w.yaw_deg), fix.result.angle_deg)
        )
    with pytest.raises(NoFixError, match="allows no fix") as info:
        request_from_problem(load_problem(none_path), fix=True)
    assert "\n" not in str(info.value) and info.value.fix is None
    with pytest.raises(PlannerError, match="not both"):
        request_from_problem(problem, fix=True, base_pose=(0.0, 0.0, 0.0))


def test_a_placement_fix_makes_the_side_socket_plannable():
    """The side-wall USB socket is impossible where the hub stands (the approach would be
    tangential); turned so that the socket faces the arm (a placement fix), the same task
    plans and replays clean, the hub's own box moving with it."""
    import math

    path = Path(__file__).resolve().parents[1] / "problems" / "fix_placement_usb_side_socket.toml"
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
    import math

    req = request_from_problem(
        load_problem(path), workpiece_poses={"hub": (0.32, 0.0, math.pi / 2)}
    )
    sm = build_scene(req.robot, req.scene)
    with pytest.raises(ObstacleError, match="the arm's own shoulder is in the way") as info:
        plan_trajectory(sm, req.task, q_goal=req.q_goal)
    assert info.value.phase == "goal" and info.value.distance_m < 0


def test_a_start_inside_the_workpiece_is_refused():
    """door_handle_facing_arm: at home (every joint at 0 deg) the fixed jaw is 19 mm inside
    the door panel, a part of the workpiece. The gripper may touch the workpiece only on
    the approach, the dwell and the retreat, so that start is refused like a start inside
    any obstacle (it used to plan, the overlap exempt and reported at the 50 mm cap);
    from a tucked arm the task plans (test_shipped_targets)."""
    request = request_from_problem(load_problem(ROOT / "door_handle_facing_arm.toml"))
    sm = build_scene(request.robot, request.scene)
    with pytest.raises(
        ObstacleError, match="start: 'door_panel' \\(a part of the workpiece"
    ) as info:
        plan_trajectory(sm, request.task, q_goal=request.q_goal)
    assert info.value.phase == "start" and info.value.distance_m < -0.015
