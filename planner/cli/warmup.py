"""planner warm-up: compile the numerical kernels now, with progress on stderr."""

from __future__ import annotations

import argparse
import sys

from planner.cli._common import HelpFormatter, print_json
from planner.cli.commands import command_help

HELP = command_help("warm-up")
EPILOG = """\
examples:
  planner warm-up
  planner warm-up --json

The planner's inner loops are compiled (numba) the first time they run and kept in
numba's cache (__pycache__ beside the installed package, or NUMBA_CACHE_DIR); every
later run loads from there only what its command needs. Without a warm-up, the first
command after an install that needs them compiles them and says so on stderr. Short
jobs (one ik, a check without a fix to search, a trajectory) do not: they run the same
kernels in the Python interpreter, sooner than numba loads (so do fixture and
turntable searches until the cache is warm). PLANNER_KERNELS=compiled or interpreted
sets the mode for every command. Run it again after upgrading numba or the planner: it
then compiles again; otherwise it loads the cached kernels and ends in a few seconds.

JSON keys (--json): kernels (how many there are), compiled (how many this run compiled;
0: all came from the cache), time_ms.

exit status: 0 done, 2 bad input (an option it does not take).
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "warm-up", help=HELP, description=HELP, epilog=EPILOG, formatter_class=HelpFormatter
    )
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from planner.warmup import warm_up

    done = warm_up(sys.stderr)
    if args.json:
        print_json(
            {
                "kernels": done["kernels"],
                "compiled": done["compiled"],
                "time_ms": round(1000 * float(done["seconds"]), 1),
            }
        )
    else:
        n, c = done["kernels"], done["compiled"]
        what = f"compiled {c} of {n}" if c else f"all {n} loaded from the cache"
        print(f"kernels ready: {what}, in {float(done['seconds']):.1f} s")
    return 0
