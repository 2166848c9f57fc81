"""Every example runs, from a directory of its own, and is documented.

New examples (``examples/NN_name.py``) are picked up automatically; each needs its key
line in ``KEY_LINES``.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCRIPTS = sorted(EXAMPLES.glob("[0-9][0-9]_*.py"))

# A line (a regular expression) each example must print: its answer, not just any output.
KEY_LINES = {
    "01_describe_arm.py": r"tool point matches the built-in so101 within \d\.\de[+-]\d+ m",
    "02_check_task.py": r"usb_socket_side_wall\.toml: plug_in: impossible, approach error 8\d\.\d deg",
    "03_place_fixture.py": r"plug_in: approach error 8\d\.\d\d deg -> 0\.0\d\d deg.*within tolerance: True",
    "04_turn_turntable.py": r"turn the turntable from 0\.0 deg to 9\d\.\d deg",
    # the socket requires a jaw line: with the axis made exact, the roll leaves about 1 deg
    "05_lekiwi_base.py": (
        r"plug_in: approach error 3\d\.\d\d deg -> \d\.\d\d\d deg \(jaw line \d\.\d\d\d deg\), "
        r"within tolerance: True"
    ),
    "06_approach_trajectory.py": r"target grasp_cube, \d+ frames at 30 fps \(\d\.\d\d s\); replay ok",
    "07_diagnose_dataset.py": r"3 of 4 episodes compensate",
}


def test_there_are_examples():
    assert SCRIPTS, f"no examples/NN_*.py in {EXAMPLES}"
    assert sorted(KEY_LINES) == [s.name for s in SCRIPTS], "every example has a key line"


@pytest.mark.parametrize("script", SCRIPTS, ids=[s.name for s in SCRIPTS])
def test_example_is_documented(script):
    tree = ast.parse(script.read_text())
    doc = ast.get_docstring(tree)
    assert doc and doc.splitlines()[0].strip(), f"{script.name}: first docstring line is the title"
    assert any(isinstance(n, ast.FunctionDef) and n.name == "main" for n in tree.body), (
        f"{script.name} has no main()"
    )
    assert f"`{script.name}`" in (EXAMPLES / "README.md").read_text(), (
        f"{script.name} is not in the table of examples/README.md"
    )


@pytest.mark.parametrize("script", SCRIPTS, ids=[s.name for s in SCRIPTS])
def test_example_runs(script, tmp_path):
    # run from an empty directory: examples find their files relative to themselves
    out = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert out.returncode == 0, f"{script.name} failed:\n{out.stdout[-2000:]}\n{out.stderr[-4000:]}"
    assert "Traceback" not in out.stderr
    wide = [line for line in out.stdout.splitlines() if len(line) > 80]
    assert not wide, f"{script.name}: lines over 80 columns: {wide}"
    text = " ".join(out.stdout.split())  # the output is wrapped to 80 columns
    assert re.search(KEY_LINES[script.name], text), (
        f"{script.name} did not print /{KEY_LINES[script.name]}/:\n{out.stdout[-3000:]}"
    )


def test_the_dataset_example_keeps_an_existing_folder(tmp_path):
    """examples/07 FOLDER had replaced whatever dataset was there (force=True), a user's
    own README and data included, without being asked."""
    script = EXAMPLES / "07_diagnose_dataset.py"
    mine = tmp_path / "mine"
    (mine / "meta").mkdir(parents=True)
    (mine / "meta" / "info.json").write_text("{}")
    (mine / "README.md").write_text("my notes")
    out = subprocess.run(
        [sys.executable, str(script), str(mine)], cwd=tmp_path, capture_output=True, text=True
    )
    assert out.returncode == 2, out.stderr
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr, out.stderr
    assert "exists and is kept" in out.stderr
    assert (mine / "README.md").read_text() == "my notes"
    out = subprocess.run(
        [sys.executable, str(script), str(mine), "--force"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    assert re.search(KEY_LINES["07_diagnose_dataset.py"], out.stdout), out.stdout
