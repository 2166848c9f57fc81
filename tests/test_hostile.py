"""Hostile input files of every class (``tests/hostile_inputs.py``): each ``planner``
command over them ends with the exact exit status, one line on stderr (none when it must
succeed), and within a memory bound.

The table runs in one child process (``planner.cli.main`` for each case in turn, so that
imports and compiled kernels are paid once), which reports each case's exit status, its
stderr and the process's peak resident memory after it (``resource.getrusage``); no case
may push the peak beyond :data:`MEMORY_BOUND_MB` (a total_episodes of 1e13 once asked for
72.8 TiB, 3,000 keep-outs for 822 GiB). Times are measured by ``benchmarks/hostile.py``,
not asserted here.
"""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import asdict
from pathlib import Path

import pytest
from conftest import REFERENCE
from hostile_inputs import hostile_cases

ROOT = Path(__file__).resolve().parents[1]
MEMORY_BOUND_MB = 1500  # [MB] peak RSS of the child after any case (a normal run: ~400)

RUNNER = r"""
import contextlib, io, json, os, resource, sys, time, traceback
from planner.cli import main
cases = json.load(open(sys.argv[1]))
out = []
for case in cases:
    os.chdir(case["folder"])
    err, std = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(std):
            try:
                rc = main(case["argv"])
            except SystemExit as exc:
                rc = exc.code
    except BaseException as exc:  # a traceback: what must never happen
        rc = "exception"
        err.write("".join(traceback.format_exception(exc)))
    out.append({
        "rc": rc,
        "stderr": err.getvalue(),
        "seconds": time.perf_counter() - t0,
        "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    })
json.dump(out, open(sys.argv[2], "w"))
"""


def run_cases(cases, folder: Path) -> list[dict]:
    """Run ``cases`` in a child process; their outcomes in order."""
    spec = folder / "cases.json"
    result = folder / "outcomes.json"
    spec.write_text(json.dumps([{**asdict(c), "folder": str(folder)} for c in cases]))
    proc = subprocess.run(
        [sys.executable, "-c", RUNNER, str(spec), str(result)],
        cwd=folder,
        capture_output=True,
        text=True,
        timeout=1800,
        env={**__import__("os").environ, "PYTHONPATH": str(ROOT)},
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(result.read_text())


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    pytest.importorskip("pyarrow")
    from readme_data import write_mug_side_demo

    folder = tmp_path_factory.mktemp("hostile")
    demo, task = write_mug_side_demo(folder / "demo")
    cases = hostile_cases(folder, demo, task, REFERENCE)
    return cases, run_cases(cases, folder)


def test_every_class_is_covered(table):
    cases, _ = table
    counts = {}
    for c in cases:
        counts[c.klass] = counts.get(c.klass, 0) + 1
    assert set(counts) == {"size", "non-finite", "paths", "nesting", "dataset", "small"}
    assert min(counts.values()) >= 5, counts


def test_hostile_files_give_one_line_and_the_exact_status(table):
    cases, outcomes = table
    bad = []
    for c, o in zip(cases, outcomes, strict=True):
        lines = [line for line in o["stderr"].splitlines() if line.strip()]
        want_lines = 0 if c.status == 0 else 1
        ok = o["rc"] == c.status and len(lines) == want_lines
        if c.phrase:
            ok = ok and bool(lines) and c.phrase in lines[0]
        if c.status == 2 and lines:
            ok = ok and lines[0].startswith(f"planner {c.argv[0]}: error: ")
        if not ok:
            bad.append(
                f"{c.klass}/{c.name}: rc {o['rc']} (want {c.status}), stderr {o['stderr'][-600:]!r}"
            )
    assert not bad, "\n".join(bad)


def test_hostile_files_stay_within_the_memory_bound(table):
    cases, outcomes = table
    over = [
        f"{c.klass}/{c.name}: {o['maxrss_mb']:.0f} MB"
        for c, o in zip(cases, outcomes, strict=True)
        if o["maxrss_mb"] > MEMORY_BOUND_MB
    ]
    assert not over, over
