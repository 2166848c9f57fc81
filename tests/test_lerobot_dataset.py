"""Reading LeRobot datasets: the real layout, unit conversion, FK over frames, bad input."""

from __future__ import annotations

import json
import shutil
import sys

import numpy as np
import pytest

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")

from lerobot_data import (  # noqa: E402
    EpisodeData,
    angle_deg,
    demo_episodes,
    koch_calibration,
    smooth_random_episodes,
    write_dataset,
)

from planner.lerobot import (  # noqa: E402
    Calibration,
    CalibrationError,
    DatasetError,
    LeRobotUnits,
    MissingDependency,
    NaNRowsError,
    load_dataset_info,
    read_dataset,
    tool_track,
)

# observation.state is float32 degrees: |deg| <= 180 rounds to ~1e-5 deg = 2e-7 rad.
FLOAT32_RAD = 5e-7


@pytest.fixture(scope="module")
def demo(so101, tmp_path_factory):
    episodes, truths = demo_episodes(so101)
    root = write_dataset(
        tmp_path_factory.mktemp("demo") / "ds", so101, episodes, frames_per_file=100
    )
    return root, episodes, truths


def test_layout_and_info(demo):
    root, episodes, _ = demo
    info = load_dataset_info(root)
    assert info.codebase_version == "v3.0"
    assert info.robot_type == "so_follower"
    assert info.fps == 30.0
    assert info.total_episodes == len(episodes)
    assert len(info.data_files) == 3  # 66-frame episodes, a new file after 100 frames
    assert info.feature_names("observation.state")[0] == "shoulder_pan.pos"
    assert (root / "meta" / "episodes" / "chunk-000" / "file-000.parquet").is_file()


def test_reader_returns_radians_per_episode(so101, demo):
    root, episodes, _ = demo
    ds = read_dataset(root, so101)
    assert ds.episode_indices == tuple(range(len(episodes)))
    assert ds.n_frames == sum(e.q.shape[0] for e in episodes)
    for ep, src in zip(ds.episodes, episodes, strict=True):
        np.testing.assert_allclose(ep.state.q, src.q, rtol=0, atol=FLOAT32_RAD)
        np.testing.assert_allclose(ep.state.gripper, src.gripper, rtol=0, atol=1e-4)
        np.testing.assert_array_equal(ep.frame_index, np.arange(src.q.shape[0]))
        np.testing.assert_allclose(ep.timestamp, np.arange(src.q.shape[0]) / 30.0, atol=1e-6)
        # the action is the state one frame later (the leader leads)
        np.testing.assert_allclose(ep.action.q[:-1], ep.state.q[1:], rtol=0, atol=1e-12)
        assert ep.state.base_velocity is None
    # the episodes are views into one block of frames
    np.testing.assert_array_equal(ds.q[ds.starts[1] : ds.starts[2]], ds.episodes[1].state.q)


def test_known_poses_come_back_through_fk(so101, demo):
    root, _, truths = demo
    ds = read_dataset(root, so101)
    pos, axis = tool_track(so101, ds.q)
    for truth, start in zip(truths, ds.starts[:-1], strict=True):
        i = int(start) + truth.grasp_frame
        assert np.linalg.norm(pos[i] - truth.point_m) < 1e-6  # [m]: 1 micrometre
        assert angle_deg(axis[i], truth.axis) < 1e-4
        assert abs(angle_deg(axis[i], truth.required_axis) - truth.approach_error_deg) < 1e-4
    labels = [t.label for t in truths]
    assert labels.count("compensating") == 2
    assert all(abs(t.approach_error_deg - 30.0) < 1e-6 for t in truths if t.label == "compensating")


def test_selected_episodes(so101, demo):
    root, episodes, _ = demo
    ds = read_dataset(root, so101, episodes=[3, 1])
    assert ds.episode_indices == (1, 3)
    np.testing.assert_allclose(ds.episode(3).state.q, episodes[3].q, atol=FLOAT32_RAD)
    with pytest.raises(DatasetError, match="was not read"):
        ds.episode(0)
    with pytest.raises(DatasetError, match="no episode 9; the dataset has episodes 0, 1, 2, 3, 4"):
        read_dataset(root, so101, episodes=[1, 9])


