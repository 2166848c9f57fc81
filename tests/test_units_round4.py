"""Units mix-ups of the fourth audit: angles in radians where degrees are read (every
``*_deg`` key of a task file, 15-degree multiples of pi), a gripper opening given as a
fraction, a clearance in metres, a base pose in millimetres, a hand-over file given to
``planner trajectory``, and the Python API's loader given the wrong kind of argument."""

from __future__ import annotations

import csv
import json
import math
import pathlib
import warnings

import pytest
from placement_helpers import toml_data

from planner.cli import main
from planner.errors import InputError
from planner.io import parse_toml
from planner.model import UnitsWarning, radian_angles_hint
from planner.problem import load_problem, parse_problem, robot_for
from planner.trajectory import GripperPlan

ROOT = pathlib.Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"

CONE = """\
robot = "so101"
[[targets]]
name = "slot"
point = [0.3388, 0.0, 0.15]
approach = {{ kind = "cone", axis = [0.7071, 0.7071, 0.0], half_angle_deg = {half} }}
tolerance_deg = 5.0
tolerance_mm = 2.0
"""


def _data(name: str) -> dict:
    return toml_data(name)


def _units_warnings(data: dict, **kw) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parse_problem(data, source="t.toml", **kw)
    return [str(w.message) for w in caught if issubclass(w.category, UnitsWarning)]


# ----------------------------------------------------------------- the pi/12 rule


def test_fifteen_degree_multiples_of_pi_look_like_radians():
    flagged = [
        [0.5236],  # pi/6, 30 deg
        [1.0472],  # pi/3, 60 deg
        [0.2618],  # pi/12, 15 deg
        [-2.618],  # 5 pi/6
        [5.7596],  # 11 pi/6
        [0.0, 0.5236, 1.0472],
        [0.7854],  # pi/4, as before
    ]
    quiet = [
        [0.5],
        [1.0],
        [2.0],
        [0.349],  # 20 deg in radians: no multiple of 15 deg
        [0.5236, 7.0],  # beyond 2 pi: degrees
        [6.3],  # just beyond 2 pi and the tolerance
        [0.0],
    ]
    assert [v for v in flagged if radian_angles_hint(v, "yaw") is None] == []
    assert [v for v in quiet if radian_angles_hint(v, "yaw") is not None] == []


def test_the_message_names_the_multiples_and_agrees_with_its_noun():
    twelfth = radian_angles_hint([0.5236], "the yaw")
    assert twelfth == (
        "the yaw (0.5236) looks like radians (multiples of pi/12); it is read as degrees "
        "(were it radians, in degrees: 30.0)"
    )
    # a plural noun with one value: "look", "they"
    offsets = radian_angles_hint([0.7854], "the azimuth offsets")
    assert offsets == (
        "the azimuth offsets (0.7854) look like radians (multiples of pi/4); they are read "
        "as degrees (were they radians, in degrees: 45.0)"
    )
    assert "looks like" in radian_angles_hint([1.5708], "scene.turntable.angle_deg")
    assert "look like" in radian_angles_hint([0.0, 1.0472], "scene.turntable.range_deg")
    assert "looks like" in radian_angles_hint([0.7854], "the offsets", plural=False)


def test_sweep_offsets_of_thirty_and_sixty_degrees_in_radians_are_said(capsys):
    code = main(
        ["sweep", "--target", "0.3388", "0", "0.15", "--offsets", "0.5236", "1.0472", "--json"]
    )
    assert code == 0
    captured = capsys.readouterr()
    rows = json.loads(captured.out)["rows"]
    assert [r["offset_deg"] for r in rows] == pytest.approx([0.5236, 1.0472], abs=1e-9)
    assert (
        "planner sweep: warning: the azimuth offsets (0.5236 1.0472) look like radians "
        "(multiples of pi/12); they are read as degrees (were they radians, in degrees: "
        "30.0 60.0)\n"
    ) in captured.err


# ------------------------------------------------------------- every *_deg key


def _cone(half: float) -> dict:
    return parse_toml(CONE.format(half=half))


def _with_tolerance(value: float) -> dict:
    d = _cone(45.0)
    d["targets"][0]["tolerance_deg"] = value
    return d


def _with_placement_error(value: float) -> dict:
    d = _data("fix_placement_usb_side_socket.toml")
    name = next(n for n, w in d["workpieces"].items() if "placement" in w)
    d["workpieces"][name]["placement"]["error_deg"] = value
    return d


