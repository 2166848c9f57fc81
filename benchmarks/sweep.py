"""Azimuth sweep: the planner against scipy multi-start L-BFGS-B, in the same run.

The sweep of docs/sweep.md at (0.3388, 0, 0.15) m on the SO-101: a horizontal approach turned by
0 5 10 20 30 45 60 90 deg from radial, cost ``1000 |p - p*|^2 + |a - a*|^2``, joint limits
as bounds. Measured here, one thread pinned to one core:

1. the 8-row sweep with the planner (``planner.maps.sweep.azimuth_sweep``) and with the common
   practice: scipy L-BFGS-B from 120 uniform random starts per row inside the limits, on a
   plain per-configuration numpy FK (a 4x4 product per joint and segment, as in
   ``benchmarks/fk.py``), with scipy's default finite-difference gradient; the same with an
   analytic (geometric Jacobian) gradient is timed too. Per-row costs of both (the planner
   must be equal or lower on every row, to 1e-9) and the time ratios (target >= 1000x
   against the common practice, finite differences; the analytic-gradient ratio beside it);
2. single weighted IK (``planner.ik.solve_ik``, one target and axis per call, the exact-
   position analysis included): median time per solve (target < 1 ms);
3. exact-position analytic IK (every branch for a tool point and axis) over many (p, a)
   pairs: queries per second (target >= 200,000; the best of 5 timed batches), batched with
   ``planner.analytic.analytic_ik_many`` where it exists, and one query per call with
   ``analytic_ik``;
4. if ``placo`` is importable (the ``peers`` extra), LeRobot's kind of IK: a placo soft
   frame task on ``gripper_frame_link`` with position weight 1.0 and orientation weight
   0.01, solved repeatedly from the zero configuration until the joints stop moving, on the
   SO-101 reference URDF (meshes stripped). Its target rotation has z = the required axis
   and x = the planner's achieved jaw direction made perpendicular to it (the roll the
   planner chose, which favours placo). Its position and approach errors are printed beside
   the planner's.

    python benchmarks/sweep.py [--starts 120] [--repeats 3] [--ik-solves 400]
                               [--analytic-n 2000] [--analytic-batch 100000]
                               [--analytic-repeats 5] [--no-placo]

Prints tables, then one JSON line with every figure. Absolute times on shared machines are
noise; the ratios are the result.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy is imported, or the BLAS pool is already sized

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import xml.etree.ElementTree as ET  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy  # noqa: E402
from scipy.optimize import minimize  # noqa: E402

from planner import load_robot  # noqa: E402
from planner.analytic import analytic_ik, planar_arm  # noqa: E402
from planner.analytic import planar as _analytic  # noqa: E402
from planner.ik import solve_ik  # noqa: E402
from planner.maps import DEFAULT_OFFSETS_DEG, azimuth_sweep  # noqa: E402

TARGET = (0.3388, 0.0, 0.15)
WEIGHTS = (1000.0, 1.0)
TARGET_RATIO = 1000.0
TARGET_IK_S = 1e-3
TARGET_ANALYTIC_PER_S = 200_000
COST_TOL = 1e-9


def _pin_to_one_core() -> int | None:
    if not hasattr(os, "sched_setaffinity"):
        return None
    core = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {core})
    return core


def _best_time(fn, repeats: int) -> tuple[float, object]:
    """Smallest wall time of ``repeats`` calls [s] after a warm-up, and the last result."""
    out = fn()
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


# ------------------------------------------------------------ the common practice


def _rz(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    T = np.eye(4)
    T[0, 0], T[0, 1], T[1, 0], T[1, 1] = c, -s, s, c
    return T


def plain_fk(A: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Tool pose (4, 4) of one configuration: a 4x4 product per joint and segment."""
    T = A[0]
    for i in range(5):
        T = T @ _rz(q[i]) @ A[i + 1]
    return T


