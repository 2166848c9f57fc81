"""The README as a test: every shell command shown in README.md and examples/README.md runs,
in a fresh temporary directory, and ends with the exit status the README promises.

Shell commands are the lines of ```bash blocks (comments dropped) and the ``$ `` lines of
```console blocks. The two opening install commands make a virtual environment and install
the project: they are what .ci/run does, so only the ``planner ...`` command at the end of
the first is run here (the second ends in the test command itself). Each command runs with
``bash -c`` in a new temporary directory that holds links to the repository's
``problems/`` and ``examples/`` (so ``problems/x.toml`` means the repository's file and
outputs such as ``--plot sweep.png`` land in the temporary directory), with this
interpreter's ``bin`` first on PATH (``planner`` and ``python`` are the tested ones).

Files the examples name but the repository does not ship are written first: the
``pick_mug_side`` dataset and ``mug_side.toml`` (tests/readme_data.py). ``planner viz``
serves until Ctrl-C: it runs on a free port (the README's 8080/8090 may be taken on a CI
machine), the test waits for its ready line, sends SIGINT and expects 130, as its --help
documents.
"""

from __future__ import annotations

import os
import re
import shlex
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", ROOT / "examples" / "README.md"]
VENV_SETUP = ("python3 -m venv", ". .venv/bin/activate", "source .venv/bin/activate", "pip install")


def _blocks(text: str):
    """(language, body lines) of every fenced block."""
    lang, body = None, []
    for line in text.splitlines():
        m = re.match(r"^```(\w*)\s*$", line)
        if m and lang is None:
            lang, body = m.group(1) or "text", []
        elif line.startswith("```") and lang is not None:
            yield lang, body
            lang = None
        elif lang is not None:
            body.append(line)


def _strip_comment(line: str) -> str:
    """The command without a trailing shell comment (a # after a blank, outside quotes),
    otherwise exactly as written (globs such as problems/*.toml stay for the shell)."""
    quote = None
    for i, ch in enumerate(line):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (i == 0 or line[i - 1].isspace()):
            return line[:i].strip()
    return line.strip()


def commands(doc: Path) -> list[str]:
    """The shell commands shown in a markdown file, in order, with the install steps of
    a fresh virtual environment dropped (what remains of such a line is kept when it is a
    planner command)."""
    out = []
    for lang, body in _blocks(doc.read_text()):
        if lang in ("bash", "sh", "shell"):
            lines = [line for line in body if line.strip() and not line.lstrip().startswith("#")]
        elif lang == "console":
            lines = [line[2:] for line in body if line.startswith("$ ")]
        else:
            continue
        for line in lines:
            parts = [p.strip() for p in line.split("&&")]
            if any(p.startswith(VENV_SETUP) for p in parts):
                parts = [p for p in parts if not p.startswith(VENV_SETUP)]
                parts = [p for p in parts if p.startswith("planner ")]
            for part in parts:
                command = _strip_comment(part)
                if command:
                    out.append(command)
    return out


CASES = [(doc.relative_to(ROOT).as_posix(), c) for doc in DOCS for c in commands(doc)]


def test_the_readmes_show_commands():
    """The extraction finds the commands (a broken fence must not make this vacuous)."""
    readme = [c for d, c in CASES if d == "README.md"]
    assert any(c.startswith("planner describe") for c in readme)
    assert any(c.startswith("planner trajectory") for c in readme)
    assert any(c.startswith("planner viz") for c in readme)
    assert ("examples/README.md", "python examples/01_describe_arm.py") in CASES
    assert not any("venv" in c or c.startswith("pip ") or "pytest" in c for _, c in CASES)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _workdir(tmp_path: Path) -> Path:
    for name in ("problems", "examples"):
        (tmp_path / name).symlink_to(ROOT / name, target_is_directory=True)
    if (ROOT / "README.md").read_text().count("pick_mug_side"):
        pytest.importorskip("pyarrow")
        from readme_data import write_mug_side_demo

        write_mug_side_demo(tmp_path)
    return tmp_path


def _env() -> dict[str, str]:
    bin_dir = str(Path(sys.executable).parent)
    return {**os.environ, "PATH": bin_dir + os.pathsep + os.environ.get("PATH", "")}


def _outputs(command: str) -> list[str]:
    """Files a command says it writes (--plot, --out, --npz)."""
    tokens = shlex.split(command)
    return [tokens[i + 1] for i, t in enumerate(tokens[:-1]) if t in ("--plot", "--out", "--npz")]


def _with_port(command: str, port: int) -> str:
    tokens = shlex.split(command)
    if "--port" in tokens:
        tokens[tokens.index("--port") + 1] = str(port)
    else:
        tokens += ["--port", str(port)]
    return shlex.join(tokens)


@pytest.mark.slow
@pytest.mark.parametrize("doc,command", CASES, ids=[f"{d}: {c}"[:90] for d, c in CASES])
def test_readme_command_runs(doc, command, tmp_path):
    cwd = _workdir(tmp_path)
    if command.startswith("planner viz"):
        _serve_and_stop(_with_port(command, _free_port()), cwd)
        return
    result = subprocess.run(
        ["bash", "-c", command],
        cwd=cwd,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=900,
        check=False,
    )
    assert result.returncode == 0, (
        f"{doc}: `{command}` exited {result.returncode}\n{result.stdout[-3000:]}\n"
        f"{result.stderr[-3000:]}"
    )
    assert "Traceback" not in result.stderr
    for name in _outputs(command):
        assert (cwd / name).is_file(), f"{command} did not write {name}"


def _serve_and_stop(command: str, cwd: Path) -> None:
    pytest.importorskip("viser")
    proc = subprocess.Popen(
        ["bash", "-c", f"exec {command}"],
        cwd=cwd,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        seen = []
        for line in proc.stdout:  # viser's banner first, then the planner's ready line
            seen.append(line)
            if line.startswith("planner viz: "):
                break
        assert seen and "http://" in seen[-1] and seen[-1].startswith("planner viz: "), (
            "".join(seen),
            proc.stderr.read() if proc.poll() is not None else "",
        )
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err[-2000:]
    assert "Traceback" not in err