def _with_grasp_error(value: float) -> dict:
    d = _data("handover_usb_side_socket.toml")
    name = next(n for n, w in d["workpieces"].items() if "held_by_helper" in w)
    d["workpieces"][name]["held_by_helper"]["error_deg"] = value
    return d


def _with_odometry(key: str):
    def build(value: float) -> dict:
        d = _data("fix_lekiwi_around_sofa.toml")
        d["scene"]["mobile_base"].setdefault("odometry_std", {})[key] = value
        return d

    return build


CASES = [
    ("targets[0].approach.half_angle_deg", lambda v: _cone(v)),
    ("targets[0].tolerance_deg", _with_tolerance),
    ("workpieces.hub.placement.error_deg", _with_placement_error),
    ("workpieces.hub.held_by_helper.error_deg", _with_grasp_error),
    ("scene.mobile_base.odometry_std.yaw_deg", _with_odometry("yaw_deg")),
    ("scene.mobile_base.odometry_std.yaw_deg_per_m", _with_odometry("yaw_deg_per_m")),
    ("scene.mobile_base.odometry_std.yaw_deg_per_rad", _with_odometry("yaw_deg_per_rad")),
]


@pytest.mark.parametrize("key, build", CASES, ids=[c[0] for c in CASES])
def test_every_degree_key_in_radians_is_said(key, build):
    assert _units_warnings(build(0.7854)) == [
        f"t.toml: {key} (0.7854) looks like radians (multiples of pi/4); it is read as "
        "degrees (were it radians, in degrees: 45.0)"
    ]
    assert _units_warnings(build(0.5236)) == [
        f"t.toml: {key} (0.5236) looks like radians (multiples of pi/12); it is read as "
        "degrees (were it radians, in degrees: 30.0)"
    ]
    assert _units_warnings(build(2.0)) == []  # a plain number of degrees


def test_a_robot_files_zero_offsets_in_radians_are_said(tmp_path):
    (tmp_path / "arm.urdf").write_text("<robot name='arm'/>")  # only its path is read here
    d = _cone(45.0)
    d["robot"] = {"urdf": "arm.urdf", "zero_offsets_deg": {"shoulder_lift": 1.5708}}
    assert _units_warnings(d, base_dir=tmp_path) == [
        "t.toml: robot.zero_offsets_deg (1.5708) looks like radians (multiples of pi/4); it "
        "is read as degrees (were it radians, in degrees: 90.0)"
    ]
    d["robot"]["zero_offsets_deg"] = {"shoulder_lift": 90.0}
    assert _units_warnings(d, base_dir=tmp_path) == []


def test_a_cone_in_radians_is_said_and_still_read_as_degrees(tmp_path, capsys):
    """45 deg works; 0.7854 (45 deg in radians) read as degrees is impossible: now said."""
    answers = {}
    for half in (45.0, 0.7854):
        path = tmp_path / f"cone_{half:g}.toml"
        path.write_text(CONE.format(half=half))
        assert main(["check", str(path), "--json"]) == 0
        captured = capsys.readouterr()
        answers[half] = (json.loads(captured.out)["results"][0], captured.err)
    works, err = answers[45.0]
    assert works["verdict"] == "works" and works["approach_error_deg"] == pytest.approx(0, abs=0.1)
    assert err == ""
    read_as_degrees, err = answers[0.7854]
    assert read_as_degrees["verdict"] == "impossible"
    assert read_as_degrees["approach_error_deg"] == pytest.approx(42.3, abs=0.5)
    assert err == (
        f"planner check: warning: {tmp_path / 'cone_0.7854.toml'}: "
        "targets[0].approach.half_angle_deg (0.7854) looks like radians (multiples of pi/4); "
        "it is read as degrees (were it radians, in degrees: 45.0)\n"
    )
    # the wider rule leaves the shipped problems quiet
    for path in sorted(PROBLEMS.glob("*.toml")):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            load_problem(path)
        units = [str(w.message) for w in caught if issubclass(w.category, UnitsWarning)]
        assert units == [], path.name


# ------------------------------------------------- planner trajectory's options


CUBE = str(PROBLEMS / "pick_cube_into_bin.toml")


