"""Reading recorded LeRobot datasets into the planner's joint angles.

The layout (``LeRobotDataset`` v3.0; of v2.x, whose metadata are JSON Lines files, this
reader needs only what differs in its ``data_path``)::

    DATASET/
      meta/info.json                         fps, total_episodes, features and their names
      meta/episodes/chunk-000/file-000.parquet   per-episode metadata (not needed here)
      data/chunk-000/file-000.parquet        one row per frame: observation.state, action,
      data/chunk-000/file-001.parquet        episode_index, frame_index, timestamp, ...

v2.x writes one data file per episode, named by it (``data/chunk-000/episode_000007.parquet``):
an episode selection opens only its episodes' files, each of which must hold that episode
alone. At most :data:`MAX_FILES_READ` files are opened at once.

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
import os
import re
import stat
import string
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planner.errors import InputError
from planner.io import DocumentError, decode_utf8, parse_json, path_kind, read_bounded
from planner.lerobot.calibration import Calibration
from planner.lerobot.errors import DatasetError, MissingDependency
from planner.lerobot.robot_types import BIMANUAL_ARMS
from planner.lerobot.units import LeRobotUnits, NormMode, motor_names
from planner.model import ConventionNote, Robot, UnitsWarning, radians_hint, require_robot
from planner.model.mixups import RADIANS_BOUND

__all__ = [
    "MAX_DATA_FILES",
    "MAX_FILES_READ",
    "MAX_DATASET_FRAMES",
    "MAX_EPISODES",
    "MAX_FRAMES",
    "MAX_INFO_BYTES",
    "MAX_JOINT_VALUE",
    "MAX_TIMESTAMP",
    "DatasetInfo",
    "FeatureMap",
    "Track",
    "Episode",
    "Dataset",
    "NaNRowsError",
    "load_dataset_info",
    "map_features",
    "read_dataset",
    "row_blocks",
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
"""Most data files a dataset may have (v2.x writes one a episode: a dataset of 100,000
episodes has 100,000 files)."""
MAX_FILES_READ = 10_000
"""Most data files opened at once: the dataset's, or, of a dataset whose files are named
by their episode (v2.x), those of the episodes asked for (``planner diagnose
--episodes``); checked before any is opened. A file costs about 0.5 ms however few frames
it holds (opened twice: its footer, to count the frames before any data is read, then its
data; 25,000 files of 3 frames took 35 s when every file was read alone and every file's
episode_index was read for ``--episodes``): 10,000 files read in about 5 to 8 s."""
MAX_JOINT_VALUE = 1e5
"""Largest size of a recorded value the reader uses (LeRobot degrees, -100..100 units,
the gripper's 0..100, base velocities): beyond it a value is corrupt, not a pose."""
MAX_TIMESTAMP = 1e10
"""Latest ``timestamp`` [s] of a frame. LeRobot writes ``frame_index / fps``, seconds from
the start of each episode (0); converted recordings may keep Unix time (about 1.7e9 s), so
a timestamp is from 0 to at most 1e10 s (the year 2286 in Unix time); a negative one, or a
later one (1e30 s once came out as a grasp 1.3e33 ms into its episode), is corrupt. The
steps are then checked against ``fps`` and the times made time into each episode
(:func:`_into_episodes`)."""
MAX_FRAMES = 5_000_000
"""Most frames read at once: of the episodes asked for, or of the whole dataset when none
are (46 hours at 30 fps). They are counted before any data is read, from the parquet
files' metadata (with episodes asked for in files of several episodes each, from their
episode_index column, a batch at a time). ``planner diagnose`` takes about 225 bytes of memory per frame for an SO-101 (its
observation.state and action in float32), 270 for a LeKiwi (with its base velocities),
above about 350 MB: peak RSS 1.45 GB and 1.70 GB at the bound (one 5,000,000-frame
episode). A larger dataset is checked a part of its episodes at a time (``planner
diagnose --episodes``)."""
MAX_DATASET_FRAMES = 100_000_000
"""Most frames the data files may hold when episodes are asked for in files of several
episodes each (v3.0; the largest public LeRobot datasets hold about 30 million): their
episode_index column is streamed to count the frames asked for. Files named by their
episode (v2.x) are found by their names."""
_BATCH_ROWS = 1 << 16  # rows of a file decoded at a time
_JOIN_FILES = 512  # small files whose rows are joined into one batch, at most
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
        file_episodes: the episode index each data file's name gives (``data_path``
            names files by ``{episode_index}``, as v2.x does: one episode a file), or
            None. An episode selection then opens only its own files.
    """

    root: Path
    codebase_version: str
    robot_type: str | None
    fps: float
    total_episodes: int
    total_frames: int | None
    features: Mapping[str, Mapping[str, Any]] = field(repr=False)
    data_files: tuple[Path, ...] = field(repr=False)
    file_episodes: tuple[int, ...] | None = field(default=None, repr=False)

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


def _list_data_files(root: Path, pattern: str, info_file: Path) -> list[Path]:
    """The regular files that match ``pattern``, sorted, each inside ``root`` once its
    symbolic links are resolved: one ``lstat`` a file, each folder resolved once (a
    resolve of every file's path took 0.3 ms a file, 8 s for 25,000 files)."""
    files = []
    folders: dict[str, bool] = {}  # folder -> it lies inside root, resolved
    top = root.resolve()
    for p in _glob(root, pattern, info_file):
        if len(files) >= MAX_DATA_FILES:
            raise DatasetError(
                f"{root}: more than {MAX_DATA_FILES:,} files match {pattern}; a dataset has "
                f"at most {MAX_DATA_FILES:,} data files"
            )
        try:
            mode = p.lstat().st_mode
        except OSError:
            continue
        if stat.S_ISLNK(mode):
            if p.is_file():  # a link to a file: where it leads must be inside
                _inside(root, p, str(p.relative_to(root)))
                files.append(p)
            continue
        if not stat.S_ISREG(mode):
            continue
        folder = os.path.dirname(p)
        inside = folders.get(folder)
        if inside is None:
            real = p.parent.resolve()
            inside = folders[folder] = real == top or top in real.parents
        if not inside:  # the one-line refusal, naming where the file leads
            _inside(root, p, str(p.relative_to(root)))
        files.append(p)
    files.sort(key=lambda p: p.parts)  # Path order, with a key (not __lt__ per comparison)
    return files


def _named_episodes(root: Path, template: str, files: Sequence[Path]) -> tuple[int, ...] | None:
    """The episode index each data file's name gives, when ``data_path`` names files by
    ``{episode_index}`` (v2.x: ``data/chunk-000/episode_000007.parquet`` holds episode 7
    alone) and every file found fits it; else None."""
    pattern = ""
    seen = False
    after_field = False
    for literal, name, spec, _ in string.Formatter().parse(template):
        pattern += re.escape(literal)
        if name is None:
            continue
        if not re.fullmatch(r"0?\d*d?", spec or ""):  # a number in decimal digits
            return None
        if after_field and not literal:  # {episode_chunk}{episode_index}: no telling apart
            return None
        after_field = True
        if name != "episode_index":
            pattern += r"\d+"
        elif seen:
            pattern += r"(?P=e)"
        else:
            pattern += r"(?P<e>\d+)"
            seen = True
    if not seen:
        return None
    rx = re.compile(pattern)
    top = str(root)
    cut = 0 if top == "." else len(top) + (not top.endswith(os.sep))
    out = []
    for p in files:
        text = str(p)
        rel = text[cut:] if cut == 0 or text.startswith(top) else str(p.relative_to(root))
        m = rx.fullmatch(rel if os.sep == "/" else rel.replace(os.sep, "/"))
        if m is None or len(m.group("e")) > 18:
            return None
        out.append(int(m.group("e")))
    return tuple(out)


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
    files = _list_data_files(r, pattern, info_file)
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
        file_episodes=_named_episodes(r, template, files),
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
        # a prefix written twice (arm_arm_shoulder_pan.pos for a LeKiwi's arm_shoulder_pan,
        # left_left_... for a bimanual arm): the robot is right, the names are not
        prefixed = arm_prefix or all(m.startswith("arm_") for m in missing)
        doubled = [f"{m.split('_', 1)[0]}_{m}" for m in missing]
        if prefixed and all(_find(names, d) is not None for d in doubled):
            hint = (
                f" (its names carry the {missing[0].split('_', 1)[0]}_ prefix twice, "
                f"{doubled[0]}.pos for {missing[0]}.pos: rename them in meta/info.json)"
            )
        elif sides and not arm_prefix:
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
        timestamp: (N,) time of each frame [s] from the episode's start (LeRobot's
            ``frame_index / fps`` as recorded; Unix times and other clocks from the
            episode's first frame).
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
    """Frames whose joint values or timestamps are NaN, infinite, missing, out of range
    or (timestamps) out of order; nothing is dropped silently and no such frame reaches a
    verdict.

    Attributes:
        feature: the feature with the bad values.
        frames: ``(episode_index, frame_index)`` of every bad frame (a list built when
            asked for: the error itself keeps them as one (k, 2) array).
    """

    def __init__(
        self,
        root: Path,
        feature: str,
        frames: Sequence[tuple[int, int]] | np.ndarray,
        what: str = "joint values",
        problem: str = "NaN, infinite or missing",
    ) -> None:
        self.feature = feature
        self._frames = np.asarray(frames, dtype=np.int64).reshape(-1, 2)
        n = self._frames.shape[0]
        listed = _listing([f"{e}:{f}" for e, f in self._frames[:_MAX_LISTED].tolist()])
        more = f" and {n - _MAX_LISTED} more" if n > _MAX_LISTED else ""
        super().__init__(
            f"{root}: {feature} has {problem} {what} in {n} frames "
            f"(episode:frame) {listed}{more}; fix or remove those frames"
        )

    @property
    def frames(self) -> list[tuple[int, int]]:
        return [(e, f) for e, f in self._frames.tolist()]


# --------------------------------------------------------------------------- reading


class _Rows:
    """The rows of a batch, which may join several small files: names a row by its file
    and its row there, for messages. ``spans`` holds (file, its first row in the batch
    taken from the file, rows), in batch order."""

    __slots__ = ("spans",)

    def __init__(self, spans: list[tuple[_DataFile, int, int]]) -> None:
        self.spans = spans

    @property
    def where(self) -> str:
        return self.spans[0][0].where

    def at(self, row: int) -> tuple[str, int]:
        """(file, row in the file) of row ``row`` of the batch."""
        for f, first, n in self.spans:
            if row < n:
                return f.where, first + row
            row -= n
        raise IndexError(row)


def _matrix(pa, column, width: int, rows: _Rows, key: str) -> np.ndarray:
    """A list column (one batch of rows) -> (n, width) values, NaN in null rows: float32
    for float32 (or float16) lists, LeRobot's, else float64. ``rows`` names the rows in
    the messages."""
    arr = column.combine_chunks() if hasattr(column, "combine_chunks") else column
    t = arr.type
    if pa.types.is_fixed_size_list(t):
        if t.list_size != width:
            raise DatasetError(
                f"{rows.where}: {key}: rows have {t.list_size} values, info.json names {width}"
            )
    elif pa.types.is_list(t) or pa.types.is_large_list(t):
        lengths = np.diff(np.asarray(arr.offsets))
        valid = ~np.asarray(arr.is_null()) if arr.null_count else np.ones(len(arr), bool)
        bad = np.flatnonzero(valid & (lengths != width))
        if bad.size:
            where, row = rows.at(int(bad[0]))
            raise DatasetError(
                f"{where}: {key}: row {row} has {int(lengths[bad[0]])} values, "
                f"info.json names {width}"
            )
    else:
        raise DatasetError(f"{rows.where}: {key}: expected a list of numbers per row, got type {t}")
    vt = t.value_type
    if not (pa.types.is_floating(vt) or pa.types.is_integer(vt)):
        raise DatasetError(
            f"{rows.where}: {key}: expected a list of numbers per row, got a list of {vt} "
            f"(type {t})"
        )
    dtype = np.float32 if pa.types.is_float32(vt) or pa.types.is_float16(vt) else np.float64
    if arr.null_count:
        null_rows = np.asarray(arr.is_null())
        out = np.full((len(arr), width), np.nan, dtype)
        present = pa.compute.filter(arr, pa.array(~null_rows))
        out[~null_rows] = present.flatten().to_numpy(zero_copy_only=False).reshape(-1, width)
        return out
    values = arr.flatten().to_numpy(zero_copy_only=False)
    return values.reshape(-1, width).astype(dtype, copy=False)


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
    if not out:
        raise DatasetError(f"{root}: no episodes asked for")
    return np.unique(np.array(out, dtype=np.int64))


def _scalar_column(pa, col, name: str, rows: _Rows) -> np.ndarray:
    """A column of one number per row (one batch of rows, named by ``rows`` in the
    messages), none missing: episode_index and frame_index whole numbers from 0 (an
    integer type, or floats that are all whole: a NaN index once named episode
    -9223372036854775808), timestamp any number type (as float64)."""
    if col.null_count:
        where, row = rows.at(int(np.flatnonzero(np.asarray(col.is_null()))[0]))
        raise DatasetError(f"{where}: {name} is missing in row {row}")
    t = col.type
    if not (pa.types.is_integer(t) or pa.types.is_floating(t)):
        raise DatasetError(f"{rows.where}: {name} must hold numbers, got type {t}")
    a = col.to_numpy(zero_copy_only=False)
    if name == "timestamp":
        return a.astype(float, copy=False)
    if pa.types.is_floating(t):
        bad = np.flatnonzero(~np.isfinite(a) | (a != np.round(a)) | (np.abs(a) >= 2.0**53))
        if bad.size:
            where, row = rows.at(int(bad[0]))
            raise DatasetError(
                f"{where}: {name} must hold whole numbers, got {float(a[bad[0]])!r} in row {row}"
            )
    a = a.astype(np.int64, copy=False)
    neg = np.flatnonzero(a < 0)
    if neg.size:
        where, row = rows.at(int(neg[0]))
        raise DatasetError(f"{where}: {name} must be >= 0, got {int(a[neg[0]])} in row {row}")
    return a


class _DataFile:
    """A data file, with its number of rows from its parquet metadata, and the episode
    its name gives (v2.x) or None."""

    __slots__ = ("path", "root", "rows", "episode")

    def __init__(self, path: Path, root: Path, rows: int, episode: int | None = None) -> None:
        self.path = path
        self.root = root
        self.rows = rows
        self.episode = episode

    @property
    def where(self) -> str:
        """``DATASET: data/chunk-000/file-000.parquet``, for messages (made when one is)."""
        return f"{self.root}: {self.path.relative_to(self.root)}"


def _unreadable(where: str, exc: Exception) -> DatasetError:
    return DatasetError(f"{where} is not a readable parquet file ({exc})")


def _open(pa, pq, path: Path):
    """A parquet file opened as an OS file (pyarrow's file-system lookup for a path cost
    more than the rest of opening a small file), read without pre-buffering (pyarrow's
    I/O threads took longer to hand over a small file's columns than to read them)."""
    return pq.ParquetFile(pa.OSFile(str(path)), pre_buffer=False)


def _data_files(
    pa,
    pq,
    info: DatasetInfo,
    paths: Sequence[Path],
    episodes: Sequence[int] | None,
    columns: list[str],
    widths: Mapping[str, int],
) -> tuple[list[_DataFile], dict[str, type]]:
    """Each data file's rows, counted from its parquet metadata (no data is read), and
    the type each vector feature is kept in (float32 when every file holds float32, as
    LeRobot writes, else float64). Every column must be there, once, and a vector feature
    may not hold far more values than ``rows * width``. Files written alike (the same
    parquet schema and key-value metadata, as a recording's are) are checked once."""
    files = []
    dtypes: dict[str, type] = dict.fromkeys(widths, np.float32)
    known = None  # (parquet schema, key-value metadata, leaf column of each feature)
    for k, path in enumerate(paths):
        f = _DataFile(path, info.root, 0, None if episodes is None else episodes[k])
        try:
            with _open(pa, pq, path) as pf:
                md = pf.metadata
                kv = md.metadata
                if known is not None and kv == known[1] and md.schema.equals(known[0]):
                    leaf = known[2]
                else:
                    leaf = _check_schema(pa, f, md, pf.schema_arrow, columns, widths, dtypes)
                    known = (md.schema, kv, leaf)
        except (OSError, pa.ArrowException) as exc:
            raise _unreadable(f.where, exc) from None
        groups = [md.row_group(g) for g in range(md.num_row_groups)]
        rows = sum(g.num_rows for g in groups)
        for key, width in widths.items():
            if leaf[key] is not None:
                # far more values than rows * width: rows of millions of values, which
                # would be decoded before a row could be refused ("row N has M values"
                # names a row that is merely too long)
                values = sum(g.column(leaf[key]).num_values for g in groups)
                if values > 2 * rows * max(width, 1) + _BATCH_ROWS:
                    raise DatasetError(
                        f"{f.where}: {key} holds {values:,} values in {rows:,} rows, far "
                        f"more than the {width} per row that info.json names"
                    )
        f.rows = rows
        files.append(f)
    return files, dtypes


def _check_schema(
    pa, f: _DataFile, md, schema, columns: list[str], widths: Mapping[str, int], dtypes: dict
) -> dict[str, int | None]:
    """Check a data file's columns (each there, once), note in ``dtypes`` a vector
    feature not in float32, and give each feature's leaf column (None unless it has one,
    as a list of numbers has)."""
    names = schema.names
    absent = [c for c in columns if c not in names]
    if absent:
        raise DatasetError(
            f"{f.where} has no column {absent[0]!r}; its columns are: {', '.join(names)}"
        )
    twice = [c for c in columns if names.count(c) > 1]
    if twice:
        raise DatasetError(f"{f.where} has the column {twice[0]!r} more than once")
    leaves = [md.schema.column(j).path for j in range(md.num_columns)]
    out: dict[str, int | None] = {}
    for key in widths:
        vt = getattr(schema.field(key).type, "value_type", None)
        if vt is None or not (pa.types.is_float32(vt) or pa.types.is_float16(vt)):
            dtypes[key] = np.float64
        mine = [j for j, leaf in enumerate(leaves) if leaf.startswith(key + ".")]
        out[key] = mine[0] if len(mine) == 1 else None
    return out


def _batches(pa, pq, f: _DataFile, columns: list[str]):
    """(first row, record batch) of ``columns`` of a data file: a file of at most
    :data:`_BATCH_ROWS` rows in one read, a larger one that many rows at a time (memory:
    a batch, not the file)."""
    try:
        with _open(pa, pq, f.path) as pf:
            if f.rows <= _BATCH_ROWS:
                table = pf.read(columns=columns, use_threads=False)
                if any(c.num_chunks > 1 for c in table.columns):
                    table = table.combine_chunks()
                if table.num_rows > f.rows:
                    raise DatasetError(f"{f.where}: holds more rows than its metadata says")
                first = 0
                for batch in table.to_batches():
                    yield first, batch
                    first += batch.num_rows
                return
            first = 0
            for batch in pf.iter_batches(batch_size=_BATCH_ROWS, columns=columns):
                yield first, batch
                first += batch.num_rows
    except (OSError, pa.ArrowException) as exc:
        raise _unreadable(f.where, exc) from None


def _joined(pa, pq, files: Sequence[_DataFile], counts: Sequence[int], columns: list[str]):
    """(rows, record batch) of ``columns`` over the files whose count is not 0, in file
    order: the rows of small files joined into batches of up to :data:`_BATCH_ROWS` rows
    and :data:`_JOIN_FILES` files (the checks and conversions then cost per batch, not
    per file: 25,000 files of 3 rows took 0.6 ms a file one at a time), a large file's a
    batch at a time."""
    group: list = []
    spans: list[tuple[_DataFile, int, int]] = []
    size = 0
    schema = None

    def flush():
        joined = None
        if len(group) > 1:
            try:
                arrays = [pa.concat_arrays([b.column(c) for b in group]) for c in columns]
                joined = pa.RecordBatch.from_arrays(arrays, names=columns)
            except pa.ArrowException:  # columns pyarrow cannot join: one file at a time
                joined = None
        if joined is not None:
            yield _Rows(spans), joined
            return
        for b, span in zip(group, spans, strict=True):
            yield _Rows([span]), b

    for f, count in zip(files, counts, strict=True):
        if count == 0:
            continue
        for first, b in _batches(pa, pq, f, columns):
            n = b.num_rows
            if group and (
                size + n > _BATCH_ROWS
                or len(group) >= _JOIN_FILES
                or not b.schema.equals(schema, check_metadata=False)
            ):
                yield from flush()
                group, spans, size = [], [], 0
            if not group:
                schema = b.schema
            group.append(b)
            spans.append((f, first, n))
            size += n
    yield from flush()


def _members(values: np.ndarray, sorted_set: np.ndarray) -> np.ndarray:
    """``np.isin(values, sorted_set)`` for a sorted ``sorted_set``, without sorting it
    again for every batch."""
    i = np.searchsorted(sorted_set, values)
    return sorted_set[np.minimum(i, sorted_set.size - 1)] == values


def _no_frames(info: DatasetInfo) -> DatasetError:
    return DatasetError(
        f"{info.root}: the data files hold no frames (info.json lists "
        f"{info.total_episodes} episodes)"
    )


def _too_many_frames(info: DatasetInfo, frames: int, asked: np.ndarray | None) -> DatasetError:
    """The one-line refusal of more than :data:`MAX_FRAMES` frames, with what to do."""
    bound = f"more than the {MAX_FRAMES:,} frames read at once"
    if asked is not None and asked.size == 1:
        return DatasetError(
            f"{info.root}: episode {int(asked[0])} holds {frames:,} frames, {bound}; an "
            "episode that long is not one demonstration: split the recording into episodes"
        )
    if asked is not None:
        return DatasetError(
            f"{info.root}: the {asked.size:,} episodes asked for hold {frames:,} frames, "
            f"{bound}; ask for fewer episodes at a time (--episodes)"
        )
    if info.total_episodes <= 1:
        return DatasetError(
            f"{info.root}: the data files hold {frames:,} frames, {bound}, in "
            f"{info.total_episodes} episode: split the recording into episodes"
        )
    part = max(1, MAX_FRAMES * info.total_episodes // frames)
    return DatasetError(
        f"{info.root}: the data files hold {frames:,} frames, {bound}; check its "
        f"{info.total_episodes:,} episodes a part at a time with --episodes "
        f"(e.g. --episodes 0-{part - 1})"
    )


def _too_many_files(info: DatasetInfo, n: int, asked: np.ndarray | None) -> DatasetError:
    """The one-line refusal of more than :data:`MAX_FILES_READ` data files to read, with
    what to do."""
    bound = f"more than the {MAX_FILES_READ:,} read at once"
    if info.file_episodes is None:  # files of many episodes each (v3.0)
        return DatasetError(
            f"{info.root}: the dataset has {n:,} data files, {bound}; a dataset whose "
            f"files hold several episodes each has at most that many (lerobot's hold up "
            "to 100 MB each): merge its files or split it into datasets"
        )
    if asked is not None:
        return DatasetError(
            f"{info.root}: the {asked.size:,} episodes asked for are in {n:,} data files, "
            f"{bound} (one episode a file); ask for fewer episodes at a time (--episodes)"
        )
    return DatasetError(
        f"{info.root}: the dataset has {n:,} data files (one episode a file), {bound}; "
        f"check its {info.total_episodes:,} episodes a part at a time with --episodes "
        f"(e.g. --episodes 0-{MAX_FILES_READ - 1})"
    )


def _asked_frames(
    pa, pq, info: DatasetInfo, files: list[_DataFile], asked: np.ndarray
) -> tuple[list[int], np.ndarray]:
    """The frames of the episodes ``asked`` in each file, and every episode index the
    files hold, from their episode_index column alone, a batch at a time."""
    counts = []
    found: list[np.ndarray] = []
    n_found = 0
    for f in files:
        count = 0
        for first, batch in _batches(pa, pq, f, ["episode_index"]):
            rows = _Rows([(f, first, batch.num_rows)])
            ep = _scalar_column(pa, batch.column(0), "episode_index", rows)
            count += int(np.count_nonzero(_members(ep, asked)))
            found.append(np.unique(ep))
            n_found += found[-1].size
            if n_found > 2 * MAX_EPISODES:
                found = [np.unique(np.concatenate(found))]
                n_found = found[0].size
                if n_found > MAX_EPISODES:
                    raise DatasetError(
                        f"{info.root}: the data files hold more than {MAX_EPISODES} "
                        "episodes; a dataset has at most that many"
                    )
        counts.append(count)
    present = np.unique(np.concatenate(found)) if found else np.empty(0, np.int64)
    return counts, present


def _absent(info: DatasetInfo, asked: np.ndarray, present: np.ndarray) -> DatasetError | None:
    if present.size == 0:
        return _no_frames(info)
    absent = asked[~_members(asked, present)].tolist()
    if absent:
        return DatasetError(
            f"{info.root}: no episode {absent[0]}; the dataset has episodes "
            f"{_listing(present.tolist())}"
        )
    return None


def _read_files(
    info: DatasetInfo, maps: Mapping[str, FeatureMap], episodes: Iterable[int] | None
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The frames of the episodes asked for (all by default), in file order: the scalar
    columns (int64 indices, float64 timestamps) and, per feature, its used columns in
    :func:`_used_columns`' order (float32 or float64), and every episode index the data
    files hold.

    Files named by their episode (v2.x) are opened only for the episodes asked for, and
    each must hold that episode's frames alone. At most :data:`MAX_FILES_READ` files are
    opened. The frames are counted from the parquet metadata (with ``episodes`` in
    files of several episodes, from the episode_index column) and refused beyond
    :data:`MAX_FRAMES` before any other data is read; the arrays are allocated once, and
    the files are read a batch at a time.
    """
    pa, pq = _pyarrow()
    widths = {k: m.width for k, m in maps.items()}
    columns = list(_REQUIRED_COLUMNS) + list(maps)
    asked = None if episodes is None else _episode_list(episodes, info.root)
    paths: Sequence[Path] = info.data_files
    named = info.file_episodes
    if named is not None and asked is not None:
        names = np.asarray(named, dtype=np.int64)
        refusal = _absent(info, asked, np.unique(names))
        if refusal is not None:
            raise refusal
        pick = np.flatnonzero(_members(names, asked))
        paths = [paths[i] for i in pick]
        named = names[pick].tolist()
    if len(paths) > MAX_FILES_READ:
        raise _too_many_files(info, len(paths), asked)
    files, dtypes = _data_files(pa, pq, info, paths, named, columns, widths)
    total = sum(f.rows for f in files)
    if asked is None or named is not None:  # every row of the files opened is read
        if total > MAX_FRAMES:
            raise _too_many_frames(info, total, asked)
        counts = [f.rows for f in files]
    else:
        if total > MAX_DATASET_FRAMES:
            raise DatasetError(
                f"{info.root}: the data files hold {total:,} frames, more than the "
                f"{MAX_DATASET_FRAMES:,} a dataset may hold; split it into datasets"
            )
        counts, present = _asked_frames(pa, pq, info, files, asked)
        refusal = _absent(info, asked, present)
        if refusal is not None:
            raise refusal
        if sum(counts) > MAX_FRAMES:
            raise _too_many_frames(info, sum(counts), asked)
    n = sum(counts)
    out = {
        "episode_index": np.empty(n, np.int64),
        "frame_index": np.empty(n, np.int64),
        "timestamp": np.empty(n),
    }
    used = {k: _used_columns(m) for k, m in maps.items()}
    out.update({k: np.empty((n, len(used[k])), dtypes[k]) for k in maps})
    filter_rows = asked is not None and named is None
    at = 0
    for rows, batch in _joined(pa, pq, files, counts, columns):
        part = {c: _scalar_column(pa, batch.column(c), c, rows) for c in _REQUIRED_COLUMNS}
        if named is not None:
            _check_named(rows, part["episode_index"])
        for k in maps:
            m = _matrix(pa, batch.column(k), widths[k], rows, k)
            part[k] = m[:, used[k]]
        if filter_rows:
            keep = _members(part["episode_index"], asked)
            part = {c: a[keep] for c, a in part.items()}
        size = part["episode_index"].shape[0]
        if at + size > n:
            raise DatasetError(f"{rows.spans[-1][0].where}: holds more rows than its metadata says")
        for c, a in part.items():
            out[c][at : at + size] = a
        at += size
    if at != n:
        raise DatasetError(
            f"{info.root}: the data files hold {at:,} frames of the episodes read, their "
            f"metadata {n:,}; a file is damaged"
        )
    if asked is None:
        present = np.unique(out["episode_index"])
    elif named is not None:
        present = asked
    return out, present


def _check_named(rows: _Rows, ep: np.ndarray) -> None:
    """Refuse a file named by its episode (``episode_000007.parquet``) that holds frames
    of another episode: an episode selection opens files by their names."""
    expected = np.repeat(
        np.array([f.episode for f, _, _ in rows.spans], dtype=np.int64),
        [n for _, _, n in rows.spans],
    )
    bad = np.flatnonzero(ep != expected)
    if bad.size:
        i = int(bad[0])
        where, row = rows.at(i)
        raise DatasetError(
            f"{where}: row {row} is of episode {int(ep[i])}, but the file's name gives "
            f"episode {int(expected[i])}; a file named by its episode holds that episode's "
            "frames alone (as lerobot writes them)"
        )


def row_blocks(n: int):
    """Slices of :data:`_BATCH_ROWS` rows covering rows 0..n: work over every frame a
    block at a time, with no temporary array of every frame."""
    for start in range(0, n, _BATCH_ROWS):
        yield slice(start, min(start + _BATCH_ROWS, n))


def _rows_where(values: np.ndarray, test) -> np.ndarray:
    """Rows of ``values`` (n, k) where ``test`` of a block of rows is true in some column,
    a block at a time (no temporary array of every frame)."""
    parts = [np.flatnonzero(test(values[b]).any(axis=1)) + b.start for b in row_blocks(len(values))]
    return np.concatenate(parts) if parts else np.empty(0, np.int64)


def _track(values: np.ndarray, fmap: FeatureMap, units: LeRobotUnits) -> Track:
    """A feature's used columns (arm, gripper, base velocity: :func:`_used_columns`) ->
    its :class:`Track`, converted a block of rows at a time."""
    q = np.empty((values.shape[0], 5))
    for b in row_blocks(values.shape[0]):
        q[b] = units.to_radians(values[b, :5])
    gripper = values[:, 5].astype(float) if fmap.gripper is not None else None
    base = None
    if fmap.base_velocity is not None:
        col = 5 if gripper is None else 6
        base = values[:, col : col + 3].astype(float)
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
    peaks = np.zeros(arm.shape[1])
    for b in row_blocks(arm.shape[0]):
        peaks = np.maximum(peaks, np.abs(arm[b]).max(axis=0))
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


_STEP_FACTOR = 1.5  # a median frame step within this factor of 1 / fps is in step
_TIME_UNITS = (  # timestamps written in a smaller unit than seconds: steps this many times 1/fps
    (1e3, "milliseconds", "1,000"),
    (1e6, "microseconds", "1,000,000"),
    (1e9, "nanoseconds", "1,000,000,000"),
)
_UNIT_FACTOR = 2.0  # a step within this factor of 1000 / fps is in milliseconds


def _median_steps(fr: np.ndarray, ts: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Each episode's median time step per frame (``diff(timestamp) / diff(frame_index)``:
    dropped frames do not count as slow ones), NaN for an episode of one frame. Episodes
    are taken a block of about :data:`_BATCH_ROWS` rows at a time (one sort a block), a
    longer one alone (one partition)."""
    n_ep = starts.size - 1
    med = np.full(n_ep, np.nan)
    i = 0
    while i < n_ep:
        j = int(np.searchsorted(starts, starts[i] + _BATCH_ROWS, "right")) - 1
        j = min(max(j, i + 1), n_ep)
        a, b = int(starts[i]), int(starts[j])
        d = np.diff(ts[a:b])
        with np.errstate(divide="ignore", invalid="ignore"):  # across episodes: dropped
            d /= np.diff(fr[a:b])
        if j == i + 1:
            if d.size:
                med[i] = np.median(d, overwrite_input=True)
        else:
            lengths = np.diff(starts[i : j + 1])
            gid = np.repeat(np.arange(j - i), lengths)[1:]  # the episode of each step's end
            first = starts[i + 1 : j] - a - 1  # the steps across a boundary
            keep = np.ones(d.size, bool)
            keep[first] = False
            d, gid = d[keep], gid[keep]
            d = d[np.lexsort((d, gid))]
            n_steps = np.bincount(gid, minlength=j - i)
            off = np.concatenate([[0], np.cumsum(n_steps)[:-1]])
            has = n_steps > 0
            lo, hi = off[has] + (n_steps[has] - 1) // 2, off[has] + n_steps[has] // 2
            med[i:j][has] = (d[lo] + d[hi]) / 2
        i = j
    return med


def _into_episodes(
    info: DatasetInfo, ep: np.ndarray, fr: np.ndarray, ts: np.ndarray, starts: np.ndarray
) -> None:
    """Check each episode's timestamps against ``fps`` and make them time into the
    episode, in place.

    Each episode's median step per frame is compared with ``1 / fps``: within a factor
    :data:`_STEP_FACTOR` it is in step; about 1,000 (1,000,000, 1e9) times it (within a
    factor :data:`_UNIT_FACTOR`) the timestamps are in milliseconds (micro-, nanoseconds),
    a one-line error that says to divide them; any other step is a warning that fps and
    the timestamps disagree (the times are then the timestamps').

    Times are made time into the episode: LeRobot's own timestamps (frame_index / fps,
    from 0 in each episode: the first frame's timestamp within half a step of its
    frame_index times the step) are kept as they are, dropped frames and all; any others
    (Unix time, a recorder's clock) are counted from the episode's first frame in the
    data files.

    Raises:
        DatasetError: timestamps in milliseconds, microseconds or nanoseconds.
    """
    fps = info.fps
    med = _median_steps(fr, ts, starts)
    ratio = med * fps
    episodes = ep[starts[:-1]]
    n_ep = episodes.size
    with np.errstate(invalid="ignore"):
        for factor, unit, divisor in _TIME_UNITS:
            hit = np.flatnonzero(np.abs(np.log(ratio / factor)) <= math.log(_UNIT_FACTOR))
            if hit.size:
                k = int(hit[0])
                raise DatasetError(
                    f"{info.root}: the timestamps look like {unit}, not seconds: episode "
                    f"{int(episodes[k])} steps {med[k]:.4g} a frame where fps {fps:g} "
                    f"gives {1 / fps:.4g} s ({ratio[k]:,.0f} times; {hit.size} of {n_ep} "
                    "episodes so); LeRobot records seconds (frame_index / fps): divide the "
                    f"timestamp column by {divisor}"
                )
        off = np.flatnonzero(np.abs(np.log(ratio)) > math.log(_STEP_FACTOR))
    if off.size:
        k = int(off[0])
        warnings.warn(
            UnitsWarning(
                f"{info.root}: the timestamps step {med[k]:.4g} s a frame in episode "
                f"{int(episodes[k])} ({off.size} of {n_ep} episodes so), {ratio[k]:.3g} "
                f"times the {1 / fps:.4g} s of info.json's fps {fps:g}: the fps or the "
                "timestamps are wrong; times are reported from the timestamps"
            ),
            stacklevel=3,
        )
    step = np.where(np.isfinite(med), med, 1.0 / fps)
    t_first = ts[starts[:-1]]
    lerobot = np.abs(t_first - fr[starts[:-1]] * step) <= 0.5 * step  # frame_index / fps
    origin = np.where(lerobot, 0.0, t_first)
    if np.any(origin != 0.0):
        ts -= np.repeat(origin, np.diff(starts))


def read_dataset(
    root: str | Path | DatasetInfo,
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
        root: the dataset folder (the one holding ``meta/`` and ``data/``), or what
            :func:`load_dataset_info` gave for it (its files are then not listed again:
            100,000 files take about 1.5 s).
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
        ``action`` (when recorded) its ``action`` track; each episode's timestamps are
        time into it (:func:`_into_episodes`: LeRobot's as they are, Unix times from the
        episode's first frame).

    Warns:
        UnitsWarning: an episode's median frame step more than 1.5 times off ``1 / fps``
            (the fps or the timestamps are wrong; the times are the timestamps').

    Raises:
        DatasetError: not a LeRobot dataset (names the missing file), feature names that
            do not match the robot, episodes that are not there, fewer or more frames
            than info.json's total_frames (all episodes read), more than
            :data:`MAX_FRAMES` frames to read (counted before they are read), more than
            :data:`MAX_FILES_READ` data files to open, a file named by its episode that
            holds another's frames, timestamps in milliseconds (or micro-, nanoseconds),
            malformed columns.
        NaNRowsError: NaN or missing joint values, joint values beyond
            :data:`MAX_JOINT_VALUE`, timestamps that are not finite, below 0 or beyond
            :data:`MAX_TIMESTAMP`, or that do not grow within an episode, with every bad
            (episode, frame).
        DatasetError: arm values that look like radians (every one within +-3.2, see
            :func:`planner.model.radians_hint`).
        MissingDependency: pyarrow is not installed.
        CalibrationError: ``mode``/``calibration`` do not fit the robot.
    """
    robot = require_robot(robot)
    if episodes is not None and (isinstance(episodes, (str, bytes)) or np.ndim(episodes) == 0):
        raise InputError(
            f"episodes must be a list of episode indices (episodes=[{episodes!r}] for one), "
            f"got {episodes!r:.40}"
        )
    info = root if isinstance(root, DatasetInfo) else load_dataset_info(root)
    if units is None:
        units = LeRobotUnits.for_robot(robot, mode, calibration)
    state_map = map_features(info, robot, STATE, arm_prefix)
    action_map = map_features(info, robot, ACTION, arm_prefix) if ACTION in info.features else None
    maps = {STATE: state_map}
    if action_map is not None:
        maps[ACTION] = action_map
    data, present = _read_files(info, maps, episodes)

    ep = data.pop("episode_index")
    fr = data.pop("frame_index")
    if ep.shape[0] == 0:
        raise _no_frames(info)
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
    del present

    dep, dfr = np.diff(ep), np.diff(fr)
    if not np.all((dep > 0) | ((dep == 0) & (dfr > 0))):
        order = np.lexsort((fr, ep))
        ep, fr = ep[order], fr[order]
        for c in list(data):  # one array at a time: the unsorted one is freed
            data[c] = data[c][order]
        del order
    del dep, dfr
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
    if ep.shape[0]:
        first = np.concatenate([[0], np.flatnonzero(np.diff(ep) != 0) + 1])
        late = first[fr[first] > 0]
        if late.size:  # frames lost before an episode's first one kept (not a gap inside)
            i = int(late[0])
            more = f", and {late.size - 1} more episodes so" if late.size > 1 else ""
            warnings.warn(
                ConventionNote(
                    f"{info.root}: episode {int(ep[i])} starts at frame_index {int(fr[i])}"
                    f"{more} (its first {int(fr[i])} frames are not in the data files); the "
                    "frames there are are judged, on their timestamps"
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
    ts = data.pop("timestamp")

    def frames(rows: np.ndarray) -> np.ndarray:  # (k, 2) episode, frame of the rows
        return np.stack([ep[rows], fr[rows]], axis=1)

    bad = np.flatnonzero(~np.isfinite(ts))
    if bad.size:
        raise NaNRowsError(info.root, "timestamp", frames(bad), "values")
    bad = np.flatnonzero((ts < 0.0) | (ts > MAX_TIMESTAMP))
    if bad.size:  # 1e30 s once came out as a grasp 1.3e33 ms into its episode
        raise NaNRowsError(
            info.root,
            "timestamp",
            frames(bad),
            f"values (below 0 or beyond {MAX_TIMESTAMP:.0e} s)",
            "out-of-range",
        )
    # frames in order, so an episode's time must grow from frame to frame (lerobot writes
    # frame_index / fps; its v2.x loader refused timestamps out of step with it)
    bad = np.flatnonzero((np.diff(ep) == 0) & (np.diff(ts) <= 0)) + 1
    if bad.size:
        raise NaNRowsError(
            info.root,
            "timestamp",
            frames(bad),
            "values (not after the frame before)",
            "out-of-order",
        )
    starts = np.concatenate([[0], np.flatnonzero(np.diff(ep)) + 1, [ep.shape[0]]]).astype(np.int64)
    _into_episodes(info, ep, fr, ts, starts)
    tracks: dict[str, Track] = {}
    for key, fmap in maps.items():
        values = data.pop(key)  # the used columns only, see _read_files
        bad = _rows_where(values, lambda b: ~np.isfinite(b))
        if bad.size:
            raise NaNRowsError(info.root, key, frames(bad))
        bad = _rows_where(values, lambda b: np.abs(b) > MAX_JOINT_VALUE)
        if bad.size:  # finite garbage (1e308 degrees) would reach a verdict as a pose
            raise NaNRowsError(
                info.root,
                key,
                frames(bad),
                f"joint values (beyond ±{MAX_JOINT_VALUE:g} in LeRobot units)",
                "out-of-range",
            )
        _refuse_radians(info.root, key, values[:, :5], robot)
        tracks[key] = _track(values, fmap, units)
        del values  # the raw values of one feature at a time

    state = tracks[STATE]
    action = tracks.get(ACTION)
    _frozen(ep)
    _frozen(fr)
    _frozen(ts)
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
