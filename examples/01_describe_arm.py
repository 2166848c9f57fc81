"""Describe the built-in arms: what their five joints can and cannot do.

For each built-in robot (SO-101, SO-100, Koch v1.1, LeKiwi) this measures the geometry on
the kinematic chain, the same analysis as ``planner describe``, and says what each figure
means for a task: the arm plane that shoulder_pan aims, how far the tool point can leave
it, how far out and how high the arm reaches. Then it moves the LeKiwi base, and loads
an SO-101 description named as MuJoCo Menagerie names its joints (a copy of the built-in
model that the example writes into a temporary folder) through the same path as a user's
own file, and compares it with the built-in.

Run it from anywhere:

    python examples/01_describe_arm.py
"""

from __future__ import annotations

import math
import tempfile
import textwrap
import warnings
from pathlib import Path

import numpy as np

import planner
from planner import ConventionNote, analyse_geometry, builtin_robot_names, fk, load_robot

BUILTIN_SO101 = Path(planner.__file__).resolve().parent / "model" / "builtin" / "so101.xml"
MENAGERIE_NAMES = {
    "shoulder_pan": "Rotation",
    "shoulder_lift": "Pitch",
    "elbow_flex": "Elbow",
    "wrist_flex": "Wrist_Pitch",
    "wrist_roll": "Wrist_Roll",
}


def say(text: str) -> None:
    """Print text wrapped to 80 columns, continuation lines indented under it."""
    indent = text[: len(text) - len(text.lstrip())]
    lines = textwrap.wrap(
        text.lstrip(),
        80,
        initial_indent=indent,
        subsequent_indent=indent + "  ",
        break_long_words=False,
        break_on_hyphens=False,
    )
    print("\n".join(lines))


def describe(name: str) -> None:
    robot = load_robot(name)
    g = analyse_geometry(robot)
    say(f"== {name}: {robot.joint_names[0]} .. {robot.joint_names[-1]}, tool {robot.tool_frame!r}")
    travel = ", ".join(f"{j} {hi - lo:.0f}" for j, (lo, hi) in g.joint_limits_deg.items())
    say(f"   joint travel [deg]: {travel}")
    if not g.topology_ok:
        say("   NOT the pan + parallel flex + in-plane roll arm: " + "; ".join(g.topology_issues))
        return
    px, py = g.pan_axis_point_m
    tilt = math.degrees(math.acos(min(1.0, abs(g.pan_axis_direction[2]))))
    say(
        f"   shoulder_pan turns about an axis through ({px * 1000:.1f}, {py * 1000:.1f}) mm, "
        f"{tilt:.4f} deg from vertical; it aims the arm plane."
    )
    say(
        "   shoulder_lift, elbow_flex and wrist_flex are parallel "
        f"(within {max(g.axis_angles_deg['lift_vs_elbow'], g.axis_angles_deg['lift_vs_wrist_flex']):.4f} deg): "
        "everything past the pan joint moves in that plane."
    )
    roll = g.lateral_offsets_m["wrist_roll_axis"]
    off = g.tool_offset_from_roll_axis_m
    say(
        f"   the wrist_roll axis lies {abs(roll) * 1000:.2f} mm from the plane through the pan "
        f"axis; the tool point sits {off * 1000:.1f} mm off the roll axis, so turning wrist_roll "
        f"moves it at most {off * 1000:.1f} mm sideways: the only freedom across the plane."
    )
    out_deg = math.degrees(math.asin(min(1.0, g.max_out_of_plane_axis)))
    say(
        f"   over {g.samples:,} random configurations the approach axis left the arm plane by at "
        f"most {out_deg:.5f} deg: with the tool point fixed, its horizontal part points along "
        "the radial line from the pan axis. Only a vertical approach escapes that."
    )
    lo, hi = g.tool_height_range_m
    say(
        f"   reach: {g.max_horizontal_reach_m:.4f} m from the pan axis; tool-point height "
        f"{lo:+.4f} m .. {hi:+.4f} m in the base frame; links "
        f"{g.link_lengths_m['upper_arm'] * 1000:.1f} mm and {g.link_lengths_m['forearm'] * 1000:.1f} mm."
    )


def move_lekiwi() -> None:
    """The LeKiwi's yaw is the freedom the arm lacks: turning the base turns the arm plane."""
    lekiwi = load_robot("lekiwi")
    say("== lekiwi base: the same arm on a base whose planar pose (x, y, yaw) is a parameter")
    for pose in [(0.0, 0.0, 0.0), (0.5, 0.2, math.radians(90))]:
        moved = lekiwi.with_base_pose(*pose)
        T = moved.T_world_base
        pan_world = T[:3, :3] @ np.array([0.0388353, 0.0, 0.0]) + T[:3, 3]
        say(
            f"   base at x {pose[0]:.2f} m, y {pose[1]:.2f} m, yaw {math.degrees(pose[2]):.0f} deg: "
            f"arm base frame at ({T[0, 3]:.4f}, {T[1, 3]:.4f}, {T[2, 3]:.4f}) m, "
            f"pan axis at ({pan_world[0]:.4f}, {pan_world[1]:.4f}) m in the world"
        )


def compare_with_own_file() -> None:
    """Load a description with other joint names as a user's own file; check it."""
    text = BUILTIN_SO101.read_text()
    for lerobot_name, file_name in MENAGERIE_NAMES.items():
        text = text.replace(f'joint name="{lerobot_name}"', f'joint name="{file_name}"')
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "my_so101.xml"
        path.write_text(text)
        with warnings.catch_warnings(record=True) as notes:
            warnings.simplefilter("always", ConventionNote)
            own = load_robot(path, tool_frame="tool")
    builtin = load_robot("so101")
    q = builtin.random_configurations(10_000, seed=0)
    err = np.abs(fk(own.chain, q)[:, :3, 3] - fk(builtin.chain, q)[:, :3, 3]).max()
    c = own.conventions
    say(
        f"== my_so101.xml (joints {', '.join(c.file_joint_names)}) loaded as a user's file: "
        f"joint names from {c.joint_names_from}, now {', '.join(own.joint_names)}"
    )
    for note in notes:
        say(f"   note: {note.message}")
    say(f"   tool point matches the built-in so101 within {err:.1e} m over 10,000 configurations")


def main() -> None:
    for name in builtin_robot_names():
        describe(name)
    move_lekiwi()
    compare_with_own_file()


if __name__ == "__main__":
    main()
