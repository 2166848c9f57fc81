"""planner map --desk: a cell is planner ik's number at that point of the desk (the SO-101 in
its base frame, LeKiwi in its mobile base's frame, computed here from MuJoCo's own pose of
the arm base), the grid and outputs, and bad input."""

from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest

from planner.cli import main
from planner.errors import InputError
from planner.ik import solve_ik
from planner.maps import desk_map, desk_range

DEG_TOL = 0.01  # [deg] an exact cell against solve_ik's exact-position answer
COST_REL = 1e-9  # a weighted cell's cost against solve_ik's, relative
N_CELLS = 100  # random cells per map against solve_ik


def _T_mobile_arm(robot) -> np.ndarray:
    """The arm base in the mobile base's frame, from MuJoCo's kinematics of the model."""
    data = mujoco.MjData(robot.model)
    mujoco.mj_kinematics(robot.model, data)

    def pose(body: str) -> np.ndarray:
        b = robot.model.body(body).id
        T = np.eye(4)
        T[:3, :3] = data.xmat[b].reshape(3, 3)
        T[:3, 3] = data.xpos[b]
        return T

    return np.linalg.inv(pose("lekiwi_base")) @ pose(robot.base_frame)


def _check_cells(robot, m, T_map_base, seed: int) -> None:
    """N_CELLS random cells of m against solve_ik at the same point and axis, both taken
    to the robot base frame with T_map_base."""
    T_base_map = np.linalg.inv(T_map_base)
    a = T_base_map[:3, :3] @ m.axis
    rng = np.random.default_rng(seed)
    n = m.error_deg.size
    for k in rng.choice(n, size=min(N_CELLS, n), replace=False):
        i, j = divmod(int(k), len(m.x_m))
        p = T_base_map @ np.array([m.x_m[j], m.y_m[i], m.height_m, 1.0])
        r = solve_ik(robot, p[:3], a, exact_position=m.mode == "exact")
        assert bool(m.reachable[i, j]) == r.reachable
        if m.mode == "exact":
            if r.reachable:
                assert abs(m.error_deg[i, j] - r.approach_error_deg) <= DEG_TOL
                assert abs(m.lower_bound_deg[i, j] - r.lower_bound_deg) <= DEG_TOL
            else:
                assert math.isnan(m.error_deg[i, j])
        else:
            q = m.q[i, j]
            pos, ax = (v[0] for v in robot.fk_position_axis(q[None]))
            cost = 1000.0 * float(np.sum((pos - p[:3]) ** 2)) + float(np.sum((ax - a) ** 2))
            assert abs(cost - r.cost) <= COST_REL * max(r.cost, 1e-12) + 1e-15
            assert m.error_deg[i, j] == pytest.approx(r.approach_error_deg, abs=1e-9)


@pytest.mark.parametrize("mode", ["exact", "weighted"])
def test_so101_desk_cells_are_solve_ik(so101, mode):
    """A socket facing +y on the desk 5 cm up: every sampled cell is solve_ik's answer at
    that point of the base frame, and the map frame is the base frame."""
    m = desk_map(so101, 0.05, [0.0, 1.0, 0.0], (-0.1, 0.45), (-0.4, 0.4), 0.03, mode)
    assert m.frame == "base" and np.array_equal(m.T_map_base, np.eye(4))
    assert m.error_deg.shape == (len(m.y_m), len(m.x_m)) == m.reachable.shape
    assert m.reachable.any() and not m.reachable.all()
    _check_cells(so101, m, np.eye(4), seed=1 if mode == "exact" else 2)


@pytest.mark.parametrize("mode", ["exact", "weighted"])
def test_lekiwi_desk_is_in_its_mobile_base_frame(lekiwi, mode):
    """LeKiwi: the grid and the axis are in the mobile base's frame (MuJoCo's pose of the
    arm base in it); moving the base in the world changes nothing."""
    m = desk_map(lekiwi, 0.10, [1.0, 0.0, -1.0], (-0.2, 0.55), (-0.4, 0.4), 0.04, mode)
    T = _T_mobile_arm(lekiwi)
    assert m.frame == "mobile base"
    assert np.abs(m.T_map_base - T).max() <= 1e-12
    assert m.pan_xy == pytest.approx([0.067, 0.0], abs=1e-6)  # 0.067 m forward of the centre
    _check_cells(lekiwi, m, T, seed=3 if mode == "exact" else 4)
    moved = desk_map(
        lekiwi.with_base_pose(1.0, -2.0, 0.7),
        0.10,
        [1.0, 0.0, -1.0],
        (-0.2, 0.55),
        (-0.4, 0.4),
        0.04,
        mode,
    )
    assert np.abs(moved.T_map_base - T).max() <= 1e-9
    assert np.allclose(moved.error_deg, m.error_deg, atol=1e-6, equal_nan=True)


def test_the_approach_must_be_radial_on_the_desk(so101):
    """A horizontal axis: the cells within 2 deg lie on the ray from the pan axis along it
    (the arm cannot choose the azimuth of its approach)."""
    m = desk_map(so101, 0.05, [0.0, 1.0, 0.0], (-0.3, 0.4), (-0.4, 0.4), 0.02, "exact")
    ok = m.reachable & (m.error_deg <= 2.0)
    assert ok.any()
    Y, X = np.meshgrid(m.y_m, m.x_m, indexing="ij")
    dx, dy = X[ok] - m.pan_xy[0], Y[ok] - m.pan_xy[1]
    bearing = np.degrees(np.arctan2(dx, dy))  # 0 along +y
    assert np.all(np.abs(bearing) <= 10.0) and np.all(dy > 0)


