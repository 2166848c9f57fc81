"""Library calls a script writer gets wrong, and the answers that were silently wrong.

Each case was an answer given without a word: a NaN tool axis "0 deg from the set", 90
LeRobot degrees read as radians by forward kinematics, azimuth offsets and a map's pitch
in radians read as degrees, a LeKiwi base position in millimetres blamed on its region,
10^7 points handed to the exact analysis (5.3 GB after 17 minutes), and a LeKiwi target
under a table top that ``planner check`` calls impossible while ``planner base`` and the
trajectory reached it.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from placement_helpers import problem_from, toml_data

from planner import ApproachSet, fk, load_robot
from planner.approach.exact import MAX_QUERIES, exact_rows
from planner.errors import InputError, ProblemFileError
from planner.maps import parse_approach
from planner.maps.sweep import azimuth_sweep
from planner.model import UnitsWarning


@pytest.fixture(scope="module")
def so101():
    return load_robot("so101")


@pytest.mark.parametrize("axis", [[np.nan, 0, 1], [0, 0, 0], [np.inf, 0, 0]])
@pytest.mark.parametrize("kind", ["single", "cone"])
def test_a_tool_axis_that_is_no_direction_is_refused(axis, kind):
    down = np.array([0.0, 0.0, -1.0])
    s = ApproachSet.single(down) if kind == "single" else ApproachSet.within_cone(down, 20.0)
    with pytest.raises(InputError, match="finite and non-zero"):
        s.error(np.array(axis, dtype=float))
    assert s.error(np.array([0.0, 0.0, 2.0])) == pytest.approx(
        np.pi - (0.0 if kind == "single" else np.radians(20))
    )


def test_forward_kinematics_refuses_nan_and_warns_of_degrees(so101):
    with pytest.raises(InputError, match="finite"):
        fk(so101.chain, np.array([np.nan, 0, 0, 0, 0]))
    with pytest.warns(UnitsWarning, match="degrees"):
        fk(so101.chain, np.array([90.0, 45.0, -30.0, 10.0, 0.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        T = fk(so101.chain, np.zeros(5))  # radians: no warning
    assert T.shape == (4, 4)


def test_the_exact_analysis_has_a_size_bound(so101):
    P = np.zeros((MAX_QUERIES + 1, 3))
    with pytest.raises(InputError, match="at most 250,000"):
        exact_rows(so101, P, ApproachSet.single([0.0, 0.0, -1.0]))


def test_radian_offsets_and_pitches_are_said(so101):
    with pytest.warns(UnitsWarning, match="look like radians"):
        rows = azimuth_sweep(so101, [0.3388, 0.0, 0.15], [0.0, 0.7854, 1.5708])
    assert [r.offset_deg for r in rows] == [0.0, 0.7854, 1.5708]  # read as degrees still
    with pytest.warns(UnitsWarning, match="looks like radians"):
        assert parse_approach("pitch:1.5708") == ("pitch:1.5708", 1.5708)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        azimuth_sweep(so101, [0.3388, 0.0, 0.15], [0.0, 45.0, 90.0])
        parse_approach("pitch:45")


def test_a_lekiwi_base_position_in_millimetres_is_said():
    data = toml_data("fix_lekiwi_valve.toml")
    base = data["scene"]["mobile_base"]
    base["x"], base["y"] = 1000 * base["x"], 1000 * base["y"]
    with pytest.raises(ProblemFileError, match="millimetres"):
        problem_from(data)


def test_a_lekiwi_target_inside_the_table_is_impossible_everywhere():
    """A table top at 0.9 m over the valve: check calls the target inside the table, and
    the base placement and the trajectory agree (they had 'works' and 'replay ok')."""
    from planner.placement import place_base
    from planner.trajectory import UnreachablePoseError, request_from_problem
    from planner.verdict import check_problem

    data = toml_data("fix_lekiwi_valve.toml")
    data["scene"]["table"]["height"] = 0.9
    problem = problem_from(data)
    rows = check_problem(problem, fix=False)
    assert all(r.verdict.verdict == "impossible" for r in rows)
    r = place_base(problem, verify=False)
    assert r.status == "infeasible"
    assert "inside the table" in r.reason
    with pytest.raises(UnreachablePoseError, match="inside the table"):
        request_from_problem(problem)


def test_workpiece_poses_and_transforms_are_checked():
    from planner.problem import load_problem, resolve_targets, robot_for

    problem = load_problem("problems/pick_cube_into_bin.toml")
    robot = robot_for(problem)
    with pytest.raises(InputError, match="millimetres"):
        resolve_targets(problem, robot, workpiece_poses={"bin": (160.0, 170.0, 0.5)})
    with pytest.raises(InputError, match="finite"):
        resolve_targets(problem, robot, workpiece_poses={"bin": (np.nan, 0.17, 0.5)})
    with pytest.raises(InputError, match=r"\(x \[m\], y \[m\], yaw \[rad\]\)"):
        resolve_targets(problem, robot, workpiece_poses={"bin": (0.1, 0.17)})
    with pytest.raises(InputError, match="both a pose and a transform"):
        resolve_targets(
            problem,
            robot,
            workpiece_poses={"bin": (0.1, 0.17, 0.5)},
            workpiece_transforms={"bin": np.eye(4)},
        )
    shear = np.eye(4)
    shear[0, 1] = 1.0
    with pytest.raises(InputError, match="not a rigid transform"):
        resolve_targets(problem, robot, workpiece_transforms={"bin": shear})
    with pytest.raises(InputError, match=r"\(4, 4\)"):
        resolve_targets(problem, robot, workpiece_transforms={"bin": np.eye(3)})
    with pytest.warns(UnitsWarning, match="degrees"):
        resolve_targets(problem, robot, workpiece_poses={"bin": (0.1, 0.17, 30.0)})
    turned = resolve_targets(problem, robot, workpiece_poses={"bin": (0.1, 0.17, 0.5)})
    assert len(turned) == len(problem.targets)


def test_wrong_arguments_get_one_line_errors(so101):
    from planner import analyse_geometry, best_approach, parse_problem, solve_ik_batch

    down = ApproachSet.single([0.0, 0.0, -1.0])
    for call, words in [
        (lambda: analyse_geometry(so101, samples=0), "samples"),
        (lambda: analyse_geometry(so101, samples=10**7), "at most"),
        (lambda: analyse_geometry(so101, samples=100, seed="x"), "seed"),
        (lambda: parse_problem(None), "mapping"),
        (lambda: parse_problem("robot = 'so101'"), "tomllib.loads"),
        (lambda: parse_problem({"robot": "so101"}, base_dir=5), "base_dir"),
        (lambda: solve_ik_batch(so101, [[0.3, 0, 0.1], [0.25, 0.05]], down), r"\(N, 3\)"),
        (
            lambda: best_approach(so101, np.array([0.3, 0, 0.1]), np.array([0, 0, -1.0])),
            "ApproachSet",
        ),
    ]:
        with pytest.raises(InputError, match=words):
            call()


def test_numpy_values_in_a_problem_read_as_python_ones():
    """np.bool_(True) was a tolerance of 1 mm where True is refused; an array point was
    refused where a list is read."""
    from planner import parse_problem

    data = toml_data("pick_cube_into_bin.toml")
    data["targets"][0]["tolerance_mm"] = np.bool_(True)
    with pytest.raises(ProblemFileError, match="expected a number"):
        parse_problem(data)
    data = toml_data("pick_cube_into_bin.toml")
    data["targets"][0]["point"] = np.array([0.23, -0.05, 0.015])
    data["targets"][0]["tolerance_mm"] = np.float32(4.0)
    p = parse_problem(data)
    assert p.targets[0].point == pytest.approx((0.23, -0.05, 0.015), abs=1e-15)
    assert p.targets[0].tolerance_mm == pytest.approx(4.0, abs=1e-12)


def test_targets_are_resolved_for_the_problems_own_robot():
    """An SO-101 file resolved against the LeKiwi (its base elsewhere) or the Koch gave
    targets without a word."""
    from planner.problem import load_problem, resolve_targets

    problem = load_problem("problems/pick_cube_into_bin.toml")
    for other in ("lekiwi", "koch"):
        with pytest.raises(
            InputError, match=f"is for the so101, but the robot given is the {other}"
        ):
            resolve_targets(problem, load_robot(other))
    assert len(resolve_targets(problem, load_robot("so101"))) == len(problem.targets)
