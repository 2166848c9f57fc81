"""Outputs that clash are refused before any work or any write, even with --force.

- an output inside the --lerobot folder (the dataset replaced it, after "wrote X");
- two outputs naming one path (--out X.npz --lerobot X.npz wrote X.npz, then failed);
- an output that is a file being read (--force overwrote the problem file), or an
  output folder holding one;
- a single file written inside an existing LeRobot dataset (it corrupted the dataset);
- handover --target NAME not on the held part, found only after the whole solve.

Each one: exit status 2, one line on stderr naming the clash, nothing written or changed.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from test_safe_writes import _run

ROOT = Path(__file__).resolve().parents[1]
P = ROOT / "problems"
CUBE = P / "pick_cube_into_bin.toml"
HANDOVER = P / "handover_usb_side_socket.toml"


def _tree(folder: Path) -> dict[str, bytes | str]:
    """Every entry under folder: a file's bytes, a link's target, a folder's name."""
    out: dict[str, bytes | str] = {}
    for dirpath, dirnames, filenames in os.walk(folder):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            key = str(p.relative_to(folder))
            if p.is_symlink():
                out[key] = "-> " + os.readlink(p)
            elif p.is_dir():
                out[key] = "folder"
            else:
                out[key] = p.read_bytes()
    return out


def _refused(argv: list[str], folder: Path, *words: str) -> str:
    """Run argv in folder: exit 2, one stderr line holding every word, and nothing in
    the folder written, changed or removed."""
    before = _tree(folder)
    rc, _out, err = _run(argv, folder)
    lines = [line for line in err.strip("\n").split("\n") if ": note: " not in line]
    assert rc == 2, (argv, rc, err[-2000:])
    assert "Traceback" not in err, err[-2000:]
    assert len(lines) == 1 and lines[0].startswith(f"planner {argv[0]}: error: "), err
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert _tree(folder) == before
    return lines[0]


def _dataset(folder: Path) -> Path:
    """folder/ds2: a LeRobot dataset from an earlier run (what --force may replace)."""
    ds = folder / "ds2"
    (ds / "meta").mkdir(parents=True)
    (ds / "data").mkdir()
    (ds / "meta" / "info.json").write_text('{"codebase_version": "v3.0"}\n')
    (ds / "data" / "file-000.parquet").write_bytes(b"PAR1 old episode")
    return ds


# ---------------------------------------------------------- finding 4: inside --lerobot


@pytest.mark.parametrize(
    "flag,name", [("--out", "a.json"), ("--plot", "p.png"), ("--rrd", "r.rrd")]
)
def test_an_output_inside_the_lerobot_folder_is_refused(tmp_path, flag, name):
    """--lerobot ds2 --out ds2/a.json --force printed 'wrote ds2/a.json', then replacing
    the dataset folder deleted it (exit 0)."""
    _dataset(tmp_path)
    argv = ["trajectory", str(CUBE), "--lerobot", "ds2", flag, f"ds2/{name}", "--force"]
    _refused(argv, tmp_path, flag, "--lerobot", f"ds2/{name}", "'ds2'", "inside")


def test_an_output_inside_a_new_lerobot_folder_is_refused(tmp_path):
    """Also when the dataset folder does not exist yet (the error named the missing
    folder, and once made, the run would delete the file)."""
    argv = ["trajectory", str(CUBE), "--lerobot", "new", "--out", "new/a.csv"]
    _refused(argv, tmp_path, "--out", "--lerobot", "inside")


# ------------------------------------------------------ finding 8: outputs naming one path


@pytest.mark.parametrize("flag,name", [("--out", "zz.npz"), ("--plot", "zz.png")])
def test_outputs_naming_one_path_are_refused(tmp_path, flag, name):
    """--out zz.npz --lerobot zz.npz wrote zz.npz, then said the dataset folder is a file
    and left it."""
    argv = ["trajectory", str(CUBE), flag, name, "--lerobot", name]
    _refused(argv, tmp_path, f"{flag} and --lerobot both name {name}")
    assert not (tmp_path / name).exists()


