"""The ``planner`` command."""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
from collections.abc import Iterable, Sequence

from planner._startup import Terminated, deferred_interrupt, exit_status, stop_signals
from planner.cli import _common
from planner.cli._common import ArgumentParser, HelpFormatter, run_with_notes
from planner.cli.commands import COMMANDS, module_of
from planner.errors import OutputExistsError, PlannerError

__all__ = ["main", "build_parser"]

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


def build_parser(commands: Iterable[str] | None = None) -> ArgumentParser:
    """The ``planner`` argument parser: every command in full, or only ``commands`` (and
    the others of their modules) in full and the rest by name and help alone, which is
    what ``planner --help`` lists; parsing then imports nothing another command needs."""
    parser = ArgumentParser(
        prog="planner", description=_DESCRIPTION, epilog=_EPILOG, formatter_class=HelpFormatter
    )
    parser.add_argument("--version", action=_Version)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=ArgumentParser)
    sub.required = True
    chosen = None if commands is None else {module_of(c) for c in commands}
    added: set[str] = set()
    for c in COMMANDS:
        if chosen is None or c.module in chosen:
            if c.module not in added:
                importlib.import_module(f"planner.cli.{c.module}").add_parser(sub)
                added.add(c.module)
        else:
            sub.add_parser(c.name, help=c.help, description=c.help, add_help=False)
    return parser


class _Version(argparse.Action):
    """--version: the installed package's version on stdout, exit status 0 (the metadata
    is read only when asked for)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, **kwargs) -> None:
        kwargs.setdefault("help", "show the version and exit")
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        from planner import __version__

        sys.stdout.write(f"planner (fiveaxis-planner) {__version__}\n")
        parser.exit(0)


def _command_in(argv: Sequence[str]) -> str | None:
    """The command named in ``argv``: its first word that is not an option (the top-level
    parser's options take no value)."""
    return next((a for a in argv if not a.startswith("-")), None)


def _subparser(parser: argparse.ArgumentParser, name: str) -> argparse.ArgumentParser:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices[name]


def main(argv: Sequence[str] | None = None) -> int:
    """The ``planner`` command. Run as the process's own command line (``argv`` None),
    it also chooses how the kernels run for the work ahead (:func:`choose_kernels`);
    called with arguments inside a program, it leaves that to the program."""
    if argv is None:
        _common.OWN_PROCESS = True
        # The planner draws with matplotlib, never with MuJoCo's OpenGL. Left to its
        # default, importing mujoco loads GLFW, which starts a Python subprocess to read
        # the library's version: about half a second of every command that loads a robot.
        os.environ.setdefault("MUJOCO_GL", "disable")
    argv = list(sys.argv[1:] if argv is None else argv)
    if sys.stderr is None:  # started with 2>&-
        sys.stderr = _null_stream(2)
    if sys.stdout is None:  # started with stdout closed (planner ... >&-): nowhere to answer
        if sys.stderr is not None:
            command = _command_in(argv)
            sys.stderr.write(
                f"planner{' ' + command if command else ''}: error: standard output is "
                "closed; run planner with it open (redirect it to /dev/null to discard it)\n"
            )
        return 2
    try:
        rc = _main(argv)
        sys.stdout.flush()  # here, not at exit, where a closed pipe is reported on stderr
    except BrokenPipeError:
        if not _stdout_gone():
            raise
        return _quiet_after_broken_pipe()
    except SystemExit as exc:
        # rich's Console ends the run with SystemExit(1) on a closed pipe, having pointed
        # stdout at the null device itself
        if isinstance(exc.__context__, BrokenPipeError):
            return _quiet_after_broken_pipe()
        raise
    return rc


def _null_stream(fd: int):
    """A text stream on the null device in the place of standard stream ``fd``, which the
    process was started without: so that a file the planner opens does not take that
    number (a library's message to stderr would land in it), and an error message written
    to it is dropped instead of raising (the exit status still tells)."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    if devnull != fd:
        os.dup2(devnull, fd)
        os.close(devnull)
    return open(fd, "w", encoding="utf-8", errors="backslashreplace", closefd=False)


def _stdout_gone() -> bool:
    """Whether stdout is a pipe whose reader has gone (poll reports an error on it), so
    that a broken pipe elsewhere (a socket, a child's pipe) stays an error."""
    import select

    if not hasattr(select, "poll"):  # no poll (Windows): take it to be stdout
        return True
    try:
        poll = select.poll()
        poll.register(sys.stdout.fileno(), select.POLLOUT)
        return any(events & select.POLLERR for _, events in poll.poll(0))
    except (OSError, ValueError):  # stdout closed or replaced by an object without a file
        return False


def _quiet_after_broken_pipe() -> int:
    """The reader of stdout went away (``planner check ... | head -1``): what it read is
    all that was wanted, so the run ends quietly with status 0. stdout is pointed at the
    null device, so that the interpreter's flush at exit finds nothing to complain of."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)
    return 0


def _main(argv: list[str]) -> int:
    command = _command_in(argv)
    # the command's module imports its libraries: a Ctrl-C meanwhile waits for them (MuJoCo's
    # bindings turn it into "ImportError: initialization failed" otherwise)
    with deferred_interrupt():
        parser = build_parser([] if command is None else [command])
    args, extra = parser.parse_known_args(argv)
    if extra:  # reported by the subcommand, which names its own --help
        _subparser(parser, args.command).error(f"unrecognized arguments: {' '.join(extra)}")
    from planner.io.files import replacing
    from planner.warmup import report_compiles

    with stop_signals() as stop, replacing(bool(getattr(args, "force", False))):
        with report_compiles(sys.stderr):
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
        if isinstance(exc, BrokenPipeError) and _stdout_gone():
            raise  # the reader of stdout went away: main ends the run quietly
        if stop.stop() is not None:  # the error is what a library made of the stop
            return _stopped(args, stop.stop())
        if isinstance(exc, OutputExistsError):  # the library does not name the flag
            sys.stderr.write(
                f"planner {args.command}: error: {exc.what} {exc.path!r} exists; "
                "pass --force to replace it\n"
            )
            return 2
        if isinstance(exc, PlannerError):
            sys.stderr.write(f"planner {args.command}: error: {_shorten_words(str(exc))}\n")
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


_LONGEST_WORD = 200  # characters of one word of an error message shown whole


def _shorten_words(text: str) -> str:
    """``text`` with every word (a run without spaces) longer than 200 characters cut to
    its first 120 and last 40 characters around "...": an argument of 100,000 characters
    echoed in an error would make a line of hundreds of kilobytes."""
    if len(text) <= _LONGEST_WORD:
        return text
    return re.sub(
        rf"\S{{{_LONGEST_WORD + 1},}}", lambda m: f"{m.group()[:120]}...{m.group()[-40:]}", text
    )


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
