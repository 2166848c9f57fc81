"""Determinism: the same command on the same input gives byte-identical JSON, for every
subcommand that has ``--json``, and byte-identical output files (map --npz, trajectory
--out .csv/.json/.npz).

Each command runs twice as a real ``planner`` process, with different PYTHONHASHSEED values
(so the order of a set of names cannot leak into the output), and once more twice in
this process (warm caches: compiled kernels, IPOPT problems and reach intervals kept between
calls). The only keys allowed to differ are the wall-clock timings, which each command's
``--help`` names: ``solve_time_ms`` (ik), ``plan_time_ms`` (trajectory),
``read_time_ms`` and ``diagnose_time_ms`` (diagnose) and ``time_ms``/``reach_precompute_ms`` under ``solver`` (place, base); with
them set aside, the rest of the document is compared byte for byte.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from planner.cli import main

ROOT = Path(__file__).resolve().parents[1]
P = ROOT / "problems"

WALL_CLOCK = {
    "ik": {("solve_time_ms",)},
    "trajectory": {("plan_time_ms",)},
    "diagnose": {("read_time_ms",), ("diagnose_time_ms",)},
    "place": {
        ("fixes", "*", "solver", "time_ms"),
        ("fixes", "*", "solver", "reach_precompute_ms"),
    },
    "base": {("solver", "time_ms"), ("solver", "reach_precompute_ms")},
}
"""Per subcommand, the key paths ("*": any list index) of wall-clock timings."""


def _commands(data: Path) -> dict[str, list[str]]:
    return {
        "describe": ["describe", "--robot", "so101", "--json"],
        "describe-koch": ["describe", "--robot", "koch", "--json"],
        "ik": [
            "ik",
            "--target",
            "0.3388",
            "0",
            "0.15",
            "--approach",
            "0.866",
            "0.5",
            "0",
            "--json",
        ],
        "ik-exact": [
            "ik",
            "--target",
            "0.25",
            "0",
            "0.05",
            "--approach",
            "0",
            "0",
            "-1",
            "--exact-position",
            "--json",
        ],
        "sweep": ["sweep", "--robot", "so101", "--target", "0.3388", "0", "0.15", "--json"],
        "map": ["map", "--approach", "down", "--step", "0.02", "--json"],
        "map-weighted": [
            "map",
            "--approach",
            "radial",
            "--mode",
            "weighted",
            "--step",
            "0.02",
            "--json",
        ],
        "check": ["check", *(str(p) for p in sorted(P.glob("*.toml"))[:6]), "--json"],
        "check-fix": ["check", str(P / "fix_placement_usb_side_socket.toml"), "--json"],
        "place": ["place", str(P / "fix_placement_usb_side_socket.toml"), "--json"],
        "place-turntable": ["place", str(P / "fix_turntable_mug_sideways.toml"), "--json"],
        "base": ["base", str(P / "fix_lekiwi_valve.toml"), "--json"],
        "trajectory": ["trajectory", str(P / "pick_cube_into_bin.toml"), "--json"],
        "diagnose": [
            "diagnose",
            str(data / "pick_mug_side"),
            "--task",
            str(data / "mug_side.toml"),
            "--json",
        ],
    }


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    pytest.importorskip("pyarrow")
    from readme_data import write_mug_side_demo

    folder = tmp_path_factory.mktemp("determinism")
    write_mug_side_demo(folder)
    return folder


def _drop(doc, path: tuple) -> int:
    """Set the value at a key path to None ("*" matches every list entry); how many."""
    if not path:
        return 0
    head, rest = path[0], path[1:]
    if head == "*":
        return sum(_drop(x, rest) for x in doc) if isinstance(doc, list) else 0
    if not isinstance(doc, dict) or head not in doc:
        return 0
    if not rest:
        doc[head] = None
        return 1
    return _drop(doc[head], rest)


def _differences(a, b, path=()) -> list[tuple]:
    if isinstance(a, dict) and isinstance(b, dict) and list(a) == list(b):
        return [d for k in a for d in _differences(a[k], b[k], path + (k,))]
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [
            d
            for i, (x, y) in enumerate(zip(a, b, strict=True))
            for d in _differences(x, y, path + (i,))
        ]
    return [] if a == b else [path]


def _compare(name: str, first: str, second: str) -> None:
    command = name.split("-")[0]
    allowed = WALL_CLOCK.get(command, set())
    a, b = json.loads(first), json.loads(second)
    if not allowed:
        assert first == second, f"{name}: differs at {_differences(a, b)}"
        return
    for path in allowed:
        _drop(a, path)
        _drop(b, path)
    assert _differences(a, b) == [], f"{name}: differs beyond the wall-clock keys"
    # what is left is byte-identical in the commands' own formatting
    assert json.dumps(a, indent=2) == json.dumps(b, indent=2)


def _process(argv: list[str], seed: int, cwd: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONHASHSEED": str(seed)}
    return subprocess.Popen(
        [sys.executable, "-m", "planner", *argv],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


NAMES = list(_commands(Path("data")))


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_same_json_from_two_processes(name, data, tmp_path):
    argv = _commands(data)[name]
    runs = [_process(argv, seed, tmp_path) for seed in (0, 1)]  # concurrently: 2 cores
    outs = [r.communicate(timeout=900) for r in runs]
    for r, (_, err) in zip(runs, outs, strict=True):
        assert r.returncode in (0, 1), f"{name}: exit {r.returncode}: {err[-2000:]}"
    assert runs[0].returncode == runs[1].returncode
    _compare(name, outs[0][0], outs[1][0])


def _in_process(argv: list[str]) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        rc = main(argv)
    assert rc in (0, 1)
    return out.getvalue()


@pytest.mark.parametrize(
    "name", ["ik", "ik-exact", "sweep", "map", "map-weighted", "check", "place"]
)
def test_same_json_twice_in_one_process(name, data):
    """Warm caches give the same answer as cold ones (the first call in a process builds
    them)."""
    argv = _commands(data)[name]
    first = _in_process(argv)
    _compare(name, first, _in_process(argv))
    _compare(name, first, _in_process(argv))


def test_the_wall_clock_keys_are_there_and_documented(data, capsys):
    """The keys set aside above exist (the comparison is not vacuous) and every
    subcommand's --help names them as wall-clock times."""
    outputs = {
        "ik": _in_process(_commands(data)["ik"]),
        "trajectory": _in_process(_commands(data)["trajectory"]),
        "place": _in_process(_commands(data)["place"]),
        "base": _in_process(_commands(data)["base"]),
        "diagnose": _in_process(_commands(data)["diagnose"]),
    }
    for command, text in outputs.items():
        doc = json.loads(text)
        for path in WALL_CLOCK[command]:
            assert _drop(doc, path) >= 1, (command, path)
        with pytest.raises(SystemExit):
            main([command, "--help"])
        helptext = " ".join(capsys.readouterr().out.split())
        assert "wall-clock" in helptext, command
        for path in WALL_CLOCK[command]:
            assert path[-1] in helptext, (command, path[-1])


@pytest.mark.slow
def test_output_files_are_byte_identical(tmp_path):
    """map --npz and trajectory --out .csv/.json/.npz write the same bytes twice."""
    files = {
        "map.npz": ["map", "--approach", "pitch:45", "--step", "0.02", "--npz", "map.npz"],
        "t.csv": ["trajectory", str(P / "pick_cube_into_bin.toml"), "--out", "t.csv"],
        "t.json": ["trajectory", str(P / "pick_cube_into_bin.toml"), "--out", "t.json"],
        "t.npz": ["trajectory", str(P / "pick_cube_into_bin.toml"), "--out", "t.npz"],
    }
    for name, argv in files.items():
        dirs = [tmp_path / f"{name}-{i}" for i in (0, 1)]
        runs = []
        for i, d in enumerate(dirs):
            d.mkdir()
            runs.append(_process(argv, i, d))
        for r in runs:
            _, err = r.communicate(timeout=900)
            assert r.returncode in (0, 1), err[-2000:]
        a, b = ((d / name).read_bytes() for d in dirs)
        assert a == b, name
