"""planner base: where to park the LeKiwi base so that every target is exact."""

from __future__ import annotations

import argparse

from planner.cli._common import (
    HelpFormatter,
    add_limits_argument,
    integer,
    number,
    path,
    print_json,
    with_limits,
    wrap_lines,
)
from planner.cli.commands import command_help
from planner.io import check_output_file, check_output_paths
from planner.problem import load_problem, robot_for

HELP = command_help("base")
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

The drive there is planned too: the shortest path whose footprint (the base, or the arm
folded in its travel pose) keeps --drive-margin-mm from the keep-outs and from the
scene's obstacles, stopping at its corners, within the speed and acceleration limits.
With odometry_std (its drift grown with the drive) the landings are sampled: from each
the arm re-solves its IK, and the share that meets every tolerance is the success rate
('works in N % of landings'); among the poses along the target's radial line the one
with the highest rate is chosen. Below 95 % the status is not_robust: the pose is exact,
but too many landings miss, and the output gives the rate and what would help.

JSON (one object; schema in docs/json/base.schema.json): file, kind "base", status
(optimal | not_robust | infeasible | unverified; not_robust: exact at the pose, but the
landings' success rate is below 95 % or the reach margin is under two odometry standard
deviations), feasible (true for optimal and not_robust), reason, text (the fix in words), current_pose and pose (x_m, y_m, yaw_deg, wrapped into (-180, 180]),
travel_m, pan_deg, margins (reach_mm, lateral_mm, pan_from_limits_deg,
pan_from_middle_deg, keep_out_mm, ...), footprint_radius_mm, residual_after /
residual_before (approach_error_deg, jaw_error_deg (null where no target requires a jaw
line), position_error_mm), odometry (predicted and
monte_carlo: position_rms_mm, approach_rms_deg, ...), drive (status, length_m,
turn_deg, duration_ms, waypoints, min_clearance_mm, limits), landing (success_rate,
open_loop_success_rate, approach_p95_deg, limiting, failures, suggestions, ...),
screened_poses (pose, travel_m, drive_m, success_rate), targets and targets_before (at the
new and the current pose: target, approach_error_deg, jaw_error_deg, position_error_mm,
lower_bound_deg, within_tolerance, option, reach_margin_mm, joint_margin_deg, q_deg),
and solver (Clarabel's statuses in cvxpy's words, programs, time_ms,
reach_precompute_ms). time_ms and reach_precompute_ms are wall-clock times and differ
between runs; the rest is the same, byte for byte, for the same input.

