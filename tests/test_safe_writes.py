"""Files are written safely: every output goes to a temporary file in the target folder,
flushed, then renamed into place, so an interrupted run leaves the old file or a complete
new one, never a part, and no temporary file behind.

- every writer (plots of sweep, map, place, base, diagnose and trajectory; map --npz;
  trajectory --out .csv/.json/.npz) interrupted at the last moment (Ctrl-C while the new
  bytes are being moved into place) keeps the old file and leaves nothing else;
- a real SIGINT sent to ``planner map --npz out.npz --force`` at many moments of a run over
  an existing out.npz: the file is the old one or byte for byte the one a complete run
  writes;
- an existing output is replaced only with --force, the same flag on every subcommand, and
  a new file gets the usual permissions (not mkstemp's 0600).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from fuzzing import run_cli

import planner.io.files as files_module

ROOT = Path(__file__).resolve().parents[1]
P = ROOT / "problems"
OLD = b"the old file\n"


class _OsWith:
    """The os module as planner.io.files sees it, with some functions replaced (patching
    os itself would reach every library that renames files, numba's cache among them)."""

    def __init__(self, **replaced):
        self._replaced = replaced

    def __getattr__(self, name):
        return self._replaced[name] if name in self._replaced else getattr(os, name)


_run = run_cli


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    pytest.importorskip("pyarrow")
    from readme_data import write_mug_side_demo

    return write_mug_side_demo(tmp_path_factory.mktemp("demo"))


def _writers(demo) -> dict[str, list[str]]:
    dataset, task = demo
    cube = str(P / "pick_cube_into_bin.toml")
    return {
        "sweep.png": [
            "sweep",
            "--target",
            "0.3388",
            "0",
            "0.15",
            "--offsets",
            "0",
            "30",
            "--plot",
            "sweep.png",
        ],
        "map.png": ["map", "--step", "0.02", "--plot", "map.png"],
        "map.npz": ["map", "--step", "0.02", "--npz", "map.npz"],
        "place.png": ["place", str(P / "fix_turntable_mug_sideways.toml"), "--plot", "place.png"],
        "base.png": [
            "base",
            str(P / "fix_lekiwi_valve.toml"),
            "--samples",
            "200",
            "--plot",
            "base.png",
        ],
        "diagnose.png": ["diagnose", str(dataset), "--task", str(task), "--plot", "diagnose.png"],
        "frames.png": ["trajectory", cube, "--plot", "frames.png"],
        "t.csv": ["trajectory", cube, "--out", "t.csv"],
        "t.json": ["trajectory", cube, "--out", "t.json"],
        "t.npz": ["trajectory", cube, "--out", "t.npz"],
    }


OUTPUTS = list(_writers((Path("d"), Path("t"))))


@pytest.mark.parametrize("name", OUTPUTS)
def test_an_interrupted_writer_keeps_the_old_file(name, demo, tmp_path, monkeypatch):
    """Ctrl-C at the moment the new file would replace the old one: exit 130, the old file
    is untouched, no temporary file is left; without the interruption the same command
    replaces it (with --force) with a complete file."""
    argv = _writers(demo)[name]
    target = tmp_path / name
    target.write_bytes(OLD)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    with monkeypatch.context() as m:
        m.setattr(files_module, "os", _OsWith(replace=interrupted, link=interrupted))
        rc, _, err = _run([*argv, "--force"], tmp_path)
    assert rc == 130, err
    assert err.strip().endswith("interrupted")
    assert target.read_bytes() == OLD
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]

    rc, _, err = _run([*argv, "--force"], tmp_path)
    assert rc in (0, 1), err  # 1: a trajectory whose replay finds a failure (documented)
    new = target.read_bytes()
    assert new != OLD and len(new) > 100
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]
    if name.endswith(".npz"):
        with np.load(target) as z:
            assert len(z.files) >= 3
    if name.endswith(".png"):
        assert new.startswith(b"\x89PNG\r\n\x1a\n")


@pytest.mark.parametrize("name", OUTPUTS)
def test_an_existing_output_is_replaced_only_with_force(name, demo, tmp_path):
    """Without --force an existing file is a one-line error (exit 2), before any work."""
    argv = _writers(demo)[name]
    target = tmp_path / name
    target.write_bytes(OLD)
    rc, _, err = _run(argv, tmp_path)
    assert rc == 2
    lines = err.strip().split("\n")
    assert len(lines) == 1 and "exists; pass --force to replace it" in lines[0], err
    assert target.read_bytes() == OLD


