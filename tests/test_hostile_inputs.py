"""Hostile inputs found by a sweep over every subcommand that the other fuzz tests had not
reached: each must end in one line on stderr naming what is wrong and how to fix it, with
exit status 2 and no traceback, and must not overwrite anything.

Each case runs the real command through :func:`planner.cli.main` (no stubs).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fuzzing import run_cli
from utils import URDF_WITH_FIVE_JOINTS

from planner.errors import InputError

_run = run_cli


def _refused(argv: list[str], folder: Path, *words: str) -> str:
    """Run argv; assert exit status 2 and one stderr line holding every word; return it."""
    result, _out, err = _run(argv, folder)
    lines = [line for line in err.strip("\n").split("\n") if ": note: " not in line]
    assert result == 2, (argv, result, err[-2000:])
    assert "Traceback" not in err, err[-2000:]
    assert len(lines) == 1 and lines[0].startswith(f"planner {argv[0]}: error: "), err
    for word in words:
        assert word in lines[0], (word, lines[0])
    return lines[0]


# ------------------------------------------------------------------------ robot files


def _zero_length_urdf() -> str:
    """The five-joint test arm with every joint offset zero: the upper arm and the forearm
    have no length (the closed-form solve divided by them)."""
    text = URDF_WITH_FIVE_JOINTS
    for xyz in ('xyz="0.1 0 0"', 'xyz="0 0 0.05"', 'xyz="0.03 0 0"', 'xyz="0.05 0 0" rpy'):
        text = text.replace(xyz, 'xyz="0 0 0"' + (" rpy" if xyz.endswith("rpy") else ""))
    return text


@pytest.mark.parametrize(
    "argv",
    [
        ["ik", "--urdf", "zero.urdf", "--target", "0.01", "0", "0.05", "--approach", "1", "0", "0"],
        ["describe", "--urdf", "zero.urdf"],
        ["check", "task.toml"],
    ],
    ids=["ik", "describe", "check"],
)
def test_a_robot_file_with_zero_length_links_is_refused(tmp_path, argv):
    (tmp_path / "zero.urdf").write_text(_zero_length_urdf())
    (tmp_path / "task.toml").write_text(
        'robot = { urdf = "zero.urdf" }\n[[targets]]\nname = "t"\npoint = [0.0, 0, 0.0]\n'
        'approach = { kind = "vertical_any_yaw" }\ntolerance_deg = 5\ntolerance_mm = 3\n'
    )
    _refused(argv, tmp_path, "upper arm", "0 mm", "at least 1 mm")


# ------------------------------------------------------------------------- handover

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"


@pytest.mark.parametrize(
    "extra,flag",
    [(["--target", "nope"], "--target"), (["--fps", "nan"], "--fps"), (["--fps", "0"], "--fps")],
)
def test_handover_motion_options_need_a_trajectory(tmp_path, extra, flag):
    """--target and --fps choose the motion of --trajectory; without it they were ignored
    (a misspelt target name gave exit 0)."""
    argv = ["handover", str(PROBLEMS / "handover_mug_sideways.toml"), *extra]
    _refused(argv, tmp_path, flag, "goes with --trajectory")


# ---------------------------------------------------------------------- LeKiwi drive


@pytest.mark.parametrize(
    "flag,value,unit",
    [
        ("--drive-speed", "1e-300", "0.01 to 3 m/s"),
        ("--drive-yaw-rate", "1e-300", "1 to 720 deg/s"),
        ("--drive-accel", "1e-300", "0.01 to 10 m/s^2"),
        ("--drive-yaw-accel", "0.5", "1 to 3600 deg/s^2"),
    ],
)
@pytest.mark.parametrize("command", ["base", "trajectory"])
def test_drive_limits_have_a_least_value(tmp_path, command, flag, value, unit):
    """A drive speed of 1e-300 m/s made 'planner base' report a drive of 5e302 ms and
    'planner trajectory --fix' end in a ValueError traceback (an array of 1e300 frames)."""
    argv = [command, str(PROBLEMS / "fix_lekiwi_valve.toml"), flag, value]
    if command == "trajectory":
        argv.append("--fix")
    _refused(argv, tmp_path, flag, unit)


def test_a_drive_of_too_many_frames_is_refused(tmp_path):
    """A slow turn at 1000 frames a second: 90 s of drive, 90,000 frames (about 10 kB each
    in memory)."""
    argv = [
        "trajectory",
        str(PROBLEMS / "fix_lekiwi_valve.toml"),
        "--fix",
        "--drive-yaw-rate",
        "1",
        "--fps",
        "1000",
        "--out",
        "t.csv",
    ]
    _refused(argv, tmp_path, "frames at --fps 1000", "60,000", "lower --fps")
    assert not (tmp_path / "t.csv").exists()


# ------------------------------------------------------------------- trajectory outputs


@pytest.mark.parametrize(
    "problem,extra",
    [
        ("pick_cube_into_bin.toml", []),  # no base to drive: a TypeError traceback
        ("fix_placement_usb_side_socket.toml", ["--fix"]),  # a fixture fix, not a drive
    ],
)
def test_a_drive_plot_without_a_drive_is_refused(tmp_path, problem, extra):
    argv = ["trajectory", str(PROBLEMS / problem), *extra, "--drive-plot", "d.png"]
    argv += ["--out", "t.csv"]
    _refused(argv, tmp_path, "--drive-plot", "--fix or --base-pose")
    assert not (tmp_path / "t.csv").exists() and not (tmp_path / "d.png").exists()


def test_an_existing_drive_plot_is_refused_before_the_work(tmp_path):
    """It was found only after the trajectory had been planned and --out written."""
    (tmp_path / "d.png").write_bytes(b"old")
    argv = ["trajectory", str(PROBLEMS / "fix_lekiwi_valve.toml"), "--fix"]
    argv += ["--drive-plot", "d.png", "--out", "t.csv"]
    _refused(argv, tmp_path, "'d.png' exists", "--force")
    assert (tmp_path / "d.png").read_bytes() == b"old"
    assert not (tmp_path / "t.csv").exists()


def test_all_targets_refuses_a_drive_plot(tmp_path):
    argv = ["trajectory", str(PROBLEMS / "fix_lekiwi_valve.toml"), "--fix", "--all-targets"]
    argv += ["--lerobot", "ds", "--drive-plot", "d.png"]
    _refused(argv, tmp_path, "--drive-plot", "--all-targets")


# ------------------------------------------------------------------------- datasets


def _task(folder: Path) -> None:
    """folder/task.toml: one so101 target, approached from above."""
    (folder / "task.toml").write_text(
        'robot = "so101"\n[[targets]]\nname = "t"\npoint = [0.25, 0.0, 0.05]\n'
        'approach = { kind = "vertical_any_yaw" }\ntolerance_deg = 5\ntolerance_mm = 3\n'
    )


def _dataset(folder: Path, edit_info=None, edit_table=None) -> Path:
    """A one-episode so101 dataset at folder/ds, info.json and the data file edited."""
    import json

    import numpy as np
    import pyarrow.parquet as pq
    from lerobot_data import EpisodeData, write_dataset

    from planner.model import load_robot

    robot = load_robot("so101")
    q = robot.random_configurations(30, seed=0)
    root = write_dataset(folder / "ds", robot, [EpisodeData(q, np.linspace(80, 10, 30))])
    if edit_info is not None:
        info = json.loads((root / "meta" / "info.json").read_text())
        edit_info(info)
        (root / "meta" / "info.json").write_text(json.dumps(info))
    if edit_table is not None:
        data = root / "data" / "chunk-000" / "file-000.parquet"
        pq.write_table(edit_table(pq.read_table(data)), data)
    _task(folder)
    return root


def test_a_dataset_path_template_of_a_huge_width_is_refused(tmp_path):
    """{chunk_index:999999999d} formatted a 1 GB string (2 GB peak, 20 s) before the
    dataset was found incomplete."""
    pytest.importorskip("pyarrow")

    def wide(info):
        info["data_path"] = "data/{chunk_index:999999999d}.parquet"

    _dataset(tmp_path, edit_info=wide)
    _refused(["diagnose", "ds", "--task", "task.toml"], tmp_path, "too wide", "at most 20")


def test_a_stray_episode_index_is_named(tmp_path):
    """An episode_index of 2^62 in the place of 0: the message said 'missing: 0' alone."""
    pa = pytest.importorskip("pyarrow")

    def stray(table):
        i = table.schema.get_field_index("episode_index")
        return table.set_column(i, "episode_index", pa.array([2**62] * len(table), pa.int64()))

    _dataset(tmp_path, edit_table=stray)
    _refused(
        ["diagnose", "ds", "--task", "task.toml"],
        tmp_path,
        "missing: 0",
        f"unexpected: {2**62}",
    )


# ------------------------------------------------------------------ standard streams


def _closing(fd: int):
    import os

    return lambda: os.close(fd)


def _child(argv: list[str], close: int, tmp_path: Path):
    import os
    import subprocess
    import sys

    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.PIPE if close != 1 else None
    err = subprocess.PIPE if close != 2 else None
    return subprocess.run(
        [sys.executable, "-m", "planner", *argv],
        stdout=out,
        stderr=err,
        preexec_fn=_closing(close),
        cwd=tmp_path,
        env=env,
        timeout=120,
    )


IK = ["ik", "--robot", "so101", "--target", "0.3", "0", "0.1", "--approach", "1", "0", "0"]


def test_a_closed_stdout_is_one_line_and_status_2(tmp_path):
    """Started with stdout closed (planner ... >&-), the run ended in an AttributeError
    traceback (sys.stdout is None)."""
    run = _child(IK, 1, tmp_path)
    err = run.stderr.decode()
    assert run.returncode == 2, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert err.startswith("planner ik: error: standard output is closed"), err


def test_a_closed_stderr_keeps_the_status_of_a_bad_input(tmp_path):
    """Started with stderr closed (2>&-), a bad input ended with status 1 (the one-line
    error could not be written); the answer of a good one still reaches stdout."""
    bad = IK[:4] + ["nan"] + IK[5:]
    assert _child(bad, 2, tmp_path).returncode == 2
    good = _child(IK, 2, tmp_path)
    assert good.returncode == 0 and b"optimal" in good.stdout


# ------------------------------------------------------------------------------ viz


def test_viz_checks_the_host_with_port_0(tmp_path):
    """--port 0 (any free port) skipped the check of --host: with a host that is no
    address the server started, printed nothing and never answered."""
    pytest.importorskip("viser")
    _refused(["viz", "--port", "0", "--host", "not a host"], tmp_path, "cannot listen on")


# ---------------------------------------------------------------------------- check


def test_check_takes_at_most_100_files(tmp_path):
    """Every file is read whole (up to 1 MB) before the verdicts: 300 files of 1 MB took
    36 s and 360 MB, and nothing bounded the count."""
    (tmp_path / "a.toml").write_text("")  # never read: the count is checked first
    _refused(["check", *["a.toml"] * 101], tmp_path, "101 problem files", "at most 100")


def test_a_desk_height_out_of_range_names_the_range(tmp_path):
    """1e6 m was refused as 'not a finite number of metres'; now as beyond any reach,
    with the millimetres reading."""
    argv = ["map", "--robot", "so101", "--desk", "--height", "1e6", "--axis", "0", "0", "-1"]
    _refused(argv, tmp_path, "beyond any reach", "1e+06")


# -------------------------------------------------------------------------- outputs


@pytest.mark.skipif(not Path("/proc/self").exists(), reason="needs Linux's /proc")
def test_an_output_in_a_folder_that_takes_no_files_names_the_output(tmp_path):
    """A plot in /proc (a folder where no file can be made): the message named the
    temporary file (/proc/.x.png.pol1v3_d.tmp) instead of the plot."""
    argv = ["sweep", "--robot", "so101", "--target", "0.3", "0", "0.1", "--plot", "/proc/x.png"]
    line = _refused(argv, tmp_path, "/proc/x.png")
    assert ".tmp" not in line, line


@pytest.mark.parametrize("command", ["base", "trajectory"])
def test_landing_samples_are_bounded_by_their_memory(tmp_path, command):
    """1,000,000 landings were accepted: 1.9 GB and 50 s."""
    argv = [command, str(PROBLEMS / "fix_lekiwi_valve.toml"), "--samples", "1000000"]
    _refused(argv, tmp_path, "--samples", "1 to 100,000")


# ----------------------------------------------------------------------- robot names


@pytest.mark.parametrize(
    "argv",
    [
        ["describe", "--robot", ""],
        ["ik", "--urdf", " ", "--target", "0.3", "0", "0.1", "--approach", "1", "0", "0"],
    ],
    ids=["describe --robot ''", "ik --urdf ' '"],
)
def test_an_empty_robot_name_is_refused(tmp_path, argv):
    """--robot '' (an unset shell variable) described the default so101, exit 0; --urdf ''
    was read as the current folder."""
    flag = argv[1]
    _refused(argv, tmp_path, f"{flag} is empty", "so101")


def test_diagnose_refuses_an_empty_robot_name(tmp_path):
    pytest.importorskip("pyarrow")
    _dataset(tmp_path)
    argv = ["diagnose", "ds", "--task", "task.toml", "--robot", ""]
    _refused(argv, tmp_path, "--robot is empty")


# ------------------------------------------------------------------- negative numbers


def test_negative_numbers_in_scientific_notation_are_values(tmp_path):
    """argparse took -1e-3 for an option: --target 0.3 -1e-3 0.1 ended in 'expected 3
    arguments' although it is a valid target."""
    argv = ["ik", "--robot", "so101", "--target", "0.3", "-1e-3", "0.1"]
    argv += ["--approach", "1", "0", "-1E-2", "--json"]
    result, out, err = _run(argv, tmp_path)
    assert result == 0, err
    import json

    doc = json.loads(out)
    assert doc["tool_point_m"][1] == pytest.approx(-1e-3, abs=1e-6)