exit status: 0 done (also when no pose exists: status says so), 2 bad input.
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "base", help=HELP, description=HELP, epilog=EPILOG, formatter_class=HelpFormatter
    )
    p.add_argument(
        "file", type=path, metavar="FILE", help="problem file (.toml) with [scene.mobile_base]"
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    add_limits_argument(p)
    p.add_argument(
        "--plot", type=path, metavar="FILE.png", default=None, help="write a top-down picture"
    )
    p.add_argument("--force", action="store_true", help="replace existing output files")
    p.add_argument(
        "--samples",
        type=integer,
        default=2000,
        metavar="N",
        help="Monte Carlo samples of the odometry error, at most 100,000 and 1,000,000 "
        "divided by the targets (default 2000, seed 0)",
    )
    add_drive_arguments(p)
    p.set_defaults(run=run)


MAX_LANDING_SAMPLES = 100_000
"""Most Monte Carlo landings of a drive (--samples): about 2 kB each while they are
simulated (1,000,000 took 1.9 GB and 50 s; 100,000 take 0.4 GB and 8 s)."""
MAX_LANDING_SOLVES = 1_000_000
"""Most landing IK solves, --samples times the targets (each landing re-solves every
target): 100,000 landings of 32 targets took 91 s; 1,000,000 solves take about 30 s."""


def check_landing_work(samples: int, n_targets: int) -> None:
    """A one-line error when ``samples`` landings of ``n_targets`` targets exceed
    :data:`MAX_LANDING_SOLVES`."""
    from planner.errors import InputError

    if samples * n_targets > MAX_LANDING_SOLVES:
        raise InputError(
            f"--samples {samples:,} with {n_targets} target{'s' if n_targets != 1 else ''} is "
            f"{samples * n_targets:,} landing "
            f"solves; at most {MAX_LANDING_SOLVES:,} (take --samples "
            f"{MAX_LANDING_SOLVES // n_targets:,} or fewer)"
        )


def add_drive_arguments(p: argparse.ArgumentParser) -> None:
    """The drive's margin and limits (planner base, planner trajectory)."""
    g = p.add_argument_group("LeKiwi drive")
    g.add_argument(
        "--drive-margin-mm",
        type=number,
        default=50.0,
        metavar="MM",
        help="clearance of the base's footprint from keep-outs and obstacles (default 50)",
    )
    g.add_argument(
        "--drive-speed",
        type=number,
        default=0.3,
        metavar="M_S",
        help="top speed of the base, m/s (default 0.3: LeRobot's fastest teleop level)",
    )
    g.add_argument(
        "--drive-yaw-rate",
        type=number,
        default=90.0,
        metavar="DEG_S",
        help="top turn rate of the base, deg/s (default 90)",
    )
    g.add_argument(
        "--drive-accel",
        type=number,
        default=0.5,
        metavar="M_S2",
        help="acceleration of the base, m/s^2 (default 0.5)",
    )
    g.add_argument(
        "--drive-yaw-accel",
        type=number,
        default=180.0,
        metavar="DEG_S2",
        help="turn acceleration of the base, deg/s^2 (default 180)",
    )


def drive_options(args: argparse.Namespace):
    """(margin [m], DriveLimits) from the drive arguments; one-line errors."""
    import math

    from planner.errors import InputError
    from planner.placement import DriveLimits

    m = args.drive_margin_mm
    if not (math.isfinite(m) and 0.0 <= m <= 1000.0):
        raise InputError(f"--drive-margin-mm must be from 0 to 1000, got {m:g}")
    # The least values keep a drive's time (and a trajectory's frames) finite and bounded:
    # 1e-300 m/s made the drive last 1e300 s.
    checks = (
        ("--drive-speed", args.drive_speed, 0.01, 3.0, "m/s"),
        ("--drive-yaw-rate", args.drive_yaw_rate, 1.0, 720.0, "deg/s"),
        ("--drive-accel", args.drive_accel, 0.01, 10.0, "m/s^2"),
        ("--drive-yaw-accel", args.drive_yaw_accel, 1.0, 3600.0, "deg/s^2"),
    )
    for flag, v, least, most, unit in checks:
        if not (math.isfinite(v) and least <= v <= most):
            raise InputError(f"{flag} must be from {least:g} to {most:g} {unit}, got {v:g}")
    limits = DriveLimits(
        args.drive_speed,
        math.radians(args.drive_yaw_rate),
        args.drive_accel,
        math.radians(args.drive_yaw_accel),
    )
    return m / 1000.0, limits


def run(args: argparse.Namespace) -> int:
    from planner.errors import InputError
    from planner.placement import build_base_model, place_base
    from planner.placement.plot import plot_base
    from planner.placement.report import result_dict, result_lines

    inputs = [("problem file", args.file), ("--limits file", args.limits)]
    # --force replaces outputs, never an input: a problem file named base.png with
    # --plot base.png was replaced by the picture
    check_output_paths([("--plot", args.plot, False)], inputs)
    if args.plot is not None:
        check_output_file(args.plot, (".png",), "plot", args.force)
    if not 1 <= args.samples <= MAX_LANDING_SAMPLES:  # about 2 kB a sample
        raise InputError(f"--samples must be from 1 to {MAX_LANDING_SAMPLES:,}, got {args.samples}")
    problem = load_problem(args.file)
    if problem.scene.mobile_base is None:
        raise InputError(
            f"{args.file}: no [scene.mobile_base]; 'planner base' needs a LeKiwi problem with "
            "the base's current pose (use 'planner place' for fixtures and turntables)"
        )
    check_output_paths([("--plot", args.plot, False)], [("robot file", problem.robot.urdf)])
    check_landing_work(args.samples, len(problem.targets))
    margin, limits = drive_options(args)
    robot = with_limits(robot_for(problem), args.limits, problem)
    model = build_base_model(problem, robot, margin_m=margin)
    result = place_base(problem, model=model, samples=args.samples, drive_limits=limits)
    if args.plot is not None:
        plot_base(args.plot, problem, robot, result, model)
    if args.json:
        print_json(result_dict(result, robot.joint_names, args.file))
    else:
        print(wrap_lines(result_lines(result, args.file)))
    return 0
