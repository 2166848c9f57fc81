"""planner describe: the arm's geometry, measured on its kinematic chain."""

from __future__ import annotations

import argparse
import math

from rich.console import Console
from rich.table import Table

from planner.cli._common import HelpFormatter, add_robot_arguments, print_json, robot_from_args
from planner.kinematics import analyse_geometry

HELP = "measure an arm's geometry: axes, offsets, reach, the arm plane"
EPILOG = """\
examples:
  planner describe --robot so101
  planner describe --urdf so101_new_calib.urdf --tool-frame gripper_frame_link --json

JSON keys (one object, SI units as named; the README's table says what each is): robot,
joint_names, joint_axes_at_zero, topology_ok, topology_issues, axis_angles_deg,
pan_axis_point_m, pan_axis_direction, arm_plane_normal, lateral_offsets_m,
tool_offset_from_roll_axis_m, tool_along_roll_axis_m, link_lengths_m, joint_limits_deg,
max_horizontal_reach_m, tool_height_range_m, max_out_of_plane_axis, samples.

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
    console = Console()
    console.print(f"[bold]{robot.name}[/bold] ({robot.source}), tool frame {robot.tool_frame!r}")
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
    for col in ("joint", "axis", "min", "max", "travel"):
        t.add_column(col, justify="right" if col in ("min", "max", "travel") else "left")
    for name in g.joint_names:
        ax = g.joint_axes_at_zero[name]
        lo, hi = g.joint_limits_deg[name]
        t.add_row(
            name,
            "(" + ", ".join(f"{a:+.3f}" for a in ax) + ")",
            f"{lo:.1f}",
            f"{hi:.1f}",
            f"{hi - lo:.1f}",
        )
    console.print(t)

    f = Table(title="geometry", show_header=False)
    f.add_column("figure")
    f.add_column("value", justify="right")
    px, py = g.pan_axis_point_m
    f.add_row("pan axis crosses z = 0 at", f"({px:.5f}, {py:.5f}) m")
    f.add_row(
        "arm-plane normal at zero", "(" + ", ".join(f"{a:+.4f}" for a in g.arm_plane_normal) + ")"
    )
    for k, v in g.lateral_offsets_m.items():
        f.add_row(f"lateral offset: {k.replace('_', ' ')}", _mm(v))
    f.add_row("tool point off the wrist_roll axis", _mm(g.tool_offset_from_roll_axis_m))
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
