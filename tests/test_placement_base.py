"""LeKiwi base pose and the odometry spread.

Tolerances: the footprint radius matches the wheel geometry to 1e-6 m; the found pose
keeps the footprint clear of every keep-out (distance >= radius - 1e-6 m); turning the
whole world about its vertical turns the pose with it to 1 mm and 0.1 deg; the linearised
odometry spread agrees with the Monte Carlo run to 10 % (2000 samples, seed 0).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from placement_helpers import (
    PROBLEMS,
    inside,
    point_polygon_distance,
    problem_from,
    rotate_polygon,
    rotate_xy,
    toml_data,
)

from planner.errors import InputError
from planner.placement import footprint_radius, odometry_spread, place_base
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


def test_footprint_radius_from_the_wheels(lekiwi):
    # wheels 0.125 m out, 0.0508 m radius, 12.5 mm half-width, axis radial
    assert footprint_radius(lekiwi) == pytest.approx(math.hypot(0.125 + 0.0125, 0.0508), abs=1e-6)


@pytest.mark.parametrize("name", FILES)
def test_base_pose_keeps_to_region_and_keep_outs(solved, name):
    problem, _robot, r = solved[name]
    assert r.status == "optimal", r.reason
    mb = problem.scene.mobile_base
    x, y, _ = r.pose
    assert inside((x, y), mb.region)
    for K in mb.keep_outs:
        assert point_polygon_distance((x, y), K) >= r.footprint_radius_m - 1e-6
    # pan near the middle of its range, the reach margin asked for kept
    assert all(abs(math.degrees(p)) < 5.0 for p in r.pan_rad)
    assert r.margins["reach_m"] >= r.margins["reach_required_m"] - 1e-6


@pytest.mark.parametrize("name", FILES)
def test_odometry_spread_prediction_matches_monte_carlo(solved, name):
    _p, _r, r = solved[name]
    s = r.spread
    assert s is not None and s.samples == 2000 and s.checked_with_model > 0
    assert s.mc_position_rms_m == pytest.approx(s.position_rms_m, rel=0.1)
    assert s.mc_approach_rms_rad == pytest.approx(s.approach_rms_rad, rel=0.1)
    # a horizontal approach turns one for one with the base: RMS = yaw std, in quadrature
    # with the planned axis' own error (a target with a jaw line keeps one)
    e0 = max(c.approach_error_rad for c in r.targets)
    assert s.approach_rms_rad == pytest.approx(math.hypot(e0, s.std[2]), rel=0.02)


def test_odometry_spread_is_zero_without_error_and_rejects_negative(solved):
    problem, robot, r = solved[FILES[1]]
    moved = robot.with_base_pose(*r.pose)
    after = resolve_targets(problem, moved)
    q = [t.q for t in r.targets]
    s = odometry_spread(moved, after, q, (0.0, 0.0, 0.0), samples=50)
    # what is left is the planned configuration's own residual: its approach error (with
    # a jaw line required, the axis keeps one), the prediction the same
    e0 = max(c.approach_error_rad for c in r.targets)
    assert s.mc_position_rms_m < 1e-9
    assert s.mc_approach_rms_rad == pytest.approx(e0, abs=1e-9)
    assert s.approach_rms_rad == pytest.approx(e0, abs=1e-9)
    with pytest.raises(InputError):
        odometry_spread(moved, after, q, (-0.001, 0.0, 0.0))


def _turned_world(name: str, a: float) -> dict:
    data = toml_data(name)
    for t in data["targets"]:
        t["point"][:2] = rotate_xy(t["point"][:2], a)
        ax = t["approach"]
        for key in ("axis", "jaw", "about"):
            if key in ax:
                ax[key][:2] = rotate_xy(ax[key][:2], a)
    mb = data["scene"]["mobile_base"]
    mb["x"], mb["y"] = rotate_xy((mb["x"], mb["y"]), a)
    mb["yaw_deg"] += math.degrees(a)
    mb["region"] = rotate_polygon(mb["region"], a)
    mb["keep_outs"] = [rotate_polygon(K, a) for K in mb["keep_outs"]]
    tb = data["scene"].get("table")
    if tb and "region" in tb:
        tb["region"] = rotate_polygon(tb["region"], a)
    for o in data["scene"].get("obstacles", []):
        o["position"][:2] = rotate_xy(o["position"][:2], a)
        o.setdefault("rpy_deg", [0.0, 0.0, 0.0])[2] += math.degrees(a)
    return data


@pytest.mark.parametrize("angle_deg", [30.0, -75.0])
def test_turning_the_world_turns_the_base_pose(solved, angle_deg):
    name = FILES[0]
    problem, robot, _ = solved[name]
    # the search's own pose (verify=True then prefers the most reliable radial pose)
    r0 = place_base(problem, robot, verify=False)
    a = math.radians(angle_deg)
    r = place_base(problem_from(_turned_world(name, a)), verify=False)
    want = rotate_xy(r0.pose[:2], a)
    assert np.hypot(r.pose[0] - want[0], r.pose[1] - want[1]) < 1e-3
    assert abs(math.degrees(math.remainder(r.pose[2] - r0.pose[2] - a, 2 * math.pi))) < 0.1
    assert r.travel_m == pytest.approx(r0.travel_m, abs=1e-4)


def _walled_off():
    """The wall socket with a keep-out round it, wider than the arm's reach."""
    data = toml_data(FILES[1])
    x, y = 1.967, -0.50
    mb = data["scene"]["mobile_base"]
    mb["keep_outs"] = [
        [[x - 0.6, y - 0.6], [x + 0.05, y - 0.6], [x + 0.05, y + 0.6], [x - 0.6, y + 0.6]]
    ]
    mb["x"], mb["y"] = 0.5, 0.5
    return data


