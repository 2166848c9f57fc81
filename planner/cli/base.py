"""planner base: where to park the LeKiwi base so that every target is exact."""

from __future__ import annotations

import argparse

from planner.cli._common import HelpFormatter, add_limits_argument, print_json, with_limits
from planner.io import check_output_file
from planner.problem import load_problem, robot_for

HELP = "LeKiwi base pose that makes every world-fixed target exact, with the odometry spread"
EPILOG = """\
examples:
  planner base problems/fix_lekiwi_wall_socket.toml
  planner base problems/fix_lekiwi_valve.toml --json
  planner base problems/fix_lekiwi_valve.toml --plot base.png --force

The base is driven to the pose (x, y, yaw) that makes every target fixed in the world
radial (or top-down) and reachable, with the least travel from where it stands and pan
near the middle of its range, its footprint clear of [scene.mobile_base] keep_outs. With
odometry_std given, the spread of the tool point and of the approach error is predicted
(linearised) and checked by a Monte Carlo run (--samples, seeded) through the model.

JSON: one object: kind "base", status (optimal | not_robust | infeasible | unverified),
feasible (true for optimal and not_robust), reason, current_pose and pose (x_m, y_m, yaw_deg), travel_m, pan_deg, margins
(reach_mm, lateral_mm, pan_from_limits_deg, pan_from_middle_deg, keep_out_mm, ...),
footprint_radius_mm, residual_after / residual_before (approach_error_deg,
position_error_mm), odometry (predicted and monte_carlo: position_rms_mm,
approach_rms_deg, ...), targets and targets_before (at the new and the current pose), and
solver (Clarabel's statuses in cvxpy's words, programs, time_ms,
reach_precompute_ms). time_ms and reach_precompute_ms are wall-clock times and differ
between runs; the rest is the same, byte for byte, for the same input.

exit status: 0 done (also when no pose exists: status says so), 2 bad input.
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "base", help=HELP, description=HELP, epilog=EPILOG, formatter_class=HelpFormatter
    )
    p.add_argument("file", metavar="FILE", help="problem file (.toml) with [scene.mobile_base]")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    add_limits_argument(p)
    p.add_argument("--plot", metavar="FILE.png", default=None, help="write a top-down picture")
    p.add_argument("--force", action="store_true", help="replace existing output files")
    p.add_argument(
        "--samples",
        type=int,
        default=2000,
        metavar="N",
        help="Monte Carlo samples of the odometry error (default 2000, seed 0)",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from planner.errors import InputError
    from planner.placement import build_base_model, place_base
    from planner.placement.plot import plot_base
    from planner.placement.report import result_dict, result_lines

    if args.plot is not None:
        check_output_file(args.plot, (".png",), "plot", args.force)
    if not 1 <= args.samples <= 1_000_000:  # 1e11 samples asked for 2 TiB of memory
        raise InputError(f"--samples must be from 1 to 1000000, got {args.samples}")
    problem = load_problem(args.file)
    if problem.scene.mobile_base is None:
        raise InputError(
            f"{args.file}: no [scene.mobile_base]; 'planner base' needs a LeKiwi problem with "
            "the base's current pose (use 'planner place' for fixtures and turntables)"
        )
    robot = with_limits(robot_for(problem), args.limits)
    model = build_base_model(problem, robot)
    result = place_base(problem, model=model, samples=args.samples)
    if args.plot is not None:
        plot_base(args.plot, problem, robot, result, model)
    if args.json:
        print_json(result_dict(result, robot.joint_names, args.file))
    else:
        print("\n".join(result_lines(result, args.file)))
    return 0
