"""Demonstration diagnosis: grasp moments, demonstrated approaches, verdicts, planner diagnose."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("pyarrow")

from lerobot_data import (  # noqa: E402
    pan_axis_point,
    radial_axis,
    smooth_random_episodes,
    target_episodes,
    turn_about_z,
    write_dataset,
)

from planner.approach import ApproachSet  # noqa: E402
from planner.cli import main  # noqa: E402
from planner.cli.diagnose import parse_episodes  # noqa: E402
from planner.errors import InputError  # noqa: E402
from planner.lerobot import read_dataset  # noqa: E402
from planner.lerobot.diagnosis import detect_grasp, diagnose_dataset  # noqa: E402

GRASP_FRAMES = 2  # the acceptance: grasp frame within 2 frames
APPROACH_DEG = 0.1  # and the demonstrated approach error within 0.1 deg


def _tilt(a: np.ndarray, deg: float) -> np.ndarray:
    """``a`` (horizontal) tilted down by ``deg``."""
    t = math.radians(deg)
    return np.array([a[0] * math.cos(t), a[1] * math.cos(t), -math.sin(t)])


def _task(path, point, axis, tol_deg=3.0, tol_mm=5.0, robot="so101"):
    def vec(v):
        return "[" + ", ".join(repr(float(x)) for x in v) + "]"

    path.write_text(
        f'robot = "{robot}"\n\n[[targets]]\nname = "grasp"\npoint = {vec(point)}\n'
        f'approach = {{ kind = "axis_free_roll", axis = {vec(axis)} }}\n'
        f"tolerance_deg = {tol_deg}\ntolerance_mm = {tol_mm}\n"
    )
    return path


@pytest.fixture(scope="module")
def scenes(so101, tmp_path_factory):
    """Two datasets at one task point 0.30 m out and 0.15 m up:

    - infeasible: the task asks for a horizontal approach 30 deg off radial; the human
      compensates with the radial one (and once tilted 5 deg), once grasps 40 mm aside;
    - feasible: the task asks for the radial approach; demonstrations on it, tilted 1.5 deg
      (fine), tilted 15 deg (a missed feasible approach) and 40 mm aside.
    """
    c = pan_axis_point(so101)
    point = np.array([c[0] + 0.30, c[1] + 0.0, 0.15])
    radial = radial_axis(so101, point)
    aside = np.array([0.0, 0.04, 0.0])
    out = {}
    specs = {
        "infeasible": (
            turn_about_z(radial, 30.0),
            [
                (radial, None, "compensating"),
                (_tilt(radial, 5.0), None, "compensating"),
                (None, aside, "off-target"),
                (radial, None, "compensating"),
            ],
        ),
        "feasible": (
            radial,
            [
                (radial, None, "fine"),
                (_tilt(radial, 1.5), None, "fine"),
                (_tilt(radial, 15.0), None, "off-target"),
                (None, aside, "off-target"),
            ],
        ),
    }
    base = tmp_path_factory.mktemp("diagnose")
    for k, (required, demos) in specs.items():
        episodes, truths = target_episodes(
            so101, point, required, demos, n_approach=[40, 33, 52, 45], noise_deg=0.05, seed=3
        )
        root = write_dataset(base / k, so101, episodes, frames_per_file=120)
        task = _task(base / f"{k}.toml", point, required)
        out[k] = (root, task, truths, point, required)
    return out


@pytest.mark.parametrize("scene", ["infeasible", "feasible"])
def test_diagnose_json_meets_the_acceptance(scenes, scene, capsys):
    root, task, truths, _, _ = scenes[scene]
    assert main(["diagnose", str(root), "--task", str(task), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["robot"] == "so101" and out["target"] == "grasp" and out["units"] == "degrees"
    assert len(out["episodes"]) == len(truths)
    for e, t in zip(out["episodes"], truths, strict=True):
        assert e["detection"] == "gripper"
        assert abs(e["grasp_frame"] - t.grasp_frame) <= GRASP_FRAMES
        assert abs(e["approach_error_deg"] - t.approach_error_deg) <= APPROACH_DEG
        assert e["verdict"] == t.label, e["reason"]
    labels = [t.label for t in truths]
    assert out["summary"]["compensating"] == labels.count("compensating")
    assert out["summary"]["fine"] == labels.count("fine")
    if scene == "infeasible":
        # the best exact-position approach at that point, certified (reference: 28.2 deg
        # for the weighted problem, so the exact-position optimum is at least that)
        assert 28.0 < out["certified_bound_deg"] <= out["best_error_deg"] < 30.0
        assert "more demonstrations will not help" in out["summary"]["text"]
    else:
        assert out["best_error_deg"] < 0.01


def test_diagnose_table_episodes_and_plot(scenes, tmp_path, capsys):
    root, task, truths, _, _ = scenes["infeasible"]
    plot = tmp_path / "d.png"
    assert (
        main(
            ["diagnose", str(root), "--task", str(task), "--episodes", "0,2-3", "--plot", str(plot)]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "compensating" in text and "off-target" in text and "certified" in text
    assert plot.stat().st_size > 1000 and plot.read_bytes()[:4] == b"\x89PNG"


def test_diagnose_api_on_a_lekiwi(lekiwi, tmp_path):
    c = pan_axis_point(lekiwi)
    point = np.array([c[0] + 0.28, c[1] - 0.05, 0.12])
    radial = radial_axis(lekiwi, point)
    required = turn_about_z(radial, 40.0)
    episodes, truths = target_episodes(lekiwi, point, required, [(radial, None, "compensating")])
    ds = read_dataset(write_dataset(tmp_path / "kiwi", lekiwi, episodes), lekiwi)
    d = diagnose_dataset(lekiwi, ds, point, ApproachSet.free_roll(required), 5.0, 5.0)
    (e,) = d.episodes
    assert e.verdict == "compensating" and e.grasp_frame == truths[0].grasp_frame
    assert e.approach_error_deg == pytest.approx(truths[0].approach_error_deg, abs=1e-3)
    assert d.to_dict()["summary"]["compensating"] == 1


def test_detect_grasp():
    n = 61
    t = np.linspace(0, 1, n)
    target = np.array([0.3, 0.0, 0.1])
    positions = target + np.outer(np.abs(t - 0.5), [0.2, 0.0, 0.0])  # nearest at frame 30
    g = np.full(n, 70.0)
    g[41:47] = np.linspace(70, 10, 6)
    g[47:] = 10.0
    m = detect_grasp(positions, target, g)
    assert (m.index, m.method) == (
        41,
        "gripper",
    )  # g[41] is the last open frame and m.closing == pytest.approx(60.0)
    # closing upwards when told so
    assert detect_grasp(positions, target, 100.0 - g, closes="up").index == 41
    # no closing (or one too small): the frame nearest the target
    assert detect_grasp(positions, target, np.full(n, 50.0)).method == "nearest"
    assert detect_grasp(positions, target, None).index == 30
    small = np.full(n, 50.0)
    small[40:] = 45.0
    assert detect_grasp(positions, target, small).method == "nearest"
    # two closings of the same size: the one nearer the target
    two = np.full(n, 70.0)
    two[6:12] = np.linspace(70, 10, 6)
    two[12:20] = np.linspace(10, 70, 8)
    two[31:37] = np.linspace(70, 10, 6)
    two[37:] = 10.0
    assert detect_grasp(positions, target, two).index == 31
    with pytest.raises(InputError, match="'down' or 'up'"):
        detect_grasp(positions, target, g, closes="sideways")


def test_parse_episodes():
    assert parse_episodes(None) is None
    assert parse_episodes("0,3,7") == [0, 3, 7]
    assert parse_episodes("2-4,0") == [0, 2, 3, 4]
    for bad in ("a", "3-1", "1,,2", "-2"):
        with pytest.raises(InputError, match="--episodes"):
            parse_episodes(bad)


def test_diagnose_bad_input(scenes, so101, tmp_path, capsys):
    root, task, _, point, required = scenes["feasible"]

    def err(*argv: str) -> str:
        assert main(["diagnose", *argv]) == 2
        e = capsys.readouterr().err
        assert e.count("\n") == 1, e
        return e

    assert "is for robot 'so101' but the command names 'koch'" in err(
        str(root), "--task", str(task), "--robot", "koch"
    )
    assert "meta/info.json is missing" in err(str(tmp_path), "--task", str(task))
    assert "no episode 9" in err(str(root), "--task", str(task), "--episodes", "1,9")
    two = task.read_text() + task.read_text().split("\n", 1)[1].replace(
        'name = "grasp"', 'name = "other"'
    )
    (tmp_path / "two.toml").write_text(two)
    assert "choose one with --target: grasp, other" in err(
        str(root), "--task", str(tmp_path / "two.toml")
    )
    assert "no target 'x'" in err(str(root), "--task", str(tmp_path / "two.toml"), "--target", "x")
    kiwi = write_dataset(tmp_path / "kiwi", so101, smooth_random_episodes(so101, 1, 5), names=None)
    lekiwi_task = _task(tmp_path / "k.toml", point, required, robot="lekiwi")
    assert "recorded with robot_type 'so_follower' (so101 or so100) but the task is for " in err(
        str(kiwi), "--task", str(lekiwi_task)
    )
    assert "use --robot so101 or so100" in err(
        str(kiwi), "--task", str(lekiwi_task), "--robot", "lekiwi"
    )
    assert "expected a .png" in err(
        str(root), "--task", str(task), "--plot", str(tmp_path / "d.jpg")
    )
