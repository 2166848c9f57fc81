"""planner describe: the arm's geometry, measured on its kinematic chain."""

from __future__ import annotations

import argparse
import math

from rich.table import Table

from planner.cli._common import (
    HelpFormatter,
    add_robot_arguments,
    print_json,
    robot_from_args,
)
from planner.cli._common import console as make_console
from planner.cli.commands import command_help
from planner.kinematics import analyse_geometry

HELP = command_help("describe")
EPILOG = """\
examples:
  planner describe --robot so101
  planner describe --robot koch --json
  planner describe --urdf planner/model/builtin/so100.xml --tool-frame tool \\
      --zero middle

Your own file: --urdf so101_new_calib.urdf --tool-frame gripper_frame_link (the official
SO-101 URDF); --urdf so101.xml --tool-frame gripperframe --tool-axis x (MuJoCo
Menagerie's SO-101, whose approach is the site's x axis).

A user's file is shown in LeRobot's conventions: LeRobot joint names (the file's own in
the 'file joint' column), limits in LeRobot degrees, q_deg = q_file_deg - zero offset.

JSON keys (one object, SI units as named; schema in docs/json/describe.schema.json;
docs/describe.md says what each is): robot,
joint_names, joint_axes_at_zero, topology_ok, topology_issues, axis_angles_deg,
pan_axis_point_m, pan_axis_direction, arm_plane_normal, lateral_offsets_m,
tool_offset_from_roll_axis_m, tool_along_roll_axis_m, tool_point_side,
tool_offset_toward_moving_jaw_m, link_lengths_m, joint_limits_deg, max_horizontal_reach_m,
tool_height_range_m, max_out_of_plane_axis, samples, conventions (tool_frame,
tool_frame_chosen, tool_axis, jaw_axis, tool_axis_off_roll_deg, joint_names_from,
file_joint_names, zero, zero_offsets_deg, off_centre_joints).

exit status: 0 done (also when the topology is not the one the planner handles; the
report says why), 2 bad input.
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "describe", help=HELP, description=HELP, epilog=EPILOG, formatter_class=HelpFormatter
    )
    add_robot_arguments(p)
    p.add_argument("--json", action="store_true", help="print the analysis as JSON")
    p.set_defaults(run=run)


def _mm(v: float) -> str:
    return f"{v * 1000:.2f} mm"


def run(args: argparse.Namespace) -> int:
    robot = robot_from_args(args)
    g = analyse_geometry(robot)
    if args.json:
        print_json(g.to_dict())
        return 0
    console = make_console()
    c = g.conventions
    user = c.get("tool_frame_chosen") not in (None, "built-in")
    head = f"[bold]{robot.name}[/bold] ({robot.source}), tool frame {c['tool_frame']!r}"
    if user:
        chosen = "given" if c["tool_frame_chosen"] == "given" else "found by its name"
        head += (
            f" ({chosen}), approach along its {c['tool_axis']} axis "
            f"({c['tool_axis_off_roll_deg']:.4f} deg off the wrist_roll axis), jaw line its "
            f"{c['jaw_axis']} axis"
        )
    console.print(head)
    if user:
        names = {
            "lerobot": "the file's (LeRobot's)",
            "chain order": "LeRobot's, by place in the chain",
            "explicit": "LeRobot's, as mapped",
        }[c["joint_names_from"]]
        console.print(f"joint names: {names}")
        zero = {
            "file": "the file's",
            "middle": "the middle of each range (LeRobot's degree mode)",
            "offsets": "the given offsets",
        }[c["zero"]]
        far = c["off_centre_joints"]
        console.print(
            f"zero: {c['zero']!r}, {zero}: q_deg = q_file_deg - zero offset"
            + (f"; ranges far from centred on the file's zero: {', '.join(far)}" if far else "")
        )
    if g.topology_ok:
        console.print(
            "topology: shoulder_pan + three parallel flex joints + wrist_roll in the arm plane; "
            "the approach azimuth is locked to the arm plane"
        )
    else:
        console.print("[red]topology: not pan + parallel flex + in-plane roll:[/red]")
        for issue in g.topology_issues:
            console.print(f"  - {issue}")

    t = Table(title="joints (axes at zero, base frame; limits in LeRobot degrees)")
    columns = ["joint", "axis", "min", "max", "travel"]
    renamed = user and c["joint_names_from"] != "lerobot"
    shifted = user and any(c["zero_offsets_deg"].values())
    columns[1:1] = ["file joint"] * renamed + ["zero offset"] * shifted
    for col in columns:
        t.add_column(col, justify="left" if col in ("joint", "file joint", "axis") else "right")
    for name in g.joint_names:
        ax = g.joint_axes_at_zero[name]
        lo, hi = g.joint_limits_deg[name]
        row = [
            name,
            "(" + ", ".join(f"{a:+.3f}" for a in ax) + ")",
            f"{lo:.1f}",
            f"{hi:.1f}",
            f"{hi - lo:.1f}",
        ]
        row[1:1] = [c["file_joint_names"][name]] * renamed + [
            f"{c['zero_offsets_deg'][name]:.3f}"
        ] * shifted
        t.add_row(*row)
    console.print(t)

    f = Table(title="geometry", show_header=False)
    f.add_column("figure")
    f.add_column("value", justify="right", no_wrap=True)
    px, py = g.pan_axis_point_m
    f.add_row("pan axis crosses z = 0 at", f"({px:.5f}, {py:.5f}) m")
    f.add_row(
        "arm-plane normal at zero", "(" + ", ".join(f"{a:+.4f}" for a in g.arm_plane_normal) + ")"
    )
    for k, v in g.lateral_offsets_m.items():
        f.add_row(f"lateral offset: {k.replace('_', ' ')}", _mm(v))
    side = {
        "fixed jaw": ", fixed-jaw side",
        "moving jaw": ", moving-jaw side",
        "on the roll axis": ", on the roll axis",
    }.get(g.tool_point_side, " (no moving jaw in the model)")
    f.add_row("tool point off the wrist_roll axis", _mm(g.tool_offset_from_roll_axis_m) + side)
    f.add_row("tool point along the wrist_roll axis", _mm(g.tool_along_roll_axis_m))
    for k, v in g.link_lengths_m.items():
        f.add_row(f"link length: {k.replace('_', ' ')}", _mm(v))
    f.add_row("max horizontal reach from the pan axis", f"{g.max_horizontal_reach_m:.4f} m")
    lo, hi = g.tool_height_range_m
    f.add_row("tool-point height range (base frame)", f"{lo:.4f} m .. {hi:.4f} m")
    f.add_row(
        f"max out-of-plane tool-axis component ({g.samples} samples)",
        f"{g.max_out_of_plane_axis:.2e} ({math.degrees(math.asin(min(1, g.max_out_of_plane_axis))):.4f} deg)",
    )
    console.print(f)
    return 0
