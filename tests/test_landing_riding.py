"""The LeKiwi landing Monte Carlo and targets given in the robot's base frame.

Such a target rides along with the base: a landing error does not change how the arm
reaches it, but it moves it through the room, and at a landing it may lie inside the table
or an obstacle by the rule ``planner check`` uses (:func:`planner.verdict.inside_scene`).
The base placement keeps it as little as 1 mm out of the table at the pose it picks.

The reproducing problem is ``fix_lekiwi_valve.toml`` with a pad 0.25 m ahead of the arm's
base frame and 50 mm above it (139.4 mm above the floor, below the 250 mm table top), at
the pose ``planner base`` picks for it, (0.695, 0.629) m, -89.9 deg, where the pad stands
1 mm outside the table's edge (y = 0.35 m). With 10 mm, 10 mm, 2 deg of landing error
about 45 % of the landings put the pad back inside the table; before the fix the rate
said "works in 100 % of landings" (99.95 %: one landing in 2,000 missed by azimuth).

Tolerances: the pad's gap to the table edge at the pose 1.0 +- 0.5 mm; the share of
landings that put it inside the table within 0.03 of the probability computed here by
quadrature from the landing model (4,000 landings: 0.03 is about four standard errors);
the other figures that follow from it to 1e-12 (they are counts of the same landings);
the replayed joints on a target that rides along within 1e-6 m and 1e-6 rad; a run
without a target in the base frame identical to the one without the problem.
"""

from __future__ import annotations

import copy
import math
import re

import numpy as np
import pytest
from placement_helpers import PAD, problem_from, toml_data
from scipy.special import ndtr

from planner.approach import best_approach
from planner.placement.landing import LANDING_CAUSES, landing_success
from planner.problem import resolve_targets, robot_for
from planner.verdict import inside_scene

POSE = (0.6953940897, 0.6291645264, -1.5696790153)
"""Where ``planner base`` parks the base for the valve and the pad (the pad 1 mm out)."""
STD = (0.010, 0.010, math.radians(2.0))  # the file's odometry_std; it does not grow
TABLE = {"x": (0.55, 1.15), "y": (-0.35, 0.35), "top": 0.25}


def _problem(data=None, extra=(), name="valve_with_pad.toml"):
    data = copy.deepcopy(data if data is not None else toml_data("fix_lekiwi_valve.toml"))
    data["targets"] += [copy.deepcopy(t) for t in (PAD, *extra)]
    return problem_from(data, name)


def _at(problem, pose):
    """(robot at pose, its resolved targets, their exact-position joints)."""
    moved = robot_for(problem).with_base_pose(*pose)
    targets = resolve_targets(problem, moved)
    qs = [best_approach(moved, np.asarray(t.point), t.approach).q for t in targets]
    return moved, targets, qs


def _world(robot, t) -> np.ndarray:
    T = np.asarray(robot.T_world_base)
    return T[:3, :3] @ np.asarray(t.point) + T[:3, 3]


def _table_probability(robot, t, std) -> float:
    """The chance that a landing puts t's point inside the table's box region, from the
    landing model itself: the base centre off by normal dx, dy, the heading by dyaw
    (Gauss-Hermite over dyaw, the normal CDF over dx and dy)."""
    bx, by, yaw = robot.base_pose
    w = _world(robot, t)
    c, s = math.cos(yaw), math.sin(yaw)
    q = np.array([[c, s], [-s, c]]) @ (w[:2] - [bx, by])  # the point in the base body frame
    nodes, weights = np.polynomial.hermite_e.hermegauss(80)
    p = 0.0
    for z, wt in zip(nodes, weights, strict=True):
        a = yaw + std[2] * z
        ox = bx + math.cos(a) * q[0] - math.sin(a) * q[1]
        oy = by + math.sin(a) * q[0] + math.cos(a) * q[1]
        px = ndtr((TABLE["x"][1] - ox) / std[0]) - ndtr((TABLE["x"][0] - ox) / std[0])
        py = ndtr((TABLE["y"][1] - oy) / std[1]) - ndtr((TABLE["y"][0] - oy) / std[1])
        p += wt * px * py
    return float(p / math.sqrt(2 * math.pi))


@pytest.fixture(scope="module")
def repro():
    problem = _problem()
    moved, targets, qs = _at(problem, POSE)
    return problem, moved, targets, qs


