"""Reading recorded LeRobot datasets into the planner's joint angles.

The layout (``LeRobotDataset`` v3.0; of v2.x, whose metadata are JSON Lines files, this
reader needs only what differs in its ``data_path``)::

    DATASET/
      meta/info.json                         fps, total_episodes, features and their names
      meta/episodes/chunk-000/file-000.parquet   per-episode metadata (not needed here)
      data/chunk-000/file-000.parquet        one row per frame: observation.state, action,
      data/chunk-000/file-001.parquet        episode_index, frame_index, timestamp, ...

``info.json`` names the entries of the vector features, e.g. ``observation.state`` of an
SO-101 is ``shoulder_pan.pos, shoulder_lift.pos, elbow_flex.pos, wrist_flex.pos,
wrist_roll.pos, gripper.pos``; a LeKiwi's is ``arm_shoulder_pan.pos ... arm_gripper.pos,
x.vel, y.vel, theta.vel``. The reader maps those names onto the robot's joints (by
LeRobot motor name, :func:`planner.lerobot.units.motor_names`), converts the arm to radians
with :class:`~planner.lerobot.units.LeRobotUnits`, keeps the gripper in its 0..100 units,
and turns the base's ``theta.vel`` from LeRobot's deg/s into rad/s (``x.vel``, ``y.vel``
are m/s already).

pyarrow is an optional dependency (the ``lerobot`` extra), imported when a dataset is read.
"""

from __future__ import annotations

import math
import re
import string
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planner.io import DocumentError, decode_utf8, parse_json, path_kind, read_bounded
from planner.lerobot.calibration import Calibration
from planner.lerobot.errors import DatasetError, MissingDependency
from planner.lerobot.robot_types import BIMANUAL_ARMS
from planner.lerobot.units import LeRobotUnits, NormMode, motor_names
from planner.model import ConventionNote, Robot, radians_hint
from planner.model.mixups import RADIANS_BOUND

__all__ = [
    "MAX_DATA_FILES",
    "MAX_EPISODES",
    "MAX_INFO_BYTES",
    "MAX_JOINT_VALUE",
    "DatasetInfo",
    "FeatureMap",
    "Track",
    "Episode",
    "Dataset",
    "NaNRowsError",
    "load_dataset_info",
    "map_features",
    "read_dataset",
]

INFO_PATH = "meta/info.json"
V3_DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
V2_DATA_PATH = "data/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.parquet"
STATE = "observation.state"
ACTION = "action"
BASE_VELOCITY_NAMES = ("x.vel", "y.vel", "theta.vel")
_REQUIRED_COLUMNS = ("episode_index", "frame_index", "timestamp")
_MAX_LISTED = 10
MAX_INFO_BYTES = 4_000_000
"""Largest ``meta/info.json`` read (LeRobot's are a few kilobytes)."""
MAX_EPISODES = 1_000_000
"""Most episodes a dataset's ``total_episodes`` may list (the largest public LeRobot
datasets hold about 100,000); 1e13 once asked for 72.8 TiB."""
MAX_DATA_FILES = 100_000
"""Most data files a dataset may have."""
MAX_JOINT_VALUE = 1e5
"""Largest size of a recorded value the reader uses (LeRobot degrees, -100..100 units,
the gripper's 0..100, base velocities): beyond it a value is corrupt, not a pose."""
_MAX_FPS = 10_000.0
_MAX_WILDCARD_PARTS = 3  # path components of data_path with placeholders
_MAX_FIELD_WIDTH = 20  # of a placeholder's format ({chunk_index:03d} has 3)
_TEMPLATE_FIELDS = {
    "data_path": ("chunk_index", "file_index", "episode_chunk", "episode_index"),
    "video_path": ("video_key", "chunk_index", "file_index", "episode_chunk", "episode_index"),
}


def _pyarrow():
    try:
        import pyarrow as pa
        import pyarrow.compute  # noqa: F401  (loads pa.compute, used for null rows)
        import pyarrow.parquet as pq
    except ImportError:
        raise MissingDependency(
            "reading LeRobot datasets needs pyarrow, which is not installed: "
            "pip install 'fiveaxis-planner[lerobot]'"
        ) from None
    return pa, pq


def _listing(items: Sequence[Any], more: int = 0) -> str:
    shown = ", ".join(str(i) for i in items[:_MAX_LISTED])
    rest = len(items) - min(len(items), _MAX_LISTED) + more
    return shown + (f" and {rest} more" if rest > 0 else "")


# --------------------------------------------------------------------------- metadata


