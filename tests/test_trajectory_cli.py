"""planner trajectory and planner view, driven by problem files."""

from __future__ import annotations

import json
import textwrap

import mujoco
import numpy as np
import pytest

from planner.cli import main
from planner.problem import load_problem
from planner.trajectory import build_scene, request_from_problem, scene_from_problem

PICK = """\
robot = "so101"

[scene.table]
height = 0.0

[[scene.obstacles]]
name = "bin"
shape = "box"
position = [0.18, 0.16, 0.03]
size = [0.08, 0.08, 0.06]

[[targets]]
name = "peg"
point = [0.25, 0.0, 0.05]
approach = { kind = "vertical_any_yaw" }
tolerance_deg = 1.0
tolerance_mm = 1.0

[[targets]]
name = "push"
point = [0.30, 0.0, 0.15]
approach = { kind = "axis_free_roll", axis = [1, 0, 0] }
tolerance_deg = 1.0
tolerance_mm = 1.0
"""

BLOCKED = PICK.replace(
    """[[targets]]
name = "peg\"""",
    """[[scene.obstacles]]
name = "wall"
shape = "box"
position = [-0.05, 0.0, 0.2]
size = [0.04, 0.4, 0.3]

[[targets]]
name = "peg\"""",
)


@pytest.fixture
def pick(tmp_path):
    path = tmp_path / "pick.toml"
    path.write_text(PICK)
    return path