def test_a_negative_infinity_is_refused_as_not_finite(tmp_path):
    argv = ["ik", "--robot", "so101", "--target", "-inf", "0", "0.1", "--approach", "1", "0", "0"]
    _refused(argv, tmp_path, "--target must be finite")


def test_a_huge_argument_is_not_echoed_whole(tmp_path):
    """A 100,000-character robot file name: one line naming the file by its first and
    last characters, not a line of hundreds of kilobytes."""
    name = "r" * 60_000 + "s" * 40_000
    line = _refused(
        ["ik", "--urdf", name, "--target", "0.2", "0", "0.1", "--approach", "1", "0", "0"],
        tmp_path,
        "cannot be opened",
        "r" * 100 + "...",
        "..." + "s" * 30,
    )
    assert len(line) < 1000, len(line)


def test_a_joint_without_limits_is_said(tmp_path):
    """An arm joint with no <limit> in its URDF (or one of a turn or more) is taken as a
    full turn, and the load says so, naming the joint; the file's other limits stand."""
    import re
    import warnings

    from planner import load_robot
    from planner.model.conventions import ConventionNote

    path = tmp_path / "a.urdf"
    path.write_text(re.sub(r"<limit[^>]*/>", "", URDF_WITH_FIVE_JOINTS, count=1))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = load_robot(str(path), tool_frame="tool")
    notes = [str(w.message) for w in caught if issubclass(w.category, ConventionNote)]
    said = [n for n in notes if "no limits" in n]
    assert len(said) == 1 and "shoulder_pan" in said[0] and "-180 to 180 deg" in said[0]
    assert robot.lower[0] == pytest.approx(-math.pi) and robot.upper[0] == pytest.approx(math.pi)
    assert robot.upper[1] == pytest.approx(1.5)
    with warnings.catch_warnings(record=True) as caught:  # the file with all its limits
        warnings.simplefilter("always")
        (tmp_path / "b.urdf").write_text(URDF_WITH_FIVE_JOINTS)
        load_robot(str(tmp_path / "b.urdf"), tool_frame="tool")
    assert not [w for w in caught if "no limits" in str(w.message)]


