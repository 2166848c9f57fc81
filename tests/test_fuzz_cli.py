"""Property tests of every subcommand's argument handling: random and mutated command lines
end in a one-line error with exit status 2, in help (exit 0), in a result, or reach the
solver with arguments that passed validation; never in another exception.

The command lines start from the worked examples in each subcommand's ``--help`` and are
edited: a value replaced by a hostile number, name or path (missing, a folder, a device, a
malformed file, an existing output), an option of this or another subcommand added with
random values, a token dropped or repeated. The expensive part of each command (the
geometry analysis, the map, the verdicts, the placement, the trajectory, the web server,
the diagnosis) is replaced by a stub that records that the arguments got there: this tests
argument handling, not the solvers (their own tests do that), so thousands of cases fit in
CI. ``ik`` and ``sweep`` run for real: they cost milliseconds.

The CLI kind gets ``FUZZ_EXAMPLES`` (2,000) derandomized cases, spread over the
subcommands.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import io
import shlex
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from fuzzing import (
    FUZZ_EXAMPLES,
    fuzz_settings,
    hostile_numbers_text,
    hostile_strings,
    in_directory,
    mutated_text,
)
from hypothesis import event, given
from hypothesis import strategies as st
from utils import URDF_WITH_FIVE_JOINTS

import planner.problem.load as problem_module
from planner.cli import build_parser, main
from planner.model import BUILTIN_ROBOTS, load_robot

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = sorted((ROOT / "problems").glob("*.toml"))


class Reached(Exception):
    """Raised by a stub: the command got past its argument checks to the real work."""


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


SUBPARSERS = _subparsers()
COMMANDS = sorted(SUBPARSERS)


def _examples(name: str) -> list[list[str]]:
    """The worked examples in a subcommand's epilog, as argument lists."""
    out = []
    lines, pending = [], ""
    for line in (SUBPARSERS[name].epilog or "").splitlines():  # join "\\" continuations
        if line.rstrip().endswith("\\"):
            pending += line.strip()[:-1] + " "
            continue
        lines.append(pending + line.strip())
        pending = ""
    for line in lines:
        if not line.startswith(f"planner {name}"):
            continue
        line = line.split("#")[0].split("  (")[0]
        out.append(shlex.split(line)[1:])
    return out or [[name]]


EXAMPLES = {name: _examples(name) for name in COMMANDS}


def _options(name: str) -> list[argparse.Action]:
    return [a for a in SUBPARSERS[name]._actions if a.option_strings and a.dest != "help"]


ALL_OPTIONS = sorted({s for n in COMMANDS for a in _options(n) for s in a.option_strings})


# ------------------------------------------------------------------------ files


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """Paths a command line may name: good and bad problem files, robot files, limits,
    calibrations, a small dataset, folders, devices and existing outputs."""
    d = tmp_path_factory.mktemp("cli_files")
    (d / "arm.urdf").write_text(URDF_WITH_FIVE_JOINTS)
    (d / "broken.urdf").write_text("<robot name='x'><link name='a'></robot>")
    (d / "empty.toml").write_text("")
    (d / "garbage.toml").write_bytes(bytes(range(256)))
    (d / "not_toml.toml").write_text("robot = \n[[targets]\n")
    (d / "limits.toml").write_text("[joints]\nwrist_flex = [-80, 70]\n")
    (d / "bad_limits.toml").write_text("[joints]\nwrist_flex = [80, -70]\nnope = 1\n")
    (d / "calibration.json").write_text('{"shoulder_pan": {"id": 1}}')
    (d / "a_folder").mkdir()
    (d / "exists.png").write_bytes(b"old")
    (d / "exists.npz").write_bytes(b"old")
    (d / "exists.csv").write_text("old\n")
    (d / "user_robot.toml").write_text(
        'robot = { urdf = "arm.urdf", tool_frame = "tool" }\n[[targets]]\nname = "t"\n'
        'point = [0.2, 0, 0.05]\napproach = { kind = "vertical_any_yaw" }\n'
        "tolerance_deg = 5\ntolerance_mm = 3\n"
    )
    dataset = d / "dataset"
    try:
        from lerobot_data import EpisodeData, write_dataset

        robot = load_robot("so101")
        q = robot.random_configurations(30, seed=0)
        write_dataset(dataset, robot, [EpisodeData(q, np.linspace(80, 10, 30))])
    except ImportError:  # pyarrow missing: the path is just a missing folder then
        pass
    paths = [str(p) for p in PROBLEMS] + [
        str(d / n)
        for n in (
            "arm.urdf",
            "broken.urdf",
            "empty.toml",
            "garbage.toml",
            "not_toml.toml",
            "limits.toml",
            "bad_limits.toml",
            "calibration.json",
            "a_folder",
            "exists.png",
            "exists.npz",
            "exists.csv",
            "user_robot.toml",
            "dataset",
            "missing.toml",
            "missing.urdf",
            "missing_folder/out.png",
            "new.png",
            "new.npz",
            "new.csv",
            "new.json",
            "new.txt",
        )
    ]
    return d, paths + ["/dev/null", "/dev/zero", "/", "x" * 5000 + ".toml"]


