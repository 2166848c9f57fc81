"""Robot files with a mistake that MuJoCo's compiler accepts: lengths in millimetres, angles
in the other unit, xacro sources, and elements that multiply into thousands of bodies.
Each is refused with a one-line error that names the fix, before any answer is given."""

from __future__ import annotations

import math
import re

import pytest
from utils import URDF_WITH_FIVE_JOINTS, write_urdf

from planner import JointLimitError, RobotFileError, load_robot


def _reference_mjcf(reference_dir) -> str:
    return (reference_dir / "so101" / "so101_new_calib.xml").read_text()


def _with_worldbody_extra(text: str, extra: str) -> str:
    out = text.replace("<worldbody>", "<worldbody>" + extra, 1)
    assert out != text
    return out


# ------------------------------------------------------------------ replicate, composite


@pytest.mark.parametrize(
    "extra",
    [
        '<replicate count="400" offset="0.01 0 0"><body><geom size="0.001"/></body></replicate>',
        '<replicate count="20" offset="0.01 0 0"><replicate count="20" offset="0 0.01 0">'
        '<body><geom size="0.001"/></body></replicate></replicate>',
    ],
    ids=["replicate", "nested"],
)
def test_replicated_bodies_count_against_the_bound(reference_dir, tmp_path, extra):
    """MuJoCo expands <replicate> when it compiles: 400 copies of one body are 400 bodies
    (the bound is 300), nested counts multiply; 20,000 copies took minutes to compile."""
    path = tmp_path / "arm.xml"
    path.write_text(_with_worldbody_extra(_reference_mjcf(reference_dir), extra))
    with pytest.raises(
        RobotFileError, match=r"more than 300 bodies or links \(counting the copies"
    ):
        load_robot(path, tool_axis="x")


def test_a_few_replicated_bodies_load(reference_dir, tmp_path):
    extra = '<replicate count="5" offset="0.01 0 0"><body pos="1 1 0"><geom size="0.001"/></body></replicate>'
    path = tmp_path / "arm.xml"
    path.write_text(_with_worldbody_extra(_reference_mjcf(reference_dir), extra))
    assert load_robot(path, tool_axis="x").model.nbody >= 5


@pytest.mark.parametrize(
    "extra",
    [
        '<body pos="1 1 1"><composite type="particle" count="4 4 4" spacing="0.01">'
        '<geom size="0.001"/></composite></body>',
        '<flexcomp name="cloth" type="grid" count="4 4 1" spacing="0.01 0.01 0.01" '
        'pos="1 1 1" dim="2"/>',
    ],
    ids=["composite", "flexcomp"],
)
def test_composite_and_flexcomp_are_refused(reference_dir, tmp_path, extra):
    path = tmp_path / "arm.xml"
    path.write_text(_with_worldbody_extra(_reference_mjcf(reference_dir), extra))
    tag = re.search(r"<(composite|flexcomp)", extra).group(1)
    with pytest.raises(RobotFileError, match=f"<{tag}> makes a grid of bodies .*: remove it"):
        load_robot(path, tool_axis="x")


# ------------------------------------------------------------------------------- xacro

_XACRO_NS = 'xmlns:xacro="http://www.ros.org/wiki/xacro"'


@pytest.mark.parametrize(
    "name, text",
    [
        # a property in an attribute: MuJoCo said "bad format in attribute 'xyz'"
        (
            "arm.urdf.xacro",
            URDF_WITH_FIVE_JOINTS.replace('<robot name="toy">', f'<robot name="toy" {_XACRO_NS}>')
            .replace('xyz="0.1 0 0"', 'xyz="${L} 0 0"', 1)
            .replace(
                '<link name="l1"/>', '<link name="l1"/><xacro:property name="L" value="0.1"/>'
            ),
        ),
        # an include that was silently ignored
        (
            "arm.urdf",
            URDF_WITH_FIVE_JOINTS.replace(
                '<robot name="toy">', f'<robot name="toy" {_XACRO_NS}>'
            ).replace('<link name="l1"/>', '<link name="l1"/><xacro:include filename="m.xacro"/>'),
        ),
        # the namespace alone
        (
            "arm.urdf",
            URDF_WITH_FIVE_JOINTS.replace('<robot name="toy">', f'<robot name="toy" {_XACRO_NS}>'),
        ),
        # xacro elements without the namespace declared (malformed XML otherwise)
        (
            "arm.urdf",
            URDF_WITH_FIVE_JOINTS.replace(
                '<link name="l1"/>', '<link name="l1"/><xacro:arg name="p"/>'
            ),
        ),
        # the suffix, whatever is inside
        ("arm.xacro", URDF_WITH_FIVE_JOINTS),
    ],
    ids=["property", "include", "namespace", "undeclared", "suffix"],
)
def test_xacro_files_are_refused_with_the_command_to_expand_them(tmp_path, name, text):
    assert text != URDF_WITH_FIVE_JOINTS or name.endswith(".xacro")
    path = write_urdf(tmp_path / name, text)
    with pytest.raises(RobotFileError) as info:
        load_robot(path, tool_frame="tool")
    assert str(info.value) == (
        f"{path}: this is a xacro file; expand it first: xacro {path} > robot.urdf "
        "(then give robot.urdf)"
    )