def _run(capsys, args):
    code = main(args)
    captured = capsys.readouterr()
    return code, captured.err


def test_a_gripper_opening_given_as_a_fraction_is_said(tmp_path, capsys):
    out = tmp_path / "t.csv"
    code, err = _run(capsys, ["trajectory", CUBE, "--out", str(out), "--gripper-open", "0.5"])
    assert code == 0
    assert err == (
        "planner trajectory: warning: --gripper-open 0.5 looks like a fraction of 1, but "
        "gripper.pos runs from 0 (closed) to 100 (open): 0.5 is all but closed on the way "
        "in; it is read as 0.5 (for 50 % open give 50)\n"
    )  # said once, in the option's name (not also by the library's GripperPlan)
    with open(out, newline="") as f:
        first = next(csv.DictReader(f))
    assert float(first["gripper.pos"]) == pytest.approx(0.5, abs=1e-9)  # read as given


def test_a_clearance_in_metres_is_said(tmp_path, capsys):
    out = tmp_path / "t.csv"
    code, err = _run(capsys, ["trajectory", CUBE, "--out", str(out), "--clearance-mm", "0.005"])
    assert code == 0
    assert err == (
        "planner trajectory: warning: --clearance-mm 0.005 is 5 um, below 0.1 mm: the "
        "clearance is in millimetres (default 5); was it given in metres? It is read as "
        "0.005 mm\n"
    )
    with open(out, newline="") as f:
        first = next(csv.DictReader(f))
    assert float(first["gripper.pos"]) == pytest.approx(50.0, abs=1e-9)  # the default


def test_the_library_says_a_fraction_too():
    with pytest.warns(UnitsWarning, match=r"GripperPlan open_pct 0\.8 looks like a fraction"):
        plan = GripperPlan("grasp", 0.8, 0.0)
    assert plan.open_pct == pytest.approx(0.8, abs=1e-12)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert GripperPlan("grasp", 50.0, 0.0).open_pct == pytest.approx(50.0)
        assert GripperPlan("grasp", 1.5, 0.0).open_pct == pytest.approx(1.5)  # beyond 1


def test_a_base_pose_in_millimetres_is_asked_about(capsys):
    lekiwi = str(PROBLEMS / "fix_lekiwi_wall_socket.toml")
    code, err = _run(capsys, ["trajectory", lekiwi, "--base-pose", "1640", "-495", "0"])
    assert code == 2
    assert err == (
        "planner trajectory: error: --base-pose 1640 -495 is 1713.1 m from the world origin, "
        "beyond any reach (at most 100 m here); positions are in metres: are these "
        "millimetres? (1.64 -0.495 in metres)\n"
    )
    # nearer: outside the floor region in metres, inside it in millimetres
    code, err = _run(capsys, ["trajectory", lekiwi, "--base-pose", "40", "-30", "0"])
    assert code == 2
    assert err.endswith(
        "is outside the floor region; positions are in metres: are 40 -30 millimetres? "
        "(0.04 -0.03 in metres lies in the floor region)\n"
    )


def test_a_hand_over_file_points_at_planner_handover(tmp_path, capsys):
    path = str(PROBLEMS / "handover_usb_side_socket.toml")
    code, err = _run(capsys, ["trajectory", path])
    assert code == 2
    assert err.startswith("planner trajectory: error: target 'plug_in': the tool point")
    assert err.endswith(
        f"; {path} is a hand-over problem: target 'plug_in' is on 'hub', held by the helper "
        "arm, which planner trajectory leaves at its start configuration; plan both arms "
        f"with 'planner handover {path} --trajectory OUT'\n"
    )
    # the number the message gives is still the reach's
    beyond = float(err.split("out of reach (")[1].split(" mm")[0])
    assert beyond == pytest.approx(158.0, abs=1.0)
    # a target out of reach in a file without a helper arm gets no such pointer
    far = tmp_path / "far.toml"
    far.write_text(CONE.format(half=45.0).replace("[0.3388, 0.0, 0.15]", "[0.9, 0.0, 0.15]"))
    code, err = _run(capsys, ["trajectory", str(far)])
    assert code == 2
    assert "out of reach" in err and "hand-over" not in err


# ------------------------------------------------------------------ the API