# ------------------------------------------------------------------------ stubs


def _reach(*args, **kwargs):
    raise Reached


@functools.cache
def _builtin(name: str):
    return load_robot(name)


@pytest.fixture
def stubbed(monkeypatch):
    """The expensive work of each command replaced by :func:`_reach`; built-in robots
    loaded once (a user's file still goes through the real loader)."""
    import planner.cli.describe
    import planner.cli.diagnose
    import planner.cli.trajectory
    import planner.maps.arm_plane
    import planner.maps.desk
    import planner.model
    import planner.placement
    import planner.verdict.check
    import planner.viz
    import planner.viz.ports
    import planner.viz.server

    for module, name in [
        (planner.cli.describe, "analyse_geometry"),
        (planner.maps.arm_plane, "solve_cells"),
        (planner.maps.desk, "solve_cells"),
        (planner.verdict.check, "best_approaches"),
        (planner.placement, "build_fixture_model"),
        (planner.placement, "choose_turntable_angle"),
        (planner.placement, "build_base_model"),
        (planner.cli.trajectory, "build_scene"),
        (planner.cli.diagnose, "diagnose_dataset"),
        (planner.viz.server, "VizApp"),
        (planner.viz, "VizApp"),  # the command takes it from the package
    ]:
        monkeypatch.setattr(module, name, _reach)
    monkeypatch.setattr(planner.viz.ports, "_can_bind", lambda host, port: True)

    def load(robot, tool_frame=None, **kwargs):
        if isinstance(robot, str) and robot in BUILTIN_ROBOTS and not tool_frame:
            if not any(v is not None for v in kwargs.values()):
                return _builtin(robot)
        return load_robot(robot, tool_frame=tool_frame, **kwargs)

    monkeypatch.setattr(planner.model, "load_robot", load)  # the CLI imports it when it runs
    monkeypatch.setattr(problem_module, "load_robot", load)


# ------------------------------------------------------------------- command lines


def _value(files: list[str]) -> st.SearchStrategy[str]:
    return st.one_of(
        hostile_numbers_text(),
        hostile_strings(nul=False, surrogates=False),
        st.sampled_from(files),
        st.sampled_from(["so101", "koch", "lekiwi", "down", "radial", "pitch:45", "pitch:nan"]),
        st.sampled_from(["0", "1", "0.3", "-0.1", "0,3,7", "2-5", "5-2", "-1", "8080", "0"]),
    )