@dataclass(frozen=True)
class DatasetInfo:
    """What ``meta/info.json`` says, and the data files found.

    Attributes:
        root: the dataset folder.
        codebase_version: LeRobot's dataset format version (``"v3.0"``).
        robot_type: LeRobot's robot type (``"so101_follower"``), or None.
        fps: frames per second.
        total_episodes: number of episodes the metadata lists.
        total_frames: number of frames the metadata lists (None when absent).
        features: the ``features`` object (name -> dtype, shape, names).
        data_files: the data parquet files, in order.
    """

    root: Path
    codebase_version: str
    robot_type: str | None
    fps: float
    total_episodes: int
    total_frames: int | None
    features: Mapping[str, Mapping[str, Any]] = field(repr=False)
    data_files: tuple[Path, ...] = field(repr=False)

    def feature_names(self, key: str) -> tuple[str, ...]:
        """The entry names of a vector feature (``observation.state``, ``action``)."""
        if key not in self.features:
            raise DatasetError(
                f"{self.root}: info.json has no feature {key!r}; features are: "
                f"{', '.join(self.features)}"
            )
        ft = self.features[key]
        names = ft.get("names") if isinstance(ft, Mapping) else None
        if isinstance(names, Mapping) and len(names) == 1:  # v2.0: {"motors": [...]}
            names = next(iter(names.values()))
        if not isinstance(names, (list, tuple)) or not all(isinstance(n, str) for n in names):
            raise DatasetError(
                f"{self.root}: info.json feature {key!r} has no list of entry names (got {names!r})"
            )
        shape = ft.get("shape")
        if isinstance(shape, (list, tuple)) and len(shape) == 1 and shape[0] != len(names):
            raise DatasetError(
                f"{self.root}: info.json feature {key!r} has shape {list(shape)} but "
                f"{len(names)} names"
            )
        return tuple(names)


