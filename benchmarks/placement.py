"""Placement solvers against a dense grid search over the same decision variables.

For every shipped file with a fix and the benchmark problems of ``benchmarks/problems``
(a socket facing away from the arm; 500 keep-outs for the fixture and for the base), in
the same run, one thread:

1. fixture (``place_fixture``: Clarabel SOCPs on the outer loop of
   :mod:`planner.placement.outer`: yaw scan, keep-out branch and bound, SCP in the yaw)
   against a grid over the workpiece pose (x, y, yaw) on the region's bounding box,
   scored with the same exact objective (:func:`planner.placement.fixture.fixture_merit`:
   margin after the placement error less the move and turn, every violation at 1000 per
   metre);
2. turntable (``choose_turntable_angle``: closed form, then bracketing on the exact IK)
   against exact feasibility on a grid of angles over the turntable's range, with the
   same rule for the chosen angle (the smallest turn, kept 2 deg inside its interval or
   at the middle of a narrower one);
3. base (``place_base``, the same outer loop) against a grid over the base pose (x, y,
   yaw) on a box round the targets, scored with :func:`planner.placement.base.base_merit`.

Per file: the median CPU time (this process; and the wall time, which on a shared machine
also counts waiting for a core) of repeated solves from a built model, the first solve of
the file in this process (the compiled kernels already loaded by the rows before), the
model build and the exact-IK check; the grid's time, its best objective and the ratio of
times. The solver's objective must be equal to or better than the grid's (to 1e-9; for the
turntable to one grid step). The grids of the 500-keep-out files are coarser (every
grid point is judged against every keep-out near it).

Then the 500-keep-out files end to end, as a user runs them: ``planner place`` / ``check``
/ ``base`` in a child process, its CPU and wall time and peak resident memory (getrusage
in the child), against the targets (5 s, 1 GiB).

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
import re  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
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
from planner.placement.turntable import (  # noqa: E402
    MARGIN_DEG,
    exact_feasible,
    turntable_angles,
)
from planner.placement.verify import check_targets  # noqa: E402
from planner.problem import load_problem, resolve_targets, robot_for  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TARGET_MS = 100.0
TARGET_CLUTTER_S = 5.0
TARGET_CLUTTER_BYTES = 1 << 30
_CHUNK = 100_000

# (kind, file, grid step [mm], grid yaw step [deg]; None: the command line's)
FILES = [
    ("fixture", "problems/fix_placement_usb_side_socket.toml", None, None),
    ("fixture", "benchmarks/problems/fixture_socket_facing_away.toml", None, None),
    ("fixture", "benchmarks/problems/fixture_clutter_500.toml", 10.0, 5.0),
    ("turntable", "problems/fix_turntable_mug_sideways.toml", None, None),
    ("base", "problems/fix_lekiwi_valve.toml", None, None),
    ("base", "problems/fix_lekiwi_wall_socket.toml", None, None),
    ("base", "problems/fix_lekiwi_around_sofa.toml", None, None),
    ("base", "problems/fix_lekiwi_tight_socket.toml", None, None),
    ("base", "benchmarks/problems/base_clutter_500.toml", 20.0, 6.0),
]
END_TO_END = [
    ("place", "benchmarks/problems/fixture_clutter_500.toml"),
    ("check", "benchmarks/problems/fixture_clutter_500.toml"),
    ("base", "benchmarks/problems/base_clutter_500.toml"),
]


def _median_time(fn, repeats):
    """(median wall [s], median CPU of this process [s], last result)."""
    walls, cpus = [], []
    out = None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return statistics.median(walls), statistics.median(cpus), out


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


def bench_pose(args, kind, name, xy_mm, yaw_deg):
    """A fixture or base file: the solver from a built model against the grid."""
    path = ROOT / name
    problem = load_problem(path)
    robot = robot_for(problem)
    build = build_fixture_model if kind == "fixture" else build_base_model
    t0 = time.perf_counter()
    model = build(problem, robot=robot) if kind == "fixture" else build(problem, robot)
    t_build = time.perf_counter() - t0

    def solve():
        if kind == "fixture":
            return place_fixture(problem, model=model, verify=False)
        return place_base(problem, model=model, verify=False)

    t0, c0 = time.perf_counter(), time.process_time()
    r = solve()
    t_first, c_first = time.perf_counter() - t0, time.process_time() - c0
    t_med, c_med, r = _median_time(solve, args.repeats)
    if kind == "fixture":
        moved_robot = robot
        after = resolve_targets(problem, robot, workpiece_poses={model.workpiece: r.pose})
    else:
        moved_robot = robot.with_base_pose(*r.pose)
        after = resolve_targets(problem, moved_robot)
    check_targets(moved_robot, after)  # warm
    t0 = time.perf_counter()
    checks = check_targets(moved_robot, after)
    t_verify = time.perf_counter() - t0
    xy = (xy_mm or args.xy_step_mm) / 1000.0
    yaw_step = yaw_deg or args.yaw_step_deg
    yaws = r.current[2] + np.radians(np.arange(-180.0, 180.0, yaw_step))
    if kind == "fixture":
        kappa = 1.0 if r.status == "optimal" else 0.0
        mine = float(
            fixture_merit(model, None, np.array([r.pose[:2]]), r.pose[2], kappa)["merit"][0]
        )
        reg = model.region
        xs = np.arange(reg[:, 0].min(), reg[:, 0].max() + 1e-12, xy)
        ys = np.arange(reg[:, 1].min(), reg[:, 1].max() + 1e-12, xy)

        def merit(o, th):
            return fixture_merit(model, None, o, th, kappa)
    else:
        mine = float(base_merit(model, None, np.array([r.pose[:2]]), r.pose[2])["merit"][0])
        P = np.array([m.options[0].point for m in model.targets if m.options])
        span = 0.45 + 0.067 + 0.05
        xs = np.arange(P[:, 0].min() - span, P[:, 0].max() + span + 1e-12, xy)
        ys = np.arange(P[:, 1].min() - span, P[:, 1].max() + span + 1e-12, xy)

        def merit(b, th):
            return base_merit(model, None, b, th)

    X, Y, T = np.meshgrid(xs, ys, yaws, indexing="ij")
    t0 = time.perf_counter()
    g_best, g_arg, g_feas = _grid_best(merit, X, Y, T)
    t_grid = time.perf_counter() - t0
    return {
        "kind": kind,
        "file": name,
        "keep_outs": len(model.every_keep_out.pieces),
        "status": r.status,
        "median_ms": 1000 * t_med,
        "median_cpu_ms": 1000 * c_med,
        "first_ms": 1000 * t_first,
        "first_cpu_ms": 1000 * c_first,
        "model_build_ms": 1000 * t_build,
        "verify_ms": 1000 * t_verify,
        "programs_per_solve": r.log.programs,
        "objective": mine,
        "grid_objective": g_best,
        "grid_pose": g_arg,
        "grid_points": int(X.size),
        "grid_feasible_points": g_feas,
        "grid_ms": 1000 * t_grid,
        "ratio_grid_over_solver": t_grid / t_med,
        "equal_or_better": bool(mine >= g_best - 1e-9),
        "approach_error_deg": max(math.degrees(c.approach_error_rad) for c in checks),
        "position_error_mm": max(1000 * c.position_error_m for c in checks),
        "resolution": f"{1000 * xy:g} mm, {yaw_step:g} deg",
    }


def _rule(intervals, margin):
    """The angle [rad, from the current one] the solver's rule picks in some intervals."""
    best = None
    for a, b in intervals:
        mm = min(margin, 0.5 * (b - a))
        x = min(max(0.0, a + mm), b - mm)
        if best is None or abs(x) < abs(best):
            best = x
    return best


