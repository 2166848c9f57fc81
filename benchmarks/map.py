"""Reachability maps and the batched solver behind them, against looping the single solve,
in the same run, on one core.

Every map cell is solved by ``planner.ik.solve_ik_batch``, the solver behind ``planner
ik``; the alternative is what a user would otherwise do: loop ``planner.ik.solve_ik`` over
the cells (exact mode: ``solve_ik(..., exact_position=True)``). Measured here, the process
pinned to one core:

1. exact map, 200 x 200 cells (``planner.maps.reach_map``, mode exact, pan free; radius
   0..0.398 m, height -0.10..0.298 m at 2 mm): wall time (target < 2 s) and the ratio to
   the loop of exact solves over the same cells, timed on a random sample of them and
   extrapolated (target >= 20x); the sampled cells must agree (0.01 deg, reachability);
2. weighted map, 200 x 200 cells: the same (targets < 10 s and >= 10x), the sampled costs
   identical (1e-9 relative);
3. ``solve_ik_batch`` throughput on random reachable targets (tool points of random
   configurations) with random axes: global weighted solves per second (target >= 5,000),
   and the loop of ``solve_ik`` on the same; and the share of a map cell's time that is
   the exact-position analysis (``planner.approach.best_approaches``) alone;
4. the map against per-cell ``solve_ik`` on the grids where the old map disagreed (2 cm,
   radius 0.05..0.45 m, height -0.10..0.40 m, weighted radial and pitch:45; 4 cm, exact
   radial and down): cells that disagree now, beside the counts measured on the old map
   (pan fixed at 0, private Newton seeding) before it was replaced;
5. the weighted map against scipy L-BFGS-B from 120 uniform random starts (the common
   practice, as in ``benchmarks/sweep.py``) on a few cells: costs and time per cell.

    python benchmarks/map.py [--approach radial] [--sample 300] [--batch 2000] [--scipy 4]

Prints a table, then one JSON line with the figures. Absolute times on shared machines are
noise; the ratios, measured in the same run, are the result.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sweep import scipy_multistart  # noqa: E402

from planner import load_robot  # noqa: E402
from planner.analytic import planar_arm  # noqa: E402
from planner.approach import ApproachSet, best_approaches  # noqa: E402
from planner.ik import solve_ik, solve_ik_batch  # noqa: E402
from planner.maps import map_approach, map_plane, parse_approach, reach_map  # noqa: E402

WEIGHTS = (1000.0, 1.0)
TARGET_EXACT_S, TARGET_EXACT_RATIO = 2.0, 20.0
TARGET_WEIGHTED_S, TARGET_WEIGHTED_RATIO = 10.0, 10.0
TARGET_BATCH_PER_S = 5000.0
DEG_TOL = 0.01  # [deg] a map's exact cell against solve_ik's
COST_REL = 1e-9  # a weighted cell's cost against solve_ik's
GRID = ((0.0, 0.398), (-0.10, 0.298), 0.002)  # 200 x 200

# Measured on the map as it was before it went onto the batched solver (pan fixed at 0 in
# exact mode, its own Newton seeding in weighted mode), with this script's part 4.
BEFORE = {
    "weighted radial": (67, 456),
    "weighted pitch:45": (210, 456),
    "exact radial": (19, 116),
    "exact down": (83, 116),
}


def _pin_to_one_core() -> int | None:
    if not hasattr(os, "sched_setaffinity"):
        return None
    core = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {core})
    return core


def _cells(robot, m) -> np.ndarray:
    """(nz, nr, 3) the map's cells, base frame."""
    pan_point, u = map_plane(robot)
    RR, ZZ = np.meshgrid(m.radius_m, m.height_m)
    return pan_point + RR[..., None] * u + ZZ[..., None] * np.array([0.0, 0.0, 1.0])


def _loop(robot, P, a, exact: bool):
    t0 = time.perf_counter()
    out = [solve_ik(robot, p, a, WEIGHTS, exact_position=exact) for p in P]
    return time.perf_counter() - t0, out