def test_load_problem_and_robot_for_refuse_the_wrong_kind_of_argument():
    with pytest.raises(InputError, match=r"^load_problem takes a problem file's path .* NoneType$"):
        load_problem(None)
    problem = load_problem(PROBLEMS / "pick_cube_into_bin.toml")
    with pytest.raises(InputError, match="is loaded already"):
        load_problem(problem)
    with pytest.raises(
        InputError,
        match=r"^problem must be a Problem, got the str 'x\.toml': load it first, "
        r"planner\.load_problem\('x\.toml'\)$",
    ):
        robot_for("x.toml")
    with pytest.raises(InputError, match="problem must be a Problem"):
        robot_for(None)
    robot = robot_for(problem)  # the loaded problem still loads
    assert math.degrees(robot.upper[0] - robot.lower[0]) > 45.0


@pytest.mark.parametrize("name", ["clearance", "collision_margin", "self_clearance"])
def test_planner_settings_say_metres_where_millimetres_were_given(name):
    """PlannerSettings(clearance=5.0) meant 5 mm; it had been refused as "collision
    detection distance must exceed clearance + margin", which names neither the unit nor
    the fix."""
    from planner.trajectory.settings import PlannerSettings

    with pytest.raises(InputError) as e:
        PlannerSettings(**{name: 5.0})
    assert str(e.value) == (
        f"planner setting {name} is in metres, got 5 (5 m, more than 0.5 m); for 5 mm give 0.005"
    )
    assert getattr(PlannerSettings(**{name: 0.004}), name) == 0.004


def test_a_direction_given_as_angles_is_warned_about_everywhere(capsys):
    """--approach 90 0 0 was read as 1 0 0 without a word, 0 0 -90 as straight down, and a
    file's axis = [0, 90, 0] as +y; each still reads as a direction, now with one line."""
    from planner.model import axis_angles_hint

    assert axis_angles_hint([0.866, 0.5, 0], "x") is None
    assert axis_angles_hint([1, 1, -1], "x") is None  # small integers are directions
    words = "looks like angles in degrees: it is a direction, read as the unit vector"
    argv = ["ik", "--robot", "so101", "--target", "0.25", "0", "0.05", "--approach", "0", "0"]
    assert main([*argv, "-90"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"planner ik: warning: --approach (0 0 -90) {words} (0 0 -1); give the axis's "
        "components (0 0 -1 is straight down)"
    ], err
    assert main([*argv, "-1"]) == 0
    assert capsys.readouterr().err == ""
    argv = ["map", "--desk", "--height", "0.05", "--axis", "0", "90", "0", "--step", "0.1"]
    assert main(argv) == 0
    assert f"--axis (0 90 0) {words} (0 1 0)" in capsys.readouterr().err
    data = _data("usb_socket_side_wall.toml")
    data["targets"][0]["approach"]["axis"] = [0.0, 90.0, 0.0]
    with pytest.warns(UnitsWarning, match=r"targets\[0\]\.approach\.axis \(0 90 0\) looks like"):
        parse_problem(data, "side.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("error", UnitsWarning)
        parse_problem(_data("usb_socket_side_wall.toml"), "side.toml")


def test_a_desk_map_tolerance_in_radians_is_warned_about(capsys):
    argv = ["map", "--desk", "--height", "0.05", "--axis", "0", "1", "0", "--step", "0.1"]
    assert main([*argv, "--tolerance", "0.7854"]) == 0
    err = capsys.readouterr().err
    assert "--tolerance (0.7854) looks like radians (multiples of pi/4)" in err, err
    assert main([*argv, "--tolerance", "5"]) == 0
    assert "radians" not in capsys.readouterr().err


def test_a_sweep_on_the_pan_axis_says_radial_has_no_direction(capsys):
    """A target on the pan axis took 'radial' as +x without a word (0.1 mm off, the rows
    were another sweep: 62.6 deg where 83.7 deg at offset 0)."""
    from planner import load_robot

    pan = load_robot("so101").chain.A[0, :3, 3]
    argv = ["sweep", "--robot", "so101", "--target", repr(float(pan[0])), repr(float(pan[1]))]
    assert main([*argv, "0.3"]) == 0
    err = capsys.readouterr().err
    assert "mm from the pan axis, where 'radial' has no direction" in err, err
    assert main(["sweep", "--robot", "so101", "--target", "0.3", "0", "0.15"]) == 0
    assert "pan axis" not in capsys.readouterr().err
