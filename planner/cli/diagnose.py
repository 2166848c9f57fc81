"""planner diagnose: recorded demonstrations against what the task needs."""

from __future__ import annotations

import argparse
import math
import time
import warnings
from pathlib import Path

import numpy as np
from rich.table import Table

from planner.cli._common import (
    HelpFormatter,
    add_robot_arguments,
    check_robot_names,
    console,
    integer,
    path,
    print_json,
)
from planner.cli.commands import command_help
from planner.errors import InputError
from planner.io import check_output_file, check_output_paths
from planner.lerobot import (
    DatasetInfo,
    LeRobotUnits,
    NormMode,
    UnitsEvidence,
    load_dataset_info,
    load_limits,
    read_dataset,
    recorded_units,
)
from planner.lerobot.dataset import (
    MAX_EPISODES,
    MAX_FRAMES,
    MAX_JOINT_VALUE,
    MAX_TIMESTAMP,
    row_blocks,
)
from planner.lerobot.diagnosis import (
    DatasetDiagnosis,
    diagnose_dataset,
    frozen_state,
    plot_diagnosis,
)
from planner.lerobot.robot_types import (
    BIMANUAL_ARMS,
    LEROBOT_ROBOT_TYPES,
    lerobot_type,
    names_no_robot,
    unknown_type_hint,
)
from planner.model import Robot, UnitsWarning, resolve_robot_name
from planner.problem import load_problem, resolve_targets, robot_for

