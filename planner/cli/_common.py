"""Pieces every subcommand shares: robot options, output, one-line errors."""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import textwrap
import warnings
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

from planner.errors import ConventionError, InputError, NoToolFrame, ToolAxisError

if TYPE_CHECKING:
    from planner.model import Robot

# numpy and the robot models (MuJoCo) are imported where they are used, so that
# 'planner --help' and the argument checks of a command do not wait for them


_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)(e[-+]?\d+)?$|^-(inf|infinity|nan)$", re.I)


_NUMBER = re.compile(
    r"[-+]?(\d+\.?\d*|\.\d+)(e[-+]?\d+)?|[-+]?(inf|infinity|nan)", re.IGNORECASE | re.ASCII
)
_INTEGER = re.compile(r"[-+]?\d+", re.ASCII)


def number(text: str) -> float:
    """argparse type: a number written in plain ASCII decimal (``0.15``, ``-2e-3``, ``inf``).
    Python's float() also reads ``1_0`` as 10 and other scripts' digits (Arabic-Indic,
    full-width) as digits; on a command line those are typing slips, not numbers."""
    if not _NUMBER.fullmatch(text.strip()):
        raise ValueError(text)
    return float(text)


def integer(text: str) -> int:
    """argparse type: a whole number in plain ASCII digits (see :func:`number`)."""
    if not _INTEGER.fullmatch(text.strip()):
        raise ValueError(text)
    return int(text)


def path(text: str) -> str:
    """argparse type: the name of a file or folder to read or write. An empty one is a
    slip (an unset shell variable), not the current folder that ``Path("")`` names:
    ``--out ''`` was reported as output '.', and ``--lerobot '' --force`` set out to
    replace the current folder."""
    if not text.strip():
        raise argparse.ArgumentTypeError(
            "is empty (an unset shell variable?); give a file or folder name"
        )
    return text


number.__name__ = "number"
integer.__name__ = "whole-number"


class ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line errors (exit status 2) that point at --help."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        # -1e-3, -.5 and -inf are values too (argparse's own pattern knows only -1 and
        # -0.5): else --target 0.3 -1e-3 0.1 ended in "expected 3 arguments"
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Descriptions and epilogs with their prose filled to the help's width (COLUMNS, or
    the terminal's), never splitting a word; indented lines (examples, tables) and blank
    lines stay as written."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        out: list[str] = []
        prose: list[str] = []

        def flush() -> None:
            if prose:
                out.extend(
                    textwrap.wrap(
                        " ".join(" ".join(prose).split()),
                        width=max(width, 40),
                        initial_indent=indent,
                        subsequent_indent=indent,
                        break_long_words=False,
                        break_on_hyphens=False,
                    )
                )
                prose.clear()

        for line in text.split("\n"):
            if line.strip() and not line[:1].isspace():
                prose.append(line)
                continue
            flush()  # a blank line, or an indented one (an example, a table row)
            out.append(indent + line if line.strip() else "")
        flush()
        return "\n".join(out)