def test_default_range_covers_the_reach(so101):
    """The default grid is a square about the pan axis with every reachable cell inside."""
    (x0, x1), (y0, y1) = desk_range(so101, 0.02)
    pan = desk_map(so101, 0.0, [0, 0, -1], (0.0, 0.02), (0.0, 0.02), 0.02).pan_xy
    for lo, hi, c in ((x0, x1, pan[0]), (y0, y1, pan[1])):
        assert lo < c - 0.44 and hi > c + 0.44  # the SO-101 reaches about 0.44 m
    m = desk_map(so101, 0.05, [0, 0, -1], step=0.04)
    assert not m.reachable[0].any() and not m.reachable[-1].any()
    assert not m.reachable[:, 0].any() and not m.reachable[:, -1].any()


def test_desk_json_npz_plot(tmp_path, capsys):
    argv = ["map", "--desk", "--height", "0.05", "--axis", "0", "1", "0"]
    argv += ["--x", "-0.1", "0.3", "--y", "0", "0.4", "--step", "0.1"]
    assert main(argv + ["--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert {
        "x_m",
        "y_m",
        "approach_error_deg",
        "position_error_mm",
        "lower_bound_deg",
        "frame",
    } <= set(d)
    assert d["x_m"] == pytest.approx([-0.1, 0.0, 0.1, 0.2, 0.3])
    assert len(d["approach_error_deg"]) == len(d["y_m"]) == 5
    assert all(len(row) == 5 for row in d["approach_error_deg"])
    flat = [v for row in d["approach_error_deg"] for v in row]
    reach = [v for row in d["reachable"] for v in row]
    assert any(v is None for v in flat) and any(v is not None for v in flat)
    assert all((v is None) == (not r) for v, r in zip(flat, reach, strict=True))
    out = tmp_path / "d.npz"
    assert main(argv + ["--npz", str(out)]) == 0
    with np.load(out) as z:
        assert z["approach_error_deg"].shape == (5, 5) and z["q_rad"].shape == (5, 5, 5)
    png = tmp_path / "d.png"
    capsys.readouterr()
    assert main(argv + ["--plot", str(png), "--tolerance", "3", "--mode", "weighted"]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "within 3 deg" in capsys.readouterr().out
    assert main(["map", "--robot", "lekiwi", *argv[1:], "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["frame"] == "mobile base"


@pytest.mark.parametrize(
    "extra,word",
    [
        (["--desk", "--height", "0.05"], "--axis"),
        (["--desk", "--axis", "0", "1", "0"], "--height"),
        (["--desk", "--height", "0", "0.1", "--axis", "0", "1", "0"], "--height"),
        (["--desk", "--height", "0.05", "--axis", "0", "0", "0"], "--axis"),
        (["--desk", "--height", "nan", "--axis", "0", "1", "0"], "--height"),
        (["--desk", "--height", "0.05", "--axis", "0", "1", "0", "--x", "0.3", "0.1"], "--x"),
        (["--desk", "--height", "0.05", "--axis", "0", "1", "0", "--y", "0", "inf"], "--y"),
        (["--desk", "--height", "0.05", "--axis", "0", "1", "0", "--step", "0"], "--step"),
        (["--desk", "--height", "0.05", "--axis", "0", "1", "0", "--step", "0.0001"], "cells"),
        (
            ["--desk", "--height", "0.05", "--axis", "0", "1", "0", "--tolerance", "0"],
            "--tolerance",
        ),
        (
            ["--desk", "--height", "0.05", "--axis", "0", "1", "0", "--approach", "down"],
            "--approach",
        ),
        (["--desk", "--height", "0.05", "--axis", "0", "1", "0", "--radius", "0", "1"], "--radius"),
        (["--x", "0", "1"], "--desk"),
    ],
)
def test_desk_bad_input_exits_2(capsys, extra, word):
    assert main(["map", *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0] and word in err[0], err


def test_desk_library_errors(so101):
    for kwargs in (
        {"height": math.nan},
        {"axis": [0, 0, 0]},
        {"x": (0.3, 0.1), "y": (0.0, 0.1)},
        {"step": -1.0},
        {"mode": "fast"},
    ):
        args = {"height": 0.05, "axis": [0, 1, 0], **kwargs}
        with pytest.raises(InputError) as exc:
            desk_map(so101, **args)
        assert "--" not in str(exc.value)


def test_a_lekiwi_desk_below_the_floor_is_refused(lekiwi, so101, capsys):
    """The LeKiwi desk map's frame is on the floor: --height -0.05 had reported 93 of 420
    cells reached, below the floor (a height from the arm's mount, most likely)."""
    argv = ["map", "--robot", "lekiwi", "--desk", "--height", "-0.05", "--axis", "0", "0", "-1"]
    assert main([*argv, "--step", "0.05"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "planner map: error: the height -0.05 m is below the floor: a lekiwi desk map's frame "
        "is on the floor under the base centre (z up); give the height above the floor"
    ], err
    # a fixed arm's frame is its base: below it is a place like any other
    m = desk_map(so101, -0.02, [0, 0, -1], x=(0.2, 0.24), y=(0.0, 0.04), step=0.02)
    assert m.height_m == -0.02