# ------------------------------------------------------------------------- millimetres


def _scaled_xyz(text: str, factor: float, count: int = 0) -> str:
    def scale(m: re.Match) -> str:
        return 'xyz="' + " ".join(f"{float(v) * factor:g}" for v in m.group(1).split()) + '"'

    return re.sub(r'(?<=<origin )xyz="([^"]+)"', scale, text, count=count)


def _scaled_pos(text: str, factor: float) -> str:
    def scale(m: re.Match) -> str:
        return ' pos="' + " ".join(f"{float(v) * factor:.9g}" for v in m.group(1).split()) + '"'

    return re.sub(r' pos="([^"]+)"', scale, text)


@pytest.mark.parametrize(
    "text, longest",
    [
        (_scaled_xyz(URDF_WITH_FIVE_JOINTS, 1000), r"\(lift to elbow\) 100 m"),
        # one origin in millimetres, the others in metres
        (
            URDF_WITH_FIVE_JOINTS.replace('xyz="0.1 0 0"', 'xyz="100 0 0"', 1),
            r"lift to elbow\) 100 m",
        ),
        # every segment under 2 m, 6.84 m in all
        (_scaled_xyz(URDF_WITH_FIVE_JOINTS, 18), "the arm is 6.84 m long"),
    ],
    ids=["all", "one", "long"],
)
def test_lengths_in_millimetres_are_refused(tmp_path, text, longest):
    """A URDF in millimetres loaded, reached 440 m and answered "optimal" with wrong angles;
    a target in metres was then refused as millimetres."""
    assert text != URDF_WITH_FIVE_JOINTS
    with pytest.raises(RobotFileError, match=longest) as info:
        load_robot(write_urdf(tmp_path / "mm.urdf", text), tool_frame="tool")
    assert str(info.value).endswith(
        "the lengths look like millimetres; robot files are in metres: scale every length "
        "in the file by 0.001"
    )


def test_a_long_arm_within_the_bounds_loads(tmp_path):
    """Ten times the toy arm (0.38 m -> 3.8 m, segments up to 1 m) is no millimetre file."""
    robot = load_robot(
        write_urdf(tmp_path / "big.urdf", _scaled_xyz(URDF_WITH_FIVE_JOINTS, 10)), tool_frame="tool"
    )
    assert robot.chain.A[2, 0, 3] == pytest.approx(1.0)


def test_mjcf_in_millimetres_is_refused(reference_dir, tmp_path):
    path = tmp_path / "mm.xml"
    path.write_text(_scaled_pos(_reference_mjcf(reference_dir), 1000))
    with pytest.raises(RobotFileError, match="the lengths look like millimetres"):
        load_robot(path, tool_axis="x")


def test_cli_refuses_a_millimetre_file_in_one_line(tmp_path):
    from test_hostile_inputs import _refused

    write_urdf(tmp_path / "mm.urdf", _scaled_xyz(URDF_WITH_FIVE_JOINTS, 1000))
    argv = ["ik", "--urdf", "mm.urdf", "--tool-frame", "tool", "--target", "0.2", "0", "0.1"]
    _refused(argv + ["--approach", "1", "0", "0", "--json"], tmp_path, "look like millimetres")


# ------------------------------------------------------------------------ angle units


def test_mjcf_radian_ranges_read_as_degrees_are_refused(reference_dir, tmp_path):
    """Without <compiler angle="radian"> MuJoCo read the SO-101's ranges as +-1.9 deg: every
    target was out of reach."""
    text = _reference_mjcf(reference_dir)
    path = tmp_path / "noangle.xml"
    path.write_text(text.replace(' angle="radian"', "", 1))
    assert path.read_text() != text
    with pytest.raises(JointLimitError) as info:
        load_robot(path, tool_axis="x")
    message = str(info.value)
    assert "every arm joint's range is within +-3.2 deg (shoulder_pan -1.92..1.92" in message
    assert message.endswith(
        'add angle="radian" to its <compiler> element (or write the ranges in degrees)'
    )


def _ranges_in_degrees(text: str) -> str:
    def degrees(m: re.Match) -> str:
        return (
            'range="' + " ".join(f"{math.degrees(float(v)):.3f}" for v in m.group(1).split()) + '"'
        )

    return re.sub(r'range="([^"]+)"', degrees, text)


