"""planner map: where each kind of approach works, in the arm plane or over a desk."""

from __future__ import annotations

import argparse
import math

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

from planner.cli._common import (
    HelpFormatter,
    add_robot_arguments,
    console,
    finite_vector,
    number,
    path,
    print_json,
    robot_from_args,
)
from planner.cli.commands import command_help
from planner.errors import InputError
from planner.io import check_output_file
from planner.maps import MAX_CELLS, desk_map, desk_range, parse_approach, reach_map
from planner.maps.cells import check_cells, grid_axis
from planner.model import axis_angles_hint

HELP = command_help("map")
EPILOG = f"""\
examples:
  planner map --robot so101 --approach down --step 0.01 --plot down.png --force
  planner map --robot so101 --approach radial --mode weighted --step 0.01 --json
  planner map --robot so101 --approach pitch:45 --radius 0.1 0.4 \\
      --height 0 0.3 --npz map.npz --force
  planner map --robot so101 --desk --height 0.05 --axis 0 1 0 \\
      --plot desk.png --force
  planner map --robot lekiwi --desk --height 0.10 --axis 1 0 0 --x 0 0.5 \\
      --y -0.3 0.3 --json

What a cell means: the number planner ik prints for that point and approach, over all five
joints (shoulder_pan included). --mode exact (default): the smallest approach error with
the tool point exactly on the cell, as planner ik --exact-position gives it, with its
certified lower bound; null/NaN where no configuration inside the joint limits puts the
tool point there. --mode weighted: the approach and position errors of the 1000 : 1
weighted optimum, as planner ik gives it, in every cell (out of reach, the tool point
stops short of the cell). Like planner ik, a map knows the joints and their limits, not
the scene: a cell inside the table, the chassis or the arm's own links can count as
reached (planner check and planner trajectory judge those).

Arm-plane map (default): the grid lies in the vertical plane through the pan axis that the
arm reaches along at q = 0 (--radius from the pan axis, --height Z0 Z1 in the arm's base frame;
for LeKiwi that is the arm's mount, 89 mm above the floor the desk map measures from).
--approach: down (straight down), radial (horizontal, outward) or pitch:DEG (DEG below
horizontal), the same in every cell.

Desk map (--desk): the grid is x and y (--x, --y; default a square about the pan axis as
wide as the reach) at --height Z, in the base frame of a fixed arm or in the mobile base's
frame for LeKiwi (on the floor under the base centre, x forward: a height below 0 is
refused); --axis is the required
approach axis in that frame, the same direction in every cell. --plot draws it from
above with the arm base and the pan axis, a contour at --tolerance DEG (default 5), and
the cells out of reach marked.

A map has at most {MAX_CELLS:,} cells; an SO-101 cell takes about 0.1 ms (exact)
to 0.35 ms (weighted) on an idle core, a cell out of reach about 0.2 ms (exact) to
0.9 ms (weighted) (a Koch exact cell up to four times that), so the largest map takes
from under a minute to about four minutes.

JSON (one object; schema in docs/json/map.schema.json), arm plane: robot, approach, mode,
radius_m (list), height_m (list), then approach_error_deg, position_error_mm and
lower_bound_deg as rows per height (approach_error_deg and position_error_mm null where
out of reach in exact mode, lower_bound_deg null where out of reach in either mode).
Desk: robot, mode, frame ("base" or "mobile base"), height_m, axis, x_m (list), y_m
(list), then approach_error_deg, position_error_mm, lower_bound_deg and reachable as rows
per y (nulls as above).
NPZ arrays: the same grids and arrays, and q_rad (joint angles per cell).

exit status: 0 done, 2 bad input.
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "map", help=HELP, description=HELP, epilog=EPILOG, formatter_class=HelpFormatter
    )
    add_robot_arguments(p)
    p.add_argument(
        "--desk",
        action="store_true",
        help="map a horizontal plane (x, y at --height Z) for one --axis instead of the arm plane",
    )
    p.add_argument(
        "--approach",
        default=None,
        metavar="down|radial|pitch:DEG",
        help="arm-plane map: required approach (default down)",
    )
    p.add_argument(
        "--axis",
        nargs=3,
        type=number,
        default=None,
        metavar=("AX", "AY", "AZ"),
        help="desk map: required approach axis, map frame",
    )
    p.add_argument(
        "--mode",
        choices=("exact", "weighted"),
        default="exact",
        help="exact position (certified) or the 1000:1 weighted optimum (default exact)",
    )
    p.add_argument(
        "--radius",
        nargs=2,
        type=number,
        default=None,
        metavar=("R0", "R1"),
        help="arm-plane map: radius range from the pan axis [m] (default 0 0.45)",
    )
    p.add_argument(
        "--height",
        nargs="+",
        type=number,
        default=None,
        metavar="Z",
        help="arm-plane map: height range Z0 Z1, base frame [m] (default -0.10 0.40); "
        "desk map: the plane's height Z [m] (required)",
    )
    p.add_argument(
        "--x",
        nargs=2,
        type=number,
        default=None,
        metavar=("X0", "X1"),
        help="desk map: x range [m]",
    )
    p.add_argument(
        "--y",
        nargs=2,
        type=number,
        default=None,
        metavar=("Y0", "Y1"),
        help="desk map: y range [m]",
    )
    p.add_argument(
        "--step",
        type=number,
        default=None,
        metavar="M",
        help="grid step [m] (default 0.005 in the arm plane, 0.02 on the desk)",
    )
    p.add_argument(
        "--tolerance",
        type=number,
        default=None,
        metavar="DEG",
        help="desk map: the plot's contour [deg] (default 5)",
    )
    p.add_argument("--plot", type=path, metavar="FILE.png", help="save the map as a heat map")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="print the map as JSON")
    out.add_argument("--npz", type=path, metavar="FILE", help="save the arrays to an .npz file")
    p.add_argument("--force", action="store_true", help="replace existing output files")
    p.set_defaults(run=run)


def _rows(a) -> list:
    return [[None if not math.isfinite(v) else float(v) for v in row] for row in a]


def _check_args(args: argparse.Namespace) -> None:
    """One-line errors for options that do not go together."""
    if args.desk:
        for flag, value in (("--approach", args.approach), ("--radius", args.radius)):
            if value is not None:
                raise InputError(f"{flag} goes with the arm-plane map; the desk map takes --axis")
        if args.axis is None:
            raise InputError("--desk needs --axis AX AY AZ (the required approach axis)")
        hint = axis_angles_hint(args.axis, "--axis")
        if hint is not None:  # still read as a direction
            import warnings

            from planner.model import UnitsWarning

            warnings.warn(UnitsWarning(hint), stacklevel=1)
        if args.height is None or len(args.height) != 1:
            raise InputError("--desk needs --height Z (one height, metres)")
        if args.tolerance is not None and not (
            math.isfinite(args.tolerance) and 0 < args.tolerance <= 180
        ):
            raise InputError(f"--tolerance must be in (0, 180] deg, got {args.tolerance:g}")
        if args.tolerance is not None:
            from planner.model import radian_angles_hint

            hint = radian_angles_hint([args.tolerance], "--tolerance")
            if hint is not None:  # still read as degrees
                import warnings

                from planner.model import UnitsWarning

                warnings.warn(UnitsWarning(hint), stacklevel=1)
    else:
        for flag, value in (
            ("--axis", args.axis),
            ("--x", args.x),
            ("--y", args.y),
            ("--tolerance", args.tolerance),
        ):
            if value is not None:
                raise InputError(f"{flag} goes with --desk")
        if args.height is not None and len(args.height) != 2:
            raise InputError("--height takes two values Z0 Z1 in the arm plane (one with --desk)")
    if args.step is not None and not (math.isfinite(args.step) and args.step > 0):
        raise InputError(f"--step must be > 0 m, got {args.step:g}")


def _in_metres(values, flag: str) -> None:
    """A one-line error when a range or height of the grid lies beyond any reach: the
    values were most likely given in millimetres (:func:`planner.model.millimetres_hint`)."""
    from planner.model import millimetres_hint

    if values:
        far = millimetres_hint(values, max(abs(v) for v in values), flag)
        if far is not None:
            raise InputError(far)


def _grids(args: argparse.Namespace, robot) -> None:
    """The grid, checked with this command's flags (the library checks it again in its own
    words); fills in the defaults."""
    for flag, values in (("--x", args.x), ("--y", args.y), ("--radius", args.radius)):
        _in_metres(values, flag)
    _in_metres(args.height, "--height")
    if args.desk:
        args.step = 0.02 if args.step is None else args.step
        if args.x is None or args.y is None:
            dx, dy = desk_range(robot, args.step)
            args.x = args.x or list(dx)
            args.y = args.y or list(dy)
        X = grid_axis(*args.x, args.step, "--x", "--step")
        Y = grid_axis(*args.y, args.step, "--y", "--step")
        check_cells(len(X) * len(Y), f"--x, --y and --step ({len(X)} x {len(Y)})")
        return
    args.step = 0.005 if args.step is None else args.step
    args.radius = args.radius or [0.0, 0.45]
    args.height = args.height or [-0.10, 0.40]
    try:
        parse_approach(args.approach or "down")
    except InputError as exc:
        raise InputError(f"--{exc}") from None
    R = grid_axis(*args.radius, args.step, "--radius", "--step")
    Z = grid_axis(*args.height, args.step, "--height", "--step")
    if R[0] < 0:
        raise InputError(f"--radius must be >= 0 m, got {R[0]:g}")
    check_cells(len(R) * len(Z), f"--radius, --height and --step ({len(R)} x {len(Z)})")


def run(args: argparse.Namespace) -> int:
    _check_args(args)
    robot = robot_from_args(args)
    for flag in ("radius", "height", "x", "y", "axis"):
        value = getattr(args, flag)
        if value is not None:
            setattr(args, flag, finite_vector(value, f"--{flag}", nonzero=flag == "axis"))
    _grids(args, robot)
    if args.plot:
        check_output_file(args.plot, (".png",), "plot", args.force)
    if args.npz:
        check_output_file(args.npz, (".npz",), "arrays", args.force)
    err = Console(stderr=True)
    with Progress(
        TextColumn("map"),
        BarColumn(),
        TimeRemainingColumn(),
        console=err,
        disable=not err.is_terminal,
        transient=True,
    ) as bar:
        task = bar.add_task("map", total=1.0)

        def progress(done: int, total: int) -> None:
            bar.update(task, completed=done / max(total, 1))

        if args.desk:
            m = desk_map(
                robot,
                args.height[0],
                args.axis,
                args.x,
                args.y,
                args.step,
                args.mode,
                progress=progress,
            )
        else:
            m = reach_map(
                robot,
                args.approach or "down",
                args.mode,
                args.radius,
                args.height,
                args.step,
                progress=progress,
            )
    return _report_desk(args, robot, m) if args.desk else _report_plane(args, robot, m)


def _report_plane(args, robot, m) -> int:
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
                "approach_error_deg": m.error_deg,
                "position_error_mm": m.position_error_mm,
                "lower_bound_deg": m.lower_bound_deg,
                "reachable": m.reachable,
                "q_rad": m.q,
            },
        )
    if args.json:
        print_json(
            {
                "robot": robot.name,
                "approach": m.approach,
                "mode": m.mode,
                "radius_m": [float(v) for v in m.radius_m],
                "height_m": [float(v) for v in m.height_m],
                "approach_error_deg": _rows(m.error_deg),
                "position_error_mm": _rows(m.position_error_mm),
                "lower_bound_deg": _rows(m.lower_bound_deg),
            }
        )
        return 0
    out = console()
    out.print(
        f"{robot.name}: approach {m.approach}, {m.mode} mode, {len(m.radius_m)} x "
        f"{len(m.height_m)} cells (radius {m.radius_m[0]:.3f}..{m.radius_m[-1]:.3f} m, height "
        f"{m.height_m[0]:.3f}..{m.height_m[-1]:.3f} m)"
    )
    _summary(out, args, m)
    return 0


def _summary(out: Console, args: argparse.Namespace, m) -> None:
    e = m.error_deg
    reach = np.asarray(m.reachable, bool)
    if reach.any():
        er = e[reach]
        out.print(
            f"reachable cells: {int(reach.sum())} of {reach.size}; error <= 2 deg in "
            f"{int((er <= 2).sum())}, <= 10 deg in {int((er <= 10).sum())}; smallest "
            f"{float(np.min(er)):.2f} deg"
        )
    else:
        out.print("no cell is reachable")
    if m.mode == "weighted" and (~reach).any():
        out.print(
            f"out of reach: {int((~reach).sum())} cells (the weighted optimum stops short of "
            "them; see position_error_mm)"
        )
    if args.plot:
        out.print(f"plot written to {args.plot}")
    if args.npz:
        out.print(f"arrays written to {args.npz}")


def _report_desk(args, robot, m) -> int:
    tol = 5.0 if args.tolerance is None else float(args.tolerance)
    if args.plot:
        from planner.io.plots import plot_desk_map

        plot_desk_map(args.plot, robot.name, m, tol)
    if args.npz:
        from planner.io.plots import save_npz

        save_npz(
            args.npz,
            {
                "x_m": m.x_m,
                "y_m": m.y_m,
                "height_m": np.array(m.height_m),
                "axis": m.axis,
                "approach_error_deg": m.error_deg,
                "position_error_mm": m.position_error_mm,
                "lower_bound_deg": m.lower_bound_deg,
                "reachable": m.reachable,
                "q_rad": m.q,
            },
        )
    if args.json:
        print_json(
            {
                "robot": robot.name,
                "mode": m.mode,
                "frame": m.frame,
                "height_m": float(m.height_m),
                "axis": [float(v) for v in m.axis],
                "x_m": [float(v) for v in m.x_m],
                "y_m": [float(v) for v in m.y_m],
                "approach_error_deg": _rows(m.error_deg),
                "position_error_mm": _rows(m.position_error_mm),
                "lower_bound_deg": _rows(m.lower_bound_deg),
                "reachable": [[bool(v) for v in row] for row in m.reachable],
            }
        )
        return 0
    out = console()
    ax = ", ".join(f"{v:+.3f}" for v in m.axis)
    out.print(
        f"{robot.name}: desk at height {m.height_m:.3f} m ({m.frame} frame), axis ({ax}), "
        f"{m.mode} mode, {len(m.x_m)} x {len(m.y_m)} cells (x {m.x_m[0]:.3f}..{m.x_m[-1]:.3f} "
        f"m, y {m.y_m[0]:.3f}..{m.y_m[-1]:.3f} m)"
    )
    reach = np.asarray(m.reachable, bool)
    within = reach & (m.error_deg <= tol)
    out.print(f"reachable within {tol:g} deg: {int(within.sum())} cells")
    _summary(out, args, m)
    return 0
