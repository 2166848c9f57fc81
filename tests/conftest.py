"""Shared fixtures: built-in robots are loaded once per session."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from planner import load_robot

# Signals the tests deliver (Ctrl-C, SIGTERM, SIGHUP), to this process and to the commands
# they start: under nohup, or in a job started in the background without job control, they
# arrive ignored, the planner rightly leaves them so, and the tests could not deliver them.
# Set here they reach every command as they do from a terminal (an exec resets a handled
# signal to its default, and Python then installs its own Ctrl-C handler).
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
for _signum in (signal.SIGTERM, signal.SIGHUP):
    if signal.getsignal(_signum) is signal.SIG_IGN:
        signal.signal(_signum, signal.SIG_DFL)


def pytest_configure(config):
    """Compile the numerical kernels once, before any test (in the controlling process,
    before the xdist workers start), as the README's first command does with planner
    warm-up: a command's first run after an install reports its compiles on stderr,
    which the tests of one-line errors and quiet output would otherwise see."""
    if hasattr(config, "workerinput"):  # an xdist worker: the controller did it
        return
    from planner.warmup import warm_up

    warm_up()


def _find_reference() -> Path:
    """The public reference descriptions: $PLANNER_REFERENCE, or ../shared/reference beside
    the checkout (they are test data only, never shipped or copied into the project)."""
    if os.environ.get("PLANNER_REFERENCE"):
        return Path(os.environ["PLANNER_REFERENCE"])
    here = Path(__file__).resolve()
    for parent in here.parents:
        candidate = parent / "shared" / "reference"
        if candidate.is_dir():
            return candidate
    workplace = Path("/work/shared/reference")  # where this project's machines keep it
    if workplace.is_dir():
        return workplace
    return here.parents[2] / "shared" / "reference"


REFERENCE = _find_reference()


@pytest.fixture(scope="session")
def so101():
    return load_robot("so101")


@pytest.fixture(scope="session")
def so100():
    return load_robot("so100")


@pytest.fixture(scope="session")
def koch():
    return load_robot("koch")


@pytest.fixture(scope="session")
def lekiwi():
    return load_robot("lekiwi")


@pytest.fixture(scope="session")
def reference_dir() -> Path:
    if not REFERENCE.is_dir():
        pytest.skip(f"reference descriptions not found at {REFERENCE}")
    return REFERENCE


def pytest_terminal_summary(terminalreporter):
    """List the files tests kept for CI (``record_property("artifact", path)``), so that
    their paths are in the log even when output is captured or runs on xdist workers."""
    paths = [
        value
        for reports in terminalreporter.stats.values()
        for report in reports
        if getattr(report, "when", None) == "call"
        for key, value in getattr(report, "user_properties", ())
        if key == "artifact"
    ]
    if paths:
        terminalreporter.write_sep("-", "artifacts")
        for path in paths:
            terminalreporter.write_line(f"artifact: {path}")