def test_mjcf_degree_ranges_under_angle_radian_are_refused(reference_dir, tmp_path):
    path = tmp_path / "deg.xml"
    path.write_text(_ranges_in_degrees(_reference_mjcf(reference_dir)))
    with pytest.raises(JointLimitError) as info:
        load_robot(path, tool_axis="x")
    message = str(info.value)
    assert "joint 'shoulder_pan' has the range -110 110 (and 4 more arm joints)" in message
    assert "it looks like degrees; write the ranges in radians (-1.92 1.92)" in message


def test_urdf_limits_in_degrees_are_refused(tmp_path):
    """URDF limits are radians; -110 110 was taken as "a turn or more", -180..180 deg."""
    text = URDF_WITH_FIVE_JOINTS.replace('lower="-1.5" upper="1.5"', 'lower="-86" upper="86"')
    with pytest.raises(JointLimitError) as info:
        load_robot(write_urdf(tmp_path / "deg.urdf", text), tool_frame="tool")
    assert str(info.value) == (
        f"{tmp_path / 'deg.urdf'}: joint 'pan' has limits -86 86 (and 3 more arm joints), "
        "more than two turns from zero in radians (URDF limits are radians): they look like "
        "degrees; write them in radians (-1.501 1.501)"
    )


@pytest.mark.parametrize("bound", ["3.14159", "6.2832", "12.566"])
def test_urdf_limits_up_to_two_turns_are_radians(tmp_path, bound):
    """Half a turn each way is a range; a turn or two each way (a continuous joint written
    with limits) is a full turn, with a note, as before."""
    text = URDF_WITH_FIVE_JOINTS.replace(
        'lower="-3" upper="3"', f'lower="-{bound}" upper="{bound}"'
    )
    with pytest.warns(UserWarning) as caught:
        robot = load_robot(write_urdf(tmp_path / "roll.urdf", text), tool_frame="tool")
    assert robot.upper[4] == pytest.approx(min(float(bound), math.pi), abs=1e-5)
    full_turn = [w for w in caught if "taken as -180 to 180 deg" in str(w.message)]
    assert len(full_turn) == (0 if bound == "3.14159" else 1)


def test_a_tool_frame_off_the_roll_axis_is_said(reference_dir, tmp_path):
    """A tool frame turned 17 deg off the wrist_roll axis, with no axis of it along the
    roll: the arm-plane analysis does not hold, and loading says so (it answered 'optimal'
    with an explanation that the approach lies in the arm plane)."""
    from planner.model import ConventionNote

    text = (reference_dir / "so101" / "so101_new_calib.urdf").read_text()
    line = '<origin xyz="-0.0079 -0.000218121 -0.0981274" rpy="0 3.14159 0"/>'
    assert line in text
    path = tmp_path / "tilted.urdf"
    path.write_text(text.replace(line, line.replace('rpy="0 3.14159 0"', 'rpy="0.3 3.14159 0.2"')))
    with pytest.warns(ConventionNote, match=r"1\d\.\d deg off the wrist_roll axis"):
        load_robot(str(path), tool_frame="gripper_frame_link")
    # the reference file itself: no such note
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_robot(
            str(reference_dir / "so101" / "so101_new_calib.urdf"), tool_frame="gripper_frame_link"
        )
    assert not any("off the wrist_roll axis" in str(w.message) for w in caught)


def test_a_root_link_away_from_the_arm_base_is_said(reference_dir, tmp_path):
    """A URDF whose root is a table link 0.75 m below the arm's base link: targets are read
    in the root link's frame, which is said (the audit's targets were all 0.75 m off, out of
    reach, without a word); naming the base frame reads them in the arm's, without a note."""
    import warnings

    from planner.model import ConventionNote

    text = (reference_dir / "so101" / "so101_new_calib.urdf").read_text()
    head = '<link name="base_link">'
    assert head in text
    table = (
        '<link name="table_link"/>\n  <joint name="table_to_base" type="fixed">\n'
        '    <origin xyz="0 0 0.75" rpy="0 0 0.3"/>\n    <parent link="table_link"/>\n'
        '    <child link="base_link"/>\n  </joint>\n  '
    )
    path = tmp_path / "on_table.urdf"
    path.write_text(text.replace(head, table + head, 1))
    with pytest.warns(ConventionNote, match=r"root link 'table_link'.*750\.0 mm and 17\.2 deg"):
        load_robot(str(path), tool_frame="gripper_frame_link")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_robot(str(path), tool_frame="gripper_frame_link", base_frame="base_link")
    assert not any("root link" in str(w.message) for w in caught)
