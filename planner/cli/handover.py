"""planner handover: where a second arm should hold the part so that every target on it
becomes exact for the working arm."""

from __future__ import annotations

import argparse
import math
import textwrap
from pathlib import Path

from planner.cli._common import (
    HelpFormatter,
    add_limits_argument,
    integer,
    number,
    path,
    print_json,
    with_limits,
)
from planner.cli.commands import command_help
from planner.errors import InputError
from planner.io import check_output_file, check_output_paths
from planner.problem import load_problem, robot_for

HELP = command_help("handover")
EPILOG = """\
examples:
  planner handover problems/handover_usb_side_socket.toml
  planner handover problems/handover_mug_sideways.toml --json
  planner handover problems/handover_usb_side_socket.toml --plot handover.png --force
  planner handover problems/handover_usb_side_socket.toml --trajectory both_arms.csv --force

The file has a [helper_arm] table (its robot, LeRobot side and base pose) and one
workpiece with a [workpieces.NAME.held_by_helper] table (where the part sits in the
helper's gripper, and how well). The helper's five joints put the part in a
five-parameter family of poses; the planner chooses the hold that makes every target on
the part exact for the working arm (the tool point on it, the approach in its set), both
arms within their limits and apart, with the largest joint margins and clearance. It
starts from holds where each approach comes out radial or top-down for the working arm,
solves a CasADi NLP (IPOPT) from the best in turn until one converges, and checks the
answer with both arms' models and the working arm's exact IK. The grasp error is then spread through both arms
(linearised, and a seeded Monte Carlo run: open loop, and re-aimed with exact IK;
with a jaw line, the larger of the approach and jaw errors).

JSON: one object with file, status (optimal | not_robust | infeasible | unverified),
feasible, reason, workpiece, helper (side, q_deg and q_start_deg by LeRobot motor name,
jaw_reversed, exact_error_deg, joint_margin_deg), working_side, part_pose (x_m, y_m,
z_m, rpy_deg: the held part in the working arm's base frame), objective,
residual_before / residual_after (the worst approach_error_deg, jaw_error_deg (null
where no target requires a jaw line), position_error_mm, lower_bound_deg over the
targets on the part), margins (arm_clearance_mm,
joint_margin_deg, helper_joint_margin_deg, reach_margin_mm, scene_clearance_mm),
targets (a list, every target of the file: target, moved_by_helper, q_deg,
approach_error_deg, jaw_error_deg, position_error_mm, lower_bound_deg, exact_error_deg,
within_tolerance (with a jaw line: the larger of the two errors), tolerance_deg, tolerance_mm, residual_before, residual_after,
joint_margin_deg, reach_margin_mm, arm_clearance_mm, closest_geoms (the working arm's
and the helper's geoms nearest each other), scene_clearance_mm),
robustness (grasp_error: position_mm, rotation_deg; linearised and monte_carlo
figures), solver (IPOPT's statuses, iterations, build_ms, scan_ms, nlp_ms, verify_ms,
robustness_ms, before_ms, solve_ms, total_ms) and trajectory (null, or with --trajectory the motion's figures: passed,
failures, duration_ms, frames, arm_clearance_mm, helper_phase, working_phase, plan_ms).
Times are wall-clock and differ between runs; the rest is the same for the same input.

--trajectory OUT plans both arms (mink in MuJoCo, one arm at a time, the other frozen in
the scene): the helper from its start to the hold, then the working arm from home
(every joint at 0 deg; working-arm limits that exclude 0 are refused) to the pre-grasp
point and straight in; each phase is replayed (approach line within 1
mm, 5 mm from the scene and the other arm, speeds within the servo limits) and the whole
timeline again in one MuJoCo model with both arms. The file has one row per frame:
timestamp, frame_index, left_shoulder_pan.pos ... left_gripper.pos, right_... (LeRobot
degrees, grippers 0..100) and phase (helper | working); JSON adds the replay figures.

--limits applies measured limits to the working arm; the helper's come from its table.

exit status: 0 done (also when no hold exists: status and reason say so), 1 planned,
but the replay of the --trajectory motion finds a failure, 2 bad input.
"""

