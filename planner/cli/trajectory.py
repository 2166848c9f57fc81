"""planner trajectory and planner view: a feasible approach trajectory for a problem file."""

from __future__ import annotations

import argparse
import math
import re
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
from rich.table import Table

from planner.cli._common import (
    HelpFormatter,
    add_limits_argument,
    choose_kernels,
    console,
    finite_vector,
    integer,
    number,
    path,
    print_json,
    problem_work,
    shell_lines,
    with_limits,
    wrap_lines,
)
from planner.cli.base import MAX_LANDING_SAMPLES, add_drive_arguments
from planner.cli.commands import command_help
from planner.errors import InputError, PlannerError
from planner.io import check_output_file, check_output_paths
from planner.io.plots import FIGURE_SUFFIXES
from planner.lerobot import motor_names
from planner.lerobot.export import check_dataset_folder, valid_repo_id
from planner.lerobot.robot_types import BIMANUAL_ARMS
from planner.model import (
    MAX_WORLD_DISTANCE_M,
    UnitsWarning,
    millimetres_hint,
    radian_angles_hint,
    radians_hint,
)
from planner.problem import load_problem, robot_for
from planner.trajectory import (
    DEFAULT_FPS,
    PLANNING_SPEED_FRACTION,
    GripperPlan,
    NoFixError,
    ObstacleError,
    PlannerSettings,
    ReplayReport,
    Trajectory,
    UnreachablePoseError,
    build_scene,
    plan_trajectory,
    replay,
    request_from_problem,
    tabulate,
    write_lerobot,
    write_trajectory,
)
from planner.trajectory.export import MAX_FPS, check_output_path
from planner.trajectory.gripper import LIBRARY_OPENING, MAX_CLOSE_S, MIN_CLOSE_S, fraction_hint
from planner.trajectory.plan import home_start, preset_start
from planner.trajectory.settings import MAX_PHASE_S
from planner.trajectory.task import MAX_LINE_M

MIN_LINE_MM = 1.0  # the shortest straight approach or retreat [mm]
MIN_CLEARANCE_MM = 0.1
"""[mm] A --clearance-mm below this is warned about: 0.005 is metres for millimetres (a
5 um clearance), far below what the arm's collision model is good for."""

HELP = command_help("trajectory")
EPILOG = f"""\
examples:
  planner trajectory problems/pick_cube_into_bin.toml
  planner trajectory problems/pick_cube_into_bin.toml \\
      --target release_over_bin --out approach.csv --fps 30 --force
  planner trajectory problems/pick_cube_into_bin.toml --out approach.json \\
      --plot frames.png --force
  planner trajectory problems/pick_cube_into_bin.toml --pre-grasp-mm 40 \\
      --retreat-mm 40 --json
  planner trajectory problems/fix_placement_usb_side_socket.toml \\
      --workpiece-pose hub 0.417 -0.161 67
  planner trajectory problems/fix_turntable_mug_sideways.toml --fix
  planner trajectory problems/pick_cube_into_bin.toml --lerobot pick_plan \\
      --repo-id me/pick_plan --force
  planner trajectory problems/pick_cube_into_bin.toml --rrd plan.rrd --force

The arm goes from the start configuration (home: every joint at LeRobot's 0 deg, or
--start) to the pre-grasp pose PRE_GRASP_MM back along the approach axis, then straight
into the grasp (the exact-IK configuration), then, for a grasp target, holds still
while the gripper closes (--gripper-close-s), then straight back out by RETREAT_MM when
given. The gripper (LeRobot's gripper.pos, 0 closed .. 100 open) is at --gripper-open on
the way in and closes to --gripper-closed at a grasp target; a contact target holds it.
Joint speeds stay under {PLANNING_SPEED_FRACTION:g} of the servos' no-load speed (STS3215:
0.222 s/60 deg at 7.4 V).
The plan is replayed in MuJoCo and measured: deviation from the approach line, approach
axis over the last 2 cm, clearance to the scene, joint speeds, final pose against the
target's tolerances.

--fix computes the file's fix (as 'planner check' and 'planner place'/'planner base' do)
and plans with it applied: the workpiece where the fixture placement puts it, the
workpieces where the chosen turntable angle carries them, or the LeKiwi base where it
drives to. A file that allows no fix, or whose fix is infeasible, is an error (exit 2).
On a LeKiwi whose base moves (--fix, --base-pose) the timeline starts with the drive from
where the file puts the base: the arm folded in its travel pose (0 -95 45 -90 0 deg), the
base on the shortest path whose footprint keeps --drive-margin-mm from the keep-outs and
the scene's obstacles, corners rounded, within --drive-speed and --drive-yaw-rate; then
the reach from the travel pose. Each drive frame carries LeKiwi's x.vel, y.vel (m/s) and
theta.vel (deg/s) in the base frame, and the planned base.x, base.y (m), base.yaw (deg);
the drive is replayed from those commands (end within 1 mm and 0.1 deg, clearance,
speeds). With odometry_std the landings' success rate is printed (--samples).

--out writes the trajectory at FPS frames a second: .csv or .json (time, LeRobot action
names such as shoulder_pan.pos in LeRobot degrees, gripper.pos, tool pose in the base
frame; the JSON file also holds the gripper's timing) or .npz.
--lerobot writes it as one episode of a LeRobot v3.0 dataset folder (the layout lerobot
0.4 records; action and observation.state as the robot's LeRobot driver names them;
--all-targets: every target of the file, one episode each, in the file's order), to
replay on the arm with 'lerobot-replay --dataset.repo_id=REPO_ID --dataset.root=DIR
--dataset.episode=0' with the follower in degree mode (use_degrees=true); --arm left|right
writes LeRobot's bimanual SO follower (bi_so_follower) with the plan on that arm.
--rrd writes a rerun recording (the rerun extra): the arm over time, the tool path, the
approach axes, the target, the scene and the gripper. Existing files and dataset folders
are replaced only with --force.

JSON keys (--json; one object, schema in docs/json/trajectory.schema.json): target, robot,
duration_ms, samples, rate_hz, phases (name, start_ms, stop_ms), mink_steps,
plan_time_ms, goal_q_deg (by LeRobot motor name: shoulder_pan, ...), fix (null, or the
fix applied as data: kind, status, feasible, text, workpiece, pose, angle_deg,
rotation_deg, residuals),
validation (status ok | outside_tolerance | failed, approach_max_lateral_deviation_mm,
approach_near_max_axis_deviation_deg, min_clearance_mm, min_clearance, clearances (object,
arm_geom, clearance_mm, time_ms, workpiece: a part of the grasped workpiece, whose figure
leaves out the gripper on the approach, dwell and retreat), max_speed_ratio,
meets_tolerances, failures, ...), gripper (action, open_pct, closed_pct, close_start_ms,
close_stop_ms), out, plot, lerobot (root, repo_id, episode, task, replay), rrd; for a
LeKiwi that drives first (--fix, --base-pose): drive (length_m, turn_deg, duration_ms,
waypoints, min_clearance_mm, limits, replay: status, final_position_error_mm,
final_yaw_error_deg, min_clearance_mm, max_speed_m_s, max_accel_m_s2, failures, ...),
landing (success_rate, open_loop_success_rate, limiting, suggestions, ...), drive_plot;
phases then start with the drive; with
--all-targets: targets (one such object per target) and lerobot (root, repo_id, episodes,
replay). plan_time_ms is wall-clock time and differs between runs; the rest is the same,
byte for byte, for the same input.

exit status: 0 planned and the replay passes, 1 planned but the replay finds a failure
(or the final pose misses the tolerances), 2 bad input or no trajectory (an obstacle in
the way, named; a pose out of reach; a stalled solver; --fix without a feasible fix).
"""

