"""Start-up: what each command imports, --version, broken pipes, the compile report and
planner warm-up. Times are measured in benchmarks/cli.py, not here: these tests assert on
the modules a process has loaded."""

from __future__ import annotations

import io
import json
import os
import pathlib
import subprocess
import sys
from importlib import metadata

import numpy as np
import pytest

from planner.cli import build_parser, main
from planner.cli.commands import COMMANDS

ROOT = pathlib.Path(__file__).resolve().parents[1]
HEAVY = ("scipy", "casadi", "cvxpy", "mujoco", "matplotlib", "mink", "numba", "pydantic", "rich")

_PROBE = """\
import json, sys
import planner.cli
try:
    code = planner.cli.main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
sys.stdout.flush()
loaded = sorted({m.split(".")[0] for m in sys.modules})
sys.stderr.write("\\nLOADED " + json.dumps({"code": code, "loaded": loaded,
    "stats": "scipy.stats" in sys.modules}) + "\\n")
"""


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _loaded(*argv: str) -> dict:
    """Run ``planner ARGV`` in a fresh interpreter; the exit code and the top-level
    packages it had imported at the end."""
    done = subprocess.run(
        [sys.executable, "-c", _PROBE, *argv],
        cwd=ROOT,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=600,
    )
    line = next(x for x in done.stderr.splitlines() if x.startswith("LOADED "))
    return json.loads(line[len("LOADED ") :])


def test_help_imports_no_numerical_library():
    got = _loaded("--help")
    assert got["code"] == 0
    assert [m for m in HEAVY + ("numpy",) if m in got["loaded"]] == []


def test_importing_the_package_imports_no_numerical_library():
    code = "import sys, planner, planner.cli; print(sorted({m.split('.')[0] for m in sys.modules}))"
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=_env(), capture_output=True, text=True
    ).stdout
    assert [m for m in HEAVY + ("numpy",) if f"'{m}'" in out] == []


def test_ik_loads_only_what_it_uses():
    got = _loaded("ik", "--target", "0.3388", "0", "0.15", "--approach", "0.866", "0.5", "0")
    assert got["code"] == 0
    assert not got["stats"]  # the Halton seeds are computed in numpy
    assert [
        m for m in ("casadi", "cvxpy", "matplotlib", "mink", "pydantic") if m in got["loaded"]
    ] == []


def test_the_command_leaves_mujocos_opengl_unloaded():
    """planner never renders with MuJoCo: its import must not load GLFW (which starts a
    subprocess to read the library's version, half a second of every command), unless the
    user asks for a GL backend with MUJOCO_GL."""
    argv = ["ik", "--target", "0.3388", "0", "0.15", "--approach", "1", "0", "0"]
    env = _env()
    env.pop("MUJOCO_GL", None)
    done = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "planner", *argv],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    imported = [line.rsplit("|", 1)[-1].strip() for line in done.stderr.splitlines()]
    assert "mujoco" in imported  # the robot is a MuJoCo model
    assert not [m for m in imported if m.split(".")[0] == "glfw"]


def test_check_loads_no_trajectory_or_plot_library():
    # targets that work with the tool point exact and the roll free need no NLP (CasADi):
    # a required jaw line does (planner.ik.best_jaw_pose), as the socket files have
    got = _loaded("check", "problems/pick_cube_into_bin.toml")
    assert got["code"] == 0
    assert not got["stats"]
    assert [m for m in ("matplotlib", "mink", "casadi") if m in got["loaded"]] == []


def test_halton_seeds_equal_scipys():
    from scipy.stats import qmc

    from planner.ik.seeds import halton

    for n, d in ((8, 5), (4096, 5), (300, 10)):
        expected = qmc.Halton(d=d, scramble=False).random(n + 1)[1:]
        assert np.array_equal(halton(n, d), expected)  # the same float64 numbers, bit for bit


