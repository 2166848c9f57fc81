"""planner check: works, marginal or impossible, per target of each problem file."""

from __future__ import annotations

import argparse
from pathlib import Path

from rich import box
from rich.markup import escape
from rich.table import Table

from planner.cli._common import (
    HelpFormatter,
    add_limits_argument,
    choose_kernels,
    console,
    note_replaced_limits,
    path,
    print_json,
    problem_work,
    wrap_lines,
)
from planner.cli.commands import command_help
from planner.errors import InputError
from planner.problem import load_problem, robot_for
from planner.verdict import check_problem

HELP = command_help("check")
EPILOG = """\
examples:
  planner check problems/usb_socket_side_wall.toml
  planner check problems/*.toml
  planner check problems/pick_cube_into_bin.toml --json

Per target: 'works' (within the task's tolerance), 'marginal' (within 10 deg and the
position tolerance, but outside the task's own tolerance) or 'impossible', with the best
approach error with the tool point inside the position tolerance (for a target that works
with the tool point exactly on it, that exact answer's), its position error, the certified
lower bound with the tool point exactly on target, and the reason (a point inside the
table or an obstacle, but for the parts of the target's own workpiece, is impossible
whatever the arm). Where the target requires a jaw line (approach with jaw), the roll is
not free: the jaw error (the angle from the jaw line to the required one) is given too,
the verdict is on the larger of the two errors, and the figures are those of the
configuration that makes it least.

The text is a table when the width allows it (the terminal's, or COLUMNS; 80 when
piped), else one block per target.

When the file allows a fix (a workpiece placement region, a turntable, a LeKiwi base, a
helper arm that holds the part), the fix is printed next to every marginal or impossible
verdict. A LeKiwi base fix says how often it works: the share of the base's landings
(odometry_std, grown with the drive) from which the arm, re-solving its IK, meets every
tolerance; below 95 % the fix's status is not_robust, and its text says that too many
landings miss, with the rate and suggestions.

JSON (one object; schema in docs/json/check.schema.json): results, a list with one object
per target: file, target, verdict, approach_error_deg, jaw_error_deg (null where the
roll is free), position_error_mm,
lower_bound_deg, reason, tolerance_deg, tolerance_mm, q_deg (by joint name), status
(optimal, or inaccurate when a solver did not converge and the figures are those of the
best configuration found, so the verdict can only be too pessimistic) and fix (null, or
the fix as data: kind, status, feasible, text (the fix in words), workpiece, pose (x_m,
y_m, yaw_deg), angle_deg, rotation_deg (turntable), residuals (approach_error_deg,
position_error_mm, all_within_tolerance)) and fix_landing (null, or for a LeKiwi base
fix with odometry_std the landings' figures: success_rate, open_loop_success_rate,
limiting, suggestions, ...).

exit status: 0 whatever the verdicts, 2 bad input (a file that does not load: nothing is
checked).
"""

_STYLE = {"works": "green", "marginal": "yellow", "impossible": "red"}

_COLUMNS = (
    "file",
    "target",
    "verdict",
    "approach\nerror\n(deg)",
    "jaw\nerror\n(deg)",
    "position\nerror\n(mm)",
    "exact\nbound\n(deg)",
    "reason",
)
_REASON_MIN = 14
"""The full table is printed when every column but the reason fits whole and the reason
keeps at least this many columns; below that, one block per target."""


def _labels(rows) -> dict[str, str]:
    """How each file is named in the text: its stem, or the path as given where two files
    share a stem (a/task.toml and b/task.toml would read alike)."""
    files = list(dict.fromkeys(r.file for r in rows))
    stems = [Path(f).stem for f in files]
    return {f: (s if stems.count(s) == 1 else str(f)) for f, s in zip(files, stems, strict=True)}


def _cells(r, label: str) -> list[str]:
    d = r.to_dict()
    lb = "-" if d["lower_bound_deg"] is None else f"{d['lower_bound_deg']:.1f}"
    return [
        label,
        d["target"],
        d["verdict"],
        f"{d['approach_error_deg']:.1f}",
        "-" if d["jaw_error_deg"] is None else f"{d['jaw_error_deg']:.1f}",
        f"{d['position_error_mm']:.1f}",
        lb,
        d["reason"],
    ]


_JAW = 4  # the jaw column's place in _COLUMNS and in a row's cells


