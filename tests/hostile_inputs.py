"""Hostile input files of every class, written by the project's tests (none come from a
user): the table of :func:`hostile_cases` and what each must give.

Each case is a ``planner`` command line over files written into a folder, the exact exit
status it must end with and a phrase of its one stderr line. The classes:

- ``size``: polygons past the vertex budget, one as large as the budget allows (accepted);
- ``non-finite``: NaN and infinities in datasets, limits, calibration and info.json;
- ``paths``: info.json path templates that lead outside the dataset folder or are
  malformed, symbolic links out of it;
- ``nesting``: deep arrays and tables, long integers, in every document the planner reads;
- ``dataset``: zero frames, huge episode counts, wrong column types, NaN indices;
- ``small``: the smaller gaps (a name ending in a newline, a tolerance of 5e-324,
  duplicate turntable carries, huge --episodes lists, a byte-order mark, duplicate URDF
  joint names).

``tests/test_hostile.py`` runs the table in a child process (exit status, one stderr
line, peak memory by ``resource.getrusage``); ``benchmarks/hostile.py`` times it.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Case", "hostile_cases", "star_polygon", "write_polygon_problem"]

TASK = """robot = "so101"
[[targets]]
name = "handle"
point = [0.3, 0.0, 0.15]
approach = {{ kind = "axis_free_roll", axis = [0.866, 0.5, 0.0] }}
tolerance_deg = 3.0
tolerance_mm = 5.0
{extra}"""


@dataclass(frozen=True)
class Case:
    """One hostile input: ``argv`` for ``planner`` (run in the case folder), the exit status
    and a phrase the one stderr line must hold ("" for a run that must succeed)."""

    klass: str
    name: str
    argv: tuple[str, ...]
    status: int
    phrase: str


def star_polygon(n: int, r0: float = 0.6, r1: float = 0.55, cx: float = 0.2) -> list:
    """A simple star-shaped outline of n vertices around (cx, 0)."""
    return [
        (
            cx + (r0 if k % 2 == 0 else r1) * math.cos(2 * math.pi * k / n),
            (r0 if k % 2 == 0 else r1) * math.sin(2 * math.pi * k / n),
        )
        for k in range(n)
    ]


def _poly(points) -> str:
    return "[" + ", ".join(f"[{x:.6f}, {y:.6f}]" for x, y in points) + "]"


def write_polygon_problem(path: Path, table: list, keep_outs: list | None = None) -> Path:
    """A task whose table outline is ``table`` (and, with ``keep_outs``, a workpiece with a
    placement region and those keep-outs)."""
    extra = f"[scene.table]\nregion = {_poly(table)}\n"
    if keep_outs is not None:
        extra += (
            "[workpieces.part]\nx = 0.3\ny = 0.0\n[workpieces.part.placement]\n"
            "region = [[0.1, -0.3], [0.5, -0.3], [0.5, 0.3], [0.1, 0.3]]\n"
            f"keep_outs = [{', '.join(_poly(k) for k in keep_outs)}]\n"
        )
    path.write_text(TASK.format(extra=extra))
    return path


def _dataset_copy(demo: Path, folder: Path, name: str) -> Path:
    d = folder / name
    shutil.copytree(demo, d)
    return d


def _info(d: Path) -> dict:
    return json.loads((d / "meta/info.json").read_text())


def _set_info(d: Path, info: dict) -> None:
    (d / "meta/info.json").write_text(json.dumps(info))


def _edit_column(d: Path, column: str, fn) -> None:
    """Rewrite ``column`` of every data file with ``fn(pyarrow table) -> array``."""
    import pyarrow.parquet as pq

    for p in sorted((d / "data").rglob("*.parquet")):
        t = pq.read_table(p)
        t = t.set_column(t.schema.get_field_index(column), column, fn(t))
        pq.write_table(t, p)


def _state_with(value: float, row: int, col: int):
    import pyarrow as pa

    def fn(t):
        a = t.column("observation.state").combine_chunks()
        v = np.asarray(a.flatten()).reshape(len(a), -1).astype(np.float64).copy()
        if row < len(v):
            v[row, col] = value
        return pa.FixedSizeListArray.from_arrays(pa.array(v.ravel()), v.shape[1])

    return fn


def hostile_cases(
    folder: Path, demo: Path, task: Path, reference: Path | None = None
) -> list[Case]:
    """Write every hostile input into ``folder`` and return the table.

    Args:
        folder: an empty folder for the files.
        demo: a valid LeRobot dataset (``tests/readme_data.py``'s pick_mug_side).
        task: its task file.
        reference: the folder of the reference robot descriptions (for the URDF case).
    """
    import pyarrow as pa

    f = folder
    cases: list[Case] = []
    ds = str(demo)
    diag = ("diagnose", ds, "--task", str(task))

    def add(klass, name, argv, status, phrase):
        cases.append(Case(klass, name, tuple(str(a) for a in argv), status, phrase))

    # ------------------------------------------------------------------ size
    add(
        "size",
        "10000-vertex table",
        ["check", write_polygon_problem(f / "p10k.toml", star_polygon(10_000))],
        0,
        "",
    )
    add(
        "size",
        "10002-vertex table",
        ["check", write_polygon_problem(f / "p10k2.toml", star_polygon(10_002))],
        2,
        "more than 10000 vertices",
    )
    keep = [star_polygon(4000, 0.02, 0.015, cx) for cx in (0.15, 0.25, 0.35)]
    add(
        "size",
        "3 keep-outs of 4000 vertices",
        ["check", write_polygon_problem(f / "ko.toml", star_polygon(8), keep)],
        2,
        "more than 10000 vertices in all",
    )
    crossing = star_polygon(9000)
    crossing[4500], crossing[4501] = crossing[4501], crossing[4500]
    crossing[10], crossing[4000] = crossing[4000], crossing[10]
    add(
        "size",
        "9000-vertex self-crossing",
        ["check", write_polygon_problem(f / "x9k.toml", crossing)],
        2,
        "self-intersecting polygon",
    )
    pinch = star_polygon(6000)
    pinch[3000] = pinch[0]
    add(
        "size",
        "6000-vertex pinched outline",
        ["check", write_polygon_problem(f / "pinch.toml", pinch)],
        2,
        "self-intersecting polygon",
    )

    # ------------------------------------------------------------------ non-finite
    for name, value, row, col in (
        ("+inf at the grasp frame", math.inf, 39, 1),
        ("-inf in wrist_roll", -math.inf, 5, 4),
        ("NaN in the gripper", math.nan, 20, 5),
        ("1e308 degrees", 1e308, 12, 0),
    ):
        d = _dataset_copy(demo, f, f"nf_{row}_{col}")
        _edit_column(d, "observation.state", _state_with(value, row, col))
        phrase = (
            "out-of-range" if math.isfinite(value) else "NaN, infinite or missing"
        ) + " joint values"
        add("non-finite", name + " (text)", ["diagnose", d, "--task", task], 2, phrase)
        add("non-finite", name + " (--json)", ["diagnose", d, "--task", task, "--json"], 2, phrase)
    d = _dataset_copy(demo, f, "nf_ts")
    _edit_column(
        d,
        "timestamp",
        lambda t: pa.array(
            np.where(np.arange(t.num_rows) == 7, np.inf, np.asarray(t.column("timestamp")))
        ),
    )
    add(
        "non-finite",
        "infinite timestamp",
        ["diagnose", d, "--task", task],
        2,
        "timestamp has NaN, infinite",
    )
    (f / "inf_limits.toml").write_text("[joints]\nshoulder_pan = [-inf, 90]\n")
    add(
        "non-finite",
        "limits -inf",
        ["check", task, "--limits", f / "inf_limits.toml"],
        2,
        "finite numbers",
    )
    (f / "nan_limits.json").write_text('{"joints": {"shoulder_pan": [NaN, 90]}}')
    add(
        "non-finite",
        "limits NaN (JSON)",
        ["check", task, "--limits", f / "nan_limits.json"],
        2,
        "NaN is not a JSON number",
    )
    (f / "big_limits.json").write_text('{"joints": {"shoulder_pan": [-1e400, 90]}}')
    add(
        "non-finite",
        "limits 1e400 (JSON)",
        ["check", task, "--limits", f / "big_limits.json"],
        2,
        "out of range",
    )
    from lerobot_data import SO101_CALIBRATION

    cal = json.dumps(SO101_CALIBRATION)
    calib = ["diagnose", ds, "--task", task, "--units", "range_m100_100", "--calibration"]
    (f / "inf_cal.json").write_text(cal.replace('"range_max": 3320', '"range_max": Infinity', 1))
    add(
        "non-finite",
        "calibration Infinity",
        [*calib, f / "inf_cal.json"],
        2,
        "Infinity is not a JSON number",
    )
    d = _dataset_copy(demo, f, "nf_fps")
    (d / "meta/info.json").write_text(
        (d / "meta/info.json").read_text().replace('"fps": 30', '"fps": 1e999')
    )
    add("non-finite", "info.json fps 1e999", ["diagnose", d, "--task", task], 2, "out of range")

    # ------------------------------------------------------------------ paths
    outside = f / "other_project"
    shutil.copytree(demo, outside)
    for name, template, phrase in (
        (
            "../ to another dataset",
            "../other_project/data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
            "leads outside the dataset folder",
        ),
        ("** over the filesystem", "**/*.parquet", "glob or escape characters"),
        ("absolute path", "/etc/{chunk_index}.parquet", "leads outside the dataset folder"),
        ("home folder", "~/{chunk_index}.parquet", "leads outside the dataset folder"),
        ("unknown placeholder", "data/{nope}.parquet", "uses the placeholder {nope}"),
        ("bad format spec", "data/{chunk_index:zz}.parquet", "is not a valid format"),
        ("lone brace", "data/{", "is not a valid template"),
        ("attribute lookup", "data/{chunk_index.real}.parquet", "uses the placeholder"),
        ("conversion", "data/{chunk_index!r}.parquet", "uses the placeholder"),
        ("a number", 42, "must be a relative path template"),
        (
            "character class",
            "data/chunk-[0-9]*/file-{file_index:03d}.parquet",
            "glob or escape characters",
        ),
    ):
        d = _dataset_copy(demo, f, "path_" + "".join(c if c.isalnum() else "_" for c in name))
        info = _info(d)
        info["data_path"] = template
        _set_info(d, info)
        add("paths", name, ["diagnose", d, "--task", task], 2, phrase)
    d = _dataset_copy(demo, f, "path_video")
    info = _info(d)
    info["video_path"] = "../../videos/{video_key}/{episode_index}.mp4"
    _set_info(d, info)
    add("paths", "video_path with ..", ["diagnose", d, "--task", task], 2, "video_path")
    d = _dataset_copy(demo, f, "path_symlink_data")
    shutil.rmtree(d / "data")
    os.symlink(outside / "data", d / "data")
    add(
        "paths",
        "data/ a symbolic link out",
        ["diagnose", d, "--task", task],
        2,
        "leads outside the dataset folder",
    )
    d = _dataset_copy(demo, f, "path_symlink_file")
    target = sorted((d / "data").rglob("*.parquet"))[0]
    target.unlink()
    os.symlink(sorted((outside / "data").rglob("*.parquet"))[0], target)
    add(
        "paths",
        "one data file a link out",
        ["diagnose", d, "--task", task],
        2,
        "leads outside the dataset folder",
    )
    d = _dataset_copy(demo, f, "path_symlink_info")
    (d / "meta/info.json").unlink()
    os.symlink(outside / "meta/info.json", d / "meta/info.json")
    add(
        "paths",
        "info.json a link out",
        ["diagnose", d, "--task", task],
        2,
        "leads outside the dataset folder",
    )

    # ------------------------------------------------------------------ nesting
    problem = task.read_text()
    (f / "deep_problem.toml").write_text(
        problem + "description = " + "[" * 3000 + "]" * 3000 + "\n"
    )
    add(
        "nesting",
        "4 KB of nested arrays (problem)",
        ["check", f / "deep_problem.toml"],
        2,
        "nested deeper than 32",
    )
    (f / "deep_inline.toml").write_text(problem + "x = " + "{a = " * 2000 + "1" + "}" * 2000 + "\n")
    add(
        "nesting",
        "nested inline tables (problem)",
        ["check", f / "deep_inline.toml"],
        2,
        "nested deeper than 32",
    )
    (f / "dotted.toml").write_text(problem + ".".join(["a"] * 20000) + " = 1\n")
    add(
        "nesting",
        "a 20000-part dotted key",
        ["check", f / "dotted.toml"],
        2,
        "a dotted key of more than 32 parts",
    )
    (f / "digits.toml").write_text(
        problem.replace("tolerance_mm = 5.0", "tolerance_mm = " + "9" * 5000)
    )
    add("nesting", "a 5000-digit integer (problem)", ["check", f / "digits.toml"], 2, "5000 digits")
    (f / "digits400.toml").write_text(
        problem.replace("tolerance_mm = 5.0", "tolerance_mm = " + "9" * 400)
    )
    add(
        "nesting", "a 400-digit integer (problem)", ["check", f / "digits400.toml"], 2, "400 digits"
    )
    (f / "deep_limits.toml").write_text("min_pos = " + "[" * 2000 + "]" * 2000 + "\n")
    add(
        "nesting",
        "nested arrays (limits TOML)",
        ["check", task, "--limits", f / "deep_limits.toml"],
        2,
        "nested deeper than 32",
    )
    (f / "deep_limits.json").write_text('{"joints": ' + "[" * 100_000 + "]" * 100_000 + "}")
    add(
        "nesting",
        "nested arrays (limits JSON)",
        ["check", task, "--limits", f / "deep_limits.json"],
        2,
        "nested deeper than 32",
    )
    (f / "big_limits.toml").write_text("[joints]\nshoulder_pan = [0, " + "9" * 400 + "]\n")
    add(
        "nesting",
        "a 400-digit integer (limits)",
        ["check", task, "--limits", f / "big_limits.toml"],
        2,
        "400 digits",
    )
    (f / "digits_limits.json").write_text('{"joints": {"shoulder_pan": [0, ' + "9" * 5000 + "]}}")
    add(
        "nesting",
        "a 5000-digit integer (limits JSON)",
        ["check", task, "--limits", f / "digits_limits.json"],
        2,
        "5000 digits",
    )
    (f / "deep_cal.json").write_text("[" * 100_000 + "]" * 100_000)
    add(
        "nesting",
        "nested arrays (calibration)",
        [*calib, f / "deep_cal.json"],
        2,
        "nested deeper than 32",
    )
    (f / "big_cal.json").write_text(cal.replace("3320", "9" * 400, 1))
    add(
        "nesting",
        "a 400-digit integer (calibration)",
        [*calib, f / "big_cal.json"],
        2,
        "400 digits",
    )
    d = _dataset_copy(demo, f, "deep_info")
    (d / "meta/info.json").write_text('{"features": ' + "[" * 100_000 + "]" * 100_000 + "}")
    add(
        "nesting",
        "nested arrays (info.json)",
        ["diagnose", d, "--task", task],
        2,
        "nested deeper than 32",
    )
    d = _dataset_copy(demo, f, "big_info")
    info = _info(d)
    info["total_frames"] = "@"
    (d / "meta/info.json").write_text(json.dumps(info).replace('"@"', "9" * 400))
    add(
        "nesting",
        "a 400-digit integer (info.json)",
        ["diagnose", d, "--task", task],
        2,
        "digits is too large",
    )

    # ------------------------------------------------------------------ dataset
    import pyarrow.parquet as pq

    def _in_radians(t):
        a = t.column("observation.state").combine_chunks()
        v = np.asarray(a.flatten()).reshape(len(a), -1).astype(np.float64).copy()
        v[:, :5] = np.radians(v[:, :5])
        return pa.FixedSizeListArray.from_arrays(pa.array(v.ravel()), v.shape[1])

    d = _dataset_copy(demo, f, "ds_radians")
    _edit_column(d, "observation.state", _in_radians)
    add(
        "dataset",
        "arm joints in radians",
        ["diagnose", d, "--task", task, "--units", "degrees"],
        2,
        "observation.state: every arm joint value lies within",
    )

    # a key given twice: json.loads keeps the last one without a word
    d = _dataset_copy(demo, f, "ds_fps_twice")
    text = (d / "meta/info.json").read_text()
    assert text.count('"fps": 30') == 1
    (d / "meta/info.json").write_text(text.replace('"fps": 30', '"fps": 1000, "fps": 30'))
    add(
        "dataset",
        "fps twice in info.json",
        ["diagnose", d, "--task", task],
        2,
        'meta/info.json: the key "fps" is given twice; JSON keys are unique: keep one',
    )
    d = _dataset_copy(demo, f, "ds_names_twice")
    info = _info(d)
    text = json.dumps(info).replace('"names": [', '"names": ["x"], "names": [', 1)
    (d / "meta/info.json").write_text(text)
    add(
        "dataset",
        "names twice in a feature",
        ["diagnose", d, "--task", task],
        2,
        'the key "names" is given twice in the object features.',
    )
    (f / "twice_limits.json").write_text(
        '{"joints": {"shoulder_pan": [-90, 90], "shoulder_pan": [-10, 10]}}'
    )
    add(
        "dataset",
        "a joint twice in limits (JSON)",
        ["check", task, "--limits", f / "twice_limits.json"],
        2,
        'twice_limits.json: the key "shoulder_pan" is given twice in the object joints',
    )
    (f / "twice_cal.json").write_text(
        cal.replace('"range_max": 3320', '"range_max": 3320, "range_max": 4000', 1)
    )
    add(
        "dataset",
        "range_max twice in a calibration",
        [*calib, f / "twice_cal.json"],
        2,
        'twice_cal.json: the key "range_max" is given twice in the object shoulder_pan',
    )

    d = _dataset_copy(demo, f, "ds_zero")
    for p in sorted((d / "data").rglob("*.parquet")):
        pq.write_table(pq.read_table(p).slice(0, 0), p)
    add("dataset", "zero frames", ["diagnose", d, "--task", task], 2, "hold no frames")
    d = _dataset_copy(demo, f, "ds_1e13")
    info = _info(d)
    info["total_episodes"] = 10**13
    _set_info(d, info)
    add(
        "dataset",
        "total_episodes 1e13",
        ["diagnose", d, "--task", task],
        2,
        "total_episodes must be a whole number from 0 to 1000000",
    )
    d = _dataset_copy(demo, f, "ds_strings")
    _edit_column(d, "observation.state", lambda t: pa.array([["a"] * 6] * t.num_rows))
    add(
        "dataset",
        "strings in observation.state",
        ["diagnose", d, "--task", task],
        2,
        "expected a list of numbers per row",
    )
    d = _dataset_copy(demo, f, "ds_nested")
    _edit_column(d, "observation.state", lambda t: pa.array([[[1.0]] * 6] * t.num_rows))
    add(
        "dataset",
        "nested lists in observation.state",
        ["diagnose", d, "--task", task],
        2,
        "expected a list of numbers per row",
    )
    d = _dataset_copy(demo, f, "ds_scalar")
    _edit_column(d, "observation.state", lambda t: pa.array(np.zeros(t.num_rows)))
    add(
        "dataset",
        "a scalar observation.state",
        ["diagnose", d, "--task", task],
        2,
        "expected a list of numbers per row",
    )
    d = _dataset_copy(demo, f, "ds_ts_string")
    _edit_column(d, "timestamp", lambda t: pa.array(["x"] * t.num_rows))
    add(
        "dataset",
        "strings as timestamps",
        ["diagnose", d, "--task", task],
        2,
        "timestamp must hold numbers",
    )
    d = _dataset_copy(demo, f, "ds_nan_index")
    _edit_column(
        d,
        "episode_index",
        lambda t: pa.array(
            np.where(
                np.arange(t.num_rows) == 0, np.nan, np.asarray(t.column("episode_index"), float)
            )
        ),
    )
    add(
        "dataset",
        "NaN episode index",
        ["diagnose", d, "--task", task],
        2,
        "episode_index must hold whole numbers, got nan",
    )
    d = _dataset_copy(demo, f, "ds_neg_index")
    _edit_column(d, "frame_index", lambda t: pa.array(np.asarray(t.column("frame_index")) - 5))
    add(
        "dataset",
        "negative frame index",
        ["diagnose", d, "--task", task],
        2,
        "frame_index must be >= 0",
    )
    d = _dataset_copy(demo, f, "ds_half_index")
    _edit_column(
        d, "frame_index", lambda t: pa.array(np.asarray(t.column("frame_index"), float) + 0.5)
    )
    add(
        "dataset",
        "frame index 0.5",
        ["diagnose", d, "--task", task],
        2,
        "frame_index must hold whole numbers",
    )
    d = _dataset_copy(demo, f, "ds_fps")
    info = _info(d)
    info["fps"] = -30
    _set_info(d, info)
    add(
        "dataset",
        "negative fps",
        ["diagnose", d, "--task", task],
        2,
        "fps must be a positive number",
    )

    # ------------------------------------------------------------------ small gaps
    (f / "newline.toml").write_text(problem.replace('name = "handle"', 'name = "handle\\n"'))
    add(
        "small",
        "a target name ending in a newline",
        ["check", f / "newline.toml"],
        2,
        "expected a name of letters",
    )
    (f / "tiny_tol.toml").write_text(
        problem.replace("tolerance_deg = 3.0", "tolerance_deg = 5e-324")
    )
    add("small", "tolerance_deg 5e-324", ["check", f / "tiny_tol.toml"], 2, "must be >= 0.001")
    (f / "tiny_mm.toml").write_text(problem.replace("tolerance_mm = 5.0", "tolerance_mm = 5e-324"))
    add("small", "tolerance_mm 5e-324", ["check", f / "tiny_mm.toml"], 2, "must be >= 0.001")
    (f / "carries.toml").write_text(
        problem
        + '[workpieces.mug]\nx = 0.3\ny = 0.0\n[scene.turntable]\ncentre = [0.3, 0.0]\nradius = 0.1\ncarries = ["mug", "mug"]\n'
    )
    add(
        "small",
        "a turntable carrying one workpiece twice",
        ["check", f / "carries.toml"],
        2,
        "is already listed as carries[0]",
    )
    ranges = ",".join(f"{k * 1_000_000}-{k * 1_000_000 + 999_999}" for k in range(20))
    add(
        "small",
        "20 ranges of 1M episodes",
        [*diag, "--episodes", ranges],
        2,
        "more than 1000000 episodes",
    )
    add(
        "small",
        "a 5000-digit episode",
        [*diag, "--episodes", "9" * 5000],
        2,
        "is not an episode index",
    )
    (f / "bom.toml").write_bytes(b"\xef\xbb\xbf" + task.read_bytes())
    add("small", "a UTF-8 byte-order mark (accepted)", ["check", f / "bom.toml"], 0, "")
    (f / "bom_limits.json").write_bytes(b'\xef\xbb\xbf{"joints": {"shoulder_pan": [-90, 90]}}')
    add(
        "small",
        "a byte-order mark in limits JSON (accepted)",
        ["check", task, "--limits", f / "bom_limits.json"],
        0,
        "",
    )
    ref = reference / "so101" / "so101_new_calib.urdf" if reference is not None else None
    if ref is not None and ref.is_file():
        text = ref.read_text().replace(
            '<joint name="elbow_flex" type="revolute">', '<joint name="wrist_flex" type="revolute">'
        )
        (f / "dup.urdf").write_text(text)
        add(
            "small",
            "two URDF joints with one name",
            ["describe", "--urdf", f / "dup.urdf"],
            2,
            "2 joints are named 'wrist_flex'",
        )
    return cases
