"""Hand-over problem files: every key validated with one-line errors (exit status 2), the
command's output, and its JSON."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from planner.cli import main
from planner.errors import ProblemFileError
from planner.handover import DEFAULT_STARTS, handover_setup, plan_handover
from planner.problem import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
USB = PROBLEMS / "handover_usb_side_socket.toml"
TEXT = USB.read_text()


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "x.toml"
    p.write_text(text)
    return p


def _one_line_error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    return err


BAD = [
    (
        TEXT.replace("jaw = [1.0, 0.0, 0.0]                 # closing", "jaw = [1.0, 0.5, 0.0]  #"),
        "workpieces.hub.held_by_helper.jaw: must be perpendicular to approach",
    ),
    (
        TEXT.replace(
            "[workpieces.hub.held_by_helper]",
            "[workpieces.hub.placement]\nregion = [[0, 0], [1, 0], [1, 1]]\n\n"
            "[workpieces.hub.held_by_helper]",
        ),
        "workpieces.hub.placement: a workpiece held by the helper arm cannot also have a "
        "placement table",
    ),
    (
        TEXT + "\n[scene.turntable]\ncentre = [0.3, 0.0]\nradius = 0.1\ncarries = ['hub']\n",
        "scene.turntable.carries[0]: workpiece 'hub' is held by the helper arm",
    ),
    (
        TEXT.replace("[helper_arm]", "[helper_armx]"),
        "unknown key",
    ),
    (
        TEXT.replace('side = "left"', 'side = "middle"'),
        "helper_arm.side: expected one of left, right",
    ),
    (
        TEXT.replace('robot = "so101"\nside', 'robot = "lekiwi"\nside'),
        "helper_arm.robot: the helper arm must be a fixed arm",
    ),
    (
        TEXT.replace("error_mm = 2.0", "error_mm = -2.0"),
        "workpieces.hub.held_by_helper.error_mm: must be >= 0",
    ),
    (
        TEXT.replace("error_deg = 2.0", "error_dg = 2.0"),
        "workpieces.hub.held_by_helper.error_dg: unknown key (did you mean 'error_deg'?)",
    ),
    (
        TEXT.replace("[workpieces.hub.held_by_helper]", "[workpieces.hub.held_by_helper]\nx = 1.0"),
        "workpieces.hub.held_by_helper.x: unknown key",
    ),
    (
        TEXT.replace("[workpieces.hub]\n", "[workpieces.hub]\nx = 0.3\n"),
        "workpieces.hub.x: not used by a workpiece held by the helper arm",
    ),
    (
        TEXT.replace('frame = "hub"\npoint = [0.0, 0.083', 'frame = "base"\npoint = [0.2, 0.083'),
        "helper_arm: no target is given in the frame of the held workpiece 'hub'",
    ),
    (
        TEXT.replace("base = { x = 0.0, y = 0.40, yaw_deg = 0.0 }", "base = { x = 0.0 }"),
        "helper_arm.base.y: missing required key",
    ),
    (
        TEXT.replace('side = "left"', 'side = "left"\njoint_limits_deg = { elbow = [0, 1] }'),
        "helper_arm.joint_limits_deg.elbow: unknown joint",
    ),
    (
        TEXT.replace('side = "left"', 'side = "left"\nstart_deg = { wrist_flex = 1e9 }'),
        "helper_arm.start_deg.wrist_flex",
    ),
    # millimetres for metres, named at their own key (the solve used to blame a target)
    (
        TEXT.replace("base = { x = 0.0, y = 0.40,", "base = { x = 0.0, y = 400,"),
        "helper_arm.base: the helper's base 0 400 0 is 400.0 m from the robot base",
    ),
    (
        TEXT.replace("point = [0.0, -0.03, 0.06]", "point = [0.0, -30, 60]"),
        "workpieces.hub.held_by_helper.point: the grasp point 0 -30 60 is 67.1 m from the part's",
    ),
    (
        TEXT.replace("error_mm = 2.0", "error_mm = 6000"),
        "workpieces.hub.held_by_helper.error_mm: must be <= 500",
    ),
]


@pytest.mark.parametrize("text, expected", BAD, ids=range(len(BAD)))
def test_bad_files_give_one_line_and_status_2(tmp_path, capsys, text, expected):
    path = _write(tmp_path, text)
    with pytest.raises(ProblemFileError) as info:
        load_problem(path)
    assert expected in str(info.value)
    assert "\n" not in str(info.value)
    err = _one_line_error(capsys, ["handover", str(path)])
    assert expected in err


def test_held_workpiece_needs_a_helper_arm(tmp_path):
    start = TEXT.index("[helper_arm]")
    end = TEXT.index("[workpieces.hub]")
    path = _write(tmp_path, TEXT[:start] + TEXT[end:])
    with pytest.raises(ProblemFileError, match="held_by_helper: a workpiece held by the helper"):
        load_problem(path)


def test_helper_arm_needs_a_held_workpiece(tmp_path):
    start = TEXT.index("[workpieces.hub.held_by_helper]")
    end = TEXT.index("[[targets]]")
    text = TEXT[:start] + TEXT[end:]
    text = text.replace('description = "USB hub', 'x = 0.3\ny = 0.0\ndescription = "USB hub')
    path = _write(tmp_path, text)
    with pytest.raises(ProblemFileError, match="helper_arm: no workpiece is held by it"):
        load_problem(path)


def test_helper_base_inside_the_working_arm_is_refused(tmp_path, capsys):
    text = TEXT.replace(
        "base = { x = 0.0, y = 0.40, yaw_deg = 0.0 }", "base = { x = 0.05, y = 0.0 }"
    )
    path = _write(tmp_path, text)
    with pytest.raises(ProblemFileError, match="helper_arm.base: the helper's base overlaps"):
        plan_handover(load_problem(path), samples=0)
    _one_line_error(capsys, ["handover", str(path)])


def test_helper_file_without_a_table_of_its_own_is_an_error(tmp_path, capsys):
    err = _one_line_error(capsys, ["handover", str(PROBLEMS / "usb_socket_side_wall.toml")])
    assert "no helper arm" in err


@pytest.mark.parametrize("flag", [["--samples", "-1"], ["--starts", "0"], ["--seed", "-3"]])
def test_bad_options_give_one_line(capsys, flag):
    _one_line_error(capsys, ["handover", str(USB), *flag])


def test_held_workpiece_pose_is_where_the_helper_start_holds_it():
    problem = load_problem(USB)
    setup = handover_setup(problem)
    T = problem.T_world_workpiece("hub")
    assert abs(T - setup.T_world_part(setup.q_start, setup.grasps[0])).max() < 1e-12
    with pytest.raises(Exception, match="held by the helper arm"):
        problem.T_world_workpiece("hub", (0.3, 0.0, 0.0))


def test_helper_limits_and_start_are_applied(tmp_path):
    text = TEXT.replace(
        'side = "left"',
        'side = "left"\njoint_limits_deg = { shoulder_pan = [-90.0, 10.0] }\n'
        "start_deg = { elbow_flex = 20.0 }",
    )
    setup = handover_setup(load_problem(_write(tmp_path, text)))
    assert setup.helper.lower[0] == pytest.approx(-1.5707963, abs=1e-6)
    assert setup.q_start[2] == pytest.approx(0.3490659, abs=1e-6)
    plan = plan_handover(setup, samples=0)
    assert plan.feasible
    assert -90.0 - 1e-9 <= float(plan.q_helper[0]) * 57.29577951308232 <= 10.0 + 1e-9


def test_cli_text_fits_80_columns_and_json_is_one_object(capsys):
    assert main(["handover", str(USB), "--samples", "20"]) == 0
    out = capsys.readouterr().out
    assert "hand-over optimal" in out or "hand-over not_robust" in out
    assert max(len(line) for line in out.splitlines()) <= 80
    assert main(["handover", str(USB), "--json", "--samples", "20"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert isinstance(d, dict)
    assert d["status"] in ("optimal", "not_robust")
    assert d["residual_after"]["approach_error_deg"] <= 1e-3
    assert set(d["helper"]["q_deg"]) == {
        "shoulder_pan",
        "shoulder_lift",
        "elbow_flex",
        "wrist_flex",
        "wrist_roll",
    }


def test_cli_plot(tmp_path, capsys):
    png = tmp_path / "h.png"
    assert main(["handover", str(USB), "--samples", "0", "--plot", str(png)]) == 0
    assert png.stat().st_size > 1000
    _one_line_error(capsys, ["handover", str(USB), "--samples", "0", "--plot", str(png)])


def test_the_3d_page_scene_shows_the_helper_holding_the_part():
    """problem_scene adds the helper's geoms (base frame), its base where the file puts
    it, and the held part's frame where the helper's start configuration holds it."""
    from planner.handover import handover_setup
    from planner.problem import robot_for
    from planner.viz.scene import problem_scene

    problem = load_problem(USB)
    sc = problem_scene(problem, robot_for(problem))
    helper = [i for i in sc.items if i.name.startswith("helper_")]
    assert len(helper) >= 6 and all(i.frame == "base" for i in helper)
    base = next(i for i in helper if i.name == "helper_base")
    centre = base.vertices.mean(axis=0)
    assert abs(centre[1] - 0.40) < 0.05 and abs(centre[0]) < 0.1
    setup = handover_setup(problem)
    T = setup.T_world_part(setup.q_start, setup.grasps[0])
    assert abs(sc.T_world_frames["hub"] - T).max() < 1e-9


def test_size_bounds_of_a_hand_over(tmp_path, capsys):
    start = TEXT.index("[[targets]]")
    end = TEXT.index("[scene.table]")
    block = TEXT[start:end]
    many = "".join(block.replace('name = "plug_in"', f'name = "t{i}"') for i in range(9))
    path = _write(tmp_path, TEXT[:start] + many + TEXT[end:])
    with pytest.raises(ProblemFileError, match="targets: 9 targets .* at most 8"):
        handover_setup(load_problem(path))
    assert "at most 8" in _one_line_error(capsys, ["handover", str(path)])


def test_the_page_fix_for_a_hand_over_is_its_summary():
    from planner.problem import robot_for
    from planner.viz.fix import find_fix

    problem = load_problem(USB)
    move = find_fix(problem, robot_for(problem))
    assert move.kind == "handover" and move.feasible
    assert move.summary.startswith("hold 'hub' with the left arm at shoulder_pan")
    assert move.workpiece_poses(0.5) == {} and move.base_pose(0.5) is None


def test_cli_starts_default_is_the_librarys(capsys):
    """``--starts`` left out asks :func:`plan_handover` for its own default, which the
    help names (the USB file's first start converges)."""
    with pytest.raises(SystemExit):
        main(["handover", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert f"default {DEFAULT_STARTS})" in out
    f = str(PROBLEMS / "handover_usb_side_socket.toml")
    assert main(["handover", f, "--samples", "0", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["solver"]["converged"] == DEFAULT_STARTS


def test_radians_in_the_helpers_limits_name_the_helpers_key(tmp_path):
    """The warning named joint_limits_deg, the working arm's table, for the helper's."""
    from planner.model import UnitsWarning
    from planner.problem.held import helper_robot

    text = TEXT.replace(
        'side = "left"',
        'side = "left"\njoint_limits_deg = { shoulder_pan = [-1.9, 1.9], elbow_flex = [-1.7, 1.7] }',
    )
    problem = load_problem(_write(tmp_path, text))
    with pytest.warns(UnitsWarning) as record:
        helper_robot(problem)
    assert [str(w.message) for w in record if "radians" in str(w.message)][0].startswith(
        f"{problem.source}: helper_arm.joint_limits_deg (-1.9 1.9 -1.7 1.7) look like radians"
    )
