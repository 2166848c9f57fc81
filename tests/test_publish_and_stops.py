"""Outputs are published without replacing anything unless --force, and a run that is asked
to stop (Ctrl-C, SIGTERM, SIGHUP) ends as stopped, leaving no temporary file.

- a file created while the run computes, a second run writing the same file at the same
  time, a dangling symbolic link: none is replaced (exit 2, one line); with --force a
  symbolic link is replaced itself, not written through;
- SIGTERM and SIGHUP at the moment the new file is published: exit 143 and 129, the old
  file kept, no temporary file, for every writer;
- a stop that Python swallows inside a ``__del__`` method (numba and llvmlite dispose of
  compiled types there) or that a library turns into its own error (CasADi's RuntimeError
  for a Ctrl-C inside IPOPT) still ends the run as stopped, with one line.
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
from test_safe_writes import OLD, _OsWith, _run, _writers

import planner.cli.describe as describe_module
import planner.io.files as files_module
from planner.errors import OutputExistsError
from planner.io import atomic_write

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    pytest.importorskip("pyarrow")
    from readme_data import write_mug_side_demo

    return write_mug_side_demo(tmp_path_factory.mktemp("demo"))


WRITERS = ["sweep.png", "map.png", "map.npz", "place.png", "diagnose.png", "t.csv"]


@pytest.mark.parametrize("name", WRITERS)
def test_a_file_created_meanwhile_is_not_replaced(name, demo, tmp_path, monkeypatch):
    """Another program writes the file after the start-up check: the run ends with the
    one-line 'exists' error (exit 2) and that file is untouched."""
    argv = _writers(demo)[name]
    target = tmp_path / name
    theirs = b"written meanwhile by another program\n"

    def link(src, dst):
        Path(dst).write_bytes(theirs)  # it appears just before the planner publishes
        return os.link(src, dst)

    monkeypatch.setattr(files_module, "os", _OsWith(link=link))
    rc, _, err = _run(argv, tmp_path)
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "exists; pass --force to replace it" in lines[0], err
    assert target.read_bytes() == theirs
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


def test_a_dangling_symbolic_link_is_not_replaced(tmp_path):
    link = tmp_path / "m.npz"
    os.symlink(tmp_path / "nowhere" / "x.npz", link)
    rc, _, err = _run(["map", "--step", "0.05", "--npz", "m.npz"], tmp_path)
    assert rc == 2 and "exists; pass --force" in err and len(err.strip().splitlines()) == 1
    assert link.is_symlink() and os.readlink(link) == str(tmp_path / "nowhere" / "x.npz")
    # and it is caught at the publish step too, not only by the start-up check
    with pytest.raises(OutputExistsError):
        atomic_write(link, b"new", force=False)
    assert link.is_symlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.npz"]


def test_force_replaces_a_symbolic_link_itself(tmp_path):
    real = tmp_path / "real.npz"
    real.write_bytes(OLD)
    os.symlink(real, tmp_path / "m.npz")
    rc, _, err = _run(["map", "--step", "0.05", "--npz", "m.npz", "--force"], tmp_path)
    assert rc == 0, err
    assert not (tmp_path / "m.npz").is_symlink()
    assert real.read_bytes() == OLD  # not written through the link
    with np.load(tmp_path / "m.npz") as z:
        assert "approach_error_deg" in z.files


def test_two_runs_writing_one_file_at_once_one_wins(tmp_path):
    """Both pass the start-up check; publishing lets only one of them have the name."""
    argv = [sys.executable, "-m", "planner", "map", "--step", "0.02", "--npz", "out.npz"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    procs = [
        subprocess.Popen(
            argv,
            cwd=tmp_path,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(2)
    ]
    results = [(p.wait(timeout=600), p.stderr.read()) for p in procs]
    codes = sorted(rc for rc, _ in results)
    assert codes == [0, 2], results
    loser = next(err for rc, err in results if rc == 2)
    assert "exists; pass --force to replace it" in loser and len(loser.strip().splitlines()) == 1
    with np.load(tmp_path / "out.npz") as z:
        assert z["approach_error_deg"].ndim == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.npz"]


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP], ids=["SIGTERM", "SIGHUP"])
@pytest.mark.parametrize("name", WRITERS)
def test_sigterm_and_sighup_at_publishing_leave_the_old_file(
    name, signum, demo, tmp_path, monkeypatch, request
):
    """The signal arrives as the new file is about to replace the old one (--force): exit
    128 + the signal, one line, the old file kept, no temporary file."""
    argv = _writers(demo)[name]
    target = tmp_path / name
    target.write_bytes(OLD)
    # under nohup (or a job started in the background) the signal is ignored, and the
    # planner rightly leaves it so: the test needs it delivered
    previous = signal.signal(signum, signal.SIG_DFL)
    request.addfinalizer(lambda: signal.signal(signum, previous))

    def stopped(*args, **kwargs):
        os.kill(os.getpid(), signum)
        time.sleep(1.0)  # the handler runs here, between bytecodes
        raise AssertionError("the signal did not stop the run")

    monkeypatch.setattr(files_module, "os", _OsWith(replace=stopped))
    rc, _, err = _run([*argv, "--force"], tmp_path)
    assert rc == 128 + signum, err
    lines = err.strip().splitlines()
    assert lines == [f"planner {argv[0]}: terminated ({signal.Signals(signum).name})"], err
    assert target.read_bytes() == OLD
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


def test_a_stop_while_the_temporary_file_is_made_is_held_back(tmp_path, monkeypatch):
    """SIGTERM inside mkstemp (the file exists, its name is not kept yet): held back until
    the name is kept, then the run stops and the file is removed."""
    import tempfile

    real = tempfile.mkstemp

    def mkstemp(*args, **kwargs):
        out = real(*args, **kwargs)
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.2)  # inside deferred_signals: noted, not raised
        return out

    monkeypatch.setattr(files_module.tempfile, "mkstemp", mkstemp)
    rc, _, err = _run(["map", "--step", "0.05", "--npz", "m.npz"], tmp_path)
    assert rc == 143 and err.strip() == "planner map: terminated (SIGTERM)", err
    assert list(tmp_path.iterdir()) == []


class _DisposedWithAStop:
    """What llvmlite's ObjectRef.__del__ does when Ctrl-C lands in it."""

    def __del__(self):
        raise KeyboardInterrupt


def test_a_stop_swallowed_in_a_finaliser_ends_the_run_as_interrupted(tmp_path, monkeypatch):
    def run(args):
        obj = _DisposedWithAStop()
        del obj  # Python: "Exception ignored in ... KeyboardInterrupt", and carries on
        time.sleep(0.2)  # the re-raised signal lands here
        return 0

    monkeypatch.setattr(describe_module, "run", run)
    rc, _, err = _run(["describe"], tmp_path)
    assert rc == 130, err
    assert err.strip().splitlines()[-1] == "planner describe: interrupted"
    assert "Traceback" not in err


def test_a_stop_a_library_turns_into_its_own_error_ends_as_stopped(tmp_path, monkeypatch):
    def run(args):
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1.0)
        except BaseException:  # what CasADi does with a stop inside IPOPT
            raise RuntimeError(
                "Error in Function::call for 'ball' [IpoptInterface]: KeyboardInterrupt"
            ) from None
        return 0

    monkeypatch.setattr(describe_module, "run", run)
    rc, _, err = _run(["describe"], tmp_path)
    assert rc == 143 and err.strip() == "planner describe: terminated (SIGTERM)", err