def test_tool_track_threads_agree_with_one(so101, monkeypatch):
    import planner.lerobot.batch_fk as batch_fk

    monkeypatch.setattr(batch_fk, "_BLOCK", 64)  # many blocks on few frames
    q = so101.random_configurations(3 * 64 + 5, seed=1)
    p1, a1 = tool_track(so101, q, workers=1)
    p2, a2 = tool_track(so101, q, workers=3)
    np.testing.assert_allclose(p2, p1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a2, a1, rtol=0, atol=1e-12)
    p3, a3 = so101.fk_position_axis(q[:10])
    np.testing.assert_allclose(p1[:10], p3, atol=1e-12)


def test_lekiwi_names_and_base_velocities(lekiwi, tmp_path):
    episodes, _ = demo_episodes(lekiwi, labels=("fine", "compensating"))
    rng = np.random.default_rng(2)
    with_base = [
        EpisodeData(e.q, e.gripper, rng.uniform(-0.3, 0.3, (e.q.shape[0], 3))) for e in episodes
    ]
    root = write_dataset(tmp_path / "kiwi", lekiwi, with_base)
    names = load_dataset_info(root).feature_names("observation.state")
    assert names[0] == "arm_shoulder_pan.pos" and names[-3:] == ("x.vel", "y.vel", "theta.vel")
    raw = pq.read_table(root / "data/chunk-000/file-000.parquet").column("observation.state")
    theta_deg_s = np.asarray(raw.combine_chunks().flatten()).reshape(-1, 9)[0, 8]
    ds = read_dataset(root, lekiwi)
    for ep, src in zip(ds.episodes, with_base, strict=True):
        np.testing.assert_allclose(ep.state.q, src.q, atol=FLOAT32_RAD)
        np.testing.assert_allclose(ep.state.base_velocity, src.base_velocity, atol=1e-6)
    # LeRobot records theta.vel in deg/s; the planner works in rad/s
    assert theta_deg_s == pytest.approx(np.degrees(with_base[0].base_velocity[0, 2]), abs=1e-4)


def test_koch_normalised_with_calibration(koch, tmp_path):
    cal = Calibration.from_dict(koch_calibration())
    units = LeRobotUnits.for_robot(koch, calibration=cal)  # range_m100_100, Dynamixel
    episodes = smooth_random_episodes(koch, 3, 40, seed=5)
    root = write_dataset(tmp_path / "koch", koch, episodes, units=units)
    ds = read_dataset(root, koch, calibration=cal)
    assert ds.units.mode.value == "range_m100_100"
    # float32 of values up to 100 (~4e-6) times up to 0.09 deg per unit
    for ep, src in zip(ds.episodes, episodes, strict=True):
        np.testing.assert_allclose(ep.state.q, src.q, rtol=0, atol=2e-6)
    with pytest.raises(CalibrationError, match="calibration file"):
        read_dataset(root, koch)


def test_rows_out_of_order_are_sorted(so101, tmp_path):
    episodes = smooth_random_episodes(so101, 2, 20, seed=7)
    root = write_dataset(tmp_path / "ds", so101, episodes)
    path = root / "data/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    pq.write_table(table.take(np.random.default_rng(0).permutation(table.num_rows)), path)
    ds = read_dataset(root, so101)
    for ep, src in zip(ds.episodes, episodes, strict=True):
        np.testing.assert_array_equal(ep.frame_index, np.arange(20))
        np.testing.assert_allclose(ep.state.q, src.q, atol=FLOAT32_RAD)


