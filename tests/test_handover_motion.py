"""Both arms' motion for a hand-over: planned one arm at a time, replayed per phase and in
the two-arm model, exported with LeRobot's bimanual names."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from planner.cli import main
from planner.errors import InputError
from planner.handover import handover_setup, plan_handover
from planner.handover.motion import plan_handover_motion, write_handover_motion
from planner.problem import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
NAMES = ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll", "gripper")


@pytest.fixture(scope="module")
def motion():
    setup = handover_setup(load_problem(PROBLEMS / "handover_usb_side_socket.toml"))
    plan = plan_handover(setup, samples=0)
    return setup, plan, plan_handover_motion(setup, plan)


def test_motion_passes_every_check(motion):
    _, plan, m = motion
    assert m.passed, m.failures
    for rep in (m.helper_report, m.working_report):
        assert rep.passed
        assert rep.approach_max_lateral_deviation_m <= 1e-3
        assert rep.min_clearance_m >= 5e-3
        assert rep.max_speed_ratio <= 1.0 + 1e-9
    assert m.arm_clearance_m >= 5e-3


def test_motion_starts_at_the_start_and_ends_at_the_plan(motion):
    setup, plan, m = motion
    assert np.allclose(m.helper_q[0], plan.q_helper_start, atol=1e-9)
    k = int(np.flatnonzero(m.phase == "working")[0])
    assert np.allclose(m.helper_q[k:], plan.q_helper, atol=1e-6)  # holds still
    assert np.abs(m.working_q[:k] - m.working_q[0]).max() == 0.0  # waits
    assert np.allclose(m.working_q[-1], plan.targets[0].q, atol=1e-3)
    assert np.all(np.diff(m.timestamp) > 0)


def test_export_has_bimanual_names(motion, tmp_path):
    _, _, m = motion
    cols = [f"{s}_{n}.pos" for s in ("left", "right") for n in NAMES]
    assert list(m.columns) == ["timestamp", "frame_index", *cols]
    write_handover_motion(m, tmp_path / "a.csv")
    with open(tmp_path / "a.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == [*m.columns, "phase"]
    assert len(rows) == len(m.timestamp) + 1
    got = np.array([[float(v) for v in r[:-1]] for r in rows[1:]])
    assert np.allclose(got, m.matrix(), atol=1e-6)
    write_handover_motion(m, tmp_path / "a.json")
    doc = json.loads((tmp_path / "a.json").read_text())
    assert doc["columns"] == list(m.columns) and doc["robot_type"] == "bi_so_follower"
    assert doc["validation"]["passed"] is True
    write_handover_motion(m, tmp_path / "a.npz")
    z = np.load(tmp_path / "a.npz")
    assert np.allclose(z["left_shoulder_pan_pos"], m.matrix()[:, 2])
    # the file says its units, columns and rate (a reader had to guess degrees)
    assert "degrees" in str(z["units"]) and "degrees" in doc["units"]
    assert list(z["columns"]) == list(m.columns)
    assert float(z["fps"]) == pytest.approx(m.fps, abs=1e-12)
    with pytest.raises(InputError):
        write_handover_motion(m, tmp_path / "a.csv")  # exists, no force
    with pytest.raises(InputError):
        write_handover_motion(m, tmp_path / "a.txt")


def test_unknown_target_is_an_error(motion):
    setup, plan, _ = motion
    with pytest.raises(InputError, match="not a target on the held part"):
        plan_handover_motion(setup, plan, "nope")


def test_cli_trajectory_and_json(tmp_path, capsys):
    out = tmp_path / "m.csv"
    f = str(PROBLEMS / "handover_usb_side_socket.toml")
    assert main(["handover", f, "--samples", "0", "--trajectory", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["trajectory"]["passed"] is True and out.exists()
    for argv in (
        ["--trajectory", str(tmp_path / "m.txt")],
        ["--trajectory", str(tmp_path / "n.csv"), "--fps", "0"],
    ):
        assert main(["handover", f, *argv]) == 2
        assert capsys.readouterr().err.count("\n") == 1
    infeasible = str(PROBLEMS / "handover_out_of_reach.toml")
    assert main(["handover", infeasible, "--trajectory", str(tmp_path / "o.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "out of the helper's reach" in err
