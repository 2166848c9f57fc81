"""Property tests of the problem-file loader: random and mutated TOML ends in a valid
problem or a one-line ``ProblemFileError`` that names the file, never another exception.

A problem that validates must also resolve: its robot loads, every target becomes a finite
point and approach in the base frame, and the exact-approach analysis and the weighted IK
(the cheap part of ``planner check``) answer for it with finite numbers.

The TOML kind gets ``FUZZ_EXAMPLES`` (2,000) derandomized cases: half edits of the parsed
shipped problems (validated as tables, as ``tomllib`` returns them), half byte-level edits
of the files and of those tables written back (read from disk with ``load_problem``).
"""

from __future__ import annotations

import functools
import math
import os
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from fuzzing import (
    assert_one_line_error,
    fuzz_settings,
    in_directory,
    mutated_text,
    mutated_tree,
    toml_dumps,
)
from hypothesis import event, given
from hypothesis import strategies as st
from utils import URDF_WITH_FIVE_JOINTS

import planner.problem.load as problem_module
from planner.analytic import planar_arm
from planner.approach import best_approach
from planner.errors import PlannerError, ProblemFileError
from planner.ik import solve_ik
from planner.model import BUILTIN_ROBOTS, load_robot
from planner.problem import load_problem, parse_problem, resolve_targets, robot_for

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
TEXT_SEEDS = [p.read_text() for p in sorted(PROBLEMS.glob("*.toml"))]
USER_ROBOT_SEED = """\
robot = { urdf = "arm.urdf", tool_frame = "tool" }
joint_limits_deg = { pan = [-80, 80] }

[[targets]]
name = "front"
point = [0.2, 0.0, 0.05]
approach = { kind = "axis_free_roll", axis = [1, 0, 0] }
tolerance_deg = 5
tolerance_mm = 3
"""
TEXT_SEEDS.append(USER_ROBOT_SEED)
TREE_SEEDS = [tomllib.loads(t) for t in TEXT_SEEDS]
SOURCE = "fuzz.toml"


@functools.cache
def _builtin(name: str):
    return load_robot(name)


@pytest.fixture
def cached_builtins(monkeypatch):
    """Built-in robots loaded once (robot_for loads the robot anew each time: 10 ms a
    case); a user's file still goes through the real loader."""

    def load(robot, tool_frame=None, **kwargs):
        if (
            isinstance(robot, str)
            and robot in BUILTIN_ROBOTS
            and not tool_frame
            and not any(kwargs.values())
        ):
            return _builtin(robot)
        return load_robot(robot, tool_frame=tool_frame, **kwargs)

    monkeypatch.setattr(problem_module, "load_robot", load)


def _check_valid(problem) -> None:
    """A problem that validated resolves into finite targets the analysis can answer."""
    robot = robot_for(problem)
    targets = resolve_targets(problem, robot)
    assert len(targets) == len(problem.targets) >= 1
    arm = planar_arm(robot)
    for t in targets:
        assert np.all(np.isfinite(t.point)), t
        assert np.all(np.isfinite(t.T_base_frame)), t
        assert 0 < t.tolerance_deg < 180 and 0 < t.tolerance_mm
        aset = t.approach
        ex = best_approach(arm, t.point, aset)
        if ex.reachable:
            assert math.isfinite(ex.error_rad) and 0 <= ex.error_rad <= math.pi + 1e-12
            assert np.all(np.isfinite(ex.q))
            assert ex.lower_bound_rad <= ex.error_rad + 1e-9
        # the weighted IK (what 'planner check' and 'planner ik' report) gives finite,
        # JSON-safe figures for anything that validated
        ik = solve_ik(robot, t.point, aset, exact=ex)
        figures = (ik.position_error_m, ik.approach_error_rad, ik.distance_to_reach_m, ik.cost)
        assert all(math.isfinite(v) for v in figures), (t.point, figures)
        assert np.all(np.isfinite(ik.q)) and robot.within_limits(ik.q)


def _outcome(run) -> None:
    try:
        problem = run()
        _check_valid(problem)
    except ProblemFileError as exc:
        assert_one_line_error(exc)
        assert str(exc).startswith(SOURCE) or SOURCE in str(exc), str(exc)
        event(f"rejected: {exc.key.split('.')[0].split('[')[0] or '(file)'}")
    except PlannerError as exc:  # resolving: an InputError naming what is wrong
        assert_one_line_error(exc)
        event(f"rejected later: {type(exc).__name__}")
    else:
        event("valid")


@pytest.fixture(scope="module")
def base_dir():
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "arm.urdf").write_text(URDF_WITH_FIVE_JOINTS)
        yield Path(tmp)


@fuzz_settings(0.5)
@given(doc=mutated_tree(TREE_SEEDS))
def test_mutated_problem_tables_validate_or_fail_cleanly(doc, base_dir, cached_builtins):
    _outcome(lambda: parse_problem(doc, source=SOURCE, base_dir=base_dir))


@fuzz_settings(0.5)
@given(
    text=st.one_of(
        mutated_text(TEXT_SEEDS),
        mutated_tree(TREE_SEEDS).map(lambda d: toml_dumps(d).encode("utf-8", "surrogatepass")),
    )
)
def test_mutated_problem_files_load_or_fail_cleanly(text, base_dir, cached_builtins):
    path = base_dir / SOURCE
    path.write_bytes(text)
    try:
        with in_directory(base_dir):
            _outcome(lambda: load_problem(SOURCE))
    finally:
        path.unlink()
    assert sorted(os.listdir(base_dir)) == ["arm.urdf"]  # nothing else written


def test_toml_writer_round_trips():
    for doc in TREE_SEEDS:
        assert tomllib.loads(toml_dumps(doc)) == doc
