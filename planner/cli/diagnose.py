"""planner diagnose: recorded demonstrations against what the task needs."""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from planner.cli._common import HelpFormatter, add_robot_arguments, print_json
from planner.errors import InputError
from planner.io import check_output_file
from planner.lerobot import LeRobotUnits, load_limits, read_dataset
from planner.lerobot.dataset import MAX_EPISODES
from planner.lerobot.diagnosis import DatasetDiagnosis, diagnose_dataset, plot_diagnosis
from planner.model import Robot
from planner.problem import load_problem, resolve_targets, robot_for

HELP = "check recorded LeRobot demonstrations against a task's required approach"
EPILOG = """\
examples:
  planner diagnose ~/datasets/pick_socket --task problems/socket.toml
  planner diagnose DATASET --robot so101 --task task.toml --episodes 0,3,7 --json
  planner diagnose DATASET --task task.toml --robot koch --calibration koch.json --plot d.png

For every episode: batched FK over every frame; the grasp moment (the start of the
gripper's closing after the approach, or the frame nearest the task point when the gripper
never closes); the approach the human used there (the tool axis), its error against the
task's approach set and the position error; and a verdict:
  fine          within both tolerances
  compensating  at the task point, but the arm cannot make the required approach there
                (certified bound above the tolerance): more data will not help
  off-target    misses the task point, or misses an approach the arm could make

The robot is the task file's unless --robot/--urdf names it (they must agree). Joint values
are LeRobot degrees for SO arms and LeKiwi, -100..100 for Koch (needs --calibration);
--units overrides.

JSON keys: dataset, robot, target, units, target_point_m, approach_kind, approach_axis,
tolerance_deg, tolerance_mm, reachable, best_error_deg, certified_bound_deg, best_q_deg,
episodes (episode, n_frames, grasp_frame, grasp_time_s, detection, tool_point_m,
approach_axis, position_error_mm, approach_error_deg, verdict, reason), summary (episodes,
fine, compensating, off-target, approach_error_deg_median, approach_error_deg_max, text),
timing_s (read, diagnose). timing_s is wall-clock time and differs between runs; the rest
is the same, byte for byte, for the same input.

exit status: 0 done, 2 bad input.
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "diagnose", help=HELP, description=HELP, epilog=EPILOG, formatter_class=HelpFormatter
    )
    p.add_argument("dataset", metavar="DATASET", help="a LeRobot dataset folder (meta/, data/)")
    p.add_argument("--task", required=True, metavar="FILE", help="the task's problem file (TOML)")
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
        help="the arm joints' unit mode (default: degrees; range_m100_100 for Koch)",
    )
    units.add_argument(
        "--calibration",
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
    p.add_argument("--json", action="store_true", help="print the diagnosis as JSON")
    p.add_argument("--plot", default=None, metavar="FILE.png", help="write a picture of it")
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
                a, b = (int(x) for x in part.split("-", 1))
                if b < a:
                    raise ValueError
            else:
                a = b = int(part)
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
    if args.urdf is not None and args.robot is not None:
        raise InputError("give either --robot NAME or --urdf PATH, not both")
    robot = robot_for(problem)
    named = args.robot if args.robot is not None else args.urdf and Path(args.urdf).stem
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


def run(args: argparse.Namespace) -> int:
    if args.plot is not None:
        check_output_file(args.plot, (".png",), "plot", args.force)
    episodes = parse_episodes(args.episodes)
    problem = load_problem(args.task)
    robot = _robot(args, problem)
    target = _pick_target(resolve_targets(problem, robot), args.target, problem.source)
    units = LeRobotUnits.for_robot(robot, args.units, args.calibration)

    t0 = time.perf_counter()
    dataset = read_dataset(args.dataset, robot, units=units, episodes=episodes)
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
    if args.json:
        out = {
            "dataset": str(dataset.info.root),
            "robot": robot.name,
            "target": target.name,
            "units": units.mode.value,
            **diagnosis.to_dict(),
            "timing_s": {"read": round(t1 - t0, 4), "diagnose": round(t2 - t1, 4)},
        }
        print_json(out)
        return 0
    _print(robot, target.name, dataset.n_frames, diagnosis)
    return 0


def _fmt_deg(v: float) -> str:
    return f"{v:.1f}" if math.isfinite(v) else "unreachable"


def _print(robot: Robot, target: str, n_frames: int, d: DatasetDiagnosis) -> None:
    console = Console()
    console.print(
        f"[bold]{robot.name}[/bold]: {len(d.episodes)} episodes, {n_frames} frames, "
        f"against target {target!r} (tolerance {d.tolerance_deg:g} deg, {d.tolerance_mm:g} mm)"
    )
    console.print(
        f"best approach at the task point: {_fmt_deg(d.best_error_deg)} deg off "
        f"(certified >= {_fmt_deg(d.certified_bound_deg)} deg)"
    )
    t = Table()
    for col in ("episode", "frame", "t (s)", "found by", "mm off", "deg off"):
        t.add_column(col, justify="left" if col == "found by" else "right")
    t.add_column("verdict", no_wrap=True, min_width=12)
    colour = {"fine": "green", "compensating": "yellow", "off-target": "red"}
    for e in d.episodes:
        t.add_row(
            str(e.episode),
            str(e.grasp_frame),
            f"{e.grasp_time_s:.2f}",
            e.detection,
            f"{e.position_error_mm:.1f}",
            f"{e.approach_error_deg:.1f}",
            f"[{colour[e.verdict]}]{e.verdict}[/{colour[e.verdict]}]",
        )
    console.print(t)
    console.print("frame: the grasp moment; mm off, deg off: position and approach errors there")
    console.print(d.summary)