def test_an_approach_shorter_than_a_control_step_is_refused(tmp_path):
    """--approach-s 1e-300 named a singular configuration as the likely cause; it is
    shorter than one control step, and the error says that, before any planning."""
    problem = Path(__file__).resolve().parents[1] / "problems" / "usb_socket_side_wall.toml"
    _refused(
        ["trajectory", str(problem), "--approach-s", "1e-300", "--out", "t.csv"],
        tmp_path,
        "at least one control step",
        "1e-300 s",
    )
    assert not (tmp_path / "t.csv").exists()


# -------------------------------------------------------------------------- weights


@pytest.mark.parametrize("command", ["ik", "sweep"])
def test_weights_too_small_for_the_solver_are_refused(tmp_path, command):
    """--weights 1e-320 1e-320 (positive, finite) ended in an OverflowError traceback:
    the solver's least shift scales with the sum of the weights, which underflowed."""
    argv = [command, "--robot", "so101", "--target", "0.3", "0", "0.15", "--weights"]
    argv += ["1e-320", "1e-320"]
    if command == "ik":
        argv += ["--approach", "1", "0", "0"]
    _refused(argv, tmp_path, "weights", "from 1e-09 to 1e+06", "only their ratio matters")


@pytest.mark.parametrize("weights", [["1e12", "1"], ["1", "2e6"]])
def test_weights_too_large_name_the_range_help_gives(tmp_path, weights):
    """The too-small message gave the library's range (to 1e12), the too-large one the
    command line's (1e6): one message, the range --help gives."""
    argv = ["ik", "--target", "0.3", "0", "0.15", "--approach", "1", "0", "0", "--weights"]
    _refused(argv + weights, tmp_path, "from 1e-09 to 1e+06", "only their ratio matters")


