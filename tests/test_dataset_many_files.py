"""Datasets of many small data files: v2.x writes one parquet file per episode
(``data/chunk-000/episode_000007.parquet``).

An episode selection opens only its episodes' files (found by their names, their
episode_index checked), at most MAX_FILES_READ files are opened at once (a one-line error
beyond it that suggests --episodes), and the rows of small files are joined into batches,
each bad row still named by its own file and row.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")

from fuzzing import assert_one_line_error  # noqa: E402
from lerobot_data import smooth_random_episodes, write_dataset  # noqa: E402

import planner.lerobot.dataset as dataset_mod  # noqa: E402
from planner.cli import main  # noqa: E402
from planner.lerobot import DatasetError, load_dataset_info, read_dataset  # noqa: E402

N = 24  # episodes, one file each


def _file(root, e: int):
    return root / "data" / "chunk-000" / f"episode_{e:06d}.parquet"


@pytest.fixture(scope="module")
def episodes(so101):
    rng = np.random.default_rng(4)
    lengths = rng.integers(2, 9, N)
    return [smooth_random_episodes(so101, 1, int(n), seed=e)[0] for e, n in enumerate(lengths)]


@pytest.fixture()
def v21(so101, episodes, tmp_path):
    return write_dataset(tmp_path / "v21", so101, episodes, layout="v2.1")


@pytest.fixture()
def v30(so101, episodes, tmp_path):
    return write_dataset(tmp_path / "v30", so101, episodes, frames_per_file=30)


def _task(tmp_path):
    task = tmp_path / "task.toml"
    task.write_text(
        'robot = "so101"\n\n[[targets]]\nname = "grasp"\npoint = [0.25, 0.0, 0.1]\n'
        'approach = { kind = "axis_free_roll", axis = [0.0, 0.0, -1.0] }\n'
        "tolerance_deg = 5.0\ntolerance_mm = 5.0\n"
    )
    return task


def _same(a, b) -> None:
    assert a.episode_indices == b.episode_indices
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.starts, b.starts)
    for x, y in zip(a.episodes, b.episodes, strict=True):
        np.testing.assert_array_equal(x.frame_index, y.frame_index)
        np.testing.assert_array_equal(x.timestamp, y.timestamp)
        np.testing.assert_array_equal(x.action.gripper, y.action.gripper)


def test_file_names_give_the_episodes(v21, v30):
    assert load_dataset_info(v21).file_episodes == tuple(range(N))
    assert load_dataset_info(v30).file_episodes is None  # files of several episodes


def test_a_selection_opens_only_its_episodes_files(so101, v21, v30):
    """Every other episode's file is garbage: a selection reads as from the intact
    dataset, the whole dataset names the first garbage file."""
    whole = read_dataset(v21, so101)
    _same(whole, read_dataset(v30, so101))  # the same frames, however they are filed
    for e in range(N):
        if e not in (3, 17):
            _file(v21, e).write_bytes(b"not parquet")
    part = read_dataset(v21, so101, episodes=[17, 3])
    assert part.episode_indices == (3, 17)
    for e in (3, 17):
        a, b = part.episode(e), whole.episode(e)
        np.testing.assert_array_equal(a.state.q, b.state.q)
        np.testing.assert_array_equal(a.timestamp, b.timestamp)
    with pytest.raises(DatasetError) as exc:
        read_dataset(v21, so101)
    assert_one_line_error(exc.value)
    assert str(exc.value).startswith(
        f"{v21}: data/chunk-000/episode_000000.parquet is not a readable parquet file"
    )
    # an episode there is no file for is named, with the episodes there are
    with pytest.raises(DatasetError, match=r"no episode 30; the dataset has episodes 0, 1, "):
        read_dataset(v21, so101, episodes=[3, 30])


def test_a_file_that_holds_another_episode_is_refused(so101, v21):
    """episode_000005.parquet holding episode 7's frames (and the other way round): a
    selection by name would read the wrong demonstration."""
    a, b = _file(v21, 5), _file(v21, 7)
    tmp = a.with_suffix(".tmp")
    a.rename(tmp)
    b.rename(a)
    tmp.rename(b)
    for episodes in (None, [5], [7, 9]):
        with pytest.raises(DatasetError) as exc:
            read_dataset(v21, so101, episodes=episodes)
        assert_one_line_error(exc.value)
        msg = str(exc.value)
        assert "row 0 is of episode 7, but the file's name gives episode 5" in msg or (
            "row 0 is of episode 5, but the file's name gives episode 7" in msg
        ), msg
        assert msg.startswith(f"{v21}: data/chunk-000/episode_00000")


def test_files_read_at_once_are_bounded_before_any_is_opened(so101, v21, v30, monkeypatch):
    monkeypatch.setattr(dataset_mod, "MAX_FILES_READ", 10)

    def refuse(*args, **kwargs):
        raise AssertionError("a data file was opened before the file bound was checked")

    with monkeypatch.context() as m:
        m.setattr(dataset_mod, "_open", refuse)
        with pytest.raises(DatasetError) as exc:
            read_dataset(v21, so101)
        assert_one_line_error(exc.value)
        assert str(exc.value) == (
            f"{v21}: the dataset has 24 data files (one episode a file), more than the 10 "
            "read at once; check its 24 episodes a part at a time with --episodes "
            "(e.g. --episodes 0-9)"
        )
        with pytest.raises(DatasetError) as exc:
            read_dataset(v21, so101, episodes=range(11))
        assert str(exc.value) == (
            f"{v21}: the 11 episodes asked for are in 11 data files, more than the 10 read "
            "at once (one episode a file); ask for fewer episodes at a time (--episodes)"
        )
    assert read_dataset(v21, so101, episodes=range(10)).episode_indices == tuple(range(10))
    assert read_dataset(v21, so101, episodes=range(14, 24)).n_frames > 0
    # files of several episodes each: all are read, bounded alike
    n_files = len(load_dataset_info(v30).data_files)
    assert n_files > 2
    monkeypatch.setattr(dataset_mod, "MAX_FILES_READ", n_files - 1)
    with pytest.raises(DatasetError, match=rf"has {n_files} data files, more than the"):
        read_dataset(v30, so101, episodes=[0])
    monkeypatch.setattr(dataset_mod, "MAX_FILES_READ", n_files)
    assert read_dataset(v30, so101, episodes=[0]).episode_indices == (0,)


def test_the_file_bound_in_the_cli(v21, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(dataset_mod, "MAX_FILES_READ", 10)
    task = _task(tmp_path)
    argv = ["diagnose", str(v21), "--task", str(task), "--units", "degrees", "--json"]
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err
    assert "more than the 10 read at once" in captured.err and "--episodes 0-9" in captured.err
    assert main([*argv, "--episodes", "0-9"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [e["episode"] for e in out["episodes"]] == list(range(10))


def test_small_files_are_joined_and_bad_rows_named_by_their_file(so101, v21, monkeypatch):
    """Rows of many files in one batch (three files at most, or 12 rows): the same
    frames, a file of other column types apart; a bad row is named by its file and its
    row there."""
    whole = read_dataset(v21, so101)
    monkeypatch.setattr(dataset_mod, "_JOIN_FILES", 3)
    _same(read_dataset(v21, so101), whole)
    monkeypatch.setattr(dataset_mod, "_BATCH_ROWS", 12)
    _same(read_dataset(v21, so101), whole)
    sub = read_dataset(v21, so101, episodes=[2, 3, 4, 20])
    assert sub.episode_indices == (2, 3, 4, 20)
    for e in sub.episodes:
        np.testing.assert_array_equal(e.state.q, whole.episode(e.index).state.q)
        np.testing.assert_array_equal(e.frame_index, whole.episode(e.index).frame_index)
    # a float64 file among float32 ones: joined apart, its values kept in float64
    path = _file(v21, 6)
    table = pq.read_table(path)
    for name in ("observation.state", "action"):
        values = np.asarray(table.column(name).combine_chunks().flatten(), dtype=np.float64)
        column = pa.FixedSizeListArray.from_arrays(pa.array(values), 6)
        table = table.set_column(table.schema.get_field_index(name), name, column)
    pq.write_table(table, path)
    mixed = read_dataset(v21, so101)
    np.testing.assert_allclose(mixed.q, whole.q, rtol=0, atol=1e-12)
    assert mixed.episode_indices == whole.episode_indices
    # a bad row is named by its own file and row
    path = _file(v21, 13)
    table = pq.read_table(path)
    fr = np.asarray(table.column("frame_index")).copy()
    fr[1] = -1
    i = table.schema.get_field_index("frame_index")
    pq.write_table(table.set_column(i, "frame_index", pa.array(fr)), path)
    for episodes in (None, [12, 13, 14]):
        with pytest.raises(DatasetError) as exc:
            read_dataset(v21, so101, episodes=episodes)
        assert str(exc.value) == (
            f"{v21}: data/chunk-000/episode_000013.parquet: frame_index must be >= 0, got -1 in row 1"
        )


def test_the_info_already_read_is_not_listed_again(so101, v21, monkeypatch):
    """read_dataset(load_dataset_info(root), ...): the files found once (100,000 take
    about 1.5 s to list) are not listed again."""
    info = load_dataset_info(v21)

    def refuse(*args, **kwargs):
        raise AssertionError("the data files were listed again")

    monkeypatch.setattr(dataset_mod, "_list_data_files", refuse)
    part = read_dataset(info, so101, episodes=[4])
    assert part.episode_indices == (4,) and part.info is info
    assert read_dataset(info, so101).episode_indices == tuple(range(N))