VIEW_HELP = command_help("view")
VIEW_EPILOG = """\
examples:
  planner view problems/pick_cube_into_bin.toml
  planner view problems/marker_in_cup.toml --target marker_into_cup --once

Plans the trajectory as 'planner trajectory' does and plays it in real time; the red
line is the approach line. Close the window to quit. On macOS run it with mjpython.

exit status: 0 done, 2 bad input, no trajectory, or no display.
"""

MIN_FPS = 1.0  # frames a second of --out, at least


_FAR_WORLD_M = 10.0
"""[m] A --workpiece-pose farther than this from the world origin is refused
(millimetres, most likely)."""


def _add_plan_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", type=path, metavar="FILE", help="problem file (.toml)")
    p.add_argument("--target", metavar="NAME", help="which target (default: the first)")
    add_limits_argument(p)
    g = p.add_argument_group("trajectory")
    g.add_argument(
        "--pre-grasp-mm",
        type=number,
        default=20.0,
        metavar="MM",
        help="length of the straight approach, back along the approach axis (default 20, "
        "at least 1)",
    )
    g.add_argument(
        "--retreat-mm",
        type=number,
        default=None,
        metavar="MM",
        help="straight retreat after the grasp (default: none; at least 1)",
    )
    g.add_argument(
        "--approach-s",
        type=number,
        default=None,
        metavar="S",
        help="duration of the straight approach (default: peak tool speed 50 mm/s)",
    )
    g.add_argument(
        "--start",
        type=number,
        nargs=5,
        default=None,
        metavar="DEG",
        help="start configuration, five joints in LeRobot degrees (default: home, all 0; "
        "limits that exclude 0 then ask for --start)",
    )
    g.add_argument(
        "--workpiece-pose",
        nargs=4,
        action="append",
        default=None,
        metavar=("NAME", "X", "Y", "YAW_DEG"),
        help="put a workpiece elsewhere (a placement or turntable fix): x, y [m], yaw [deg] in "
        "the world; targets and obstacles in its frame move with it (repeatable)",
    )
    g.add_argument(
        "--base-pose",
        type=number,
        nargs=3,
        default=None,
        metavar=("X", "Y", "YAW_DEG"),
        help="put the LeKiwi base elsewhere (a base fix): x, y [m], yaw [deg] in the world",
    )
    g.add_argument(
        "--fix",
        action="store_true",
        help="apply the file's fix first (fixture placement, turntable angle or LeKiwi base "
        "pose, as 'planner check' finds it); not with --workpiece-pose / --base-pose",
    )
    g.add_argument(
        "--speed-fraction",
        type=number,
        default=PLANNING_SPEED_FRACTION,
        metavar="F",
        help="share of the servos' no-load speed to plan with, 0.05 to 1 (default "
        f"{PLANNING_SPEED_FRACTION:g})",
    )
    add_drive_arguments(p)
    p.add_argument(
        "--samples",
        type=integer,
        default=2000,
        metavar="N",
        help="Monte Carlo landings of a LeKiwi drive with odometry_std, at most 100,000 "
        "(default 2000, seed 0)",
    )
    g.add_argument(
        "--clearance-mm",
        type=number,
        default=5.0,
        metavar="MM",
        help="distance the arm keeps from the scene (default 5; under 0.1 is warned about "
        "as metres)",
    )
    d = GripperPlan()
    gr = p.add_argument_group("gripper (LeRobot's gripper.pos: 0 closed .. 100 open)")
    gr.add_argument(
        "--gripper-open",
        type=number,
        default=d.open_pct,
        metavar="PCT",
        help=f"opening on the way in (default {d.open_pct:g}; up to 1 is warned about as a "
        "fraction: 0.5 is all but closed, half open is 50)",
    )
    gr.add_argument(
        "--gripper-closed",
        type=number,
        default=d.closed_pct,
        metavar="PCT",
        help=f"command once closed at a grasp target (default {d.closed_pct:g})",
    )
    gr.add_argument(
        "--gripper-close-s",
        type=number,
        default=d.close_s,
        metavar="S",
        help="time the gripper takes to close, the arm still at the grasp, "
        f"{MIN_CLOSE_S:g} to {MAX_CLOSE_S:g} (default {d.close_s:g})",
    )


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "trajectory", help=HELP, description=HELP, epilog=EPILOG, formatter_class=HelpFormatter
    )
    _add_plan_arguments(p)
    o = p.add_argument_group("output")
    o.add_argument(
        "--out", type=path, metavar="PATH", help="write the trajectory: .csv, .json or .npz"
    )
    o.add_argument(
        "--fps",
        type=number,
        default=DEFAULT_FPS,
        metavar="N",
        help=f"frames per second of --out, {MIN_FPS:g} to {MAX_FPS:g} (default {DEFAULT_FPS:g})",
    )
    o.add_argument(
        "--lerobot",
        type=path,
        metavar="DIR",
        help="write the plan as a LeRobot v3.0 dataset folder (one episode)",
    )
    o.add_argument(
        "--all-targets",
        action="store_true",
        help="plan every target of the file, each as one episode of the --lerobot dataset",
    )
    o.add_argument(
        "--repo-id",
        default=None,
        metavar="NAME",
        help="the dataset's name for lerobot-replay's --dataset.repo_id (default: "
        "local/ and the folder's name)",
    )
    o.add_argument(
        "--arm",
        choices=BIMANUAL_ARMS,
        default=None,
        help="write a bimanual SO follower dataset (bi_so_follower) with the plan on this arm",
    )
    o.add_argument(
        "--rrd", type=path, metavar="FILE.rrd", help="write a rerun recording (the rerun extra)"
    )
    o.add_argument(
        "--plot",
        type=path,
        metavar="FILE.png",
        help="picture of the key frames (.png, .svg or .pdf)",
    )
    o.add_argument(
        "--drive-plot",
        type=path,
        metavar="FILE.png",
        help="top-down picture of a LeKiwi drive, the keep-outs and the landing spread (PNG)",
    )
    o.add_argument("--json", action="store_true", help="print the validation figures as JSON")
    o.add_argument("--force", action="store_true", help="replace existing output files")
    p.set_defaults(run=run)

    v = sub.add_parser(
        "view",
        help=VIEW_HELP,
        description=VIEW_HELP,
        epilog=VIEW_EPILOG,
        formatter_class=HelpFormatter,
    )
    _add_plan_arguments(v)
    v.add_argument("--once", action="store_true", help="play once instead of looping")
    v.add_argument("--speed", type=number, default=1.0, help="playback speed (default 1)")
    v.set_defaults(run=run_view)