HELP = command_help("diagnose")
EPILOG = f"""\
examples:
  python examples/07_diagnose_dataset.py mug_demos --force   # four demonstrations
  planner diagnose mug_demos --task problems/mug_handle_sideways.toml
  planner diagnose mug_demos --task problems/mug_handle_sideways.toml \\
      --episodes 0,3 --json
  planner diagnose mug_demos --task problems/mug_handle_sideways.toml \\
      --plot diag.png --force
  planner diagnose mug_demos --task problems/mug_handle_sideways.toml \\
      --rrd demo.rrd --force

Your own recording: planner diagnose ~/datasets/NAME --task FILE.toml; a Koch dataset
adds --units range_m100_100 --calibration FILE.json; a bimanual one --arm left|right.

For every episode: batched FK over every frame; the grasp moment (the start of the
gripper's closing after the approach, or the frame nearest the task point when the gripper
never closes); the approach the human used there (the tool axis), its error against the
task's approach set and the position error; and a verdict:
  fine          within both tolerances
  compensating  at the task point, but the arm cannot make the required approach there
                (certified bound above the tolerance): more data will not help
  off-target    misses the task point, or misses an approach the arm could make

The robot is the task file's; --robot/--urdf must name the same one. info.json's
robot_type must fit it (so_follower, so101_follower, so100_follower: SO arms; koch_follower;
lekiwi, lekiwi_client; bi_so_follower, bi_so100_follower: two SO arms; the leader arms'
so_leader ... bi_so100_leader and lerobot 0.2's so100, so101, koch, koch_bimanual), else it
is an error, and so is a robot_type the planner does not know (a typo such as
so10_follower: the error names the closest known type); null or "unknown" names no robot
and is not checked. --robot NAME overrides a wrong or unknown robot_type. Of a bimanual
dataset --arm left|right picks one arm (left_shoulder_pan.pos ...): the task's robot is
that arm, its base pose the task file's.

A LeKiwi's base is followed: observation.state's x.vel, y.vel [m/s] and theta.vel [deg/s]
(the base's own frame, x forward, y left) are integrated over each episode's timestamps
from the task file's scene.mobile_base pose at its first frame (each frame's velocity
held until the next, as LeRobot's driver holds it and planner trajectory --fix writes
it), and every frame is judged with the base where it is, the best approach with the base
where it stood at the grasp; the table's "base m" and the JSON's episodes[].base say how
far it drove. Timestamps then must step at about 1/fps (within a factor 1.5), else it is
an error: the drive would come out that many times too far or too short. Without those columns the base
stands at the task's pose. --rrd draws each frame's arm where the base took it, in the
arm's base frame at the episode's start (where the task and the scene are drawn).

An observation.state whose arm joints hold one pose in every frame of every episode while
action moves them (by more than 1 deg) is an error: the state was not recorded, and its
verdicts would judge that pose. When only some episodes are so, a warning names them.

--plot and --rrd may not name the dataset folder, the task, --calibration, --limits or
--urdf file, nor each other: an error even with --force (it replaces outputs, never an
input).

Units of the arm joints (info.json does not record them): --units says; else the data
proves degrees (a value beyond +-100, or servo readings all on the degree mode's step of
360/4095 deg); else the default of the lerobot releases that wrote that robot_type and
format: degrees for so_follower (lerobot 0.4.4 on), -100..100 for koch_follower and for
so100_follower/so101_follower in v3.0 (lerobot 0.4.0-0.4.2, needs --calibration). An SO
arm's v2.x dataset (lerobot 0.3.x, whose SO followers defaulted to use_degrees=false) and a
LeKiwi dataset (-100..100 before lerobot 0.6) need --units unless the data proves them:
--units degrees, or --units range_m100_100 --calibration FILE. The JSON's units_basis
says which rule decided. Arm values that are all within +-3.2 (at least one 0.5 or more)
look like radians, degrees converted before they were written: an error, whatever
--units says; convert them to degrees.

At most {MAX_FRAMES:,} frames are read at once (of the whole dataset, or of the
episodes --episodes names), counted before the data is read: check a larger dataset a
part of its episodes at a time. Timestamps are seconds, from 0 to {MAX_TIMESTAMP:.0e},
checked against fps (milliseconds are refused); times are reported into each episode (Unix
times from its first frame). Joint values are within +-{MAX_JOINT_VALUE:,.0f} (LeRobot units).

JSON (one object; schema in docs/json/diagnose.schema.json): dataset, robot, robot_type,
arm, target, units, units_basis, target_point_m, approach_kind, approach_axis,
tolerance_deg, tolerance_mm, reachable, exact_error_deg (the best approach error with the
tool point exactly on the task point), lower_bound_deg (its certified lower bound),
exact_q_deg (by joint name), episodes (episode, n_frames, grasp_frame, grasp_time_ms,
detection, tool_point_m and approach_axis in the task's base frame, position_error_mm,
approach_error_deg, verdict, reason; base, with a LeKiwi's velocities: travel_m,
turn_deg, at_grasp (x_m, y_m, yaw_deg in the world), moved_mm (at the grasp, from the
start), exact_error_deg and lower_bound_deg with the base there), summary (episodes,
fine, compensating, off_target, approach_error_deg_median,
approach_error_deg_max, text), read_time_ms, diagnose_time_ms, rrd (with --rrd).
grasp_time_ms is the time into its episode; read_time_ms and diagnose_time_ms are
wall-clock times and differ between runs; the rest is the same, byte for byte, for the
same input.

exit status: 0 done, 2 bad input.
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "diagnose", help=HELP, description=HELP, epilog=EPILOG, formatter_class=HelpFormatter
    )
    p.add_argument(
        "dataset", type=path, metavar="DATASET", help="a LeRobot dataset folder (meta/, data/)"
    )
    p.add_argument(
        "--task", required=True, type=path, metavar="FILE", help="the task's problem file (TOML)"
    )
    p.add_argument(
        "--target",
        default=None,
        metavar="NAME",
        help="which target of the task file (needed when it has several)",
    )
    p.add_argument(
        "--episodes",
        default=None,
        metavar="LIST",
        help="episodes to check, e.g. 0,3,7 or 2-5 (default: all)",
    )
    add_robot_arguments(p)
    units = p.add_argument_group("LeRobot units")
    units.add_argument(
        "--units",
        default=None,
        choices=("degrees", "range_m100_100"),
        help="the arm joints' unit mode (default: proven by the data or the robot type's default, see below)",
    )
    units.add_argument(
        "--calibration",
        type=path,
        default=None,
        metavar="FILE",
        help="the robot's LeRobot calibration JSON (needed for range_m100_100)",
    )
    units.add_argument(
        "--gripper-closes",
        default="down",
        choices=("down", "up"),
        help="whether closing the gripper lowers its 0..100 value (default: down)",
    )
    p.add_argument(
        "--arm",
        choices=BIMANUAL_ARMS,
        default=None,
        help="the arm of a bimanual dataset (bi_so_follower) to check",
    )
    p.add_argument("--json", action="store_true", help="print the diagnosis as JSON")
    p.add_argument(
        "--rrd", type=path, default=None, metavar="FILE.rrd", help="write a rerun recording of it"
    )
    p.add_argument(
        "--plot", type=path, default=None, metavar="FILE.png", help="write a picture of it"
    )
    p.add_argument("--force", action="store_true", help="replace existing output files")
    p.set_defaults(run=run)


_MAX_EPISODES = MAX_EPISODES  # in all, over every part of --episodes


def parse_episodes(text: str | None) -> list[int] | None:
    """``"0,3,7"`` or ``"2-5"`` (or both, comma-separated) -> sorted episode indices, at
    most :data:`planner.lerobot.dataset.MAX_EPISODES` in all (counted before any list is
    built: twenty ranges of a million once took 20 s and 1.9 GB)."""
    if text is None:
        return None
    spans: list[tuple[int, int]] = []
    count = 0
    for part in text.split(","):
        part = part.strip()
        shown = part if len(part) <= 40 else part[:37] + "..."
        try:
            if len(part) > 40:
                raise ValueError
            if "-" in part:
                a, b = (integer(x) for x in part.split("-", 1))
                if b < a:
                    raise ValueError
            else:
                a = b = integer(part)
        except ValueError:
            raise InputError(
                f"--episodes: {shown!r} is not an episode index or a range like 2-5"
            ) from None
        if a < 0:
            raise InputError("--episodes: episode indices are >= 0")
        count += b - a + 1
        if count > _MAX_EPISODES:  # a typo such as 0-99999999999 must not hang
            raise InputError(
                f"--episodes names more than {_MAX_EPISODES} episodes (at {shown!r}); at most "
                f"{_MAX_EPISODES} at a time"
            )
        spans.append((a, b))
    out: set[int] = set()
    for a, b in spans:
        out.update(range(a, b + 1))
    return sorted(out)


def _robot(args: argparse.Namespace, problem) -> Robot:
    """The task's robot (with its limits and base pose), then --limits; --robot/--urdf
    must name the same robot."""
    check_robot_names(args)
    if args.urdf is not None and args.robot is not None:
        raise InputError("give either --robot NAME or --urdf PATH, not both")
    robot = robot_for(problem)
    named = args.robot if args.robot is not None else args.urdf and Path(args.urdf).stem
    if args.robot is not None:  # LeRobot's names (so101_follower) are the built-in's
        named = resolve_robot_name(args.robot)[0] or args.robot
    if named and named != robot.name:
        raise InputError(
            f"task {problem.source} is for robot {robot.name!r} but the command names "
            f"{named!r}; drop --robot/--urdf or use the task's robot"
        )
    if args.limits is not None:
        robot = load_limits(args.limits).apply(robot)
    return robot


def _pick_target(targets, name: str | None, source: str):
    if name is None:
        if len(targets) > 1:
            raise InputError(
                f"task {source} has {len(targets)} targets; choose one with --target: "
                f"{', '.join(t.name for t in targets)}"
            )
        return targets[0]
    for t in targets:
        if t.name == name:
            return t
    raise InputError(
        f"task {source} has no target {name!r}; targets are: {', '.join(t.name for t in targets)}"
    )


def _check_robot_type(args: argparse.Namespace, info: DatasetInfo, robot: Robot) -> None:
    """info.json's robot_type against the task's robot and --arm (--robot overrides)."""
    t = lerobot_type(info.robot_type)
    named = args.robot is not None or args.urdf is not None
    if t is None and not names_no_robot(info.robot_type) and not named:
        if robot.name in _BUILTIN:  # a typo (so10_follower) or another robot's dataset
            known = ", ".join(LEROBOT_ROBOT_TYPES)
            raise InputError(
                f"{info.root}: info.json's robot_type {info.robot_type!r} is not a LeRobot "
                f"robot type of these arms{unknown_type_hint(info.robot_type)}; they are: "
                f"{known}; fix it in meta/info.json, or pass --robot {robot.name} if the "
                f"dataset is the task's {robot.name}"
            )
    if t is not None and t.bimanual and args.arm is None:
        raise InputError(
            f"{info.root}: a bimanual dataset (robot_type {t.name!r}): choose one arm with "
            "--arm left or --arm right (the task's robot is that arm, its base pose the "
            "task file's)"
        )
    if args.arm is not None and t is not None and not t.bimanual:
        raise InputError(
            f"{info.root}: --arm picks an arm of a bimanual dataset, but robot_type "
            f"{t.name!r} has one arm; leave out --arm"
        )
    if t is None or named or robot.name not in _BUILTIN:
        return
    if robot.name not in t.robots:
        raise InputError(
            f"{info.root}: recorded with robot_type {t.name!r} ({' or '.join(t.robots)}) but "
            f"the task is for {robot.name!r}; use a task for that robot, or pass --robot "
            f"{robot.name} if the dataset's robot_type is wrong"
        )


_BUILTIN = ("so100", "so101", "koch", "lekiwi")


def _units(args, info: DatasetInfo, robot: Robot, episodes):
    """(units, basis, dataset or None): --units, else the proof in the data, else the
    default of the releases that wrote this robot_type, else a one-line refusal."""
    if args.units is not None:
        return LeRobotUnits.for_robot(robot, args.units, args.calibration), "given (--units)", None
    evidence = recorded_units(info.codebase_version, info.robot_type)
    if evidence.mode is NormMode.DEGREES:
        return LeRobotUnits.for_robot(robot, "degrees", args.calibration), evidence.basis, None
    if evidence.mode is NormMode.RANGE_M100_100 and args.calibration is not None:
        units = LeRobotUnits.for_robot(robot, "range_m100_100", args.calibration)
        return units, evidence.basis, None
    # Read as degrees; keep it only if the data proves it.
    degrees = LeRobotUnits.for_robot(robot, "degrees", args.calibration)
    dataset = read_dataset(info, robot, units=degrees, episodes=episodes, arm_prefix=args.arm)
    proven = recorded_units(info.codebase_version, info.robot_type, np.degrees(dataset.q))
    if proven.proven:
        return degrees, proven.basis, dataset
    raise InputError(_refusal(info, evidence))


def _refusal(info: DatasetInfo, evidence: UnitsEvidence) -> str:
    t = lerobot_type(info.robot_type)
    what = (
        f"a {t.name} dataset ({info.codebase_version})"
        if t
        else f"a {info.codebase_version} dataset"
    )
    if evidence.mode is NormMode.RANGE_M100_100:
        why = f"{t.history}" if t else evidence.basis
        return (
            f"{info.root}: {what} holds the arm joints in -100..100 by default ({why}), and "
            "nothing in it says otherwise; give --units range_m100_100 --calibration FILE, or "
            "--units degrees if it was recorded with use_degrees=true"
        )
    return (
        f"{info.root}: cannot tell the arm joints' units of {what}: {evidence.basis}; give "
        "--units degrees, or --units range_m100_100 --calibration FILE"
    )


def _peak_value(units: LeRobotUnits, q: np.ndarray) -> float:
    """The largest arm value of ``q`` [rad] in ``units``, a block of frames at a time (no
    temporary array of every frame)."""
    peak = 0.0
    for b in row_blocks(q.shape[0]):
        peak = max(peak, float(np.abs(units.from_radians(q[b])).max()))
    return peak


OUTSIDE_LIMITS_DEG = 20.0
"""[deg] How far beyond a joint limit a recorded arm value must lie to be said: small
excursions are calibration drift, large ones a wrong zero, homing or units."""


def outside_limits_hint(robot: Robot, dataset) -> str | None:
    """What to say when recorded arm values lie more than :data:`OUTSIDE_LIMITS_DEG` beyond
    the robot's joint limits (a wrong zero or homing: 400 deg added to elbow_flex gave
    confident "off-target" verdicts without a word), else None. Counted a block of frames
    at a time."""
    q = dataset.q
    margin = math.radians(OUTSIDE_LIMITS_DEG)
    lo, hi = robot.lower - margin, robot.upper + margin
    count, first, worst = 0, None, np.zeros(5)
    for b in row_blocks(q.shape[0]):
        part = q[b]
        excess = np.maximum(lo - part, part - hi)  # > 0 beyond the margin
        bad = np.flatnonzero((excess > 0).any(axis=1))
        if bad.size:
            count += bad.size
            first = b.start + int(bad[0]) if first is None else first
            worst = np.maximum(worst, excess.max(axis=0))
    if not count:
        return None
    e = int(np.searchsorted(dataset.starts, first, side="right") - 1)
    episode = dataset.episodes[e]
    frame = int(episode.frame_index[first - int(dataset.starts[e])])
    j = int(np.argmax(worst))
    beyond = math.degrees(worst[j]) + OUTSIDE_LIMITS_DEG
    return (
        f"{count:,} frames hold arm values more than {OUTSIDE_LIMITS_DEG:g} deg beyond the "
        f"joint limits (the first at episode:frame {episode.index}:{frame}; "
        f"{robot.joint_names[j]} up to {beyond:.1f} deg beyond its range "
        f"{math.degrees(robot.lower[j]):.1f}..{math.degrees(robot.upper[j]):.1f}): a wrong "
        "zero, homing or calibration? Their verdicts are of poses the arm cannot take"
    )


def frozen_state_check(dataset, robot: Robot) -> None:
    """An ``observation.state`` whose arm holds one pose in every frame of every episode
    while ``action`` moves: a one-line error (its verdicts would all be of that pose);
    such episodes among others that move: a warning naming them."""
    f = frozen_state(dataset)
    if f is None:
        return
    joint = robot.joint_names[f.joint]
    moves = f"action moves up to {f.action_deg:.0f} deg ({joint} in episode {f.where})"
    if f.every_episode:
        what = "all 0" if f.all_zero else "one pose in every frame"
        raise InputError(
            f"{dataset.info.root}: observation.state does not move in any episode ({what}) "
            f"while {moves}: was the state recorded (the follower connected)? Its verdicts "
            "would judge that pose, not the demonstrations"
        )
    shown = ", ".join(str(e) for e in f.episodes[:10]) + (
        f" and {len(f.episodes) - 10} more" if len(f.episodes) > 10 else ""
    )
    warnings.warn(
        UnitsWarning(
            f"{dataset.info.root}: observation.state holds one arm pose in every frame of "
            f"episode{'s' if len(f.episodes) > 1 else ''} {shown} while {moves}: was the "
            "state recorded there? Their verdicts judge that pose"
        ),
        stacklevel=1,
    )


def _base_line(robot: Robot, d: DatasetDiagnosis) -> str | None:
    """What the text output says of a mobile base's recorded drive, or None."""
    bases = [e.base for e in d.episodes if e.base is not None]
    if not bases or robot.base_pose is None:
        return None
    x, y, yaw = robot.base_pose
    start = f"the task's base pose (x {x:.3f} m, y {y:.3f} m, yaw {math.degrees(yaw):.1f} deg)"
    if not any(b.travel_m > 0.0 or b.turn_deg > 0.0 for b in bases):
        return f"base m: x.vel, y.vel, theta.vel are 0 in every episode; it stands at {start}"
    return (
        f"base m: how far the base drove, its x.vel, y.vel, theta.vel integrated from {start} "
        "at each episode's first frame; every frame is judged with the base where it is"
    )


