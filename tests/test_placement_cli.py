"""planner place and planner base: output, JSON, plots, and one-line errors for bad input."""

from __future__ import annotations

import json
import re

import pytest
from placement_helpers import PROBLEMS

from planner.cli import main

SIDE = PROBLEMS / "fix_placement_usb_side_socket.toml"
MUG = PROBLEMS / "fix_turntable_mug_sideways.toml"
WALL = PROBLEMS / "fix_lekiwi_wall_socket.toml"

_REGION = re.compile(r"^region = \[\[0\.15, -0\.25\].*$", re.M)


def _one_line_error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.endswith("\n") and err.count("\n") == 1, err
    return err


def test_place_prints_the_move_and_the_residual(capsys):
    assert main(["place", str(SIDE)]) == 0
    out = capsys.readouterr().out
    assert "move 'hub'" in out and "[optimal]" in out
    # the socket requires a jaw line: the placement makes its axis exact with the roll
    # free, and the exact-IK check with the jaw line reports what is left
    assert "within tolerance" in out and "jaw" in out


def test_place_json_for_fixture_and_turntable(capsys, tmp_path):
    png = tmp_path / "tt.png"
    assert main(["place", str(MUG), "--json", "--plot", str(png)]) == 0
    (res,) = json.loads(capsys.readouterr().out)["fixes"]
    assert res["kind"] == "turntable" and res["status"] == "optimal"
    # the handle requires a jaw line: what is left with it is within the 8 deg tolerance
    after = res["residual_after"]
    assert after["all_within_tolerance"] and after["position_error_mm"] < 1e-6
    assert 0.0 < after["approach_error_deg"] < 3.0 and 0.0 < after["jaw_error_deg"] < 3.0
    assert res["residual_before"]["approach_error_deg"] > 10
    assert any(a <= res["angle_deg"] <= b for a, b in res["feasible_intervals_deg"])
    assert res["solver"]["solver"] == "CLARABEL"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["place", str(SIDE), "--json"]) == 0
    (fx,) = json.loads(capsys.readouterr().out)["fixes"]
    assert fx["kind"] == "fixture" and set(fx["pose"]) == {"x_m", "y_m", "yaw_deg"}
    assert fx["margins"]["reach_mm"] > 0 and fx["solver"]["statuses"]