def _positive(
    value: float | None,
    what: str,
    allow_none: bool = False,
    at_most: float = math.inf,
    at_least: float = 0.0,
    why: str = "",
) -> float | None:
    if value is None and allow_none:
        return None
    if value is None or not math.isfinite(value) or value <= 0:
        raise InputError(f"{what} must be > 0, got {value}")
    if value < at_least:
        raise InputError(f"{what} must be at least {at_least:g}{why}, got {value:g}")
    if value > at_most:
        raise InputError(f"{what} must be at most {at_most:g}, got {value:g}")
    return value


def _gripper(args: argparse.Namespace) -> GripperPlan:
    """The gripper options as a plan (grasp: the action is the target's, set later)."""
    for flag, value in (
        ("--gripper-open", args.gripper_open),
        ("--gripper-closed", args.gripper_closed),
    ):
        if not (math.isfinite(value) and 0.0 <= value <= 100.0):
            raise InputError(f"{flag} must be from 0 to 100 (LeRobot's gripper.pos), got {value:g}")
    _positive(
        args.gripper_close_s,
        "--gripper-close-s",
        at_most=MAX_CLOSE_S,
        at_least=MIN_CLOSE_S,
        why=" s (no hobby servo closes a jaw faster)",
    )
    if args.gripper_closed >= args.gripper_open:
        raise InputError(
            f"--gripper-closed ({args.gripper_closed:g}) must be below --gripper-open "
            f"({args.gripper_open:g}): 0 is closed, 100 open"
        )
    hint = fraction_hint(args.gripper_open, "--gripper-open")
    if hint is not None:  # 0.5 for 50: the gripper all but shut on the way in
        warnings.warn(UnitsWarning(hint), stacklevel=2)
    return GripperPlan("grasp", args.gripper_open, args.gripper_closed, args.gripper_close_s)