def test_the_page_takes_the_weights_of_the_solver():
    """The 3D page's request checked weights > 0 alone, its own copy of the solver's
    check: one check now, with the solver's bounds."""
    from planner.viz.state import ViewRequest

    with pytest.raises(InputError, match="from 1e-09"):
        ViewRequest(
            target=np.array([0.3, 0.0, 0.15]),
            approach=np.array([1.0, 0, 0]),
            weights=(1e-320, 1e-320),
        )


def test_viz_refuses_an_empty_host(tmp_path):
    """--host '' (an unset shell variable) listened on every interface (0.0.0.0 and ::)
    and printed http://:8080."""
    pytest.importorskip("viser")
    _refused(["viz", "--port", "0", "--host", ""], tmp_path, "--host is empty", "0.0.0.0")
    from planner.viz.ports import check_port

    with pytest.raises(InputError, match="every interface"):
        check_port(" ", 0)


# ----------------------------------------------------------------------- empty paths

_CUBE = str(PROBLEMS / "pick_cube_into_bin.toml")


@pytest.mark.parametrize(
    "argv,flag",
    [
        (["trajectory", _CUBE, "--out", ""], "--out"),
        (["trajectory", _CUBE, "--lerobot", " "], "--lerobot"),
        (["sweep", "--robot", "so101", "--target", "0.3", "0", "0.1", "--plot", ""], "--plot"),
        (["check", _CUBE, "--limits", ""], "--limits"),
        (["check", ""], "FILE"),
        (["diagnose", "", "--task", _CUBE], "DATASET"),
    ],
    ids=["--out", "--lerobot", "--plot", "--limits", "check FILE", "diagnose DATASET"],
)
def test_an_empty_path_is_refused(tmp_path, argv, flag):
    """An empty path (an unset shell variable) was the current folder: --out '' was
    'output '.': unknown file type', diagnose '' read the current folder, check ''
    said ': not a regular file'."""
    _refused(argv, tmp_path, f"argument {flag}: is empty")


