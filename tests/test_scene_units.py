"""Millimetres for metres in a scene: the error names the key that has them (a target in a
workpiece frame used to be blamed for its workpiece's position, and far or huge obstacles
were taken as they were)."""

from __future__ import annotations

import pytest
from placement_helpers import PROBLEMS, problem_from, toml_data

from planner.cli import main
from planner.errors import PlannerError
from planner.problem import resolve_targets, robot_for


def _resolve_error(data) -> str:
    problem = problem_from(data)
    with pytest.raises(PlannerError) as exc:
        resolve_targets(problem, robot_for(problem))
    return str(exc.value)


def test_workpiece_position_in_millimetres_is_named():
    data = toml_data("pick_cube_into_bin.toml")
    data["workpieces"]["bin"]["x"], data["workpieces"]["bin"]["y"] = 160.0, 170.0
    msg = _resolve_error(data)
    assert "workpieces.bin" in msg and "millimetres" in msg and "0.16 0.17" in msg
    assert "targets[" not in msg


def test_turntable_height_in_millimetres_is_named():
    data = toml_data("fix_turntable_mug_sideways.toml")
    data["scene"]["turntable"]["height"] = 12.0
    msg = _resolve_error(data)
    assert "scene.turntable.height" in msg and "0.012 in metres" in msg


@pytest.mark.parametrize(
    "key,value,word",
    [
        ("position", [0.0, 0.0, 30.0], "0 0 0.03 in metres"),
        ("size", [100.0, 60.0, 40.0], "0.1 0.06 0.04"),
    ],
)
def test_obstacle_in_millimetres_is_refused(key, value, word):
    data = toml_data("pick_cube_into_bin.toml")
    data["scene"]["obstacles"][0][key] = value
    data["scene"]["obstacles"][0].pop("radius", None)
    data["scene"]["obstacles"][0].pop("length", None)
    data["scene"]["obstacles"][0]["shape"] = "box"
    data["scene"]["obstacles"][0].setdefault("size", [0.1, 0.1, 0.1])
    with pytest.raises(PlannerError) as exc:
        problem_from(data)
    msg = str(exc.value)
    assert f"obstacles[0].{key}" in msg and "millimetres" in msg and word in msg


def test_workpiece_pose_option_in_millimetres_is_refused(capsys):
    argv = ["trajectory", str(PROBLEMS / "pick_cube_into_bin.toml")]
    assert main([*argv, "--workpiece-pose", "bin", "160", "170", "30"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "millimetres" in err[0] and "0.16 0.17" in err[0]
    assert main([*argv, "--workpiece-pose", "bin", "1_0", "0.1", "30"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "must be numbers" in err[0]