def test_base_json_has_the_odometry_spread(capsys, tmp_path):
    png = tmp_path / "base.png"
    assert main(["base", str(WALL), "--json", "--samples", "300", "--plot", str(png)]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["kind"] == "base" and res["status"] == "optimal"
    assert res["odometry"]["monte_carlo"]["samples"] == 300
    after = res["residual_after"]  # the socket's jaw line is required: within tolerance
    assert after["all_within_tolerance"] and after["jaw_error_deg"] is not None
    assert after["approach_error_deg"] < 2.0 and after["jaw_error_deg"] < 2.0
    assert png.stat().st_size > 1000


def _edited(tmp_path, source, pattern, replacement, name="bad.toml"):
    text = source.read_text()
    new, n = re.subn(pattern, replacement, text, count=1, flags=re.M)
    assert n == 1
    p = tmp_path / name
    p.write_text(new)
    return p


@pytest.mark.parametrize(
    "region, words",
    [
        ("[[0.15, -0.25], [0.45, 0.25], [0.45, -0.25], [0.15, 0.25]]", "self-intersecting"),
        ("[[0.15, -0.25], [0.45, -0.25]]", "at least 3"),
        ("[[0.0, 0.30], [0.10, 0.30], [0.10, 0.40], [0.0, 0.40]]", "current position"),
        ("[[0.2, 0.0], [0.3, 0.0], [0.4, 0.0]]", "degenerate"),
    ],
    ids=["self_intersecting", "open", "not_containing_current", "zero_size"],
)
def test_bad_regions_give_one_line(capsys, tmp_path, region, words):
    bad = _edited(tmp_path, SIDE, _REGION.pattern, f"region = {region}")
    err = _one_line_error(capsys, ["place", str(bad)])
    assert words in err and "region" in err


def test_negative_odometry_std_gives_one_line(capsys, tmp_path):
    bad = _edited(tmp_path, WALL, r"^x_mm = 10\.0$", "x_mm = -1.0")
    err = _one_line_error(capsys, ["base", str(bad)])
    assert "x_mm" in err and ">= 0" in err


def test_bad_base_region_and_keep_out_polygons_give_one_line(capsys, tmp_path):
    bad = _edited(
        tmp_path,
        WALL,
        r"^region = \[\[0\.00, -1\.50\].*$",
        "region = [[0, 0], [1, 1], [1, 0], [0, 1]]",
    )
    assert "self-intersecting" in _one_line_error(capsys, ["base", str(bad)])
    bad2 = _edited(
        tmp_path,
        WALL,
        r"^    \[\[1\.55, -1\.05\].*$",
        "    [[1.55, -1.05], [1.75, -1.05]],",
        "bad2.toml",
    )
    assert "at least 3" in _one_line_error(capsys, ["base", str(bad2)])


def test_nothing_to_place_or_no_base_gives_one_line(capsys):
    plain = PROBLEMS / "usb_socket_side_wall.toml"
    assert "nothing to place" in _one_line_error(capsys, ["place", str(plain)])
    assert "mobile_base" in _one_line_error(capsys, ["base", str(SIDE)])
    assert "planner base" in _one_line_error(capsys, ["place", str(WALL)])


def test_bad_options_give_one_line(capsys, tmp_path):
    assert ".png" in _one_line_error(
        capsys, ["place", str(SIDE), "--plot", str(tmp_path / "x.jpg")]
    )
    assert "does not exist" in _one_line_error(
        capsys, ["place", str(SIDE), "--plot", str(tmp_path / "no" / "x.png")]
    )
    assert "--samples" in _one_line_error(capsys, ["base", str(WALL), "--samples", "0"])
    assert "no such file" in _one_line_error(capsys, ["place", str(tmp_path / "missing.toml")])


VALVE = PROBLEMS / "fix_lekiwi_valve.toml"


def _valve_odometry(tmp_path, x_mm: str, y_mm: str = "10.0"):
    p = _edited(tmp_path, VALVE, r"^x_mm = 10\.0$", f"x_mm = {x_mm}", "odo.toml")
    return _edited(tmp_path, p, r"^y_mm = 10\.0$", f"y_mm = {y_mm}", "odo.toml")


def test_base_and_check_say_not_robust_when_most_landings_miss(capsys, tmp_path):
    """46.3 % of the landings succeed (below 95 %): not_robust (still feasible: the pose
    is exact) in planner base's JSON and text and in planner check's fix, with the rate."""
    f = str(_valve_odometry(tmp_path, "60.0", "60.0"))
    assert main(["base", f, "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["status"] == "not_robust" and res["feasible"] is True
    assert res["landing"]["success_rate"] == pytest.approx(0.463, abs=0.02)
    assert res["landing"]["reliable"] is False
    assert "most landings miss" in res["reason"] and "95 %" in res["reason"]
    assert "most landings miss" in res["text"]
    assert main(["base", f]) == 0
    out = capsys.readouterr().out
    assert "[not_robust]" in out and "most landings miss" in out
    assert main(["check", f, "--json"]) == 0
    fix = json.loads(capsys.readouterr().out)["results"][0]["fix"]
    assert fix["status"] == "not_robust" and "most landings miss" in fix["text"]
    assert main(["check", f]) == 0
    assert "most landings miss" in " ".join(capsys.readouterr().out.split())


def test_base_prints_no_infinite_figures(capsys, tmp_path):
    """1 m of odometry error in x: nearly every landing leaves the target out of reach, so
    there is no approach error p95; the text says so instead of 'inf deg'."""
    f = str(_valve_odometry(tmp_path, "1000.0"))
    assert main(["base", f]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert not re.search(r"\b(inf|nan)\b", out), out
    assert "[not_robust]" in out and "no approach error p95" in out
    assert main(["base", f, "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["status"] == "not_robust" and res["landing"]["success_rate"] < 0.05
    assert res["landing"]["approach_p95_deg"] is None


def test_fix_yaws_are_wrapped_into_a_half_turn_either_way(capsys, tmp_path):
    """A hub that stands at yaw 370 deg (10 deg) is turned +57.0 deg to 67.0 deg (was
    printed 427.0 deg); a base heading 1e6 deg (-80 deg) is driven to -89.9 deg (was
    999990.064). Yaws to 0.05 deg in the text and 0.01 deg in the JSON."""
    f = str(_edited(tmp_path, SIDE, r"^yaw_deg = 10\.0$", "yaw_deg = 370.0", "hub.toml"))
    assert main(["place", f, "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    res = res["fixes"][0] if "fixes" in res else res
    assert -180.0 < res["pose"]["yaw_deg"] <= 180.0
    assert res["pose"]["yaw_deg"] == pytest.approx(67.0, abs=0.05)
    assert res["current_pose"]["yaw_deg"] == pytest.approx(10.0, abs=1e-9)
    assert res["turn_deg"] == pytest.approx(57.0, abs=0.05)
    assert "yaw 67.0 deg" in res["text"]
    assert main(["place", f]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "67.0 deg (move" in out and "427" not in out and "370" not in out
    b = str(_edited(tmp_path, VALVE, r"^yaw_deg = 0\.0$", "yaw_deg = 1e6", "base.toml"))
    assert main(["base", b, "--json", "--samples", "200"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["pose"]["yaw_deg"] == pytest.approx(-89.94, abs=0.01)
    assert res["current_pose"]["yaw_deg"] == pytest.approx(-80.0, abs=1e-9)
    assert all(-180.0 < w["yaw_deg"] <= 180.0 for w in res["drive"]["waypoints"])
    assert "yaw -89.9 deg" in res["text"] and "99999" not in json.dumps(res["pose"])


_KEEP_OUTS = re.compile(r"(?s)^keep_outs = \[\n.*?^\]$", re.M)


def test_infeasible_placements_name_the_real_reason(capsys, tmp_path):
    """One target, so never 'together with the others': a keep-out over the whole region
    and a footprint of 6 x 10 m (metres for centimetres) are said to cover the region."""
    covered = _edited(
        tmp_path,
        SIDE,
        _KEEP_OUTS.pattern,
        "keep_outs = [[[0.1, -0.3], [0.5, -0.3], [0.5, 0.3], [0.1, 0.3]]]",
        "cover.toml",
    )
    big = _edited(
        tmp_path,
        SIDE,
        r"^footprint = .*$",
        "footprint = [[-3,-5],[3,-5],[3,5],[-3,5]]",
        "big.toml",
    )
    for f, extra in ((covered, ""), (big, "6 x 10 m, is larger than the region")):
        assert main(["place", str(f), "--json"]) == 0
        res = json.loads(capsys.readouterr().out)["fixes"][0]
        assert res["status"] == "infeasible"
        assert "the keep-outs cover the placement region" in res["reason"]
        assert extra in res["reason"]
        assert "together with the others" not in res["reason"]
        assert "outside the placement region" not in res["reason"]


def test_a_turntable_range_that_misses_the_working_angles_says_so(capsys, tmp_path):
    """range_deg [0, 45] while the mug works at 88.7-91.3 deg (to 0.1 deg): the reason
    gives those angles and the range, not 'never radial'."""
    f = _edited(tmp_path, MUG, r"^range_deg = .*$", "range_deg = [0.0, 45.0]", "tt.toml")
    assert main(["place", str(f), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)["fixes"][0]
    assert res["status"] == "infeasible" and "never radial" not in res["reason"]
    m = re.search(
        r"\(([-\d.]+)\.\.([-\d.]+) deg\) lie outside the turntable's range_deg "
        r"\[0, 45\]",
        res["reason"],
    )
    assert m, res["reason"]
    assert float(m.group(1)) == pytest.approx(88.7, abs=0.1)
    assert float(m.group(2)) == pytest.approx(91.3, abs=0.1)


def test_landings_times_targets_are_bounded(capsys, monkeypatch):
    """Each landing re-solves every target: 100,000 landings of 32 targets took 91 s, so
    the product has a bound of its own, said before any work."""
    import planner.cli.base as base_cli

    with pytest.raises(Exception, match="at most 1,000,000 .take --samples 31,250 or fewer"):
        base_cli.check_landing_work(100_000, 32)
    base_cli.check_landing_work(31_250, 32)  # at the bound
    monkeypatch.setattr(base_cli, "MAX_LANDING_SOLVES", 1000)
    assert main(["base", str(PROBLEMS / "fix_lekiwi_valve.toml"), "--samples", "2000"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "--samples 2,000 with 1 target is 2,000 landing solves; at most 1,000" in err