@pytest.mark.parametrize("name", [".", "..", "sub/.."])
def test_a_dataset_folder_without_a_name_of_its_own_is_refused(tmp_path, name):
    """--lerobot . --force (run inside a dataset) failed on renaming '.' ('Device or
    resource busy') and left an empty ..old.XXXX folder inside the dataset."""
    (tmp_path / "sub").mkdir()
    (tmp_path / "meta").mkdir()
    (tmp_path / "meta" / "info.json").write_text("{}")  # the folder is a dataset to replace
    argv = ["trajectory", _CUBE, "--lerobot", name, "--force", "--repo-id", "me/x"]
    _refused(argv, tmp_path, "names no folder of its own")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["meta", "sub"]


def test_a_failed_folder_swap_leaves_the_old_folder_and_nothing_else(tmp_path, monkeypatch):
    """When the new folder cannot take the old one's name, the old folder goes back and
    no temporary folder is left beside it."""
    import os

    from planner.io.folders import output_folder

    target = tmp_path / "ds"
    (target / "meta").mkdir(parents=True)
    (target / "meta" / "info.json").write_text("old")
    real_rename = os.rename

    def rename(src, dst):
        if Path(dst) == target and Path(src).name != "d":  # the new folder's move fails
            raise OSError(18, "Invalid cross-device link", str(dst))
        real_rename(src, dst)

    monkeypatch.setattr(os, "rename", rename)
    with pytest.raises(OSError), output_folder(target, "meta/info.json", force=True) as tmp:
        (tmp / "new").write_text("new")
    assert (target / "meta" / "info.json").read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["ds"]


