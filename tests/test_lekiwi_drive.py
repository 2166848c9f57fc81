"""LeKiwi's drive and how often its landings work.

Tolerances: the exported velocities, integrated here with 200 Euler sub-steps a frame in
the world (not through the planner's SE(2) exponential), end at the planned pose to 1 mm
and 0.1 deg; speeds stay within the limits to 1e-6 relative; the footprint's clearance
from every keep-out, measured here by brute force on the polygons every millimetre of the
path, is at least the margin less 1e-6 m; the final tool pose composed here from the base
pose, the arm's mount and forward kinematics is within the target's tolerances; the
open-loop success rate of a top-down target (yaw error zero, circular position error)
matches 1 - exp(-tol^2 / (2 sigma^2)) to four standard errors of the 4000-sample run.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from placement_helpers import PROBLEMS, inside, point_polygon_distance, problem_from, toml_data

from planner.approach import best_approach_errors, best_approaches
from planner.errors import InputError, ProblemFileError
from planner.placement import footprint_radius, place_base
from planner.placement.drive import (
    DriveLimits,
    floor_obstacles,
    plan_drive,
    travel_envelope,
)
from planner.placement.landing import landing_success
from planner.problem import load_problem, resolve_targets, robot_for

FILES = ["fix_lekiwi_valve.toml", "fix_lekiwi_wall_socket.toml"]


@pytest.fixture(scope="module")
def solved():
    out = {}
    for f in FILES:
        problem = load_problem(PROBLEMS / f)
        robot = robot_for(problem)
        out[f] = (problem, robot, place_base(problem, robot))
    return out


def _integrate(pose0, twists, fps, sub=200):
    """World-frame Euler integration of body twists held for a frame each."""
    x, y, th = (float(v) for v in pose0)
    h = 1.0 / fps / sub
    for vx, vy, w in twists:
        for _ in range(sub):
            c, s = math.cos(th), math.sin(th)
            x += h * (c * vx - s * vy)
            y += h * (s * vx + c * vy)
            th += h * w
    return x, y, th


def _clearance_brute(points, polygons):
    """Signed clearance of points from polygons (negative inside), by brute force."""
    out = []
    for p in points:
        best = math.inf
        for V in polygons:
            d = point_polygon_distance(p, V)
            best = min(best, -d if inside(p, V) else d)
        out.append(best)
    return np.array(out)


@pytest.mark.parametrize("name", FILES)
def test_shipped_files_drive_and_land(solved, name):
    _problem, _robot, r = solved[name]
    assert r.feasible and r.drive is not None and r.drive.status == "ok"
    s = r.landing
    assert s is not None and s.samples == 2000
    assert 0.0 <= s.open_loop_success_rate <= s.success_rate <= 1.0
    assert s.success_rate >= 0.95  # both shipped files are reliable once re-solved
    assert s.limiting in ("none", "azimuth", "pitch", "reach", "footprint")


@pytest.mark.parametrize("name", FILES)
def test_drive_commands_integrate_to_the_planned_pose(solved, name):
    _problem, _robot, r = solved[name]
    d = r.drive
    for fps in (30.0, 50.0):
        t, poses, tw = d.commands(fps)
        x, y, th = _integrate(poses[0], tw[:-1], fps)
        gx, gy, gth = r.pose
        assert math.hypot(x - gx, y - gy) <= 1e-3
        assert abs(math.degrees(math.remainder(th - gth, 2 * math.pi))) <= 0.1
        assert np.hypot(tw[:, 0], tw[:, 1]).max() <= d.limits.speed_m_s * (1 + 1e-6)
        assert np.abs(tw[:, 2]).max() <= d.limits.yaw_rate_rad_s * (1 + 1e-6)
        assert np.allclose(poses[0], r.current, atol=1e-12)


@pytest.mark.parametrize("name", FILES)
def test_footprint_never_enters_a_keep_out(solved, name):
    problem, robot, r = solved[name]
    d = r.drive
    polys = [np.asarray(K, dtype=float) for K in problem.scene.mobile_base.keep_outs]
    L = d.length_m
    t = np.linspace(0.0, d.duration_s, max(50, int(L / 1e-3)))
    pts = d.pose_at(t)[:, :2]
    clear = _clearance_brute(pts, polys) - d.footprint_radius_m
    start_clear = _clearance_brute([r.current[:2]], polys)[0] - d.footprint_radius_m
    assert clear.min() >= min(d.margin_m, start_clear) - 1e-6
    assert d.footprint_radius_m >= footprint_radius(robot) - 1e-12
    # the goal keeps the full margin (the base search keeps it too)
    goal_clear = _clearance_brute([r.pose[:2]], polys)[0] - footprint_radius(robot)
    assert goal_clear >= d.margin_m - 1e-6


@pytest.mark.parametrize("name", FILES)
def test_final_tool_pose_composed_independently_hits_the_target(solved, name):
    problem, robot, r = solved[name]
    x, y, yaw = r.pose
    # the arm's mount in the base body's frame, read off the robot standing at the origin
    at0 = robot.with_base_pose(0.0, 0.0, 0.0)
    T_body_arm = np.asarray(at0.T_world_base)
    c, s = math.cos(yaw), math.sin(yaw)
    T_world_body = np.array([[c, -s, 0, x], [s, c, 0, y], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    for check, target in zip(r.targets, problem.targets, strict=True):
        T_tool = T_world_body @ T_body_arm @ at0.fk(np.asarray(check.q)[None])[0]
        p = np.asarray(target.point)
        assert np.linalg.norm(T_tool[:3, 3] - p) * 1000 <= target.tolerance_mm
        a = np.asarray(target.approach.axis, dtype=float)
        a /= np.linalg.norm(a)
        ang = math.degrees(math.acos(np.clip(T_tool[:3, 2] @ a, -1, 1)))
        assert ang <= target.tolerance_deg


def _top_down_problem(sigma_mm, tol_mm):
    data = toml_data(FILES[1])
    data["targets"] = [
        {
            "name": "pick",
            "frame": "world",
            "point": [1.88, -0.50, 0.05],
            "approach": {"kind": "vertical_any_yaw"},
            "tolerance_deg": 5.0,
            "tolerance_mm": tol_mm,
        }
    ]
    data["scene"]["mobile_base"]["odometry_std"] = {"x_mm": sigma_mm, "y_mm": sigma_mm}
    return problem_from(data)


def test_success_rate_matches_the_closed_form_for_a_tolerance_disc():
    sigma, tol = 8.0, 10.0
    problem = _top_down_problem(sigma, tol)
    robot = robot_for(problem).with_base_pose(1.65, -0.50, 0.0)
    targets = resolve_targets(problem, robot)
    ex = best_approaches(robot, np.array([t.point for t in targets]), [targets[0].approach])
    n = 4000
    s = landing_success(robot, targets, [ex[0].q], (sigma / 1e3, sigma / 1e3, 0.0), samples=n)
    p = 1.0 - math.exp(-(tol**2) / (2 * sigma**2))
    se = math.sqrt(p * (1 - p) / n)
    assert s.open_loop_success_rate == pytest.approx(p, abs=4 * se)
    # re-solving from the landing corrects the position: every landing works
    assert s.success_rate == 1.0 and s.limiting == "none"


def test_azimuth_limits_a_tight_horizontal_task():
    data = toml_data(FILES[1])
    data["targets"][0]["tolerance_deg"] = 1.0
    problem = problem_from(data)
    r = place_base(problem)
    s = r.landing
    assert s.success_rate < 0.95 and s.limiting == "azimuth" and s.suggestions
    assert "works in" in s.works_text()


def test_best_approach_errors_agree_with_best_approaches(lekiwi):
    robot = lekiwi.with_base_pose(0.0, 0.0, 0.0)
    problem = load_problem(PROBLEMS / FILES[1])
    t = resolve_targets(problem, robot.with_base_pose(1.64, -0.495, 0.0))[0]
    rng = np.random.default_rng(3)
    P = t.point + rng.normal(0.0, 0.05, (40, 3))
    ok, err, az = best_approach_errors(
        robot, P, np.repeat(t.approach.centre[None], 40, axis=0), 0.0, 0.0
    )
    ref = best_approaches(robot, P, t.approach, seeds=False)
    assert np.array_equal(ok, [e.reachable for e in ref])
    for i, e in enumerate(ref):
        if e.reachable:
            assert err[i] == pytest.approx(e.error_rad, abs=1e-12)
            assert az[i] == pytest.approx(e.azimuth_error_rad, abs=1e-12)


def _fenced():
    """The wall socket with a long keep-out between the base and its goal."""
    data = toml_data(FILES[1])
    mb = data["scene"]["mobile_base"]
    mb["x"], mb["y"] = 1.0, 0.6
    mb["keep_outs"] = [[[0.40, 0.0], [1.55, 0.0], [1.55, 0.10], [0.40, 0.10]]]
    return data


def test_drive_goes_around_a_keep_out():
    problem = problem_from(_fenced())
    robot = robot_for(problem)
    radius, height = travel_envelope(robot)
    R = max(radius, footprint_radius(robot))
    obs = floor_obstacles(problem, height)
    d = plan_drive((1.0, 0.6, 0.0), (1.0, -0.5, 0.0), obs, R, region=None)
    assert d.status == "ok" and len(d.waypoints) > 2
    assert d.length_m > 1.1 + 1e-3  # longer than the straight line through the fence
    pts = d.pose_at(np.linspace(0, d.duration_s, 3000))[:, :2]
    polys = [np.asarray(p) for p in obs.polygons]
    assert (_clearance_brute(pts, polys) - R).min() >= d.margin_m - 1e-6


def test_no_drive_when_the_goal_is_fenced_in():
    problem = problem_from(_fenced())
    robot = robot_for(problem)
    _, height = travel_envelope(robot)
    obs = floor_obstacles(problem, height)
    ring = [
        [[0.6, -1.0], [1.4, -1.0], [1.4, -0.9], [0.6, -0.9]],
        [[0.6, 0.0], [1.4, 0.0], [1.4, 0.1], [0.6, 0.1]],
        [[0.5, -1.0], [0.6, -1.0], [0.6, 0.1], [0.5, 0.1]],
        [[1.4, -1.0], [1.5, -1.0], [1.5, 0.1], [1.4, 0.1]],
    ]
    data = _fenced()
    data["scene"]["mobile_base"]["keep_outs"] = ring
    obs = floor_obstacles(problem_from(data), height)
    d = plan_drive((1.0, 0.6, 0.0), (1.0, -0.45, 0.0), obs, 0.15, region=None)
    assert d.status == "no_path" and not d.feasible and "no route" in d.reason


def test_drive_limits_and_odometry_model_are_checked():
    with pytest.raises(InputError, match="speed_m_s"):
        DriveLimits(speed_m_s=0.0)
    problem = load_problem(PROBLEMS / FILES[1])
    o = problem.scene.mobile_base.odometry_std.model_copy(
        update={"mm_per_m": 20.0, "yaw_deg_per_m": 1.0, "yaw_deg_per_rad": 2.0}
    )
    sx, sy, syaw = o.for_drive(2.0, math.pi / 2)
    assert sx == pytest.approx(math.hypot(10.0, 40.0) / 1e3, rel=1e-12)
    assert sy == pytest.approx(sx, rel=1e-12)
    assert math.degrees(syaw) == pytest.approx(math.sqrt(4 + 4 + (math.pi) ** 2), rel=1e-12)
    data = toml_data(FILES[1])
    data["scene"]["mobile_base"]["odometry_std"]["mm_per_m"] = -1.0
    with pytest.raises(ProblemFileError, match="mm_per_m"):
        problem_from(data)


def test_sofa_drive_replays_within_its_limits():
    from planner.trajectory.mobile import replay_drive

    problem = load_problem(PROBLEMS / "fix_lekiwi_around_sofa.toml")
    r = place_base(problem, samples=500)
    d = r.drive
    assert d.status == "ok" and len(d.waypoints) > 3  # round the sofa's end
    assert any(p.kind == "arc" for p in d.pieces)  # corners blended, not stopped at
    rp = replay_drive(d, floor_obstacles(problem, travel_envelope(robot_for(problem))[1]), 30.0)
    assert rp.passed, rp.failures
    assert rp.max_accel_m_s2 <= d.limits.accel_m_s2 * 1.02
    assert rp.min_clearance_m >= d.margin_m - 1e-6


def test_tight_socket_is_reported_unreliable():
    problem = load_problem(PROBLEMS / "fix_lekiwi_tight_socket.toml")
    r = place_base(problem, samples=1000)
    s = r.landing
    assert r.feasible and s.success_rate < 0.95 and s.limiting == "azimuth"
    assert r.status == "not_robust" and "landings miss" in r.reason
    assert s.suggestions and any("marker" in t for t in s.suggestions)


def test_trajectory_exports_the_drive_then_the_reach(tmp_path):
    import csv
    import json

    from planner.cli import main

    out = tmp_path / "plan.csv"
    js = tmp_path / "plan.json"
    ds = tmp_path / "ds"
    f = str(PROBLEMS / "fix_lekiwi_around_sofa.toml")
    assert main(["trajectory", f, "--fix", "--samples", "300", "--out", str(out)]) == 0
    assert (
        main(["trajectory", f, "--fix", "--samples", "300", "--out", str(js), "--lerobot", str(ds)])
        == 0
    )
    rows = list(csv.DictReader(out.open()))
    names = list(rows[0])
    for n in (
        "arm_shoulder_pan.pos",
        "arm_gripper.pos",
        "x.vel",
        "y.vel",
        "theta.vel",
        "base.x",
        "base.y",
        "base.yaw",
    ):
        assert n in names
    fps = 30.0
    v = np.array(
        [[float(r["x.vel"]), float(r["y.vel"]), math.radians(float(r["theta.vel"]))] for r in rows]
    )
    first = rows[0]
    x, y, th = _integrate(
        (float(first["base.x"]), float(first["base.y"]), math.radians(float(first["base.yaw"]))),
        v[:-1],
        fps,
        sub=50,
    )
    last = rows[-1]
    assert math.hypot(x - float(last["base.x"]), y - float(last["base.y"])) <= 1e-3
    assert abs(math.degrees(th) - float(last["base.yaw"])) <= 0.1
    # the drive comes first, the arm folded; the base is still during the reach
    moving = np.hypot(v[:, 0], v[:, 1]) + np.abs(v[:, 2]) > 0
    k = int(np.nonzero(moving)[0].max())
    assert not moving[k + 1 :].any() and k + 1 < len(rows) - 10
    q0 = [
        float(rows[0][f"arm_{j}.pos"])
        for j in ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll")
    ]
    assert q0 == pytest.approx([0.0, -95.0, 45.0, -90.0, 0.0], abs=1e-9)
    # the last frame's joints, composed through its base pose here, reach the target
    problem = load_problem(PROBLEMS / "fix_lekiwi_around_sofa.toml")
    at0 = robot_for(problem).with_base_pose(0.0, 0.0, 0.0)
    bx, by, byaw = (float(last[k]) for k in ("base.x", "base.y", "base.yaw"))
    c, s_ = math.cos(math.radians(byaw)), math.sin(math.radians(byaw))
    T_world_body = np.array([[c, -s_, 0, bx], [s_, c, 0, by], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    q_last = np.radians(
        [
            float(last[f"arm_{j}.pos"])
            for j in ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll")
        ]
    )
    T_tool = T_world_body @ np.asarray(at0.T_world_base) @ at0.fk(q_last[None])[0]
    target = problem.targets[0]
    assert np.linalg.norm(T_tool[:3, 3] - np.asarray(target.point)) * 1000 <= target.tolerance_mm
    axis = np.asarray(target.approach.axis, dtype=float)
    ang = math.degrees(math.acos(np.clip(T_tool[:3, 2] @ axis / np.linalg.norm(axis), -1, 1)))
    assert ang <= target.tolerance_deg
    doc = json.loads(js.read_text())
    assert doc["phases"][0]["name"] == "drive"
    assert len(doc["frames"]["x.vel"]) == len(rows)
    import pyarrow.parquet as pq

    files = sorted(ds.rglob("*.parquet"))
    table = pq.read_table([p for p in files if "data" in p.parts][0])
    action = np.array(table.column("action").to_pylist())
    info = json.loads((ds / "meta" / "info.json").read_text())
    names = info["features"]["action"]["names"]
    assert names[-3:] == ["x.vel", "y.vel", "theta.vel"]
    assert np.allclose(action[:, -3], v[:, 0], atol=1e-6)


def test_check_fix_and_the_3d_page_follow_the_drive():
    from planner.verdict import check_problem
    from planner.viz.fix import find_fix

    path = PROBLEMS / "fix_lekiwi_around_sofa.toml"
    rows = check_problem(path)
    assert rows[0].fix is not None and "works in" in rows[0].fix
    lr = rows[0].fix_landing
    assert lr is not None and 0.0 <= lr["success_rate"] <= 1.0 and lr["samples"] == 2000
    assert rows[0].to_dict()["fix_landing"] == lr
    problem = load_problem(path)
    move = find_fix(problem, robot_for(problem))
    assert move.drive is not None
    d = move.drive
    np.testing.assert_allclose(move.base_pose(0.0), problem_start(problem), atol=1e-12)
    np.testing.assert_allclose(move.base_pose(1.0), d.goal, atol=1e-12)
    mid = move.base_pose(0.5)
    np.testing.assert_allclose(mid, d.pose_at(0.5 * d.duration_s)[0], atol=1e-12)
    # round the sofa, not through it
    sofa = problem.scene.mobile_base.keep_outs[0]
    assert not inside(mid[:2], sofa)


def problem_start(problem):
    mb = problem.scene.mobile_base
    return (mb.x, mb.y, math.radians(mb.yaw_deg))


@pytest.mark.parametrize("seed", range(6))
def test_random_floors_keep_the_footprint_clear(seed):
    """Random square keep-outs on a 3 m x 3 m floor: a drive found keeps the footprint's
    margin along its whole path (brute force every 2 mm), and none found says why."""
    from planner.placement.drive import FloorObstacles
    from planner.placement.keepouts import KeepOuts

    rng = np.random.default_rng(seed)
    polys = []
    while len(polys) < 12:
        c = rng.uniform(0.3, 2.7, 2)
        h = rng.uniform(0.05, 0.25)
        sq = np.array([c + [-h, -h], c + [h, -h], c + [h, h], c + [-h, h]])
        if (
            np.linalg.norm(c - [0.2, 0.2]) > h * 1.5 + 0.3
            and np.linalg.norm(c - [2.8, 2.8]) > h * 1.5 + 0.3
        ):
            polys.append(sq)
    obs = FloorObstacles(
        tuple(f"keep_out[{i}]" for i in range(len(polys))),
        tuple(polys),
        KeepOuts.from_polygons(polys),
    )
    region = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 3.0], [0.0, 3.0]])
    d = plan_drive((0.2, 0.2, 0.0), (2.8, 2.8, 2.0), obs, 0.12, region=region, margin_m=0.03)
    if d.status != "ok":
        assert d.status == "no_path" and d.reason
        return
    P = d.path_points(0.002)
    clear = _clearance_brute(P, polys) - 0.12
    ends = _clearance_brute([(0.2, 0.2), (2.8, 2.8)], polys) - 0.12
    assert clear.min() >= min(0.03, ends.min()) - 1e-6
    assert all(0.0 <= x <= 3.0 and 0.0 <= y <= 3.0 for x, y in P)
    t, poses, tw = d.commands(30.0)
    x, y, th = _integrate(poses[0], tw[:-1], 30.0)
    assert math.hypot(x - 2.8, y - 2.8) <= 1e-3 and abs(math.degrees(th - 2.0)) <= 0.1


def test_the_scene_model_has_the_base_as_three_joints_held_still():
    import mujoco

    from planner.trajectory import build_scene, plan_trajectory, replay, request_from_problem
    from planner.trajectory.assembly import BASE_JOINTS

    problem = load_problem(PROBLEMS / FILES[1])
    req = request_from_problem(problem, base_pose=(1.640, -0.495, 0.0011))
    sm = build_scene(req.robot, req.scene)
    assert len(sm.base_dofs) == 3
    names = [sm.model.joint(j).name for j in range(sm.model.njnt)]
    assert all(n in names for n, *_ in BASE_JOINTS)
    # zero base joints put the base at its landing pose
    data = mujoco.MjData(sm.model)
    mujoco.mj_kinematics(sm.model, data)
    b = sm.model.body("lekiwi_base").id
    assert np.allclose(data.xpos[b][:2], (1.640, -0.495), atol=1e-12)
    traj = plan_trajectory(
        sm, req.task, q_start=np.radians([0.0, -95.0, 45.0, -90.0, 0.0]), q_goal=req.q_goal
    )
    rep = replay(sm, traj)
    assert rep.passed, rep.failures
    assert rep.final_position_error_m <= 1e-4


def test_any_within_matches_every_pair():
    """KeepOuts.any_within (k-d tree over the points) against point_distances on every
    point and piece."""
    from planner.placement.keepouts import KeepOuts

    rng = np.random.default_rng(3)
    polys = []
    for _ in range(40):
        c = rng.uniform(0.0, 2.0, 2)
        V = c + rng.uniform(-0.1, 0.1, (5, 2))
        polys.append(V[np.argsort(np.arctan2(*(V - V.mean(0)).T[::-1]))])
    ko = KeepOuts.from_polygons(polys)
    P = rng.uniform(-0.2, 2.2, (3000, 2))
    for r in (0.0, 0.05, 0.2):
        brute = (ko.point_distances(P, np.arange(len(ko))) < r).any(axis=1)
        assert np.array_equal(ko.any_within(P, r), brute)


def test_corners_inside_other_keep_outs_do_not_count_against_the_node_bound():
    """A grid of small keep-outs packed closer than the footprint: thousands of corner
    points, nearly all inside a neighbour's grown outline. The drive goes round the
    block, and the bound counts only the corners a path can use."""
    from planner.placement.drive import MAX_DRIVE_NODES, FloorObstacles
    from planner.placement.keepouts import KeepOuts

    polys = []
    for i in range(40):
        for j in range(30):
            c = np.array([0.5 + 0.03 * i, 0.5 + 0.03 * j])
            sq = [[-0.005, -0.005], [0.005, -0.005], [0.005, 0.005], [-0.005, 0.005]]
            polys.append(c + np.array(sq))
    obs = FloorObstacles(
        tuple(f"keep_out[{i}]" for i in range(len(polys))),
        tuple(polys),
        KeepOuts.from_polygons(polys),
    )
    # every square's four corners get arcs of four points (30 deg steps over 90 deg)
    assert 16 * len(polys) > MAX_DRIVE_NODES
    d = plan_drive((0.2, 1.0, 0.0), (2.0, 1.0, 0.0), obs, 0.12, region=None, margin_m=0.03)
    assert d.status == "ok"
    # the clearance from axis-aligned squares in closed form: |max(|p - c| - h, 0)|
    P = d.path_points(0.002)
    centres = np.array([V.mean(axis=0) for V in polys])
    gap = np.maximum(np.abs(P[:, None] - centres[None]) - 0.005, 0.0)
    assert (np.linalg.norm(gap, axis=2).min(axis=1) - 0.12).min() >= 0.03 - 1e-6
    assert d.length_m > 1.8 + 0.05  # round the block, not through it


def test_segments_clear_matches_the_exact_clearance():
    """segments_clear (bounding circles first) against segments_clearance on every pair."""
    from planner.placement.drive import segments_clear, segments_clearance
    from planner.placement.keepouts import KeepOuts

    rng = np.random.default_rng(4)
    polys = [
        c + rng.uniform(-0.05, 0.05) * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
        for c in rng.uniform(0.0, 2.0, (60, 2))
    ]
    ko = KeepOuts.from_polygons(polys)
    a, b = rng.uniform(-0.2, 2.2, (2, 2000, 2))
    need = rng.uniform(0.0, 0.3, 2000)
    c, _ = segments_clearance(a, b, ko)
    assert np.array_equal(segments_clear(a, b, ko, need), c >= need)
