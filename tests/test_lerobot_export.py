"""Plans as LeRobot v3.0 datasets: lerobot 0.4's layout, the round trip, the gripper, errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")

from planner import InputError  # noqa: E402
from planner.cli import main  # noqa: E402
from planner.errors import OutputExistsError  # noqa: E402
from planner.ik import solve_ik  # noqa: E402
from planner.lerobot import (  # noqa: E402
    LeRobotEpisode,
    read_dataset,  # noqa: E402
    robot_type_for,  # noqa: E402
    write_lerobot_dataset,
)
from planner.trajectory import (  # noqa: E402  # noqa: E402  # noqa: E402
    GraspTask,
    GripperPlan,
    PlannerSettings,
    Scene,
    build_scene,
    lerobot_names,
    plan_trajectory,
    schedule_gripper,
    tabulate,
    write_lerobot,
)

RADIAL = ((0.30, 0.0, 0.15), (1.0, 0.0, 0.0))
SO_NAMES = [
    "shoulder_pan.pos",
    "shoulder_lift.pos",
    "elbow_flex.pos",
    "wrist_flex.pos",
    "wrist_roll.pos",
    "gripper.pos",
]
# What lerobot 0.4.4 writes (read from a dataset it recorded: LeRobotDataset.create,
# add_frame, save_episode, finalize), key for key and column for column.
INFO_KEYS = [
    "codebase_version",
    "robot_type",
    "total_episodes",
    "total_frames",
    "total_tasks",
    "chunks_size",
    "data_files_size_in_mb",
    "video_files_size_in_mb",
    "fps",
    "splits",
    "data_path",
    "video_path",
    "features",
]
FEATURES = [
    "action",
    "observation.state",
    "timestamp",
    "frame_index",
    "episode_index",
    "index",
    "task_index",
]
STATS = ["min", "max", "mean", "std", "count", "q01", "q10", "q50", "q90", "q99"]
EPISODE_COLUMNS = (
    [
        "episode_index",
        "tasks",
        "length",
        "data/chunk_index",
        "data/file_index",
        "dataset_from_index",
        "dataset_to_index",
    ]
    + [f"stats/{f}/{s}" for f in FEATURES for s in STATS]
    + ["meta/episodes/chunk_index", "meta/episodes/file_index"]
)
FLOAT32_DEG = 2.0**-24  # float32's relative rounding: |stored - plan| <= |plan| * 2^-24


def _plan(robot, dwell=0.5, retreat=0.03):
    sm = build_scene(robot, Scene(table=None))
    q_goal = solve_ik(robot, np.array(RADIAL[0]), np.array(RADIAL[1]), exact_position=True).q
    task = GraspTask(*RADIAL, 0.04, retreat_distance=retreat)
    return sm, plan_trajectory(sm, task, q_goal=q_goal, settings=PlannerSettings(dwell=dwell))


@pytest.fixture(scope="module")
def planned(so101):
    sm, traj = _plan(so101)
    return sm, traj, tabulate(sm, traj, 30, GripperPlan("grasp", 60.0, 5.0, 0.4))


def test_layout_is_lerobot_04s(planned, tmp_path):
    _, _, table = planned
    root = write_lerobot([(table, "pick the part"), (table, "pick it again")], tmp_path / "ds")
    files = sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file())
    assert files == [
        "data/chunk-000/file-000.parquet",
        "meta/episodes/chunk-000/file-000.parquet",
        "meta/info.json",
        "meta/stats.json",
        "meta/tasks.parquet",
    ]
    info = json.loads((root / "meta/info.json").read_text())
    assert list(info) == INFO_KEYS
    K = len(table.timestamp)
    assert info["codebase_version"] == "v3.0" and info["robot_type"] == "so_follower"
    assert (info["total_episodes"], info["total_frames"], info["total_tasks"]) == (2, 2 * K, 2)
    assert (info["chunks_size"], info["data_files_size_in_mb"], info["video_files_size_in_mb"]) == (
        1000,
        100,
        200,
    )
    assert info["fps"] == 30 and isinstance(info["fps"], int)
    assert info["splits"] == {"train": "0:2"} and info["video_path"] is None
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    assert list(info["features"]) == FEATURES
    for key in ("action", "observation.state"):
        assert info["features"][key] == {"dtype": "float32", "shape": [6], "names": SO_NAMES}
    for key, dtype in zip(FEATURES[2:], ["float32"] + ["int64"] * 4, strict=True):
        assert info["features"][key] == {"dtype": dtype, "shape": [1], "names": None}

    data = pq.read_table(root / "data/chunk-000/file-000.parquet")
    vec = pa.list_(pa.field("element", pa.float32()), 6)
    assert data.schema.remove_metadata() == pa.schema(
        [("action", vec), ("observation.state", vec), ("timestamp", pa.float32())]
        + [(k, pa.int64()) for k in FEATURES[3:]]
    )
    hf = json.loads(data.schema.metadata[b"huggingface"])["info"]["features"]
    assert hf["action"] == {
        "feature": {"dtype": "float32", "_type": "Value"},
        "length": 6,
        "_type": "List",
    }
    assert hf["timestamp"] == {"dtype": "float32", "_type": "Value"}
    cols = data.to_pydict()
    assert cols["index"] == list(range(2 * K))
    assert cols["episode_index"] == [0] * K + [1] * K
    assert cols["frame_index"] == list(range(K)) * 2
    assert cols["task_index"] == [0] * K + [1] * K
    np.testing.assert_allclose(cols["timestamp"][:K], np.arange(K) / 30, atol=1e-7)

    eps = pq.read_table(root / "meta/episodes/chunk-000/file-000.parquet")
    assert eps.column_names == EPISODE_COLUMNS
    assert eps.schema.field("tasks").type == pa.list_(pa.field("element", pa.string()))
    assert eps.schema.field("stats/frame_index/min").type.value_type == pa.int64()
    assert eps.schema.field("stats/action/mean").type.value_type == pa.float64()
    rows = eps.to_pylist()
    assert [
        (r["tasks"], r["length"], r["dataset_from_index"], r["dataset_to_index"]) for r in rows
    ] == [
        (["pick the part"], K, 0, K),
        (["pick it again"], K, K, 2 * K),
    ]
    assert rows[0]["stats/action/count"] == [K]
    np.testing.assert_allclose(rows[0]["stats/action/max"][5], 60.0)
    np.testing.assert_allclose(rows[0]["stats/action/min"][5], 5.0)

    tasks = pq.read_table(root / "meta/tasks.parquet")
    assert tasks.column_names == ["task_index", "__index_level_0__"]
    assert tasks.to_pydict() == {
        "task_index": [0, 1],
        "__index_level_0__": ["pick the part", "pick it again"],
    }
    assert json.loads(tasks.schema.metadata[b"pandas"])["index_columns"] == ["__index_level_0__"]
    pd = pytest.importorskip("pandas")  # lerobot reads the task table with pandas
    frame = pd.read_parquet(root / "meta/tasks.parquet")
    assert int(frame.loc["pick it again"].task_index) == 1

    stats = json.loads((root / "meta/stats.json").read_text())
    assert sorted(stats) == sorted(FEATURES)
    for key in FEATURES:
        assert list(stats[key]) == STATS
    assert stats["index"]["count"] == [2 * K] and stats["index"]["max"] == [2 * K - 1]
    np.testing.assert_allclose(stats["index"]["mean"], [(2 * K - 1) / 2], rtol=1e-12)
    both = np.concatenate([table.action, table.action]).astype(np.float32)
    np.testing.assert_allclose(stats["action"]["std"], both.std(axis=0), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(
        stats["action"]["q50"], np.quantile(both, 0.5, axis=0, method="inverted_cdf"), atol=1e-5
    )


def test_round_trip_through_the_reader(planned, so101, tmp_path):
    _, traj, table = planned
    root = write_lerobot([(table, "pick")], tmp_path / "ds")
    ds = read_dataset(root, so101)
    (ep,) = ds.episodes
    q_deg = np.degrees(ep.state.q)
    # the reader gives back what float32 holds, to 1e-6 deg ...
    np.testing.assert_allclose(q_deg, table.q_deg.astype(np.float32), rtol=0, atol=1e-6)
    # ... which is the plan to float32's rounding (under 1.1e-5 deg at 180 deg)
    assert np.all(np.abs(q_deg - table.q_deg) <= np.abs(table.q_deg) * FLOAT32_DEG + 1e-12)
    np.testing.assert_allclose(ep.state.gripper, table.gripper, atol=1e-5)
    np.testing.assert_allclose(np.degrees(ep.action.q), q_deg, atol=0)
    np.testing.assert_allclose(ep.timestamp, table.timestamp, atol=1e-6)
    assert ds.info.fps == 30.0 and ds.info.robot_type == "so_follower"
    assert np.array_equal(ep.frame_index, np.arange(len(table.timestamp)))


def test_gripper_schedule(planned, so101):
    sm, traj, table = planned
    s = table.gripper_schedule
    dwell = traj.phase("dwell")
    assert s.close_start_s == pytest.approx(dwell.start * traj.dt, abs=1e-12)
    assert s.close_stop_s == pytest.approx(s.close_start_s + 0.4, abs=1e-12)
    t, g = table.timestamp, table.gripper
    assert np.all(g[t <= s.close_start_s + 1e-9] == 60.0)
    assert np.all(g[t >= s.close_stop_s - 1e-9] == 5.0)
    mid = (t > s.close_start_s) & (t < s.close_stop_s)
    np.testing.assert_allclose(g[mid], 60.0 - 55.0 * (t[mid] - s.close_start_s) / 0.4, atol=1e-9)
    # the arm holds still while the gripper closes
    closing = (t >= s.close_start_s - 1e-9) & (t <= s.close_stop_s + 1e-9)
    assert np.ptp(table.q[closing], axis=0).max() < 1e-12
    assert s.to_dict() == {
        "action": "grasp",
        "open_pct": 60.0,
        "closed_pct": 5.0,
        "close_start_s": round(s.close_start_s, 9),
        "close_stop_s": round(s.close_stop_s, 9),
    }
    contact = tabulate(sm, traj, 30, GripperPlan("contact", 35.0))
    assert np.all(contact.gripper == 35.0) and contact.gripper_schedule.close_start_s is None
    # a grasp without a dwell long enough is an error, not a gripper closing on the move
    _, no_dwell = _plan(so101, dwell=0.0)
    with pytest.raises(InputError, match="the plan has no dwell"):
        schedule_gripper(no_dwell, GripperPlan("grasp"))
    with pytest.raises(InputError, match="dwells at the grasp for 0.5 s"):
        schedule_gripper(traj, GripperPlan("grasp", close_s=2.0))
    for bad in ({"open_pct": 120}, {"closed_pct": -1}, {"close_s": 0}, {"action": "push"}):
        with pytest.raises(InputError):
            GripperPlan(**bad)
    with pytest.raises(InputError, match="must be below the opening"):
        GripperPlan("grasp", 20.0, 30.0)


def test_csv_and_json_carry_the_gripper(planned, tmp_path):
    from planner.trajectory import write_trajectory

    _, _, table = planned
    csv = write_trajectory(table, tmp_path / "a.csv")
    header = csv.read_text().splitlines()[0].split(",")
    assert header[2:8] == SO_NAMES
    raw = np.loadtxt(csv, delimiter=",", skiprows=1)
    np.testing.assert_allclose(raw[:, 7], table.gripper, atol=1e-12)
    doc = json.loads(write_trajectory(table, tmp_path / "a.json").read_text())
    assert doc["gripper"] == table.gripper_schedule.to_dict()
    np.testing.assert_allclose(doc["frames"]["gripper.pos"], table.gripper)
    npz = np.load(write_trajectory(table, tmp_path / "a.npz"))
    np.testing.assert_allclose(npz["gripper"], table.gripper)


def test_lekiwi_and_bimanual_names(lekiwi, so101, planned, tmp_path):
    sm, traj = _plan(lekiwi, dwell=0.5, retreat=None)
    kiwi = tabulate(sm, traj, 30, GripperPlan("grasp"))
    assert lerobot_names(kiwi) == [f"arm_{n}" for n in SO_NAMES] + ["x.vel", "y.vel", "theta.vel"]
    root = write_lerobot([(kiwi, "reach")], tmp_path / "kiwi")
    info = json.loads((root / "meta/info.json").read_text())
    assert info["robot_type"] == "lekiwi_client" and info["features"]["action"]["shape"] == [9]
    ds = read_dataset(root, lekiwi)
    np.testing.assert_allclose(np.degrees(ds.q), kiwi.q_deg, atol=1e-5)
    assert np.all(ds.episodes[0].state.base_velocity == 0.0)

    _, _, table = planned
    bi = write_lerobot([(table, "pick with the right arm")], tmp_path / "bi", arm="right")
    info = json.loads((bi / "meta/info.json").read_text())
    assert info["robot_type"] == "bi_so_follower"
    assert info["features"]["action"]["names"] == [f"left_{n}" for n in SO_NAMES] + [
        f"right_{n}" for n in SO_NAMES
    ]
    right = read_dataset(bi, so101, arm_prefix="right")
    np.testing.assert_allclose(np.degrees(right.q), table.q_deg, atol=1e-5)
    left = read_dataset(bi, so101, arm_prefix="left")
    assert np.all(left.q == 0.0) and np.all(left.episodes[0].state.gripper == 60.0)
    with pytest.raises(InputError, match="bi_so_follower"):
        write_lerobot([(kiwi, "x")], tmp_path / "bad", arm="left")
    assert robot_type_for("koch") == "koch_follower" and robot_type_for("so100") == "so_follower"


def test_writer_refuses_to_overwrite(planned, tmp_path):
    _, _, table = planned
    root = write_lerobot([(table, "pick")], tmp_path / "ds")
    before = (root / "meta/info.json").read_text()
    with pytest.raises(OutputExistsError, match="exists"):
        write_lerobot([(table, "other")], root)
    assert (root / "meta/info.json").read_text() == before
    write_lerobot([(table, "other")], root, force=True)
    assert pq.read_table(root / "meta/tasks.parquet").to_pydict()["__index_level_0__"] == ["other"]
    keep = tmp_path / "mine"
    keep.mkdir()
    (keep / "notes.txt").write_text("mine\n")
    with pytest.raises(InputError, match="is not one to replace"):
        write_lerobot([(table, "pick")], keep, force=True)
    assert (keep / "notes.txt").read_text() == "mine\n"
    with pytest.raises(InputError, match="does not exist"):
        write_lerobot([(table, "pick")], tmp_path / "no" / "ds")
    # nothing but the outputs is left behind
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds", "mine"]
    ep = LeRobotEpisode("t", np.zeros((3, 6)))
    with pytest.raises(InputError, match="whole number"):
        write_lerobot_dataset(tmp_path / "x", [ep], names=SO_NAMES, fps=29.97, robot_type=None)
    with pytest.raises(InputError, match="5 values per frame but 6 names"):
        write_lerobot_dataset(
            tmp_path / "x",
            [LeRobotEpisode("t", np.zeros((3, 5)))],
            names=SO_NAMES,
            fps=30,
            robot_type=None,
        )
    with pytest.raises(InputError, match="NaN"):
        LeRobotEpisode("t", np.full((2, 6), np.nan))


def test_cli_writes_a_dataset_and_refuses_bad_options(tmp_path, capsys):
    problem = "problems/pick_cube_into_bin.toml"
    out = tmp_path / "ds"
    code = main(["trajectory", problem, "--lerobot", str(out), "--repo-id", "me/cube", "--json"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    from planner.cli.schemas import validate_output

    validate_output("trajectory", doc)  # with the dataset written (lerobot)
    assert doc["lerobot"]["repo_id"] == "me/cube" and doc["lerobot"]["episode"] == 0
    assert doc["lerobot"]["task"] == "Pick a 30 mm cube off the table and drop it into a bin"
    assert doc["lerobot"]["replay"] == (
        "lerobot-replay --robot.type=so101_follower --robot.port=PORT --robot.use_degrees=true "
        f"--robot.id=ID --dataset.repo_id=me/cube --dataset.root={out} --dataset.episode=0"
    )
    g = doc["gripper"]
    assert g["action"] == "grasp" and g["close_stop_ms"] - g["close_start_ms"] == pytest.approx(
        500.0
    )
    ds = read_dataset(out, __import__("planner").load_robot("so101"))
    assert ds.info.total_frames == len(ds.q)

    def err(*argv: str) -> str:
        assert main(["trajectory", problem, *argv]) == 2
        e = capsys.readouterr().err
        assert e.count("\n") == 1 and "Traceback" not in e, e
        return e

    assert "exists; pass --force" in err("--lerobot", str(out))
    assert "whole number" in err("--lerobot", str(tmp_path / "n"), "--fps", "7.5")
    assert "--arm chooses" in err("--arm", "left")
    assert "--repo-id names" in err("--repo-id", "me/x")
    assert "repo id must look like" in err("--lerobot", str(tmp_path / "n"), "--repo-id", "a b")
    assert "--gripper-closed (70) must be below --gripper-open (50)" in err(
        "--gripper-closed", "70"
    )
    assert "--gripper-open must be from 0 to 100" in err("--gripper-open", "150")
    assert not (tmp_path / "n").exists()


def test_cli_all_targets_one_episode_each(tmp_path, so101, capsys):
    problem = "problems/pick_cube_into_bin.toml"
    out = tmp_path / "all"
    assert main(["trajectory", problem, "--lerobot", str(out), "--all-targets", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    from planner.cli.schemas import validate_output

    validate_output("trajectory", doc)  # the --all-targets document, by its schema
    names = [t["target"] for t in doc["targets"]]
    assert names == ["grasp_cube", "release_over_bin"]
    assert [e["episode"] for e in doc["lerobot"]["episodes"]] == [0, 1]
    ds = read_dataset(out, so101)
    assert ds.episode_indices == (0, 1)
    for e, t in zip(ds.episodes, doc["targets"], strict=True):
        assert e.n_frames == round(t["duration_ms"] * 30 / 1000) + 1
    for argv, msg in (
        (["--all-targets"], "give --lerobot DIR"),
        (
            ["--all-targets", "--lerobot", str(tmp_path / "x"), "--target", "grasp_cube"],
            "leave out --target",
        ),
        (
            ["--all-targets", "--lerobot", str(tmp_path / "x"), "--out", str(tmp_path / "a.csv")],
            "--out take one target",
        ),
    ):
        assert main(["trajectory", problem, *argv]) == 2
        assert msg in capsys.readouterr().err


def test_lerobot_loads_the_episode(planned, tmp_path):
    lerobot_dataset = pytest.importorskip(
        "lerobot.datasets.lerobot_dataset",
        reason="lerobot is not installed (it needs torch, so CI leaves it out; the planner "
        "writes datasets with pyarrow alone)",
    )
    _, _, table = planned
    root = write_lerobot([(table, "pick the part")], tmp_path / "ds")
    ds = lerobot_dataset.LeRobotDataset("local/plan", root=root, episodes=[0])
    assert ds.meta.robot_type == "so_follower" and ds.fps == 30
    assert ds.num_frames == len(table.timestamp)
    assert ds.features["action"]["names"] == SO_NAMES
    item = ds[len(table.timestamp) - 1]
    assert item["task"] == "pick the part"
    np.testing.assert_allclose(item["action"].numpy(), table.action[-1], atol=1e-4)
    # what lerobot-replay does: the episode's action column
    frames = ds.hf_dataset.filter(lambda x: x["episode_index"] == 0)
    actions = np.array([frames[i]["action"].numpy() for i in range(len(frames))])
    np.testing.assert_allclose(actions, table.action, atol=1e-4)
    assert math.isclose(float(ds.meta.stats["action"]["max"][5]), 60.0)