def bench_turntable(args, name):
    path = ROOT / name
    problem = load_problem(path)
    robot = robot_for(problem)
    t0, c0 = time.perf_counter(), time.process_time()
    choose_turntable_angle(problem, robot, verify=False)
    t_first, c_first = time.perf_counter() - t0, time.process_time() - c0
    t_med, c_med, r = _median_time(
        lambda: choose_turntable_angle(problem, robot, verify=False), args.repeats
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
    ok = np.concatenate(
        [exact_feasible(model, grid[s : s + 20000]) for s in range(0, len(grid), 20000)]
    )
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
        "kind": "turntable",
        "file": name,
        "status": r.status,
        "median_ms": 1000 * t_med,
        "median_cpu_ms": 1000 * c_med,
        "first_ms": 1000 * t_first,
        "first_cpu_ms": 1000 * c_first,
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


_CHILD = """
import resource, sys, time
t0 = time.process_time()
from planner.cli import main
rc = main(sys.argv[1:])
u = resource.getrusage(resource.RUSAGE_SELF)
print("CHILD", u.ru_maxrss, u.ru_utime + u.ru_stime, file=sys.stderr)
sys.exit(rc)
"""


def end_to_end(command, name):
    """A command in a child process: exit status, wall and CPU time, peak memory."""
    # through sh, which forks the measured process: a process forked from this one would
    # inherit this one's peak (Linux keeps ru_maxrss across fork and exec)
    cmd = ["sh", "-c", '"$@"; exit $?', "sh", sys.executable, "-c", _CHILD, command]
    cmd += [str(ROOT / name), "--json"]
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env)
    wall = time.perf_counter() - t0
    m = re.search(r"CHILD (\d+) ([0-9.]+)", proc.stderr)
    kb, cpu = (int(m.group(1)), float(m.group(2))) if m else (0, math.nan)
    return {
        "command": f"planner {command} {name}",
        "exit_status": proc.returncode,
        "wall_s": wall,
        "cpu_s": cpu,
        "peak_rss_mb": kb / 1024,
        "meets_targets": bool(
            proc.returncode == 0 and cpu < TARGET_CLUTTER_S and kb * 1024 < TARGET_CLUTTER_BYTES
        ),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--xy-step-mm", type=float, default=5.0)
    ap.add_argument("--yaw-step-deg", type=float, default=2.0)
    ap.add_argument("--angle-step-deg", type=float, default=0.01)
    args = ap.parse_args(argv)
    rows = []
    for kind, name, xy_mm, yaw_deg in FILES:
        if kind == "turntable":
            rows.append(bench_turntable(args, name))
        else:
            rows.append(bench_pose(args, kind, name, xy_mm, yaw_deg))
    print(
        f"{'file':<42}{'cpu ms':>8}{'wall ms':>9}{'first':>7}{'grid ms':>9}{'ratio':>7}"
        "  objective (solver / grid)"
    )
    for v in rows:
        if v["kind"] == "turntable":
            obj = (
                f"|turn| {v['objective_abs_rotation_deg']:.4f} / "
                f"{v['grid_objective_abs_rotation_deg']:.4f} deg"
            )
        else:
            obj = f"{v['objective']:.6f} / {v['grid_objective']:.6f}"
        print(
            f"{Path(v['file']).name:<42}{v['median_cpu_ms']:>8.1f}{v['median_ms']:>9.1f}"
            f"{v['first_cpu_ms']:>7.0f}{v['grid_ms']:>9.0f}{v['ratio_grid_over_solver']:>7.0f}"
            f"  {obj}  {'ok' if v['equal_or_better'] else 'WORSE'}"
        )
    ends = [end_to_end(c, n) for c, n in END_TO_END]
    print(f"\n{'end to end (child process)':<66}{'cpu s':>7}{'wall s':>8}{'peak MB':>9}")
    for e in ends:
        print(
            f"{e['command']:<66}{e['cpu_s']:>7.2f}{e['wall_s']:>8.2f}{e['peak_rss_mb']:>9.0f}"
            f"  {'ok' if e['meets_targets'] else 'MISSED'}"
        )
    result = {
        "benchmark": "placement",
        "threads": 1,
        "target_median_ms": TARGET_MS,
        "meets_time_target_cpu": all(v["median_cpu_ms"] < TARGET_MS for v in rows),
        "meets_time_target_first_cpu": all(v["first_cpu_ms"] < TARGET_MS for v in rows),
        "meets_time_target_wall": all(v["median_ms"] < TARGET_MS for v in rows),
        "all_equal_or_better": all(v["equal_or_better"] for v in rows),
        "target_clutter_s": TARGET_CLUTTER_S,
        "target_clutter_mb": TARGET_CLUTTER_BYTES / 2**20,
        "clutter_meets_targets": all(e["meets_targets"] for e in ends),
        "rows": rows,
        "end_to_end": ends,
        "python": sys.version.split()[0],
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
