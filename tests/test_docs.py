"""The documentation as a test: every command it shows runs as printed, twice in a row.

Sources, each a group of commands run in its own order (a later command may read what an
earlier one of the same group wrote, as a reader following the page would):

- the shell code blocks of README.md and docs/*.md: the lines of ```bash blocks (comments
  dropped) and the ``$ `` lines of ```console blocks; a trailing ``\\`` joins a line with
  the next;
- the ``examples:`` of every ``planner COMMAND --help``.

Of these, the ``planner ...`` commands and ``python examples/...`` scripts are run; the
install steps of the README (``python3 -m venv``, ``pip install``, the test command) are what
.ci/run does and are checked against it instead. ``planner viz`` (serves until stopped) and
``planner view`` (opens a window) are not run.

Each group runs in a fresh copy of the project (so ``problems/x.toml`` is the shipped file
and ``--plot docs/map_so101_down_exact.png --force`` rewrites the copy's picture), with this
interpreter's ``bin`` first on PATH. Every command runs twice and must exit 0 both times
(outputs are published without replacing existing files, so a command that writes files
needs ``--force`` or a path that is fine to rewrite). An example that is meant to fail is
marked just before its code block with ``<!-- docs-test: exit N -->``, and then must exit N.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
INSTALL = ("python3 -m venv", ". .venv/bin/activate", "source .venv/bin/activate", "pip install")
NOT_RUN = ("planner viz", "planner view")
MARK = re.compile(r"<!--\s*docs-test:\s*exit\s+(\d+)\s*-->")
RUNS = ("planner ", "python examples/")


def _strip_comment(line: str) -> str:
    """The command without a trailing shell comment (a # after a blank, outside quotes);
    globs such as problems/*.toml stay for the shell."""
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


def _join_continuations(lines: list[str]) -> list[str]:
    out: list[str] = []
    pending = ""
    for line in lines:
        if line.rstrip().endswith("\\"):
            pending += line.rstrip()[:-1].strip() + " "
        else:
            out.append((pending + line.strip()).strip())
            pending = ""
    if pending:
        out.append(pending.strip())
    return out


def _split(line: str) -> list[str]:
    """The parts of ``a && b`` that this test runs (install steps dropped)."""
    parts = [_strip_comment(p) for p in line.split("&&")]
    return [p for p in parts if p and not p.startswith(INSTALL) and "pytest" not in p]


def doc_commands(doc: Path) -> list[tuple[str, int]]:
    """(command, expected exit status) of every shell line in a markdown file, in order."""
    out: list[tuple[str, int]] = []
    lang, body, expect, pending = None, [], 0, 0
    for line in doc.read_text().splitlines():
        fence = re.match(r"^```(\w*)\s*$", line)
        if lang is None and fence:
            lang, body, expect, pending = fence.group(1) or "text", [], pending, 0
        elif lang is not None and line.startswith("```"):
            if lang in ("bash", "sh", "shell"):
                lines = [b for b in body if b.strip() and not b.lstrip().startswith("#")]
            elif lang == "console":  # the $ lines, and the lines a trailing \ continues
                lines, more = [], False
                for b in body:
                    if b.startswith("$ ") or more:
                        lines.append(b[2:] if b.startswith("$ ") else b)
                    more = (b.startswith("$ ") or more) and b.rstrip().endswith("\\")
            else:
                lines = []
            for command in _join_continuations(lines):
                out.extend((part, expect) for part in _split(command))
            lang = None
        elif lang is not None:
            body.append(line)
        elif m := MARK.search(line):
            pending = int(m.group(1))
        elif line.strip():
            pending = 0
    return out


def _subcommand_parsers() -> dict[str, argparse.ArgumentParser]:
    from planner.cli import build_parser

    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def help_commands(parser: argparse.ArgumentParser) -> list[tuple[str, int]]:
    """The commands under ``examples:`` in a subcommand's --help epilog."""
    lines: list[str] = []
    inside = False
    for line in (parser.epilog or "").splitlines():
        if line.strip() == "examples:":
            inside = True
        elif inside and not line.strip():
            break
        elif inside:
            lines.append(line)
    out = []
    for command in _join_continuations(lines):
        out.extend((part, 0) for part in _split(command))
    return out


def _groups() -> dict[str, list[tuple[str, int]]]:
    groups = {doc.relative_to(ROOT).as_posix(): doc_commands(doc) for doc in DOCS}
    for name, parser in _subcommand_parsers().items():
        groups[f"planner {name} --help"] = help_commands(parser)
    return groups


def _writes(command: str) -> bool:
    """Whether a command writes files that a later one may read."""
    return command.startswith("python ") or any(
        flag in command.split() for flag in ("--plot", "--out", "--npz", "--rrd", "--lerobot")
    )


def _to_run(groups: dict[str, list[tuple[str, int]]]) -> dict[str, list[tuple[str, int]]]:
    """The commands each group runs: not viz/view; a command that writes nothing and that
    an earlier group already runs (the README's tour again on a command's page, a page's
    example again in --help) runs there only."""
    seen: set[tuple[str, int]] = set()
    out = {}
    for name, cmds in groups.items():
        run = []
        for c, e in cmds:
            if not c.startswith(RUNS) or c.startswith(NOT_RUN):
                continue
            if (c, e) in seen and not _writes(c):
                continue
            seen.add((c, e))
            run.append((c, e))
        if run:
            out[name] = run
    return out


GROUPS = _groups()
RUN = _to_run(GROUPS)


def test_the_commands_are_found():
    """The extraction finds the commands (a broken fence must not make this vacuous)."""
    readme = [c for c, _ in GROUPS["README.md"]]
    for command in ("ik", "check", "place", "trajectory", "diagnose", "viz"):
        assert any(c.startswith(f"planner {command} ") or c == f"planner {command}" for c in readme)
    assert "planner check problems/fix_placement_usb_side_socket.toml" in readme  # after pip
    for page in ("ik", "sweep", "map", "check", "place", "base", "trajectory", "diagnose"):
        assert GROUPS[f"docs/{page}.md"], f"docs/{page}.md shows no command"
    for name, parser in _subcommand_parsers().items():
        assert help_commands(parser), f"planner {name} --help has no examples"
    every = [c for cmds in GROUPS.values() for c, _ in cmds]
    assert not any("venv" in c or c.startswith("pip ") or "pytest" in c for c in every)
    assert all(c.startswith(RUNS) for c in every), [c for c in every if not c.startswith(RUNS)]


def test_a_marked_example_expects_its_status(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(
        "text\n\n<!-- docs-test: exit 2 -->\n```bash\nplanner check missing.toml\n```\n\n"
        "```console\n$ planner ik --robot so101 \\\n    --target 0.3 0 0.1 --approach 1 0 0\n"
        "out\n```\n"
    )
    assert doc_commands(page) == [
        ("planner check missing.toml", 2),
        ("planner ik --robot so101 --target 0.3 0 0.1 --approach 1 0 0", 0),
    ]


def test_ci_runs_the_readme_test_command():
    """.ci/run extracts its command from the README with awk: the same line, and it is the
    install-and-test command."""
    script = (ROOT / ".ci" / "run").read_text()
    m = re.search(r"^cmd=\$\((awk .*README\.md)\)$", script, flags=re.M)
    assert m, ".ci/run no longer reads its test command from README.md with awk"
    ci = subprocess.run(
        ["bash", "-c", m.group(1)], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.strip()
    lines = (ROOT / "README.md").read_text().splitlines()
    at = lines.index("<!-- ci: test command -->")
    assert lines[at + 1] == "```bash"
    assert ci == lines[at + 2].strip()
    assert "pip install -e '.[test]'" in ci and ci.endswith("python -m pytest -n 2")


def _copy_project(dest: Path) -> Path:
    ignore = shutil.ignore_patterns(".git", ".venv", "__pycache__", "*.egg-info", ".pytest_cache")
    shutil.copytree(ROOT, dest, ignore=ignore, symlinks=True)
    return dest


def _env() -> dict[str, str]:
    bin_dir = str(Path(sys.executable).parent)
    return {**os.environ, "PATH": bin_dir + os.pathsep + os.environ.get("PATH", "")}


def _outputs(command: str) -> list[str]:
    """Files a command says it writes."""
    tokens = shlex.split(command)
    flags = ("--plot", "--out", "--npz", "--rrd")
    return [tokens[i + 1] for i, t in enumerate(tokens[:-1]) if t in flags]


def _tree(root: Path) -> dict[str, tuple[int, int]]:
    """Every file under root with its modification time and size."""
    out = {}
    for folder, _dirs, files in os.walk(root):
        for name in files:
            st = os.stat(os.path.join(folder, name), follow_symlinks=False)
            out[os.path.join(folder, name)] = (st.st_mtime_ns, st.st_size)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("group", sorted(RUN), ids=sorted(RUN))
def test_commands_run_twice(group, tmp_path):
    """Every command the docs print runs as printed (the status they show), and a command
    that writes files runs again over what it wrote."""
    if any("diagnose" in c or "--lerobot" in c for c, _ in RUN[group]):
        pytest.importorskip("pyarrow")
    if any("--rrd" in c for c, _ in RUN[group]):
        pytest.importorskip("rerun")
    cwd = _copy_project(tmp_path / "project")
    done = set()
    for command, expect in RUN[group]:
        if command in done:  # shown again further down the page: it has run twice already
            continue
        done.add(command)
        before = _tree(cwd)
        for attempt in ("first", "second"):
            if attempt == "second" and _tree(cwd) == before:
                break  # it wrote nothing: a second run would do the same work again
            result = subprocess.run(
                ["bash", "-c", command],
                cwd=cwd,
                env=_env(),
                capture_output=True,
                text=True,
                timeout=900,
                check=False,
            )
            assert result.returncode == expect, (
                f"{group}: `{command}` ({attempt} run) exited {result.returncode}, not "
                f"{expect}\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
            )
            assert "Traceback" not in result.stderr, result.stderr[-3000:]
        for name in _outputs(command):
            assert (cwd / name).exists(), f"{group}: `{command}` did not write {name}"


def test_links_point_at_files():
    """Every relative link of README.md, docs/*.md, examples/ and problems/ READMEs names a
    file or folder of the project."""
    pages = [*DOCS, ROOT / "examples" / "README.md", ROOT / "problems" / "README.md"]
    broken = []
    for page in pages:
        for m in re.finditer(r"\]\(([^)#\s]+)(#[^)]*)?\)", page.read_text()):
            target = m.group(1)
            if "://" not in target and not (page.parent / target).exists():
                broken.append(f"{page.relative_to(ROOT)}: {target}")
    assert not broken, broken
