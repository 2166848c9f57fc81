"""planner map: known answers, agreement with the per-target analysis, bad input."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from planner.analytic import kernels as K
from planner.analytic import planar_arm
from planner.approach import ApproachSet
from planner.cli import main
from planner.errors import InputError
from planner.maps import map_approach, parse_approach, reach_map
from planner.maps.arm_plane import _plane


def test_acceptance_cell_down_and_radial(so101):
    """Weighted mode at radius 0.20 m, height 0.05 m: down 0.0 deg, radial 11.6 +- 0.3."""
    down = reach_map(so101, "down", "weighted", (0.18, 0.22), (0.03, 0.07), 0.01)
    radial = reach_map(so101, "radial", "weighted", (0.18, 0.22), (0.03, 0.07), 0.01)
    assert down.at(0.20, 0.05) == pytest.approx(0.0, abs=0.05)
    assert radial.at(0.20, 0.05) == pytest.approx(11.6, abs=0.3)


def test_exact_cells_match_the_configurations(so101):
    """Every exact cell's configuration puts the tool point on the cell (1e-9 m) at pan 0
    and attains the cell's error; the weighted error is never above the exact one."""
    ex = reach_map(so101, "radial", "exact", (0.05, 0.40), (-0.05, 0.35), 0.025)
    w = reach_map(so101, "radial", "weighted", (0.05, 0.40), (-0.05, 0.35), 0.025)
    pan_point, u = _plane(so101)
    a = map_approach(so101, 0.0)
    n = 0
    for i, z in enumerate(ex.height_m):
        for j, r in enumerate(ex.radius_m):
            if not np.isfinite(ex.error_deg[i, j]):
                continue
            n += 1
            q = ex.q[i, j]
            T = so101.fk(q)
            p = pan_point + r * u + np.array([0.0, 0.0, z])
            assert np.max(np.abs(T[:3, 3] - p)) < 1e-9
            assert q[0] == pytest.approx(0.0, abs=1e-12)
            err = math.degrees(math.acos(min(1.0, float(T[:3, 2] @ a))))
            assert err == pytest.approx(ex.error_deg[i, j], abs=1e-6)
            assert w.error_deg[i, j] <= ex.error_deg[i, j] + 1e-6
    assert n > 50


def test_exact_kernel_against_dense_scan(so101):
    """The closed-form arc ends against a dense scan of beta on random cells (pan 0)."""
    arm = planar_arm(so101)
    pan_point, u = _plane(so101)
    rng = np.random.default_rng(3)
    n = 12
    P = pan_point + rng.uniform(0.0, 0.45, (n, 1)) * u + rng.uniform(-0.1, 0.4, (n, 1)) * [0, 0, 1]
    P = np.ascontiguousarray(P)
    betas = np.linspace(-math.pi, math.pi, 3601)  # 0.1 deg
    for pitch in (0.0, 90.0):
        a = map_approach(so101, pitch)
        out = K.fixed_pan_many(arm.packed, P, a, 0.0, 0.0, 0.0, 360)
        s = ApproachSet.single(a)
        for i in range(n):
            feasible = []
            for root in (0, 1):
                q4, ok = K._roll_root(arm.packed, 0.0, *P[i], root)
                if not ok:
                    continue
                cfg = np.empty((2, 5))
                for beta in betas:
                    m = K.configurations(arm.packed, *P[i], 0.0, q4, beta, cfg)
                    feasible.extend(cfg[e].copy() for e in (0, 1) if m[e] >= 0)
            if not feasible:
                assert math.isinf(out[i, 0])
                continue
            best = float(np.min(s.distance(so101.fk(np.array(feasible))[:, :3, 2])))
            # the scan samples the feasible set: never better than the exact arcs, and
            # within its step of them
            assert out[i, 0] <= best + 1e-9
            assert best - out[i, 0] < math.radians(0.11)


@pytest.mark.parametrize(
    "text,expected",
    [("down", ("down", 90.0)), ("radial", ("radial", 0.0)), ("pitch:45", ("pitch:45", 45.0))],
)
def test_parse_approach(text, expected):
    assert parse_approach(text) == expected


@pytest.mark.parametrize("text", ["sideways", "pitch:", "pitch:abc", "pitch:120", "pitch:nan"])
def test_parse_approach_rejects(text):
    with pytest.raises(InputError):
        parse_approach(text)


@pytest.mark.parametrize(
    "argv",
    [
        ["map", "--approach", "sideways"],
        ["map", "--step", "0"],
        ["map", "--step", "-0.01"],
        ["map", "--radius", "0.3", "0.1"],
        ["map", "--height", "nan", "0.1"],
        ["map", "--mode", "fast"],
        ["map", "--radius", "0", "10", "--step", "0.001"],
    ],
)
def test_map_bad_input_exits_2(capsys, argv):
    with pytest.raises(SystemExit) if "--mode" in argv else _nullcontext():
        code = main(argv)
        assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0]


class _nullcontext:
    def __enter__(self):
        return self

    def __exit__(self, *a):
        return False


def test_map_json_npz_and_force(tmp_path, capsys):
    argv = [
        "map",
        "--approach",
        "down",
        "--radius",
        "0.1",
        "0.3",
        "--height",
        "0",
        "0.1",
        "--step",
        "0.05",
    ]
    assert main(argv + ["--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert {
        "robot",
        "approach",
        "mode",
        "radius_m",
        "height_m",
        "error_deg",
        "position_error_mm",
    } <= set(d)
    assert len(d["error_deg"]) == len(d["height_m"]) == 3
    assert len(d["error_deg"][0]) == len(d["radius_m"]) == 5
    out = tmp_path / "m.npz"
    assert main(argv + ["--npz", str(out)]) == 0
    with np.load(out) as z:
        assert z["error_deg"].shape == (3, 5)
    capsys.readouterr()
    assert main(argv + ["--npz", str(out)]) == 2  # exists: needs --force
    assert "--force" in capsys.readouterr().err
    assert main(argv + ["--npz", str(out), "--force"]) == 0
    png = tmp_path / "m.png"
    assert main(argv + ["--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(argv + ["--plot", str(tmp_path / "nope" / "m.png")]) == 2
