"""planner ik and planner sweep: the best approach for a target, and how it degrades."""

from __future__ import annotations

import argparse
import math
import warnings

import numpy as np
from rich.table import Table

from planner.cli._common import (
    LARGE,
    MAX_MAGNITUDE,
    SMALL,
    HelpFormatter,
    add_robot_arguments,
    choose_kernels,
    console,
    finite_vector,
    number,
    path,
    print_json,
    robot_from_args,
    target_point,
    wrap_lines,
)
from planner.cli.commands import command_help
from planner.errors import InputError
from planner.ik import DEFAULT_WEIGHTS, IKResult, solve_ik
from planner.maps import DEFAULT_OFFSETS_DEG, azimuth_sweep
from planner.model import Robot, UnitsWarning, axis_angles_hint
from planner.model.conventions import TOOL_AXIS_TOL_RAD
from planner.verdict import explain_ik

IK_HELP = command_help("ik")
IK_EPILOG = """\
examples:
  planner ik --robot so101 --target 0.3388 0 0.15 --approach 1 0 0
  planner ik --robot so101 --target 0.3388 0 0.15 --approach 0.866 0.5 0 --json
  planner ik --robot so101 --target 0.25 0 0.05 --approach 0 0 -1 \\
      --exact-position

The target is the tool point [m] in the robot base frame; the approach is the direction
the gripper travels into the part (normalised). Weighted mode minimises
WP |p - p*|^2 + WA |a - a*|^2 (p in metres); --exact-position keeps the tool point on
the target and minimises the approach error alone.

JSON keys (one object; schema in docs/json/ik.schema.json): q_deg (LeRobot joint names,
LeRobot degrees), position_error_mm, approach_error_deg, lower_bound_deg (certified
bound with the tool point exactly on the target), exact_error_deg, azimuth_error_deg,
reachable, distance_to_reach_mm, active_limits, status (optimal | out_of_reach |
inaccurate), solver, tool_point_m, tool_axis, solve_time_ms, explanation. solve_time_ms
is wall-clock time and differs between runs; the rest is the same, byte for byte, for
the same input.

exit status: 0 done (also when the target is out of reach: status says so), 2 bad input.
"""

SWEEP_HELP = command_help("sweep")
SWEEP_EPILOG = """\
examples:
  planner sweep --robot so101 --target 0.3388 0 0.15
  planner sweep --robot so101 --target 0.3388 0 0.15 --offsets 0 30 --json
  planner sweep --robot so101 --target 0.3388 0 0.15 --plot sweep.png --force

Each row asks for a horizontal approach turned by OFFSET degrees (counter-clockwise seen
from above) from the radial direction through the pan axis, and solves the weighted IK.

JSON (one object; schema in docs/json/sweep.schema.json): robot, target_m, weights, and
rows, one object per offset: offset_deg, position_error_mm, approach_error_deg,
lower_bound_deg (exact-position bound), exact_error_deg, q_deg (LeRobot names), status.

exit status: 0 done, 2 bad input.
"""


MAX_OFFSETS = 1000
"""Most azimuth offsets one sweep solves."""