def test_variable_length_list_columns_are_read(so101, tmp_path):
    episodes = smooth_random_episodes(so101, 2, 10, seed=8)
    root = write_dataset(tmp_path / "ds", so101, episodes)
    path = root / "data/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    for key in ("observation.state", "action"):
        i = table.schema.get_field_index(key)
        table = table.set_column(i, key, table.column(key).cast(pa.list_(pa.float32())))
    pq.write_table(table, path)
    ds = read_dataset(root, so101)
    np.testing.assert_allclose(ds.episodes[1].state.q, episodes[1].q, atol=FLOAT32_RAD)


def test_v21_layout(so101, tmp_path):
    episodes = smooth_random_episodes(so101, 2, 10, seed=9)
    root = write_dataset(tmp_path / "ds", so101, episodes)
    info = json.loads((root / "meta/info.json").read_text())
    info["codebase_version"] = "v2.1"
    info["data_path"] = "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet"
    (root / "meta/info.json").write_text(json.dumps(info))
    table = pq.read_table(root / "data/chunk-000/file-000.parquet")
    (root / "data/chunk-000/file-000.parquet").unlink()
    ep = np.asarray(table.column("episode_index"))
    for e in range(2):
        pq.write_table(
            table.filter(pa.array(ep == e)), root / f"data/chunk-000/episode_{e:06d}.parquet"
        )
    ds = read_dataset(root, so101)
    np.testing.assert_allclose(ds.episodes[1].state.q, episodes[1].q, atol=FLOAT32_RAD)


# --------------------------------------------------------------------------- bad input


@pytest.fixture()
def small(so101, tmp_path):
    return write_dataset(tmp_path / "ds", so101, smooth_random_episodes(so101, 3, 12, seed=11))


def _one_line(exc_info) -> str:
    msg = str(exc_info.value)
    assert "\n" not in msg
    return msg


def test_not_a_dataset_names_the_missing_file(so101, small, tmp_path):
    with pytest.raises(DatasetError, match="dataset folder not found") as e:
        read_dataset(tmp_path / "nothing", so101)
    _one_line(e)
    (small / "meta/info.json").unlink()
    with pytest.raises(
        DatasetError, match=r"not a LeRobot dataset: meta/info\.json is missing"
    ) as e:
        read_dataset(small, so101)
    _one_line(e)


def test_missing_data_files_are_named(so101, small):
    shutil.rmtree(small / "data")
    with pytest.raises(
        DatasetError, match=r"no data files match data/chunk-\*/file-\*\.parquet"
    ) as e:
        read_dataset(small, so101)
    assert "data/chunk-000/file-000.parquet" in _one_line(e)


def test_malformed_info(so101, small):
    (small / "meta/info.json").write_text("{")
    with pytest.raises(DatasetError, match="not valid JSON"):
        read_dataset(small, so101)
    (small / "meta/info.json").write_text(json.dumps({"fps": 30, "total_episodes": 3}))
    with pytest.raises(DatasetError, match="no 'features' entry"):
        read_dataset(small, so101)


def test_feature_names_that_do_not_match_the_robot(so101, lekiwi, small):
    with pytest.raises(DatasetError) as e:
        read_dataset(small, lekiwi)
    msg = _one_line(e)
    assert "do not match robot 'lekiwi'" in msg and "arm_shoulder_pan.pos" in msg
    assert "bare-arm dataset" in msg
    info = json.loads((small / "meta/info.json").read_text())
    names = ["joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6"]
    for key in ("observation.state", "action"):
        info["features"][key]["names"] = names
    (small / "meta/info.json").write_text(json.dumps(info))
    with pytest.raises(DatasetError, match="the dataset of robot_type 'so_follower' has joint_1"):
        read_dataset(small, so101)
    # lerobot before 0.3 named the follower's joints main_*, calibrated to another zero
    old = ["main_shoulder_pan", "main_shoulder_lift", "main_elbow_flex", "main_wrist_flex"]
    old += ["main_wrist_roll", "main_gripper"]
    for key in ("observation.state", "action"):
        info["features"][key]["names"] = old
    (small / "meta/info.json").write_text(json.dumps(info))
    with pytest.raises(DatasetError, match="recorded with lerobot before 0.3") as e:
        read_dataset(small, so101)
    _one_line(e)