def plain_fk_jacobian(A: np.ndarray, q: np.ndarray):
    """Tool point, axis and their (3, 5) Jacobians (joint i turns about its frame's z)."""
    T = A[0]
    axes, origins = [], []
    for i in range(5):
        axes.append(T[:3, 2].copy())
        origins.append(T[:3, 3].copy())
        T = T @ _rz(q[i]) @ A[i + 1]
    p, a = T[:3, 3], T[:3, 2]
    Z, O = np.array(axes), np.array(origins)
    return p, a, np.cross(Z, p - O).T, np.cross(Z, a).T


def scipy_multistart(robot, p_star, a_star, starts: int, seed: int, analytic: bool):
    """Best of ``starts`` L-BFGS-B runs from uniform random starts inside the limits."""
    A = robot.chain.A
    wp, wa = WEIGHTS
    lo, hi = np.array(robot.lower), np.array(robot.upper)
    bounds = list(zip(lo, hi, strict=True))

    def cost(q):
        T = plain_fk(A, q)
        dp, da = T[:3, 3] - p_star, T[:3, 2] - a_star
        return wp * float(dp @ dp) + wa * float(da @ da)

    def cost_grad(q):
        p, a, Jp, Ja = plain_fk_jacobian(A, q)
        dp, da = p - p_star, a - a_star
        return wp * float(dp @ dp) + wa * float(da @ da), 2 * wp * (dp @ Jp) + 2 * wa * (da @ Ja)

    rng = np.random.default_rng(seed)
    best_c, best_q, evals = math.inf, None, 0
    for x0 in rng.uniform(lo, hi, size=(starts, 5)):
        if analytic:
            res = minimize(cost_grad, x0, jac=True, method="L-BFGS-B", bounds=bounds)
        else:
            res = minimize(cost, x0, method="L-BFGS-B", bounds=bounds)
        evals += res.nfev
        if res.fun < best_c:
            best_c, best_q = float(res.fun), res.x
    return best_c, best_q, evals


def _errors(robot, q, p_star, a_star) -> tuple[float, float]:
    """(position error [mm], approach error [deg])."""
    T = plain_fk(robot.chain.A, np.asarray(q, dtype=float))
    p, a = T[:3, 3], T[:3, 2]
    ang = math.atan2(float(np.linalg.norm(np.cross(a, a_star))), float(a @ a_star))
    return 1000.0 * float(np.linalg.norm(p - p_star)), math.degrees(ang)


# ----------------------------------------------------------------------- placo


def _reference_urdf() -> Path | None:
    """The SO-101 reference URDF: $PLANNER_REFERENCE, or shared/reference beside the
    checkout (test data; the benchmark only reads it)."""
    if os.environ.get("PLANNER_REFERENCE"):
        candidates = [Path(os.environ["PLANNER_REFERENCE"])]
    else:
        here = Path(__file__).resolve()
        candidates = [parent / "shared" / "reference" for parent in here.parents]
    for c in candidates:
        f = c / "so101" / "so101_new_calib.urdf"
        if f.is_file():
            return f
    return None