def _clearance_m(clearance_mm: float) -> float:
    """--clearance-mm in metres; it must stay below mink's collision detection distance
    (less its margin), else no pair of geoms would ever enter the QP."""
    d = PlannerSettings()
    most = 1000.0 * (d.detection_distance - d.collision_margin)
    _positive(clearance_mm, "--clearance-mm")
    value = float(clearance_mm)
    if value >= most:
        raise InputError(
            f"--clearance-mm must be below {most:g} (the collision detection distance "
            f"{1000 * d.detection_distance:g} mm less the {1000 * d.collision_margin:g} mm "
            f"margin), got {value:g}"
        )
    if value < MIN_CLEARANCE_MM:  # 0.005: metres for millimetres, a 5 um clearance
        warnings.warn(
            UnitsWarning(
                f"--clearance-mm {value:g} is {1000 * value:g} um, below "
                f"{MIN_CLEARANCE_MM:g} mm: the clearance is in millimetres (default "
                f"{1000 * d.clearance:g}); was it given in metres? It is read as {value:g} mm"
            ),
            stacklevel=2,
        )
    return value / 1000.0


def _plan(args: argparse.Namespace):
    """The request, the scene model, the plan and the LeKiwi drive (or None) for the
    options; the library's own gripper-fraction warning is left out (:func:`_gripper`
    says it naming --gripper-open)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=re.escape(LIBRARY_OPENING), category=UnitsWarning)
        return _plan_options(args)


def _plan_options(args: argparse.Namespace):
    from planner.cli.base import drive_options

    drive_options(args)  # one-line errors for the drive's options, whatever the robot
    if not 1 <= args.samples <= MAX_LANDING_SAMPLES:  # about 2 kB a sample
        raise InputError(f"--samples must be from 1 to {MAX_LANDING_SAMPLES:,}, got {args.samples}")
    line_mm = 1000.0 * MAX_LINE_M
    short = " mm (a shorter straight line is nothing to check)"
    pre = _positive(
        args.pre_grasp_mm, "--pre-grasp-mm", at_most=line_mm, at_least=MIN_LINE_MM, why=short
    )
    retreat = _positive(
        args.retreat_mm,
        "--retreat-mm",
        allow_none=True,
        at_most=line_mm,
        at_least=MIN_LINE_MM,
        why=short,
    )
    settings = PlannerSettings(
        speed_fraction=args.speed_fraction,
        approach_duration=_positive(
            args.approach_s, "--approach-s", allow_none=True, at_most=MAX_PHASE_S
        ),
        clearance=_clearance_m(args.clearance_mm),
    )
    gripper = _gripper(args)
    problem = load_problem(args.file)
    choose_kernels(problem_work([problem]))
    poses = {}
    for name, *xyz in args.workpiece_pose or ():
        if name in poses:  # the last one used to win without a word
            raise InputError(
                f"--workpiece-pose {name} is given twice; give each workpiece one pose"
            )
        try:
            numbers = [number(v) for v in xyz]
        except ValueError:
            raise InputError(
                f"--workpiece-pose {name}: X Y YAW_DEG must be numbers, got {' '.join(xyz)}"
            ) from None
        x, y, yaw = finite_vector(numbers, f"--workpiece-pose {name}")
        far = millimetres_hint(  # a world pose: a mobile base may be metres away
            (x, y),
            math.hypot(x, y),
            f"--workpiece-pose {name}",
            origin="the world origin",
            bound_m=_FAR_WORLD_M,
        )
        if far is not None:
            raise InputError(far)
        _radian_yaw(yaw, f"--workpiece-pose {name} YAW_DEG")
        poses[name] = (x, y, math.radians(yaw))
    base = None
    if args.fix and (poses or args.base_pose is not None):
        raise InputError(
            "--fix computes the poses itself; leave out --workpiece-pose / --base-pose"
        )
    if args.base_pose is not None:
        x, y, yaw = finite_vector(args.base_pose, "--base-pose")
        far = millimetres_hint(  # as the file's scene.mobile_base position
            (x, y),
            math.hypot(x, y),
            "--base-pose",
            origin="the world origin",
            bound_m=MAX_WORLD_DISTANCE_M,
        )
        if far is not None:  # (1640 -495 was "outside the floor region")
            raise InputError(far)
        _radian_yaw(yaw, "--base-pose YAW_DEG")
        base = (x, y, math.radians(yaw))
    mobile = fix = None
    if problem.scene.mobile_base is not None and (args.fix or base is not None):
        fix, drive, obstacles, landing, base = _lekiwi_drive(args, problem, base)
        mobile = {"drive": drive, "obstacles": obstacles, "landing": landing}
    try:
        request = request_from_problem(
            problem,
            args.target,
            pre_grasp_distance=pre / 1000.0,
            retreat_distance=None if retreat is None else retreat / 1000.0,
            workpiece_poses=poses or None,
            base_pose=base,
            fix=args.fix and mobile is None,
            robot=with_limits(robot_for(problem), args.limits, problem),
            gripper=gripper,
        )
    except (UnreachablePoseError, ObstacleError) as exc:
        _say_handover(exc, problem, args)
        raise
    except NoFixError as exc:  # the library names no command
        if exc.fix is None or exc.fix.kind != "handover" or not exc.fix.feasible:
            raise
        raise NoFixError(
            f"{problem.source}: the fix is a hand-over by the helper arm, which moves both "
            f"arms; plan both with 'planner handover {args.file} --trajectory OUT'",
            fix=exc.fix,
        ) from None
    if fix is not None:
        request = replace(request, fix=fix)
    settings = replace(settings, dwell=request.gripper.dwell_s)
    q_start = None
    if args.start is not None:
        start = finite_vector(args.start, "--start")
        hint = radians_hint(
            start, np.degrees(request.robot.lower), np.degrees(request.robot.upper), "--start"
        )
        if hint is not None:  # still read as degrees, as documented
            warnings.warn(UnitsWarning(hint), stacklevel=1)
        q_start = np.radians(start)
    if mobile is not None:
        from planner.placement import TRAVEL_POSE_DEG

        r = request.robot
        q_start = preset_start(  # (the generic message named a start nobody gave)
            np.radians(TRAVEL_POSE_DEG),
            r.lower,
            r.upper,
            r.joint_names,
            "with a LeKiwi drive the reach starts from the arm's travel pose "
            f"({' '.join(f'{v:g}' for v in TRAVEL_POSE_DEG)} deg)",
            "give limits that hold the travel pose",
        )
    if q_start is None:  # home, refused as --start 0 0 0 0 0 is when limits exclude 0
        r = request.robot
        q_start = home_start(
            r.lower,
            r.upper,
            r.joint_names,
            "give a start within the limits with --start (five joints in LeRobot degrees)",
        )
    sm = build_scene(request.robot, request.scene)
    try:
        traj = plan_trajectory(
            sm, request.task, q_start=q_start, q_goal=request.q_goal, settings=settings
        )
    except (UnreachablePoseError, ObstacleError) as exc:
        _say_handover(exc, problem, args)
        raise
    return request, sm, traj, mobile


def _say_handover(exc: PlannerError, problem, args: argparse.Namespace) -> None:
    """Where the target is on the part the helper arm holds (a hand-over problem), add to
    ``exc``'s message that the part is where the helper's start holds it, and the command
    that plans both arms."""
    held = problem.held_workpiece
    if held is None:
        return
    target = problem.targets[0] if args.target is None else problem.target(args.target)
    if target.frame != held:
        return
    also = "" if args.target is None else f" --target {args.target}"
    exc.args = (
        f"{exc.args[0]}; {args.file} is a hand-over problem: target {target.name!r} is on "
        f"{held!r}, held by the helper arm, which planner trajectory leaves at its start "
        f"configuration; plan both arms with 'planner handover {args.file} --trajectory "
        f"OUT{also}'",
    )


MAX_DRIVE_FRAMES = 60_000
"""Most frames of a LeKiwi drive (as many as the longest arm phase, 60 s at 1000 fps):
a slow drive at a high --fps would otherwise fill the memory (about 10 kB a frame)."""


def _check_drive_frames(drive, args) -> None:
    fps = getattr(args, "fps", None)  # planner view plays the drive, it writes no frames
    if fps is None:
        return
    frames = math.ceil(drive.duration_s * fps - 1e-9) + 1
    if frames > MAX_DRIVE_FRAMES:
        raise InputError(
            f"the drive lasts {drive.duration_s:.1f} s: {frames:,} frames at --fps {fps:g}, "
            f"more than the {MAX_DRIVE_FRAMES:,} a drive may have; lower --fps or raise "
            "the --drive-speed, --drive-yaw-rate and --drive-accel limits"
        )


def _lekiwi_drive(args, problem, base):
    """For a LeKiwi file whose base moves (--fix, --base-pose): (the base fix or None,
    the drive, the floor obstacles, the landing figures or None, the base pose)."""
    from planner.cli.base import drive_options
    from planner.placement import (
        Fix,
        build_base_model,
        floor_obstacles,
        footprint_radius,
        landing_success,
        place_base,
        plan_drive,
        travel_envelope,
    )
    from planner.problem import resolve_targets

    margin, limits = drive_options(args)
    robot = with_limits(robot_for(problem), args.limits, problem)
    if args.start is not None:
        raise InputError(
            "with a LeKiwi drive the reach starts from the arm's travel pose; leave out --start"
        )
    if base is None:  # --fix: the base pose planner picks the pose and plans the drive
        model = build_base_model(problem, robot, margin_m=margin)
        result = place_base(problem, robot, model=model, samples=args.samples, drive_limits=limits)
        if not result.feasible:
            raise NoFixError(f"{problem.source}: the base fix is infeasible: {result.reason}")
        _check_drive_frames(result.drive, args)
        return Fix("base", result), result.drive, model.obstacles, result.landing, result.pose
    arm_r, height = travel_envelope(robot)
    obstacles = floor_obstacles(problem, height)
    mb = problem.scene.mobile_base
    region = None if mb.region is None else np.array(mb.region)
    drive = plan_drive(
        robot.base_pose,
        base,
        obstacles,
        max(arm_r, footprint_radius(robot)),
        region=region,
        margin_m=margin,
        limits=limits,
    )
    if not drive.feasible:
        raise InputError(
            f"--base-pose: the base cannot drive there: {drive.reason}{_mm_in_region(base, region)}"
        )
    _check_drive_frames(drive, args)
    landing = None
    if mb.odometry_std is not None:
        from planner.ik import solve_ik

        moved = robot.with_base_pose(*base)
        after = resolve_targets(problem, moved)
        qs = [solve_ik(moved, t.point, t.approach, exact_position=True).q for t in after]
        landing = landing_success(
            moved,
            after,
            qs,
            mb.odometry_std.for_drive(drive.length_m, drive.turn_rad),
            samples=args.samples,
            obstacles=obstacles,
            footprint_radius_m=footprint_radius(robot),
            drive_m=drive.length_m,
            turn_rad=drive.turn_rad,
            problem=problem,
        )
    return None, drive, obstacles, landing, base


def _mm_in_region(base, region) -> str:
    """'; are X Y millimetres? ...' where a --base-pose outside the floor region would lie
    inside it in metres (50 -30 for 0.05 -0.03), else ''."""
    from planner.problem.polygon import point_in_polygon

    if region is None or point_in_polygon(base[:2], region):
        return ""
    x, y = (v / 1000.0 for v in base[:2])
    if not point_in_polygon((x, y), region):
        return ""
    return (
        f"; positions are in metres: are {base[0]:g} {base[1]:g} millimetres? "
        f"({x:g} {y:g} in metres lies in the floor region)"
    )


def _summary(request, traj: Trajectory, report: ReplayReport) -> dict:
    names = motor_names(request.robot)[:5]
    ms = 1000.0 * traj.dt
    return {
        "target": request.target.name,
        "robot": request.robot.name,
        "duration_ms": 1000.0 * traj.duration,
        "samples": len(traj.q),
        "rate_hz": 1.0 / traj.dt,
        "phases": [
            {"name": p.name, "start_ms": p.start * ms, "stop_ms": p.stop * ms} for p in traj.phases
        ],
        "mink_steps": traj.stats.mink_steps,
        "plan_time_ms": traj.stats.wall_time * 1e3,
        "goal_q_deg": dict(zip(names, np.degrees(traj.q_goal).tolist(), strict=True)),
        "fix": None if request.fix is None else request.fix.to_dict(),
        "validation": report.to_dict(),
        "gripper": None,
    }


def _print_table(request, traj: Trajectory, report: ReplayReport) -> None:
    out = console()
    status = {"ok": "[green]ok[/green]", "outside_tolerance": "[yellow]outside tolerance[/yellow]"}
    out.print(
        f"[bold]{request.robot.name}[/bold], target [bold]{request.target.name}[/bold]: "
        f"{traj.duration:.2f} s, {len(traj.q)} samples at {1 / traj.dt:g} Hz "
        f"({', '.join(f'{p.name} {(p.stop - p.start) * traj.dt:.2f} s' for p in traj.phases)}); "
        f"replay {status.get(report.status, '[red]failed[/red]')}"
    )
    if request.fix is not None:
        out.print(f"{request.fix.kind} fix applied: {request.fix.summary()}")
    c = report.criteria
    t = Table(title="replay in MuJoCo (units in parentheses)")
    t.add_column("figure")
    t.add_column("value", justify="right", no_wrap=True)
    t.add_column("required", justify="right", no_wrap=True)
    t.add_row(
        "largest distance from the approach line (mm)",
        f"{report.approach_max_lateral_deviation_m * 1e3:.4f}",
        f"<= {c.max_lateral_deviation * 1e3:g}",
    )
    t.add_row(
        f"approach axis off the goal's, last {c.near_distance * 100:g} cm (deg)",
        f"{report.approach_near_max_axis_deviation_deg:.4f}",
        f"<= {c.max_axis_deviation_deg:g}",
    )
    t.add_row(
        "approach axis off the goal's, whole approach (deg)",
        f"{report.approach_max_axis_deviation_deg:.4f}",
        "",
    )
    where = (
        f" ({report.min_clearance.arm_geom} to {report.min_clearance.object})"
        if report.min_clearance is not None
        else ""
    )
    capped = " or more" if report.min_clearance_m >= report.clearance_cap_m else ""
    t.add_row(
        f"smallest clearance to the scene (mm){where}",
        f"{report.min_clearance_m * 1e3:.2f}{capped}",
        f">= {c.min_clearance * 1e3:g}",
    )
    t.add_row(
        "smallest distance between the arm's own links (mm)",
        f"{report.min_self_clearance_m * 1e3:.2f}",
        "> 0",
    )
    j = int(np.argmax(report.max_joint_speed_rad_s / report.joint_speed_limit_rad_s))
    t.add_row(
        f"fastest joint against its limit ({traj.joint_names[j]}, rad/s)",
        f"{report.max_joint_speed_rad_s[j]:.3f} of {report.joint_speed_limit_rad_s[j]:.3f}",
        "<= 1x",
    )
    t.add_row(
        "final position error (mm)",
        f"{report.final_position_error_m * 1e3:.4f}",
        f"<= {request.task.position_tolerance * 1e3:g}",
    )
    t.add_row(
        "final approach-axis error (deg)",
        f"{report.final_axis_error_deg:.4f}",
        f"<= {request.task.axis_tolerance_deg:g}",
    )
    if report.final_jaw_error_deg is not None:
        t.add_row(
            "final jaw-line error (deg)",
            f"{report.final_jaw_error_deg:.4f}",
            f"<= {request.task.axis_tolerance_deg:g}",
        )
    out.print(t)
    for f in report.failures:
        out.print(f"[red]- {f}[/red]")


_NO_DRIVE_TO_PLOT = (
    "--drive-plot draws a LeKiwi drive: it goes with --fix or --base-pose X Y YAW_DEG on a "
    "problem with a [scene.mobile_base]"
)


def run(args: argparse.Namespace) -> int:
    fps = args.fps
    # At least one frame a second: at 1e-300 the file held the start frame alone.
    if not (math.isfinite(fps) and MIN_FPS <= fps <= MAX_FPS):
        raise InputError(
            f"--fps must be from {MIN_FPS:g} to {MAX_FPS:g} frames a second, got {fps:g}"
        )
    # Check the output paths before the work, so a typo costs nothing: first against each
    # other and the files read (--force replaces outputs, never an input), then each.
    check_output_paths(
        [
            ("--out", args.out, False),
            ("--plot", args.plot, False),
            ("--drive-plot", args.drive_plot, False),
            ("--rrd", args.rrd, False),
            ("--lerobot", args.lerobot, True),
        ],
        [("problem file", args.file), ("--limits file", args.limits)],
    )
    if args.out is not None:
        check_output_path(args.out, args.force)
    if args.plot is not None:
        check_output_file(args.plot, FIGURE_SUFFIXES, "plot", args.force)
    if args.drive_plot is not None:
        if not (args.fix or args.base_pose):
            raise InputError(_NO_DRIVE_TO_PLOT)
        check_output_file(args.drive_plot, (".png",), "drive plot", args.force)
    if args.arm is not None and args.lerobot is None:
        raise InputError(
            "--arm chooses the arm of a bimanual --lerobot dataset; give --lerobot DIR"
        )
    if args.repo_id is not None and args.lerobot is None:
        raise InputError("--repo-id names a --lerobot dataset; give --lerobot DIR")
    if args.lerobot is not None:
        if fps != int(fps):
            raise InputError(
                f"--fps must be a whole number for --lerobot (LeRobot stores it so), got {fps:g}"
            )
        check_dataset_folder(args.lerobot, args.force)
        if args.repo_id is not None and not args.repo_id.strip():
            raise InputError(
                "--repo-id is empty (an unset shell variable?); give a name such as "
                "me/pick_plan, or leave it out for local/<folder name>"
            )
        repo_id = valid_repo_id(args.repo_id or f"local/{Path(args.lerobot).expanduser().name}")
    if args.rrd is not None:
        from planner.recording import check_rrd_path, require_rerun

        check_rrd_path(args.rrd, args.force)
        require_rerun()
    if args.all_targets:
        return _run_all_targets(args, repo_id if args.lerobot is not None else None)
    request, sm, traj, mobile = _plan(args)
    if args.drive_plot is not None and mobile is None:  # --fix of a fixture, not a base
        raise InputError(_NO_DRIVE_TO_PLOT)
    report = replay(sm, traj)
    summary = _summary(request, traj, report)
    table = tabulate(sm, traj, fps, request.gripper)
    drive_replay = None
    if mobile is not None:
        from planner.trajectory.mobile import join_drive, replay_drive

        drive = mobile["drive"]
        drive_replay = replay_drive(drive, mobile["obstacles"], fps)
        table = join_drive(table, drive)
        summary["drive"] = _drive_summary(drive, drive_replay)
        summary["landing"] = None if mobile["landing"] is None else mobile["landing"].to_dict()
        summary["duration_ms"] = 1000.0 * float(table.timestamp[-1])
        shift = 1000.0 * (len(drive.frame_times(fps)) - 1) / fps
        summary["phases"] = [{"name": "drive", "start_ms": 0.0, "stop_ms": shift}] + [
            {**ph, "start_ms": ph["start_ms"] + shift, "stop_ms": ph["stop_ms"] + shift}
            for ph in summary["phases"]
        ]
    summary["gripper"] = table.gripper_schedule.to_dict(ms=True)
    if args.out is not None:
        meta = {"target": request.target.name, "validation": report.to_dict()}
        summary["out"] = str(write_trajectory(table, args.out, force=args.force, metadata=meta))
    if args.lerobot is not None:
        root = write_lerobot(
            [(table, request.task_text)], args.lerobot, arm=args.arm, force=args.force
        )
        summary["lerobot"] = {
            "root": str(root),
            "repo_id": repo_id,
            "episode": 0,
            "task": request.task_text,
            "replay": _replay_command(request.robot.name, args.arm, repo_id, root),
        }
    if args.rrd is not None:
        from planner.recording import record_plan

        summary["rrd"] = str(record_plan(args.rrd, sm, traj, table, request, force=args.force))
    if args.plot is not None:
        from planner.trajectory import plot_key_frames

        summary["plot"] = str(
            plot_key_frames(sm, traj, args.plot, force=args.force, gripper=table.gripper_schedule)
        )
    if args.drive_plot is not None:
        from planner.placement.plot import plot_drive

        summary["drive_plot"] = str(
            plot_drive(
                args.drive_plot,
                request.problem,
                mobile["drive"],
                mobile["obstacles"],
                mobile["landing"],
                force=args.force,
            )
        )
    if args.json:
        print_json(summary)
    else:
        _print_table(request, traj, report)
        out = console()
        plain = {"markup": False, "highlight": False}
        if mobile is not None:
            _print_drive(summary, mobile, out)
        out.print(table.gripper_schedule.describe(), **plain)
        for key in ("out", "rrd", "plot", "drive_plot"):
            if key in summary:
                out.print(f"wrote {summary[key]}", **plain)
        if "lerobot" in summary:
            lr = summary["lerobot"]
            out.print(f"wrote LeRobot dataset {lr['root']} (episode 0); replay it with:", **plain)
            out.print(shell_lines(lr["replay"], out.width), soft_wrap=True, **plain)
    passed = report.passed and (drive_replay is None or drive_replay.passed)
    return 0 if passed else 1


def _drive_summary(drive, replayed) -> dict:
    from planner.placement import BasePlacement
    from planner.settings import PlacementStatus

    d = BasePlacement(
        PlacementStatus.OPTIMAL, drive.start, drive.goal, 0.0, (), {}, 0.0, drive=drive
    )
    return {**d.drive_dict(), "replay": replayed.to_dict()}


def _print_drive(summary: dict, mobile: dict, out) -> None:
    d = summary["drive"]
    rp = d["replay"]
    lines = [
        f"drive first: {d['length_m']:.2f} m, turn {d['turn_deg']:+.1f} deg, "
        f"{d['duration_ms'] / 1000:.2f} s, the arm folded; replay {rp['status']}: "
        f"ends {rp['final_position_error_mm']:.3f} mm and {rp['final_yaw_error_deg']:.4f} "
        f"deg from the pose, footprint clearance {rp['min_clearance_mm']:.0f} mm "
        f"(needs {rp['required_clearance_mm']:.0f}), top speed {rp['max_speed_m_s']:.3f} "
        f"m/s, turn rate {rp['max_yaw_rate_deg_s']:.1f} deg/s"
    ]
    for f in rp["failures"]:
        lines.append(f"- {f}")
    landing = mobile["landing"]
    if landing is not None:
        text = f"landings: {landing.works_text()} ({landing.samples} samples, seed {landing.seed})"
        if not landing.reliable:
            text += f"; limited by {landing.limiting}; try: " + "; or ".join(landing.suggestions)
        lines.append(text)
    out.print(wrap_lines(lines, out.width, hang=2), markup=False, highlight=False)


def _run_all_targets(args: argparse.Namespace, repo_id: str | None) -> int:
    """Every target of the file planned in turn, written as the episodes of one dataset."""
    if args.lerobot is None:
        raise InputError(
            "--all-targets writes the episodes of a --lerobot dataset; give --lerobot DIR"
        )
    if args.target is not None:
        raise InputError("--all-targets plans every target; leave out --target")
    single = [
        f
        for f, v in (
            ("--out", args.out),
            ("--plot", args.plot),
            ("--drive-plot", args.drive_plot),
            ("--rrd", args.rrd),
        )
        if v
    ]
    if single:
        raise InputError(
            f"{', '.join(single)} take one target; with --all-targets write only --lerobot "
            "(or run once per --target)"
        )
    problem = load_problem(args.file)
    tables, summaries, passed = [], [], True
    for target in problem.targets:
        args.target = target.name
        try:
            request, sm, traj, _mobile = _plan(args)
        except PlannerError as exc:
            raise InputError(f"target {target.name!r}: {exc}") from None
        report = replay(sm, traj)
        passed = passed and report.passed
        table = tabulate(sm, traj, args.fps, request.gripper)
        if _mobile is not None:  # every episode starts where the base stands now
            from planner.trajectory.mobile import join_drive, replay_drive

            passed = (
                passed and replay_drive(_mobile["drive"], _mobile["obstacles"], args.fps).passed
            )
            table = join_drive(table, _mobile["drive"])
        tables.append((table, request.task_text))
        summary = _summary(request, traj, report)
        summary["gripper"] = table.gripper_schedule.to_dict(ms=True)
        summaries.append(summary)
    args.target = None
    root = write_lerobot(tables, args.lerobot, arm=args.arm, force=args.force)
    robot = summaries[0]["robot"]
    doc = {
        "targets": summaries,
        "lerobot": {
            "root": str(root),
            "repo_id": repo_id,
            "episodes": [
                {"episode": i, "target": s["target"], "task": task}
                for i, (s, (_, task)) in enumerate(zip(summaries, tables, strict=True))
            ],
            "replay": _replay_command(robot, args.arm, repo_id, root),
        },
    }
    if args.json:
        print_json(doc)
    else:
        out = console()
        for i, s in enumerate(summaries):
            v = s["validation"]
            out.print(
                f"episode {i}: target [bold]{s['target']}[/bold], {s['duration_ms'] / 1000:.2f} s, "
                f"replay {v['status']}"
            )
        out.print(
            f"wrote LeRobot dataset {root} ({len(summaries)} episodes); replay episode 0 with "
            "(--dataset.episode=N for the others):"
        )
        out.print(
            shell_lines(doc["lerobot"]["replay"], out.width),
            soft_wrap=True,
            markup=False,
            highlight=False,
        )
    return 0 if passed else 1


def run_view(args: argparse.Namespace) -> int:
    from planner.trajectory import ViewerUnavailable, view
    from planner.trajectory.viewer import check_display

    _positive(args.speed, "--speed")
    try:
        check_display()  # before the planning, so a headless machine fails at once
    except ViewerUnavailable as exc:
        raise ViewerUnavailable(
            f"{exc}; for a picture instead: planner trajectory {args.file} --plot FILE.png"
        ) from None
    _, sm, traj, _ = _plan(args)
    view(sm, traj, loop=not args.once, speed=args.speed)
    return 0


_REPLAY_TYPES = {"so101": "so101_follower", "so100": "so100_follower", "koch": "koch_follower"}


def _replay_command(robot: str, arm: str | None, repo_id: str, root) -> str:
    """The lerobot-replay command line for the written episode (the port is the user's)."""
    if arm is not None:
        robot_args = (
            "--robot.type=bi_so_follower --robot.left_arm_config.port=PORT_LEFT "
            "--robot.left_arm_config.use_degrees=true --robot.right_arm_config.port=PORT_RIGHT "
            "--robot.right_arm_config.use_degrees=true --robot.id=ID"
        )
    elif robot == "lekiwi":  # the host on the robot runs with --robot.use_degrees=true
        robot_args = "--robot.type=lekiwi_client --robot.remote_ip=IP --robot.id=ID"
    else:
        robot_args = (
            f"--robot.type={_REPLAY_TYPES.get(robot, robot)} --robot.port=PORT "
            "--robot.use_degrees=true --robot.id=ID"
        )
    return (
        f"lerobot-replay {robot_args} --dataset.repo_id={repo_id} "
        f"--dataset.root={root} --dataset.episode=0"
    )


def _radian_yaw(yaw_deg: float, what: str) -> None:
    """A UnitsWarning where a yaw given in degrees looks like radians (a base fix's
    -89.9 deg typed as -1.57)."""
    hint = radian_angles_hint([yaw_deg], what)
    if hint is not None:
        warnings.warn(UnitsWarning(hint), stacklevel=2)
