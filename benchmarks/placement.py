"""Placement solvers against a dense grid search over the same decision variables.

For each kind of fix in the shipped problem files, in the same run, one thread:

1. fixture (``problems/fix_placement_usb_side_socket.toml``): ``place_fixture``
   (cvxpy/Clarabel SOCPs: yaw scan, keep-out branch and bound, SCP in the yaw) against a
   grid over the workpiece pose (x, y, yaw) on the region's bounding box, scored with the
   same exact objective (:func:`planner.placement.fixture.fixture_merit`, margin after the
   placement error less the move and turn, every violation at 1000 per metre);
2. turntable (``problems/fix_turntable_mug_sideways.toml``): ``choose_turntable_angle``
   (closed form, then bracketing on the exact IK) against exact feasibility on a grid of
   angles over the turntable's range, with the same rule for the chosen angle (the
   smallest turn, kept 2 deg inside its interval or at the middle of a narrower one);
3. base (``problems/fix_lekiwi_valve.toml``, ``..._wall_socket.toml``): ``place_base``
   against a grid over the base pose (x, y, yaw) on a box round the targets, scored with
   :func:`planner.placement.base.base_merit`.

Per solve: the median time (wall, and this process's CPU time: on a shared machine the
wall time also counts waiting for a core) of repeated solves from a built model (the optimiser alone:
the reach intervals are built once with the model, and cvxpy's compiled problems are
reused once a shape recurs), the first (cold) solve, the model build, and the exact-IK
check; the grid's time, its best objective and the ratio of times. The solver's objective
must be equal to or better than the grid's (to 1e-9; for the turntable to one grid step).

    python benchmarks/placement.py [--repeats 15] [--xy-step-mm 5] [--yaw-step-deg 2]
                                   [--angle-step-deg 0.01]

Prints a table, then one JSON line with every figure. Absolute times on shared machines
are noise; the ratios are the result.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from planner.placement import (  # noqa: E402
    build_base_model,
    build_fixture_model,
    choose_turntable_angle,
    place_base,
    place_fixture,
)
from planner.placement.base import base_merit  # noqa: E402
from planner.placement.fixture import fixture_merit  # noqa: E402
from planner.placement.turntable import MARGIN_DEG, _exact_ok, turntable_angles  # noqa: E402
from planner.placement.verify import check_targets  # noqa: E402
from planner.problem import load_problem, resolve_targets, robot_for  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TARGET_MS = 100.0
_CHUNK = 400_000


_CPU: dict = {}


def _median_time(fn, repeats, key=None):
    """Median wall time of repeated calls; the median CPU time (this process) goes to
    _CPU[key] (on a shared machine the wall time also counts waiting for a core)."""
    times, cpus = [], []
    out = None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    if key is not None:
        _CPU[key] = statistics.median(cpus)
    return statistics.median(times), out


def _grid_best(merit_fn, X, Y, T):
    """Best merit over the grid, evaluated in chunks."""
    pts = np.column_stack([X.ravel(), Y.ravel()])
    th = T.ravel()
    best, arg = -math.inf, None
    feasible = 0
    for s in range(0, len(th), _CHUNK):
        ev = merit_fn(pts[s : s + _CHUNK], th[s : s + _CHUNK])
        m = ev["merit"]
        feasible += int(np.sum(ev["violation"] <= 1e-6))
        j = int(np.argmax(m))
        if m[j] > best:
            best, arg = float(m[j]), (float(pts[s + j, 0]), float(pts[s + j, 1]), float(th[s + j]))
    return best, arg, feasible


def _pose_grid_row(args, path, r, times, mine, grid, checks, extra=None) -> dict:
    """The result row of a solve over a pose (x, y, yaw) against its grid: times are
    (median, median CPU, cold, model build, verify, grid) [s], grid is (best objective,
    its pose, feasible points, points); the solver's objective must be >= the grid's."""
    t_med, t_cpu, t_cold, t_build, t_verify, t_grid = times
    g_best, g_arg, g_feas, g_points = grid
    return {
        "file": str(path.relative_to(ROOT)),
        "status": r.status,
        "median_ms": 1000 * t_med,
        "median_cpu_ms": 1000 * t_cpu,
        "cold_ms": 1000 * t_cold,
        "model_build_ms": 1000 * t_build,
        "verify_ms": 1000 * t_verify,
        "programs_per_solve": r.log.programs,
        "objective": mine,
        "grid_objective": g_best,
        "grid_pose": g_arg,
        "grid_points": int(g_points),
        "grid_feasible_points": g_feas,
        "grid_ms": 1000 * t_grid,
        "ratio_grid_over_solver": t_grid / t_med,
        "equal_or_better": bool(mine >= g_best - 1e-9),
        **(extra or {}),
        "approach_error_deg": max(math.degrees(c.approach_error_rad) for c in checks),
        "position_error_mm": max(1000 * c.position_error_m for c in checks),
        "resolution": f"{args.xy_step_mm:g} mm, {args.yaw_step_deg:g} deg",
    }


def bench_fixture(args):
    path = ROOT / "problems" / "fix_placement_usb_side_socket.toml"
    problem = load_problem(path)
    robot = robot_for(problem)
    t0 = time.perf_counter()
    model = build_fixture_model(problem, robot=robot)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    place_fixture(problem, model=model, verify=False)
    t_cold = time.perf_counter() - t0
    t_med, r = _median_time(
        lambda: place_fixture(problem, model=model, verify=False), args.repeats, "fixture"
    )
    after = resolve_targets(problem, robot, workpiece_poses={model.workpiece: r.pose})
    check_targets(robot, after)  # warm the compiled kernels
    t0 = time.perf_counter()
    checks = check_targets(robot, after)
    t_verify = time.perf_counter() - t0
    kappa = 1.0 if r.status == "optimal" else 0.0
    mine = float(fixture_merit(model, None, np.array([r.pose[:2]]), r.pose[2], kappa)["merit"][0])
    reg = model.region
    step = args.xy_step_mm / 1000.0
    xs = np.arange(reg[:, 0].min(), reg[:, 0].max() + 1e-12, step)
    ys = np.arange(reg[:, 1].min(), reg[:, 1].max() + 1e-12, step)
    yaws = r.current[2] + np.radians(np.arange(-180.0, 180.0, args.yaw_step_deg))
    X, Y, T = np.meshgrid(xs, ys, yaws, indexing="ij")
    t0 = time.perf_counter()
    g_best, g_arg, g_feas = _grid_best(
        lambda o, th: fixture_merit(model, None, o, th, kappa), X, Y, T
    )
    t_grid = time.perf_counter() - t0
    times = (t_med, _CPU["fixture"], t_cold, t_build, t_verify, t_grid)
    return _pose_grid_row(args, path, r, times, mine, (g_best, g_arg, g_feas, X.size), checks)


def _rule(intervals, margin):
    """The angle [rad, from the current one] the solver's rule picks in some intervals."""
    best = None
    for a, b in intervals:
        mm = min(margin, 0.5 * (b - a))
        x = min(max(0.0, a + mm), b - mm)
        if best is None or abs(x) < abs(best):
            best = x
    return best


