"""Writing LeRobot datasets: episodes in the v3.0 layout lerobot 0.4 writes, with pyarrow.

The folder (``LeRobotDataset`` v3.0, as ``lerobot-record`` leaves it without cameras)::

    DATASET/
      meta/info.json                            codebase_version, robot_type, totals, fps,
                                                splits, data_path, features
      meta/tasks.parquet                        task_index per task text (pandas index)
      meta/episodes/chunk-000/file-000.parquet  one row per episode: tasks, length, where
                                                its frames are, its statistics
      meta/stats.json                           statistics over all frames, per feature
      data/chunk-000/file-000.parquet           one row per frame: action,
                                                observation.state (fixed-size lists of
                                                float32), timestamp (float32),
                                                frame_index, episode_index, index,
                                                task_index (int64)

Features are named and typed as lerobot's ``hw_to_dataset_features`` makes them from a
robot driver (``{"dtype": "float32", "shape": [6], "names": [...]}``) followed by its
``DEFAULT_FEATURES``; ``info.json`` is ``create_empty_dataset_info`` with the totals
filled in. The statistics are lerobot's keys (``min``, ``max``, ``mean``, ``std``,
``count``, ``q01``, ``q10``, ``q50``, ``q90``, ``q99``); quantiles come from the frames
themselves (the inverse of the empirical distribution, which lerobot estimates from a
histogram; they agree to its bin width), and those of several episodes are
combined as lerobot does (count-weighted).

pyarrow is the ``lerobot`` extra, imported when a dataset is written.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from planner.errors import InputError
from planner.io.folders import check_output_folder, output_folder
from planner.lerobot.dataset import INFO_PATH
from planner.lerobot.errors import MissingDependency

__all__ = [
    "CODEBASE_VERSION",
    "DATA_PATH",
    "LeRobotEpisode",
    "check_dataset_folder",
    "write_lerobot_dataset",
]

CODEBASE_VERSION = "v3.0"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
TASKS_PATH = "meta/tasks.parquet"
STATS_PATH = "meta/stats.json"
CHUNKS_SIZE = 1000
DATA_FILES_SIZE_IN_MB = 100
VIDEO_FILES_SIZE_IN_MB = 200
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
_SCALARS = (
    ("timestamp", "float32"),
    ("frame_index", "int64"),
    ("episode_index", "int64"),
    ("index", "int64"),
    ("task_index", "int64"),
)
MAX_FRAMES = 10_000_000
"""Most frames one written dataset may hold (an hour at 1000 fps is 3.6 million)."""
_REPO_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*(/[A-Za-z0-9][A-Za-z0-9._-]*)?$")


def _pyarrow():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise MissingDependency(
            "writing LeRobot datasets needs pyarrow, which is not installed: "
            "pip install 'fiveaxis-planner[lerobot]'"
        ) from None
    return pa, pq


@dataclass(frozen=True, eq=False)
class LeRobotEpisode:
    """One episode to write.

    Attributes:
        task: the task in words (LeRobot's ``task``).
        action: (K, W) the commanded values per frame, in LeRobot units.
        state: (K, W) ``observation.state`` per frame (default: the action; a plan's
            state is where the command puts the arm).
    """

    task: str
    action: np.ndarray = field(repr=False)
    state: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        text = " ".join(str(self.task).split())
        if not text:
            raise InputError("an episode's task text must not be empty")
        object.__setattr__(self, "task", text)
        a = np.array(self.action, dtype=float)
        if a.ndim != 2 or a.shape[0] < 1 or a.shape[1] < 1:
            raise InputError(f"an episode's action must be (frames, values), got shape {a.shape}")
        s = a if self.state is None else np.array(self.state, dtype=float)
        if s.shape != a.shape:
            raise InputError(f"state shape {s.shape} differs from the action's {a.shape}")
        for what, m in (("action", a), ("state", s)):
            if not np.all(np.isfinite(m)):
                raise InputError(f"an episode's {what} holds NaN or infinite values")
        object.__setattr__(self, "action", a)
        object.__setattr__(self, "state", s)

    @property
    def n_frames(self) -> int:
        return int(self.action.shape[0])


def check_dataset_folder(path: str | os.PathLike, force: bool = False) -> Path:
    """The dataset folder to write, or a one-line error: parent missing, a file in the way,
    an existing folder without ``force``, or with it one that is not a LeRobot dataset."""
    return check_output_folder(path, INFO_PATH, "dataset folder", force)


def _feature_stats(x: np.ndarray) -> dict[str, np.ndarray]:
    """lerobot's per-episode statistics of one feature: (K,) or (K, W) -> per column."""
    m = x.reshape(x.shape[0], -1)
    out = {
        "min": m.min(axis=0),
        "max": m.max(axis=0),
        "mean": m.mean(axis=0, dtype=np.float64),
        "std": m.std(axis=0, dtype=np.float64),
        "count": np.array([m.shape[0]]),
    }
    if m.shape[0] < 2:  # lerobot: quantiles of a single frame are its mean
        qs = [out["mean"].copy() for _ in QUANTILES]
    else:
        qs = list(np.quantile(m.astype(np.float64), QUANTILES, axis=0, method="inverted_cdf"))
    for q, v in zip(QUANTILES, qs, strict=True):
        out[f"q{int(q * 100):02d}"] = np.asarray(v)
    return out


def _aggregate(stats: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """lerobot's ``aggregate_feature_stats``: pooled mean and variance, count-weighted
    quantiles."""
    counts = np.array([s["count"][0] for s in stats], dtype=np.float64)
    total = counts.sum()
    means = np.stack([s["mean"] for s in stats])
    mean = (means * counts[:, None]).sum(axis=0) / total
    var = ((np.stack([s["std"] for s in stats]) ** 2 + (means - mean) ** 2) * counts[:, None]).sum(
        axis=0
    ) / total
    out = {
        "min": np.min(np.stack([s["min"] for s in stats]), axis=0),
        "max": np.max(np.stack([s["max"] for s in stats]), axis=0),
        "mean": mean,
        "std": np.sqrt(var),
        "count": np.array([int(total)]),
    }
    for q in QUANTILES:
        key = f"q{int(q * 100):02d}"
        out[key] = (np.stack([s[key] for s in stats]) * counts[:, None]).sum(axis=0) / total
    return out


def _lists(stats: dict[str, np.ndarray]) -> dict[str, list]:
    return {k: np.asarray(v).tolist() for k, v in stats.items()}


def _pandas_metadata(pa_version: str) -> bytes:
    """The schema metadata pandas' ``to_parquet`` writes for lerobot's tasks table (a
    ``task_index`` column over an index of task texts)."""
    return json.dumps(
        {
            "index_columns": ["__index_level_0__"],
            "column_indexes": [
                {
                    "name": None,
                    "field_name": None,
                    "pandas_type": "unicode",
                    "numpy_type": "object",
                    "metadata": {"encoding": "UTF-8"},
                }
            ],
            "columns": [
                {
                    "name": "task_index",
                    "field_name": "task_index",
                    "pandas_type": "int64",
                    "numpy_type": "int64",
                    "metadata": None,
                },
                {
                    "name": None,
                    "field_name": "__index_level_0__",
                    "pandas_type": "unicode",
                    "numpy_type": "object",
                    "metadata": None,
                },
            ],
            "attributes": {},
            "creator": {"library": "pyarrow", "version": pa_version},
            "pandas_version": "2.3.3",
        }
    ).encode()


def _hf_features(features: dict) -> bytes:
    """The ``huggingface`` schema metadata ``datasets`` 4 writes for these features."""
    hf = {}
    for key, ft in features.items():
        if ft["shape"] == [1]:
            hf[key] = {"dtype": ft["dtype"], "_type": "Value"}
        else:
            hf[key] = {
                "feature": {"dtype": ft["dtype"], "_type": "Value"},
                "length": ft["shape"][0],
                "_type": "List",
            }
    return json.dumps({"info": {"features": hf}}).encode()


def write_lerobot_dataset(
    root: str | os.PathLike,
    episodes: Sequence[LeRobotEpisode],
    *,
    names: Sequence[str],
    fps: int,
    robot_type: str | None,
    force: bool = False,
) -> Path:
    """Write ``episodes`` as a LeRobot v3.0 dataset folder.

    Args:
        root: the dataset folder; its parent must exist. It is built beside the target and
            moved into place when complete.
        episodes: the episodes, written as ``episode_index`` 0, 1, ...
        names: the entry names of ``action`` and ``observation.state`` (the robot
            driver's, e.g. ``shoulder_pan.pos`` ... ``gripper.pos``).
        fps: frames per second (a whole number, as lerobot stores it).
        robot_type: LeRobot's robot type (``so_follower``), or None.
        force: replace an existing dataset folder (never a folder of anything else).

    Returns:
        The folder written.

    Raises:
        InputError: no episodes, widths that differ from ``names``, a bad fps, a folder
            in the way.
        OutputExistsError: the folder exists and ``force`` is False.
        MissingDependency: pyarrow is not installed.
    """
    names = [str(n) for n in names]
    if not names or len(set(names)) != len(names):
        raise InputError(f"feature names must be distinct and not empty, got {names}")
    if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)):
        if not (isinstance(fps, float) and math.isfinite(fps) and fps == int(fps)):
            raise InputError(f"a LeRobot dataset's fps is a whole number, got {fps!r}")
    fps = int(fps)
    if fps <= 0:
        raise InputError(f"fps must be > 0, got {fps}")
    episodes = list(episodes)
    if not episodes:
        raise InputError("a dataset needs at least one episode")
    width = len(names)
    for i, ep in enumerate(episodes):
        if ep.action.shape[1] != width:
            raise InputError(
                f"episode {i} has {ep.action.shape[1]} values per frame but {width} names"
            )
    total = sum(ep.n_frames for ep in episodes)
    if total > MAX_FRAMES:
        raise InputError(f"{total} frames are more than the {MAX_FRAMES} one dataset may hold")
    check_dataset_folder(root, force)
    pa, pq = _pyarrow()

    vector = {"dtype": "float32", "shape": [width], "names": names}
    features = {"action": dict(vector), "observation.state": dict(vector)}
    for key, dtype in _SCALARS:
        features[key] = {"dtype": dtype, "shape": [1], "names": None}

    tasks: list[str] = []
    for ep in episodes:
        if ep.task not in tasks:
            tasks.append(ep.task)

    columns: dict[str, list[np.ndarray]] = {k: [] for k in features}
    ep_stats: list[dict[str, dict[str, np.ndarray]]] = []
    rows: list[dict] = []
    start = 0
    for e, ep in enumerate(episodes):
        n = ep.n_frames
        frame = {
            "action": ep.action.astype(np.float32),
            "observation.state": ep.state.astype(np.float32),
            "timestamp": (np.arange(n) / fps).astype(np.float32),
            "frame_index": np.arange(n, dtype=np.int64),
            "episode_index": np.full(n, e, dtype=np.int64),
            "index": np.arange(start, start + n, dtype=np.int64),
            "task_index": np.full(n, tasks.index(ep.task), dtype=np.int64),
        }
        stats = {k: _feature_stats(v) for k, v in frame.items()}
        for k, v in frame.items():
            columns[k].append(v)
        ep_stats.append(stats)
        row = {
            "episode_index": e,
            "tasks": [ep.task],
            "length": n,
            "data/chunk_index": 0,
            "data/file_index": 0,
            "dataset_from_index": start,
            "dataset_to_index": start + n,
        }
        for k, s in stats.items():
            for stat, value in _lists(s).items():
                row[f"stats/{k}/{stat}"] = value
        row["meta/episodes/chunk_index"] = 0
        row["meta/episodes/file_index"] = 0
        rows.append(row)
        start += n

    arrays = []
    for key, ft in features.items():
        values = np.concatenate(columns[key])
        if ft["shape"] == [1]:
            arrays.append(pa.array(values))
        else:
            flat = pa.array(np.ascontiguousarray(values).reshape(-1))
            kind = pa.list_(pa.field("element", flat.type), width)  # as datasets 4 names it
            arrays.append(pa.FixedSizeListArray.from_arrays(flat, type=kind))
    data = pa.Table.from_arrays(arrays, names=list(features)).replace_schema_metadata(
        {"huggingface": _hf_features(features)}
    )
    episodes_table = pa.Table.from_pylist(rows)
    tasks_table = pa.Table.from_arrays(
        [pa.array(range(len(tasks)), pa.int64()), pa.array(tasks, pa.string())],
        names=["task_index", "__index_level_0__"],
    ).replace_schema_metadata({"pandas": _pandas_metadata(pa.__version__)})
    stats_all = {k: _lists(_aggregate([s[k] for s in ep_stats])) for k in features}
    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": robot_type,
        "total_episodes": len(episodes),
        "total_frames": total,
        "total_tasks": len(tasks),
        "chunks_size": CHUNKS_SIZE,
        "data_files_size_in_mb": DATA_FILES_SIZE_IN_MB,
        "video_files_size_in_mb": VIDEO_FILES_SIZE_IN_MB,
        "fps": fps,
        "splits": {"train": f"0:{len(episodes)}"},
        "data_path": DATA_PATH,
        "video_path": None,
        "features": features,
    }

    with output_folder(root, INFO_PATH, "dataset folder", force) as tmp:
        for sub in ("meta/episodes/chunk-000", "data/chunk-000"):
            (tmp / sub).mkdir(parents=True)
        pq.write_table(data, tmp / DATA_PATH.format(chunk_index=0, file_index=0))
        pq.write_table(episodes_table, tmp / EPISODES_PATH.format(chunk_index=0, file_index=0))
        pq.write_table(tasks_table, tmp / TASKS_PATH)
        for rel, doc in ((STATS_PATH, stats_all), (INFO_PATH, info)):
            (tmp / rel).write_text(
                json.dumps(doc, indent=4, ensure_ascii=False, allow_nan=False), encoding="utf-8"
            )
    return Path(root).expanduser()


def valid_repo_id(repo_id: str) -> str:
    """``repo_id`` if it is a Hugging Face dataset name (``user/name`` or ``name``), else a
    one-line error."""
    if not isinstance(repo_id, str) or len(repo_id) > 96 or not _REPO_ID.match(repo_id):
        raise InputError(
            f"repo id must look like user/name (letters, digits, '.', '_', '-'), got {repo_id!r}"
        )
    return repo_id
