"""``planner describe``: the figures it reports, and one-line errors with exit status 2."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from utils import URDF_WITH_FIVE_JOINTS, write_urdf

from planner.cli import main


@pytest.fixture(scope="module")
def readme_text() -> str:
    return (Path(__file__).resolve().parents[1] / "docs" / "describe.md").read_text()


@pytest.fixture(scope="module")
def so101_json() -> dict:
    """``planner describe --robot so101 --json`` run once, through the console entry point
    in a fresh interpreter, exactly as a user runs it."""
    out = subprocess.run(
        [sys.executable, "-m", "planner", "describe", "--robot", "so101", "--json"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert out.stderr == ""
    return json.loads(out.stdout)


def test_describe_so101_json_acceptance(so101_json):
    d = so101_json
    assert d["robot"] == "so101"
    assert d["topology_ok"] is True
    assert d["max_out_of_plane_axis"] <= 2e-5
    assert d["max_horizontal_reach_m"] == pytest.approx(0.4408, abs=5e-4)
    assert d["tool_height_range_m"][0] == pytest.approx(-0.2249, abs=5e-4)
    assert d["tool_height_range_m"][1] == pytest.approx(0.5270, abs=5e-4)
    assert abs(d["lateral_offsets_m"]["wrist_roll_axis"]) < 5e-4
    assert d["tool_offset_from_roll_axis_m"] == pytest.approx(0.0079, abs=1e-4)
    # at the fixed jaw: the whole offset is along the jaw line, away from the moving jaw
    assert d["tool_point_side"] == "fixed jaw"
    assert d["tool_offset_toward_moving_jaw_m"] == pytest.approx(-0.0079, abs=1e-4)
    assert d["conventions"]["zero"] == "built-in" and d["conventions"]["tool_axis"] == "z"


def test_describe_json_keys_are_documented_in_the_readme(so101_json, readme_text):
    """Every key of ``describe --json`` (and of its nested objects) has a row in docs/describe.md."""
    section = readme_text[readme_text.index("# planner describe") :]
    for key, value in so101_json.items():
        assert f"`{key}`" in section, key
        if isinstance(value, dict) and key not in ("joint_axes_at_zero", "joint_limits_deg"):
            for sub in value:  # fixed sub-keys; the two per-joint maps are keyed by joint
                assert f"`{sub}`" in section, f"{key}.{sub}"


def test_describe_human_output(capsys):
    assert main(["describe", "--robot", "so101"]) == 0
    out = capsys.readouterr().out
    assert "topology: shoulder_pan + three parallel flex joints" in out
    assert "0.4408 m" in out
    assert "-0.2249 m .. 0.5270 m" in out
    assert "7.90 mm" in out


def test_describe_own_urdf_in_process(capsys, reference_dir):
    path = reference_dir / "so101" / "so101_new_calib.urdf"
    code = main(["describe", "--urdf", str(path), "--tool-frame", "gripper_frame_link", "--json"])
    assert code == 0
    d = json.loads(capsys.readouterr().out)
    assert d["robot"] == "so101_new_calib"
    assert d["max_horizontal_reach_m"] == pytest.approx(0.4408, abs=5e-4)
    assert d["tool_point_side"] == "fixed jaw"
    assert d["tool_offset_toward_moving_jaw_m"] == pytest.approx(-0.0079, abs=1e-4)
    c = d["conventions"]
    assert (c["tool_frame_chosen"], c["joint_names_from"], c["zero"]) == (
        "given",
        "lerobot",
        "file",
    )


def test_describe_mjcf_twin_needs_its_tool_axis(capsys, reference_dir):
    """The MJCF beside the official URDF has its site 'gripperframe' with the approach along
    x: refused as it is (naming x), and then the URDF's figures, in-plane to rounding."""
    path = str(reference_dir / "so101" / "so101_new_calib.xml")
    assert main(["describe", "--urdf", path, "--tool-frame", "gripperframe", "--json"]) == 2
    out = capsys.readouterr()
    assert out.out == "" and out.err.count("\n") == 1
    assert "its x axis runs along that axis" in out.err
    assert out.err.rstrip().endswith("give --tool-axis=x")
    args = ["describe", "--urdf", path, "--tool-frame", "gripperframe", "--tool-axis", "x"]
    assert main([*args, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["topology_ok"] is True
    assert d["max_out_of_plane_axis"] <= 1e-9
    assert d["conventions"]["tool_axis"] == "x" and d["conventions"]["jaw_axis"] == "-z"
    assert d["tool_point_side"] == "fixed jaw"


# ---------------------------------------------------------------- bad input


def _bad_file(tmp_path, kind: str) -> str:
    if kind == "missing":
        return str(tmp_path / "missing.urdf")
    texts = {
        "malformed": "<robot name='x'><link name='a'>",
        "four joints": URDF_WITH_FIVE_JOINTS.replace(
            'name="roll" type="revolute"', 'name="roll" type="fixed"'
        ),
        "prismatic": URDF_WITH_FIVE_JOINTS.replace(
            'name="lift" type="revolute"', 'name="lift" type="prismatic"'
        ),
        "min above max": URDF_WITH_FIVE_JOINTS.replace(
            'lower="-3" upper="3"', 'lower="3" upper="-3"'
        ),
    }
    return str(write_urdf(tmp_path / "arm.urdf", texts[kind]))


CASES = [
    ("missing", ["--tool-frame", "tool"], "robot file not found"),
    ("malformed", ["--tool-frame", "tool"], "malformed XML"),
    ("good", ["--tool-frame", "flange"], "unknown frame 'flange'.*frames there are: base_link, l1"),
    ("four joints", ["--tool-frame", "tool"], "has 4 revolute joints .* exactly five"),
    ("prismatic", ["--tool-frame", "tool"], "joint 'lift' .* slide joint"),
    ("min above max", ["--tool-frame", "tool"], "joint 'roll' has its lower limit 3 above"),
]


def _run(args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "planner", *args],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


def _assert_one_line_error(out: subprocess.CompletedProcess, pattern: str) -> None:
    assert out.returncode == 2, (out.stdout, out.stderr)
    lines = out.stderr.splitlines()
    assert len(lines) == 1, out.stderr
    assert "Traceback" not in out.stderr
    # argparse reports unknown options from the top-level parser ("planner: error: ...")
    assert re.match(r"planner( describe)?: error: ", lines[0]), lines[0]
    assert re.search(pattern, lines[0]), lines[0]
    assert out.stdout == ""


@pytest.mark.parametrize(("kind", "extra", "pattern"), CASES, ids=[c[0] for c in CASES])
def test_bad_robot_file(tmp_path, kind, extra, pattern):
    path = str(write_urdf(tmp_path / "arm.urdf")) if kind == "good" else _bad_file(tmp_path, kind)
    _assert_one_line_error(_run(["describe", "--urdf", path, *extra]), pattern)


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        (
            ["--robot", "so102"],
            r"unknown robot 'so102' \(did you mean 'so101'\?\); built-in robots are: so101, so100",
        ),
        (["--robot", "so101", "--urdf", "x.urdf"], "either --robot NAME or --urdf PATH, not both"),
        (["--robot", "so101", "--tool-frame", "tool"], "--tool-frame goes with --urdf"),
        (["--robot"], "expected one argument"),
        (["--frobnicate"], "unrecognized arguments: --frobnicate"),
    ],
)
def test_bad_options(args, pattern):
    _assert_one_line_error(_run(["describe", *args]), pattern)


def test_bad_input_in_process_is_one_line(capsys, tmp_path):
    """The same errors through planner.cli.main, without a subprocess."""
    for kind, extra, _ in CASES:
        path = (
            str(write_urdf(tmp_path / "arm.urdf")) if kind == "good" else _bad_file(tmp_path, kind)
        )
        assert main(["describe", "--urdf", path, *extra]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("planner describe: error: "), err


def test_bad_limits_file(tmp_path):
    limits = tmp_path / "limits.toml"
    limits.write_text("[joints]\nelbow_flex = [30, -30]\n")
    out = _run(["describe", "--robot", "so101", "--limits", str(limits)])
    _assert_one_line_error(out, "elbow_flex: min 30 is above max -30")
