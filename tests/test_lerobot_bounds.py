"""Bounds of the LeRobot dataset reader: frames read at once, timestamps' range, batches."""

from __future__ import annotations

import numpy as np
import pytest

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")

from lerobot_data import smooth_random_episodes, write_dataset  # noqa: E402

import planner.lerobot.dataset as dataset_mod  # noqa: E402
from planner.cli import main  # noqa: E402
from planner.lerobot import DatasetError, NaNRowsError, read_dataset  # noqa: E402
from planner.model import UnitsWarning  # noqa: E402

DATA = "data/chunk-000/file-000.parquet"


@pytest.fixture()
def three(so101, tmp_path):
    """3 episodes of 12 frames (36), in two data files."""
    episodes = smooth_random_episodes(so101, 3, 12, seed=21)
    return write_dataset(tmp_path / "ds", so101, episodes, frames_per_file=20)


def _one_line(exc_info) -> str:
    msg = str(exc_info.value)
    assert "\n" not in msg
    return msg


def _no_data_read(monkeypatch):
    """Make any read of the data columns fail: the bound must be checked before."""

    def refuse(*args, **kwargs):
        raise AssertionError("data read before the frame bound was checked")

    monkeypatch.setattr(dataset_mod, "_batches", refuse)


def test_frame_bound_is_checked_before_reading(so101, three, monkeypatch):
    monkeypatch.setattr(dataset_mod, "MAX_FRAMES", 30)
    _no_data_read(monkeypatch)
    with pytest.raises(DatasetError) as e:
        read_dataset(three, so101)
    assert _one_line(e) == (
        f"{three}: the data files hold 36 frames, more than the 30 frames read at once; "
        "check its 3 episodes a part at a time with --episodes (e.g. --episodes 0-1)"
    )


def test_frame_bound_counts_the_episodes_asked_for(so101, three, monkeypatch):
    monkeypatch.setattr(dataset_mod, "MAX_FRAMES", 30)
    ds = read_dataset(three, so101, episodes=[0, 2])  # 24 frames of 36
    assert ds.episode_indices == (0, 2)
    assert ds.n_frames == 24
    with pytest.raises(DatasetError) as e:
        read_dataset(three, so101, episodes=[0, 1, 2])
    assert _one_line(e).endswith(
        "the 3 episodes asked for hold 36 frames, more than the 30 frames read at once; "
        "ask for fewer episodes at a time (--episodes)"
    )
    monkeypatch.setattr(dataset_mod, "MAX_FRAMES", 10)
    with pytest.raises(DatasetError) as e:
        read_dataset(three, so101, episodes=[1])
    assert "episode 1 holds 12 frames, more than the 10 frames read at once" in _one_line(e)
    # the bound is inclusive
    monkeypatch.setattr(dataset_mod, "MAX_FRAMES", 12)
    assert read_dataset(three, so101, episodes=[1]).n_frames == 12


def test_dataset_bound_with_episodes_asked_for(so101, three, monkeypatch):
    monkeypatch.setattr(dataset_mod, "MAX_DATASET_FRAMES", 35)
    _no_data_read(monkeypatch)
    with pytest.raises(DatasetError) as e:
        read_dataset(three, so101, episodes=[0])
    assert _one_line(e) == (
        f"{three}: the data files hold 36 frames, more than the 35 a dataset may hold; "
        "split it into datasets"
    )


def test_frame_bound_of_one_long_episode(so101, tmp_path, monkeypatch):
    root = write_dataset(tmp_path / "one", so101, smooth_random_episodes(so101, 1, 12, seed=3))
    monkeypatch.setattr(dataset_mod, "MAX_FRAMES", 11)
    with pytest.raises(DatasetError) as e:
        read_dataset(root, so101)
    assert _one_line(e).endswith(
        "the data files hold 12 frames, more than the 11 frames read at once, in 1 "
        "episode: split the recording into episodes"
    )


