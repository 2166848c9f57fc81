"""Robot files with a mistake that MuJoCo's compiler accepts: lengths in millimetres, angles
in the other unit, xacro sources, and elements that multiply into thousands of bodies.
Each is refused with a one-line error that names the fix, before any answer is given."""

from __future__ import annotations

import re

import pytest
from utils import URDF_WITH_FIVE_JOINTS, write_urdf

from planner import RobotFileError, load_robot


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