def run(args: argparse.Namespace) -> int:
    # Before any work: the outputs against each other and against every file read
    # (--force replaces outputs, never an input), then each.
    check_output_paths(
        [("--plot", args.plot, False), ("--rrd", args.rrd, False)],
        [
            ("dataset", args.dataset),
            ("task file", args.task),
            ("calibration file", args.calibration),
            ("--limits file", args.limits),
            ("--urdf file", args.urdf),
        ],
    )
    if args.plot is not None:
        check_output_file(args.plot, (".png",), "plot", args.force)
    if args.rrd is not None:
        from planner.recording import check_rrd_path, require_rerun

        check_rrd_path(args.rrd, args.force)
        require_rerun()
    episodes = parse_episodes(args.episodes)
    problem = load_problem(args.task)
    robot = _robot(args, problem)
    target = _pick_target(resolve_targets(problem, robot), args.target, problem.source)

    t0 = time.perf_counter()
    info = load_dataset_info(args.dataset)
    _check_robot_type(args, info, robot)
    units, basis, dataset = _units(args, info, robot, episodes)
    if dataset is None:
        dataset = read_dataset(info, robot, units=units, episodes=episodes, arm_prefix=args.arm)
    if units.mode is NormMode.RANGE_M100_100:
        peak = _peak_value(units, dataset.q)
        if peak > 100.0 + 1e-3:
            raise InputError(
                f"{info.root}: arm values reach {peak:.1f}, beyond -100..100: they are not "
                "range_m100_100; try --units degrees"
            )
    frozen_state_check(dataset, robot)
    hint = outside_limits_hint(robot, dataset)
    if hint is not None:
        warnings.warn(UnitsWarning(f"{info.root}: {hint}"), stacklevel=1)
    t1 = time.perf_counter()
    diagnosis = diagnose_dataset(
        robot,
        dataset,
        target.point,
        target.approach,
        target.tolerance_deg,
        target.tolerance_mm,
        closes=args.gripper_closes,
    )
    t2 = time.perf_counter()
    if args.plot is not None:
        plot_diagnosis(args.plot, diagnosis, title=f"{robot.name}: {target.name}")
    rrd = None
    if args.rrd is not None:
        from planner.recording import record_diagnosis
        from planner.trajectory import scene_from_problem

        scene = scene_from_problem(problem, robot, target.frame)
        rrd = str(record_diagnosis(args.rrd, robot, dataset, diagnosis, scene, force=args.force))
    if args.json:
        out = {
            "dataset": str(dataset.info.root),
            "robot": robot.name,
            "robot_type": info.robot_type,
            "arm": args.arm,
            "target": target.name,
            "units": units.mode.value,
            "units_basis": basis,
            **diagnosis.to_dict(robot.joint_names),
            "read_time_ms": round(1000.0 * (t1 - t0), 1),
            "diagnose_time_ms": round(1000.0 * (t2 - t1), 1),
        }
        if rrd is not None:
            out["rrd"] = rrd
        print_json(out)
        return 0
    _print(robot, target.name, dataset.n_frames, diagnosis)
    out = console()
    out.print(f"units: {units.mode.value} ({basis})", markup=False, highlight=False)
    if rrd is not None:
        out.print(f"wrote {rrd}", markup=False, highlight=False)
    return 0