def test_a_failed_write_leaves_no_temporary_file(tmp_path, monkeypatch):
    """The bytes cannot be flushed (a full disk, say): the error propagates, the old file
    stays, and the temporary file is removed."""
    target = tmp_path / "out.csv"
    target.write_bytes(OLD)

    def full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(files_module, "os", _OsWith(fsync=full))
    with pytest.raises(OSError, match="No space left"):
        files_module.atomic_write(target, b"new", force=True)
    assert target.read_bytes() == OLD
    assert [p.name for p in tmp_path.iterdir()] == ["out.csv"]
    rc, _, err = _run(
        ["map", "--step", "0.05", "--npz", str(tmp_path / "m.npz")], tmp_path
    )  # the CLI: one line, exit 2
    assert rc == 2 and "No space left on device" in err and len(err.strip().split("\n")) == 1


def test_new_files_get_the_usual_permissions(tmp_path):
    """A new output is 0666 less the umask (mkstemp alone would leave 0600)."""
    umask = os.umask(0o022)
    try:
        rc, _, err = _run(["map", "--step", "0.05", "--npz", "m.npz", "--plot", "m.png"], tmp_path)
    finally:
        os.umask(umask)
    assert rc == 0, err
    for name in ("m.npz", "m.png"):
        assert (tmp_path / name).stat().st_mode & 0o777 == 0o644


# --------------------------------------------------------------- SIGINT, for real

MAP = ["map", "--mode", "weighted", "--step", "0.01", "--npz", "out.npz", "--force"]


def _planner(argv, cwd):
    return subprocess.Popen(
        [sys.executable, "-m", "planner", *argv],
        cwd=cwd,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.mark.slow
def test_sigint_during_a_large_map_leaves_the_old_or_the_new_file(tmp_path):
    """SIGINT at moments spread over a whole run (startup, the computation, the write) of
    a 46 x 51-cell weighted map over an existing out.npz: exit 130 (interrupted; -2 while
    Python is still starting, before the planner's handler exists) or 0 (done), and the
    file is byte for byte the old one or the one a complete run writes."""
    ref = tmp_path / "ref"
    ref.mkdir()
    t0 = time.perf_counter()
    done = _planner(MAP, ref)
    assert done.wait(timeout=900) == 0, done.stderr.read()
    duration = time.perf_counter() - t0
    new = (ref / "out.npz").read_bytes()
    old_dir = tmp_path / "old"
    old_dir.mkdir()
    assert _planner(["map", "--step", "0.05", "--npz", "out.npz"], old_dir).wait(timeout=900) == 0
    old = (old_dir / "out.npz").read_bytes()
    assert old != new
    outcomes = []
    # the last run gets its SIGINT only once it has ended (a loaded machine can make a
    # run slower than the reference one): its file is the new one
    for i, fraction in enumerate([*np.linspace(0.05, 1.1, 7), None]):
        d = tmp_path / f"run{i}"
        d.mkdir()
        (d / "out.npz").write_bytes(old)
        proc = _planner(MAP, d)
        if fraction is None:
            proc.wait(timeout=900)
        else:
            time.sleep(fraction * duration)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=900)
        # 1 with "Fatal Python error": Python itself was still starting (reading its site
        # packages), before any of the planner's code ran
        python_starting = proc.returncode == 1 and "Fatal Python error: init_import_site" in err
        assert proc.returncode in (0, 130, -signal.SIGINT) or python_starting, (
            proc.returncode,
            err[-2000:],
        )
        got = (d / "out.npz").read_bytes()
        assert got in (old, new), f"a partial file after SIGINT at {fraction} of the run"
        assert sorted(p.name for p in d.iterdir()) == ["out.npz"], "a temporary file left"
        outcomes.append((proc.returncode, got == new))
    assert any(rc == 130 for rc, _ in outcomes), outcomes  # some landed in the computation
    assert any(is_new for _, is_new in outcomes), outcomes  # and the late ones let it finish


def test_ctrl_c_during_the_package_imports_waits_for_them():
    """A SIGINT inside deferred_interrupt (the block planner/__init__.py imports its
    compiled dependencies in) does not interrupt the block; it is raised as
    KeyboardInterrupt when the block is done, and Python's handler is back afterwards."""
    from planner._startup import deferred_interrupt

    finished = False
    with pytest.raises(KeyboardInterrupt):
        with deferred_interrupt():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # the handler runs between bytecodes
            finished = True
    assert finished
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    with deferred_interrupt():  # no signal: nothing raised
        pass