def test_frame_bound_in_the_cli(three, tmp_path, monkeypatch, capsys):
    task = tmp_path / "task.toml"
    task.write_text(
        'robot = "so101"\n\n[[targets]]\nname = "grasp"\npoint = [0.25, 0.0, 0.1]\n'
        'approach = { kind = "axis_free_roll", axis = [0.0, 0.0, -1.0] }\n'
        "tolerance_deg = 5.0\ntolerance_mm = 5.0\n"
    )
    assert main(["diagnose", str(three), "--task", str(task), "--json"]) == 0
    capsys.readouterr()
    monkeypatch.setattr(dataset_mod, "MAX_FRAMES", 30)
    assert main(["diagnose", str(three), "--task", str(task)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "hold 36 frames, more than the 30 frames read at once" in err
    assert "--episodes 0-1" in err
    assert main(["diagnose", str(three), "--task", str(task), "--episodes", "0-1", "--json"]) == 0
    assert '"n_frames": 12' in capsys.readouterr().out


def test_rows_far_beyond_the_width_are_refused_from_the_metadata(so101, three, monkeypatch):
    path = three / DATA
    table = pq.read_table(path)
    n = table.num_rows
    rows = [[0.0] * 6] * n
    rows[3] = [0.0] * (2 * 6 * n + dataset_mod._BATCH_ROWS)  # one row of ~65,800 values
    i = table.schema.get_field_index("action")
    pq.write_table(table.set_column(i, "action", pa.array(rows, pa.list_(pa.float32()))), path)
    _no_data_read(monkeypatch)
    with pytest.raises(DatasetError) as e:
        read_dataset(three, so101)
    values = 6 * (n - 1) + 2 * 6 * n + dataset_mod._BATCH_ROWS
    assert _one_line(e).endswith(
        f"{DATA}: action holds {values:,} values in {n} rows, far more than the 6 per row "
        "that info.json names"
    )


def test_batches_give_the_same_frames_and_row_numbers(so101, three, monkeypatch):
    whole = read_dataset(three, so101)
    monkeypatch.setattr(dataset_mod, "_BATCH_ROWS", 5)  # files of 24 and 12 rows
    parts = read_dataset(three, so101)
    np.testing.assert_array_equal(parts.q, whole.q)
    np.testing.assert_array_equal(parts.starts, whole.starts)
    for a, b in zip(parts.episodes, whole.episodes, strict=True):
        np.testing.assert_array_equal(a.timestamp, b.timestamp)
        np.testing.assert_array_equal(a.action.gripper, b.action.gripper)
    sub = read_dataset(three, so101, episodes=[1])
    np.testing.assert_array_equal(sub.q, whole.episode(1).state.q)
    # a bad row of a later batch is named by its row in the file
    path = three / DATA
    table = pq.read_table(path)
    fr = np.asarray(table.column("frame_index")).copy()
    fr[17] = -1
    i = table.schema.get_field_index("frame_index")
    pq.write_table(table.set_column(i, "frame_index", pa.array(fr)), path)
    with pytest.raises(DatasetError) as e:
        read_dataset(three, so101)
    assert _one_line(e).endswith(f"{DATA}: frame_index must be >= 0, got -1 in row 17")


def _set_timestamps(root, change) -> None:
    path = root / DATA
    table = pq.read_table(path)
    ts = np.asarray(table.column("timestamp"), dtype=np.float64).copy()
    change(ts)
    i = table.schema.get_field_index("timestamp")
    pq.write_table(table.set_column(i, "timestamp", pa.array(ts)), path)


def test_timestamps_beyond_the_range_are_reported_by_frame(so101, three):
    _set_timestamps(three, lambda ts: ts.__imul__(1e30))  # finite and growing, absurd
    with pytest.raises(NaNRowsError) as e:
        read_dataset(three, so101)
    msg = _one_line(e)
    assert e.value.feature == "timestamp"
    # frame 0 of each episode is 0 s; the others of the first file (24 rows) are 1e28 s on
    assert e.value.frames == [(0, f) for f in range(1, 12)] + [(1, f) for f in range(1, 12)]
    assert msg.endswith(
        "timestamp has out-of-range values (below 0 or beyond 1e+10 s) in 22 frames (episode:frame) 0:1, 0:2, 0:3, 0:4, 0:5, 0:6, 0:7, "
        "0:8, 0:9, 0:10 and 12 more; fix or remove those frames"
    )


def test_timestamps_below_zero_and_at_the_bound(so101, three):
    def negative(ts):
        ts[:12] -= 0.21  # episode 0 from -0.21 s: its frames 0..6 are before 0
        ts[13] = -1e-9  # episode 1, frame 1

    _set_timestamps(three, negative)
    with pytest.raises(NaNRowsError, match="out-of-range values") as e:
        read_dataset(three, so101)
    assert e.value.frames == [(0, f) for f in range(7)] + [(1, 1)]
    # 0 and MAX_TIMESTAMP itself are in range, the next float beyond it is not
    assert dataset_mod.MAX_TIMESTAMP == 1e10

    def late(ts):
        ts[:12] = np.arange(12) + 1e10 - 11  # episode 0 ends at 1e10 s
        ts[12:24] = np.arange(12) / 30  # episode 1 as it was written

    _set_timestamps(three, late)
    assert read_dataset(three, so101).n_frames == 36
    # (a 1 s step at 30 fps is warned about; the times handed on are into the episode,
    # counted from its first frame, for such a clock as for Unix time)
    with pytest.warns(UnitsWarning):
        late_ep = read_dataset(three, so101, episodes=[0]).episodes[0]
    assert late_ep.timestamp[-1] == pytest.approx(11.0, abs=1e-9)
    _set_timestamps(three, lambda ts: ts.__setitem__(11, np.nextafter(1e10, 2e10)))
    with pytest.raises(NaNRowsError, match="out-of-range values") as e:
        read_dataset(three, so101)
    assert e.value.frames == [(0, 11)]


def test_timestamps_out_of_range_in_the_cli(three, tmp_path, capsys):
    task = tmp_path / "task.toml"
    task.write_text(
        'robot = "so101"\n\n[[targets]]\nname = "grasp"\npoint = [0.25, 0.0, 0.1]\n'
        'approach = { kind = "axis_free_roll", axis = [0.0, 0.0, -1.0] }\n'
        "tolerance_deg = 5.0\ntolerance_mm = 5.0\n"
    )
    _set_timestamps(three, lambda ts: ts.__setitem__(5, 1e308))
    assert main(["diagnose", str(three), "--task", str(task), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err
    assert "timestamp has out-of-range values" in captured.err
    assert "in 1 frames (episode:frame) 0:5;" in captured.err
