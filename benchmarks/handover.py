"""The hand-over optimiser against a dense grid over the helper's joints, and the two-arm
trajectory, in one run.

For each shipped hand-over file (``problems/handover_*.toml`` with a hold):

1. ``plan_handover`` (the analytic scan, IPOPT from the best starts, the checks on both
   arms' models), the NLP built once before the timed runs: the median CPU time (this
   process) and wall time (which on a shared machine also counts waiting for a core) of
   ``--repeats`` solves, as ``solve`` (scan + NLP + verification) and ``total`` (with
   the figures at the helper's start; no Monte Carlo run); once more with three
   converged starts asked for (``*_3_converged``: what the default of one gives up);
2. for the one-target files, the dense grid (:func:`planner.handover.dense_search`):
   ``n`` samples per helper joint (ends included), each hold scored with the working
   arm's exact IK and the NLP's own objective, targets within their tolerance (looser
   than the NLP's exact targets). Over the whole joint box (both grasp variants) the grid
   grows (n = 3, 4, ... ``--max-n``) until its best objective reaches the NLP's; when
   none does, the ratio against the largest one run is a measured lower bound on the
   speed-up (``grid_reached`` false: a grid of this family that reaches the objective
   has more samples per joint, so more holds, than every grid run). Then the same grid on the box ``--box-deg`` either side of
   the NLP's own hold (told where to look: the grid's best case), n = 4, 6, 8 ... (even,
   so that the NLP's hold is not a grid point) until its best objective comes within
   ``--reach-tol`` of the NLP's (``local_*``). From the spacing of that grid, the grid
   over the whole joint box with the same spacing: its size and its CPU time at the
   measured cost per hold (``box_grid_*``, an extrapolation);
3. ``plan_handover_motion`` (both arms planned with mink and replayed, the whole timeline
   again in the two-arm model): median wall and CPU time of ``--repeats`` runs.

Targets: one solve < 300 ms for a one-target file, >= 50x faster than the grid that
reaches the same objective, the two-arm trajectory < 500 ms.

    python benchmarks/handover.py [--repeats 5] [--max-n 7]

Prints a table, then one JSON line with every figure. Absolute times on shared machines
are noise; the ratios are the result.

Measured (``--repeats 3``, two shared cores, load average 3.5 to 5.5; CPU times, wall in
brackets): a plan of the USB file 122 ms (solve 339 ms wall), of the mug file 137 ms
(135 ms), of the two-target peg file 372 ms (667 ms); three converged starts instead of
one: 203, 658 and 706 ms, the same objectives to 1e-6. No whole-box grid up to 7 per
joint (33,614 holds, 19 to 22 s) finds a hold, so the speed-up is at least 152 (USB) and
157 (mug); the local grid told where to look is 19 and 25 times slower. The two-arm
trajectory: 147 to 188 ms (229 to 567 ms).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from planner.handover import dense_search, handover_setup, plan_handover  # noqa: E402
from planner.handover.motion import plan_handover_motion  # noqa: E402
from planner.problem import load_problem  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _timed(fn, repeats: int):
    walls, cpus, out = [], [], None
    for _ in range(repeats):
        w, c = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(1000 * (time.perf_counter() - w))
        cpus.append(1000 * (time.process_time() - c))
    return out, statistics.median(walls), statistics.median(cpus)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--max-n", type=int, default=7)
    ap.add_argument("--box-deg", type=float, default=4.0)
    ap.add_argument("--local-max-n", type=int, default=9)
    ap.add_argument("--reach-tol", type=float, default=0.005)
    args = ap.parse_args()
    rows = []
    for path in sorted((ROOT / "problems").glob("handover_*.toml")):
        setup = handover_setup(load_problem(path))
        first = plan_handover(setup, samples=0)  # builds the NLP
        if not first.feasible:
            continue
        solve_parts = []

        def run(setup=setup, solve_parts=solve_parts):
            p = plan_handover(setup, samples=0)
            solve_parts.append(p.solver)
            return p

        plan, wall, cpu = _timed(run, args.repeats)
        # what the default of one converged start gives up: three converged (at most nine
        # tries), the rule before
        c3 = time.process_time()
        more = plan_handover(setup, samples=0, starts=3)
        more_cpu = 1000 * (time.process_time() - c3)
        row = {
            "file": path.name,
            "targets": len(setup.part_targets),
            "objective": plan.objective,
            "residual_after_deg": plan.worst("after")["approach_error_deg"],
            "residual_after_mm": plan.worst("after")["position_error_mm"],
            "residual_before_deg": plan.worst("before")["approach_error_deg"],
            "solve_wall_ms": statistics.median(s.solve_ms for s in solve_parts),
            "total_wall_ms": wall,
            "total_cpu_ms": cpu,
            "build_ms": first.solver.build_ms,
            "starts": plan.solver.starts,
            "objective_3_converged": more.objective,
            "total_cpu_ms_3_converged": more_cpu,
            "starts_3_converged": more.solver.starts,
        }
        if len(setup.part_targets) == 1:
            grids = []
            for n in range(3, args.max_n + 1):
                c = time.process_time()
                g = dense_search(setup, n)
                grids.append((n, g, 1000 * g.time_s, 1000 * (time.process_time() - c)))
                if g.objective >= plan.objective - 1e-9:
                    break
            n, g, gw, gc = grids[-1]
            row.update(
                grid_n=n,
                grid_points=g.points,
                grid_objective=g.objective,
                grid_reached=bool(g.objective >= plan.objective - 1e-9),
                grid_wall_ms=gw,
                grid_cpu_ms=gc,
                ratio_wall=gw / row["solve_wall_ms"],
                ratio_cpu=gc / cpu,
                grids=[
                    {"n": nn, "objective": gg.objective, "wall_ms": w_, "qualified": gg.qualified}
                    for nn, gg, w_, _ in grids
                ],
            )
        if len(setup.part_targets) == 1:
            grasp = setup.grasps[1] if plan.jaw_reversed else setup.grasps[0]
            local = []
            for n in range(4, args.local_max_n + 1, 2):  # even: the NLP's hold is no grid point
                c = time.process_time()
                g = dense_search(
                    setup, n, around=plan.q_helper, half_width_deg=args.box_deg, grasps=[grasp]
                )
                local.append((n, g, 1000 * g.time_s, 1000 * (time.process_time() - c)))
                if g.objective >= plan.objective - args.reach_tol:
                    break
            n, g, gw, gc = local[-1]
            row.update(
                local_n=n,
                local_points=g.points,
                local_objective=g.objective,
                local_reached=bool(g.objective >= plan.objective - args.reach_tol),
                local_wall_ms=gw,
                local_cpu_ms=gc,
                local_ratio_wall=gw / row["solve_wall_ms"],
                local_ratio_cpu=gc / cpu,
                box_grid_n=[
                    int(np.ceil((hi - lo) / (2 * np.radians(args.box_deg) / (n - 1)))) + 1
                    for lo, hi in zip(setup.helper.lower, setup.helper.upper, strict=True)
                ],
                local_grids=[
                    {"n": nn, "objective": gg.objective, "wall_ms": w_, "qualified": gg.qualified}
                    for nn, gg, w_, _ in local
                ],
            )
        if "box_grid_n" in row:
            holds = 2 * float(np.prod(row["box_grid_n"]))
            per_hold = row["local_cpu_ms"] / row["local_points"]
            row.update(
                box_grid_holds=holds,
                box_grid_cpu_s=holds * per_hold / 1000.0,
                box_grid_ratio_cpu=holds * per_hold / cpu,
            )
        motion, mw, mc = _timed(lambda s=setup, p=plan: plan_handover_motion(s, p), args.repeats)
        row.update(trajectory_wall_ms=mw, trajectory_cpu_ms=mc, trajectory_passed=motion.passed)
        rows.append(row)

    print(
        f"{'file':36} {'solve':>6} {'cpu':>5} {'grid':>7} {'ratio':>6} {'local':>7} "
        f"{'ratio':>6} {'traj':>5} {'cpu':>4}"
    )
    for r in rows:

        def f(key, fmt, width, r=r):
            return format(r[key], fmt) if key in r else "-".rjust(width)

        print(
            f"{r['file']:36} {r['solve_wall_ms']:6.0f} {r['total_cpu_ms']:5.0f} "
            f"{f('grid_wall_ms', '7.0f', 7)} {f('ratio_cpu', '6.1f', 6)} "
            f"{f('local_wall_ms', '7.0f', 7)} {f('local_ratio_cpu', '6.1f', 6)} "
            f"{r['trajectory_wall_ms']:5.0f} {r['trajectory_cpu_ms']:4.0f}"
        )
    print("(ms; ratios of CPU times; grid: whole joint box, local: about the NLP's hold)")
    print(json.dumps({"benchmark": "handover", "rows": rows}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
