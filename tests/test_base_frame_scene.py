"""LeKiwi base placement: a target given in the robot's base frame moves with the base,
and where the base is parked it must not lie inside the table or an obstacle, by the rule
``planner check`` and ``planner trajectory`` use (:func:`planner.verdict.inside_scene`).

The reproducing problem is ``fix_lekiwi_valve.toml`` with one more target, a pad 0.25 m
ahead of the arm's base frame and 50 mm above it (139.4 mm above the floor, 110.6 mm
below the 250 mm table top). Before the fix ``planner base`` parked the base at (0.695,
0.614) m, -89.9 deg, "optimal", with the pad at y = 0.336 m, inside the table's region
(y <= 0.35): "inside the table, 111 mm below its top".

Tolerances: the pad ends within 1.0 +- 0.5 mm of the table's edge (the clearance kept is
1 mm; the programs are solved to about 1e-6 m), at the same height to 1e-6 m; the reach
of the handwheel stays exact (approach error below 0.1 deg, position error below 0.1 mm);
the depths in the messages are the table top less the pad's height to 1 mm; a floor
section of a solid agrees with the rule on 4,000 random points at its height, except
within 1 mm of its outline (a box's section is exact, a cylinder's circumscribed one may
only be larger).
"""

from __future__ import annotations

import copy
import math
import re
from types import SimpleNamespace

import numpy as np
import pytest
from placement_helpers import PAD, problem_from, toml_data

from planner.placement import place_base
from planner.problem import resolve_targets, robot_for
from planner.problem.polygon import point_in_polygon
from planner.verdict import check_problem, inside_scene

TABLE_TOP = 0.25
TABLE_EDGE_Y = 0.35


def _with_pad(data: dict | None = None, pad: dict | None = None) -> dict:
    data = copy.deepcopy(data if data is not None else toml_data("fix_lekiwi_valve.toml"))
    data["targets"].append(copy.deepcopy(pad or PAD))
    return data


def _world_points(problem, pose) -> dict:
    """{name: (world point (3,), inside_scene's answer)} with the base at pose."""
    moved = robot_for(problem).with_base_pose(*pose)
    T = np.asarray(moved.T_world_base)
    return {
        t.name: (T[:3, :3] @ t.point + T[:3, 3], inside_scene(problem, moved, t))
        for t in resolve_targets(problem, moved)
    }


@pytest.fixture(scope="module")
def pad_problem():
    return problem_from(_with_pad(), "valve_with_pad.toml")


@pytest.fixture(scope="module")
def pad_problem_exact():
    """The same without the odometry error: the pose is then the exact optimum, the pad
    kept just clear of the table (with the error, the landings choose a pose farther off,
    see test_with_odometry_the_landings_keep_the_pad_well_clear)."""
    data = _with_pad()
    del data["scene"]["mobile_base"]["odometry_std"]
    return problem_from(data, "valve_with_pad_exact.toml")


@pytest.fixture(scope="module")
def pad_height(pad_problem) -> float:
    T = np.asarray(robot_for(pad_problem).T_world_base)
    return float(T[2, 3] + PAD["point"][2])


def test_the_pad_is_kept_out_of_the_table_at_the_pose_found(pad_problem_exact, pad_height):
    pad_problem = pad_problem_exact
    r = place_base(pad_problem, samples=200)
    assert r.status == "optimal", r.reason
    at = _world_points(pad_problem, r.pose)
    pad, where = at["press_pad"]
    assert where is None  # before the fix: "the table, 111 mm below its top"
    assert pad[2] == pytest.approx(pad_height, abs=1e-6)
    assert pad[2] < TABLE_TOP - 0.1  # still below the top: it is out of the region
    assert pad[1] - TABLE_EDGE_Y == pytest.approx(0.001, abs=5e-4)
    assert at["grasp_handwheel"][1] is None
    checks = {t.name: t for t in r.targets}
    assert all(t.within_tolerance for t in checks.values())
    assert math.degrees(checks["grasp_handwheel"].approach_error_rad) < 0.1
    assert 1000 * checks["grasp_handwheel"].position_error_m < 0.1
    m = re.fullmatch(
        r"moves with the base; in plan ([\d.]+) mm outside the table, (\d+) mm below its top",
        checks["press_pad"].option,
    )
    assert m is not None, checks["press_pad"].option
    assert float(m.group(1)) == pytest.approx(1.0, abs=0.5)
    assert float(m.group(2)) == pytest.approx(1000 * (TABLE_TOP - pad_height), abs=1.0)