def placo_rows(robot, rows, max_iters: int = 2000):
    """LeRobot-style placo IK on each sweep row; None (and the reason) when unavailable."""
    try:
        import placo
    except ImportError:
        return None, "placo is not installed (pip install 'fiveaxis-planner[peers]')"
    urdf = _reference_urdf()
    if urdf is None:
        return None, "SO-101 reference URDF not found (set PLANNER_REFERENCE)"
    root = ET.parse(urdf).getroot()
    for link in root.findall("link"):  # meshes are not shipped with the reference files
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    tmp = tempfile.mkdtemp(prefix="planner-bench-")
    path = os.path.join(tmp, "so101.urdf")
    ET.ElementTree(root).write(path)
    model = placo.RobotWrapper(path, placo.Flags.ignore_collisions)
    names = list(robot.joint_names)
    solver = placo.KinematicsSolver(model)
    solver.mask_fbase(True)
    solver.enable_joint_limits(True)
    frame = "gripper_frame_link"
    task = solver.add_frame_task(frame, np.eye(4))
    out = []
    p_star = np.array(TARGET)
    t_all = 0.0
    for row in rows:
        a_star = row.axis
        x = robot.fk(row.result.q)[:3, 0]
        x = x - (x @ a_star) * a_star
        x /= np.linalg.norm(x)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, np.cross(a_star, x), a_star])
        T[:3, 3] = p_star
        for n in model.joint_names():
            model.set_joint(n, 0.0)
        model.update_kinematics()
        task.T_world_frame = T
        task.configure(frame, "soft", 1.0, 0.01)
        t0 = time.perf_counter()
        q_prev = np.array([model.get_joint(n) for n in names])
        iters = 0
        for iters in range(1, max_iters + 1):  # noqa: B007
            solver.solve(True)
            model.update_kinematics()
            q = np.array([model.get_joint(n) for n in names])
            if np.max(np.abs(q - q_prev)) < 1e-10:
                break
            q_prev = q
        t_all += time.perf_counter() - t0
        Tq = model.get_T_world_frame(frame)
        mm = 1000.0 * float(np.linalg.norm(Tq[:3, 3] - p_star))
        a = Tq[:3, 2]
        deg = math.degrees(
            math.atan2(float(np.linalg.norm(np.cross(a, a_star))), float(a @ a_star))
        )
        out.append(
            {
                "offset_deg": row.offset_deg,
                "iterations": iters,
                "position_error_mm": mm,
                "approach_error_deg": deg,
            }
        )
    try:
        from importlib.metadata import version

        placo_version = version("placo")
    except Exception:  # noqa: BLE001 - only a label
        placo_version = "?"
    return {"rows": out, "time_s": t_all, "version": placo_version}, ""