def bench_turntable(args):
    path = ROOT / "problems" / "fix_turntable_mug_sideways.toml"
    problem = load_problem(path)
    robot = robot_for(problem)
    t0 = time.perf_counter()
    choose_turntable_angle(problem, robot, verify=False)
    t_cold = time.perf_counter() - t0
    t_med, r = _median_time(
        lambda: choose_turntable_angle(problem, robot, verify=False), args.repeats, "turntable"
    )
    choose_turntable_angle(problem, robot, verify=True)  # warm the compiled kernels
    t0 = time.perf_counter()
    r_ver = choose_turntable_angle(problem, robot, verify=True)
    t_verify = time.perf_counter() - t0 - t_med
    model, _ = turntable_angles(problem, robot)
    lo, hi = model["range"]
    step = math.radians(args.angle_step_deg)
    t0 = time.perf_counter()
    grid = np.arange(lo, hi + 1e-12, step)
    ok = np.concatenate([_exact_ok(model, grid[s : s + 20000]) for s in range(0, len(grid), 20000)])
    runs = []
    if ok.any():
        idx = np.nonzero(ok)[0]
        for run in np.split(idx, np.nonzero(np.diff(idx) > 1)[0] + 1):
            runs.append((grid[run[0]], grid[run[-1]]))
    g = _rule(runs, math.radians(MARGIN_DEG)) if runs else None
    t_grid = time.perf_counter() - t0
    mine = abs(r.rotation_deg)
    grid_obj = abs(math.degrees(g)) if g is not None else math.inf
    return {
        "file": str(path.relative_to(ROOT)),
        "status": r.status,
        "median_ms": 1000 * t_med,
        "median_cpu_ms": 1000 * _CPU["turntable"],
        "cold_ms": 1000 * t_cold,
        "verify_ms": 1000 * max(t_verify, 0.0),
        "objective_abs_rotation_deg": mine,
        "grid_objective_abs_rotation_deg": grid_obj,
        "feasible_intervals_deg": r.intervals_deg,
        "grid_intervals_deg": [
            (
                problem.scene.turntable.angle_deg + math.degrees(a),
                problem.scene.turntable.angle_deg + math.degrees(b),
            )
            for a, b in runs
        ],
        "grid_points": int(len(grid)),
        "grid_ms": 1000 * t_grid,
        "ratio_grid_over_solver": t_grid / t_med,
        "equal_or_better": bool(mine <= grid_obj + args.angle_step_deg + 1e-9),
        "approach_error_deg": max(math.degrees(c.approach_error_rad) for c in r_ver.targets),
        "position_error_mm": max(1000 * c.position_error_m for c in r_ver.targets),
        "resolution": f"{args.angle_step_deg:g} deg",
    }