MAX_SAMPLES = 10_000
MAX_FPS = 1000.0
MAX_STARTS = 32


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "handover", help=HELP, description=HELP, epilog=EPILOG, formatter_class=HelpFormatter
    )
    p.add_argument(
        "file", type=path, metavar="FILE", help="problem file (.toml) with a [helper_arm]"
    )
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    add_limits_argument(p)
    p.add_argument("--plot", type=path, metavar="FILE.png", default=None, help="write a picture")
    p.add_argument(
        "--samples",
        type=integer,
        default=100,
        metavar="N",
        help=f"Monte Carlo draws of the grasp error (0 to {MAX_SAMPLES}; default 100; 0 "
        "skips the run, and the status then does not judge robustness)",
    )
    p.add_argument("--seed", type=integer, default=0, help="the Monte Carlo seed (default 0)")
    p.add_argument(
        "--starts",
        type=integer,
        default=None,
        metavar="N",
        help=f"NLP answers wanted: the best starts are tried in turn until this many "
        f"converge, the best answer kept (1 to {MAX_STARTS}; default 1)",
    )
    p.add_argument(
        "--trajectory",
        type=path,
        metavar="OUT",
        default=None,
        help="plan both arms' motion (the helper to the hold, then the working arm in) and "
        "write it: .csv, .json or .npz with LeRobot's bimanual names",
    )
    p.add_argument(
        "--target", default=None, help="the target the motion goes to (default: the first)"
    )
    p.add_argument(
        "--fps", type=number, default=None, help="frames per second of --trajectory (default 30)"
    )
    p.add_argument("--force", action="store_true", help="replace existing output files")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from planner.handover import handover_setup, plan_handover
    from planner.handover.plot import plot_handover

    if not 0 <= args.samples <= MAX_SAMPLES:
        raise InputError(f"--samples must be 0 to {MAX_SAMPLES}, got {args.samples}")
    if args.starts is not None and not 1 <= args.starts <= MAX_STARTS:
        raise InputError(f"--starts must be 1 to {MAX_STARTS}, got {args.starts}")
    if not 0 <= args.seed < 2**32:
        raise InputError(f"--seed must be 0 to {2**32 - 1}, got {args.seed}")
    check_output_paths(  # against each other and the files read, even with --force
        [("--plot", args.plot, False), ("--trajectory", args.trajectory, False)],
        [("problem file", args.file), ("--limits file", args.limits)],
    )
    if args.plot is not None:
        check_output_file(args.plot, (".png", ".svg", ".pdf"), "plot", args.force)
    if args.trajectory is None:
        for flag, value in (("--target", args.target), ("--fps", args.fps)):
            if value is not None:  # else it would be ignored without a word
                raise InputError(f"{flag} goes with --trajectory OUT (the motion it plans)")
    else:
        check_output_file(args.trajectory, (".csv", ".json", ".npz"), "trajectory", args.force)
        args.fps = 30.0 if args.fps is None else args.fps
        if not (math.isfinite(args.fps) and 1.0 <= args.fps <= MAX_FPS):
            raise InputError(f"--fps must be 1 to {MAX_FPS:g}, got {args.fps:g}")
    problem = load_problem(args.file)
    if problem.helper_arm is None:
        raise InputError(
            f"{args.file}: no helper arm: give a [helper_arm] table and a "
            "[workpieces.NAME.held_by_helper] table"
        )
    setup = handover_setup(problem, with_limits(robot_for(problem), args.limits, problem))
    if args.trajectory is not None:  # the motion starts the working arm at home, not clipped
        from planner.trajectory.plan import home_start

        w = setup.working
        home_start(
            w.lower,
            w.upper,
            w.joint_names,
            "the hand-over motion starts the working arm there: give it limits that "
            "contain 0 (--limits, joint_limits_deg)",
        )
    if args.target is not None:  # before the solve, which takes seconds
        on_part = [problem.targets[i].name for i in setup.part_targets]
        if args.target not in on_part:
            raise InputError(
                f"--target {args.target!r} is not a target on the held part; those are: "
                f"{', '.join(on_part)}"
            )
    starts = {} if args.starts is None else {"starts": args.starts}  # else the library's
    plan = plan_handover(setup, samples=args.samples, seed=args.seed, **starts)
    if args.plot is not None:
        plot_handover(args.plot, setup, plan, args.force)
    motion = None
    if args.trajectory is not None:
        from planner.handover.motion import plan_handover_motion, write_handover_motion

        if not plan.feasible:
            raise InputError(f"{args.file}: no hand-over to plan a motion for: {plan.reason}")
        motion = plan_handover_motion(setup, plan, args.target, fps=args.fps)
        write_handover_motion(motion, args.trajectory, args.force)
    if args.json:
        d = plan.to_dict(args.file)
        d["trajectory"] = None if motion is None else motion.to_dict()
        print_json(d)
    else:
        lines = handover_lines(plan, args.file)
        if motion is not None:
            m = motion.to_dict()
            verdict = "passes" if m["passed"] else "fails: " + "; ".join(m["failures"])
            lines += _wrap(
                f"motion to {m['target']}: {m['duration_ms'] / 1000:.2f} s, {m['frames']} frames, "
                f"arms at least {m['arm_clearance_mm']:.1f} mm apart; the replay {verdict}; "
                f"written to {args.trajectory}"
            )
        print("\n".join(lines))
    return 1 if motion is not None and not motion.passed else 0