def test_trajectory_json(pick, tmp_path, capsys):
    out = tmp_path / "approach.csv"
    code = main(["trajectory", str(pick), "--pre-grasp-mm", "25", "--out", str(out), "--json"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    v = doc["validation"]
    assert doc["target"] == "peg" and v["status"] == "ok"
    assert v["approach_max_lateral_deviation_mm"] <= 1.0
    assert v["approach_near_max_axis_deviation_deg"] <= 1.0
    assert v["min_clearance_mm"] >= 5.0 and v["max_speed_ratio"] <= 1.0
    assert list(doc["goal_q_deg"]) == [
        "shoulder_pan",
        "shoulder_lift",
        "elbow_flex",
        "wrist_flex",
        "wrist_roll",
    ]
    assert doc["out"] == str(out)
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    np.testing.assert_allclose(np.diff(rows[:, 0]), 1 / 30, atol=1e-12)


def test_trajectory_table_outputs_and_force(pick, tmp_path, capsys):
    out, png = tmp_path / "a.json", tmp_path / "a.png"
    args = ["trajectory", str(pick), "--target", "push", "--retreat-mm", "30"]
    assert main([*args, "--out", str(out), "--plot", str(png), "--fps", "20"]) == 0
    text = capsys.readouterr().out
    assert "replay ok" in text and "largest distance from the approach line" in text
    doc = json.loads(out.read_text())
    assert doc["fps"] == 20 and doc["target"] == "push"
    assert doc["validation"]["status"] == "ok"
    assert png.read_bytes()[:4] == b"\x89PNG"
    # Existing outputs: refused without --force, before any planning.
    assert main([*args, "--out", str(out)]) == 2
    assert "exists; pass --force" in capsys.readouterr().err
    assert main([*args, "--plot", str(png)]) == 2
    assert main([*args, "--out", str(out), "--plot", str(png), "--force"]) == 0


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--fps", "0"], "--fps must be from 1 to 1000"),
        (["--fps", "-5"], "--fps must be from 1 to 1000"),
        (["--fps", "1e-300"], "--fps must be from 1 to 1000"),
        (["--pre-grasp-mm", "0"], "--pre-grasp-mm must be > 0"),
        (["--pre-grasp-mm", "-3"], "--pre-grasp-mm must be > 0"),
        (["--out", "/nonexistent-folder/a.csv"], "does not exist"),
        (["--out", "a.txt"], "unknown file type '.txt'"),
        (["--target", "nope"], "no target 'nope'; targets are: peg, push"),
        (["--start", "0", "0", "0", "120", "0"], "start configuration: wrist_flex = 120.00 deg"),
        (["--pre-grasp-mm", "100"], "pre-grasp point .* out of reach"),
    ],
)
def test_bad_input_is_one_line_exit_2(pick, capsys, extra, message):
    import re

    assert main(["trajectory", str(pick), *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith("planner trajectory: error: ") and err.count("\n") == 1
    assert re.search(message, err), err


def test_blocked_approach_names_the_obstacle(tmp_path, capsys):
    path = tmp_path / "blocked.toml"
    path.write_text(BLOCKED)
    assert main(["trajectory", str(path), "--target", "push", "--pre-grasp-mm", "50"]) == 2
    err = capsys.readouterr().err
    assert "'wall' blocks the straight approach line" in err


def test_missing_problem_file(tmp_path, capsys):
    assert main(["trajectory", str(tmp_path / "none.toml")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_scene_mapping_for_a_mobile_base(tmp_path, capsys):
    text = textwrap.dedent(
        """\
        robot = "lekiwi"

        [workpieces.box]
        x = 0.4
        y = 0.1
        yaw_deg = 30
        z = 0.1

        [scene.table]
        height = 0.1
        region = [[0.3, -0.4], [1.0, -0.4], [1.0, 0.6], [0.3, 0.6]]

        [scene.mobile_base]
        x = 0.1
        y = 0.05
        yaw_deg = 20

        [[scene.obstacles]]
        name = "lid"
        shape = "box"
        frame = "box"
        position = [0.0, 0.0, 0.02]
        size = [0.04, 0.06, 0.04]

        [[scene.obstacles]]
        name = "lamp"
        shape = "cylinder"
        position = [0.7, 0.4, 0.6]
        radius = 0.03
        length = 0.3

        [[targets]]
        name = "grip"
        frame = "box"
        point = [0.0, 0.0, 0.03]
        approach = { kind = "vertical_any_yaw" }
        tolerance_deg = 2.0
        tolerance_mm = 2.0
        """
    )
    path = tmp_path / "kiwi.toml"
    path.write_text(text)
    problem = load_problem(path)
    request = request_from_problem(problem)
    scene = scene_from_problem(problem, request.robot, "box")
    roles = {o.name: o.role for o in scene.obstacles}
    assert roles == {"table": "obstacle", "lid": "workpiece", "lamp": "obstacle"}
    sm = build_scene(request.robot, scene)
    data = mujoco.MjData(sm.model)
    mujoco.mj_kinematics(sm.model, data)
    # The table top is at the world height 0.1 m over the region, whatever the base pose.
    g = sm.object_geoms["table"]
    assert data.geom_xpos[g][2] + sm.model.geom_size[g][2] == pytest.approx(0.1, abs=1e-12)
    np.testing.assert_allclose(data.geom_xpos[g][:2], [0.65, 0.1], atol=1e-12)
    # The lamp is where the file puts it in the world.
    np.testing.assert_allclose(data.geom_xpos[sm.object_geoms["lamp"]], [0.7, 0.4, 0.6], atol=1e-12)
    # The lid sits on the workpiece frame, turned with it.
    lid = data.geom_xpos[sm.object_geoms["lid"]]
    np.testing.assert_allclose(lid, [0.4, 0.1, 0.12], atol=1e-12)
    R = data.geom_xmat[sm.object_geoms["lid"]].reshape(3, 3)
    assert np.degrees(np.arctan2(R[1, 0], R[0, 0])) == pytest.approx(30.0)
    # The target resolves into the base frame at the workpiece's point.
    T = request.robot.T_world_base
    p_world = T[:3, :3] @ request.task.position + T[:3, 3]
    np.testing.assert_allclose(p_world, [0.4, 0.1, 0.13], atol=1e-9)
    # And the whole thing plans and replays clean; the jaws may touch the lid.
    assert main(["trajectory", str(path), "--json"]) == 0


def test_view_help_and_headless(pick, capsys, monkeypatch):
    with pytest.raises(SystemExit) as info:
        main(["view", "--help"])
    assert info.value.code == 0
    assert "interactive viewer" in capsys.readouterr().out
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    assert main(["view", str(pick)]) == 2
    err = capsys.readouterr().err
    assert "needs a display" in err and err.count("\n") == 1
    # the suggestion is a command that exists, and it runs as printed
    suggested = err.split("for a picture instead: ", 1)[1].split()
    assert suggested[:3] == ["planner", "trajectory", str(pick)] and suggested[3] == "--plot"


def test_trajectory_help(capsys):
    with pytest.raises(SystemExit) as info:
        main(["trajectory", "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    for option in ("--out", "--fps", "--plot", "--json", "--force", "--pre-grasp-mm"):
        assert option in out


def test_fix_poses_from_the_command_line(capsys):
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "problems" / "fix_placement_usb_side_socket.toml"
    assert main(["trajectory", str(path), "--json"]) == 1  # the tangential static optimum
    doc = json.loads(capsys.readouterr().out)
    assert doc["validation"]["status"] == "outside_tolerance"
    fixed = ["trajectory", str(path), "--workpiece-pose", "hub", "0.40", "0", "90", "--json"]
    assert main(fixed) == 0
    assert json.loads(capsys.readouterr().out)["validation"]["status"] == "ok"
    assert main(["trajectory", str(path), "--workpiece-pose", "cup", "0", "0", "0"]) == 2
    assert "has no workpiece 'cup'; workpieces are: hub" in capsys.readouterr().err
    assert main(["trajectory", str(path), "--workpiece-pose", "hub", "a", "0", "0"]) == 2
    assert "X Y YAW_DEG must be numbers" in capsys.readouterr().err
    assert main(["trajectory", str(path), "--base-pose", "0", "0", "0"]) == 2
    assert "no mobile base" in capsys.readouterr().err
    twice = ["--workpiece-pose", "hub", "0.40", "0", "90", "--workpiece-pose", "hub", "0.1", "0.1"]
    assert main(["trajectory", str(path), *twice, "0"]) == 2
    assert "--workpiece-pose hub is given twice" in capsys.readouterr().err


def test_plot_and_drive_plot_must_differ(tmp_path, capsys):
    """One picture silently overwrote the other (with --force), or the run failed after
    all its work (without)."""
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "problems" / "fix_lekiwi_valve.toml"
    png = str(tmp_path / "same.png")
    argv = ["trajectory", str(path), "--fix", "--plot", png, "--drive-plot", png, "--force"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "both name" in err[0], err
    assert not (tmp_path / "same.png").exists()


def test_fix_flag(capsys):
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "problems"
    tt, none = root / "fix_turntable_mug_sideways.toml", root / "valve_tangential.toml"
    assert main(["trajectory", str(tt), "--fix", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["validation"]["status"] == "ok"
    fix = doc["fix"]
    assert fix["text"].startswith("turn the turntable to 90.0 deg")
    assert fix["kind"] == "turntable" and fix["feasible"] and fix["pose"] is None
    assert fix["angle_deg"] == pytest.approx(90.0, abs=0.05)
    # the handle requires a jaw line: what the roll leaves of it is within the 8 deg
    res = fix["residuals"]
    assert res["all_within_tolerance"] and res["approach_error_deg"] < 3.0
    assert res["jaw_error_deg"] is not None and res["jaw_error_deg"] < 3.0
    v = doc["validation"]
    assert v["final_jaw_error_deg"] is not None and v["final_jaw_error_deg"] < 3.0
    assert main(["trajectory", str(none), "--fix"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "the file allows no fix" in err
    assert main(["trajectory", str(tt), "--fix", "--workpiece-pose", "mug", "0", "0", "0"]) == 2
    assert "leave out --workpiece-pose" in capsys.readouterr().err


def test_a_hand_over_fix_points_at_the_command_that_plans_both_arms(capsys):
    file = "problems/handover_usb_side_socket.toml"
    assert main(["trajectory", file, "--fix"]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"planner trajectory: error: {file}: the fix is a hand-over by the helper arm, "
        f"which moves both arms; plan both with 'planner handover {file} --trajectory OUT'\n"
    )


def test_approach_duration_bound_names_the_option(capsys):
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "problems" / "pick_cube_into_bin.toml"
    assert main(["trajectory", str(path), "--approach-s", "61"]) == 2
    err = capsys.readouterr().err
    assert "--approach-s must be at most 60" in err and "planner setting" not in err


_LID_IN_BIN = textwrap.dedent(
    """\
    robot = "so101"

    [workpieces.bin]
    x = 0.16
    y = 0.17
    yaw_deg = 30.0

    [[targets]]
    name = "release_over_bin"
    frame = "bin"
    point = [0.0, 0.0, 0.09]
    approach = {{ kind = "cone", axis = [0.0, 0.0, -1.0], half_angle_deg = 20.0 }}
    tolerance_deg = 5.0
    tolerance_mm = 10.0

    [scene.table]
    height = 0.0
    region = [[-0.10, -0.45], [0.60, -0.45], [0.60, 0.45], [-0.10, 0.45]]

    [[scene.obstacles]]
    name = "bin"
    frame = "bin"
    shape = "box"
    position = [0.0, 0.0, 0.03]
    size = [0.12, 0.09, 0.06]

    [[scene.obstacles]]
    name = "lid"
    frame = "{frame}"
    shape = "box"
    position = {position}
    rpy_deg = [0.0, 0.0, {yaw}]
    size = [0.12, 0.09, 0.01]
    """
)


def test_a_lid_over_the_target_in_either_frame(tmp_path, capsys):
    """The audit's lid over the bin, with the release point inside it. Given in the world
    it is an obstacle at the goal: refused. Given in the bin's own frame it is a part of
    the workpiece, which the gripper may touch only on the straight approach, the dwell
    and the retreat: the transfer keeps the clearance from it (it used to be exempt for the
    whole motion and reported at the 50 mm cap), and the lid's figure is that true
    closest approach, measured here independently."""
    world = tmp_path / "lid_world.toml"
    world.write_text(_LID_IN_BIN.format(frame="world", position="[0.16, 0.17, 0.09]", yaw=30.0))
    assert main(["trajectory", str(world), "--target", "release_over_bin"]) == 2
    assert "goal: 'lid' is in the way" in capsys.readouterr().err

    own = tmp_path / "lid_bin.toml"
    own.write_text(_LID_IN_BIN.format(frame="bin", position="[0.0, 0.0, 0.09]", yaw=0.0))
    assert main(["trajectory", str(own), "--target", "release_over_bin", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    lid = next(c for c in out["validation"]["clearances"] if c["object"] == "lid")
    assert lid["workpiece"] and 5.0 <= lid["clearance_mm"] < out["validation"]["clearance_cap_mm"]

    from planner.trajectory import plan_trajectory

    request = request_from_problem(load_problem(own), "release_over_bin")
    sm = build_scene(request.robot, request.scene)
    traj = plan_trajectory(sm, request.task, q_goal=request.q_goal)
    g = sm.object_geoms["lid"]
    data = mujoco.MjData(sm.model)
    fromto = np.empty(6)
    q = np.asarray(traj.q)
    stop = traj.phase("transfer").stop
    best = np.inf
    for k in range(len(q)):  # the samples: the replay's figure is at most this
        data.qpos[:] = q[k]
        mujoco.mj_kinematics(sm.model, data)
        pairs = [p for p in sm.scene_pairs if p[1] == g]
        pairs += [p for p in sm.contact_pairs if p[1] == g] if k <= stop else []
        for a, b in pairs:
            best = min(best, mujoco.mj_geomDistance(sm.model, data, a, b, 1.0, fromto))
    assert lid["clearance_mm"] <= 1000 * best + 1e-6
    assert lid["clearance_mm"] >= 1000 * best - 2.0  # the points between samples