def add_robot_arguments(parser: argparse.ArgumentParser) -> None:
    from planner.model import TOOL_AXES, ZERO_CONVENTIONS, builtin_robot_names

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
        help="load your own URDF or MJCF file instead of a built-in (mesh files may be "
        'absent), in metres and radians (MJCF: degrees unless <compiler angle="radian">); '
        "expand a xacro file first",
    )
    group.add_argument(
        "--tool-frame",
        default=None,
        metavar="NAME",
        help="tool site or link in --urdf (default: the first of tool, gripper_frame_link, "
        "gripperframe, gripper_tcp, tcp, ... in the file, said on stderr)",
    )
    group.add_argument(
        "--tool-axis",
        default=None,
        choices=TOOL_AXES,
        metavar="AXIS",
        help="axis of the --urdf tool frame that is the approach axis: x, y, z (default), or "
        "--tool-axis=-x, -y, -z; it must run along the wrist_roll axis out of the fingers",
    )
    group.add_argument(
        "--joint-names",
        nargs="+",
        default=None,
        metavar="ROLE=NAME",
        help="the --urdf file's names of LeRobot's joints, e.g. shoulder_pan=Rotation "
        "shoulder_lift=Pitch (default: LeRobot's names if the file has them, else by their "
        "place in the chain, said on stderr)",
    )
    group.add_argument(
        "--zero",
        default=None,
        choices=ZERO_CONVENTIONS,
        help="where LeRobot's zero lies in the --urdf file: file (its own zero), middle (the "
        "middle of each joint's range, LeRobot's degree mode), auto (default: file, unless a "
        "range is centred over 10 deg off the file's zero: middle, said on stderr)",
    )
    group.add_argument(
        "--zero-offsets-deg",
        nargs=5,
        type=number,
        default=None,
        metavar=("PAN", "LIFT", "ELBOW", "FLEX", "ROLL"),
        help="the --urdf file's joint angles at LeRobot's zero [deg], LeRobot order: "
        "q_deg = q_file_deg - offset",
    )
    add_limits_argument(group)


def add_limits_argument(parser) -> None:
    """--limits FILE, on every subcommand that has a robot (the problem file's or --robot)."""
    parser.add_argument(
        "--limits",
        type=path,
        default=None,
        metavar="FILE",
        help="joint limits measured with lerobot-find-joint-limits (TOML or JSON, LeRobot "
        "degrees: its printed lines, or a [joints] table; not the calibration file itself); "
        "they replace the model's limits",
    )


def with_limits(robot: Robot, limits: str | None, problem=None) -> Robot:
    """The robot with the measured limits of --limits FILE applied (unchanged without).
    With the problem file the robot came from: a note names the joints whose limits in
    the file's ``joint_limits_deg`` the measured ones replace."""
    if limits is None:
        return robot
    from planner.lerobot import load_limits

    measured = load_limits(limits)
    if problem is not None:
        note_replaced_limits(problem, measured, robot, limits)
    return measured.apply(robot)


def note_replaced_limits(problem, measured, robot: Robot, path: str) -> None:
    """A :class:`ConventionNote` when --limits FILE names joints the problem file's
    ``joint_limits_deg`` also sets: the measured limits win for them."""
    from planner.model import ConventionNote

    if not problem.joint_limits_deg:
        return
    ours = {robot.joint_index(n) for n in problem.joint_limits_deg}
    both = sorted({robot.joint_index(n) for n in measured.joints} & ours)
    if both:
        names = ", ".join(robot.joint_names[i] for i in both)
        warnings.warn(
            ConventionNote(
                f"--limits {path} sets {names}: its limits replace those of the problem "
                f"file's joint_limits_deg ({problem.source})"
            ),
            stacklevel=2,
        )


_FILE_OPTIONS = ("tool_frame", "tool_axis", "joint_names", "zero", "zero_offsets_deg")


def _flag(option: str) -> str:
    return "--" + option.replace("_", "-")


def _joint_names(values: list[str] | None) -> dict[str, str] | None:
    from planner.model import JOINT_ROLES

    if values is None:
        return None
    out: dict[str, str] = {}
    for item in values:
        role, sep, name = item.partition("=")
        if not sep or not role or not name:
            raise InputError(
                f"--joint-names: {item!r} is not ROLE=NAME (roles: {', '.join(JOINT_ROLES)})"
            )
        if role in out:
            raise InputError(f"--joint-names: {role} is given twice")
        out[role] = name
    return out


