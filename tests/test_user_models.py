"""Users' own models as they come: a tool site whose x axis is the approach, CamelCase joint
names, a zero that is not LeRobot's, no tool site. Each file is written here from the
built-in SO-101 (the same arm in another file's conventions), and once its conventions are
given the planner's answers must be the built-in's: FK within 1e-9, the same limits, the
same sweep rows. The messages for each convention are checked as users see them.

The files follow the conventions of public descriptions (MuJoCo Menagerie's
robotstudio_so101 site 'gripperframe' along x; trs_so_arm100's Rotation, Pitch, Elbow,
Wrist_Pitch, Wrist_Roll, Jaw with an off-centre Pitch range and no tool site); nothing is
copied from them.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import planner.model
from planner import (
    JOINT_ROLES,
    ConventionError,
    ConventionNote,
    NoToolFrame,
    ProblemFileError,
    ToolAxisError,
    analyse_geometry,
    fk,
    load_robot,
    parse_problem,
    robot_for,
)
from planner.cli import main
from planner.model import TOOL_AXIS_TOL_RAD, find_moving_jaw, robot_spec, tool_axis_angles

BUILTIN = Path(planner.model.__file__).parent / "builtin" / "so101.xml"
CAMEL = ("Rotation", "Pitch", "Elbow", "Wrist_Pitch", "Wrist_Roll")
OFFSETS_DEG = (0.0, -92.864, 90.0, -4.538, 0.0)  # the file's angles at LeRobot's zero
N = 10_000  # random configurations per FK comparison
POS_TOL_M = 1e-9
ROT_TOL = 1e-9
TARGET = ["0.3388", "0", "0.15"]  # reference/README.md's weighted-IK target [m]


# ---------------------------------------------------------------- writing the files


def _fmt(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(4)
    mujoco.mju_mulQuat(out, np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    return out


def _quat(R: np.ndarray) -> np.ndarray:
    out = np.empty(4)
    mujoco.mju_mat2Quat(out, np.asarray(R, dtype=float).reshape(-1))
    return out


def _set_quat(el: ET.Element, quat: np.ndarray) -> None:
    el.attrib.pop("euler", None)
    el.set("quat", _fmt(quat))


# Menagerie's gripperframe in the built-in tool frame: its x is the built-in z (the
# approach), its y the built-in y, its z the built-in -x.
MENAGERIE_SITE = np.column_stack([[0, 0, 1], [0, 1, 0], [-1, 0, 0]]).astype(float)


def _so101() -> tuple[ET.Element, mujoco.MjModel]:
    text = BUILTIN.read_text()
    return ET.fromstring(text), mujoco.MjModel.from_xml_string(text)


def _parent_map(root: ET.Element) -> dict[ET.Element, ET.Element]:
    return {child: parent for parent in root.iter() for child in parent}


def write_x_axis_site(path: Path) -> Path:
    """The built-in SO-101 with a site 'gripperframe' at the tool point whose x axis is the
    approach (MuJoCo Menagerie's convention), and no site 'tool'."""
    root, model = _so101()
    site = root.find(".//site[@name='tool']")
    site.set("name", "gripperframe")
    q_site = model.site_quat[model.site("tool").id]
    _set_quat(site, _mul(q_site, _quat(MENAGERIE_SITE)))
    path.write_text(ET.tostring(root, encoding="unicode"))
    return path


def write_camel_case(path: Path, tool_site: bool = False) -> Path:
    """The built-in SO-101 with CamelCase joint names (Rotation ... Wrist_Roll, Jaw), each
    joint's zero moved to OFFSETS_DEG (the body turned back about the joint axis and the
    range moved by the same angle: Pitch -192.9..7.1 deg), and the tool site replaced by a
    body 'jaw_tip' (no tool site; not a known tool-frame name)."""
    root, model = _so101()
    parents = _parent_map(root)
    for role, camel, offset in zip(JOINT_ROLES, CAMEL, OFFSETS_DEG, strict=True):
        joint = root.find(f".//joint[@name='{role}']")
        joint.set("name", camel)
        o = math.radians(offset)
        lo, hi = (float(v) for v in joint.get("range").split())
        joint.set("range", _fmt([lo + o, hi + o]))
        body = parents[joint]
        q_body = model.body_quat[model.body(body.get("name")).id]
        _set_quat(body, _mul(q_body, [math.cos(-o / 2), 0.0, 0.0, math.sin(-o / 2)]))
    root.find(".//joint[@name='gripper']").set("name", "Jaw")
    site = root.find(".//site[@name='tool']")
    if not tool_site:
        holder = parents[site]
        holder.remove(site)
        tip = ET.SubElement(holder, "body", name="jaw_tip", pos=site.get("pos"))
        _set_quat(tip, model.site_quat[model.site("tool").id])
    path.write_text(ET.tostring(root, encoding="unicode"))
    return path


def write_urdf_version(path: Path) -> Path:
    """The CamelCase, off-centre arm of :func:`write_camel_case` as a URDF, its tool link
    'tcp' (a known name) with the approach along its x axis."""
    mjcf = write_camel_case(path.with_suffix(".xml"))
    model = mujoco.MjModel.from_xml_path(str(mjcf))
    robot = ET.Element("robot", name=path.stem)
    for b in range(1, model.nbody):
        name = model.body(b).name
        link = "tcp" if name == "jaw_tip" else name
        ET.SubElement(robot, "link", name=link)
        if b == 1:
            continue
        R = np.empty(9)
        quat = np.array(model.body_quat[b], dtype=float)
        if name == "jaw_tip":
            quat = _mul(quat, _quat(MENAGERIE_SITE))
        mujoco.mju_quat2Mat(R, quat)
        rpy = Rotation.from_matrix(R.reshape(3, 3)).as_euler("xyz")
        jnt = int(model.body_jntadr[b])
        joint = ET.SubElement(
            robot,
            "joint",
            name=model.joint(jnt).name if jnt >= 0 else f"{link}_fixed",
            type="revolute" if jnt >= 0 else "fixed",
        )
        ET.SubElement(joint, "origin", xyz=_fmt(model.body_pos[b]), rpy=_fmt(rpy))
        ET.SubElement(joint, "parent", link=model.body(int(model.body_parentid[b])).name)
        ET.SubElement(joint, "child", link=link)
        if jnt >= 0:
            ET.SubElement(joint, "axis", xyz=_fmt(model.jnt_axis[jnt]))
            lo, hi = model.jnt_range[jnt]
            ET.SubElement(
                joint,
                "limit",
                lower=repr(float(lo)),
                upper=repr(float(hi)),
                effort="1",
                velocity="1",
            )
    path.write_text(ET.tostring(robot, encoding="unicode"))
    return path


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("user_models")
    return {
        "x_site": write_x_axis_site(d / "so101_x_site.xml"),
        "camel": write_camel_case(d / "so_arm_camel.xml"),
        "urdf": write_urdf_version(d / "so_arm_user.urdf"),
    }


def _load(path: Path, **kwargs):
    """load_robot, returning the robot and the notes it issued."""
    with pytest.warns() as record:
        robot = load_robot(path, **kwargs)
    notes = [str(w.message) for w in record if issubclass(w.category, ConventionNote)]
    return robot, notes


def _load_quiet(path: Path, **kwargs):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", ConventionNote)
        return load_robot(path, **kwargs)


def _same_fk(robot, builtin, shift=(0.0,) * 5, seed=0) -> None:
    """FK of ``robot`` at q equals the built-in's at q + shift (1e-9 m, 1e-9)."""
    q = robot.random_configurations(N, seed=seed)
    T, T_builtin = fk(robot.chain, q), fk(builtin.chain, q + np.asarray(shift))
    assert np.abs(T[:, :3, 3] - T_builtin[:, :3, 3]).max() <= POS_TOL_M
    assert np.abs(T[:, :3, :3] - T_builtin[:, :3, :3]).max() <= ROT_TOL


# ---------------------------------------------------------------- the tool axis


def test_x_axis_site_refused_with_the_axis_to_use(files):
    with pytest.raises(ToolAxisError) as info:
        load_robot(files["x_site"], tool_frame="gripperframe")
    message = str(info.value)
    assert info.value.chosen == "z" and info.value.suggested == "x"
    assert "the z axis of tool frame 'gripperframe' is 90.0 deg off the wrist_roll axis" in message
    assert "the approach axis of this frame is x" in message
    assert f"within {math.degrees(TOOL_AXIS_TOL_RAD):.3f} deg" in message
    assert "\n" not in message


def test_reversed_axis_refused(files):
    with pytest.raises(ToolAxisError, match="-x axis .* points back into the wrist .*is x$"):
        load_robot(files["x_site"], tool_frame="gripperframe", tool_axis="-x")


def test_x_axis_site_with_tool_axis_x_is_the_builtin(files, so101):
    robot = _load_quiet(files["x_site"], tool_frame="gripperframe", tool_axis="x")
    c = robot.conventions
    assert (c.tool_axis, c.jaw_axis, c.zero, c.joint_names_from) == ("x", "-z", "file", "lerobot")
    # the built-in's own tool z is 1.5e-4 deg off the roll axis (its 3.14159 for pi)
    builtin_off = math.degrees(tool_axis_angles(so101.model, so101.chain)[0]["z"])
    assert c.tool_axis_off_roll_deg == pytest.approx(builtin_off, abs=1e-6)
    assert robot.joint_names == JOINT_ROLES
    assert np.array_equal(robot.lower, so101.lower) and np.array_equal(robot.upper, so101.upper)
    _same_fk(robot, so101)  # the jaw line (tool x) too: x is the built-in's, away from the jaw


def test_tool_frame_found_by_its_name_is_said(files):
    robot, notes = _load(files["x_site"], tool_axis="x")
    assert robot.conventions.tool_frame == "gripperframe"
    assert robot.conventions.tool_frame_chosen == "known name"
    assert notes == [
        f"{files['x_site']}: no tool frame given; using site 'gripperframe', found by its name "
        "(known tool-frame names: tool, gripper_frame_link, gripperframe, gripper_tcp, tcp, "
        "tool_frame, tcp_link, tool_link, end_effector)"
    ]


def test_no_axis_along_the_roll_axis_is_not_fine(files, tmp_path, capsys):
    """A tool frame turned 2 deg off the roll axis: no axis passes, so it loads, and describe
    reports the out-of-plane residual as a topology issue (never 'fine')."""
    root = ET.fromstring(files["x_site"].read_text())
    site = root.find(".//site[@name='gripperframe']")
    q = np.array([float(v) for v in site.get("quat").split()])
    tilt = math.radians(2.0)
    site.set("quat", _fmt(_mul(q, [math.cos(tilt / 2), 0.0, math.sin(tilt / 2), 0.0])))
    path = tmp_path / "tilted.xml"
    path.write_text(ET.tostring(root, encoding="unicode"))
    # loading says so too (a note: the arm-plane analysis assumes the axis along the roll)
    with pytest.warns(ConventionNote, match=r"2\.0 deg off the wrist_roll axis"):
        robot = load_robot(str(path), tool_frame="gripperframe", tool_axis="x")
    assert robot.conventions.tool_axis_off_roll_deg == pytest.approx(2.0, abs=1e-3)
    g = analyse_geometry(robot, samples=2000)
    assert g.max_out_of_plane_axis > math.sin(TOOL_AXIS_TOL_RAD)
    assert not g.topology_ok
    assert any("leaves the arm plane by up to" in i for i in g.topology_issues)
    # and planner ik does not call its exact-position bound certified there
    from planner.cli import main

    argv = ["ik", "--urdf", str(path), "--tool-frame", "gripperframe", "--tool-axis", "x"]
    assert main([*argv, "--target", "0.25", "0", "0.05", "--approach", "0", "0", "-1"]) == 0
    cap = capsys.readouterr()
    assert "do not hold" in cap.err  # the loader's note, as before
    assert "uncertified lower bound (exact position)" in cap.out, cap.out
    assert re.search(r"(?<!un)certified lower bound", cap.out) is None, cap.out


def test_builtins_point_z_out_of_the_fingers_and_x_away_from_the_jaw(so101, so100, koch, lekiwi):
    for robot in (so101, so100, koch, lekiwi):
        angles, known = tool_axis_angles(robot.model, robot.chain)
        assert known and angles["z"] <= TOOL_AXIS_TOL_RAD, robot.name
        jaw = find_moving_jaw(robot.model, robot.chain)
        x_world = robot.T_world_base[:3, :3] @ robot.fk(np.zeros(5))[:3, 0]
        assert x_world @ jaw.toward_jaw == pytest.approx(-1.0, abs=1e-9), robot.name


# ---------------------------------------------------------------- names, zero, no tool site


def test_no_tool_site_lists_the_frames(files):
    with pytest.raises(NoToolFrame) as info:
        load_robot(files["camel"])
    assert "jaw_tip" in info.value.known and "gripper_link" in info.value.known
    assert f"frames in {files['camel']}: " in str(info.value)


def test_camel_case_off_centre_default_is_middle_and_said(files, so101):
    robot, notes = _load(files["camel"], tool_frame="jaw_tip")
    c = robot.conventions
    assert robot.joint_names == JOINT_ROLES
    assert c.file_joint_names == CAMEL
    assert (c.joint_names_from, c.zero) == ("chain order", "middle")
    assert c.off_centre == ("shoulder_lift", "elbow_flex")
    assert notes[0] == (
        f"{files['camel']}: joints named as LeRobot's by their place in the chain (base to "
        "tool): Rotation = shoulder_pan, Pitch = shoulder_lift, Elbow = elbow_flex, "
        "Wrist_Pitch = wrist_flex, Wrist_Roll = wrist_roll"
    )
    assert notes[1].startswith(
        f"{files['camel']}: joint ranges far from centred on the file's zero (shoulder_lift "
        "(Pitch) -192.9..7.1 deg; elbow_flex (Elbow) -6.8..186.8 deg; more than 10 deg off), "
        "so LeRobot's zero is taken at the middle of each range (zero 'middle'): q_deg = "
        "q_file_deg - zero_offset_deg, offsets 0.000, -92.864, 90.000, -4.538, 2.789 deg"
    )
    # the middle is LeRobot's zero; the built-in's roll zero is not its range's middle
    roll_middle = 0.5 * (so101.lower[4] + so101.upper[4])
    shift = np.array([0, 0, 0, 0, roll_middle])
    _same_fk(robot, so101, shift)
    assert np.abs(robot.lower - (so101.lower - shift)).max() <= 1e-12
    assert np.abs(robot.upper - (so101.upper - shift)).max() <= 1e-12


def test_camel_case_with_offsets_is_the_builtin(files, so101):
    robot, notes = _load(files["camel"], tool_frame="jaw_tip", zero_offsets_deg=OFFSETS_DEG)
    assert len(notes) == 1 and "by their place in the chain" in notes[0]
    assert robot.conventions.zero == "offsets"
    assert np.abs(robot.lower - so101.lower).max() <= 1e-12
    assert np.abs(robot.upper - so101.upper).max() <= 1e-12
    _same_fk(robot, so101)
    # the same by name, file names or LeRobot's, with an explicit joint-name mapping (quiet)
    by_name = _load_quiet(
        files["camel"],
        tool_frame="jaw_tip",
        joint_names=dict(zip(JOINT_ROLES, CAMEL, strict=True)),
        zero_offsets_deg={"Pitch": -92.864, "elbow_flex": 90.0, "Wrist_Pitch": -4.538},
    )
    assert by_name.conventions.joint_names_from == "explicit"
    _same_fk(by_name, so101, seed=1)


def test_camel_case_file_zero_is_the_files_angles(files, so101):
    """zero 'file': q is the file's angle, so q = q_builtin + offset (the documented formula
    q_deg = q_file_deg - zero_offset_deg, with the offset 0)."""
    robot = _load_quiet(
        files["camel"],
        tool_frame="jaw_tip",
        zero="file",
        joint_names=dict(zip(JOINT_ROLES, CAMEL, strict=True)),
    )
    offsets = np.radians(OFFSETS_DEG)
    assert robot.conventions.off_centre == ("shoulder_lift", "elbow_flex")
    _same_fk(robot, so101, -offsets)
    assert np.abs(robot.lower - (so101.lower + offsets)).max() <= 1e-12


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"joint_names": {"shoulder_pan": "Pitch"}}, "'Pitch' is joint 2 of the chain"),
        ({"joint_names": {"shoulder_pan": "Yaw"}}, "the arm's joints .* are Rotation, Pitch"),
        ({"joint_names": {"pan": "Rotation"}}, "'pan' is not a LeRobot joint"),
        ({"zero": "centre"}, "zero convention 'centre' is not one of auto, file, middle"),
        ({"zero": "file", "zero_offsets_deg": OFFSETS_DEG}, "not both"),
        ({"zero_offsets_deg": (0, 1)}, "expected 5 numbers"),
        ({"zero_offsets_deg": {"Hip": 3}}, "unknown joint 'Hip'"),
        ({"zero_offsets_deg": {"Pitch": math.nan}}, "finite angle"),
        ({"tool_axis": "w"}, "tool axis 'w' is not one of x, y, z, -x, -y, -z"),
    ],
)
def test_bad_conventions(files, kwargs, match):
    with pytest.raises(ConventionError, match=match) as info:
        load_robot(files["camel"], tool_frame="jaw_tip", **kwargs)
    assert "\n" not in str(info.value)