@st.composite
def command_line(draw, name: str, files: list[str]) -> list[str]:
    argv = list(draw(st.sampled_from(EXAMPLES[name])))
    options = _options(name)
    for _ in range(draw(st.integers(0, 4))):
        op = draw(st.sampled_from(["value", "value", "add", "add", "drop", "repeat", "alien"]))
        if op == "value" and len(argv) > 1:
            i = draw(st.integers(1, len(argv) - 1))
            if not argv[i].startswith("--"):
                argv[i] = draw(_value(files))
        elif op == "add" and options:
            action = draw(st.sampled_from(options))
            flag = draw(st.sampled_from(action.option_strings))
            if action.nargs == 0:
                values = []
            elif isinstance(action.nargs, int):
                values = [draw(_value(files)) for _ in range(action.nargs)]
            elif action.nargs in ("+", "*"):
                values = [draw(_value(files)) for _ in range(draw(st.integers(0, 4)))]
            else:
                values = [draw(_value(files))]
            if action.choices is not None and draw(st.booleans()):
                values = [str(draw(st.sampled_from(list(action.choices))))]
            at = draw(st.integers(1, len(argv)))
            argv[at:at] = [flag, *values]
        elif op == "drop" and len(argv) > 1:
            del argv[draw(st.integers(1, len(argv) - 1))]
        elif op == "repeat" and len(argv) > 1:
            argv.append(argv[draw(st.integers(1, len(argv) - 1))])
        elif op == "alien":
            argv.insert(
                draw(st.integers(1, len(argv))),
                draw(st.sampled_from(ALL_OPTIONS + ["--bogus", "-x", "--", "-"])),
            )
    return argv


