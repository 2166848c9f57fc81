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
        assert 28.0 < out["lower_bound_deg"] <= out["exact_error_deg"] < 30.0
        assert "more demonstrations will not help" in out["summary"]["text"]
    else:
        assert out["exact_error_deg"] < 0.01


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
    assert "take the robot so101 or so100" in err(
        str(kiwi), "--task", str(lekiwi_task), "--robot", "lekiwi"
    )
    assert "unknown file type '.jpg'; use one of .png" in err(
        str(root), "--task", str(task), "--plot", str(tmp_path / "d.jpg")
    )


# --------------------------------------------------------------------------- lerobot's layouts


@pytest.fixture(scope="module")
def feasible(scenes):
    """The feasible scene's episodes (built once) and its task."""
    root, task, truths, point, required = scenes["feasible"]
    return task, truths, point, required


def _episodes(robot, point, required, n=(40, 33, 52, 45)):
    aside = np.array([0.0, 0.04, 0.0])
    demos = [
        (required, None, "fine"),
        (_tilt(required, 1.5), None, "fine"),
        (_tilt(required, 15.0), None, "off-target"),
        (None, aside, "off-target"),
    ]
    return target_episodes(
        robot, point, required, demos, n_approach=list(n), noise_deg=0.05, seed=3
    )


def _verdicts(argv, capsys) -> dict:
    assert main(["diagnose", *argv, "--json"]) == 0, capsys.readouterr().err
    return json.loads(capsys.readouterr().out)


def _err(argv, capsys) -> str:
    assert main(["diagnose", *argv]) == 2
    e = capsys.readouterr().err
    assert e.count("\n") == 1 and "Traceback" not in e, e
    return e


def _exact(out: dict, truths) -> None:
    assert [e["verdict"] for e in out["episodes"]] == [t.label for t in truths]
    for e, t in zip(out["episodes"], truths, strict=True):
        assert abs(e["grasp_frame"] - t.grasp_frame) <= GRASP_FRAMES
        assert abs(e["approach_error_deg"] - t.approach_error_deg) <= APPROACH_DEG


@pytest.fixture(scope="module")
def layouts(so101, tmp_path_factory):
    """One set of episodes (the feasible task), written as lerobot 0.3.x and 0.4.x do, in
    both unit modes (range_m100_100 with the SO-101 calibration)."""
    from lerobot_data import SO101_CALIBRATION, write_calibration

    from planner.lerobot import LeRobotUnits

    base = tmp_path_factory.mktemp("layouts")
    c = pan_axis_point(so101)
    point = np.array([c[0] + 0.30, c[1], 0.15])
    required = radial_axis(so101, point)
    episodes, truths = _episodes(so101, point, required)
    cal = write_calibration(base / "so101.json", SO101_CALIBRATION)
    deg = LeRobotUnits.for_robot(so101, "degrees")
    rng = LeRobotUnits.for_robot(so101, "range_m100_100", cal)
    out = {"task": _task(base / "task.toml", point, required), "truths": truths, "cal": cal}
    for name, kw in {
        "v21_deg": {"layout": "v2.1", "units": deg},
        "v21_range": {"layout": "v2.1", "units": rng},
        "v21_servo_deg": {"layout": "v2.1", "units": deg, "servo_steps": True},
        "v30_range_040": {"layout": "v3.0", "units": rng, "robot_type": "so101_follower"},
        "v30_deg_044": {"layout": "v3.0", "units": deg},
        "v30_koch": {"layout": "v3.0", "units": deg, "robot_type": "koch_follower"},
        "v30_so100": {"layout": "v3.0", "units": deg, "robot_type": "so100_follower"},
    }.items():
        out[name] = write_dataset(base / name, so101, episodes, frames_per_file=100, **kw)
    return out


def test_v21_so_dataset_without_units_is_refused(layouts, capsys):
    task = str(layouts["task"])
    for name in ("v21_deg", "v21_range"):
        e = _err([str(layouts[name]), "--task", task], capsys)
        assert "a so101_follower dataset (v2.1) holds the arm joints in -100..100 by default" in e
        assert "lerobot 0.3.x to 0.4.2 record the SO arms in -100..100 unless use_degrees=true" in e
        assert "--units range_m100_100 --calibration FILE" in e and "--units degrees" in e
    # the same refusal for v3.0 datasets of lerobot 0.4.0-0.4.2 (so101_follower, -100..100)
    assert "(v3.0) holds the arm joints in -100..100" in _err(
        [str(layouts["v30_range_040"]), "--task", task], capsys
    )


