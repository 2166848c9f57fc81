"""``planner ik`` and ``planner sweep``: JSON keys, tables, the plot."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from planner.cli import main

LEROBOT_NAMES = ["shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll"]
TARGET = ["0.3388", "0", "0.15"]
SWEEP_KEYS = {
    "offset_deg",
    "position_error_mm",
    "approach_error_deg",
    "lower_bound_deg",
    "q_deg",
    "status",
}
# the keys ``planner ik --help`` documents
IK_KEYS = {
    "q_deg",
    "position_error_mm",
    "approach_error_deg",
    "lower_bound_deg",
    "exact_error_deg",
    "azimuth_error_deg",
    "reachable",
    "distance_to_reach_mm",
    "active_limits",
    "status",
    "solver",
    "tool_point_m",
    "tool_axis",
    "solve_time_ms",
    "explanation",
}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _run(capsys, argv):
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def sweep_rows() -> list[dict]:
    """``planner sweep --robot so101 --target 0.3388 0 0.15 --json`` in a fresh interpreter,
    exactly as a user runs it."""
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "planner",
            "sweep",
            "--robot",
            "so101",
            "--target",
            *TARGET,
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert out.stderr == ""
    return json.loads(out.stdout)["rows"]


def test_sweep_json_rows_and_keys(sweep_rows):
    assert [r["offset_deg"] for r in sweep_rows] == [0, 5, 10, 20, 30, 45, 60, 90]
    for r in sweep_rows:
        assert SWEEP_KEYS <= set(r), set(r)
        assert list(r["q_deg"]) == LEROBOT_NAMES
        assert all(isinstance(v, float) for v in r["q_deg"].values())
        assert r["status"] == "optimal"
        assert r["lower_bound_deg"] is not None
        assert r["approach_error_deg"] <= r["exact_error_deg"] + 1e-9
        assert r["lower_bound_deg"] <= r["exact_error_deg"] + 1e-9


def test_sweep_json_acceptance_figures(sweep_rows):
    """Issue 3's acceptance: 0.00 mm / 0.0 deg at 0, 1.57 mm / 28.2 deg at 30
    (+- 0.02 mm, +- 0.1 deg)."""
    rows = {r["offset_deg"]: r for r in sweep_rows}
    assert rows[0]["position_error_mm"] == pytest.approx(0.0, abs=0.02)
    assert rows[0]["approach_error_deg"] == pytest.approx(0.0, abs=0.1)
    assert rows[30]["position_error_mm"] == pytest.approx(1.57, abs=0.02)
    assert rows[30]["approach_error_deg"] == pytest.approx(28.2, abs=0.1)


def test_sweep_offsets_option(capsys):
    code, out, err = _run(capsys, ["sweep", "--target", *TARGET, "--offsets", "30", "0", "--json"])
    assert code == 0, err
    assert [r["offset_deg"] for r in json.loads(out)["rows"]] == [30, 0]


def test_ik_json_keys(capsys):
    code, out, err = _run(
        capsys,
        [
            "ik",
            "--robot",
            "so101",
            "--target",
            *TARGET,
            "--approach",
            "0.866",
            "0.5",
            "0",
            "--json",
        ],
    )
    assert code == 0, err
    d = json.loads(out)
    assert set(d) == IK_KEYS
    assert list(d["q_deg"]) == LEROBOT_NAMES
    assert d["status"] == "optimal" and d["reachable"] is True
    assert d["distance_to_reach_mm"] == 0.0
    assert len(d["tool_point_m"]) == 3 and len(d["tool_axis"]) == 3
    assert d["position_error_mm"] == pytest.approx(1.57, abs=0.02)
    assert d["approach_error_deg"] == pytest.approx(28.2, abs=0.1)
    assert isinstance(d["explanation"], str) and "azimuth" in d["explanation"]


def test_ik_exact_position_json(capsys):
    code, out, err = _run(
        capsys,
        [
            "ik",
            "--target",
            *TARGET,
            "--approach",
            "0.866",
            "0.5",
            "0",
            "--exact-position",
            "--json",
        ],
    )
    assert code == 0, err
    d = json.loads(out)
    assert d["position_error_mm"] <= 1e-6
    assert d["approach_error_deg"] == pytest.approx(d["exact_error_deg"], abs=1e-6)
    assert d["lower_bound_deg"] <= d["approach_error_deg"] + 1e-9


def test_sweep_plot_writes_a_png(capsys, tmp_path):
    path = tmp_path / "sweep.png"
    code, out, err = _run(
        capsys, ["sweep", "--target", *TARGET, "--offsets", "0", "30", "90", "--plot", str(path)]
    )
    assert code == 0, err
    data = path.read_bytes()
    assert data.startswith(PNG_MAGIC) and len(data) > 2000
    assert str(path) in out
    assert not [p for p in tmp_path.iterdir() if p.name != "sweep.png"]  # no leftovers


def test_sweep_plot_bad_path_exit_2(capsys, tmp_path):
    for bad in (tmp_path / "sweep.jpg", tmp_path / "missing" / "sweep.png"):
        code, out, err = _run(capsys, ["sweep", "--target", *TARGET, "--plot", str(bad)])
        assert code == 2
        assert len(err.strip().splitlines()) == 1
        assert not bad.exists()


def test_sweep_table(capsys):
    code, out, err = _run(capsys, ["sweep", "--target", *TARGET])
    assert code == 0, err
    assert "offset" in out and "approach" in out and "(deg)" in out
    for offset in ("0", "5", "10", "20", "30", "45", "60", "90"):
        assert f"│ {offset:>2} │".replace(" ", "") in out.replace(" ", "")
    assert "28.2" in out
    assert "azimuth" in out  # the explanation follows the table


def test_ik_table(capsys):
    code, out, err = _run(capsys, ["ik", "--target", *TARGET, "--approach", "1", "0", "0"])
    assert code == 0, err
    for label in ("status", "position error", "approach error", "certified lower bound"):
        assert label in out
    for name in LEROBOT_NAMES:
        assert name in out


def test_help_documents_the_json_keys(capsys):
    with pytest.raises(SystemExit) as info:
        main(["ik", "--help"])
    assert info.value.code == 0
    text = capsys.readouterr().out
    for key in IK_KEYS:
        assert key in text, key
    with pytest.raises(SystemExit):
        main(["sweep", "--help"])
    text = capsys.readouterr().out
    for key in SWEEP_KEYS:
        assert key in text, key


@pytest.mark.parametrize("text", ["1_0", "0.1_5", "\u0663", "\uff10.2", "0x10", "1,5"])
def test_numbers_are_plain_ascii_decimals(capsys, text):
    """float() reads 1_0 as 10 and other scripts' digits as digits; on a command line
    those are slips, refused in one line."""
    with pytest.raises(SystemExit) as exc:
        main(["ik", "--robot", "so101", "--target", text, "0", "0.1", "--approach", "0", "0", "-1"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "invalid number value" in err[0] and repr(text) in err[0], err


def test_number_types_read_plain_numbers():
    from planner.cli._common import integer, number

    assert number("-2.5e-3") == pytest.approx(-0.0025, abs=0)
    assert number(".5") == 0.5 and number("+3") == 3.0
    assert number("inf") == float("inf")  # the finite checks name it later
    assert integer("12") == 12
    for bad in ("1.5", "\uff11", "1_000"):
        with pytest.raises(ValueError):
            integer(bad)


def test_episode_list_takes_ascii_digits_only():
    from planner.cli.diagnose import parse_episodes
    from planner.errors import InputError

    assert parse_episodes("0,2-4") == [0, 2, 3, 4]
    with pytest.raises(InputError, match="not an episode index"):
        parse_episodes("\uff10")


def test_weights_with_exact_position_are_noted(capsys):
    argv = ["ik", "--robot", "so101", "--target", "0.2", "0", "0.1", "--approach", "0", "0", "-1"]
    assert main([*argv, "--exact-position", "--weights", "1", "1000"]) == 0
    assert "--weights has no effect with --exact-position" in capsys.readouterr().err
    assert main([*argv, "--exact-position"]) == 0
    assert "--weights" not in capsys.readouterr().err