def _run(argv: list[str]) -> tuple[object, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            result: object = main(argv)
        except SystemExit as exc:
            result = ("exit", exc.code)
        except Reached:
            result = "reached"
    return result, out.getvalue(), err.getvalue()


def _check(argv: list[str], result, out: str, err: str) -> None:
    name = argv[0]
    if result == "reached":
        event("reached the solver")
        return
    if result == ("exit", 0):  # --help
        assert "usage:" in out
        event("help")
        return
    if result == ("exit", 2) or result == 2:
        lines = err.strip("\n").split("\n")
        assert len(lines) == 1 and lines[0], f"{argv}: stderr is not one line: {err!r}"
        assert lines[0].startswith(f"planner {name}: error: ") or lines[0].startswith(
            f"planner {name}: error:"
        ), (argv, lines[0])
        assert "Traceback" not in err
        event("bad input (2)")
        return
    assert result in (0, 1), f"{argv}: unexpected outcome {result!r}, stderr {err[-2000:]!r}"
    event(f"done ({result})")


def _case(name: str, files) -> st.SearchStrategy[list[str]]:
    return command_line(name, files)


SHARE = 1.0 / len(COMMANDS)


@pytest.mark.parametrize("name", COMMANDS)
def test_command_lines_end_cleanly(name, files, stubbed):
    folder, paths = files

    @fuzz_settings(SHARE)
    @given(argv=command_line(name, paths))
    def run(argv):
        argv = [name if i == 0 else a for i, a in enumerate(argv)]
        if argv[0] != name:
            argv.insert(0, name)
        with in_directory(folder):  # relative outputs (--plot sweep.png) land there
            result, out, err = _run(argv)
        _check(argv, result, out, err)
        for leftover in folder.iterdir():  # no temporary file of an output left behind
            assert not leftover.name.startswith("."), (argv, leftover)

    run()


def test_every_subcommand_has_examples_to_start_from():
    assert set(COMMANDS) >= {
        "describe",
        "ik",
        "sweep",
        "map",
        "check",
        "place",
        "base",
        "trajectory",
        "view",
        "viz",
        "diagnose",
    }
    for name in COMMANDS:
        assert EXAMPLES[name] and all(EXAMPLES[name]), name
    assert round(SHARE * FUZZ_EXAMPLES) * len(COMMANDS) >= FUZZ_EXAMPLES - len(COMMANDS)


@fuzz_settings(0.1)
@given(text=mutated_text(["planner ik --robot so101 --target 0.3 0 0.1 --approach 1 0 0"]))
def test_arbitrary_bytes_as_arguments(text, stubbed):
    """Shell-split arbitrary edits of a command line (not only well-formed tokens)."""
    try:
        argv = shlex.split(text.decode("utf-8", "replace").replace("\x00", ""))
    except ValueError:  # unbalanced quotes: no shell would run it
        return
    if not argv or argv[0] != "planner":
        return
    argv = argv[1:]
    with tempfile.TemporaryDirectory() as tmp, in_directory(Path(tmp)):
        result, out, err = _run(argv)
    if not argv or argv[0] not in SUBPARSERS:
        assert result in (("exit", 2), ("exit", 0)), (argv, result, err)
        return
    _check(argv, result, out, err)


def test_stubs_stand_where_the_commands_call_them(stubbed, files):
    """Each stub is really on the command's path (else the fuzz would test nothing)."""
    _, paths = files
    problem = str(ROOT / "problems" / "pick_cube_into_bin.toml")
    for argv in (
        ["describe", "--robot", "so101"],
        ["map", "--step", "0.05"],
        ["map", "--desk", "--height", "0.05", "--axis", "0", "1", "0"],
        ["check", problem],
        ["place", str(ROOT / "problems" / "fix_placement_usb_side_socket.toml")],
        ["place", str(ROOT / "problems" / "fix_turntable_mug_sideways.toml")],
        ["base", str(ROOT / "problems" / "fix_lekiwi_valve.toml")],
        ["trajectory", problem],
        ["viz", "--port", "0"],
    ):
        with in_directory(files[0]):
            assert _run(argv)[0] == "reached", argv
    assert sys.modules["planner.cli.diagnose"].diagnose_dataset is _reach


# ------------------------------------------------------- extreme values, for real


def _extreme_cases():
    p = str(ROOT / "problems" / "pick_cube_into_bin.toml")
    lekiwi = str(ROOT / "problems" / "fix_lekiwi_valve.toml")
    return [
        (["ik", "--target", "1e300", "0", "0", "--approach", "1", "0", "0"], "--target"),
        (
            [
                "ik",
                "--target",
                "0.3",
                "0",
                "0.1",
                "--approach",
                "1",
                "0",
                "0",
                "--weights",
                "1e308",
                "1e-308",
            ],
            "--weights",
        ),
        (["sweep", "--target", "0.3", "0", "0.1", "--offsets", "1e300"], "--offsets"),
        (["map", "--radius", "0", "1e300", "--step", "1e299"], "--radius"),
        (["map", "--step", "1e-9"], "--step"),
        (["trajectory", p, "--pre-grasp-mm", "1e9"], "--pre-grasp-mm"),
        (["trajectory", p, "--retreat-mm", "1e9"], "--retreat-mm"),
        (["trajectory", p, "--approach-s", "1e9"], "--approach-s must be at most 60"),
        (["trajectory", p, "--fps", "1e9"], "--fps"),
        (["trajectory", p, "--speed-fraction", "nan"], "speed fraction"),
        (["trajectory", p, "--speed-fraction", "1e-9"], "speed fraction must be from 0.05 to 1"),
        (["trajectory", p, "--clearance-mm", "1e9"], "--clearance-mm"),
        (["trajectory", p, "--start", "1e300", "0", "0", "0", "0"], "--start"),
        (["trajectory", p, "--workpiece-pose", "bin", "1e300", "0", "0"], "--workpiece-pose"),
        (["view", p, "--speed", "nan"], "--speed"),
        (["base", lekiwi, "--samples", "100000000000"], "--samples"),
        (["viz", "--port", "99999999"], "--port"),
        (["diagnose", "/nonexistent", "--task", p, "--episodes", "0-99999999999"], "--episodes"),
    ]


@pytest.mark.parametrize("argv,names", _extreme_cases(), ids=lambda v: " ".join(v)[:60])
def test_extreme_values_are_refused_naming_the_option(argv, names):
    """Numbers that pass 'finite' but would overflow the arithmetic, fill the memory
    (1e11 Monte Carlo samples, 1e9 frames a second) or make the planner step for hours
    (a 1e9 mm approach line, 0-99999999999 episodes) are refused up front, by the real
    code (no stubs), with a one-line message naming the option."""
    with tempfile.TemporaryDirectory() as tmp, in_directory(Path(tmp)):
        result, _out, err = _run(argv)
    assert result in (2, ("exit", 2)), (argv, result, err)
    lines = err.strip().split("\n")
    assert len(lines) == 1 and lines[0].startswith(f"planner {argv[0]}: error:"), err
    assert names in lines[0], lines[0]