def test_landings_that_put_the_pad_back_in_the_table_fail_by_scene(repro):
    problem, moved, targets, qs = repro
    pad = next(t for t in targets if t.name == "press_pad")
    # at the planned pose the pad is just clear of the table
    w = _world(moved, pad)
    assert w[1] - TABLE["y"][1] == pytest.approx(0.001, abs=5e-4)
    assert w[2] < TABLE["top"] - 0.1
    assert inside_scene(problem, moved, pad) is None
    s = landing_success(moved, targets, qs, STD, samples=4000, seed=0, problem=problem)
    expected = _table_probability(moved, pad, STD)
    assert 0.40 < expected < 0.50  # about half: the gap is a tenth of the landing error
    # before the fix: 0.0 (never checked), the rate 0.9995
    assert s.failures["scene"] == pytest.approx(expected, abs=0.03)
    assert set(s.failures) == set(LANDING_CAUSES)
    assert s.limiting == "scene"
    assert not s.reliable
    # every landing that fails, fails by one cause; here the scene or (rarely) the azimuth
    assert 1.0 - s.success_rate == pytest.approx(sum(s.failures.values()), abs=1e-12)
    assert s.failures["azimuth"] < 0.005
    assert s.failures["pitch"] == s.failures["reach"] == 0.0
    # the pad's own rate counts the same landings (the arm reaches it from every one)
    assert 1.0 - s.target_rates["press_pad"] == pytest.approx(expected, abs=0.03)
    assert s.target_rates["grasp_handwheel"] > 0.995
    m = re.fullmatch(r"works in ([\d.]+) % of landings", s.works_text())
    assert m is not None and float(m.group(1)) == pytest.approx(100 * s.success_rate, abs=0.0501)
    assert s.shortfall_text().endswith("below the 95 % threshold (most fail by scene)")
    tip = s.suggestions[0]
    assert tip.startswith("a pose that keeps target 'press_pad' farther from the table")
    share = float(re.search(r"([\d.]+) % of the landings put it inside", tip).group(1))
    assert share == pytest.approx(100 * (1 - s.target_rates["press_pad"]), abs=0.0501)
    assert tip.endswith(
        f"(the table, {1000 * (TABLE['top'] - _world(moved, pad)[2]):.0f} mm below its top)"
    )
    doc = s.to_dict()
    assert doc["failures"]["scene"] == pytest.approx(s.failures["scene"], abs=1e-4)
    assert doc["limiting"] == "scene"


def test_without_landing_error_the_pose_decides(repro):
    problem, moved, targets, qs = repro
    s = landing_success(moved, targets, qs, (0.0, 0.0, 0.0), samples=20, problem=problem)
    assert s.success_rate == 1.0 and s.failures["scene"] == 0.0 and s.limiting == "none"
    # 2 mm nearer the table (the base faces -y): the pad is 1 mm inside its edge
    x, y, yaw = POSE
    inside, t_in, q_in = _at(problem, (x, y - 0.002, yaw))
    s = landing_success(inside, t_in, q_in, (0.0, 0.0, 0.0), samples=20, problem=problem)
    assert s.success_rate == 0.0 and s.open_loop_success_rate == 0.0
    assert s.failures["scene"] == 1.0 and s.limiting == "scene"
    assert s.target_rates == {"grasp_handwheel": 1.0, "press_pad": 0.0}


def _busy_problem():
    """The pad among solids of every kind: the table, a turned crate and a tilted drum in
    the world, a block in a workpiece's frame, a tray in the base frame just above the pad
    (it rides along and never holds it)."""
    data = toml_data("fix_lekiwi_valve.toml")
    data["workpieces"] = {"jig": {"x": 0.0, "y": -0.5, "z": 0.0, "yaw_deg": 30.0}}
    data["scene"]["obstacles"] += [
        {
            "name": "crate",
            "shape": "box",
            "position": [0.30, -0.40, 0.10],
            "rpy_deg": [0.0, 0.0, 20.0],
            "size": [0.20, 0.12, 0.20],
        },
        {
            "name": "drum",
            "shape": "cylinder",
            "position": [0.0, 0.30, 0.14],
            "rpy_deg": [35.0, 20.0, 0.0],
            "radius": 0.06,
            "length": 0.30,
        },
        {
            "name": "block",
            "frame": "jig",
            "shape": "box",
            "position": [0.0, 0.0, 0.14],
            "size": [0.12, 0.08, 0.20],
        },
        {
            "name": "tray",
            "frame": "base",
            "shape": "box",
            "position": [0.25, 0.0, 0.12],
            "size": [0.06, 0.06, 0.04],
        },
    ]
    return _problem(data, name="busy_pad.toml")


