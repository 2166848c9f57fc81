"""CLI consistency: every subcommand has --help with worked examples, the same flags for
the same things, documented JSON keys and documented exit statuses.

- ``--help`` exits 0 and has an ``examples:`` section whose ``planner COMMAND ...`` lines
  parse with the subcommand's own parser;
- one spelling per thing: ``--robot``/``--urdf``/``--tool-frame`` (and the options of a
  user's file: ``--tool-axis``, ``--joint-names``, ``--zero``, ``--zero-offsets-deg``)
  together and with the same help, ``--limits FILE`` on every subcommand (they all have a robot), ``--json`` and
  ``--force`` as plain switches, ``--plot FILE.png``; a subcommand that writes a file has
  ``--force``; ``--json`` means a JSON section in the help;
- every key of the JSON a subcommand prints (top level, and the entries of a list) is named
  in its --help;
- an ``exit status:`` paragraph naming 0 and 2; status 1 only for ``trajectory``, the one
  subcommand whose "ran but failed" answer is not a plain result (an "impossible" verdict
  is a result: exit 0); 130 for the server stopped with Ctrl-C.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import re
import shlex
from pathlib import Path

import pytest

from planner.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]
P = ROOT / "problems"


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


SUB = _subparsers()
COMMANDS = sorted(SUB)
EXIT_ONE = {"trajectory", "handover"}  # planned, but the replay finds a failure (--help says)
WRITERS = {"--plot", "--out", "--npz", "--trajectory"}


def _help(name: str) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit) as info:
        main([name, "--help"])
    assert info.value.code == 0
    return out.getvalue()


def _options(name: str) -> dict[str, argparse.Action]:
    return {s: a for a in SUB[name]._actions for s in a.option_strings}


def test_the_subcommands():
    assert set(COMMANDS) == {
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
        "warm-up",
        "handover",
    }


@pytest.mark.parametrize("name", COMMANDS)
def test_help_has_worked_examples_that_parse(name):
    text = _help(name)
    assert text.startswith("usage: planner ")
    assert "\nexamples:\n" in text, f"planner {name} --help has no 'examples:' section"
    # a long example goes on over lines ending in a backslash, as it pastes into a shell
    block = re.sub(r"\\\n\s*", " ", text.split("\nexamples:\n", 1)[1])
    examples = [
        line.strip() for line in block.splitlines() if line.strip().startswith(f"planner {name}")
    ]
    assert examples, name
    for line in examples:
        line = line.split("#")[0].split("  (")[0]
        argv = shlex.split(line)[1:]
        assert argv[0] == name
        # the subcommand's own parser takes it (the run itself is the README test's)
        SUB[name].parse_args(argv[1:])


@pytest.mark.parametrize("name", COMMANDS)
def test_exit_statuses_are_documented(name):
    text = " ".join(_help(name).split())
    m = re.search(r"exit status: (.*)$", text)
    assert m, f"planner {name} --help has no 'exit status:' paragraph"
    statuses = m.group(1)
    assert re.search(r"\b2 bad input", statuses), statuses
    assert re.search(r"\b0 ", statuses) or name == "viz", statuses  # viz serves until Ctrl-C
    documents_one = re.search(r"(?<![\d.])1 (planned|ran|when)", statuses) is not None
    assert documents_one == (name in EXIT_ONE), (name, statuses)
    if name == "viz":
        assert "130" in statuses


def test_one_spelling_per_thing():
    robot_helps = {}
    for name in COMMANDS:
        opts = _options(name)
        if name != "warm-up":  # the one command without a robot (it compiles the kernels)
            assert "--limits" in opts, f"planner {name} has no --limits"
            assert opts["--limits"].metavar == "FILE"
        robot_flags = {
            "--robot",
            "--urdf",
            "--tool-frame",
            "--tool-axis",
            "--joint-names",
            "--zero",
            "--zero-offsets-deg",
        }
        group = robot_flags & set(opts)
        assert group in (set(), robot_flags), (name, group)
        for flag in group | ({"--limits"} & set(opts)):
            robot_helps.setdefault(flag, set()).add(opts[flag].help)
        for flag in ("--json", "--force"):
            if flag in opts:
                assert opts[flag].nargs == 0 and opts[flag].const is True, (name, flag)
        if "--force" in opts:
            assert opts["--force"].help == "replace existing output files", name
        if "--plot" in opts:
            assert opts["--plot"].metavar == "FILE.png", name
        if WRITERS & set(opts):
            assert "--force" in opts, f"planner {name} writes files but has no --force"
        if "--json" in opts:
            assert "JSON" in (SUB[name].epilog or ""), f"planner {name}: JSON keys undocumented"
    for flag, helps in robot_helps.items():
        assert len(helps) == 1, (flag, helps)


# ------------------------------------------------------------ JSON keys documented


@pytest.fixture(scope="module")
def json_commands(tmp_path_factory):
    pytest.importorskip("pyarrow")
    from readme_data import write_mug_side_demo

    dataset, task = write_mug_side_demo(tmp_path_factory.mktemp("keys"))
    return {
        "describe": ["describe", "--robot", "koch", "--json"],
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
        "sweep": ["sweep", "--target", "0.3388", "0", "0.15", "--offsets", "0", "30", "--json"],
        "map": ["map", "--step", "0.05", "--json"],
        "check": ["check", str(P / "fix_turntable_mug_sideways.toml"), "--json"],
        "place": ["place", str(P / "fix_turntable_mug_sideways.toml"), "--json"],
        "base": ["base", str(P / "fix_lekiwi_valve.toml"), "--samples", "200", "--json"],
        "trajectory": ["trajectory", str(P / "pick_cube_into_bin.toml"), "--json"],
        "diagnose": ["diagnose", str(dataset), "--task", str(task), "--json"],
        "warm-up": ["warm-up", "--json"],
        "handover": ["handover", str(P / "handover_usb_side_socket.toml"), "--json"],
    }


def _keys(doc) -> set[str]:
    """Top-level keys, and the keys of the entries of the lists under them (check's
    results, sweep's rows, place's fixes, diagnose's episodes)."""
    assert isinstance(doc, dict), "every --json prints one object"
    keys = set(doc)
    for v in doc.values():
        if isinstance(v, list):
            keys |= {k for entry in v if isinstance(entry, dict) for k in entry}
    return keys


def test_every_json_command_is_covered(json_commands):
    assert set(json_commands) == {n for n in COMMANDS if "--json" in _options(n)}


@pytest.mark.parametrize(
    "name",
    [
        "describe",
        "ik",
        "sweep",
        "map",
        "check",
        "place",
        "base",
        "trajectory",
        "diagnose",
        "warm-up",
        "handover",
    ],
)
def test_every_json_key_is_documented(name, json_commands):
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        assert main(json_commands[name]) in (0, 1)
    keys = _keys(json.loads(out.getvalue()))
    assert keys
    text = _help(name)
    words = set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", text))
    missing = sorted(k for k in keys if k not in words)
    assert not missing, f"planner {name} --json keys not named in its --help: {missing}"
