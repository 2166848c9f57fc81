"""planner map (arm plane): a cell is planner ik's number at that point, against per-cell
solve_ik and against brute force; known answers; the fixed-pan kernel; bad input.

The truth a map must hold: in exact mode a cell is what ``solve_ik(..., exact_position=True)``
(``planner ik --exact-position``) gives at that point (0.01 deg; the same reachability and
certified bound), in weighted mode what ``solve_ik`` (``planner ik``) gives (cost within
1e-9 relative); and neither is ever worse than an independent brute force
(``tests/brute_force.py``: 120-start L-BFGS-B on the weighted cost, 40-start SLSQP with the
tool point on the cell) beyond 1e-9 in cost.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from brute_force import exact_multistart, poe_arm, weighted_multistart

from planner.analytic import kernels as K
from planner.analytic import planar_arm
from planner.approach import ApproachSet
from planner.cli import main
from planner.errors import InputError
from planner.ik import solve_ik
from planner.maps import MAX_CELLS, map_approach, map_plane, parse_approach, reach_map

KINDS = ["down", "radial", "pitch:30", "pitch:60"]
N_CELLS = 300  # random cells per approach kind and mode against solve_ik
DEG_TOL = 0.01  # [deg] an exact cell against solve_ik's exact-position answer
COST_REL = 1e-9  # a weighted cell's cost against solve_ik's, relative
COST_TOL = 1e-9  # planner cost never above the brute force's by more than this
WEIGHTS = (1000.0, 1.0)
# a grid whose cells fall on no round numbers: 20 radii x 20 heights over the whole reach
GRID = ((0.0031, 0.4401), (-0.0987, 0.3993), 0.0231)


def _cells(robot, m) -> np.ndarray:
    pan_point, u = map_plane(robot)
    RR, ZZ = np.meshgrid(m.radius_m, m.height_m)
    return pan_point + RR[..., None] * u + ZZ[..., None] * np.array([0.0, 0.0, 1.0])


@pytest.fixture(scope="module")
def maps(so101):
    """Every kind of approach in both modes on GRID: kind -> mode -> ReachMap."""
    return {
        kind: {mode: reach_map(so101, kind, mode, *GRID) for mode in ("exact", "weighted")}
        for kind in KINDS
    }


def _sample(m, n: int, seed: int) -> list[tuple[int, int]]:
    rng = np.random.default_rng(seed)
    flat = rng.choice(m.error_deg.size, size=min(n, m.error_deg.size), replace=False)
    return [divmod(int(k), m.error_deg.shape[1]) for k in flat]


@pytest.mark.parametrize("kind", KINDS)
def test_exact_cells_are_solve_ik_exact_position(so101, maps, kind):
    """300 random cells: the exact map's error is solve_ik's exact-position error at that
    point (0.01 deg), with the same reachability, certified bound (0.01 deg) and a
    configuration that puts the tool point on the cell (1e-9 m) with that error."""
    m = maps[kind]["exact"]
    a = map_approach(so101, parse_approach(kind)[1])
    P = _cells(so101, m)
    n_reach = 0
    for i, j in _sample(m, N_CELLS, seed=KINDS.index(kind)):
        r = solve_ik(so101, P[i, j], a, exact_position=True)
        assert bool(m.reachable[i, j]) == r.reachable, (kind, i, j)
        if not r.reachable:
            assert math.isnan(m.error_deg[i, j]) and math.isnan(m.lower_bound_deg[i, j])
            continue
        n_reach += 1
        assert abs(m.error_deg[i, j] - r.approach_error_deg) <= DEG_TOL, (kind, i, j)
        assert abs(m.lower_bound_deg[i, j] - r.lower_bound_deg) <= DEG_TOL, (kind, i, j)
        assert m.lower_bound_deg[i, j] <= m.error_deg[i, j] + 1e-9
        p, ax = (v[0] for v in so101.fk_position_axis(m.q[i, j][None]))
        assert np.linalg.norm(p - P[i, j]) <= 1e-9
        err = math.degrees(math.atan2(np.linalg.norm(np.cross(ax, a)), float(ax @ a)))
        assert err == pytest.approx(m.error_deg[i, j], abs=1e-6)
    assert n_reach > 100  # the sample covers the reach


@pytest.mark.parametrize("kind", KINDS)
def test_weighted_cells_are_solve_ik(so101, maps, kind):
    """300 random cells: the weighted map's cost is solve_ik's at that point (1e-9
    relative), and its errors are those of its own configuration; a weighted cell is
    never worse than the exact one in cost."""
    m, ex = maps[kind]["weighted"], maps[kind]["exact"]
    a = map_approach(so101, parse_approach(kind)[1])
    P = _cells(so101, m)
    for i, j in _sample(m, N_CELLS, seed=10 + KINDS.index(kind)):
        r = solve_ik(so101, P[i, j], a, WEIGHTS)
        assert abs(m.cost[i, j] - r.cost) <= COST_REL * max(r.cost, 1e-12), (kind, i, j)
        p, ax = (v[0] for v in so101.fk_position_axis(m.q[i, j][None]))
        assert 1000 * np.linalg.norm(p - P[i, j]) == pytest.approx(
            m.position_error_mm[i, j], abs=1e-9
        )
        err = math.degrees(math.atan2(np.linalg.norm(np.cross(ax, a)), float(ax @ a)))
        assert err == pytest.approx(m.error_deg[i, j], abs=1e-6)
        if ex.reachable[i, j]:
            exact_cost = 2.0 - 2.0 * math.cos(math.radians(ex.error_deg[i, j]))
            assert m.cost[i, j] <= exact_cost + 1e-12


BRUTE_CHUNKS = 5  # 50 weighted cells, 10 per test (pytest -n 2 shares them out)


@pytest.mark.slow
@pytest.mark.parametrize("chunk", range(BRUTE_CHUNKS))
def test_weighted_cells_never_worse_than_brute_force(so101, maps, chunk):
    """50 random cells over the four approach kinds: the weighted map's cost (recomputed
    with the brute force's own FK) is never above 120-start L-BFGS-B's by more than 1e-9."""
    poe = poe_arm(so101)
    worse = []
    for k in range(chunk * 10, chunk * 10 + 10):
        kind = KINDS[k % len(KINDS)]
        m = maps[kind]["weighted"]
        a = map_approach(so101, parse_approach(kind)[1])
        i, j = _sample(m, 50, seed=100)[k]
        p_star = _cells(so101, m)[i, j]
        p, ax = poe.position_axis(m.q[i, j])
        mine = WEIGHTS[0] * float(np.sum((p - p_star) ** 2)) + float(np.sum((ax - a) ** 2))
        ref, _ = weighted_multistart(poe, p_star, a, WEIGHTS, starts=120, seed=2000 + k)
        if mine > ref + COST_TOL:
            worse.append((kind, float(m.radius_m[j]), float(m.height_m[i]), mine - ref))
    assert not worse, worse


@pytest.mark.slow
def test_exact_cells_against_brute_force(so101, maps):
    """8 random reachable cells (two per approach kind) against 40-start SLSQP with the
    tool point on the cell: the certified lower bound is never above the error SLSQP
    attains (1e-9 rad), and the map's error is never above it by more than 0.01 deg (the
    analysis samples pan to 2e-5 rad: its answer is within that slack of the optimum)."""
    poe = poe_arm(so101)
    bad = []
    for kind in KINDS:
        m = maps[kind]["exact"]
        a = map_approach(so101, parse_approach(kind)[1])
        seed = 200 + KINDS.index(kind)
        cells = [c for c in _sample(m, 400, seed=seed) if m.reachable[c]][:2]
        for i, j in cells:
            _, _, axis = exact_multistart(
                poe,
                _cells(so101, m)[i, j],
                lambda x, a=a: (float((x - a) @ (x - a)), 2 * (x - a)),
                starts=40,
            )
            if axis is None:
                continue
            ref = math.degrees(math.atan2(np.linalg.norm(np.cross(axis, a)), float(axis @ a)))
            if (
                m.lower_bound_deg[i, j] > ref + math.degrees(1e-9)
                or m.error_deg[i, j] > ref + DEG_TOL
            ):
                bad.append((kind, i, j, m.lower_bound_deg[i, j], m.error_deg[i, j], ref))
    assert not bad, bad


def test_the_cell_the_old_map_missed(so101):
    """Radial, weighted, at radius 0.20 m and height 0.06 m: the arm does 8.77 deg and
    1.08 mm (cost 0.0246; the old map, with its own seeding, said 20.67 deg / 3.43 mm)."""
    m = reach_map(so101, "radial", "weighted", (0.19, 0.21), (0.05, 0.07), 0.01)
    assert m.at(0.20, 0.06) == pytest.approx(8.77, abs=0.01)
    i, j = int(np.argmin(np.abs(m.height_m - 0.06))), int(np.argmin(np.abs(m.radius_m - 0.20)))
    assert m.position_error_mm[i, j] == pytest.approx(1.08, abs=0.01)
    assert m.cost[i, j] == pytest.approx(0.0246, abs=5e-5)


def test_exact_map_turns_the_pan(so101):
    """Top-down at (0.29, -0.02) m: with the pan free the arm does 0.76 deg with the tool
    point exactly there (at pan 0 the roll must take up the tool offset: 6.30 deg)."""
    m = reach_map(so101, "down", "exact", (0.28, 0.30), (-0.03, -0.01), 0.01)
    assert m.at(0.29, -0.02) == pytest.approx(0.76, abs=0.01)
    i, j = 1, 1
    assert abs(m.q[i, j, 0]) > 1e-3  # the pan is not 0


def test_fixed_pan_kernel_against_dense_scan(so101):
    """The best approach on one (pan, roll) circle (closed-form arc ends, pan 0, both roll
    roots) against a dense scan of beta on random points of the arm plane."""
    arm = planar_arm(so101)
    pan_point, u = map_plane(so101)
    rng = np.random.default_rng(3)
    n = 12
    P = pan_point + rng.uniform(0.0, 0.45, (n, 1)) * u + rng.uniform(-0.1, 0.4, (n, 1)) * [0, 0, 1]
    P = np.ascontiguousarray(P)
    betas = np.linspace(-math.pi, math.pi, 3601)  # 0.1 deg
    for pitch in (0.0, 90.0):
        a = map_approach(so101, pitch)
        s = ApproachSet.single(a)
        for i in range(n):
            feasible = []
            exact = math.inf
            for root in (0, 1):
                q4, ok = K._roll_root(arm.packed, 0.0, *P[i], root)
                if not ok:
                    continue
                d, _ = K.best_on_circle(arm.packed, *P[i], 0.0, q4, *a, 0.0, 0.0, np.zeros(1))
                exact = min(exact, d)
                cfg = np.empty((2, 5))
                for beta in betas:
                    mm = K.configurations(arm.packed, *P[i], 0.0, q4, beta, cfg)
                    feasible.extend(cfg[e].copy() for e in (0, 1) if mm[e] >= 0)
            if not feasible:
                assert math.isinf(exact)
                continue
            best = float(np.min(s.distance(so101.fk(np.array(feasible))[:, :3, 2])))
            # the scan samples the feasible set: never better than the exact arcs, and
            # within its step of them
            assert exact <= best + 1e-9
            assert best - exact < math.radians(0.11)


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


def test_library_errors_name_no_flags(so101):
    """The library words its errors with its own parameters; the CLI names the flags."""
    for kwargs in (
        {"approach": "sideways"},
        {"step": 0.0},
        {"radius": (0.3, 0.1)},
        {"radius": (0.0, 10.0), "step": 0.0001},
        {"radius": (0.0, 0.45), "step": 10.0},
    ):
        with pytest.raises(InputError) as exc:
            reach_map(so101, **kwargs)
        assert "--" not in str(exc.value)


@pytest.mark.parametrize(
    "argv,word",
    [
        (["map", "--approach", "sideways"], "--approach"),
        (["map", "--step", "0"], "--step"),
        (["map", "--step", "-0.01"], "--step"),
        (["map", "--radius", "0.3", "0.1"], "--radius"),
        (["map", "--radius", "-0.1", "0.1"], "--radius"),
        (["map", "--height", "nan", "0.1"], "--height"),
        (["map", "--height", "0.1"], "--height"),
        (["map", "--radius", "0", "4", "--step", "0.0001"], "cells"),
        # steps so fine that the range over the step overflows (was a traceback)
        (["map", "--step", "1e-310"], "1 um"),
        (
            ["map", "--desk", "--height", "0.05", "--axis", "0", "1", "0", "--step", "5e-324"],
            "1 um",
        ),
        (
            ["map", "--desk", "--height", "0.05", "--axis", "0", "1", "0"]
            + ["--x", "0", "0.3", "--y", "0", "0.3", "--step", "1e-309"],
            "1 um",
        ),
        # a step wider than the range: one cell (the range cut to its first value)
        (["map", "--step", "10"], "wider than --radius"),
        (["map", "--desk", "--height", "0.05", "--axis", "0", "0", "-1", "--step", "5"], "reach"),
        # millimetres for metres: the grid would lie beyond any reach
        (["map", "--desk", "--height", "50", "--axis", "0", "0", "-1"], "millimetres"),
        (
            ["map", "--desk", "--height", "0.05", "--axis", "0", "0", "-1", "--x", "100", "200"],
            "millimetres",
        ),
        (["map", "--radius", "0", "450"], "millimetres"),
        (["map", "--axis", "0", "1", "0"], "--desk"),
        (["map", "--tolerance", "3"], "--desk"),
    ],
)
def test_map_bad_input_exits_2(capsys, argv, word):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0] and word in err[0], err


def test_map_bad_mode_is_an_argparse_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["map", "--mode", "fast"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0]


def test_grid_size_bound(so101):
    """A grid over MAX_CELLS cells is a one-line error before any solving."""
    side = math.isqrt(MAX_CELLS) + 2
    with pytest.raises(InputError, match="at most"):
        reach_map(
            so101, "down", "exact", (0.0, 0.001 * (side - 1)), (0.0, 0.001 * (side - 1)), 0.001
        )


def test_map_json_npz_and_force(tmp_path, capsys):
    argv = ["map", "--approach", "down", "--radius", "0.1", "0.3", "--height", "0", "0.1"]
    argv += ["--step", "0.05"]
    assert main(argv + ["--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert {
        "robot",
        "approach",
        "mode",
        "radius_m",
        "height_m",
        "approach_error_deg",
        "position_error_mm",
        "lower_bound_deg",
    } <= set(d)
    assert len(d["approach_error_deg"]) == len(d["height_m"]) == 3
    assert len(d["approach_error_deg"][0]) == len(d["radius_m"]) == 5
    for row_e, row_b in zip(d["approach_error_deg"], d["lower_bound_deg"], strict=True):
        for e, b in zip(row_e, row_b, strict=True):
            assert (e is None) == (b is None)
            assert e is None or b <= e + 1e-9
    out = tmp_path / "m.npz"
    assert main(argv + ["--npz", str(out)]) == 0
    with np.load(out) as z:
        assert z["approach_error_deg"].shape == (3, 5)
        assert z["lower_bound_deg"].shape == (3, 5)
        assert z["q_rad"].shape == (3, 5, 5)
    capsys.readouterr()
    assert main(argv + ["--npz", str(out)]) == 2  # exists: needs --force
    assert "--force" in capsys.readouterr().err
    assert main(argv + ["--npz", str(out), "--force"]) == 0
    png = tmp_path / "m.png"
    assert main(argv + ["--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(argv + ["--plot", str(tmp_path / "nope" / "m.png")]) == 2
