"""planner place and planner base never write an output over a file they read.

``planner place task.png --plot task.png --force`` (a problem file may have any extension)
exited 0 and replaced the problem file with the picture; the same for ``planner base``,
for the --limits file, and for place's numbered pictures (one per fix: ``--plot task.png``
writes task-2.png for the second fix). They are refused now as ``planner trajectory`` and
``planner handover`` refuse them, with the shared :func:`planner.io.check_output_paths`:
exit 2, one line naming the flag, the path and the file read, and nothing written or
changed, even with --force (which replaces outputs, never an input).

``planner check`` writes no file: it has no output to check.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from fuzzing import run_cli
from utils import write_urdf

ROOT = Path(__file__).resolve().parents[1]
P = ROOT / "problems"
FIXTURE = P / "fix_placement_usb_side_socket.toml"
LEKIWI = P / "fix_lekiwi_wall_socket.toml"
LIMITS = "shoulder_pan: min=-100.0, max=100.0\n"  # lerobot-find-joint-limits' printed line
PNG = b"\x89PNG\r\n\x1a\n"
READ = "being read; write the output elsewhere (--force replaces outputs, never an input)"


_run = run_cli


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _refused(argv: list[str], folder: Path) -> str:
    """Run argv in folder: exit 2, one stderr line, no traceback, no file changed, added
    or removed; the line."""
    before = _files(folder)
    rc, _out, err = _run(argv, folder)
    lines = [line for line in err.strip("\n").split("\n") if ": note: " not in line]
    assert rc == 2, (argv, rc, err[-2000:])
    assert "Traceback" not in err, err[-2000:]
    assert len(lines) == 1, err
    assert _files(folder) == before
    return lines[0]


def _two_fixes() -> str:
    """The side-socket problem with a second movable hub ("hub2", its own target): two
    fixes, so --plot X.png writes X.png and X-2.png."""
    src = FIXTURE.read_text()
    hub = src[src.index("[workpieces.hub]") : src.index("[[targets]]")]
    target = src[src.index("[[targets]]") : src.index("[scene.table]")]
    hub2 = hub.replace("workpieces.hub", "workpieces.hub2")
    target2 = target.replace('"plug_in"', '"plug_in2"').replace('frame = "hub"', 'frame = "hub2"')
    return f"{src}\n{hub2}{target2}"


@pytest.mark.parametrize("command,source", [("place", FIXTURE), ("base", LEKIWI)])
def test_the_plot_is_never_written_over_the_problem_file(tmp_path, command, source):
    (tmp_path / "task.png").write_bytes(source.read_bytes())
    line = _refused([command, "task.png", "--plot", "task.png", "--force"], tmp_path)
    assert line == f"planner {command}: error: --plot 'task.png' is the problem file {READ}"
    # the same file by another name: a symbolic link to it, and a path through a folder
    (tmp_path / "link.png").symlink_to("task.png")
    line = _refused([command, "task.png", "--plot", "link.png", "--force"], tmp_path)
    assert line == f"planner {command}: error: --plot 'link.png' is the problem file {READ}"
    (tmp_path / "sub").mkdir()
    line = _refused([command, "task.png", "--plot", "sub/../task.png", "--force"], tmp_path)
    assert line.endswith(f"--plot 'sub/../task.png' is the problem file {READ}")
    assert (tmp_path / "task.png").read_bytes() == source.read_bytes()


@pytest.mark.parametrize("command,source", [("place", FIXTURE), ("base", LEKIWI)])
def test_the_plot_is_never_written_over_the_limits_file(tmp_path, command, source):
    (tmp_path / "task.toml").write_bytes(source.read_bytes())
    (tmp_path / "limits.png").write_text(LIMITS)
    argv = [command, "task.toml", "--limits", "limits.png", "--plot", "limits.png", "--force"]
    line = _refused(argv, tmp_path)
    assert line == f"planner {command}: error: --plot 'limits.png' is the --limits file {READ}"
    assert (tmp_path / "limits.png").read_text() == LIMITS


def test_no_numbered_picture_of_place_is_written_over_the_problem_file(tmp_path):
    """With two fixes, --plot task.png writes task.png and task-2.png: a problem file
    named task-2.png was replaced by the second picture."""
    (tmp_path / "task-2.png").write_text(_two_fixes())
    line = _refused(["place", "task-2.png", "--plot", "task.png", "--force"], tmp_path)
    assert line == f"planner place: error: --plot 'task-2.png' is the problem file {READ}"
    assert not (tmp_path / "task.png").exists()


def test_place_never_writes_the_plot_over_the_robot_file(tmp_path):
    """A user's URDF is read by its root element, whatever its name: toy.png is one."""
    write_urdf(tmp_path / "toy.png")
    robot_file = (tmp_path / "toy.png").read_bytes()
    problem = FIXTURE.read_text().replace(
        'robot = "so101"', 'robot = { urdf = "toy.png", tool_frame = "tool" }'
    )
    (tmp_path / "task.toml").write_text(problem)
    line = _refused(["place", "task.toml", "--plot", "toy.png", "--force"], tmp_path)
    assert line.startswith("planner place: error: --plot 'toy.png' is the robot file being read")
    assert (tmp_path / "toy.png").read_bytes() == robot_file


@pytest.mark.parametrize(
    "command,source,extra",
    [("place", FIXTURE, []), ("base", LEKIWI, ["--samples", "50"])],
)
def test_a_plot_beside_a_problem_file_of_any_name_is_written(tmp_path, command, source, extra):
    """The check refuses only a clash: the problem file named task.png is read and kept,
    and the picture goes to out.png (replacing an old one with --force)."""
    (tmp_path / "task.png").write_bytes(source.read_bytes())
    (tmp_path / "out.png").write_bytes(b"an old picture")
    rc, out, err = _run([command, "task.png", "--plot", "out.png", "--force", *extra], tmp_path)
    assert rc == 0, err[-2000:]
    assert out.startswith("task.png: ")
    assert "[optimal]" in out
    assert (tmp_path / "task.png").read_bytes() == source.read_bytes()
    assert (tmp_path / "out.png").read_bytes()[:8] == PNG
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.png", "task.png"]


def test_check_has_no_output_option():
    """planner check only prints: nothing it could write over the files it reads."""
    rc, _out, err = _run(["check", str(FIXTURE), "--plot", "x.png"], ROOT)
    assert rc == 2
    assert "unrecognized arguments: --plot x.png" in err