def test_lekiwi_dataset_read_as_an_arm(so101, lekiwi, tmp_path):
    root = write_dataset(tmp_path / "kiwi", lekiwi, smooth_random_episodes(lekiwi, 1, 5))
    with pytest.raises(DatasetError, match="it is a LeKiwi dataset: take the robot lekiwi"):
        read_dataset(root, so101)


def test_a_prefix_written_twice_is_named_as_such(lekiwi, tmp_path):
    """arm_arm_shoulder_pan.pos read as LeKiwi: the robot is right, the names carry its
    prefix twice (it had said "it is a LeKiwi dataset: take the robot lekiwi")."""
    root = write_dataset(tmp_path / "kiwi", lekiwi, smooth_random_episodes(lekiwi, 1, 5))
    info = json.loads((root / "meta/info.json").read_text())
    for key in ("observation.state", "action"):
        info["features"][key]["names"] = [
            f"arm_{n}" if n.startswith("arm_") else n for n in info["features"][key]["names"]
        ]
    (root / "meta/info.json").write_text(json.dumps(info))
    with pytest.raises(DatasetError) as e:
        read_dataset(root, lekiwi)
    msg = _one_line(e)
    assert msg.endswith(
        "(its names carry the arm_ prefix twice, arm_arm_shoulder_pan.pos for "
        "arm_shoulder_pan.pos: rename them in meta/info.json)"
    ), msg
    assert "take the robot lekiwi" not in msg


def test_nan_rows_are_reported_with_their_indices(so101, small):
    path = small / "data/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    state = (
        np.asarray(table.column("observation.state").combine_chunks().flatten())
        .reshape(-1, 6)
        .copy()
    )
    state[[14, 15], 2] = np.nan  # episode 1, frames 2 and 3
    state[30, 5] = np.nan  # episode 2, frame 6: the gripper
    col = pa.FixedSizeListArray.from_arrays(pa.array(state.ravel()), 6)
    table = table.set_column(
        table.schema.get_field_index("observation.state"), "observation.state", col
    )
    pq.write_table(table, path)
    with pytest.raises(NaNRowsError) as e:
        read_dataset(small, so101)
    msg = _one_line(e)
    assert e.value.frames == [(1, 2), (1, 3), (2, 6)]
    assert "observation.state" in msg and "1:2, 1:3, 2:6" in msg
    # the episodes without NaN still read
    assert read_dataset(small, so101, episodes=[0]).episode_indices == (0,)


def test_null_rows_are_reported(so101, small):
    path = small / "data/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    i = table.schema.get_field_index("action")
    col = table.column("action").combine_chunks()
    mask = np.zeros(len(col), bool)
    mask[5] = True
    nulled = pa.FixedSizeListArray.from_arrays(col.flatten(), 6, mask=pa.array(mask))
    pq.write_table(table.set_column(i, "action", nulled), path)
    with pytest.raises(
        NaNRowsError,
        match=r"action has NaN, infinite or missing joint values in 1 frames \(episode:frame\) 0:5",
    ):
        read_dataset(small, so101)


def test_missing_column_and_wrong_width(so101, small):
    path = small / "data/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    pq.write_table(table.drop_columns(["frame_index"]), path)
    with pytest.raises(DatasetError, match="has no column 'frame_index'"):
        read_dataset(small, so101)
    narrow = pa.FixedSizeListArray.from_arrays(
        pa.array(np.zeros(table.num_rows * 5, np.float32)), 5
    )
    i = table.schema.get_field_index("observation.state")
    pq.write_table(table.set_column(i, "observation.state", narrow), path)
    with pytest.raises(DatasetError, match="rows have 5 values, info.json names 6"):
        read_dataset(small, so101)


def test_episode_count_must_match_info(so101, small):
    path = small / "data/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    pq.write_table(table.filter(pa.array(np.asarray(table.column("episode_index")) != 1)), path)
    with pytest.raises(
        DatasetError, match=r"lists 3 episodes but the data files hold 2 \(missing: 1\)"
    ):
        read_dataset(small, so101)