def _wrap(text: str, indent: str = "  ") -> list[str]:
    from planner.cli._common import output_width

    return textwrap.wrap(
        text,
        output_width(),
        subsequent_indent=indent,
        break_long_words=False,
        break_on_hyphens=False,
    )


def _jaw(r: dict) -> str:
    """' (jaw line X deg)' where the target requires a jaw line, else ''."""
    v = r.get("jaw_error_deg")
    return "" if v is None else f" (jaw line {_fmt(v, 'deg')})"


def _fmt(v: float | None, unit: str, digits: int = 2) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.{digits}f} {unit}"


def handover_lines(plan, file: str) -> list[str]:
    """The hand-over in words, at most 80 columns."""
    d = plan.to_dict(file)
    out = _wrap(f"{Path(file).name}: hand-over {d['status']}")
    if d["reason"]:
        out += _wrap(d["reason"])
    h = d["helper"]
    if h["q_deg"] is not None:
        joints = ", ".join(f"{k} {v:.1f}" for k, v in h["q_deg"].items())
        flip = " (jaw line reversed)" if h["jaw_reversed"] else ""
        out += _wrap(f"the {h['side']} arm holds {d['workpiece']}{flip}: {joints} deg")
        pp = d["part_pose"]
        rpy = ", ".join(f"{a:.1f}" for a in pp["rpy_deg"])
        out += _wrap(
            f"part pose: x {pp['x_m']:.3f} m, y {pp['y_m']:.3f} m, z {pp['z_m']:.3f} m, "
            f"rpy [{rpy}] deg"
        )
    for t in d["targets"]:
        b, a = t["residual_before"], t["residual_after"]
        before = (
            f"before {_fmt(b['approach_error_deg'], 'deg')}{_jaw(b)}, "
            f"{_fmt(b['position_error_mm'], 'mm')}"
        )
        if t["q_deg"] is None:
            out += _wrap(f"{t['target']}: {before}; no configuration found")
            continue
        joints = ", ".join(f"{k} {v:.1f}" for k, v in t["q_deg"].items())
        out += _wrap(
            f"{t['target']}: {before}; after {_fmt(a['approach_error_deg'], 'deg')}{_jaw(a)}, "
            f"{_fmt(a['position_error_mm'], 'mm')} (exact-position bound "
            f"{_fmt(a['lower_bound_deg'], 'deg')}); arms "
            f"{_fmt(t['arm_clearance_mm'], 'mm', 1)} apart; joint margin "
            f"{_fmt(t['joint_margin_deg'], 'deg', 1)}; {d['working_side']} arm: {joints} deg"
        )
    r = d["robustness"]
    if r is not None and r["monte_carlo"] is not None:
        mc = r["monte_carlo"]
        lin = max(r["linearised"]["position_error_mm"].values())
        out += _wrap(
            f"grasp error {r['grasp_error']['position_mm']:g} mm, "
            f"{r['grasp_error']['rotation_deg']:g} deg: up to {lin:.1f} mm and "
            f"{r['linearised']['approach_error_deg']:.1f} deg at a target (linearised); "
            f"{mc['samples']} draws: {100 * mc['open_loop_success_rate']:.0f} % within "
            f"tolerance open loop, {100 * mc['reaimed_success_rate']:.0f} % re-aimed"
        )
    s = d["solver"]
    out += _wrap(
        f"solver: {s['starts']} IPOPT start{'' if s['starts'] == 1 else 's'}, "
        f"{s['converged']} converged, "
        f"{s['holds_scanned']} holds scanned, {s['total_ms']:.0f} ms"
    )
    return out
