"""Key-frame pictures (matplotlib Agg, no display) and the viewer's headless error."""

from __future__ import annotations

import numpy as np
import pytest

from planner import InputError
from planner.trajectory import (
    GraspTask,
    Obstacle,
    OutputExistsError,
    Scene,
    ViewerUnavailable,
    build_scene,
    plan_trajectory,
    plot_key_frames,
    view,
)


@pytest.fixture(scope="module")
def planned(so101):
    bar = Obstacle.box("bar", (0.04, 0.3, 0.02), (0.33, 0.0, 0.16))
    sm = build_scene(so101, Scene(obstacles=(bar,)))
    return sm, plan_trajectory(sm, GraspTask((0.30, 0.0, 0.15), (1.0, 0.0, 0.0), 0.04))


def test_png_of_key_frames(planned, tmp_path):
    sm, traj = planned
    path = plot_key_frames(sm, traj, tmp_path / "frames.png")
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    assert width > 800 and height > 400
    with pytest.raises(OutputExistsError, match="exists and is kept"):
        plot_key_frames(sm, traj, path)
    plot_key_frames(sm, traj, path, force=True, title="again")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frames.png"]


def test_svg_and_pdf_of_key_frames(planned, tmp_path):
    """As every other plot of the planner (the hand-over's took .svg and .pdf; this one
    only .png)."""
    sm, traj = planned
    assert plot_key_frames(sm, traj, tmp_path / "f.svg").read_bytes().lstrip().startswith(b"<?xml")
    assert plot_key_frames(sm, traj, tmp_path / "f.pdf").read_bytes()[:5] == b"%PDF-"


def test_png_bad_paths(planned, tmp_path):
    sm, traj = planned
    with pytest.raises(InputError, match="does not exist"):
        plot_key_frames(sm, traj, tmp_path / "nope" / "a.png")
    with pytest.raises(InputError, match="unknown file type '.jpg'"):
        plot_key_frames(sm, traj, tmp_path / "a.jpg")


def test_lekiwi_picture(lekiwi, tmp_path):
    robot = lekiwi.with_base_pose(0.2, 0.1, np.pi / 4)
    sm = build_scene(robot, Scene(table=None))
    traj = plan_trajectory(sm, GraspTask((0.30, 0.0, 0.15), (1.0, 0.0, 0.0), 0.03))
    assert plot_key_frames(sm, traj, tmp_path / "kiwi.png").stat().st_size > 10_000


def test_viewer_without_a_display(planned, monkeypatch):
    sm, traj = planned
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    with pytest.raises(ViewerUnavailable, match="needs a display"):
        view(sm, traj)


def test_viewer_on_a_display_that_does_not_open(planned, monkeypatch):
    """A display set but gone (a stale SSH forwarding): one planner line, not MuJoCo's
    "ERROR: could not initialize GLFW" and status 1."""
    sm, traj = planned
    monkeypatch.setenv("DISPLAY", ":987")  # no X server behind it
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    with pytest.raises(ViewerUnavailable, match="cannot open the display ':987'"):
        view(sm, traj)