def test_with_odometry_the_landings_keep_the_pad_well_clear(pad_problem):
    """With 10 mm of odometry error a pad 1 mm clear lands in the table about half the
    time; the landings counted, the pose chosen keeps it clear in every landing."""
    r = place_base(pad_problem, samples=400)
    assert r.status == "optimal", r.reason
    pad, where = _world_points(pad_problem, r.pose)["press_pad"]
    assert where is None
    assert pad[1] - TABLE_EDGE_Y > 0.02
    assert r.landing is not None and r.landing.success_rate >= 0.99


def test_check_offers_a_fix_that_keeps_the_pad_out_of_the_table(pad_problem_exact):
    pad_problem = pad_problem_exact
    rows = {r.target: r for r in check_problem(pad_problem)}
    assert rows["press_pad"].verdict.verdict == "impossible"  # inside the table now
    fix = rows["press_pad"].fix_data
    assert fix is not None and fix["feasible"], fix
    pose = (fix["pose"]["x_m"], fix["pose"]["y_m"], math.radians(fix["pose"]["yaw_deg"]))
    pad, where = _world_points(pad_problem, pose)["press_pad"]
    assert where is None
    assert pad[1] - TABLE_EDGE_Y == pytest.approx(0.001, abs=5e-4)


def test_a_table_without_a_region_holds_the_pad_wherever_the_base_stands(pad_height):
    data = _with_pad()
    del data["scene"]["table"]["region"]
    problem = problem_from(data, "valve_pad_endless_table.toml")
    r = place_base(problem, samples=200)
    assert r.status == "infeasible"
    assert r.pose is None
    m = re.fullmatch(
        r"no base pose works: target 'press_pad' lies inside the table, (\d+) mm below its "
        r"top wherever the base stands \(it is given in the base frame, so it moves with the "
        r"base\)",
        r.reason,
    )
    assert m is not None, r.reason
    assert float(m.group(1)) == pytest.approx(1000 * (TABLE_TOP - pad_height), abs=1.0)


def test_an_obstacle_in_the_base_frame_holds_the_pad_wherever_the_base_stands():
    data = _with_pad()
    data["scene"]["obstacles"].append(
        {
            "name": "tray",
            "shape": "box",
            "frame": "base",
            "position": [0.25, 0.0, 0.05],
            "size": [0.06, 0.06, 0.04],
        }
    )
    problem = problem_from(data, "valve_pad_tray.toml")
    r = place_base(problem, samples=200)
    assert r.status == "infeasible"
    assert r.reason.startswith(
        "no base pose works: target 'press_pad' lies inside obstacle 'tray' wherever the base "
        "stands"
    ), r.reason
    assert r.travel_m != r.travel_m  # nan: no pose


def _shelf_problem():
    """A shelf over the whole floor the base may drive on, its underside above the folded
    robot (not a keep-out for the footprint), the pad inside it at every pose."""
    data = toml_data("fix_lekiwi_valve.toml")
    data["targets"][0]["point"] = [0.80, 0.0, 0.33]
    data["targets"][0]["approach"] = {"kind": "axis_free_roll", "axis": [1.0, 0.0, 0.0]}
    del data["scene"]["table"]
    data["scene"]["obstacles"] = [
        {"name": "shelf", "shape": "box", "position": [0.5, 0.0, 0.56], "size": [3.4, 2.4, 0.2]}
    ]
    mb = data["scene"]["mobile_base"]
    mb.update(x=0.3, y=0.0, yaw_deg=0.0)
    mb["region"] = [[-0.5, -0.5], [1.5, -0.5], [1.5, 0.5], [-0.5, 0.5]]
    del mb["keep_outs"]
    pad = dict(PAD, point=[0.25, 0.0, 0.45])
    return problem_from(_with_pad(data, pad), "shelf_pad.toml")


