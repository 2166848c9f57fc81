"""planner check on the shipped task library: the verdicts come out of the planner."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest

from planner.cli import main
from planner.verdict import check_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"

# The expected verdict of every library task, from the geometry: top-down and radial
# approaches work; fixed sideways and tangential ones are impossible from a fixed base.
EXPECTED = {
    "bottle_cap_upright.toml": {"grasp_cap": "works"},
    "door_handle_facing_arm.toml": {"grasp_knob": "works"},
    "fold_cloth.toml": {"pinch_left_edge": "works", "lay_on_right_edge": "works"},
    "marker_in_cup.toml": {"grasp_marker": "works", "marker_into_cup": "works"},
    "mug_handle_sideways.toml": {"grasp_handle": "impossible"},
    "mug_handle_toward_base.toml": {"grasp_handle": "works"},
    "pick_cube_into_bin.toml": {"grasp_cube": "works", "release_over_bin": "works"},
    "stack_blocks.toml": {"grasp_block_a": "works", "place_on_block_b": "works"},
    "usb_socket_facing_arm.toml": {"plug_in": "works"},
    "usb_socket_side_wall.toml": {"plug_in": "impossible"},
    "valve_tangential.toml": {"grasp_handwheel": "impossible"},
    "wipe_radial_wall.toml": {
        "wipe_near": "impossible",
        "wipe_middle": "impossible",
        "wipe_far": "impossible",
    },
}


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_library_verdicts(name):
    rows = check_problem(PROBLEMS / name)
    got = {r.target: r.verdict.verdict for r in rows}
    assert got == EXPECTED[name]
    for r in rows:
        v = r.verdict
        if v.verdict == "impossible":
            # the error is at least the task's tolerance, and so is the certified bound
            assert v.approach_error_deg >= r.tolerance_deg
            assert math.degrees(v.lower_bound_rad) >= r.tolerance_deg
            assert v.reason in ("azimuth", "pitch", "reach", "joint_limits")
        if v.verdict == "works":
            assert v.approach_error_deg <= r.tolerance_deg + 1e-9
            assert 1000 * v.position_error_m <= r.tolerance_mm + 1e-6


def test_every_shipped_file_checks(capsys):
    files = sorted(str(p) for p in PROBLEMS.glob("*.toml"))
    assert len(files) >= 12
    assert main(["check", *files, "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["results"]
    keys = {
        "file",
        "target",
        "verdict",
        "approach_error_deg",
        "position_error_mm",
        "lower_bound_deg",
        "reason",
    }
    assert all(keys <= set(r) for r in rows)
    assert {r["file"] for r in rows} == set(files)
    assert all(r["verdict"] in ("works", "marginal", "impossible") for r in rows)


def test_marginal_between_tolerance_and_ten_degrees(so101):
    from planner.approach import ApproachSet
    from planner.verdict import judge_target

    o = math.radians(9.0)  # 9 deg off radial: about 7 deg remain after the slack
    v = judge_target(
        so101, [0.3388, 0, 0.15], ApproachSet.single([math.cos(o), math.sin(o), 0]), 5, 2
    )
    assert v.verdict == "marginal"
    assert 5.0 < v.approach_error_deg <= 10.0
    assert v.reason == "azimuth"


def test_check_bad_file_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("robot = 'so101'\n[[targets]]\nname = 'x'\npoint = [0.3, 0, 0.1]\n")
    assert main(["check", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.toml" in err[0]
    assert main(["check", str(tmp_path / "missing.toml")]) == 2


@pytest.mark.parametrize(
    "where",
    [
        "below the table",
        "inside a world obstacle",
        "inside a base-frame cylinder",
        "inside a box in another workpiece's frame",
    ],
)
def test_a_point_inside_the_scene_is_impossible(where):
    """A target the arm reaches, but whose point is under the table top or inside an
    obstacle of the world or base frame, or of another workpiece's frame (more than its
    position tolerance deep), is impossible whatever the arm does; obstacles in the
    target's own workpiece's frame are its parts, which the gripper may enter (the bin
    around the release point stays as it was)."""
    from placement_helpers import problem_from, toml_data

    from planner.problem import resolve_targets, robot_for

    data = toml_data("pick_cube_into_bin.toml")
    cube = data["targets"][0]
    if where == "below the table":
        cube["point"] = [cube["point"][0], cube["point"][1], -0.05]
    elif where == "inside a world obstacle":
        data["scene"]["obstacles"].append(
            {"name": "blocker", "shape": "box", "position": cube["point"], "size": [0.05] * 3}
        )
    elif where == "inside a box in another workpiece's frame":
        # the same box as the world obstacle's, written in the bin's frame: it was skipped
        problem = problem_from(data)
        robot = robot_for(problem)
        T_world_bin = problem.T_world_workpiece("bin")
        grasp = next(t for t in resolve_targets(problem, robot) if t.name == "grasp_cube")
        world = robot.T_world_base[:3, :3] @ grasp.point + robot.T_world_base[:3, 3]
        local = T_world_bin[:3, :3].T @ (world - T_world_bin[:3, 3])
        data["scene"]["obstacles"].append(
            {
                "name": "block",
                "frame": "bin",
                "shape": "box",
                "position": local.tolist(),
                "size": [0.05] * 3,
            }
        )
    else:
        data["scene"]["obstacles"].append(
            {
                "name": "post",
                "frame": "base",
                "shape": "cylinder",
                "position": [0.23, -0.05, 0.0],
                "radius": 0.03,
                "length": 0.2,
            }
        )
    rows = check_problem(problem_from(data), fix=False)
    by = {r.target: r.verdict for r in rows}
    assert by["grasp_cube"].verdict == "impossible" and by["grasp_cube"].reason == "inside"
    assert by["release_over_bin"].verdict == "works"


def test_files_that_share_a_name_are_told_apart_in_the_text(tmp_path, capsys, monkeypatch):
    """Two task files named alike in two folders read as one in the table (its stem);
    where stems collide the text names each file by its path."""
    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        shutil.copy(PROBLEMS / "pick_cube_into_bin.toml", tmp_path / folder)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("COLUMNS", "200")
    assert main(["check", "a/pick_cube_into_bin.toml", "b/pick_cube_into_bin.toml"]) == 0
    out = capsys.readouterr().out
    assert out.count("a/pick_cube_into_bin.toml ") == 2  # its two targets
    assert out.count("b/pick_cube_into_bin.toml ") == 2
    monkeypatch.chdir(PROBLEMS.parent)
    assert main(["check", "problems/pick_cube_into_bin.toml"]) == 0
    out = capsys.readouterr().out
    assert "pick_cube_into_bin " in out and "problems/" not in out
