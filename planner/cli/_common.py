"""Pieces every subcommand shares: robot options, output, one-line errors."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from planner.errors import InputError
from planner.model import Robot, builtin_robot_names, load_robot


class ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line errors (exit status 2) that point at --help."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    pass


def add_robot_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("robot")
    group.add_argument(
        "--robot",
        default=None,
        metavar="NAME",
        help=f"built-in robot: {', '.join(builtin_robot_names())} (default so101)",
    )
    group.add_argument(
        "--urdf",
        default=None,
        metavar="PATH",
        help="load your own URDF or MJCF file instead of a built-in (mesh files may be absent)",
    )
    group.add_argument(
        "--tool-frame",
        default=None,
        metavar="NAME",
        help="tool site or link in --urdf (default: gripper_frame_link, gripper_tcp, ... if present)",
    )
    add_limits_argument(group)


def add_limits_argument(parser) -> None:
    """--limits FILE, on every subcommand that has a robot (the problem file's or --robot)."""
    parser.add_argument(
        "--limits",
        default=None,
        metavar="FILE",
        help="joint limits measured with lerobot-find-joint-limits (TOML or JSON, LeRobot "
        "degrees); they replace the model's limits",
    )


def with_limits(robot: Robot, limits: str | None) -> Robot:
    """The robot with the measured limits of --limits FILE applied (unchanged without)."""
    if limits is None:
        return robot
    from planner.lerobot import load_limits

    return load_limits(limits).apply(robot)


def robot_from_args(args: argparse.Namespace) -> Robot:
    if args.urdf is not None and args.robot is not None:
        raise InputError("give either --robot NAME or --urdf PATH, not both")
    if args.urdf is not None:
        robot = load_robot(args.urdf, tool_frame=args.tool_frame)
    elif args.tool_frame is not None:
        raise InputError("--tool-frame goes with --urdf PATH; built-in robots have their own")
    else:
        robot = load_robot(args.robot or "so101")
    return with_limits(robot, getattr(args, "limits", None))


MAX_MAGNITUDE = 1e6
"""Largest size of a number on the command line (metres, degrees): beyond it the solvers'
arithmetic overflows (--target 1e300 0 0 gave inf errors and a JSON failure)."""


def finite_vector(values: Sequence[float], name: str, nonzero: bool = False) -> list[float]:
    out = [float(v) for v in values]
    if not all(math.isfinite(v) for v in out):
        raise InputError(f"{name} must be finite numbers, got {' '.join(map(str, values))}")
    if any(abs(v) > MAX_MAGNITUDE for v in out):
        raise InputError(
            f"{name}: {' '.join(f'{v:g}' for v in out)} is too large; numbers here are at "
            f"most {MAX_MAGNITUDE:g} in size"
        )
    if nonzero and math.sqrt(sum(v * v for v in out)) < 1e-12:
        raise InputError(f"{name} must not be the zero vector")
    return out


def json_ready(obj: Any) -> Any:
    """``obj`` with every NaN or infinity replaced by None (JSON's null) and numpy scalars
    and arrays turned into Python numbers and lists: JSON has no NaN or Infinity, and a
    reader that meets them (``NaN`` is what Python would print) fails."""
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, dict):
        return {k: json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    return obj


def print_json(obj: Any) -> None:
    """Print ``obj`` as JSON: the whole document is made first (no half document before an
    error), with null where a number is NaN or infinite (:func:`json_ready`)."""
    text = json.dumps(json_ready(obj), indent=2, sort_keys=False, allow_nan=False)
    sys.stdout.write(text + "\n")