def test_lazy_names_resolve_and_list():
    import planner
    import planner.ik

    assert planner.solve_ik is planner.ik.solve_ik
    assert "solve_ik" in dir(planner) and "load_robot" in dir(planner)
    with pytest.raises(AttributeError, match="no attribute 'not_a_name'"):
        planner.not_a_name  # noqa: B018


def test_lazy_exports_refuses_a_name_exported_twice():
    from planner._lazy import lazy_exports

    with pytest.raises(ValueError, match="exported from two modules"):
        lazy_exports("planner.fake", {"a.b": ("x",), "a.c": ("x",)})


def _choices(parser) -> dict:
    return parser._subparsers._group_actions[0].choices


def test_the_short_parser_lists_every_command_of_the_full_one():
    full, short = build_parser(), build_parser([])
    assert list(_choices(full)) == list(_choices(short)) == [c.name for c in COMMANDS]
    for c in COMMANDS:
        assert _choices(full)[c.name].description == c.help == _choices(short)[c.name].description


def test_version_is_the_package_metadata(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out == f"planner (fiveaxis-planner) {metadata.version('fiveaxis-planner')}\n"


def _closed_pipe(*argv: str) -> subprocess.CompletedProcess:
    """Run ``planner ARGV`` with its stdout a pipe whose reader has gone (as after
    ``| head -1``): the reading end is closed before the command writes."""
    r, w = os.pipe()
    os.close(r)
    try:
        return subprocess.run(
            [sys.executable, "-m", "planner", *argv],
            cwd=ROOT,
            env=_env(),
            stdout=w,
            stderr=subprocess.PIPE,
            text=True,
            timeout=600,
        )
    finally:
        os.close(w)


@pytest.mark.parametrize(
    "argv",
    [
        ["--help"],
        ["check", "problems/usb_socket_facing_arm.toml", "problems/marker_in_cup.toml"],
        ["map", "--json", "--radius", "0.1", "0.3", "--height", "0.0", "0.2", "--step", "0.05"],
    ],
    ids=["help", "check", "map-json"],
)
def test_a_broken_pipe_ends_quietly_with_status_0(argv):
    done = _closed_pipe(*argv)
    assert (done.returncode, done.stderr) == (0, "")


def test_head_reads_the_first_line_and_the_run_ends_with_status_0():
    files = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "problems").glob("*.toml"))[:3]
    done = subprocess.run(
        f"set -o pipefail; {sys.executable} -m planner check {' '.join(files)} | head -1",
        shell=True,
        executable="/bin/bash",
        cwd=ROOT,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert (done.returncode, done.stderr) == (0, "")
    assert len(done.stdout.splitlines()) == 1


def test_compiles_are_reported_with_progress_and_the_time_taken():
    from planner import warmup

    buf = io.StringIO()
    with warmup.report_compiles(buf):
        warmup._compiling("exact_many", 1)
        warmup._compiling("exact_many", 1)  # a second version of the same kernel
        warmup._compiling("newton_many", 2)
    total = len(warmup.kernels())
    lines = buf.getvalue().splitlines()
    assert lines[0].startswith("planner: compiling numerical kernels, once after an install")
    assert lines[1:3] == [
        f"  compiling 1/{total}: exact_many",
        f"  compiling 2/{total}: newton_many",
    ]
    assert lines[3].startswith("  compiled 2 kernels in ")
    assert len(lines) == 4


def test_nothing_is_reported_when_every_kernel_comes_from_the_cache():
    from planner import warmup

    buf = io.StringIO()
    with warmup.report_compiles(buf):
        pass
    assert buf.getvalue() == ""


def test_warm_up_reaches_every_kernel_a_task_file_needs(capsys):
    from planner import warmup

    assert main(["warm-up", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["kernels"] == len(warmup.kernels()) > 0
    assert 0 <= out["compiled"] <= out["kernels"]
    # after it, judging a shipped task compiles nothing
    buf = io.StringIO()
    with warmup.report_compiles(buf):
        assert main(["check", "problems/usb_socket_facing_arm.toml", "--json"]) == 0
    assert buf.getvalue() == ""
