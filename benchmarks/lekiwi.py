"""LeKiwi: the drive and the reach, and the landings' success rate, against baselines in
the same run.

For each LeKiwi file (its base pose found once by ``planner.placement.place_base``,
outside the timing):

- **drive + reach**: :func:`planner.placement.drive.plan_drive` (visibility graph, A*,
  blended time-optimal profile) and :func:`planner.trajectory.mobile.replay_drive`, then the
  reach (exact IK goal, :func:`planner.trajectory.plan_trajectory` with mink from the
  travel pose) and its MuJoCo :func:`planner.trajectory.replay`. Target: under 1 s.
  Baseline for the drive: a dense-grid path search over the same floor (1 cm cells, the
  footprint clearance of every cell against the same obstacles, 8-connected Dijkstra by
  ``scipy.sparse.csgraph``), timed on its own and compared with the drive planning alone
  (the path lengths too: the grid's is longer, bent to its 45-degree moves).
- **success rate**: :func:`planner.placement.landing.landing_success`, 2,000 landings
  (the certified exact-position analysis batched over them). Target: under 1 s. Baseline:
  the same landings through the batched weighted IK,
  ``planner.ik.solve_ik_batch(..., exact_position=True)``, one approach set per landing;
  the two rates must agree.

Medians of ``--repeats`` runs after a warm-up. Absolute times on shared machines are noise;
the ratios are the result.

    python benchmarks/lekiwi.py [--repeats 5]

Prints a table, then one JSON line with the figures.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy is imported

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy.sparse import coo_matrix  # noqa: E402
from scipy.sparse.csgraph import dijkstra  # noqa: E402

from planner.ik import solve_ik, solve_ik_batch  # noqa: E402
from planner.placement import (  # noqa: E402
    TRAVEL_POSE_DEG,
    landing_success,
    place_base,  # noqa: E402
    plan_drive,
)
from planner.problem import load_problem, resolve_targets, robot_for  # noqa: E402
from planner.trajectory import (  # noqa: E402
    PlannerSettings,
    build_scene,
    plan_trajectory,
    replay,
    request_from_problem,
)
from planner.trajectory.mobile import replay_drive  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
FILES = ("fix_lekiwi_wall_socket.toml", "fix_lekiwi_valve.toml", "fix_lekiwi_around_sofa.toml")
TARGET_MS = 1000.0
SAMPLES = 2000
GRID_M = 0.01


def _median_ms(fn, repeats):
    fn()  # warm-up
    times = []
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(1000 * (time.perf_counter() - t0))
    return statistics.median(times), out


def grid_path(start, goal, obstacles, radius, region):
    """Baseline: 8-connected shortest path over 1 cm cells whose footprint keeps the
    clearance (radius = footprint + margin) from the obstacles."""
    lo = np.min(region, axis=0)
    hi = np.max(region, axis=0)
    xs = np.arange(lo[0], hi[0] + GRID_M / 2, GRID_M)
    ys = np.arange(lo[1], hi[1] + GRID_M / 2, GRID_M)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    P = np.column_stack([X.ravel(), Y.ravel()])
    clear = obstacles.clearance(P)
    free = clear >= radius
    # near the start and the goal, what they have (as the drive planner allows)
    for end in (start, goal):
        c_end = float(obstacles.clearance(end[None, :2])[0])
        near = np.linalg.norm(P - end[:2], axis=1) < 0.3
        free |= near & (clear >= min(radius, c_end) - 1e-9)
    nx, ny = len(xs), len(ys)
    idx = np.arange(nx * ny).reshape(nx, ny)
    rows, cols, w = [], [], []
    for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
        a = idx[0 : nx - dx, max(0, -dy) : ny - max(0, dy)]
        b = idx[dx:nx, max(0, dy) : max(0, dy) + a.shape[1]]
        ok = free[a.ravel()] & free[b.ravel()]
        rows.append(a.ravel()[ok])
        cols.append(b.ravel()[ok])
        w.append(np.full(ok.sum(), GRID_M * math.hypot(dx, dy)))
    r, c, ww = np.concatenate(rows), np.concatenate(cols), np.concatenate(w)
    G = coo_matrix((ww, (r, c)), shape=(nx * ny, nx * ny)).tocsr()
    s = int(np.argmin(np.linalg.norm(P - start[:2], axis=1)))
    g = int(np.argmin(np.linalg.norm(P - goal[:2], axis=1)))
    dist = dijkstra(G, directed=False, indices=s, limit=np.inf)
    return float(dist[g])


def bench_file(name: str, repeats: int) -> dict:
    """The figures of one file."""
    problem = load_problem(ROOT / "problems" / name)
    robot = robot_for(problem)
    placed = place_base(problem, robot, samples=SAMPLES)
    pose = placed.pose
    drive0 = placed.drive
    from planner.placement import build_base_model

    model = build_base_model(problem, robot)
    obstacles = model.obstacles
    region = np.array(problem.scene.mobile_base.region)

    def drive_only():
        return plan_drive(
            robot.base_pose,
            pose,
            obstacles,
            model.travel_radius,
            region=region,
            margin_m=model.margin,
        )

    def drive_and_reach():
        d = drive_only()
        rd = replay_drive(d, obstacles, 30.0)
        req = request_from_problem(problem, base_pose=pose, robot=robot)
        sm = build_scene(req.robot, req.scene)
        traj = plan_trajectory(
            sm,
            req.task,
            q_start=np.radians(TRAVEL_POSE_DEG),
            q_goal=req.q_goal,
            settings=PlannerSettings(dwell=req.gripper.dwell_s),
        )
        rep = replay(sm, traj)
        return d, rd, rep

    def grid():
        return grid_path(
            np.array(robot.base_pose),
            np.array(pose),
            obstacles,
            model.travel_radius + model.margin,
            region,
        )

    t_drive, d = _median_ms(drive_only, repeats)
    t_total, (d, rd, rep) = _median_ms(drive_and_reach, repeats)
    t_grid, grid_len = _median_ms(grid, max(1, repeats // 2))
    moved = robot.with_base_pose(*pose)
    targets = resolve_targets(problem, moved)
    qs = [solve_ik(moved, t.point, t.approach, exact_position=True).q for t in targets]
    std = problem.scene.mobile_base.odometry_std.for_drive(drive0.length_m, drive0.turn_rad)

    def mc():
        return landing_success(moved, targets, qs, std, samples=SAMPLES, seed=0)

    def mc_baseline():
        # the same landings, re-solved by the batched weighted IK (exact position)
        from planner.placement.landing import landing_transforms

        rng = np.random.default_rng(0)
        E = rng.standard_normal((SAMPLES, 3)) * np.array(std)
        T = landing_transforms(moved, E)
        ok = np.ones(SAMPLES, dtype=bool)
        Tw = moved.T_world_base
        for t in targets:
            Pw = Tw[:3, :3] @ t.point + Tw[:3, 3]
            Rt = np.transpose(T[:, :3, :3], (0, 2, 1))
            P = np.einsum("nij,nj->ni", Rt, Pw[None] - T[:, :3, 3])
            sets = [t.approach.rotated(Rt[i] @ Tw[:3, :3]) for i in range(SAMPLES)]
            b = solve_ik_batch(moved, P, sets, exact_position=True, reach_distance=False)
            ok &= b.reachable & (b.approach_error_rad <= t.tolerance_rad)
        return float(ok.mean())

    t_mc, st = _median_ms(mc, repeats)
    t_base, rate_base = _median_ms(mc_baseline, 1)
    row = {
        "file": name,
        "drive_length_m": round(d.length_m, 4),
        "grid_length_m": round(grid_len, 4),
        "drive_ms": round(t_drive, 2),
        "grid_ms": round(t_grid, 2),
        "grid_over_drive": round(t_grid / t_drive, 1),
        "drive_and_reach_ms": round(t_total, 1),
        "drive_replay_ok": rd.passed,
        "reach_replay_ok": bool(rep.passed),
        "meets_time_target": t_total < TARGET_MS,
        "success_rate": st.success_rate,
        "success_rate_baseline": rate_base,
        "rates_agree": abs(st.success_rate - rate_base) <= 2.0 / SAMPLES,
        "success_rate_ms": round(t_mc, 1),
        "baseline_ms": round(t_base, 1),
        "baseline_over_success_rate": round(t_base / t_mc, 1),
        "success_rate_meets_target": t_mc < TARGET_MS,
    }
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    rows = [bench_file(name, args.repeats) for name in FILES]
    print(
        f"{'file':<30}{'drive ms':>9}{'grid ms':>9}{'d+r ms':>8}{'rate':>7}{'MC ms':>7}{'IK ms':>8}"
    )
    for r in rows:
        print(
            f"{r['file']:<30}{r['drive_ms']:>9.1f}{r['grid_ms']:>9.0f}"
            f"{r['drive_and_reach_ms']:>8.0f}{100 * r['success_rate']:>6.1f}%"
            f"{r['success_rate_ms']:>7.0f}{r['baseline_ms']:>8.0f}"
        )
    result = {
        "benchmark": "lekiwi",
        "threads": 1,
        "target_ms": TARGET_MS,
        "samples": SAMPLES,
        "rows": rows,
        "python": sys.version.split()[0],
    }
    print(json.dumps(result, allow_nan=False))
    return result


if __name__ == "__main__":
    main()