def test_no_base_pose_when_keep_outs_wall_the_target_off(solved):
    r = place_base(problem_from(_walled_off()), verify=False)
    assert r.status == "infeasible" and r.pose is None
    assert r.reason.startswith("no base pose works")


def test_a_small_change_of_the_target_moves_the_base_a_little(solved):
    name = FILES[1]
    _p, _robot, r0 = solved[name]
    data = toml_data(name)
    data["targets"][0]["point"][1] += 0.002
    r = place_base(problem_from(data), verify=False)
    assert np.hypot(r.pose[0] - r0.pose[0], r.pose[1] - r0.pose[1]) < 5e-3
    assert abs(math.degrees(r.pose[2] - r0.pose[2])) < 1.0


@pytest.mark.parametrize("index", range(3), ids=["valve", "wall_socket", "walled_off"])
def test_the_scan_bounds_hold_and_pruning_keeps_the_seeds(monkeypatch, index):
    """Every base pose at a yaw has an exact merit at most the yaw's bound (20,000 random
    base centres within 1.5 m of the targets, 24 yaws, to 1e-12), and the scan that stops
    at the bounds hands the SCP the seeds that solving every scan program gives (same
    choice and yaw, merit to 1e-7: the pairs solved together differ)."""
    from planner.placement import base as B
    from planner.placement import outer

    data = [toml_data(FILES[0]), toml_data(FILES[1]), _walled_off()][index]
    problem = problem_from(data)
    model = B.build_base_model(problem, robot_for(problem))
    rng = np.random.default_rng(index)
    P = np.array([m.options[0].point for m in model.targets if m.options])
    centres = rng.uniform(P.min(axis=0) - 1.5, P.max(axis=0) + 1.5, size=(20_000, 2))
    yaws = model.current[2] + np.linspace(-math.pi, math.pi, 24, endpoint=False)
    model._stats = outer.new_stats()
    search = B.BaseSearch(model)
    for combo in model.combos():
        ub = search.scan_bounds(combo, yaws)
        for yaw, bound in zip(yaws, ub, strict=True):
            assert B.base_merit(model, combo, centres, yaw)["merit"].max() <= bound + 1e-12
    pruned = outer.distinct_seeds(outer.scan(search))
    with monkeypatch.context() as m:
        m.setattr(search, "scan_bounds", lambda combo, yaws: np.full(len(yaws), np.inf))
        every = outer.distinct_seeds(outer.scan(search))
    assert [(c.combo, c.yaw) for c in pruned] == [(c.combo, c.yaw) for c in every]
    assert np.allclose([c.merit for c in pruned], [c.merit for c in every], atol=1e-7)


def _valve_with_odometry(**std):
    data = toml_data(FILES[0])
    data["scene"]["mobile_base"]["odometry_std"].update(std)
    return problem_from(data)


def test_a_pose_most_landings_miss_is_not_robust():
    """60 mm of odometry error sideways: the pose is exact (0.01 deg, 0.01 mm), but 46.3 %
    of 2000 landings (seed 0) succeed, below the 95 % threshold: not_robust, and the reason
    gives the rate and the threshold (the rate to 0.02)."""
    r = place_base(_valve_with_odometry(x_mm=60.0, y_mm=60.0))
    assert r.status == "not_robust" and r.feasible
    assert r.landing.success_rate == pytest.approx(0.463, abs=0.02)
    assert all(t.within_tolerance for t in r.targets)
    assert max(math.degrees(t.approach_error_rad) for t in r.targets) < 0.01
    assert r.reason.startswith("most landings miss: the plan works in ")
    assert f"{100 * r.landing.success_rate:.1f} % of landings" in r.reason
    assert "below the 95 % threshold" in r.reason


def test_a_pose_most_landings_reach_stays_optimal():
    """The shipped 10 mm: 99.9 % of landings succeed (>= 95 %), status optimal, no note."""
    r = place_base(_valve_with_odometry())
    assert r.landing.success_rate >= 0.95
    assert r.status == "optimal" and r.reason == ""


def test_two_sockets_side_by_side_get_the_wider_lateral_band():
    """A second socket 10 mm beside the first (and 50 mm lower): the usual lateral band
    said 'short by 0.7 mm' where an independent grid found thousands of exact base poses;
    the second search over a wider band finds one, confirmed by exact IK."""
    data = toml_data("fix_lekiwi_wall_socket.toml")
    del data["scene"]["mobile_base"]["odometry_std"]
    del data["targets"][0]["approach"]["jaw"]  # the roll free: the pose can be exact
    second = dict(data["targets"][0])
    second["name"] = "second"
    second["point"] = [1.967, -0.49, 0.25]
    data["targets"].append(second)
    result = place_base(problem_from(data))
    assert result.status == "optimal", result.reason
    assert len(result.targets) == 2
    assert all(t.within_tolerance for t in result.targets)
    for t in result.targets:
        assert math.degrees(t.approach_error_rad) == pytest.approx(0.0, abs=0.01)