@pytest.mark.parametrize(
    ("name", "argv", "units", "basis"),
    [
        ("v21_deg", ["--units", "degrees"], "degrees", "given (--units)"),
        (
            "v21_range",
            ["--units", "range_m100_100", "--calibration", "CAL"],
            "range_m100_100",
            "given",
        ),
        ("v21_servo_deg", [], "degrees", "sits on the degree mode's servo step"),
        ("v30_range_040", ["--calibration", "CAL"], "range_m100_100", "default of so101_follower"),
        ("v30_deg_044", [], "degrees", "default of so_follower from lerobot 0.4.4 on"),
    ],
)
def test_both_unit_modes_in_both_layouts(layouts, name, argv, units, basis, capsys):
    argv = [str(layouts["cal"]) if a == "CAL" else a for a in argv]
    out = _verdicts([str(layouts[name]), "--task", str(layouts["task"]), *argv], capsys)
    assert out["units"] == units and basis in out["units_basis"]
    _exact(out, layouts["truths"])


def test_values_beyond_100_are_degrees(layouts, so101, tmp_path, capsys):
    task = str(layouts["task"])
    wide = smooth_random_episodes(so101, 2, 200, seed=4)  # joints swing beyond +-100 deg
    root = write_dataset(tmp_path / "wide", so101, wide, layout="v2.1")
    peak = max(float(np.abs(np.degrees(e.q)).max()) for e in wide)
    assert peak > 110.0
    out = _verdicts([str(root), "--task", task], capsys)
    assert out["units"] == "degrees" and out["units_basis"].startswith(
        f"arm values reach {peak:.1f}"
    )
    # read as -100..100 they would be out of that mode's range: refused
    e = _err(
        [
            str(root),
            "--task",
            task,
            "--units",
            "range_m100_100",
            "--calibration",
            str(layouts["cal"]),
        ],
        capsys,
    )
    assert f"arm values reach {peak:.1f}, beyond -100..100: they are not range_m100_100" in e


def test_robot_types_of_each_arm(layouts, so101, tmp_path, capsys):
    task = str(layouts["task"])
    e = _err([str(layouts["v30_koch"]), "--task", task], capsys)
    assert "recorded with robot_type 'koch_follower' (koch) but the task is for 'so101'" in e
    assert "--robot so101 if the dataset's robot_type is wrong" in e
    _exact(
        _verdicts(
            [str(layouts["v30_koch"]), "--task", task, "--robot", "so101", "--units", "degrees"],
            capsys,
        ),
        layouts["truths"],
    )
    assert "(so100) but the task is for 'so101'" in _err(
        [str(layouts["v30_so100"]), "--task", task], capsys
    )
    # so_follower is either SO arm
    so100_task = tmp_path / "so100.toml"
    so100_task.write_text(layouts["task"].read_text().replace('robot = "so101"', 'robot = "so100"'))
    assert main(["diagnose", str(layouts["v30_deg_044"]), "--task", str(so100_task), "--json"]) == 0
    capsys.readouterr()
    # LeKiwi: -100..100 before lerobot 0.6, degrees after: say which
    from lerobot_data import EpisodeData

    lekiwi = load_robot_cached("lekiwi")
    small = [EpisodeData(0.3 * e.q, e.gripper) for e in smooth_random_episodes(lekiwi, 1, 40)]
    kiwi = write_dataset(tmp_path / "kiwi", lekiwi, small)  # within +-100: nothing proves it
    kiwi_task = _task(tmp_path / "k.toml", [0.3, 0.0, 0.1], [1.0, 0.0, 0.0], robot="lekiwi")
    e = _err([str(kiwi), "--task", str(kiwi_task)], capsys)
    assert "cannot tell the arm joints' units of a lekiwi_client dataset (v3.0)" in e
    assert "lerobot before 0.6 records LeKiwi in -100..100" in e


