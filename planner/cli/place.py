"""planner place: where to put a workpiece, or which angle a turntable should show."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from planner.cli._common import (
    MEDIUM,
    HelpFormatter,
    add_limits_argument,
    choose_kernels,
    path,
    print_json,
    with_limits,
    wrap_lines,
)
from planner.cli.commands import command_help
from planner.errors import InputError
from planner.io import check_output_file, check_output_paths
from planner.problem import load_problem, robot_for

HELP = command_help("place")
EPILOG = """\
examples:
  planner place problems/fix_placement_usb_side_socket.toml
  planner place problems/fix_turntable_mug_sideways.toml --json
  planner place problems/fix_placement_usb_side_socket.toml \\
      --plot placement.png --force

A workpiece with a [workpieces.NAME.placement] table is moved and turned inside its
region, clear of the keep-outs, so that every target on it becomes radial (or top-down)
and reachable with the most margin, robust to the stated placement error. A turntable
([scene.turntable]) is turned to the feasible angle nearest the one it shows now. The
answer is checked with exact IK at the new pose.

JSON (one object; schema in docs/json/place.schema.json): file, and fixes, a list with
one object per fix: file, kind (fixture | turntable), status (optimal | not_robust |
infeasible | unverified), feasible (true for optimal and not_robust), reason, text (the
fix in words), for a fixture workpiece, current_pose and pose (x_m, y_m, yaw_deg; yaws
printed and in JSON wrapped into (-180, 180]), move_mm, turn_deg and placement_error (position_mm, yaw_deg), or for a turntable
current_angle_deg, angle_deg, rotation_deg, feasible_intervals_deg and margin_deg (to
the nearest interval end), margins (reach_mm, lateral_mm, pan_from_limits_deg,
keep_out_mm, ...), residual_after / residual_before (approach_error_deg, jaw_error_deg
(null where no target requires a jaw line), position_error_mm), targets and
targets_before (per target, at the new and the current pose: approach_error_deg,
jaw_error_deg, position_error_mm, lower_bound_deg, q_deg, ...), and solver
(Clarabel's statuses in cvxpy's words, programs, time_ms, reach_precompute_ms). time_ms
and reach_precompute_ms are wall-clock times and differ between runs; the rest is the
same, byte for byte, for the same input.

exit status: 0 done (also when no placement exists: status says so), 2 bad input.
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "place", help=HELP, description=HELP, epilog=EPILOG, formatter_class=HelpFormatter
    )
    p.add_argument("file", type=path, metavar="FILE", help="problem file (.toml)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    add_limits_argument(p)
    p.add_argument(
        "--plot", type=path, metavar="FILE.png", default=None, help="write a top-down picture"
    )
    p.add_argument("--force", action="store_true", help="replace existing output files")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from planner.placement import build_fixture_model, choose_turntable_angle, place_fixture
    from planner.placement.plot import plot_fixture, plot_turntable
    from planner.placement.report import result_dict, result_lines

    inputs = [("problem file", args.file), ("--limits file", args.limits)]
    # --force replaces outputs, never an input: a problem file named task.png with
    # --plot task.png was replaced by the picture
    check_output_paths([("--plot", args.plot, False)], inputs)
    if args.plot is not None:
        check_output_file(args.plot, (".png",), "plot", args.force)
    problem = load_problem(args.file)
    choose_kernels(MEDIUM)  # a fixture or turntable search
    movable = [n for n, w in problem.workpieces.items() if w.placement is not None]
    tt = problem.scene.turntable
    if args.plot is not None:  # one picture per fix: every name checked before any work
        n_fixes = len(movable) + (tt is not None)
        plots = [args.plot] + [_numbered(args.plot, i) for i in range(1, n_fixes)]
        check_output_paths(
            [("--plot", p, False) for p in plots],
            [*inputs, ("robot file", problem.robot.urdf)],
        )
        for p in plots[1:]:
            check_output_file(p, (".png",), "plot", args.force)
    if not movable and tt is None:
        hint = (
            "; for the LeKiwi base use 'planner base'"
            if problem.scene.mobile_base is not None
            else ""
        )
        raise InputError(
            f"{args.file}: nothing to place: no workpiece has a [workpieces.NAME.placement] "
            f"table and there is no [scene.turntable]{hint}"
        )
    robot = with_limits(robot_for(problem), args.limits, problem)
    results: list[tuple[Any, Any]] = []
    for name in movable:
        model = build_fixture_model(problem, name, robot)
        results.append((place_fixture(problem, model=model), model))
    if tt is not None:
        results.append((choose_turntable_angle(problem, robot), None))
    if args.plot is not None:
        for i, (res, model) in enumerate(results):
            path = args.plot if i == 0 else _numbered(args.plot, i)
            if model is not None:
                plot_fixture(path, problem, robot, res, model)
            else:
                plot_turntable(path, problem, robot, res)
    if args.json:
        print_json(
            {
                "file": args.file,
                "fixes": [result_dict(r, robot.joint_names, args.file) for r, _ in results],
            }
        )
    else:
        for r, _ in results:
            print(wrap_lines(result_lines(r, args.file)))
    return 0


def _numbered(path: str, i: int) -> str:
    p = Path(path)
    return str(p.with_name(f"{p.stem}-{i + 1}{p.suffix}"))
