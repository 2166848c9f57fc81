"""The ``planner`` command."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from planner._startup import Terminated, exit_status, stop_signals
from planner.cli import base as base_cmd
from planner.cli import check, describe, diagnose, handover, ik, place, trajectory, viz
from planner.cli import map as map_cmd
from planner.cli._common import ArgumentParser, HelpFormatter, run_with_notes
from planner.errors import OutputExistsError, PlannerError
from planner.io.files import replacing

__all__ = ["main", "build_parser"]

_SUBCOMMANDS = [describe, ik, map_cmd, check, place, base_cmd, handover, trajectory, viz, diagnose]

_DESCRIPTION = """\
Motion and fixture planner for five-joint hobby arms (SO-100, SO-101, Koch v1.1, LeKiwi).

These arms cannot choose the azimuth of their approach: everything past shoulder_pan moves
in one vertical plane. The planner tells you, per task, what the arm can do and how to
change the setup so that the task becomes possible.
"""

_EPILOG = """\
exit status: 0 done, 2 bad input (one line on stderr saying what is wrong), 130 stopped
with Ctrl-C, 143 by SIGTERM, 129 by SIGHUP (no partial or temporary file is left); 1 only
where a command says so (planner trajectory: planned, but the replay finds a failure). An
answer of "impossible" is a result, not an error: exit 0.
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
    with stop_signals() as stop, replacing(bool(getattr(args, "force", False))):
        rc = _run(args, stop)
    asked = stop.stop()
    if asked is not None and rc != exit_status(asked):
        # a stop that a library swallowed (or Python, inside a finaliser): the run was
        # asked to stop, so it did not finish as asked
        rc = _stopped(args, asked)
    return rc


def _stopped(args: argparse.Namespace, exc: BaseException) -> int:
    what = "interrupted" if not isinstance(exc, Terminated) else f"terminated ({exc})"
    sys.stderr.write(f"planner {args.command}: {what}\n")
    sys.stderr.flush()
    return exit_status(exc)


def _run(args: argparse.Namespace, stop: stop_signals) -> int:
    try:
        return int(run_with_notes(args.command, lambda: args.run(args)))
    except (PlannerError, OSError) as exc:
        if stop.stop() is not None:  # the error is what a library made of the stop
            return _stopped(args, stop.stop())
        if isinstance(exc, OutputExistsError):  # the library does not name the flag
            sys.stderr.write(
                f"planner {args.command}: error: {exc.what} {exc.path!r} exists; "
                "pass --force to replace it\n"
            )
            return 2
        if isinstance(exc, PlannerError):
            sys.stderr.write(f"planner {args.command}: error: {exc}\n")
            return 2
        # a file or socket the system refused: permissions, disk full
        what = exc.strerror or type(exc).__name__
        name = f": {str(exc.filename)[:200]}" if exc.filename else ""
        sys.stderr.write(f"planner {args.command}: error: {what}{name}\n")
        return 2
    except (KeyboardInterrupt, Terminated) as exc:
        return _stopped(args, stop.stop() or exc)
    except Exception as exc:
        # Ctrl-C inside a compiled (numba) kernel surfaces as SystemError "returned a
        # result with an exception set", while a C extension initialises as ImportError
        # "initialization failed", inside IPOPT as CasADi's RuntimeError: a stop signal
        # received, or a KeyboardInterrupt at the bottom of the chain, says it was a stop
        cause = stop.stop() or _stop_cause(exc)
        if cause is None:
            raise
        return _stopped(args, cause)


def _stop_cause(exc: BaseException) -> BaseException | None:
    seen: set[int] = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        if isinstance(e, (KeyboardInterrupt, Terminated)):
            return e
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return None


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