def _with_robot_type(src, dst, robot_type):
    """A copy of dataset ``src`` whose info.json gives ``robot_type`` (None: null)."""
    import shutil

    shutil.copytree(src, dst)
    info = json.loads((dst / "meta/info.json").read_text())
    info["robot_type"] = robot_type
    (dst / "meta/info.json").write_text(json.dumps(info, indent=4))
    return dst


def test_unknown_robot_type_is_an_error_naming_the_known_ones(layouts, tmp_path, capsys):
    task = str(layouts["task"])
    src = layouts["v30_deg_044"]
    for robot_type, hint in (
        ("so10_follower", " (did you mean 'so101_follower'?)"),
        ("SO101_Follower", " (did you mean 'so101_follower'?)"),
        ("franka_panda", ""),
    ):
        d = _with_robot_type(src, tmp_path / robot_type, robot_type)
        for units in ([], ["--units", "degrees"]):  # refused before the units are sought
            e = _err([str(d), "--task", task, *units], capsys)
            assert e.startswith(
                f"planner diagnose: error: {d}: info.json's robot_type {robot_type!r} is not "
                f"a LeRobot robot type of these arms{hint}; they are: so_follower, "
                "so101_follower, so100_follower, bi_so_follower, bi_so100_follower, "
                "koch_follower, lekiwi, lekiwi_client, so100, so101, koch, koch_bimanual, "
                "so_leader, so101_leader, so100_leader, koch_leader, bi_so_leader, "
                "bi_so100_leader; fix it in meta/info.json, or pass --robot so101 if the "
                "dataset is the task's so101\n"
            ), e
        # naming the robot overrides it, and the verdicts are the real ones
        out = _verdicts([str(d), "--task", task, "--robot", "so101", "--units", "degrees"], capsys)
        assert out["robot_type"] == robot_type and out["units"] == "degrees"
        _exact(out, layouts["truths"])
        # its units are still to be given: no default is guessed for an unknown type
        e = _err([str(d), "--task", task, "--robot", "so101"], capsys)
        assert f"robot_type {robot_type!r}: the planner knows no default for it" in e
    d = _with_robot_type(src, tmp_path / "number", 101)
    e = _err([str(d), "--task", task], capsys)
    assert "meta/info.json: robot_type must be a string or null, got 101" in e


@pytest.mark.parametrize(
    ("robot_type", "layout"),
    [
        ("so_follower", "v3.0"),
        ("so101_follower", "v3.0"),
        ("so101_follower", "v2.1"),
        ("so101_leader", "v3.0"),
        ("so_leader", "v3.0"),
        ("so101", "v2.1"),  # lerobot before 0.3
        ("unknown", "v3.0"),  # lerobot's word for no robot
        (None, "v2.1"),
    ],
)
def test_robot_types_lerobot_writes_for_the_arm_are_accepted(
    layouts, robot_type, layout, tmp_path, capsys
):
    task = str(layouts["task"])
    src = layouts["v30_deg_044" if layout == "v3.0" else "v21_deg"]
    d = _with_robot_type(src, tmp_path / "ds", robot_type)
    out = _verdicts([str(d), "--task", task, "--units", "degrees"], capsys)
    assert out["robot_type"] == robot_type
    _exact(out, layouts["truths"])


def test_leader_and_old_robot_types_of_another_arm_are_refused(layouts, tmp_path, capsys):
    task = str(layouts["task"])
    for robot_type, robots in (("koch_leader", "koch"), ("so100", "so100"), ("koch", "koch")):
        d = _with_robot_type(layouts["v21_deg"], tmp_path / robot_type, robot_type)
        e = _err([str(d), "--task", task, "--units", "degrees"], capsys)
        assert (
            f"recorded with robot_type {robot_type!r} ({robots}) but the task is for 'so101'" in e
        )


def _radians_message(root, peak: float) -> str:
    return (
        f"{root}: observation.state: every arm joint value lies within ±{peak:.2f}, inside "
        "±3.2, while the joints' ranges span up to 320 deg: they look like radians, but "
        "LeRobot records the arm in degrees or -100..100; convert the arm columns to degrees "
        "(times 180/pi) and read the dataset again"
    )