def _fmt_deg(v: float) -> str:
    return f"{v:.1f}" if math.isfinite(v) else "unreachable"


def _print(robot: Robot, target: str, n_frames: int, d: DatasetDiagnosis) -> None:
    out = console()
    out.print(
        f"[bold]{robot.name}[/bold]: {len(d.episodes)} episodes, {n_frames} frames, "
        f"against target {target!r} (tolerance {d.tolerance_deg:g} deg, {d.tolerance_mm:g} mm)"
    )
    base = _base_line(robot, d)
    drove = any(e.base is not None and e.base.moved for e in d.episodes)
    out.print(
        f"best approach at the task point{' with the base at the task pose' if drove else ''}: "
        f"{_fmt_deg(d.best_error_deg)} deg off (certified >= {_fmt_deg(d.certified_bound_deg)} deg)"
    )
    t = Table()
    cols = ["episode", "frame", "t (s)", "found by", "mm off", "deg off"]
    if base is not None:
        cols.append("base m")
    for col in cols:
        t.add_column(col, justify="left" if col == "found by" else "right")
    t.add_column("verdict", no_wrap=True, min_width=12)
    colour = {"fine": "green", "compensating": "yellow", "off-target": "red"}
    for e in d.episodes:
        row = [
            str(e.episode),
            str(e.grasp_frame),
            f"{e.grasp_time_s:.2f}",
            e.detection,
            f"{e.position_error_mm:.1f}",
            f"{e.approach_error_deg:.1f}",
        ]
        if base is not None:
            row.append("-" if e.base is None else f"{e.base.travel_m:.3f}")
        t.add_row(*row, f"[{colour[e.verdict]}]{e.verdict}[/{colour[e.verdict]}]")
    out.print(t)
    out.print("frame: the grasp moment; mm off, deg off: position and approach errors there")
    if base is not None:
        out.print(base, markup=False, highlight=False)
    out.print(d.summary)