@pytest.mark.parametrize("flag", ["--pre-grasp-mm", "--retreat-mm"])
@pytest.mark.parametrize("value", ["1e-300", "0.5"])
def test_a_straight_line_under_a_millimetre_is_refused(tmp_path, flag, value):
    """--pre-grasp-mm 1e-300 planned an approach of no length, whose 'axis over the last
    20 mm' read 0.0000 deg without meaning anything."""
    argv = ["trajectory", str(PROBLEMS / "stack_blocks.toml"), flag, value]
    _refused(argv, tmp_path, flag, "at least 1 mm")


def test_dropped_frames_are_noted(tmp_path):
    """frame_index 0..19 then 25..29: the frames there are are judged, and the gap is said
    (it was accepted without a word)."""
    pytest.importorskip("pyarrow")

    def drop(table):
        keep = [i for i in range(len(table)) if not 20 <= i < 25]
        return table.take(keep)

    def fewer(info):
        info["total_frames"] = 25

    _dataset(tmp_path, edit_info=fewer, edit_table=drop)
    result, out, err = _run(["diagnose", "ds", "--task", "task.toml"], tmp_path)
    assert result in (0, 1), err
    notes = [line for line in err.splitlines() if ": note: " in line and "frame_index" in line]
    assert len(notes) == 1, err
    assert "jumps from 19 to 25" in notes[0] and "5 frames" in notes[0], notes[0]


def test_frames_missing_before_an_episodes_first_are_noted(tmp_path):
    """frame_index 3..29: a gap before the first frame kept is noted like one inside (it
    was accepted without a word)."""
    pytest.importorskip("pyarrow")

    def drop(table):
        return table.take(list(range(3, len(table))))

    def fewer(info):
        info["total_frames"] = 27

    _dataset(tmp_path, edit_info=fewer, edit_table=drop)
    result, out, err = _run(["diagnose", "ds", "--task", "task.toml"], tmp_path)
    assert result in (0, 1), err
    notes = [line for line in err.splitlines() if ": note: " in line and "frame_index" in line]
    assert len(notes) == 1, err
    assert "episode 0 starts at frame_index 3" in notes[0], notes[0]
    assert "its first 3 frames are not in the data files" in notes[0], notes[0]