def test_arm_values_in_radians_are_refused(layouts, so101, tmp_path, capsys):
    """Degrees turned into radians before writing: every arm value within +-3.2. Read as
    degrees every episode was off-target with exit status 0."""
    from lerobot_data import EpisodeData

    from planner.lerobot import DatasetError

    task = str(layouts["task"])
    episodes, _ = _episodes(so101, *_task_point_axis(so101))
    # written as degrees of np.radians(q): the file holds q's values in radians
    as_radians = [EpisodeData(np.radians(e.q), e.gripper) for e in episodes]
    peak = max(float(np.abs(e.q).max()) for e in episodes)
    assert 0.5 < peak < 3.2
    for layout in ("v3.0", "v2.1"):
        root = write_dataset(tmp_path / layout, so101, as_radians, layout=layout)
        message = _radians_message(root, peak)
        for units in (
            [],  # v3.0 so_follower: degrees by default; v2.1: the units refusal came first
            ["--units", "degrees"],
            ["--units", "range_m100_100", "--calibration", str(layouts["cal"])],
        ):
            e = _err([str(root), "--task", task, *units], capsys)
            assert e == f"planner diagnose: error: {message}\n", e
        with pytest.raises(DatasetError) as info:
            read_dataset(root, so101)
        assert str(info.value) == message


def test_small_degree_and_normalised_values_are_not_radians(layouts, so101, tmp_path, capsys):
    """The rule trips only when every value is within +-3.2: a recording in degrees or in
    -100..100 whose largest value is just beyond that reads as it did."""
    from lerobot_data import EpisodeData

    q = np.zeros((60, 5))
    q[:, 1] = np.radians(np.linspace(0.0, 3.3, 60))  # shoulder_lift 0 .. 3.3 deg
    small = [EpisodeData(q, np.full(60, 50.0))]
    root = write_dataset(tmp_path / "small", so101, small)
    ds = read_dataset(root, so101)
    assert np.allclose(np.degrees(ds.q[:, 1]), np.linspace(0.0, 3.3, 60), atol=1e-5)
    # the same poses in -100..100 are far beyond +-3.2
    from planner.lerobot import LeRobotUnits

    rng = LeRobotUnits.for_robot(so101, "range_m100_100", layouts["cal"])
    episodes, _ = _episodes(so101, *_task_point_axis(so101))
    root = write_dataset(tmp_path / "rng", so101, episodes, units=rng, robot_type="so101_follower")
    ds = read_dataset(root, so101, units=rng)
    assert float(np.abs(rng.from_radians(ds.q)).max()) > 3.2


def _task_point_axis(robot):
    c = pan_axis_point(robot)
    point = np.array([c[0] + 0.30, c[1], 0.15])
    return point, radial_axis(robot, point)


def load_robot_cached(name):
    from planner import load_robot

    return load_robot(name)


@pytest.fixture(scope="module")
def bimanual(so101, tmp_path_factory):
    """A bi_so_follower dataset: the left arm does the feasible task's episodes, the right
    arm the infeasible one's (each in its own base frame)."""
    from lerobot_data import write_bimanual_dataset

    base = tmp_path_factory.mktemp("bimanual")
    c = pan_axis_point(so101)
    point = np.array([c[0] + 0.30, c[1], 0.15])
    radial = radial_axis(so101, point)
    left, left_truths = _episodes(so101, point, radial)
    n = [len(e.q) for e in left]
    sideways = turn_about_z(radial, 30.0)
    demos = [(radial, None, "compensating")] * 4
    right, right_truths = [], []
    for k in range(4):
        # each right episode as long as the left one (one frame index for both arms)
        eps, tr = target_episodes(so101, point, sideways, [demos[k]], n_approach=[n[k] - 26])
        right += eps
        right_truths += tr
    for r, l in zip(right, left, strict=True):
        assert len(r.q) == len(l.q)
    out = {
        "v30": write_bimanual_dataset(base / "bi", so101, left, right, frames_per_file=100),
        "v21": write_bimanual_dataset(
            base / "bi21", so101, left, right, robot_type="bi_so100_follower", layout="v2.1"
        ),
        "left": (_task(base / "left.toml", point, radial), left_truths),
        "right": (_task(base / "right.toml", point, sideways), right_truths),
    }
    return out