def test_frame_count_must_match_info(so101, small):
    # frames lost from the end of an episode: every episode is still there, but part of
    # the demonstrations is not, and the reader says so instead of judging the rest
    path = small / "data/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    n = table.num_rows
    ep = np.asarray(table.column("episode_index"))
    last_of_0 = int(np.flatnonzero(ep == 0)[-1])
    keep = np.ones(n, bool)
    keep[last_of_0] = False
    pq.write_table(table.filter(pa.array(keep)), path)
    with pytest.raises(
        DatasetError, match=rf"lists {n} frames but the data files hold {n - 1}; the dataset"
    ):
        read_dataset(small, so101)
    # a chosen subset of the episodes is read as it is
    ds = read_dataset(small, so101, episodes=[1])
    assert ds.n_frames == int(np.sum(ep == 1))


def test_timestamps_must_grow_within_an_episode(so101, small):
    path = small / "data/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    ts = np.asarray(table.column("timestamp")).copy()
    ep = np.asarray(table.column("episode_index"))
    fr = np.asarray(table.column("frame_index"))
    i = int(np.flatnonzero((ep == 1) & (fr == 4))[0])
    ts[i] = ts[i - 1] - 0.01  # frame 4 of episode 1 before frame 3
    j = table.schema.get_field_index("timestamp")
    pq.write_table(table.set_column(j, "timestamp", pa.array(ts, pa.float32())), path)
    with pytest.raises(
        NaNRowsError,
        match=r"timestamp has out-of-order values \(not after the frame before\) in 1 "
        r"frames \(episode:frame\) 1:4;",
    ) as e:
        read_dataset(small, so101)
    assert _one_line(e)


def test_duplicate_frames(so101, small):
    path = small / "data/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    pq.write_table(pa.concat_tables([table, table.slice(3, 1)]), path)
    with pytest.raises(DatasetError, match="frame 3 of episode 0 appears more than once"):
        read_dataset(small, so101)


def test_missing_pyarrow_gives_an_install_hint(so101, small, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    with pytest.raises(MissingDependency, match=r"pip install 'fiveaxis-planner\[lerobot\]'"):
        read_dataset(small, so101)


# --------------------------------------------------------------------------- LeRobot itself


def test_dataset_written_by_lerobot_reads_back(so101, tmp_path):
    """Needs the real ``lerobot`` package; skipped when it is not installed."""
    ld = pytest.importorskip("lerobot.datasets.lerobot_dataset")
    names = [
        f"{m}.pos"
        for m in (
            "shoulder_pan",
            "shoulder_lift",
            "elbow_flex",
            "wrist_flex",
            "wrist_roll",
            "gripper",
        )
    ]
    features = {
        "observation.state": {"dtype": "float32", "shape": (6,), "names": names},
        "action": {"dtype": "float32", "shape": (6,), "names": names},
    }
    dataset = ld.LeRobotDataset.create(
        repo_id="local/planner_test",
        fps=30,
        features=features,
        root=tmp_path / "lerobot_ds",
        robot_type="so101_follower",
        use_videos=False,
    )
    episodes = smooth_random_episodes(so101, 2, 15, seed=12)
    for ep in episodes:
        values = np.concatenate([np.degrees(ep.q), ep.gripper[:, None]], axis=1).astype(np.float32)
        for row in values:
            frame = {"observation.state": row, "action": row}
            try:  # v3.0: the task is a key of the frame
                dataset.add_frame({**frame, "task": "pick"})
            except TypeError:  # v2.1: a separate argument
                dataset.add_frame(frame, task="pick")
        dataset.save_episode()
    if hasattr(dataset, "finalize"):
        dataset.finalize()
    ds = read_dataset(tmp_path / "lerobot_ds", so101)
    assert ds.episode_indices == (0, 1)
    for ep, src in zip(ds.episodes, episodes, strict=True):
        np.testing.assert_allclose(ep.state.q, src.q, atol=FLOAT32_RAD)