def test_lerobot_names_in_the_wrong_places(tmp_path):
    root = ET.fromstring(BUILTIN.read_text())
    for a, b in (("elbow_flex", "tmp"), ("wrist_flex", "elbow_flex"), ("tmp", "wrist_flex")):
        root.find(f".//joint[@name='{a}']").set("name", b)
    path = tmp_path / "swapped.xml"
    path.write_text(ET.tostring(root, encoding="unicode"))
    with pytest.raises(ConventionError, match="joint 'wrist_flex' is joint 3 of the chain"):
        load_robot(path)


def test_builtin_takes_no_conventions():
    with pytest.raises(ConventionError, match="tool_axis goes with a user's file"):
        load_robot("so101", tool_axis="x")


def test_urdf_version_is_the_builtin(files, so101):
    robot, notes = _load(files["urdf"], tool_axis="x", zero_offsets_deg=OFFSETS_DEG)
    c = robot.conventions
    assert (c.tool_frame, c.tool_frame_chosen, c.tool_axis) == ("tcp", "known name", "x")
    assert len(notes) == 2  # the tool frame found by its name, the joints by their place
    assert np.abs(robot.lower - so101.lower).max() <= 1e-12
    _same_fk(robot, so101)


def test_scene_model_has_the_conventions(files, so101):
    """The trajectory scene is built from robot_spec: LeRobot joint names, LeRobot zero and
    the planner's tool frame, the same FK as the chain."""
    from planner.trajectory import build_scene

    robot = _load_quiet(
        files["camel"],
        tool_frame="jaw_tip",
        zero_offsets_deg=OFFSETS_DEG,
        joint_names=dict(zip(JOINT_ROLES, CAMEL, strict=True)),
    )
    spec = robot_spec(robot)
    assert {j.name for j in spec.joints} >= set(JOINT_ROLES)
    sm = build_scene(robot)
    data = mujoco.MjData(sm.model)
    for q in robot.random_configurations(20, seed=4):
        data.qpos[:] = sm.qpos(q)
        mujoco.mj_kinematics(sm.model, data)
        T = sm.tool_pose(data)
        assert np.abs(T - robot.fk(q)).max() <= 1e-9
    x_site = _load_quiet(files["x_site"], tool_frame="gripperframe", tool_axis="x")
    sm = build_scene(x_site)
    data = mujoco.MjData(sm.model)
    q = so101.random_configurations(1, seed=5)[0]
    data.qpos[:] = sm.qpos(q)
    mujoco.mj_kinematics(sm.model, data)
    assert np.abs(sm.tool_pose(data) - so101.fk(q)).max() <= 1e-9