def _disagreements(robot, m, a) -> tuple[int, int]:
    """(cells where the map differs from solve_ik at that point, cells reachable)."""
    P = _cells(robot, m)
    bad = n = 0
    for i in range(P.shape[0]):
        for j in range(P.shape[1]):
            if m.mode == "exact":
                r = solve_ik(robot, P[i, j], a, WEIGHTS, exact_position=True)
                if not r.reachable:
                    bad += bool(m.reachable[i, j])
                    continue
                n += 1
                e = m.error_deg[i, j]
                bad += not (math.isfinite(e) and abs(e - r.approach_error_deg) <= DEG_TOL)
            else:
                r = solve_ik(robot, P[i, j], a, WEIGHTS)
                if not r.reachable:
                    continue
                n += 1
                bad += abs(m.cost[i, j] - r.cost) > COST_REL * max(r.cost, 1e-300)
    return bad, n


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--approach", default="radial")
    ap.add_argument("--sample", type=int, default=300, help="cells the loops are timed on")
    ap.add_argument("--batch", type=int, default=2000, help="targets of the throughput run")
    ap.add_argument("--scipy", type=int, default=4, help="cells for the scipy baseline")
    ap.add_argument("--starts", type=int, default=120)
    args = ap.parse_args(argv)
    core = _pin_to_one_core()
    robot = load_robot("so101")
    _, pitch = parse_approach(args.approach)
    a = map_approach(robot, pitch)
    rng = np.random.default_rng(0)

    # warm-up: load (or compile) the kernels and build the per-robot tables
    for mode in ("exact", "weighted"):
        reach_map(robot, args.approach, mode, (0.1, 0.12), (0.0, 0.02), 0.01)
    # (and a target out of reach in both modes: its nearest-configuration search is a
    # kernel of its own, which loaded inside the timed loop made that loop look 4 times
    # slower)
    pan_point, u = map_plane(robot)
    for p in ([0.2, 0.0, 0.1], pan_point + 2.0 * u):
        solve_ik(robot, p, a)
        solve_ik(robot, p, a, exact_position=True)

    rows = {}
    for mode in ("exact", "weighted"):
        t0 = time.perf_counter()
        m = reach_map(robot, args.approach, mode, *GRID)
        t_map = time.perf_counter() - t0
        P = _cells(robot, m).reshape(-1, 3)
        pick = rng.choice(len(P), size=min(args.sample, len(P)), replace=False)
        t_loop, res = _loop(robot, P[pick], a, mode == "exact")
        flat_e, flat_c = m.error_deg.reshape(-1), m.cost.reshape(-1)
        flat_reach = m.reachable.reshape(-1)
        bad = 0
        for k, r in zip(pick, res, strict=True):
            if mode == "exact":
                if bool(flat_reach[k]) != r.reachable:
                    bad += 1
                elif r.reachable and abs(flat_e[k] - r.approach_error_deg) > DEG_TOL:
                    bad += 1
            else:
                bad += abs(flat_c[k] - r.cost) > COST_REL * max(r.cost, 1e-300)
        per_cell = t_map / m.error_deg.size
        loop_per_cell = t_loop / len(pick)
        rows[mode] = {
            "cells": int(m.error_deg.size),
            "time_s": t_map,
            "per_cell_ms": 1e3 * per_cell,
            "loop_per_cell_ms": 1e3 * loop_per_cell,
            "loop_extrapolated_s": loop_per_cell * m.error_deg.size,
            "ratio": loop_per_cell / per_cell,
            "sample": len(pick),
            "sample_disagreements": int(bad),
            "reachable_cells": int(m.reachable.sum()),
        }

    # where a cell's time goes: the exact-position analysis alone on a sample of the cells
    rz = rng.uniform([GRID[0][0], GRID[1][0]], [GRID[0][1], GRID[1][1]], (2000, 2))
    sample = pan_point + rz[:, :1] * u + rz[:, 1:] * np.array([0.0, 0.0, 1.0])
    t0 = time.perf_counter()
    best_approaches(planar_arm(robot), sample, ApproachSet.single(a))
    analysis_ms = 1e3 * (time.perf_counter() - t0) / len(sample)

    # batch throughput on random reachable targets (tool points of random configurations)
    # and random axes
    n = args.batch
    P = robot.fk_position_axis(robot.random_configurations(n, seed=5))[0]
    A = rng.normal(size=(n, 3))
    A /= np.linalg.norm(A, axis=1)[:, None]
    t0 = time.perf_counter()
    b = solve_ik_batch(robot, P, A, WEIGHTS)
    t_batch = time.perf_counter() - t0
    k = min(args.sample, n)
    t0 = time.perf_counter()
    loop = [solve_ik(robot, P[i], A[i], WEIGHTS) for i in range(k)]
    t_single = (time.perf_counter() - t0) / k
    batch_bad = sum(
        abs(b.cost[i] - r.cost) > COST_REL * max(r.cost, 1e-300) for i, r in enumerate(loop)
    )
    batch_rate = n / t_batch

    # the grids where the old map disagreed with solve_ik
    after = {}
    for mode, kind, step in (
        ("weighted", "radial", 0.02),
        ("weighted", "pitch:45", 0.02),
        ("exact", "radial", 0.04),
        ("exact", "down", 0.04),
    ):
        m = reach_map(robot, kind, mode, (0.05, 0.45), (-0.10, 0.40), step)
        after[f"{mode} {kind}"] = _disagreements(
            robot, m, map_approach(robot, parse_approach(kind)[1])
        )

    # the common practice on a few cells of a weighted map
    w = reach_map(robot, args.approach, "weighted", (0.05, 0.45), (-0.10, 0.40), 0.02)
    reach = np.argwhere(w.reachable)
    cells = reach[rng.choice(len(reach), size=min(args.scipy, len(reach)), replace=False)]
    Pw = _cells(robot, w)
    scipy_rows, t_scipy = [], 0.0
    for i, j in cells:
        t0 = time.perf_counter()
        ref, _, _ = scipy_multistart(robot, Pw[i, j], a, args.starts, seed=1, analytic=False)
        t_scipy += time.perf_counter() - t0
        scipy_rows.append((float(w.radius_m[j]), float(w.height_m[i]), float(w.cost[i, j]), ref))
    scipy_per_cell = t_scipy / max(1, len(cells))
    worst_gap = max((mine - ref for _, _, mine, ref in scipy_rows), default=0.0)

    ex, we = rows["exact"], rows["weighted"]

    def verdict(ok: bool) -> str:
        return "meets" if ok else "MISSES"

    print(f"pinned to core {core}; approach {args.approach}; one core")
    print(
        f"{'':34}{'cells':>7}{'time [s]':>10}{'ms/cell':>9}{'loop ms/cell':>14}{'ratio':>8}"
        f"{'sample bad':>12}"
    )
    for mode, r in rows.items():
        print(
            f"{mode + ' map (solve_ik_batch)':34}{r['cells']:>7}{r['time_s']:>10.2f}"
            f"{r['per_cell_ms']:>9.3f}{r['loop_per_cell_ms']:>14.3f}{r['ratio']:>7.1f}x"
            f"{r['sample_disagreements']:>6} of {r['sample']}"
        )
    print(
        f"exact map: {verdict(ex['time_s'] < TARGET_EXACT_S)} < {TARGET_EXACT_S:g} s, "
        f"{verdict(ex['ratio'] >= TARGET_EXACT_RATIO)} >= {TARGET_EXACT_RATIO:g}x; weighted map: "
        f"{verdict(we['time_s'] < TARGET_WEIGHTED_S)} < {TARGET_WEIGHTED_S:g} s, "
        f"{verdict(we['ratio'] >= TARGET_WEIGHTED_RATIO)} >= {TARGET_WEIGHTED_RATIO:g}x"
    )
    print(
        f"of a cell's time, the exact-position analysis (planner.approach.best_approaches) "
        f"alone: {analysis_ms:.3f} ms ({100 * analysis_ms / ex['per_cell_ms']:.0f} % of an exact "
        f"cell, {100 * analysis_ms / we['per_cell_ms']:.0f} % of a weighted one)"
    )
    print(
        f"solve_ik_batch: {batch_rate:,.0f} global weighted solves/s over {n} random targets "
        f"({1e6 / batch_rate:.0f} us each; solve_ik loop {1e6 * t_single:.0f} us each, "
        f"{t_single * batch_rate:.1f}x); {verdict(batch_rate >= TARGET_BATCH_PER_S)} >= "
        f"{TARGET_BATCH_PER_S:,.0f}/s; costs differing from solve_ik: {batch_bad} of {k}"
    )
    print("map vs per-cell solve_ik (cells that disagree / reachable cells): before -> now")
    for key, (bad, n_cells) in after.items():
        b0, n0 = BEFORE[key]
        print(f"  {key:20} {b0:>4} / {n0}  ->  {bad:>4} / {n_cells}")
    print(
        f"scipy L-BFGS-B, {args.starts} starts: {1e3 * scipy_per_cell:.0f} ms per cell on "
        f"{len(cells)} cells, {scipy_per_cell / (we['per_cell_ms'] / 1e3):.0f}x the weighted "
        f"map's time per cell; worst planner - scipy cost {worst_gap:.2e} (must be <= 1e-9)"
    )
    out = {
        "benchmark": "map",
        "approach": args.approach,
        "exact": ex,
        "weighted": we,
        "analysis_ms_per_cell": analysis_ms,
        "batch_solves_per_s": batch_rate,
        "batch_targets": n,
        "single_solve_us": 1e6 * t_single,
        "batch_cost_disagreements": int(batch_bad),
        "meets_exact_time": bool(ex["time_s"] < TARGET_EXACT_S),
        "meets_exact_ratio": bool(ex["ratio"] >= TARGET_EXACT_RATIO),
        "meets_weighted_time": bool(we["time_s"] < TARGET_WEIGHTED_S),
        "meets_weighted_ratio": bool(we["ratio"] >= TARGET_WEIGHTED_RATIO),
        "meets_batch_rate": bool(batch_rate >= TARGET_BATCH_PER_S),
        "disagreements_before": {k: list(v) for k, v in BEFORE.items()},
        "disagreements_now": {k: [int(x) for x in v] for k, v in after.items()},
        "scipy_ms_per_cell": 1e3 * scipy_per_cell,
        "scipy_worst_cost_gap": worst_gap,
    }
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