def _shown(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _template_glob(info_file: Path, key: str, template: Any) -> str:
    """The glob pattern of a path template of info.json (``data_path``, ``video_path``),
    after checking that it stays inside the dataset folder: a relative path, no ``..``, no
    glob characters of its own, only LeRobot's placeholders, well-formed format specs.

    Raises:
        DatasetError: the template is not one of those (one line, naming what is wrong).
    """
    where = f"{info_file}: {key}"
    if not isinstance(template, str) or not template or len(template) > 1000:
        raise DatasetError(
            f"{where} must be a relative path template (a string), got {_shown(template)}"
        )
    try:
        parts = list(string.Formatter().parse(template))
    except ValueError as exc:
        raise DatasetError(f"{where} {_shown(template)} is not a valid template ({exc})") from None
    pattern = ""
    for literal, name, spec, conversion in parts:
        if any(c in literal for c in "*?[]\\"):
            raise DatasetError(
                f"{where} {_shown(template)} contains glob or escape characters; a LeRobot "
                "template names files with {chunk_index:03d}-style placeholders only"
            )
        pattern += literal
        if name is None:
            continue
        known = _TEMPLATE_FIELDS[key]
        if name not in known or conversion is not None:
            raise DatasetError(
                f"{where} {_shown(template)} uses the placeholder {{{name[:40]}}}; "
                f"the placeholders are: {', '.join(known)}"
            )
        widths = [int(n) for n in re.findall(r"\d+", spec or "")]
        if any(w > _MAX_FIELD_WIDTH for w in widths):  # {chunk_index:999999999d}: 1 GB
            raise DatasetError(
                f"{where} {_shown(template)}: {{{name}:{spec[:40]}}} is too wide; a "
                f"placeholder's width is at most {_MAX_FIELD_WIDTH} (LeRobot's: 03d)"
            )
        try:
            format(0 if name != "video_key" else "x", spec or "")
        except ValueError:
            raise DatasetError(
                f"{where} {_shown(template)}: {{{name}:{spec}}} is not a valid format"
            ) from None
        if not pattern.endswith("*"):  # placeholders side by side: one wildcard ("**" recurses)
            pattern += "*"
    parts_of = Path(pattern).parts
    if sum("*" in part for part in parts_of) > _MAX_WILDCARD_PARTS or len(parts_of) > 16:
        # each wildcard folder level multiplies the folders searched (two symbolic links
        # back up in a folder doubled them per level)
        raise DatasetError(
            f"{where} {_shown(template)} has more than {_MAX_WILDCARD_PARTS} folder levels "
            "with placeholders (LeRobot's have one: data/chunk-NNN/)"
        )
    if Path(pattern).is_absolute() or pattern.startswith("~") or ".." in parts_of:
        raise DatasetError(
            f"{where} {_shown(template)} leads outside the dataset folder; paths in "
            "info.json are relative to it, without '..'"
        )
    return pattern


def _glob(root: Path, pattern: str, info_file: Path):
    """``root.glob(pattern)``, with pathlib's refusals (an empty part) as one-line errors."""
    try:
        yield from root.glob(pattern)
    except (ValueError, IndexError) as exc:
        raise DatasetError(
            f"{info_file}: data_path gives the pattern {pattern!r}, which "
            f"cannot be searched ({exc})"
        ) from None


def _inside(root: Path, path: Path, what: str) -> Path:
    """``path`` with its symbolic links resolved, if that lies inside ``root`` (resolved)."""
    real = path.resolve()
    top = root.resolve()
    if real != top and top not in real.parents:
        raise DatasetError(
            f"{root}: {what} leads outside the dataset folder (to {str(real)[:200]}); "
            "a dataset's files must be inside its folder"
        )
    return real


def load_dataset_info(root: str | Path) -> DatasetInfo:
    """Read ``meta/info.json`` and find the data files.

    Raises:
        DatasetError: the folder is missing, is not a LeRobot dataset (names the missing
            file), or its metadata is malformed.
    """
    r = Path(root).expanduser()
    kind, detail = path_kind(r)
    if kind == "missing":
        raise DatasetError(f"dataset folder not found: {r}")
    if kind == "bad_name":
        raise DatasetError(f"dataset folder {str(r)[:200]!r} cannot be opened ({detail})")
    if kind != "folder":
        raise DatasetError(f"{r} is not a folder; a LeRobot dataset is a folder with {INFO_PATH}")
    info_file = r / INFO_PATH
    kind, detail = path_kind(info_file)
    if kind == "missing":
        raise DatasetError(f"{r} is not a LeRobot dataset: {INFO_PATH} is missing")
    if kind != "file":  # a folder, a pipe, a link to itself: not what lerobot writes
        what = {"folder": "a folder", "other": "a device, pipe or socket"}.get(kind, detail)
        raise DatasetError(
            f"{info_file}: not a regular file ({what}); lerobot writes a JSON file there"
        )
    _inside(r, info_file, INFO_PATH)
    try:
        info = parse_json(decode_utf8(read_bounded(info_file, MAX_INFO_BYTES, "an info.json")))
    except DocumentError as exc:
        raise DatasetError(f"{info_file}: {exc}") from None
    except OSError as exc:
        raise DatasetError(f"{info_file}: cannot be read ({exc.strerror})") from None
    if not isinstance(info, Mapping):
        raise DatasetError(f"{info_file}: must be a JSON object")
    for key in ("features", "fps", "total_episodes"):
        if key not in info:
            raise DatasetError(f"{info_file}: no {key!r} entry (a LeRobot info.json has it)")
    features = info["features"]
    if not isinstance(features, Mapping):
        raise DatasetError(f"{info_file}: 'features' must be an object")
    fps = info["fps"]
    if (
        isinstance(fps, bool)
        or not isinstance(fps, (int, float))
        or not (math.isfinite(fps) and 0 < fps <= _MAX_FPS)
    ):
        raise DatasetError(
            f"{info_file}: fps must be a positive number of at most {_MAX_FPS:g}, got {_shown(fps)}"
        )
    total = info["total_episodes"]
    if isinstance(total, bool) or not isinstance(total, int) or not 0 <= total <= MAX_EPISODES:
        raise DatasetError(
            f"{info_file}: total_episodes must be a whole number from 0 to {MAX_EPISODES}, "
            f"got {_shown(total)}"
        )
    robot_type = info.get("robot_type")
    if robot_type is not None and not isinstance(robot_type, str):
        raise DatasetError(
            f"{info_file}: robot_type must be a string or null, got {_shown(robot_type)}"
        )
    version = info.get("codebase_version", "v3.0")
    if not isinstance(version, str):
        raise DatasetError(f"{info_file}: codebase_version must be a string, got {_shown(version)}")
    template = info.get("data_path") or (V2_DATA_PATH if version.startswith("v2") else V3_DATA_PATH)
    pattern = _template_glob(info_file, "data_path", template)
    if info.get("video_path") is not None:
        _template_glob(info_file, "video_path", info["video_path"])
    if not pattern.endswith(".parquet") or not Path(pattern).stem:
        raise DatasetError(
            f"{info_file}: data_path {_shown(template)} does not name .parquet files"
        )
    files = []
    for p in _glob(r, pattern, info_file):
        if len(files) >= MAX_DATA_FILES:
            raise DatasetError(
                f"{r}: more than {MAX_DATA_FILES} files match {pattern}; a dataset has at "
                f"most {MAX_DATA_FILES} data files"
            )
        if p.is_file():
            _inside(r, p, str(p.relative_to(r)))
            files.append(p)
    files.sort()
    if not files:
        example = template.format(chunk_index=0, file_index=0, episode_chunk=0, episode_index=0)
        raise DatasetError(
            f"{r} is not a complete LeRobot dataset: no data files match {pattern} "
            f"(expected e.g. {example})"
        )
    total_frames = info.get("total_frames")
    return DatasetInfo(
        root=r,
        codebase_version=version,
        robot_type=robot_type,
        fps=float(fps),
        total_episodes=int(total),
        total_frames=int(total_frames) if isinstance(total_frames, int) else None,
        features=dict(features),
        data_files=tuple(files),
    )


# --------------------------------------------------------------------------- feature names


@dataclass(frozen=True)
class FeatureMap:
    """Where the robot's joints sit in one vector feature.

    Attributes:
        key: the feature (``observation.state`` or ``action``).
        names: its entry names, from info.json.
        arm: column of each of the five arm joints, chain order.
        gripper: column of the gripper, or None when the feature has none.
        base_velocity: columns of x.vel, y.vel, theta.vel, or None.
    """

    key: str
    names: tuple[str, ...]
    arm: tuple[int, ...]
    gripper: int | None
    base_velocity: tuple[int, int, int] | None

    @property
    def width(self) -> int:
        return len(self.names)


def _find(names: Sequence[str], motor: str) -> int | None:
    for candidate in (f"{motor}.pos", motor):
        if candidate in names:
            return names.index(candidate)
    return None


def map_features(
    info: DatasetInfo, robot: Robot, key: str = STATE, arm_prefix: str | None = None
) -> FeatureMap:
    """Map a vector feature's entry names onto the robot's joints.

    Args:
        info: the dataset's metadata.
        robot: the arm.
        key: the feature (``observation.state`` or ``action``).
        arm_prefix: one arm of a bimanual dataset (``left``, ``right``): its entries are
            ``left_shoulder_pan.pos`` ... ``left_gripper.pos``.

    Raises:
        DatasetError: the names do not include the robot's arm joints (the message lists
            what the robot needs and what the dataset has).
    """
    names = info.feature_names(key)
    motors = motor_names(robot)
    if arm_prefix:
        motors = tuple(f"{arm_prefix}_{m}" for m in motors)
    arm = [_find(names, m) for m in motors[:5]]
    if any(i is None for i in arm):
        missing = [m for m, i in zip(motors[:5], arm, strict=True) if i is None]
        hint = ""
        sides = [
            s for s in BIMANUAL_ARMS if all(_find(names, f"{s}_{m}") is not None for m in missing)
        ]
        if sides and not arm_prefix:
            hint = f" (it is a bimanual dataset: choose an arm, {' or '.join(sides)})"
        elif all(_find(names, f"arm_{m}") is not None for m in missing):
            hint = " (it is a LeKiwi dataset: take the robot lekiwi)"
        elif all(m.startswith("arm_") and _find(names, m[4:]) is not None for m in missing):
            hint = " (it is a bare-arm dataset, not a LeKiwi one: take the robot so101 or so100)"
        elif all(_find(names, f"main_{m}") is not None for m in missing):
            hint = (
                " (it was recorded with lerobot before 0.3, whose joints are main_*: their "
                "calibration puts zero elsewhere, which the dataset does not record; "
                "re-record with a current lerobot)"
            )
        kind = f" of robot_type {info.robot_type!r}" if info.robot_type else ""
        raise DatasetError(
            f"{info.root}: {key} names do not match robot {robot.name!r}: it needs "
            f"{', '.join(m + '.pos' for m in motors[:5])} but the dataset{kind} has "
            f"{', '.join(names)}{hint}"
        )
    base = [names.index(n) if n in names else None for n in BASE_VELOCITY_NAMES]
    return FeatureMap(
        key=key,
        names=names,
        arm=tuple(int(i) for i in arm if i is not None),
        gripper=_find(names, motors[5]),
        base_velocity=tuple(base) if all(i is not None for i in base) else None,  # type: ignore[arg-type]
    )


# --------------------------------------------------------------------------- results


def _frozen(a: np.ndarray | None) -> np.ndarray | None:
    if a is not None:
        a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Track:
    """One vector feature of an episode, in the planner's units.

    Attributes:
        q: (N, 5) arm joint angles [rad], LeRobot motor order.
        gripper: (N,) gripper values in LeRobot's 0..100 units, or None.
        base_velocity: (N, 3) base velocity (vx [m/s], vy [m/s], omega [rad/s]) in the
            base frame, or None.
    """

    q: np.ndarray
    gripper: np.ndarray | None = None
    base_velocity: np.ndarray | None = None


@dataclass(frozen=True)
class Episode:
    """One recorded episode.

    Attributes:
        index: its ``episode_index``.
        frame_index: (N,) ``frame_index`` of each frame.
        timestamp: (N,) time of each frame [s] from the episode's start.
        state: the ``observation.state`` track (what the arm did).
        action: the ``action`` track (what was commanded), or None.
    """

    index: int
    frame_index: np.ndarray
    timestamp: np.ndarray
    state: Track
    action: Track | None = None

    @property
    def n_frames(self) -> int:
        return int(self.frame_index.shape[0])


@dataclass(frozen=True)
class Dataset:
    """A dataset read for one robot: its episodes and all frames in one block.

    Attributes:
        info: the metadata.
        units: the units the joint values were converted with.
        episodes: the episodes read, by increasing index.
        state_map: where the joints sit in ``observation.state``.
        action_map: where they sit in ``action`` (None when there is no action).
        q: (N, 5) [rad] every frame's ``observation.state`` arm angles, episodes one after
            another (the episodes' ``state.q`` are views into it), for batched FK.
        starts: (E + 1,) row where each episode starts in :attr:`q`, then N.
    """

    info: DatasetInfo
    units: LeRobotUnits
    episodes: tuple[Episode, ...]
    state_map: FeatureMap
    action_map: FeatureMap | None
    q: np.ndarray = field(repr=False)
    starts: np.ndarray = field(repr=False)

    @property
    def n_frames(self) -> int:
        return int(self.q.shape[0])

    @property
    def episode_indices(self) -> tuple[int, ...]:
        return tuple(e.index for e in self.episodes)

    def episode(self, index: int) -> Episode:
        for e in self.episodes:
            if e.index == index:
                return e
        raise DatasetError(
            f"episode {index} was not read; episodes are: {_listing(self.episode_indices)}"
        )


class NaNRowsError(DatasetError):
    """Frames whose joint values (or timestamps) are NaN, infinite or missing; nothing is
    dropped silently and no such frame reaches a verdict.

    Attributes:
        feature: the feature with the bad values.
        frames: ``(episode_index, frame_index)`` of every bad frame.
    """

    def __init__(
        self,
        root: Path,
        feature: str,
        frames: list[tuple[int, int]],
        what: str = "joint values",
        problem: str = "NaN, infinite or missing",
    ) -> None:
        self.feature = feature
        self.frames = frames
        listed = _listing([f"{e}:{f}" for e, f in frames])
        super().__init__(
            f"{root}: {feature} has {problem} {what} in {len(frames)} frames "
            f"(episode:frame) {listed}; fix or remove those frames"
        )


# --------------------------------------------------------------------------- reading


def _matrix(pa, column, width: int, where: str) -> tuple[np.ndarray, np.ndarray]:
    """A list column -> (n, width) float64 values and an (n,) mask of null rows."""
    arr = column.combine_chunks() if hasattr(column, "combine_chunks") else column
    t = arr.type
    if pa.types.is_fixed_size_list(t):
        if t.list_size != width:
            raise DatasetError(f"{where}: rows have {t.list_size} values, info.json names {width}")
    elif pa.types.is_list(t) or pa.types.is_large_list(t):
        lengths = np.diff(np.asarray(arr.offsets))
        valid = ~np.asarray(arr.is_null()) if arr.null_count else np.ones(len(arr), bool)
        bad = np.flatnonzero(valid & (lengths != width))
        if bad.size:
            raise DatasetError(
                f"{where}: row {int(bad[0])} has {int(lengths[bad[0]])} values, "
                f"info.json names {width}"
            )
    else:
        raise DatasetError(f"{where}: expected a list of numbers per row, got type {t}")
    vt = t.value_type
    if not (pa.types.is_floating(vt) or pa.types.is_integer(vt)):
        raise DatasetError(
            f"{where}: expected a list of numbers per row, got a list of {vt} (type {t})"
        )
    null_rows = np.asarray(arr.is_null()) if arr.null_count else np.zeros(len(arr), bool)
    if arr.null_count:
        out = np.full((len(arr), width), np.nan)
        present = pa.compute.filter(arr, pa.array(~null_rows))
        out[~null_rows] = present.flatten().to_numpy(zero_copy_only=False).reshape(-1, width)
        return out, null_rows
    values = arr.flatten().to_numpy(zero_copy_only=False)
    return values.reshape(-1, width).astype(float, copy=False), null_rows


def _episode_list(episodes: Iterable[int], root: Path) -> np.ndarray:
    """The requested episode indices, sorted and unique: whole numbers >= 0, at most
    :data:`MAX_EPISODES` of them."""
    out = []
    for e in episodes:
        if isinstance(e, bool) or not isinstance(e, (int, np.integer)) or not 0 <= e < 2**62:
            raise DatasetError(f"{root}: episode indices are whole numbers >= 0, got {_shown(e)}")
        out.append(int(e))
        if len(out) > MAX_EPISODES:
            raise DatasetError(f"{root}: at most {MAX_EPISODES} episodes may be asked for at once")
    return np.unique(np.array(out, dtype=np.int64))


def _scalar_column(pa, col, name: str, where: str) -> np.ndarray:
    """A column of one number per row: episode_index and frame_index whole numbers from 0
    (an integer type, or floats that are all whole: a NaN index once named episode
    -9223372036854775808), timestamp any number type."""
    t = col.type
    if not (pa.types.is_integer(t) or pa.types.is_floating(t)):
        raise DatasetError(f"{where}: {name} must hold numbers, got type {t}")
    a = col.to_numpy()
    if name == "timestamp":
        return a.astype(float, copy=False)
    if pa.types.is_floating(t):
        bad = np.flatnonzero(~np.isfinite(a) | (a != np.round(a)) | (np.abs(a) >= 2.0**53))
        if bad.size:
            raise DatasetError(
                f"{where}: {name} must hold whole numbers, got {float(a[bad[0]])!r} in row {int(bad[0])}"
            )
    a = a.astype(np.int64, copy=False)
    neg = np.flatnonzero(a < 0)
    if neg.size:
        raise DatasetError(
            f"{where}: {name} must be >= 0, got {int(a[neg[0]])} in row {int(neg[0])}"
        )
    return a


def _read_files(info: DatasetInfo, keys: list[tuple[str, int]]):
    pa, pq = _pyarrow()

    cols: dict[str, list[np.ndarray]] = {k: [] for k in _REQUIRED_COLUMNS}
    mats: dict[str, list[np.ndarray]] = {k: [] for k, _ in keys}
    wanted = list(_REQUIRED_COLUMNS) + [k for k, _ in keys]
    for path in info.data_files:
        rel = path.relative_to(info.root)
        try:
            schema = pq.read_schema(path)
            absent = [c for c in wanted if c not in schema.names]
            if absent:
                raise DatasetError(
                    f"{info.root}: {rel} has no column {absent[0]!r}; its columns are: "
                    f"{', '.join(schema.names)}"
                )
            table = pq.read_table(path, columns=wanted)
        except (OSError, pa.ArrowException) as exc:
            raise DatasetError(
                f"{info.root}: {rel} is not a readable parquet file ({exc})"
            ) from None
        for c in _REQUIRED_COLUMNS:
            col = table.column(c)
            if col.null_count:
                row = int(np.flatnonzero(np.asarray(col.is_null()))[0])
                raise DatasetError(f"{info.root}: {rel}: {c} is missing in row {row}")
            cols[c].append(_scalar_column(pa, col, c, f"{info.root}: {rel}"))
        for key, width in keys:
            m, _ = _matrix(pa, table.column(key), width, f"{info.root}: {rel}: {key}")
            mats[key].append(m)
    out = {c: np.concatenate(v) for c, v in cols.items()}
    out.update({k: np.concatenate(v) for k, v in mats.items()})
    return out


def _track(values: np.ndarray, fmap: FeatureMap, units: LeRobotUnits) -> Track:
    q = units.to_radians(values[:, list(fmap.arm)])
    gripper = values[:, fmap.gripper].copy() if fmap.gripper is not None else None
    base = None
    if fmap.base_velocity is not None:
        base = values[:, list(fmap.base_velocity)].copy()
        base[:, 2] = np.radians(base[:, 2])  # LeRobot records theta.vel in deg/s
    return Track(_frozen(q), _frozen(gripper), _frozen(base))  # type: ignore[arg-type]


def _used_columns(fmap: FeatureMap) -> list[int]:
    cols = list(fmap.arm)
    if fmap.gripper is not None:
        cols.append(fmap.gripper)
    if fmap.base_velocity is not None:
        cols.extend(fmap.base_velocity)
    return cols


def _refuse_radians(root: Path, key: str, arm: np.ndarray, robot: Robot) -> None:
    """Refuse arm values (N, 5) that look like radians by :func:`planner.model.radians_hint`'s
    rule (every value within +-3.2, one of 0.5 or more, joints whose ranges span more than
    45 deg): degrees turned into radians before they were written. Read as degrees (or
    -100..100) they are a pose near zero in every frame, and every episode would miss.
    Real recordings move the arm by far more than 3.2 degrees or 3.2 % of a range."""
    if arm.size == 0:
        return
    peaks = np.abs(arm).max(axis=0)
    lower, upper = np.degrees(robot.lower), np.degrees(robot.upper)
    if radians_hint(peaks.tolist(), lower, upper, key) is None:
        return
    raise DatasetError(
        f"{root}: {key}: every arm joint value lies within ±{float(peaks.max()):.2f}, inside "
        f"±{RADIANS_BOUND:g}, while the joints' ranges span up to "
        f"{float(np.max(upper - lower)):.0f} deg: they look like radians, but LeRobot "
        "records the arm in degrees or -100..100; convert the arm columns to degrees "
        "(times 180/pi) and read the dataset again"
    )


def read_dataset(
    root: str | Path,
    robot: Robot,
    *,
    units: LeRobotUnits | None = None,
    mode: NormMode | str | None = None,
    calibration: Calibration | str | Path | None = None,
    episodes: Iterable[int] | None = None,
    arm_prefix: str | None = None,
) -> Dataset:
    """Read a LeRobot dataset for ``robot``: per-episode joint angles in radians.

    Args:
        root: the dataset folder (the one holding ``meta/`` and ``data/``).
        robot: the robot that recorded it; its joints are matched by LeRobot motor name.
        units: how to convert the values; default :meth:`LeRobotUnits.for_robot` with
            ``mode`` and ``calibration`` (degrees for SO arms and LeKiwi, -100..100 with a
            calibration for Koch).
        mode: the arm's unit mode when ``units`` is not given.
        calibration: the robot's calibration (or its path) when ``units`` is not given.
        episodes: the episode indices to read (default: all).
        arm_prefix: one arm of a bimanual dataset (``left`` or ``right``), else None.

    Returns:
        A :class:`Dataset`; ``observation.state`` gives each episode's ``state`` track,
        ``action`` (when recorded) its ``action`` track.

    Raises:
        DatasetError: not a LeRobot dataset (names the missing file), feature names that
            do not match the robot, episodes that are not there, fewer or more frames
            than info.json's total_frames (all episodes read), malformed columns.
        NaNRowsError: NaN or missing joint values, with every bad (episode, frame).
        DatasetError: arm values that look like radians (every one within +-3.2, see
            :func:`planner.model.radians_hint`).
        MissingDependency: pyarrow is not installed.
        CalibrationError: ``mode``/``calibration`` do not fit the robot.
    """
    info = load_dataset_info(root)
    if units is None:
        units = LeRobotUnits.for_robot(robot, mode, calibration)
    state_map = map_features(info, robot, STATE, arm_prefix)
    action_map = map_features(info, robot, ACTION, arm_prefix) if ACTION in info.features else None
    keys = [(STATE, state_map.width)]
    if action_map is not None:
        keys.append((ACTION, action_map.width))
    data = _read_files(info, keys)

    ep = data["episode_index"]
    fr = data["frame_index"]
    if ep.shape[0] == 0:
        raise DatasetError(
            f"{info.root}: the data files hold no frames (info.json lists "
            f"{info.total_episodes} episodes)"
        )
    present = np.unique(ep)
    if episodes is None:
        total = info.total_episodes
        if present.size != total or int(present[0]) != 0 or int(present[-1]) != total - 1:
            extra = present[present >= total].tolist()
            have = present[present < total]
            n_missing = total - int(have.size)
            missing: list[int] = []  # the first few, from the gaps (no 0..total array)
            prev = -1
            for e in [*have.tolist(), total]:
                missing.extend(range(prev + 1, min(e, prev + 1 + _MAX_LISTED)))
                if len(missing) >= _MAX_LISTED:
                    break
                prev = e
            detail = "; ".join(  # both, if both: a stray index made "missing: 0" alone
                ([f"missing: {_listing(missing, n_missing - len(missing))}"] if n_missing else [])
                + ([f"unexpected: {_listing(extra)}"] if extra else [])
            )
            raise DatasetError(
                f"{info.root}: info.json lists {total} episodes but the data "
                f"files hold {present.size} ({detail})"
            )
        keep = None
    else:
        wanted = _episode_list(episodes, info.root)
        absent = wanted[~np.isin(wanted, present)].tolist()
        if absent:
            raise DatasetError(
                f"{info.root}: no episode {absent[0]}; the dataset has episodes "
                f"{_listing(present.tolist())}"
            )
        keep = np.isin(ep, wanted)
        if keep.all():
            keep = None

    order = None
    dep, dfr = np.diff(ep), np.diff(fr)
    if not np.all((dep > 0) | ((dep == 0) & (dfr > 0))):
        order = np.lexsort((fr, ep))
    index = (
        order if keep is None else (np.flatnonzero(keep) if order is None else order[keep[order]])
    )

    def take(a: np.ndarray) -> np.ndarray:
        return a if index is None else a[index]

    ep, fr = take(ep), take(fr)
    same = (np.diff(ep) == 0) & (np.diff(fr) == 0)
    if same.any():
        i = int(np.flatnonzero(same)[0])
        raise DatasetError(
            f"{info.root}: frame {int(fr[i])} of episode {int(ep[i])} appears more than once"
        )
    gaps = np.flatnonzero((np.diff(ep) == 0) & (np.diff(fr) > 1))
    if gaps.size:
        # dropped frames: the diagnosis judges the frames there are, on their timestamps
        i = int(gaps[0])
        lost = int(np.sum(np.diff(fr)[gaps] - 1))
        more = f", and {gaps.size - 1} more gaps" if gaps.size > 1 else ""
        warnings.warn(
            ConventionNote(
                f"{info.root}: episode {int(ep[i])}'s frame_index jumps from {int(fr[i])} to "
                f"{int(fr[i + 1])}{more} ({lost} frames in all are not in the data files); "
                "the frames there are are judged, on their timestamps"
            ),
            stacklevel=2,
        )
    if episodes is None and info.total_frames is not None and ep.shape[0] != info.total_frames:
        # frames lost from a data file (or metadata from another recording): a diagnosis
        # would judge only part of the demonstrations and not say so
        raise DatasetError(
            f"{info.root}: info.json lists {info.total_frames} frames but the data files "
            f"hold {ep.shape[0]}; the dataset is incomplete (or info.json is not its own)"
        )
    ts = take(data["timestamp"]).astype(float, copy=False)
    tracks_in = {STATE: take(data[STATE])}
    if action_map is not None:
        tracks_in[ACTION] = take(data[ACTION])

    bad = np.flatnonzero(~np.isfinite(ts))
    if bad.size:
        raise NaNRowsError(
            info.root, "timestamp", [(int(ep[i]), int(fr[i])) for i in bad], "values"
        )
    # frames in order, so an episode's time must grow from frame to frame (lerobot writes
    # frame_index / fps; its v2.x loader refused timestamps out of step with it)
    bad = np.flatnonzero((np.diff(ep) == 0) & (np.diff(ts) <= 0)) + 1
    if bad.size:
        raise NaNRowsError(
            info.root,
            "timestamp",
            [(int(ep[i]), int(fr[i])) for i in bad],
            "values (not after the frame before)",
            "out-of-order",
        )
    for key, fmap in ((STATE, state_map), (ACTION, action_map)):
        if fmap is None:
            continue
        bad = np.flatnonzero(~np.isfinite(tracks_in[key][:, _used_columns(fmap)]).all(axis=1))
        if bad.size:
            raise NaNRowsError(info.root, key, [(int(ep[i]), int(fr[i])) for i in bad])

        used = tracks_in[key][:, _used_columns(fmap)]
        bad = np.flatnonzero((np.abs(used) > MAX_JOINT_VALUE).any(axis=1))
        if bad.size:  # finite garbage (1e308 degrees) would reach a verdict as a pose
            raise NaNRowsError(
                info.root,
                key,
                [(int(ep[i]), int(fr[i])) for i in bad],
                f"joint values (beyond ±{MAX_JOINT_VALUE:g} in LeRobot units)",
                "out-of-range",
            )
        _refuse_radians(info.root, key, tracks_in[key][:, list(fmap.arm)], robot)

    state = _track(tracks_in[STATE], state_map, units)
    action = _track(tracks_in[ACTION], action_map, units) if action_map is not None else None
    _frozen(ep)
    _frozen(fr)
    _frozen(ts)
    starts = np.concatenate([[0], np.flatnonzero(np.diff(ep)) + 1, [ep.shape[0]]]).astype(np.int64)
    out = []
    for a, b in zip(starts[:-1], starts[1:], strict=True):
        sl = slice(int(a), int(b))

        def cut(t: Track | None, sl: slice = sl) -> Track | None:
            if t is None:
                return None
            return Track(
                t.q[sl],
                None if t.gripper is None else t.gripper[sl],
                None if t.base_velocity is None else t.base_velocity[sl],
            )

        out.append(
            Episode(int(ep[a]), fr[sl], ts[sl], cut(state), cut(action))  # type: ignore[arg-type]
        )
    return Dataset(info, units, tuple(out), state_map, action_map, state.q, _frozen(starts))  # type: ignore[arg-type]
