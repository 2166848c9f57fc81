"""Dataset timestamps against info.json's fps, and times into each episode.

LeRobot writes ``timestamp = frame_index / fps``, seconds from 0 in each episode. The
reader compares each episode's median frame step with ``1 / fps``: milliseconds (and
micro-, nanoseconds) are a one-line error that says to divide them, another step far from
``1 / fps`` a one-line warning; times are handed on from each episode's start, so Unix
times give time into the episode and LeRobot's own stay as they are.
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")

from fuzzing import assert_one_line_error  # noqa: E402
from lerobot_data import (  # noqa: E402
    pan_axis_point,
    radial_axis,
    smooth_random_episodes,
    target_episodes,
    write_dataset,
)

import planner.lerobot.dataset as dataset_mod  # noqa: E402
from planner.cli import main  # noqa: E402
from planner.lerobot import DatasetError, read_dataset  # noqa: E402
from planner.model import UnitsWarning  # noqa: E402

FPS = 30


def _rewrite(root, change) -> None:
    """Apply ``change(table) -> table`` to every data file."""
    for path in sorted((root / "data").rglob("*.parquet")):
        pq.write_table(change(pq.read_table(path)), path)


def _set_column(table, name, values, typ=None):
    i = table.schema.get_field_index(name)
    return table.set_column(i, name, pa.array(values, typ))


def _timestamps(root, fn) -> None:
    """timestamp := fn(frame_index, episode_index, timestamp), as float64."""

    def change(t):
        fr = np.asarray(t.column("frame_index"), dtype=np.int64)
        ep = np.asarray(t.column("episode_index"), dtype=np.int64)
        ts = np.asarray(t.column("timestamp"), dtype=np.float64)
        return _set_column(t, "timestamp", np.asarray(fn(fr, ep, ts), dtype=np.float64))

    _rewrite(root, change)


def _drop_rows(root, keep) -> None:
    """Keep the rows where keep(frame_index, episode_index) is true (frames lost)."""

    def change(t):
        fr = np.asarray(t.column("frame_index"))
        ep = np.asarray(t.column("episode_index"))
        return t.filter(pa.array(keep(fr, ep)))

    _rewrite(root, change)
    info_file = root / "meta" / "info.json"
    info = json.loads(info_file.read_text())
    info.pop("total_frames")
    info_file.write_text(json.dumps(info))


@pytest.fixture()
def three(so101, tmp_path):
    """3 episodes of 20 frames at 30 fps, LeRobot's float32 timestamps, two files."""
    episodes = smooth_random_episodes(so101, 3, 20, seed=5)
    return write_dataset(tmp_path / "ds", so101, episodes, frames_per_file=30, fps=FPS)


