"""Every example runs, from a directory of its own, and is documented.

New examples (``examples/NN_name.py``) are picked up automatically.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCRIPTS = sorted(EXAMPLES.glob("[0-9][0-9]_*.py"))


def test_there_are_examples():
    assert SCRIPTS, f"no examples/NN_*.py in {EXAMPLES}"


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
    assert out.stdout.strip(), f"{script.name} printed nothing"