@pytest.mark.parametrize("kind", ["folder", "loop", "fifo"])
def test_an_info_json_that_is_no_file_is_named(tmp_path, kind):
    """meta/info.json as a folder, a link to itself or a pipe was reported 'missing'."""
    import os

    meta = tmp_path / "ds" / "meta"
    meta.mkdir(parents=True)
    info = meta / "info.json"
    if kind == "folder":
        info.mkdir()
    elif kind == "loop":
        info.symlink_to("info.json")
    else:
        os.mkfifo(info)
    _task(tmp_path)
    _refused(["diagnose", "ds", "--task", "task.toml"], tmp_path, "not a regular file")


def test_an_empty_repo_id_is_refused(tmp_path):
    """--repo-id '' fell back to the default name without a word."""
    argv = ["trajectory", str(PROBLEMS / "stack_blocks.toml"), "--lerobot", "out", "--repo-id", ""]
    _refused(argv, tmp_path, "--repo-id is empty")


@pytest.mark.parametrize("value", ["1e-300", "0.005"])
def test_a_gripper_closing_faster_than_a_servo_is_refused(tmp_path, value):
    """--gripper-close-s 1e-300 was rounded up to one frame without a word."""
    argv = ["trajectory", str(PROBLEMS / "stack_blocks.toml"), "--gripper-close-s", value]
    _refused(argv, tmp_path, "--gripper-close-s", "at least 0.01 s")


def test_the_gripper_plan_takes_the_same_least_closing_time():
    from planner.trajectory import GripperPlan

    with pytest.raises(InputError, match="from 0.01 to 10 s"):
        GripperPlan("grasp", close_s=1e-300)


def test_api_arguments_of_the_wrong_kind_get_one_line_errors(tmp_path):
    """A robot name where a Robot is read, a file's path where a Problem is, "down" as an
    axis, one episode index: each was a numpy or attribute error from deep inside."""
    from planner import InputError, load_robot
    from planner.ik import solve_ik
    from planner.lerobot import read_dataset
    from planner.maps import reach_map
    from planner.placement import place_base, place_fixture
    from planner.problem import load_problem

    so101 = load_robot("so101")
    problems = Path(__file__).resolve().parents[1] / "problems"
    cases = [
        (lambda: solve_ik(so101, "abc", [1.0, 0.0, 0.0]), "target must be three numbers"),
        (lambda: solve_ik(so101, [0.2, 0.0, 0.1], "down"), "approach axis must be three"),
        (lambda: reach_map("so101"), "robot must be a Robot, got the str 'so101'"),
        (
            lambda: place_fixture(str(problems / "fix_placement_usb_side_socket.toml")),
            "problem must be a Problem, got the str",
        ),
        (
            lambda: place_base(load_problem(problems / "fix_lekiwi_valve.toml"), samples=-1),
            "samples must be a whole number >= 1, got -1",
        ),
        (lambda: read_dataset(tmp_path, so101, episodes=0), "episodes must be a list"),
        (lambda: read_dataset(tmp_path, "so101"), "robot must be a Robot"),
    ]
    for call, words in cases:
        with pytest.raises(InputError) as e:
            call()
        assert words in str(e.value) and "\n" not in str(e.value)


def test_ranges_and_sample_counts_are_taken_whole_or_refused():
    """A third value of a map range was dropped, and pan_samples 0 raised to 3, silently."""
    from planner import InputError, load_robot
    from planner.approach import ApproachSet, best_approaches
    from planner.maps import reach_map
    from planner.maps.desk import desk_map

    so101 = load_robot("so101")
    with pytest.raises(InputError, match="the radius range must be two numbers"):
        reach_map(so101, radius=(0.1, 0.2, 0.3))
    with pytest.raises(InputError, match="the x range must be two numbers"):
        desk_map(so101, 0.05, [0.0, 1.0, 0.0], x=(0.1, 0.2, 0.3), y=(0.0, 0.1))
    aset = ApproachSet.single([1.0, 0.0, 0.0])
    for bad in (0, -5, 2.5, True):
        with pytest.raises(InputError, match="pan_samples must be"):
            best_approaches(so101, np.array([[0.25, 0.0, 0.1]]), aset, pan_samples=bad)
