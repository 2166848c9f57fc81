"""planner diagnose's input checks: a frozen observation.state, and outputs over inputs.

- An ``observation.state`` whose arm holds one pose in every frame of every episode while
  ``action`` moves it was not recorded: a one-line error saying how far the action moves;
  some such episodes among others: a warning naming them; a recording still in both: no
  word.
- ``--plot`` and ``--rrd`` never replace a file the command reads (the dataset, the task,
  the calibration, the limits), even with ``--force``.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pyarrow")

from lerobot_data import SO101_CALIBRATION, write_calibration  # noqa: E402

from planner import load_robot  # noqa: E402
from planner.cli import main  # noqa: E402
from planner.lerobot import LeRobotEpisode, motor_names, write_lerobot_dataset  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TASK = ROOT / "problems" / "mug_handle_sideways.toml"
FPS = 30
POSE = np.array([10.0, -35.0, 50.0, 40.0, -20.0])  # a reach [deg] (LeRobot degrees)


def _reach(n: int = 60, scale: float = 1.0) -> np.ndarray:
    """(n, 6) from home to ``scale`` * POSE, the gripper closing at the end."""
    s = np.linspace(0.0, 1.0, n)
    s = s * s * (3 - 2 * s)
    grip = np.concatenate([np.full(n - 15, 60.0), np.linspace(60.0, 5.0, 15)])
    return np.column_stack([np.outer(s, scale * POSE), grip])


def _write(path: Path, episodes: list[tuple[np.ndarray, np.ndarray]]) -> Path:
    robot = load_robot("so101")
    return write_lerobot_dataset(
        path,
        [LeRobotEpisode("grasp", action, state) for action, state in episodes],
        names=[f"{m}.pos" for m in motor_names(robot)],
        fps=FPS,
        robot_type="so_follower",
    )


def _err(argv, capsys) -> str:
    assert main(["diagnose", *argv]) == 2
    e = capsys.readouterr().err
    assert e.count("\n") == 1 and "Traceback" not in e, e
    return e


def _moves_deg(e: str) -> float:
    m = re.search(r"action moves up to (\d+) deg \((\w+) in episode (\d+)\)", e)
    assert m, e
    return float(m.group(1))


# ----------------------------------------------------------------- a frozen state


def test_a_state_of_zeros_while_the_action_moves_is_refused(tmp_path, capsys):
    episodes = [(_reach(60, s), np.zeros((60, 6))) for s in (0.6, 1.0, 0.8)]
    ds = _write(tmp_path / "zeros", episodes)
    e = _err([str(ds), "--task", str(TASK)], capsys)
    assert "observation.state does not move in any episode (all 0) while action moves" in e
    assert "(elbow_flex in episode 1)" in e  # the largest travel: its 50 deg, scale 1.0
    assert _moves_deg(e) == pytest.approx(50.0, abs=0.5)
    assert "was the state recorded" in e


def test_the_refusal_names_the_joint_that_moves_most(tmp_path, capsys):
    action = _reach(60)
    action[:, 4] = np.linspace(0.0, 132.0, 60)  # wrist_roll turns 132 deg
    ds = _write(tmp_path / "roll", [(action, np.zeros((60, 6)))])
    e = _err([str(ds), "--task", str(TASK)], capsys)
    assert _moves_deg(e) == pytest.approx(132.0, abs=0.5)
    assert "(wrist_roll in episode 0)" in e


def test_a_state_frozen_at_another_pose_is_refused_too(tmp_path, capsys):
    still = np.tile(np.concatenate([POSE, [30.0]]), (60, 1))
    ds = _write(tmp_path / "pose", [(_reach(60), still), (_reach(60, 0.5), still)])
    e = _err([str(ds), "--task", str(TASK)], capsys)
    assert "does not move in any episode (one pose in every frame)" in e


def test_a_recording_still_in_state_and_action_is_judged(tmp_path, capsys):
    still = np.tile(np.concatenate([POSE, [30.0]]), (60, 1))
    ds = _write(tmp_path / "still", [(still, still), (still, still)])
    assert main(["diagnose", str(ds), "--task", str(TASK), "--json"]) == 0
    cap = capsys.readouterr()
    assert "observation.state" not in cap.err
    assert len(json.loads(cap.out)["episodes"]) == 2


def test_an_action_that_moves_less_than_a_degree_is_not_flagged(tmp_path, capsys):
    state = np.tile(np.concatenate([POSE, [30.0]]), (60, 1))
    action = state.copy()
    action[:, 0] += np.linspace(0.0, 0.8, 60)  # a leader arm's noise
    ds = _write(tmp_path / "noise", [(action, state)])
    assert main(["diagnose", str(ds), "--task", str(TASK), "--json"]) == 0
    assert "observation.state" not in capsys.readouterr().err


def test_some_frozen_episodes_are_named_in_a_warning(tmp_path, capsys):
    real = _reach(60)
    frozen = np.zeros((60, 6))
    ds = _write(tmp_path / "some", [(real, real), (real, frozen), (real, real), (real, frozen)])
    assert main(["diagnose", str(ds), "--task", str(TASK), "--json"]) == 0
    cap = capsys.readouterr()
    assert len(json.loads(cap.out)["episodes"]) == 4
    lines = [ln for ln in cap.err.splitlines() if "holds one arm pose" in ln]
    assert len(lines) == 1, cap.err
    assert "planner diagnose: warning:" in lines[0]
    assert "in every frame of episodes 1, 3 while action moves up to" in lines[0]
    assert _moves_deg(lines[0]) == pytest.approx(50.0, abs=0.5)


# ----------------------------------------------------------------- outputs over inputs


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    real = _reach(60)
    return _write(tmp_path_factory.mktemp("real") / "ds", [(real, real)])


def _kept(path: Path, argv, capsys) -> str:
    before = path.read_bytes()
    e = _err(argv, capsys)
    assert path.read_bytes() == before
    return e


def test_plot_over_the_task_file_is_refused(dataset, tmp_path, capsys):
    task = tmp_path / "task.png"
    task.write_bytes(TASK.read_bytes())
    e = _kept(task, [str(dataset), "--task", str(task), "--plot", str(task), "--force"], capsys)
    assert f"--plot {str(task)!r} is the task file being read" in e
    assert "--force replaces outputs, never an input" in e


def test_plot_over_the_calibration_file_is_refused(dataset, tmp_path, capsys):
    cal = write_calibration(tmp_path / "cal.png", SO101_CALIBRATION)
    argv = [str(dataset), "--task", str(TASK), "--units", "degrees", "--calibration", str(cal)]
    e = _kept(cal, [*argv, "--plot", str(cal), "--force"], capsys)
    assert f"--plot {str(cal)!r} is the calibration file being read" in e


def test_plot_over_the_limits_file_is_refused(dataset, tmp_path, capsys):
    limits = tmp_path / "limits.png"
    limits.write_text("{}")
    argv = [str(dataset), "--task", str(TASK), "--limits", str(limits)]
    e = _kept(limits, [*argv, "--plot", str(limits), "--force"], capsys)
    assert "is the --limits file being read" in e


def test_rrd_over_the_task_file_or_the_dataset_is_refused(dataset, tmp_path, capsys):
    task = tmp_path / "task.rrd"
    task.write_bytes(TASK.read_bytes())
    e = _kept(task, [str(dataset), "--task", str(task), "--rrd", str(task), "--force"], capsys)
    assert f"--rrd {str(task)!r} is the task file being read" in e
    e = _err([str(dataset), "--task", str(TASK), "--rrd", str(dataset), "--force"], capsys)
    assert f"--rrd {str(dataset)!r} is the dataset being read" in e


def test_outputs_elsewhere_are_written(dataset, tmp_path, capsys):
    plot = tmp_path / "d.png"
    assert main(["diagnose", str(dataset), "--task", str(TASK), "--plot", str(plot)]) == 0
    assert plot.read_bytes()[:4] == b"\x89PNG"