def bench_base(args, name):
    path = ROOT / "problems" / name
    problem = load_problem(path)
    robot = robot_for(problem)
    t0 = time.perf_counter()
    model = build_base_model(problem, robot)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    place_base(problem, model=model, verify=False)
    t_cold = time.perf_counter() - t0
    t_med, r = _median_time(
        lambda: place_base(problem, model=model, verify=False), args.repeats, name
    )
    moved = robot.with_base_pose(*r.pose)
    check_targets(moved, resolve_targets(problem, moved))  # warm the compiled kernels
    t0 = time.perf_counter()
    checks = check_targets(moved, resolve_targets(problem, moved))
    t_verify = time.perf_counter() - t0
    mine = float(base_merit(model, None, np.array([r.pose[:2]]), r.pose[2])["merit"][0])
    P = np.array([m.options[0].point for m in model.targets if m.options])
    span = 0.45 + 0.067 + 0.05
    step = args.xy_step_mm / 1000.0
    xs = np.arange(P[:, 0].min() - span, P[:, 0].max() + span + 1e-12, step)
    ys = np.arange(P[:, 1].min() - span, P[:, 1].max() + span + 1e-12, step)
    yaws = r.current[2] + np.radians(np.arange(-180.0, 180.0, args.yaw_step_deg))
    X, Y, T = np.meshgrid(xs, ys, yaws, indexing="ij")
    t0 = time.perf_counter()
    g_best, g_arg, g_feas = _grid_best(lambda b, th: base_merit(model, None, b, th), X, Y, T)
    t_grid = time.perf_counter() - t0
    times = (t_med, _CPU[name], t_cold, t_build, t_verify, t_grid)
    return _pose_grid_row(
        args,
        path,
        r,
        times,
        mine,
        (g_best, g_arg, g_feas, X.size),
        checks,
        extra={"travel_m": r.travel_m},
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--xy-step-mm", type=float, default=5.0)
    ap.add_argument("--yaw-step-deg", type=float, default=2.0)
    ap.add_argument("--angle-step-deg", type=float, default=0.01)
    args = ap.parse_args(argv)
    rows = {
        "fixture": bench_fixture(args),
        "turntable": bench_turntable(args),
        "base_valve": bench_base(args, "fix_lekiwi_valve.toml"),
        "base_wall_socket": bench_base(args, "fix_lekiwi_wall_socket.toml"),
    }
    print(
        f"{'solve':<18}{'median ms':>10}{'cpu ms':>8}{'cold ms':>9}{'grid ms':>10}{'ratio':>7}"
        "  objective (solver / grid)"
    )
    for k, v in rows.items():
        if k == "turntable":
            obj = f"|turn| {v['objective_abs_rotation_deg']:.4f} / {v['grid_objective_abs_rotation_deg']:.4f} deg"
        else:
            obj = f"{v['objective']:.6f} / {v['grid_objective']:.6f}"
        print(
            f"{k:<18}{v['median_ms']:>10.1f}{v['median_cpu_ms']:>8.1f}{v['cold_ms']:>9.1f}"
            f"{v['grid_ms']:>10.0f}{v['ratio_grid_over_solver']:>7.0f}  {obj}"
            f"  {'ok' if v['equal_or_better'] else 'WORSE'}"
        )
    result = {
        "benchmark": "placement",
        "threads": 1,
        "target_median_ms": TARGET_MS,
        "meets_time_target": all(v["median_ms"] < TARGET_MS for v in rows.values()),
        "meets_time_target_cpu": all(v["median_cpu_ms"] < TARGET_MS for v in rows.values()),
        "all_equal_or_better": all(v["equal_or_better"] for v in rows.values()),
        **rows,
        "python": sys.version.split()[0],
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
