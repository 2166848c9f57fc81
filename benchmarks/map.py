"""Reachability maps: the planner's exact and weighted maps against scipy multi-start on the
same cells, in the same run.

1. exact map: a 200 x 200 grid of one approach (``planner.maps.arm_plane.reach_map``, mode exact,
   radius 0..0.398 m, height -0.10..0.298 m at 2 mm), wall time (target under 1 s, after
   the compiled kernels are loaded);
2. weighted map: the 1000 : 1 weighted optimum over every cell of a grid, time per cell,
   against the common practice per cell: scipy L-BFGS-B from 120 uniform random starts on a
   plain per-configuration numpy FK (as in ``benchmarks/sweep.py``) on a sample of cells,
   extrapolated per cell; the planner's cost must be equal or lower on those cells (1e-9),
   and the ratio of times per cell is printed (target >= 1000x).

    python benchmarks/map.py [--approach radial] [--sample 6] [--starts 120]

Prints a table, then one JSON line with the figures. Absolute times on shared machines are
noise; the ratios are the result.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sweep import scipy_multistart  # noqa: E402

from planner import load_robot  # noqa: E402
from planner.maps import map_approach, parse_approach, reach_map  # noqa: E402

WEIGHTS = (1000.0, 1.0)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--approach", default="radial")
    ap.add_argument("--sample", type=int, default=6, help="cells for the scipy baseline")
    ap.add_argument("--starts", type=int, default=120)
    ap.add_argument("--weighted-step", type=float, default=0.01)
    args = ap.parse_args(argv)
    robot = load_robot("so101")

    # warm-up: load (or compile) the kernels outside the timed runs
    reach_map(robot, args.approach, "exact", (0.1, 0.12), (0.0, 0.02), 0.01)
    reach_map(robot, args.approach, "weighted", (0.1, 0.12), (0.0, 0.02), 0.01)

    t0 = time.perf_counter()
    exact = reach_map(robot, args.approach, "exact", (0.0, 0.398), (-0.10, 0.298), 0.002)
    t_exact = time.perf_counter() - t0
    n_exact = exact.error_deg.size

    t0 = time.perf_counter()
    w = reach_map(robot, args.approach, "weighted", (0.0, 0.45), (-0.10, 0.40), args.weighted_step)
    t_weighted = time.perf_counter() - t0
    n_w = w.error_deg.size
    per_cell = t_weighted / n_w

    # the baseline on a sample of reachable cells
    _, pitch = parse_approach(args.approach)
    a_star = map_approach(robot, pitch)
    rng = np.random.default_rng(0)
    reach = np.argwhere(np.isfinite(w.error_deg))
    cells = reach[rng.choice(len(reach), size=min(args.sample, len(reach)), replace=False)]
    from planner.maps.arm_plane import _plane

    pan_point, u = _plane(robot)
    rows, t_base = [], 0.0
    for i, j in cells:
        p = pan_point + w.radius_m[j] * u + np.array([0.0, 0.0, w.height_m[i]])
        t0 = time.perf_counter()
        ref, _, _ = scipy_multistart(robot, p, a_star, args.starts, seed=1, analytic=False)
        t_base += time.perf_counter() - t0
        T = robot.fk(w.q[i, j])
        mine = WEIGHTS[0] * np.sum((T[:3, 3] - p) ** 2) + WEIGHTS[1] * np.sum(
            (T[:3, 2] - a_star) ** 2
        )
        rows.append((float(w.radius_m[j]), float(w.height_m[i]), float(mine), float(ref)))
    base_per_cell = t_base / len(cells)
    worst = max(m - r for _, _, m, r in rows)

    print(
        f"exact map, {exact.error_deg.shape[1]} x {exact.error_deg.shape[0]} cells: {t_exact:.3f} s (target < 1 s)"
    )
    print(f"weighted map, {n_w} cells: {1e3 * per_cell:.3f} ms per cell")
    print(
        f"scipy L-BFGS-B, {args.starts} starts, on {len(cells)} cells: {1e3 * base_per_cell:.1f} ms per cell"
    )
    print(f"ratio per cell: {base_per_cell / per_cell:.0f}x (target >= 1000x)")
    print("cell (r, z) [m]        planner cost      scipy cost")
    for r_, z_, m, rf in rows:
        print(f"  ({r_:.3f}, {z_:.3f})   {m:.12f}   {rf:.12f}")
    print(f"worst planner - scipy cost: {worst:.3e} (must be <= 1e-9)")
    out = {
        "benchmark": "map",
        "approach": args.approach,
        "exact_cells": int(n_exact),
        "exact_time_s": t_exact,
        "weighted_cells": int(n_w),
        "weighted_ms_per_cell": 1e3 * per_cell,
        "scipy_ms_per_cell": 1e3 * base_per_cell,
        "ratio_per_cell": base_per_cell / per_cell,
        "worst_cost_gap": worst,
    }
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