def load_user_robot(args: argparse.Namespace) -> Robot:
    """The --urdf file with the robot options, its errors worded with the flags to give."""
    from planner.model import load_robot

    if args.zero_offsets_deg is not None:
        finite_vector(args.zero_offsets_deg, "--zero-offsets-deg")
    try:
        return load_robot(
            args.urdf,
            tool_frame=args.tool_frame,
            tool_axis=args.tool_axis,
            joint_names=_joint_names(args.joint_names),
            zero=args.zero,
            zero_offsets_deg=args.zero_offsets_deg,
        )
    except ToolAxisError as exc:
        raise InputError(f"{exc}; give --tool-axis={exc.suggested}") from None
    except NoToolFrame as exc:
        raise InputError(
            f"{exc.where}: no tool frame given, and none has a known tool-frame name "
            f"({', '.join(exc.guesses)}); give --tool-frame; frames in {exc.where}: "
            f"{', '.join(exc.known) or '(none)'}"
        ) from None
    except ConventionError as exc:
        raise InputError(f"{exc} ({_flag(exc.option)})") from None


def check_robot_names(args: argparse.Namespace) -> None:
    """An empty --robot or --urdf is a mistake (an unset shell variable), not the default
    robot: it was read as so101, or as the current folder."""
    for flag, value in (("--robot", args.robot), ("--urdf", args.urdf)):
        if value is not None and not value.strip():
            raise InputError(
                f"{flag} is empty; give a built-in robot name (so101, so100, koch, lekiwi) "
                "with --robot or a robot file with --urdf PATH"
            )


def robot_from_args(args: argparse.Namespace) -> Robot:
    from planner.model import load_robot

    check_robot_names(args)
    if args.urdf is not None and args.robot is not None:
        raise InputError("give either --robot NAME or --urdf PATH, not both")
    if args.urdf is not None:
        robot = load_user_robot(args)
    else:
        for option in _FILE_OPTIONS:
            if getattr(args, option, None) is not None:
                raise InputError(
                    f"{_flag(option)} goes with --urdf PATH; built-in robots have their own"
                )
        robot = load_robot(args.robot or "so101")
    return with_limits(robot, getattr(args, "limits", None))


SMALL, MEDIUM, LARGE = "small", "medium", "large"
"""How much kernel work a command has ahead (:func:`choose_kernels`)."""


OWN_PROCESS = False
"""Whether the CLI runs as its process's command line (not called inside a program, whose
kernels stay as that program runs them)."""


def choose_kernels(work: str) -> str:
    """Choose how the kernels run for the work ahead, before the first one runs
    (:mod:`planner.jit`): small work (a few hundred kernel calls: one IK, a file without a
    fix to search) runs interpreted, sooner than numba loads; large work compiled; medium
    work (a fixture or turntable search) compiled when numba's cache holds the kernels,
    else interpreted (seconds, against a minute of compiling). Only when the CLI is its
    process's command line (:data:`OWN_PROCESS`). Returns the mode that will run."""
    from planner import jit

    if not OWN_PROCESS:
        return jit.mode() or jit.COMPILED
    if work == SMALL:
        return jit.prefer(jit.INTERPRETED)
    if work == MEDIUM:
        return jit.prefer(jit.COMPILED if jit.cache_warm() else jit.INTERPRETED)
    return jit.prefer(jit.COMPILED)


def problem_work(problems) -> str:
    """The kernel work of checking (or planning for) problem files: large with a LeKiwi
    base or a helper arm to place, medium with a fixture or a turntable (or over 40
    targets), small otherwise."""
    from planner.problem import fix_kinds

    kinds = {k for p in problems for k in fix_kinds(p)}
    if kinds & {"base", "handover"}:
        return LARGE
    if kinds or sum(len(p.targets) for p in problems) > 40:
        return MEDIUM
    return SMALL