def test_an_output_inside_the_lerobot_folder_through_a_link_is_refused(tmp_path):
    """A symbolic link to the dataset folder is the folder: the file would go with it."""
    _dataset(tmp_path)
    os.symlink("ds2", tmp_path / "link")
    argv = ["trajectory", str(CUBE), "--lerobot", "ds2", "--out", "link/a.csv", "--force"]
    _refused(argv, tmp_path, "--out", "inside the --lerobot folder")


# ------------------------------------------------------ finding 9: an output that is an input


@pytest.mark.parametrize(
    "command,source,flag,name",
    [
        ("trajectory", CUBE, "--out", "pk.json"),
        ("trajectory", CUBE, "--plot", "pk.png"),
        ("handover", HANDOVER, "--trajectory", "hp.csv"),
        ("handover", HANDOVER, "--plot", "hp.png"),
    ],
)
def test_an_output_that_is_the_problem_file_is_refused(tmp_path, command, source, flag, name):
    """A problem file is read whatever its name: --out pk.json --force on a problem named
    pk.json replaced the problem with the trajectory."""
    shutil.copy(source, tmp_path / name)
    argv = [command, name, flag, name, "--force"]
    _refused(argv, tmp_path, flag, name, "problem file being read")


def test_an_output_linked_to_the_problem_file_is_refused(tmp_path):
    shutil.copy(CUBE, tmp_path / "cube.toml")
    os.symlink("cube.toml", tmp_path / "t.json")
    argv = ["trajectory", "cube.toml", "--out", "t.json", "--force"]
    _refused(argv, tmp_path, "--out", "problem file being read")


def test_an_output_that_is_the_limits_file_is_refused(tmp_path):
    (tmp_path / "limits.json").write_text('{"joints": {}}\n')
    argv = ["trajectory", str(CUBE), "--limits", "limits.json", "--out", "limits.json"]
    _refused(argv + ["--force"], tmp_path, "--out", "--limits file being read")


def test_a_dataset_folder_holding_the_problem_file_is_refused(tmp_path):
    """--lerobot ds --force, the problem file inside ds: replacing the folder deleted it."""
    ds = _dataset(tmp_path)
    shutil.copy(CUBE, ds / "cube.toml")
    argv = ["trajectory", "ds2/cube.toml", "--lerobot", "ds2", "--force"]
    _refused(argv, tmp_path, "--lerobot", "holds the problem file")


# -------------------------------------------- finding 9: a single file inside a dataset


@pytest.mark.parametrize(
    "argv",
    [
        ["trajectory", str(CUBE), "--out", "ds2/meta/info.json", "--force"],
        ["trajectory", str(CUBE), "--out", "ds2/data/t.csv"],
        ["trajectory", str(CUBE), "--plot", "ds2/meta/frames.png"],
        ["handover", str(HANDOVER), "--trajectory", "ds2/meta/both.csv"],
    ],
    ids=["info.json", "data", "plot", "handover"],
)
def test_a_file_inside_an_existing_dataset_is_refused(tmp_path, argv):
    """--out ds2/meta/info.json --force overwrote the dataset's info.json (exit 0): the
    dataset no longer loaded."""
    _dataset(tmp_path)
    _refused(argv, tmp_path, "inside the LeRobot dataset 'ds2'")


# ------------------------------------------ finding 15: handover --target before the solve


def test_handover_checks_the_target_before_the_solve(tmp_path, monkeypatch):
    """--target nope was reported after the whole solve (4.5 s, more with --samples)."""
    import planner.handover

    def solve(*args, **kwargs):
        raise AssertionError("the hand-over was solved before --target was checked")

    monkeypatch.setattr(planner.handover, "plan_handover", solve)
    argv = ["handover", str(HANDOVER), "--trajectory", "hx.csv", "--target", "nope"]
    _refused(argv, tmp_path, "--target 'nope'", "held part", "plug_in")