def test_degree_mjcf_keeps_its_units(files, so101, tmp_path):
    """MuJoCo reads an MJCF's angles in degrees unless its compiler says radian: the zero
    offsets, the limits and the trajectory scene's joint ranges are then in degrees too."""
    text = files["x_site"].read_text().replace('angle="radian"', 'angle="degree"')

    def to_degrees(m: re.Match) -> str:
        return f'{m.group(1)}="{_fmt(math.degrees(float(v)) for v in m.group(2).split())}"'

    path = tmp_path / "degrees.xml"
    path.write_text(re.sub(r'(euler|range)="([^"]*)"', to_degrees, text))
    robot = _load_quiet(path, tool_frame="gripperframe", tool_axis="x", zero="middle")
    shift = np.array([0, 0, 0, 0, 0.5 * (so101.lower[4] + so101.upper[4])])
    assert np.abs(robot.lower - (so101.lower - shift)).max() <= 1e-12
    _same_fk(robot, so101, shift)
    from planner.trajectory import build_scene

    sm = build_scene(robot)
    ranges = sm.model.jnt_range[[sm.model.joint(n).id for n in JOINT_ROLES]]
    assert np.abs(ranges - np.column_stack([robot.lower, robot.upper])).max() <= 1e-12


# ---------------------------------------------------------------- through the CLI


