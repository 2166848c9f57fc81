"""Every command's output: JSON by its published schema, text readable at any width.

- docs/json/ holds exactly the schema files ``python -m planner.cli.schemas`` writes;
- every ``--json`` document of a shipped problem file (and of a small written dataset)
  validates against its pydantic model, which forbids keys it does not name;
- the text output, rendered at 80 and at 120 columns (COLUMNS, as a pipe sees it), has no
  line longer than that, and the figures of the JSON document it shows appear in it
  whole, at the precision it prints them (a number split across two lines would not).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from planner.cli import main
from planner.cli.schemas import COMMANDS, SCHEMA_DIR, schema_files, validate_output

ROOT = Path(__file__).resolve().parents[1]
P = ROOT / "problems"
WIDTHS = (80, 120)


def _run(argv: list[str], columns: int | None = None) -> tuple[int, str]:
    """Run ``planner ARGV`` in this process, stdout captured, COLUMNS set (or unset)."""
    old = os.environ.get("COLUMNS")
    if columns is None:
        os.environ.pop("COLUMNS", None)
    else:
        os.environ["COLUMNS"] = str(columns)
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
            rc = main(argv)
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old
    return rc, out.getvalue()


# ------------------------------------------------------------------ what each text shows


def _f(spec: str) -> Callable[[float], str]:
    return lambda v: format(v, spec)


Shown = Iterator[tuple[object, Callable[[float], str]]]


def _ik(d) -> Shown:
    for k in ("position_error_mm", "approach_error_deg", "exact_error_deg", "lower_bound_deg"):
        yield d[k], _f(".3f")
    for v in d["q_deg"].values():
        yield v, _f(".2f")


def _sweep(d) -> Shown:
    for r in d["rows"]:
        yield r["offset_deg"], _f("g")
        yield r["position_error_mm"], _f(".2f")
        yield r["approach_error_deg"], _f(".1f")
        yield r["lower_bound_deg"], _f(".1f")


def _describe(d) -> Shown:
    for lo, hi in d["joint_limits_deg"].values():
        yield lo, _f(".1f")
        yield hi, _f(".1f")
    yield d["max_horizontal_reach_m"], _f(".4f")
    for v in d["link_lengths_m"].values():
        yield 1000 * v, _f(".2f")


def _map(d) -> Shown:
    axis = d["radius_m"] if "radius_m" in d else d["x_m"]
    yield axis[0], _f(".3f")
    yield axis[-1], _f(".3f")


def _check(d) -> Shown:
    for r in d["results"]:
        yield r["approach_error_deg"], _f(".1f")
        yield r["position_error_mm"], _f(".1f")
        yield r["lower_bound_deg"], _f(".1f")
        if r["fix"] is not None and r["fix"]["residuals"] is not None:
            yield r["fix"]["residuals"]["approach_error_deg"], _f(".2f")
        if r["fix"] is not None and r["fix"]["pose"] is not None:
            yield r["fix"]["pose"]["x_m"], _f(".3f")
            yield r["fix"]["pose"]["yaw_deg"], _f(".1f")


def _placement(fix) -> Shown:
    if fix.get("pose"):
        for k, spec in (("x_m", ".3f"), ("y_m", ".3f"), ("yaw_deg", ".1f")):
            yield fix["pose"][k], _f(spec)
    if fix.get("angle_deg") is not None:
        yield fix["angle_deg"], _f(".2f")
    for t in fix["targets"]:
        yield t["approach_error_deg"], _f(".3f")
        yield t["position_error_mm"], _f(".3f")
    for v in fix["margins"].values():
        if isinstance(v, float):
            yield v, _f(".1f")


def _place(d) -> Shown:
    for fix in d["fixes"]:
        yield from _placement(fix)


def _base(d) -> Shown:
    yield from _placement(d)
    yield d["travel_m"], _f(".3f")


def _trajectory(d) -> Shown:
    v = d["validation"]
    yield d["duration_ms"] / 1000, _f(".2f")
    yield v["approach_max_lateral_deviation_mm"], _f(".4f")
    yield v["approach_near_max_axis_deviation_deg"], _f(".4f")
    yield v["min_clearance_mm"], _f(".2f")
    yield v["final_position_error_mm"], _f(".4f")
    yield v["final_axis_error_deg"], _f(".4f")


def _diagnose(d) -> Shown:
    yield d["exact_error_deg"], _f(".1f")
    yield d["lower_bound_deg"], _f(".1f")
    for e in d["episodes"]:
        yield e["grasp_time_ms"] / 1000, _f(".2f")
        yield e["position_error_mm"], _f(".1f")
        yield e["approach_error_deg"], _f(".1f")


def _handover(d) -> Shown:
    for v in d["helper"]["q_deg"].values():
        yield v, _f(".1f")
    for k in ("x_m", "y_m", "z_m"):
        yield d["part_pose"][k], _f(".3f")
    for t in d["targets"]:
        yield t["residual_after"]["approach_error_deg"], _f(".2f")
        yield t["residual_after"]["position_error_mm"], _f(".2f")
        yield t["arm_clearance_mm"], _f(".1f")
        yield t["joint_margin_deg"], _f(".1f")
        for v in t["q_deg"].values():
            yield v, _f(".1f")


SHOWN = {
    "describe": _describe,
    "ik": _ik,
    "sweep": _sweep,
    "map": _map,
    "check": _check,
    "place": _place,
    "base": _base,
    "trajectory": _trajectory,
    "diagnose": _diagnose,
    "handover": _handover,
}


# ------------------------------------------------------------------ the runs


def _cases(dataset: Path, task: Path) -> dict[str, list[str]]:
    checks = [
        "fix_placement_usb_side_socket.toml",  # the longest name
        "fix_turntable_mug_sideways.toml",
        "usb_socket_side_wall.toml",
        "fold_cloth.toml",
    ]
    return {
        "describe": ["describe", "--robot", "so101"],
        "ik": ["ik", "--target", "0.3388", "0", "0.15", "--approach", "0.866", "0.5", "0"],
        "sweep": ["sweep", "--target", "0.3388", "0", "0.15", "--offsets", "0", "30", "90"],
        "map": ["map", "--step", "0.05"],
        "map-desk": ["map", "--desk", "--height", "0.05", "--axis", "0", "1", "0", "--step", "0.1"],
        "check": ["check", *(str(P / f) for f in checks)],
        "place": ["place", str(P / "fix_placement_usb_side_socket.toml")],
        "place-turntable": ["place", str(P / "fix_turntable_mug_sideways.toml")],
        "base": ["base", str(P / "fix_lekiwi_valve.toml"), "--samples", "200"],
        "trajectory": ["trajectory", str(P / "pick_cube_into_bin.toml")],
        "diagnose": ["diagnose", str(dataset), "--task", str(task)],
        "handover": ["handover", str(P / "handover_usb_side_socket.toml"), "--samples", "20"],
    }


@pytest.fixture(scope="module")
def outputs(tmp_path_factory) -> dict[str, dict]:
    """Per case: the JSON document and the text at each width."""
    pytest.importorskip("pyarrow")
    from readme_data import write_mug_side_demo

    dataset, task = write_mug_side_demo(tmp_path_factory.mktemp("demo"))
    out = {}
    for name, argv in _cases(dataset, task).items():
        rc, text = _run([*argv, "--json"])
        assert rc in (0, 1), (name, rc)
        texts = {}
        for w in WIDTHS:
            rc_text, texts[w] = _run(argv, w)
            assert rc_text == rc, (name, w)
        out[name] = {"json": json.loads(text), "text": texts}
    return out


CASES = sorted(_cases(Path("d"), Path("t")))


def _command(case: str) -> str:
    return case.split("-")[0]


# ------------------------------------------------------------------ schemas


def test_schema_files_are_up_to_date():
    """docs/json/ holds what ``python -m planner.cli.schemas`` writes, and nothing else."""
    expected = schema_files()
    on_disk = {p.name: p.read_text() for p in SCHEMA_DIR.glob("*.schema.json")}
    assert set(on_disk) == set(expected), "run: python -m planner.cli.schemas"
    stale = [n for n, text in expected.items() if on_disk[n] != text]
    assert not stale, f"out of date: {stale}; run: python -m planner.cli.schemas"
    assert (SCHEMA_DIR / "README.md").exists()


def test_every_json_command_has_a_schema():
    assert set(COMMANDS) == {_command(c) for c in CASES}


@pytest.mark.parametrize("case", CASES)
def test_json_output_matches_its_schema(outputs, case):
    doc = outputs[case]["json"]
    assert isinstance(doc, dict), "one object at the top level"
    validate_output(_command(case), doc)


def test_schemas_refuse_the_old_spellings():
    """An unknown key, a feature name as a joint key or a list at the top level fails."""
    from pydantic import ValidationError

    q = dict.fromkeys(("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex"), 0.0)
    row = {
        "offset_deg": 0.0,
        "position_error_mm": 0.0,
        "approach_error_deg": 0.0,
        "lower_bound_deg": None,
        "exact_error_deg": None,
        "q_deg": {**q, "wrist_roll": 0.0},
        "status": "optimal",
    }
    doc = {"robot": "so101", "target_m": [0.3, 0, 0.1], "weights": [1000, 1], "rows": [row]}
    validate_output("sweep", doc)
    for bad in (
        [row],
        {**doc, "timing_s": 1.0},
        {**doc, "rows": [{**row, "q_deg": {**q, "wrist_roll.pos": 0.0}}]},
        {**doc, "rows": [{**row, "certified_bound_deg": 1.0}]},
    ):
        with pytest.raises(ValidationError):
            validate_output("sweep", bad)


def _keys(doc, path="") -> Iterator[str]:
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield f"{path}.{k}"
            yield from _keys(v, f"{path}.{k}")
    elif isinstance(doc, list):
        for v in doc:
            yield from _keys(v, path)


@pytest.mark.parametrize("case", CASES)
def test_json_keys_follow_the_convention(outputs, case):
    """No hyphen or feature name in a key, times in ms, one name for the bound."""
    keys = set(_keys(outputs[case]["json"]))
    last = {k.rsplit(".", 1)[-1] for k in keys}
    assert not [k for k in keys if "-" in k.rsplit(".", 1)[-1]]
    assert not [k for k in last if k.endswith(".pos")]
    assert not {"certified_bound_deg", "timing_s", "best_q_deg", "error_deg"} & last
    # times: *_ms; *_s only as a rate (rad_s, m_s, deg_s)
    rates = ("rad_s", "m_s", "deg_s")
    assert not [k for k in last if k.endswith("_s") and not k.endswith(rates)], last


# ------------------------------------------------------------------ text at 80 and 120


@pytest.mark.parametrize("width", WIDTHS)
@pytest.mark.parametrize("case", CASES)
def test_text_fits_the_width(outputs, case, width):
    text = outputs[case]["text"][width]
    assert text.strip()
    long = [line for line in text.splitlines() if len(line) > width]
    assert not long, f"{case} at {width} columns:\n" + "\n".join(long)


def _whole(token: str, text: str) -> bool:
    """``token`` appears in ``text`` as a whole number: no digit, point or sign glued on."""
    pattern = r"(?<![\w+-])(?<!\d\.)" + re.escape(token) + r"(?![\w]|\.\d)"
    return re.search(pattern, text) is not None


@pytest.mark.parametrize("width", WIDTHS)
@pytest.mark.parametrize("case", CASES)
def test_the_json_figures_appear_whole_in_the_text(outputs, case, width):
    doc, text = outputs[case]["json"], outputs[case]["text"][width]
    shown = [
        fmt(float(v))
        for v, fmt in SHOWN[_command(case)](doc)
        if isinstance(v, (int, float)) and math.isfinite(v)
    ]
    assert shown, case
    missing = [s for s in shown if not _whole(s, text)]
    assert not missing, f"{case} at {width} columns: {missing} not whole in\n{text}"


def test_piped_output_defaults_to_80_columns():
    """Without COLUMNS and without a terminal, the text is 80 columns wide."""
    from planner.cli._common import DEFAULT_WIDTH, output_width

    old = os.environ.pop("COLUMNS", None)
    try:
        assert output_width(io.StringIO()) == DEFAULT_WIDTH == 80
        os.environ["COLUMNS"] = "132"
        assert output_width(io.StringIO()) == 132
        os.environ["COLUMNS"] = "abc"  # not a width: the default
        assert output_width(io.StringIO()) == 80
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old


def test_check_switches_from_blocks_to_a_table(outputs):
    """80 columns: one block per target; 120: the full table, its figures in columns."""
    narrow, wide = outputs["check"]["text"][80], outputs["check"]["text"][120]
    assert "lower bound" in narrow and "reason" not in narrow
    assert "reason" in wide and "verdict" in wide


@pytest.mark.parametrize("width", WIDTHS)
def test_help_prose_fits_the_width(width):
    """Every --help at COLUMNS=80 and 120: prose filled to the width; only indented lines
    (example commands, kept whole to paste, and table rows) may be longer."""
    import argparse

    from planner.cli import build_parser

    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(width)
    try:
        parser = build_parser()
        action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        helps = {"planner": parser.format_help()}
        helps.update({name: p.format_help() for name, p in action.choices.items()})
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old
    for name, text in helps.items():
        long = [line for line in text.splitlines() if len(line) > width and line[:1] != " "]
        assert not long, f"{name} --help at {width} columns:\n" + "\n".join(long)