# ------------------------------------------------------------------------ main


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="so101")
    parser.add_argument("--starts", type=int, default=120, help="scipy starts per row")
    parser.add_argument("--repeats", type=int, default=3, help="timed planner sweeps")
    parser.add_argument("--ik-solves", type=int, default=400, help="single weighted solves")
    parser.add_argument("--analytic-n", type=int, default=2000, help="analytic IK queries")
    parser.add_argument(
        "--analytic-batch", type=int, default=100_000, help="batched analytic IK queries"
    )
    parser.add_argument(
        "--analytic-repeats", type=int, default=5, help="timed batched runs (the best counts)"
    )
    parser.add_argument("--no-placo", action="store_true", help="skip the placo comparison")
    args = parser.parse_args(argv)

    core = _pin_to_one_core()
    robot = load_robot(args.robot)
    p_star = np.array(TARGET)
    offsets = list(DEFAULT_OFFSETS_DEG)

    # 1. the sweep, planner and scipy ------------------------------------------------
    t_planner, rows = _best_time(
        lambda: azimuth_sweep(robot, p_star, offsets, WEIGHTS), args.repeats
    )
    scipy_runs = {}
    for analytic in (False, True):
        t0 = time.perf_counter()
        res = [
            scipy_multistart(robot, p_star, row.axis, args.starts, seed=i, analytic=analytic)
            for i, row in enumerate(rows)
        ]
        scipy_runs[analytic] = (time.perf_counter() - t0, res)
    t_fd, fd = scipy_runs[False]
    t_an, an = scipy_runs[True]

    # 2. single weighted IK -------------------------------------------------------
    axes = [row.axis for row in rows]
    solve_ik(robot, p_star, axes[0], WEIGHTS)  # warm-up (caches, lazy imports)
    times = []
    for k in range(args.ik_solves):
        t0 = time.perf_counter()
        solve_ik(robot, p_star, axes[k % len(axes)], WEIGHTS)
        times.append(time.perf_counter() - t0)
    ik_median = statistics.median(times)

    # 3. analytic IK throughput -----------------------------------------------------
    arm = planar_arm(robot)
    Q = robot.random_configurations(args.analytic_n, seed=7)
    P, Ax = robot.fk_position_axis(Q)
    analytic_ik(arm, P[0], Ax[0])
    t0 = time.perf_counter()
    n_branches = [len(analytic_ik(arm, p, a)) for p, a in zip(P, Ax, strict=True)]
    t_analytic = time.perf_counter() - t0
    per_query_rate = args.analytic_n / t_analytic
    analytic_found = sum(1 for n in n_branches if n > 0) / len(n_branches)
    many = getattr(_analytic, "analytic_ik_many", None)  # the batched form, where it exists
    batched_rate = None
    batched_residual = None
    if many is not None:
        Qb = robot.random_configurations(args.analytic_batch, seed=8)
        Pb, Ab = robot.fk_position_axis(Qb)
        many(arm, Pb[:10], Ab[:10])  # compile / warm up
        t_b, (sols, counts) = _best_time(lambda: many(arm, Pb, Ab), args.analytic_repeats)
        batched_rate = args.analytic_batch / t_b
        analytic_found = float(np.mean(np.asarray(counts) > 0))
        k = min(2000, args.analytic_batch)  # every solution of a sample reaches its target
        flat = np.asarray(sols[:k]).reshape(-1, 5)
        owner = np.repeat(np.arange(k), np.asarray(sols).shape[1])
        ok = ~np.isnan(flat[:, 0])
        pos, _ = robot.fk_position_axis(flat[ok])
        batched_residual = float(np.abs(pos - Pb[owner[ok]]).max()) if ok.any() else None
    analytic_rate = batched_rate if batched_rate is not None else per_query_rate

    # 4. placo ---------------------------------------------------------------------
    if args.no_placo:
        peers, why = None, "skipped (--no-placo)"
    else:
        peers, why = placo_rows(robot, rows)

    # report ------------------------------------------------------------------------
    print(
        f"sweep benchmark, robot {args.robot}, target {TARGET} m, weights 1000 : 1, one thread"
        + (f" pinned to core {core}" if core is not None else "")
        + f", {platform.processor() or platform.machine()}, numpy {np.__version__}, "
        f"scipy {scipy.__version__}"
    )
    print(
        f"{'offset':>6} {'planner cost':>15} {'scipy fd cost':>15} {'scipy jac cost':>15} "
        f"{'planner':>16} {'scipy fd':>16}" + (f" {'placo':>16}" if peers else "")
    )
    per_row = []
    all_ok = True
    for i, row in enumerate(rows):
        pc = row.result.cost
        ok = pc <= fd[i][0] + COST_TOL and pc <= an[i][0] + COST_TOL
        all_ok &= ok
        mm, deg = row.result.position_error_mm, row.result.approach_error_deg
        smm, sdeg = _errors(robot, fd[i][1], p_star, row.axis)
        line = (
            f"{row.offset_deg:>6g} {pc:>15.10f} {fd[i][0]:>15.10f} {an[i][0]:>15.10f} "
            f"{mm:>6.2f} mm {deg:>5.1f} deg {smm:>6.2f} mm {sdeg:>5.1f} deg"
        )
        entry = {
            "offset_deg": row.offset_deg,
            "planner_cost": pc,
            "scipy_fd_cost": fd[i][0],
            "scipy_jac_cost": an[i][0],
            "planner_minus_best_scipy": pc - min(fd[i][0], an[i][0]),
            "planner_position_error_mm": mm,
            "planner_approach_error_deg": deg,
            "scipy_position_error_mm": smm,
            "scipy_approach_error_deg": sdeg,
        }
        if peers:
            pr = peers["rows"][i]
            line += f" {pr['position_error_mm']:>6.2f} mm {pr['approach_error_deg']:>5.1f} deg"
            entry.update(
                placo_position_error_mm=pr["position_error_mm"],
                placo_approach_error_deg=pr["approach_error_deg"],
                placo_iterations=pr["iterations"],
            )
        print(line + ("" if ok else "   <- planner costlier"))
        per_row.append(entry)
    ratio_fd, ratio_an = t_fd / t_planner, t_an / t_planner
    evals_fd = sum(r[2] for r in fd)
    evals_an = sum(r[2] for r in an)
    print(f"planner sweep: {1000 * t_planner:.2f} ms (best of {args.repeats})")
    print(
        f"scipy L-BFGS-B, {args.starts} starts x {len(rows)} rows, plain numpy FK: "
        f"finite-difference gradient {t_fd:.2f} s ({evals_fd} cost evaluations), "
        f"analytic gradient {t_an:.2f} s ({evals_an})"
    )
    print(
        f"planner is {ratio_fd:,.0f}x faster than the common practice (scipy's default "
        f"finite-difference gradient; target {TARGET_RATIO:,.0f}x: "
        + ("meets" if ratio_fd >= TARGET_RATIO else "MISSES")
        + f"), {ratio_an:,.0f}x faster than scipy given the analytic gradient"
    )
    print("planner cost equal or lower on every row: " + ("yes" if all_ok else "NO"))
    print(
        f"single weighted IK: median {1000 * ik_median:.3f} ms per solve over {args.ik_solves} "
        f"(target < {1000 * TARGET_IK_S:g} ms: {'meets' if ik_median < TARGET_IK_S else 'MISSES'})"
    )
    print(
        f"exact-position analytic IK, one query per call (analytic_ik): {per_query_rate:,.0f} "
        f"queries/s over {args.analytic_n} (p, a) pairs"
    )
    if batched_rate is not None:
        print(
            f"exact-position analytic IK, batched (analytic_ik_many): {batched_rate:,.0f} "
            f"queries/s over {args.analytic_batch:,} pairs; largest tool-point residual of "
            f"the solutions of 2,000 of them {batched_residual:.1e} m"
        )
    print(
        f"analytic IK target {TARGET_ANALYTIC_PER_S:,}/s: "
        f"{'meets' if analytic_rate >= TARGET_ANALYTIC_PER_S else 'MISSES'}; branches found "
        f"for {100 * analytic_found:.1f} % of the pairs"
    )
    if peers:
        print(
            f"placo {peers['version']} (LeRobot's soft frame task 1.0 / 0.01, from zero to "
            f"convergence): {1000 * peers['time_s']:.1f} ms for the {len(rows)} rows"
        )
    else:
        print(f"placo comparison skipped: {why}")

    result = {
        "benchmark": "sweep",
        "robot": args.robot,
        "target_m": list(TARGET),
        "weights": list(WEIGHTS),
        "threads": 1,
        "core": core,
        "starts_per_row": args.starts,
        "planner_sweep_s": t_planner,
        "scipy_fd_sweep_s": t_fd,
        "scipy_jac_sweep_s": t_an,
        "ratio_vs_scipy_fd": ratio_fd,
        "ratio_vs_scipy_jac": ratio_an,
        "target_ratio": TARGET_RATIO,
        "meets_ratio_target": bool(ratio_fd >= TARGET_RATIO),
        "meets_ratio_target_vs_analytic_gradient": bool(ratio_an >= TARGET_RATIO),
        "planner_cost_equal_or_lower_every_row": bool(all_ok),
        "rows": per_row,
        "ik_median_s": ik_median,
        "ik_solves": args.ik_solves,
        "meets_ik_target": bool(ik_median < TARGET_IK_S),
        "analytic_queries_per_s": analytic_rate,
        "analytic_per_query_per_s": per_query_rate,
        "analytic_batched_per_s": batched_rate,
        "analytic_batched": batched_rate is not None,
        "analytic_batched_max_residual_m": batched_residual,
        "analytic_found_fraction": analytic_found,
        "meets_analytic_target": bool(analytic_rate >= TARGET_ANALYTIC_PER_S),
        "placo": None if not peers else {"version": peers["version"], "time_s": peers["time_s"]},
        "placo_skipped_reason": why or None,
        "python": sys.version.split()[0],
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