def test_a_shelf_over_every_pose_makes_the_placement_infeasible():
    problem = _shelf_problem()
    r = place_base(problem, samples=200)
    assert r.status == "infeasible"
    m = re.fullmatch(
        r"no base pose works: target 'press_pad' is given in the base frame and moves with "
        r"the base: from every base pose that makes the other targets exact it lies inside "
        r"obstacle 'shelf' \(([\d.]+) mm inside its floor outline at the best pose found\)",
        r.reason,
    )
    assert m is not None, r.reason
    # the pad stays within the shelf's section, 3.4 m x 2.4 m less the tolerance
    assert 0.0 < float(m.group(1)) <= 1200.0 - 4.0 + 1e-6


def test_a_crate_on_the_floor_turns_the_base_so_the_pad_clears_it():
    """A crate (a world obstacle, turned 20 deg) where the pad would be: the base turns and
    the pan makes up for it."""
    data = toml_data("fix_lekiwi_valve.toml")
    del data["scene"]["table"], data["scene"]["mobile_base"]["odometry_std"]
    data["scene"]["obstacles"] = [
        {
            "name": "crate",
            "shape": "box",
            "position": [0.70, 0.30, 0.10],
            "rpy_deg": [0.0, 0.0, 20.0],
            "size": [0.20, 0.12, 0.20],
        }
    ]
    data["scene"]["mobile_base"]["keep_outs"] = []
    problem = problem_from(_with_pad(data), "crate_pad.toml")
    r = place_base(problem)
    assert r.status == "optimal", r.reason
    at = _world_points(problem, r.pose)
    assert at["press_pad"][1] is None and at["grasp_handwheel"][1] is None
    # 1 mm outside the crate's outline in plan (the rule's outline: the box shrunk by the
    # pad's 4 mm tolerance)
    p = at["press_pad"][0]
    o = problem.scene.obstacles[0]
    local = np.asarray(o.T_frame_obstacle())[:3, :3].T @ (p - np.asarray(o.position))
    half = 0.5 * np.asarray(o.size) - 0.004
    gap = np.hypot(*np.maximum(np.abs(local[:2]) - half[:2], 0.0))
    assert gap == pytest.approx(0.001, abs=5e-4)
    checks = {t.name: t for t in r.targets}
    assert all(t.within_tolerance for t in checks.values())
    assert math.degrees(checks["grasp_handwheel"].approach_error_rad) < 0.1


@pytest.mark.parametrize("shape", ["box", "cylinder"])
def test_floor_sections_follow_the_inside_rule(shape):
    """At a height, the section of a tilted solid holds the points inside_scene calls
    inside: every one of them (and for a box, only those)."""
    data = _with_pad()
    solid = {"name": "thing", "shape": shape, "position": [0.4, -0.1, 0.3]}
    solid["rpy_deg"] = [25.0, -35.0, 50.0]
    if shape == "box":
        solid["size"] = [0.3, 0.2, 0.15]
    else:
        solid.update(radius=0.08, length=0.3)
    data["scene"]["obstacles"] = [solid]
    del data["scene"]["table"]
    problem = problem_from(data, f"section_{shape}.toml")
    from planner.placement.drive import scene_sections  # new with the fix

    z, tol_mm = 0.33, 4.0
    labels, polys = scene_sections(problem, z, tol_mm / 1000.0)
    assert labels == ("obstacle 'thing'",)
    (poly,) = polys
    rng = np.random.default_rng(7)
    pts = np.column_stack([rng.uniform(0.0, 0.8, 4000), rng.uniform(-0.5, 0.3, 4000)])
    flat = SimpleNamespace(T_world_base=np.eye(4))
    disagree = 0
    for xy in pts:
        t = SimpleNamespace(point=np.array([*xy, z]), tolerance_mm=tol_mm, frame="base")
        ruled = inside_scene(problem, flat, t) is not None
        drawn = point_in_polygon(xy, poly)
        if ruled and not drawn:
            raise AssertionError(f"{xy} is inside the {shape} but outside its section")
        if drawn and not ruled:
            d = min(
                _segment_distance(xy, poly[i], poly[(i + 1) % len(poly)]) for i in range(len(poly))
            )
            if shape == "box":
                assert d < 1e-3, (xy, d)
            disagree += 1
    assert sum(point_in_polygon(xy, poly) for xy in pts) > 100  # the section is not empty
    if shape == "cylinder":
        assert disagree < 0.02 * len(pts)


def _segment_distance(p, a, b) -> float:
    p, a, b = (np.asarray(v, dtype=float) for v in (p, a, b))
    t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(a + t * (b - a) - p))