def test_each_landing_is_judged_by_inside_scene():
    """Poses that put the pad in and around each solid, one landing each without error:
    the pad's rate is 1 exactly where inside_scene (with the robot moved there) finds it
    clear, and 0 where it names the solid."""
    problem = _busy_problem()
    base = robot_for(problem)
    pad0 = next(t for t in resolve_targets(problem, base) if t.name == "press_pad")
    T0 = np.asarray(base.T_world_base)
    bx, by, byaw = base.base_pose
    c, s = math.cos(byaw), math.sin(byaw)
    w0 = T0[:3, :3] @ pad0.point + T0[:3, 3]
    q = np.array([[c, s], [-s, c]]) @ (w0[:2] - [bx, by])  # the pad in the body frame
    jig = np.asarray(problem.T_world_workpiece("jig"))[:2, 3]
    centres = {
        "the table": (0.55, 0.0),  # its -x edge
        "obstacle 'crate'": (0.30, -0.40),
        "obstacle 'drum'": (0.0, 0.30),
        "obstacle 'block'": tuple(jig),
    }
    rng = np.random.default_rng(3)
    seen = {k: [0, 0] for k in centres}  # [inside, clear]
    for label, (cx, cy) in centres.items():
        for _ in range(10):
            yaw = rng.uniform(-math.pi, math.pi)
            w = np.array([cx, cy]) + rng.uniform(-0.08, 0.08, 2)
            R = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
            b = w - R @ q
            moved = base.with_base_pose(float(b[0]), float(b[1]), yaw)
            pad = next(t for t in resolve_targets(problem, moved) if t.name == "press_pad")
            assert np.allclose(_world(moved, pad)[:2], w, atol=1e-9)
            where = inside_scene(problem, moved, pad)
            st = landing_success(moved, [pad], [None], (0.0, 0.0, 0.0), samples=1, problem=problem)
            assert st.target_rates["press_pad"] == (0.0 if where else 1.0), (label, w, where)
            assert st.failures["scene"] == (1.0 if where else 0.0)
            if where:
                assert where.startswith(label), (label, where)
                assert label in st.suggestions[0]
            seen[label][where is None] += 1
    assert all(inside and clear for inside, clear in seen.values()), seen


def test_a_table_without_a_region_holds_the_pad_at_every_landing(repro):
    data = toml_data("fix_lekiwi_valve.toml")
    del data["scene"]["table"]["region"]
    problem = _problem(data, name="endless_table.toml")
    moved, targets, qs = _at(problem, POSE)
    s = landing_success(moved, targets, qs, STD, samples=50, problem=problem)
    assert s.success_rate == 0.0 and s.failures["scene"] == 1.0 and s.limiting == "scene"
    assert "farther from the table" in s.suggestions[0]


def test_a_target_that_rides_along_is_reached_and_replayed_from_every_landing():
    """A target in the base frame with a tilted, radial approach (1 deg tolerance): the
    arm reaches it from every landing as planned, and the planned joints replayed blind
    still hit it, since it moves with the arm. Before the fix it was taken as fixed in
    the world: the 2 deg yaw error turned its approach off (23.5 % of the landings failed,
    most by azimuth) and the blind replay missed it by the landing's displacement (it hit in
    0.5 % of them)."""
    nudge = {
        "name": "nudge",
        "frame": "base",
        "point": [0.22, 0.0, 0.05],
        "approach": {"kind": "axis_free_roll", "axis": [1.0, 0.0, -1.0]},
        "tolerance_deg": 1.0,
        "tolerance_mm": 2.0,
    }
    data = toml_data("fix_lekiwi_valve.toml")
    data["targets"] = [nudge]
    problem = problem_from(data, "nudge.toml")
    moved, targets, qs = _at(problem, POSE)
    s = landing_success(moved, targets, qs, STD, samples=2000, seed=0)
    assert s.success_rate == 1.0
    assert s.target_rates == {"nudge": 1.0}
    assert s.approach_p95_rad < 1e-6
    assert s.open_loop_success_rate == 1.0
    assert s.open_loop_position_p95_m < 1e-6 and s.open_loop_approach_p95_rad < 1e-6
    assert "scene" not in s.failures  # not checked without the problem


def test_without_a_target_in_the_base_frame_nothing_changes():
    problem = problem_from(toml_data("fix_lekiwi_valve.toml"), "fix_lekiwi_valve.toml")
    moved, targets, qs = _at(problem, POSE)
    plain = landing_success(moved, targets, qs, STD, samples=500, seed=1)
    given = landing_success(moved, targets, qs, STD, samples=500, seed=1, problem=problem)
    assert set(given.failures) == {"azimuth", "pitch", "reach", "footprint"}
    a, b = plain.to_dict(), given.to_dict()
    assert a == b


def test_the_odometry_spread_of_a_target_that_rides_along_is_zero(repro):
    """The spread ``planner base`` prints is the worst target's: a target in the base frame
    moves with the arm, so its spread is zero and the handwheel's is the figure (before,
    the pad was taken as fixed in the world: 17 mm of spread of its own)."""
    from planner.placement.odometry import odometry_spread

    problem, moved, targets, qs = repro
    both = odometry_spread(moved, targets, qs, STD, samples=2000, seed=0)
    wheel = [i for i, t in enumerate(targets) if t.frame != "base"]
    alone = odometry_spread(
        moved, [targets[i] for i in wheel], [qs[i] for i in wheel], STD, samples=2000, seed=0
    )
    assert both.mc_position_rms_m == pytest.approx(alone.mc_position_rms_m, rel=1e-12)
    assert both.position_rms_m == pytest.approx(alone.position_rms_m, rel=1e-12)
    pad = [i for i, t in enumerate(targets) if t.frame == "base"]
    only = odometry_spread(
        moved, [targets[i] for i in pad], [qs[i] for i in pad], STD, samples=2000, seed=0
    )
    assert only.mc_position_rms_m == 0.0 and only.mc_approach_rms_rad == 0.0