def _cli(args: list[str], capsys) -> tuple[int, str, str]:
    code = main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_tool_axis_error_names_the_flag(files, capsys):
    code, out, err = _cli(["describe", "--urdf", str(files["x_site"]), "--json"], capsys)
    assert code == 2 and out == ""
    assert err.count("\n") == 1
    assert err.startswith("planner describe: error: ")
    assert err.rstrip().endswith("the approach axis of this frame is x; give --tool-axis=x")


def test_cli_no_tool_frame_names_the_flag(files, capsys):
    code, _, err = _cli(["describe", "--urdf", str(files["camel"])], capsys)
    assert code == 2 and err.count("\n") == 1
    assert f"; give --tool-frame; frames in {files['camel']}: " in err
    assert "jaw_tip" in err


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        (["--robot", "so101", "--tool-axis", "x"], "--tool-axis goes with --urdf"),
        (["--robot", "so101", "--zero", "middle"], "--zero goes with --urdf"),
        (["--tool-frame", "jaw_tip", "--joint-names", "Rotation"], "is not ROLE=NAME"),
        (
            ["--tool-frame", "jaw_tip", "--joint-names", "shoulder_pan=Pitch"],
            r"'Pitch' is joint 2 of the chain.* \(--joint-names\)",
        ),
        (["--tool-frame", "jaw_tip", "--zero-offsets-deg", "0", "nan", "0", "0", "0"], "finite"),
        (["--tool-frame", "jaw_tip", "--tool-axis", "w"], "invalid choice: 'w'"),
    ],
)
def test_cli_bad_options_are_one_line(files, args, pattern):
    cmd = ["describe"] + (args if "--robot" in args else ["--urdf", str(files["camel"]), *args])
    out = subprocess.run(
        [sys.executable, "-m", "planner", *cmd],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert out.returncode == 2 and out.stdout == ""
    lines = out.stderr.splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    assert lines[0].startswith("planner describe: error: ")
    assert re.search(pattern, lines[0]), lines[0]


def test_cli_describe_says_the_conventions(files, capsys):
    args = ["describe", "--urdf", str(files["camel"]), "--tool-frame", "jaw_tip"]
    code, out, err = _cli([*args, "--json"], capsys)
    assert code == 0
    d = json.loads(out)
    assert d["topology_ok"] is True
    assert d["joint_names"] == list(JOINT_ROLES)
    c = d["conventions"]
    assert c["file_joint_names"]["shoulder_lift"] == "Pitch"
    assert c["zero"] == "middle" and c["off_centre_joints"] == ["shoulder_lift", "elbow_flex"]
    assert c["zero_offsets_deg"]["shoulder_lift"] == pytest.approx(-92.864, abs=1e-9)
    assert d["tool_point_side"] == "fixed jaw"
    assert d["tool_offset_toward_moving_jaw_m"] == pytest.approx(-0.0079, abs=1e-4)
    assert d["tool_offset_from_roll_axis_m"] == pytest.approx(0.0079, abs=1e-4)
    # the limits are LeRobot degrees: the file's range minus the offset
    assert d["joint_limits_deg"]["shoulder_lift"] == pytest.approx([-100.0, 100.0], abs=1e-3)
    notes = err.splitlines()
    assert len(notes) == 2 and all(n.startswith("planner describe: note: ") for n in notes)
    code, out, err = _cli(args, capsys)
    assert code == 0
    assert "zero: 'middle', the middle of each range (LeRobot's degree mode)" in out
    assert "fixed-jaw side" in out


def _sweep(args: list[str], capsys) -> list[dict]:
    code, out, _ = _cli(["sweep", *args, "--target", *TARGET, "--json"], capsys)
    assert code == 0
    return json.loads(out)["rows"]


def _same_rows(rows: list[dict], expected: list[dict]) -> None:
    assert len(rows) == len(expected)
    for row, ref in zip(rows, expected, strict=True):
        assert row["offset_deg"] == ref["offset_deg"]
        assert row["status"] == ref["status"]
        for key in (
            "position_error_mm",
            "approach_error_deg",
            "lower_bound_deg",
            "exact_error_deg",
        ):
            if ref[key] is None:
                assert row[key] is None, key
            else:
                assert row[key] == pytest.approx(ref[key], abs=1e-6), (row["offset_deg"], key)
        assert list(row["q_deg"]) == list(ref["q_deg"]) == list(JOINT_ROLES)
        for name in JOINT_ROLES:
            assert row["q_deg"][name] == pytest.approx(ref["q_deg"][name], abs=1e-5), name


def test_sweep_rows_through_user_files_equal_the_builtin(files, capsys):
    builtin = _sweep(["--robot", "so101"], capsys)
    x_site = ["--urdf", str(files["x_site"]), "--tool-frame", "gripperframe", "--tool-axis", "x"]
    _same_rows(_sweep(x_site, capsys), builtin)
    offsets = ["--zero-offsets-deg", *(str(o) for o in OFFSETS_DEG)]
    camel = ["--urdf", str(files["camel"]), "--tool-frame", "jaw_tip", *offsets]
    _same_rows(_sweep(camel, capsys), builtin)
    urdf = ["--urdf", str(files["urdf"]), "--tool-axis", "x", *offsets]
    _same_rows(_sweep(urdf, capsys), builtin)


# ---------------------------------------------------------------- task files


def _problem(robot: dict, tmp_path: Path):
    return parse_problem(
        {
            "robot": robot,
            "targets": [
                {
                    "name": "t",
                    "point": [0.3, 0.0, 0.1],
                    "approach": {"kind": "vertical_any_yaw"},
                    "tolerance_deg": 5.0,
                    "tolerance_mm": 2.0,
                }
            ],
        },
        source="task.toml",
        base_dir=tmp_path,
    )


def test_task_file_robot_table_conventions(files, so101, tmp_path):
    robot = robot_for(
        _problem(
            {
                "urdf": str(files["camel"]),
                "tool_frame": "jaw_tip",
                "joint_names": dict(zip(JOINT_ROLES, CAMEL, strict=True)),
                "zero_offsets_deg": dict(zip(JOINT_ROLES, OFFSETS_DEG, strict=True)),
            },
            tmp_path,
        )
    )
    _same_fk(robot, so101)
    robot = robot_for(
        _problem(
            {"urdf": str(files["x_site"]), "tool_frame": "gripperframe", "tool_axis": "x"}, tmp_path
        )
    )
    _same_fk(robot, so101)


@pytest.mark.parametrize(
    ("robot", "match"),
    [
        (
            {"tool_frame": "gripperframe"},
            r'robot.tool_axis: .*approach axis of this frame is x; give tool_axis = "x"',
        ),
        ({"tool_axis": "q"}, "robot.tool_axis: "),
        (
            {"joint_names": {"shoulder_pam": "Rotation"}},
            "robot.joint_names.shoulder_pam: .*shoulder_pan",
        ),
        (
            {"zero": "file", "zero_offsets_deg": {"Pitch": 1.0}},
            "robot.zero_offsets_deg: .*not both",
        ),
    ],
)
def test_task_file_bad_conventions(files, tmp_path, robot, match):
    with pytest.raises(ProblemFileError, match=match):
        robot_for(_problem({"urdf": str(files["x_site"]), **robot}, tmp_path))


def test_task_file_no_tool_frame(files, tmp_path):
    with pytest.raises(
        ProblemFileError, match='robot.tool_frame: .*give tool_frame = "NAME"; frames in'
    ):
        robot_for(_problem({"urdf": str(files["camel"])}, tmp_path))


def test_task_file_builtin_takes_no_conventions(tmp_path):
    with pytest.raises(ProblemFileError, match="robot.tool_axis: goes with urdf"):
        _problem({"name": "so101", "tool_axis": "x"}, tmp_path)


def test_a_urdf_origin_in_degrees_is_refused(files, tmp_path):
    """rpy="0 90 0" (degrees) in a URDF: 90 rad, the tool turned 26.6 deg off the roll axis,
    and `planner ik` printed a "certified lower bound" its own 0 deg answer disproved."""
    from planner.errors import RobotFileError

    root = ET.fromstring(files["urdf"].read_text())
    joint = root.findall(".//joint[@type='revolute']")[-1]  # the roll (its file's name)
    joint.find("origin").set("rpy", "0 90 0")
    path = tmp_path / "rpy_in_degrees.urdf"
    path.write_text(ET.tostring(root, encoding="unicode"))
    with pytest.raises(RobotFileError) as e:
        load_robot(path)
    assert str(e.value).endswith(
        f'joint {joint.get("name")!r}: rpy="0 90 0" is read in radians (the file\'s unit) '
        "and turns more than a full turn: degrees? In radians they are 0 1.5708 0; write those"
    ), str(e.value)