def _add_weights(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--weights",
        nargs=2,
        type=number,
        metavar=("WP", "WA"),
        default=None,
        help="weights of position [1/m^2] and approach-axis error, each from 1e-9 to 1e6 "
        "(default 1000 1)",
    )


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "ik", help=IK_HELP, description=IK_HELP, epilog=IK_EPILOG, formatter_class=HelpFormatter
    )
    add_robot_arguments(p)
    p.add_argument(
        "--target",
        nargs=3,
        type=number,
        required=True,
        metavar=("X", "Y", "Z"),
        help="tool point [m], base frame",
    )
    p.add_argument(
        "--approach",
        nargs=3,
        type=number,
        required=True,
        metavar=("AX", "AY", "AZ"),
        help="approach axis (normalised)",
    )
    _add_weights(p)
    p.add_argument(
        "--exact-position", action="store_true", help="keep the tool point exactly on the target"
    )
    p.add_argument(
        "--solver",
        choices=("auto", "ipopt", "newton"),
        default="auto",
        help="NLP solver (default auto: Newton, IPOPT where the optimality check fails)",
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(run=run_ik)

    s = sub.add_parser(
        "sweep",
        help=SWEEP_HELP,
        description=SWEEP_HELP,
        epilog=SWEEP_EPILOG,
        formatter_class=HelpFormatter,
    )
    add_robot_arguments(s)
    s.add_argument(
        "--target",
        nargs=3,
        type=number,
        required=True,
        metavar=("X", "Y", "Z"),
        help="tool point [m], base frame",
    )
    s.add_argument(
        "--offsets",
        nargs="+",
        type=number,
        default=list(DEFAULT_OFFSETS_DEG),
        metavar="DEG",
        help="azimuth offsets from radial [deg], at most 1000 (default 0 5 10 20 30 45 60 90)",
    )
    _add_weights(s)
    s.add_argument(
        "--solver", choices=("auto", "ipopt", "newton"), default="auto", help="NLP solver"
    )
    s.add_argument("--json", action="store_true", help="print the rows as JSON")
    s.add_argument(
        "--plot", type=path, metavar="FILE.png", help="save a plot of error against offset"
    )
    s.add_argument("--force", action="store_true", help="replace existing output files")
    s.set_defaults(run=run_sweep)


def q_deg(robot: Robot, q: np.ndarray) -> dict[str, float]:
    return {n: math.degrees(float(v)) for n, v in zip(robot.joint_names, q, strict=True)}


def ik_dict(robot: Robot, r: IKResult) -> dict:
    return {
        "q_deg": q_deg(robot, r.q),
        "position_error_mm": r.position_error_mm,
        "approach_error_deg": r.approach_error_deg,
        "lower_bound_deg": r.lower_bound_deg if math.isfinite(r.lower_bound_rad) else None,
        "exact_error_deg": math.degrees(r.exact_error_rad)
        if math.isfinite(r.exact_error_rad)
        else None,
        "azimuth_error_deg": math.degrees(r.azimuth_error_rad)
        if math.isfinite(r.azimuth_error_rad)
        else None,
        "reachable": r.reachable,
        "distance_to_reach_mm": 1000.0 * r.distance_to_reach_m,
        "active_limits": list(r.active_limits),
        "status": r.status,
        "solver": r.solver,
        "tool_point_m": [float(x) for x in r.tool_point],
        "tool_axis": [float(x) for x in r.tool_axis],
        "solve_time_ms": 1000.0 * r.solve_time_s,
    }


def _vec(v) -> str:
    """A vector as one word per number, e.g. (0.3388, 0, 0.15)."""
    return "(" + ", ".join(f"{float(x):g}" for x in v) + ")"


def _fmt(v, spec=".2f") -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def _weights(args: argparse.Namespace) -> list[float]:
    """--weights, each from the solver's least weight to the command line's largest
    number (the range --help gives)."""
    from planner.ik import MIN_WEIGHT

    weights = [float(w) for w in (args.weights or DEFAULT_WEIGHTS)]
    if not all(math.isfinite(w) and MIN_WEIGHT <= w <= MAX_MAGNITUDE for w in weights):
        raise InputError(
            f"--weights must each be from {MIN_WEIGHT:g} to {MAX_MAGNITUDE:g} (only their "
            f"ratio matters), got {' '.join(f'{w:g}' for w in weights)}"
        )
    return weights


def run_ik(args: argparse.Namespace) -> int:
    target = target_point(args.target, "--target")
    robot = robot_from_args(args)
    approach = finite_vector(args.approach, "--approach", nonzero=True)
    hint = axis_angles_hint(approach, "--approach")
    if hint is not None:  # still read as a direction, as documented
        warnings.warn(UnitsWarning(hint), stacklevel=1)
    weights = _weights(args)
    if args.exact_position and args.weights is not None:
        from planner.model import ConventionNote

        warnings.warn(
            ConventionNote(
                "--weights has no effect with --exact-position: the tool point is held on the "
                "target and the approach error alone is made least"
            ),
            stacklevel=1,
        )
    choose_kernels(SMALL)  # one solve: a few hundred kernel calls
    r = solve_ik(
        robot, target, approach, weights, exact_position=args.exact_position, solver=args.solver
    )
    text = explain_ik(robot, np.array(target), r, None if args.exact_position else weights)
    if args.json:
        d = ik_dict(robot, r)
        d["explanation"] = text
        print_json(d)
        return 0
    c = console()
    c.print(
        wrap_lines([f"{robot.name}: target {_vec(target)} m, approach {_vec(approach)}"], c.width),
        markup=False,
        highlight=False,
    )
    t = Table()
    t.add_column("figure")
    t.add_column("value", justify="right", no_wrap=True)
    t.add_row("status", r.status)
    t.add_row("position error", f"{r.position_error_mm:.3f} mm")
    t.add_row("approach error", f"{r.approach_error_deg:.3f} deg")
    t.add_row("exact-position error", _fmt(math.degrees(r.exact_error_rad), ".3f") + " deg")
    conv = robot.conventions
    if conv is not None and math.radians(conv.tool_axis_off_roll_deg) > TOOL_AXIS_TOL_RAD:
        # the approach leaves the arm plane as wrist_roll turns: the note says the
        # exact-position figures do not hold, and the table must not call them certified
        t.add_row(
            "uncertified lower bound (exact position)", _fmt(r.lower_bound_deg, ".3f") + " deg"
        )
    else:
        t.add_row("certified lower bound (exact position)", _fmt(r.lower_bound_deg, ".3f") + " deg")
    if not r.reachable:
        t.add_row("distance to reach", f"{1000 * r.distance_to_reach_m:.1f} mm")
    t.add_row("active limits", ", ".join(r.active_limits) or "none")
    for name, v in q_deg(robot, r.q).items():
        t.add_row(f"{name} (deg)", f"{v:.2f}")
    c.print(t)
    if r.status == "inaccurate":
        c.print(
            "status inaccurate: the optimality check did not pass (the solver stopped "
            "early); the figures are those of the best configuration found, checked by "
            "forward kinematics, not a proven optimum"
        )
    c.print(text)
    return 0


def run_sweep(args: argparse.Namespace) -> int:
    target = target_point(args.target, "--target")
    robot = robot_from_args(args)
    weights = _weights(args)
    offsets = finite_vector(args.offsets, "--offsets")
    if len(offsets) > MAX_OFFSETS:  # each is a solve: 20,000 offsets took 44 s
        raise InputError(f"--offsets: at most {MAX_OFFSETS} values, got {len(offsets)}")
    if args.plot is not None:
        from planner.io import check_output_file

        check_output_file(args.plot, (".png",), "plot", args.force)
    choose_kernels(SMALL if len(offsets) <= 16 else LARGE)  # one solve per offset
    rows = azimuth_sweep(robot, target, offsets, weights, solver=args.solver)
    data = [
        {
            "offset_deg": row.offset_deg,
            "position_error_mm": row.result.position_error_mm,
            "approach_error_deg": row.result.approach_error_deg,
            "lower_bound_deg": row.result.lower_bound_deg
            if math.isfinite(row.result.lower_bound_rad)
            else None,
            "exact_error_deg": math.degrees(row.result.exact_error_rad)
            if math.isfinite(row.result.exact_error_rad)
            else None,
            "q_deg": q_deg(robot, row.result.q),
            "status": row.result.status,
        }
        for row in rows
    ]
    if args.plot is not None:
        from planner.io.plots import plot_sweep

        plot_sweep(args.plot, robot.name, target, data)
    if args.json:
        print_json(
            {
                "robot": robot.name,
                "target_m": target,
                "weights": weights,
                "rows": data,
            }
        )
        return 0
    c = console()
    c.print(
        wrap_lines(
            [
                f"{robot.name}: horizontal approach at {_vec(target)} m, weights "
                f"{weights[0]:g} : {weights[1]:g}"
            ],
            c.width,
        ),
        markup=False,
        highlight=False,
    )
    t = Table()
    for col in (
        "offset\n(deg)",
        "position\nerror (mm)",
        "approach\nerror (deg)",
        "exact-position\nbound (deg)",
        "status",
    ):
        t.add_column(col, justify="right", no_wrap=col != "status")
    for d in data:
        t.add_row(
            f"{d['offset_deg']:g}",
            f"{d['position_error_mm']:.2f}",
            f"{d['approach_error_deg']:.1f}",
            _fmt(d["lower_bound_deg"], ".1f"),
            d["status"],
        )
    c.print(t)
    worst = max(rows, key=lambda r: r.offset_deg)
    c.print(explain_ik(robot, np.array(target), worst.result, weights))
    if args.plot:
        c.print(f"plot written to {args.plot}")
    return 0
