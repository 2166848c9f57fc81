"""rerun recordings of plans and diagnoses, read back with rerun's own reader."""

from __future__ import annotations

import json
import os
import re
import warnings

import numpy as np
import pytest

if os.environ.get("CI"):  # the test extra installs rerun-sdk: CI must not skip these
    import rerun  # noqa: F401
else:
    pytest.importorskip("rerun", reason="rerun-sdk (the rerun extra) is not installed")
pytest.importorskip("pyarrow")

from lerobot_data import pan_axis_point, radial_axis, target_episodes, write_dataset  # noqa: E402

from planner.cli import main  # noqa: E402


def rrd_contents(path) -> tuple[dict[str, set[str]], dict[str, int]]:
    """({entity path: archetype names}, {entity path: rows on the frame timeline}) of an
    .rrd file, read with rerun's own reader (rerun.chunk from 0.3x on, rerun.dataframe
    before)."""
    entities: dict[str, set[str]] = {}
    rows: dict[str, int] = {}
    try:
        from rerun.chunk import RrdReader
    except ImportError:
        import rerun.dataframe as df

        recording = df.load_recording(str(path))
        columns = recording.schema().component_columns()
        for c in columns:
            entities.setdefault(c.entity_path, set()).add(str(c.archetype).split(".")[-1])
        with warnings.catch_warnings():  # static entities have no rows on a timeline
            warnings.simplefilter("ignore")
            for entity in entities:
                table = recording.view(index="frame", contents=entity).select().read_all()
                rows[entity] = table.num_rows
        return entities, rows
    store = RrdReader(str(path)).stream().collect()
    for c in store.schema().component_columns():
        entities.setdefault(c.entity_path, set()).add(str(c.archetype).split(".")[-1])
    for line in store.summary().splitlines():
        m = re.match(r"\s*(\S+)\s+rows=(\d+)\s+static=(\w+)", line)
        if m and m.group(3) == "False":
            rows[m.group(1)] = rows.get(m.group(1), 0) + int(m.group(2))
    return entities, rows


def test_plan_recording(tmp_path, capsys):
    rrd = tmp_path / "plan.rrd"
    assert (
        main(["trajectory", "problems/pick_cube_into_bin.toml", "--rrd", str(rrd), "--json"]) == 0
    )
    doc = json.loads(capsys.readouterr().out)
    assert doc["rrd"] == str(rrd)
    entities, rows = rrd_contents(rrd)
    expected = {
        "/base/arm/links": "LineStrips3D",
        "/base/arm/joints": "Points3D",
        "/base/tool_path": "LineStrips3D",
        "/base/target": "Points3D",
        "/base/grasp/required_axis": "Arrows3D",
        "/base/grasp/achieved_axis": "Arrows3D",
        "/base/scene/table": "Boxes3D",
        "/base/scene/bin": "Boxes3D",
        "/plot/approach_error_deg": "Scalars",
        "/plot/gripper": "Scalars",
    }
    for entity, archetype in expected.items():
        assert archetype in entities.get(entity, set()), (entity, sorted(entities))
    frames = round(doc["duration_ms"] * 30 / 1000) + 1
    assert rows["/base/arm/links"] == frames and rows["/plot/gripper"] == frames
    # an existing recording is replaced only with --force
    assert main(["trajectory", "problems/pick_cube_into_bin.toml", "--rrd", str(rrd)]) == 2
    assert "exists; pass --force" in capsys.readouterr().err
    assert (
        main(["trajectory", "problems/pick_cube_into_bin.toml", "--rrd", str(tmp_path / "x.png")])
        == 2
    )
    assert "unknown file type '.png'; use one of .rrd" in capsys.readouterr().err


def _task_file(folder, point, axis):
    """folder/t.toml: an so101 task at point (3,) [m] approached along axis, roll free."""
    task = folder / "t.toml"
    vec = ", ".join(repr(float(v)) for v in point)
    ax = ", ".join(repr(float(v)) for v in axis)
    task.write_text(
        f'robot = "so101"\n[[targets]]\nname = "g"\npoint = [{vec}]\n'
        f'approach = {{ kind = "axis_free_roll", axis = [{ax}] }}\ntolerance_deg = 3\ntolerance_mm = 5\n'
    )
    return task


def test_diagnosis_recording(so101, tmp_path, capsys):
    c = pan_axis_point(so101)
    point = np.array([c[0] + 0.30, c[1], 0.15])
    radial = radial_axis(so101, point)
    episodes, _ = target_episodes(
        so101, point, radial, [(radial, None, "fine"), (None, np.array([0, 0.04, 0]), "off-target")]
    )
    root = write_dataset(tmp_path / "ds", so101, episodes)
    task = _task_file(tmp_path, point, radial)
    rrd = tmp_path / "d.rrd"
    assert main(["diagnose", str(root), "--task", str(task), "--rrd", str(rrd)]) == 0
    assert f"wrote {rrd}" in capsys.readouterr().out
    entities, rows = rrd_contents(rrd)
    for e, ep in enumerate(episodes):
        prefix = f"/episodes/{e:06d}"
        assert "LineStrips3D" in entities[f"{prefix}/base/arm/links"]
        assert "Arrows3D" in entities[f"{prefix}/base/grasp/achieved_axis"]
        assert "Arrows3D" in entities[f"{prefix}/base/grasp/required_axis"]
        assert "Scalars" in entities[f"{prefix}/plot/approach_error_deg"]
        assert "TextDocument" in entities[f"{prefix}/verdict"]
        assert rows[f"{prefix}/plot/position_error_mm"] == len(ep.q)
    assert "Arrows3D" in entities["/base/grasp/required_axis"]


def test_diagnosis_recording_times_are_the_timestamps(so101, tmp_path, monkeypatch):
    """The recording's time axis was frame_index / info.json's fps: with an fps that
    disagrees with the recorded timestamps (10 written, 30 Hz recorded) it ran three times
    too slow, while the diagnosis's times (t (s)) are the timestamps."""
    import rerun as rr

    c = pan_axis_point(so101)
    point = np.array([c[0] + 0.30, c[1], 0.15])
    radial = radial_axis(so101, point)
    episodes, _ = target_episodes(so101, point, radial, [(radial, None, "fine")])
    root = write_dataset(tmp_path / "ds", so101, episodes, fps=30)
    info = json.loads((root / "meta" / "info.json").read_text())
    info["fps"] = 10
    (root / "meta" / "info.json").write_text(json.dumps(info))
    task = _task_file(tmp_path, point, radial)
    durations = []
    real = rr.TimeColumn

    def time_column(name, **kw):
        if "duration" in kw:
            durations.append(np.asarray(kw["duration"], dtype=float))
        return real(name, **kw)

    monkeypatch.setattr(rr, "TimeColumn", time_column)
    rrd = tmp_path / "d.rrd"
    assert main(["diagnose", str(root), "--task", str(task), "--rrd", str(rrd)]) == 0
    last = (len(episodes[0].q) - 1) / 30.0
    assert durations and all(d.max() == pytest.approx(last, abs=1e-6) for d in durations)
