"""The geometry analysis against the figures in reference/README.md, measured on SO-101's
so101_new_calib.urdf, and its report for arms that do not have the planner's topology."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from utils import URDF_WITH_FIVE_JOINTS, write_urdf

from planner import ArmGeometry, analyse_geometry, fk_position_axis, load_robot


@pytest.fixture(scope="module")
def so101_geometry(so101) -> ArmGeometry:
    return analyse_geometry(so101)


def test_so101_axes_at_zero(so101_geometry):
    """Reference: pan (0, 0, -1), the flex joints (0, 1, 0), roll (-1, 0, 0); the file's rpy
    values are rounded to 1.5708 and 3.14159, hence 1e-5."""
    g = so101_geometry
    expected = {
        "shoulder_pan": [0, 0, -1],
        "shoulder_lift": [0, 1, 0],
        "elbow_flex": [0, 1, 0],
        "wrist_flex": [0, 1, 0],
        "wrist_roll": [-1, 0, 0],
    }
    for name, axis in expected.items():
        assert np.abs(np.array(g.joint_axes_at_zero[name]) - axis).max() <= 1e-5, name
    assert g.topology_ok
    assert g.topology_issues == ()
    assert np.abs(np.array(g.arm_plane_normal) - [0, 1, 0]).max() <= 1e-5
    assert np.abs(np.array(g.pan_axis_direction) - [0, 0, -1]).max() <= 1e-5


def test_so101_offsets(so101_geometry):
    g = so101_geometry
    assert g.pan_axis_point_m[0] == pytest.approx(0.0388353, abs=1e-6)
    assert g.pan_axis_point_m[1] == pytest.approx(0.0, abs=1e-6)
    for k in ("shoulder_lift_frame", "elbow_flex_frame", "wrist_flex_frame"):
        assert abs(g.lateral_offsets_m[k]) == pytest.approx(0.0183, abs=5e-5), k  # 18.3 mm
    assert abs(g.lateral_offsets_m["wrist_roll_axis"]) == pytest.approx(0.00018, abs=5e-6)
    assert abs(g.lateral_offsets_m["wrist_roll_axis"]) < 0.0005
    assert g.tool_offset_from_roll_axis_m == pytest.approx(0.0079, abs=1e-4)  # 7.9 mm
    assert g.tool_along_roll_axis_m == pytest.approx(0.0981, abs=1e-4)  # 98.1 mm


def test_so101_link_lengths(so101_geometry):
    """Axis-to-axis distances in the arm plane. The reference's "0.11257 m upper arm,
    0.1349 m forearm" are the components along each link; the joint origins also step
    0.028 m and 0.0052 m across it, so the lengths are their hypotenuses (1e-6 m)."""
    g = so101_geometry
    assert g.link_lengths_m["upper_arm"] == pytest.approx(math.hypot(0.11257, 0.028), abs=1e-6)
    assert g.link_lengths_m["forearm"] == pytest.approx(math.hypot(0.1349, 0.0052), abs=1e-6)


def test_so101_reach_and_heights(so101_geometry, so101):
    g = so101_geometry
    assert g.max_horizontal_reach_m == pytest.approx(0.4408, abs=5e-4)
    assert g.tool_height_range_m[0] == pytest.approx(-0.2249, abs=5e-4)
    assert g.tool_height_range_m[1] == pytest.approx(0.5270, abs=5e-4)
    # the refined extremes bound every sampled configuration (another seed, 1e-12 m)
    pos, _ = fk_position_axis(so101.chain, so101.random_configurations(50_000, seed=99))
    radius = np.hypot(pos[:, 0] - g.pan_axis_point_m[0], pos[:, 1] - g.pan_axis_point_m[1])
    assert radius.max() <= g.max_horizontal_reach_m + 1e-6  # the pan axis is 2.7e-6 off vertical
    assert pos[:, 2].min() >= g.tool_height_range_m[0] - 1e-12
    assert pos[:, 2].max() <= g.tool_height_range_m[1] + 1e-12


def test_so101_out_of_plane(so101_geometry):
    """Reference: never more than 1.0e-5 over 20,000 configurations; acceptance 2e-5."""
    assert so101_geometry.samples == 20_000
    assert 0.0 < so101_geometry.max_out_of_plane_axis <= 1.0e-5


def test_so101_limits_in_degrees(so101_geometry):
    limits = so101_geometry.joint_limits_deg
    assert limits["shoulder_pan"] == pytest.approx([-110.0, 110.0], abs=1e-3)
    assert limits["shoulder_lift"] == pytest.approx([-100.0, 100.0], abs=1e-3)
    assert limits["wrist_roll"] == pytest.approx(
        [math.degrees(-2.74385), math.degrees(2.84121)], abs=1e-9
    )


def test_to_dict_is_plain_json(so101_geometry):
    d = so101_geometry.to_dict()
    again = json.loads(json.dumps(d, allow_nan=False))
    assert again == d
    assert set(d) == {f.name for f in ArmGeometry.__dataclass_fields__.values()}


@pytest.mark.parametrize("name", ["so100", "koch", "lekiwi"])
def test_other_builtins_have_the_topology(name, request):
    g = analyse_geometry(request.getfixturevalue(name), samples=2_000)
    assert g.topology_ok, g.topology_issues
    assert g.max_out_of_plane_axis <= 1e-5
    assert abs(g.lateral_offsets_m["wrist_roll_axis"]) <= 0.002  # Koch: 1.67 mm
    # the built-in tool frames sit about 8 mm off the roll axis (SO-100 by definition)
    assert g.tool_offset_from_roll_axis_m == pytest.approx(0.0079, abs=2e-4)


def test_deterministic(koch):
    a = analyse_geometry(koch, samples=500, seed=3)
    b = analyse_geometry(koch, samples=500, seed=3)
    assert a == b


def _tilted(text: str, joint: str, axis: str) -> str:
    marker = f'name="{joint}" type="revolute">'
    start = text.index(marker)
    end = text.index("</joint>", start)
    block = text[start:end]
    old_axis = block[block.index("<axis") : block.index("/>", block.index("<axis")) + 2]
    return text[:start] + block.replace(old_axis, f'<axis xyz="{axis}"/>') + text[end:]


@pytest.mark.parametrize(
    ("joint", "axis", "issue"),
    [
        ("elbow", "0 1 0.05", "elbow_flex axis is 2.862 deg off the shoulder_lift axis"),
        ("wrist", "0.05 1 0", "wrist_flex axis is 2.862 deg off the shoulder_lift axis"),
        ("roll", "1 0.1 0", "wrist_roll axis does not lie in the arm plane"),
        ("pan", "0 0.1 1", "shoulder_pan axis is not perpendicular to the flex axes"),
    ],
)
def test_other_topologies_are_reported(tmp_path, joint, axis, issue):
    path = write_urdf(tmp_path / "bent.urdf", _tilted(URDF_WITH_FIVE_JOINTS, joint, axis))
    g = analyse_geometry(load_robot(path, tool_frame="tool"), samples=500)
    assert not g.topology_ok
    assert any(issue in text for text in g.topology_issues), g.topology_issues


def test_toy_arm_figures(tmp_path):
    """Known answers on the toy arm of tests/utils.py (1e-9 m)."""
    g = analyse_geometry(load_robot(write_urdf(tmp_path / "toy.urdf"), tool_frame="tool"))
    assert g.topology_ok
    assert g.link_lengths_m == pytest.approx({"upper_arm": 0.1, "forearm": 0.1}, abs=1e-9)
    assert g.tool_offset_from_roll_axis_m == pytest.approx(0.0, abs=1e-9)
    assert g.tool_along_roll_axis_m == pytest.approx(0.05, abs=1e-9)
    assert all(abs(v) <= 1e-12 for v in g.lateral_offsets_m.values())
    assert g.pan_axis_point_m == pytest.approx([0.0, 0.0], abs=1e-12)
    assert g.max_out_of_plane_axis <= 1e-12
