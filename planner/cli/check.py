"""planner check: works, marginal or impossible, per target of each problem file."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.console import Console
from rich.table import Table

from planner.cli._common import HelpFormatter, add_limits_argument, print_json
from planner.verdict import check_problem

HELP = "verdict per target of problem files: works, marginal or impossible, and why"
EPILOG = """\
examples:
  planner check problems/usb_socket_side_wall.toml
  planner check problems/*.toml
  planner check problems/pick_cube_into_bin.toml --json

Per target: 'works' (within the task's tolerance), 'marginal' (within 10 deg and the
position tolerance, but outside the task's own tolerance) or 'impossible', with the best
approach error with the tool point inside the position tolerance, its position error, the
certified lower bound with the tool point exactly on target, and the reason.

When the file allows a fix (a workpiece placement region, a turntable, a LeKiwi base, a
helper arm that holds the part), the fix is printed next to every marginal or impossible
verdict.

JSON: a list of objects with file, target, verdict, approach_error_deg,
position_error_mm, lower_bound_deg, reason (plus tolerance_deg, tolerance_mm, q_deg,
fix: the fix in words, or null, and status: optimal, or inaccurate when a solver did not
converge and the figures are those of the best configuration found, so the verdict can
only be too pessimistic).

exit status: 0 whatever the verdicts, 2 bad input (a file that does not load: nothing is
checked).
"""

_STYLE = {"works": "green", "marginal": "yellow", "impossible": "red"}


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "check", help=HELP, description=HELP, epilog=EPILOG, formatter_class=HelpFormatter
    )
    p.add_argument("files", nargs="+", metavar="FILE", help="problem files (.toml)")
    p.add_argument("--json", action="store_true", help="print the verdicts as JSON")
    add_limits_argument(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    limits = None
    if args.limits is not None:
        from planner.lerobot import load_limits

        limits = load_limits(args.limits)
    rows = []
    for f in args.files:
        rows.extend(check_problem(f, limits=limits))
    if args.json:
        print_json([r.to_dict() for r in rows])
        return 0
    t = Table(title="planner check")
    for col in (
        "file",
        "target",
        "verdict",
        "approach error (deg)",
        "position error (mm)",
        "bound (deg)",
        "reason",
    ):
        t.add_column(
            col,
            justify="right" if "(" in col else "left",
            overflow="fold",
            no_wrap=col in ("file", "target", "verdict"),
        )
    for r in rows:
        d = r.to_dict()
        lb = "-" if d["lower_bound_deg"] is None else f"{d['lower_bound_deg']:.1f}"
        style = _STYLE[d["verdict"]]
        t.add_row(
            Path(d["file"]).name,
            d["target"],
            f"[{style}]{d['verdict']}[/{style}]",
            f"{d['approach_error_deg']:.1f}",
            f"{d['position_error_mm']:.1f}",
            lb,
            d["reason"],
        )
    console = Console()
    console.print(t)
    shown = set()
    for r in rows:
        if r.fix and (r.file, r.fix) not in shown:
            shown.add((r.file, r.fix))
            console.print(f"fix for {Path(r.file).name}: {r.fix}")
    for r in rows:
        if r.verdict.status == "inaccurate":
            console.print(
                f"{Path(r.file).name} {r.target}: the solver did not converge; the figures "
                "are the best configuration found (an upper bound on the error)"
            )
    return 0