def _columns(cells: list[list[str]]) -> tuple[list[str], list[list[str]]]:
    """The table's columns and cells: the jaw column only where a target requires a jaw
    line (elsewhere every cell of it would be '-')."""
    if any(c[_JAW] != "-" for c in cells):
        return list(_COLUMNS), cells
    keep = [i for i in range(len(_COLUMNS)) if i != _JAW]
    return [_COLUMNS[i] for i in keep], [[c[i] for i in keep] for c in cells]


def _table_fits(cells: list[list[str]], width: int) -> bool:
    """Whether the full table fits ``width`` columns: every column but the reason as wide as
    its widest cell (numbers and names are never wrapped) or its header."""
    columns, cells = _columns(cells)
    need = _REASON_MIN + 3 * (len(columns) - 1)  # columns apart by a space and padding
    for i, head in enumerate(columns[:-1]):
        lines = max(len(w) for w in head.split("\n"))
        need += max([lines, *(len(c[i]) for c in cells)])
    return need <= width


def _table(cells: list[list[str]]) -> Table:
    t = Table(title="planner check", box=box.SIMPLE_HEAD, show_edge=False, pad_edge=False)
    columns, cells = _columns(cells)
    for col in columns:
        number = "(" in col
        t.add_column(
            col,
            justify="right" if number else "left",
            no_wrap=col != "reason",  # the reason wraps at spaces in what is left
            min_width=_REASON_MIN if col == "reason" else None,
        )
    for c in cells:
        style = _STYLE[c[2]]
        row = [escape(v) for v in c]
        row[2] = f"[{style}]{row[2]}[/{style}]"
        t.add_row(*row)
    return t


def _stacked(out, cells: list[list[str]], width: int) -> None:
    """One block per target: its name and verdict, the figures, the reason."""
    out.print("[bold]planner check[/bold]")
    for file, target, verdict, err, jaw, pos, lb, reason in cells:
        style = _STYLE[verdict]
        out.print(f"{escape(file)}, {escape(target)}: [{style}]{verdict}[/{style}]")
        out.print(
            wrap_lines(
                [
                    f"  approach error {err} deg, "
                    + (f"jaw error {jaw} deg, " if jaw != "-" else "")
                    + f"position error {pos} mm, "
                    + (
                        f"exact-position lower bound {lb} deg"
                        if lb != "-"
                        else "no exact-position bound"
                    ),
                    f"  {reason}",
                ],
                width,
            ),
            markup=False,
            highlight=False,
        )


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "check", help=HELP, description=HELP, epilog=EPILOG, formatter_class=HelpFormatter
    )
    p.add_argument(
        "files",
        nargs="+",
        type=path,
        metavar="FILE",
        help=f"problem files (.toml), at most {MAX_FILES}",
    )
    p.add_argument("--json", action="store_true", help="print the verdicts as JSON")
    add_limits_argument(p)
    p.set_defaults(run=run)


MAX_FILES = 100
"""Most problem files of one run: each is read whole (up to 1 MB) before the verdicts."""


def run(args: argparse.Namespace) -> int:
    if len(args.files) > MAX_FILES:
        raise InputError(
            f"{len(args.files):,} problem files; one run checks at most {MAX_FILES} (run it "
            f"in batches, e.g. with xargs -n {MAX_FILES})"
        )
    limits = None
    if args.limits is not None:
        from planner.lerobot import load_limits

        limits = load_limits(args.limits)
    problems = [load_problem(f) for f in args.files]
    choose_kernels(problem_work(problems))
    rows = []
    for problem in problems:
        if limits is not None and problem.joint_limits_deg:
            note_replaced_limits(problem, limits, robot_for(problem), args.limits)
        rows.extend(check_problem(problem, limits=limits))
    if args.json:
        print_json({"results": [r.to_dict() for r in rows]})
        return 0
    out = console()
    width = out.width
    labels = _labels(rows)
    cells = [_cells(r, labels[r.file]) for r in rows]
    if _table_fits(cells, width):
        out.print(_table(cells))
    else:
        _stacked(out, cells, width)
    shown = set()
    lines = []
    for r in rows:
        if r.fix and (r.file, r.fix) not in shown:
            shown.add((r.file, r.fix))
            name = Path(r.file).name if labels[r.file] == Path(r.file).stem else r.file
            lines.append(f"fix for {name}: {r.fix}")
    for r in rows:
        if r.verdict.status == "inaccurate":
            lines.append(
                f"{Path(r.file).name} {r.target}: the solver did not converge; the figures "
                "are the best configuration found (an upper bound on the error)"
            )
    if lines:
        out.print(wrap_lines(lines, width), markup=False, highlight=False)
    return 0