def run_with_notes(command: str, run: Callable[[], int]) -> int:
    """Run a command, collecting the loader's notes (:class:`ConventionNote`: what it chose
    on the user's behalf) and the units warnings (:class:`UnitsWarning`: values that look
    like radians), and print each once on stderr, ``planner COMMAND: note: ...`` or
    ``planner COMMAND: warning: ...``, when the command ends with status 0 or 1; a failing
    command prints its one-line error alone. Other warnings are issued again as they came, after the command."""
    from planner.model import ConventionNote, UnitsWarning
    from planner.model.robot import FullTurnNote, limits_replaced_recorded

    caught: list[warnings.WarningMessage] = []
    replaced: dict[str, set[str]] = {}
    try:
        with warnings.catch_warnings(record=True) as caught, limits_replaced_recorded() as replaced:
            warnings.simplefilter("always", ConventionNote)
            warnings.simplefilter("always", UnitsWarning)
            code = int(run())
    finally:
        for w in caught:
            if not issubclass(w.category, (ConventionNote, UnitsWarning)):
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno, source=w.source)
    if code in (0, 1):
        # a file's joints taken as a full turn are not noted when limits were given for them
        messages = [
            w.message.without(replaced) if isinstance(w.message, FullTurnNote) else w.message
            for w in caught
        ]
        lines = [
            f"{'warning' if isinstance(m, UnitsWarning) else 'note'}: {m}"
            for m in messages
            if isinstance(m, (ConventionNote, UnitsWarning))
        ]
        for line in dict.fromkeys(lines):
            sys.stderr.write(f"planner {command}: {line}\n")
    return code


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
    import numpy as np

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


DEFAULT_WIDTH = 80
"""Width of human-readable output when it is not a terminal's and COLUMNS is unset."""


def output_width(stream=None) -> int:
    """Columns for human-readable output: COLUMNS when it is set (a whole number from 20
    up), else the terminal's width when ``stream`` (default stdout) is a terminal, else
    :data:`DEFAULT_WIDTH` (piped or redirected output reads the same in any pager, file or
    log)."""
    columns = os.environ.get("COLUMNS", "").strip()
    if columns.isdigit() and int(columns) >= 20:
        return int(columns)
    stream = sys.stdout if stream is None else stream
    try:
        if stream.isatty():
            return max(20, os.get_terminal_size(stream.fileno()).columns)
    except (AttributeError, OSError, ValueError):
        pass
    return DEFAULT_WIDTH


def console(stderr: bool = False):
    """A rich Console for a command's human-readable output, :func:`output_width` wide
    (rich alone would take the width of whichever of stdin, stdout, stderr is a terminal
    when stdout is piped)."""
    from rich.console import Console

    stream = sys.stderr if stderr else sys.stdout
    return Console(file=stream, width=output_width(stream))


def wrap_lines(lines: Sequence[str], width: int | None = None, hang: int = 4) -> str:
    """Lines of prose wrapped at spaces to ``width`` (default :func:`output_width`): a
    number or a word is never split; a continuation line is indented ``hang`` columns more
    than its line's own indent."""
    width = output_width() if width is None else width
    out = []
    for line in lines:
        indent = line[: len(line) - len(line.lstrip(" "))]
        out.extend(
            textwrap.wrap(
                line.strip(" "),
                width=width,
                initial_indent=indent,
                subsequent_indent=indent + " " * hang,
                break_long_words=False,
                break_on_hyphens=False,
            )
            or [""]
        )
    return "\n".join(out)


def shell_lines(command: str, width: int | None = None) -> str:
    """A long shell command split into lines of at most ``width`` columns (where the words
    allow it), each ending in a backslash: it pastes into a shell as the one command."""
    width = output_width() if width is None else width
    words = command.split(" ")
    lines: list[str] = []
    line = ""
    for w in words:
        if line and len(line) + 1 + len(w) + 2 > width:
            lines.append(line + " \\")
            line = "  " + w
        else:
            line = f"{line} {w}" if line else w
    lines.append(line)
    return "\n".join(lines)


def target_point(values: Sequence[float], name: str) -> list[float]:
    """A target point [m] in the robot base frame from the command line: finite, and not
    farther than 5 m from the base (a point in millimetres, most likely; one-line error)."""
    from planner.model import millimetres_hint

    p = finite_vector(values, name)
    far = millimetres_hint(p, math.sqrt(sum(v * v for v in p)), name)
    if far is not None:
        raise InputError(far)
    return p
