"""The ``planner`` command."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from planner.cli import base as base_cmd
from planner.cli import check, describe, diagnose, ik, place, trajectory, viz
from planner.cli import map as map_cmd
from planner.cli._common import ArgumentParser, HelpFormatter, run_with_notes
from planner.errors import PlannerError

__all__ = ["main", "build_parser"]

_SUBCOMMANDS = [describe, ik, map_cmd, check, place, base_cmd, trajectory, viz, diagnose]

_DESCRIPTION = """\
Motion and fixture planner for five-joint hobby arms (SO-100, SO-101, Koch v1.1, LeKiwi).

These arms cannot choose the azimuth of their approach: everything past shoulder_pan moves
in one vertical plane. The planner tells you, per task, what the arm can do and how to
change the setup so that the task becomes possible.
"""

_EPILOG = """\
exit status: 0 done, 2 bad input (one line on stderr saying what is wrong), 130 stopped
with Ctrl-C; 1 only where a command says so (planner trajectory: planned, but the replay
finds a failure). An answer of "impossible" is a result, not an error: exit 0.
run 'planner COMMAND --help' for each command's options, JSON keys and worked examples.
"""


def build_parser() -> ArgumentParser:
    parser = ArgumentParser(
        prog="planner", description=_DESCRIPTION, epilog=_EPILOG, formatter_class=HelpFormatter
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=ArgumentParser)
    sub.required = True
    for module in _SUBCOMMANDS:
        module.add_parser(sub)
    return parser


def _subparser(parser: argparse.ArgumentParser, name: str) -> argparse.ArgumentParser:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices[name]


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:  # reported by the subcommand, which names its own --help
        _subparser(parser, args.command).error(f"unrecognized arguments: {' '.join(extra)}")
    try:
        return run_with_notes(args.command, lambda: args.run(args))
    except PlannerError as exc:
        sys.stderr.write(f"planner {args.command}: error: {exc}\n")
        return 2
    except OSError as exc:  # a file or socket the system refused: permissions, disk full
        what = exc.strerror or type(exc).__name__
        name = f": {str(exc.filename)[:200]}" if exc.filename else ""
        sys.stderr.write(f"planner {args.command}: error: {what}{name}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"planner {args.command}: interrupted\n")
        return 130
    except (SystemError, ImportError) as exc:
        # Ctrl-C inside a compiled (numba) kernel surfaces as "returned a result with an
        # exception set", and while a C extension initialises (a lazy import) as
        # "initialization failed": the KeyboardInterrupt at the bottom of the chain
        if not _caused_by_interrupt(exc):
            raise
        sys.stderr.write(f"planner {args.command}: interrupted\n")
        return 130


def _caused_by_interrupt(exc: BaseException) -> bool:
    seen: set[int] = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return True
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return False


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
