"""planner map: where each kind of approach works, as a map of radius and height."""

from __future__ import annotations

import argparse
import math

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

from planner.cli._common import (
    HelpFormatter,
    add_robot_arguments,
    finite_vector,
    print_json,
    robot_from_args,
)
from planner.io import check_output_file
from planner.maps import reach_map

HELP = "approach error over a grid of radius and height in the arm plane"
EPILOG = """\
examples:
  planner map --robot so101 --approach down --plot down.png
  planner map --robot so101 --approach radial --mode weighted --step 0.01 --json
  planner map --robot so101 --approach pitch:45 --radius 0.1 0.4 --height 0 0.3 --npz map.npz

The grid lies in the vertical plane of the arm at pan 0 (radius from the pan axis, height
in the base frame). --approach: down (straight down), radial (horizontal, outward) or
pitch:DEG (DEG below horizontal). --mode exact: the certified exact-position error with
the arm at pan 0 (NaN where the cell is out of reach); weighted: the 1000 : 1 weighted
optimum over all joints.

JSON keys: robot, approach, mode, radius_m (list), height_m (list), error_deg (rows per
height, null where out of reach), position_error_mm (same shape).
NPZ arrays: radius_m, height_m, error_deg, position_error_mm, q_rad.

exit status: 0 done, 2 bad input.
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "map", help=HELP, description=HELP, epilog=EPILOG, formatter_class=HelpFormatter
    )
    add_robot_arguments(p)
    p.add_argument(
        "--approach",
        default="down",
        metavar="down|radial|pitch:DEG",
        help="required approach (default down)",
    )
    p.add_argument(
        "--mode",
        choices=("exact", "weighted"),
        default="exact",
        help="exact position or 1000:1 weighted (default exact)",
    )
    p.add_argument(
        "--radius",
        nargs=2,
        type=float,
        default=[0.0, 0.45],
        metavar=("R0", "R1"),
        help="radius range from the pan axis [m] (default 0 0.45)",
    )
    p.add_argument(
        "--height",
        nargs=2,
        type=float,
        default=[-0.10, 0.40],
        metavar=("Z0", "Z1"),
        help="height range, base frame [m] (default -0.10 0.40)",
    )
    p.add_argument(
        "--step", type=float, default=0.005, metavar="M", help="grid step [m] (default 0.005)"
    )
    p.add_argument("--plot", metavar="FILE.png", help="save the map as a heat map")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="print the map as JSON")
    out.add_argument("--npz", metavar="FILE", help="save the arrays to an .npz file")
    p.add_argument("--force", action="store_true", help="replace existing output files")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    robot = robot_from_args(args)
    radius = finite_vector(args.radius, "--radius")
    height = finite_vector(args.height, "--height")
    if args.plot:
        check_output_file(args.plot, (".png",), "plot", args.force)
    if args.npz:
        check_output_file(args.npz, (".npz",), "arrays", args.force)
    console = Console(stderr=True)
    n_cells = (abs(radius[1] - radius[0]) / max(args.step, 1e-9) + 1) * (
        abs(height[1] - height[0]) / max(args.step, 1e-9) + 1
    )
    show = n_cells > 5000 and console.is_terminal
    with Progress(
        TextColumn("map"), BarColumn(), TimeRemainingColumn(), console=console, disable=not show
    ) as bar:
        task = bar.add_task("map", total=1.0)

        def progress(done: int, total: int) -> None:
            bar.update(task, completed=done / max(total, 1))

        m = reach_map(robot, args.approach, args.mode, radius, height, args.step, progress=progress)
    if args.plot:
        from planner.io.plots import plot_map

        plot_map(args.plot, robot.name, m)
    if args.npz:
        from planner.io.plots import save_npz

        save_npz(
            args.npz,
            {
                "radius_m": m.radius_m,
                "height_m": m.height_m,
                "error_deg": m.error_deg,
                "position_error_mm": m.position_error_mm,
                "q_rad": m.q,
            },
        )
    if args.json:

        def rows(a):
            return [[None if not math.isfinite(v) else float(v) for v in row] for row in a]

        print_json(
            {
                "robot": robot.name,
                "approach": m.approach,
                "mode": m.mode,
                "radius_m": [float(v) for v in m.radius_m],
                "height_m": [float(v) for v in m.height_m],
                "error_deg": rows(m.error_deg),
                "position_error_mm": rows(m.position_error_mm),
            }
        )
        return 0
    out = Console()
    e = m.error_deg
    fin = np.isfinite(e)
    out.print(
        f"{robot.name}: approach {m.approach}, {m.mode} mode, {e.shape[1]} x {e.shape[0]} cells "
        f"(radius {m.radius_m[0]:.3f}..{m.radius_m[-1]:.3f} m, height {m.height_m[0]:.3f}.."
        f"{m.height_m[-1]:.3f} m)"
    )
    if fin.any():
        out.print(
            f"reachable cells: {int(fin.sum())}; error <= 2 deg in {int((e[fin] <= 2).sum())}, "
            f"<= 10 deg in {int((e[fin] <= 10).sum())}; smallest {np.nanmin(e):.2f} deg"
        )
    else:
        out.print("no cell is reachable")
    if args.plot:
        out.print(f"plot written to {args.plot}")
    if args.npz:
        out.print(f"arrays written to {args.npz}")
    return 0