def _read(root, robot, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ds = read_dataset(root, robot, **kw)
    return ds, [w for w in caught if issubclass(w.category, UnitsWarning)]


# --------------------------------------------------------------------------- refusals


@pytest.mark.parametrize(
    ("factor", "unit", "divisor"),
    [(1e3, "milliseconds", "1,000"), (1e6, "microseconds", "1,000,000")],
)
def test_timestamps_in_milliseconds_are_refused_with_the_fix(so101, three, factor, unit, divisor):
    _timestamps(three, lambda fr, ep, ts: fr / FPS * factor)
    with pytest.raises(DatasetError) as e:
        read_dataset(three, so101)
    assert_one_line_error(e.value)
    msg = str(e.value)
    assert msg.startswith(f"{three}: the timestamps look like {unit}, not seconds: episode 0 ")
    assert "3 of 3 episodes so" in msg
    assert msg.endswith(f"divide the timestamp column by {divisor}")
    # the step and the ratio it names: 33.33 (ms) a frame, 1,000 times 1/30 s
    step = float(msg.split(" steps ")[1].split(" ")[0])
    assert step == pytest.approx(factor / FPS, rel=1e-3)
    # divided as it says, the dataset reads, and its times are LeRobot's again
    _timestamps(three, lambda fr, ep, ts: ts / factor)
    ds, notes = _read(three, so101)
    assert not notes
    for e in ds.episodes:
        np.testing.assert_allclose(e.timestamp, e.frame_index / FPS, rtol=0, atol=1e-9)


def test_one_episode_in_milliseconds_is_named(so101, three):
    _timestamps(three, lambda fr, ep, ts: np.where(ep == 2, fr / FPS * 1000.0, ts))
    with pytest.raises(DatasetError, match=r"episode 2 steps 33\.33 a frame") as e:
        read_dataset(three, so101)
    assert "(1,000 times; 1 of 3 episodes so)" in str(e.value)
    # the other episodes read alone
    ds, notes = _read(three, so101, episodes=[0, 1])
    assert ds.episode_indices == (0, 1) and not notes


def test_milliseconds_in_the_cli_exit_2_with_one_line(three, tmp_path, capsys):
    task = tmp_path / "task.toml"
    task.write_text(
        'robot = "so101"\n\n[[targets]]\nname = "grasp"\npoint = [0.25, 0.0, 0.1]\n'
        'approach = { kind = "axis_free_roll", axis = [0.0, 0.0, -1.0] }\n'
        "tolerance_deg = 5.0\ntolerance_mm = 5.0\n"
    )
    _timestamps(three, lambda fr, ep, ts: fr * (1000.0 / FPS))
    assert main(["diagnose", str(three), "--task", str(task), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err
    assert "look like milliseconds" in captured.err
    assert "divide the timestamp column by 1,000" in captured.err


# --------------------------------------------------------------------------- times into the episode


def test_unix_times_become_time_into_each_episode(so101, three):
    lerobot, notes = _read(three, so101)
    assert not notes
    start = {0: 1.7e9, 1: 1.7e9 + 3600.0, 2: 1.75e9}
    _timestamps(three, lambda fr, ep, ts: np.vectorize(start.get)(ep) + fr / FPS)
    ds, notes = _read(three, so101)
    assert not notes
    for a, b in zip(ds.episodes, lerobot.episodes, strict=True):
        assert a.timestamp[0] == 0.0
        np.testing.assert_allclose(a.timestamp, b.timestamp, rtol=0, atol=1e-6)
        np.testing.assert_allclose(a.timestamp[-1], 19 / FPS, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(ds.q, lerobot.q)


def test_lerobot_timestamps_are_kept_as_they_are(so101, three):
    """frame_index / fps from 0, dropped frames and all (episode 1 lost its first three,
    episode 2 frame 10): the times stay the recorded ones, exactly. In Unix time the same
    episodes count from their first frame in the data."""
    _drop_rows(three, lambda fr, ep: ~(((ep == 1) & (fr < 3)) | ((ep == 2) & (fr == 10))))
    ds, notes = _read(three, so101)
    assert not notes
    for e in ds.episodes:  # the float32 values written, frame_index / fps
        written = (e.frame_index / FPS).astype(np.float32).astype(np.float64)
        np.testing.assert_array_equal(e.timestamp, written)
    assert ds.episode(1).timestamp[0] == np.float32(3 / FPS)  # frame 3 at 0.1 s, as written
    _timestamps(three, lambda fr, ep, ts: 1.7e9 + 100.0 * ep + fr / FPS)
    unix, notes = _read(three, so101)
    assert not notes
    for e in unix.episodes:
        first = e.frame_index[0]
        np.testing.assert_allclose(e.timestamp, (e.frame_index - first) / FPS, atol=1e-6)
    assert unix.episode(1).timestamp[0] == 0.0
    assert unix.episode(2).timestamp[10] == pytest.approx(11 / FPS, abs=1e-6)  # frame 11


def test_times_count_from_the_first_frame_whatever_frame_index_says(so101, three):
    """A frame_index that does not count from the episode's start (a dataset-wide
    counter): Unix times and times from 0 both give time from the first frame."""

    def shift(t):
        fr = np.asarray(t.column("frame_index"), dtype=np.int64)
        ep = np.asarray(t.column("episode_index"), dtype=np.int64)
        return _set_column(t, "frame_index", fr + 1000 * ep)

    _rewrite(three, shift)
    for start in (0.0, 1.7e9):
        _timestamps(three, lambda fr, ep, ts, s=start: s + 50.0 * ep + (fr - 1000 * ep) / FPS)
        ds, notes = _read(three, so101)
        assert not notes
        for e in ds.episodes:
            np.testing.assert_allclose(e.timestamp, np.arange(20) / FPS, rtol=0, atol=1e-6)


def test_jitter_and_a_pause_are_in_step(so101, three):
    """A recorder's clock: steps within 20 % of 1/fps, and one pause of an hour (the
    median step is 1/fps): no warning, times from the episode's start."""
    rng = np.random.default_rng(3)
    jitter = rng.uniform(0.8, 1.2, 60) / FPS

    def clock(fr, ep, ts):
        out = np.empty(fr.size)
        for e in np.unique(ep):
            rows = np.flatnonzero(ep == e)
            steps = jitter[fr[rows]].copy()
            steps[0] = 0.0
            if e == 1:
                steps[10] += 3600.0
            out[rows] = 1.7e9 + np.cumsum(steps)
        return out

    _timestamps(three, clock)
    ds, notes = _read(three, so101)
    assert not notes
    steps = jitter.copy()
    steps[0] = 0.0
    np.testing.assert_allclose(ds.episode(0).timestamp, np.cumsum(steps[:20]), atol=1e-6)
    assert ds.episode(1).timestamp[10] == pytest.approx(3600.0 + np.sum(steps[1:11]), abs=1e-6)


def test_grasp_time_in_the_cli_is_time_into_the_episode(so101, tmp_path, capsys):
    c = pan_axis_point(so101)
    point = np.array([c[0] + 0.30, c[1], 0.15])
    radial = radial_axis(so101, point)
    episodes, truths = target_episodes(so101, point, radial, [(radial, None, "fine")])
    root = write_dataset(tmp_path / "ds", so101, episodes, fps=FPS)
    task = tmp_path / "task.toml"
    vec = ", ".join(repr(float(x)) for x in point)
    axis = ", ".join(repr(float(x)) for x in radial)
    task.write_text(
        f'robot = "so101"\n\n[[targets]]\nname = "grasp"\npoint = [{vec}]\n'
        f'approach = {{ kind = "axis_free_roll", axis = [{axis}] }}\n'
        "tolerance_deg = 5.0\ntolerance_mm = 5.0\n"
    )

    def grasp_times():
        assert main(["diagnose", str(root), "--task", str(task), "--json"]) == 0
        captured = capsys.readouterr()
        assert "warning" not in captured.err
        return [
            (e["grasp_frame"], e["grasp_time_ms"]) for e in json.loads(captured.out)["episodes"]
        ]

    lerobot = grasp_times()
    frame = truths[0].grasp_frame
    assert lerobot[0][0] == frame
    assert lerobot[0][1] == pytest.approx(1000.0 * frame / FPS, abs=1e-3)
    _timestamps(root, lambda fr, ep, ts: 1.7e9 + fr / FPS)
    unix = grasp_times()
    assert unix[0][0] == frame
    assert unix[0][1] == pytest.approx(1000.0 * frame / FPS, abs=1e-3)  # not 1.7e12 ms


# --------------------------------------------------------------------------- warnings


def test_a_step_far_from_fps_is_a_one_line_warning(so101, three):
    """info.json says 10 fps, the data were recorded at 30 Hz: a warning naming both
    steps; the times are the timestamps."""
    info_file = three / "meta" / "info.json"
    info = json.loads(info_file.read_text())
    info["fps"] = 10
    info_file.write_text(json.dumps(info))
    ds, notes = _read(three, so101)
    assert len(notes) == 1
    msg = str(notes[0].message)
    assert "\n" not in msg
    assert msg.startswith(f"{three}: the timestamps step 0.03333 s a frame in episode 0 ")
    assert "(3 of 3 episodes so), 0.333 times the 0.1 s of info.json's fps 10" in msg
    assert msg.endswith("times are reported from the timestamps")
    for e in ds.episodes:
        np.testing.assert_allclose(e.timestamp, e.frame_index / 30.0, rtol=0, atol=1e-6)


def test_steps_within_the_factor_are_in_step_and_beyond_it_warned(so101, three):
    limit = dataset_mod._STEP_FACTOR
    assert limit == 1.5
    for factor, warned in ((1.45, False), (1 / 1.45, False), (1.6, True), (1 / 1.6, True)):
        _timestamps(three, lambda fr, ep, ts, f=factor: fr / FPS * f)
        _, notes = _read(three, so101)
        assert bool(notes) is warned, factor
        if warned:
            assert f"{factor:.3g} times the 0.03333 s" in str(notes[0].message)
    # frame numbers as timestamps (a step of 1 at 30 fps): 30 times, warned
    _timestamps(three, lambda fr, ep, ts: fr.astype(float))
    _, notes = _read(three, so101)
    assert len(notes) == 1 and "30 times the 0.03333 s" in str(notes[0].message)


# --------------------------------------------------------------------------- the median steps


def test_median_steps_by_blocks_match_a_plain_median(monkeypatch):
    """Each episode's median of diff(timestamp) / diff(frame_index), blocks of episodes
    sorted at once and a long episode alone, against np.median episode by episode."""
    rng = np.random.default_rng(11)
    lengths = rng.integers(1, 40, 300)
    lengths[[5, 77, 200]] = [400, 1, 900]  # longer than a block, one frame
    ep = np.repeat(np.arange(lengths.size), lengths)
    fr = np.concatenate([np.sort(rng.choice(3 * n, n, replace=False)) for n in lengths])
    ts = np.concatenate(
        [np.cumsum(rng.uniform(0.01, 0.05, n)) + rng.uniform(0, 1e9) for n in lengths]
    )
    starts = np.concatenate([[0], np.cumsum(lengths)])
    monkeypatch.setattr(dataset_mod, "_BATCH_ROWS", 128)
    got = dataset_mod._median_steps(fr, ts, starts)
    for e, (a, b) in enumerate(zip(starts[:-1], starts[1:], strict=True)):
        if b - a < 2:
            assert math.isnan(got[e])
        else:
            want = np.median(np.diff(ts[a:b]) / np.diff(fr[a:b]))
            assert got[e] == pytest.approx(want, rel=1e-12), e
    assert np.array_equal(ep[starts[:-1]], np.arange(lengths.size))