def test_bimanual_pick_an_arm(bimanual, capsys):
    root = str(bimanual["v30"])
    for arm in ("left", "right"):
        task, truths = bimanual[arm]
        out = _verdicts([root, "--task", str(task), "--arm", arm], capsys)
        assert out["arm"] == arm and out["robot_type"] == "bi_so_follower"
        _exact(out, truths)
    task, _ = bimanual["left"]
    e = _err([root, "--task", str(task)], capsys)
    assert (
        "a bimanual dataset (robot_type 'bi_so_follower'): choose one arm with --arm left or --arm right"
        in e
    )
    # lerobot 0.3.x's bimanual SO-100 (v2.1): -100..100 by default, and an SO-100
    assert "(so100) but the task is for 'so101'" in _err(
        [str(bimanual["v21"]), "--task", str(task), "--arm", "left"], capsys
    )
    out = _verdicts(
        [
            str(bimanual["v21"]),
            "--task",
            str(task),
            "--arm",
            "left",
            "--robot",
            "so101",
            "--units",
            "degrees",
        ],
        capsys,
    )
    _exact(out, bimanual["left"][1])


def test_arm_on_a_one_arm_dataset(layouts, capsys):
    e = _err([str(layouts["v30_deg_044"]), "--task", str(layouts["task"]), "--arm", "left"], capsys)
    assert "--arm picks an arm of a bimanual dataset, but robot_type 'so_follower' has one arm" in e


def test_a_format_version_the_planner_does_not_know_has_no_default_units():
    """The units a release wrote by default are known for LeRobot's v2.x and v3.x
    datasets only: a later (or unknown) codebase_version gets no default, so the units
    must come from the data's proof or --units, instead of v3.0's default in its name."""
    from planner.lerobot.robot_types import recorded_units
    from planner.lerobot.units import NormMode

    assert recorded_units("v3.0", "so_follower").mode is NormMode.DEGREES
    assert recorded_units("v2.1", "koch_follower").mode is NormMode.RANGE_M100_100
    for version in ("v9.0", "4.0", "banana", ""):
        ev = recorded_units(version, "so_follower")
        assert ev.mode is None and "knows no default" in ev.basis, version
    # the data's proof still decides: a value beyond +-100 cannot be -100..100
    state = np.zeros((10, 5))
    state[3, 1] = 150.0
    assert recorded_units("v9.0", "so_follower", state).mode is NormMode.DEGREES


def test_arm_values_far_beyond_the_limits_are_said(so101, tmp_path, capsys):
    """400 deg added to elbow_flex (a wrong zero or homing) gave confident 'off-target'
    verdicts without a word: the frames beyond the limits by more than 20 deg are said."""
    from lerobot_data import EpisodeData

    from planner.cli.diagnose import outside_limits_hint

    episodes = smooth_random_episodes(so101, 2, 30, seed=4)
    assert (
        outside_limits_hint(
            so101, read_dataset(write_dataset(tmp_path / "ok", so101, episodes), so101)
        )
        is None
    )
    shifted = [EpisodeData(e.q.copy(), e.gripper) for e in episodes]
    shifted[1].q[5:, 2] += math.radians(400.0)  # episode 1 from frame 5 on
    root = write_dataset(tmp_path / "bad", so101, shifted)
    dataset = read_dataset(root, so101)
    hint = outside_limits_hint(so101, dataset)
    assert hint is not None and hint.startswith(
        "25 frames hold arm values more than 20 deg beyond the joint limits (the first at "
        "episode:frame 1:5; elbow_flex up to "
    )
    worst = max(math.degrees(v - so101.upper[2]) for v in dataset.episodes[1].state.q[:, 2])
    assert f"elbow_flex up to {worst:.1f} deg beyond" in hint
    task = _task(tmp_path / "t.toml", [*(pan_axis_point(so101) + [0.25, 0.0]), 0.05], [1.0, 0, 0])
    assert main(["diagnose", str(root), "--task", str(task), "--json"]) == 0
    assert "warning: " in capsys.readouterr().err
