"""Trajectory planning cost: plan and validate a 2 s approach at 30 Hz, and the cost of one
mink step with and without collision avoidance, in the same run.

The task is the SO-101's radial grasp at (0.30, 0, 0.15) m along +x, 5 cm straight
approach over 2 s, from home, goal from the exact IK (solved once, outside the timing),
table plus two obstacles near the path. Timed (median of ``--repeats`` runs, after a
warm-up):

- plan: :func:`planner.trajectory.plan_trajectory` (transfer + approach), with and without
  CollisionAvoidanceLimit;
- validate: :func:`planner.trajectory.replay` on the plan;
- one mink step on its own (``solve_ik`` + ``integrate_inplace`` with the approach's tasks),
  with the limits the planner uses, with and without the collision limits.

The target is a median plan + validate under 100 ms. Absolute times on shared machines are
noise; the ratios are the result.

    python benchmarks/trajectory.py [--repeats 21]

Prints a table, then one JSON line with the figures.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy is imported

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import mink  # noqa: E402
import numpy as np  # noqa: E402

from planner import load_robot  # noqa: E402
from planner.ik import solve_ik  # noqa: E402
from planner.trajectory import (  # noqa: E402
    GraspTask,
    Obstacle,
    PlannerSettings,
    Scene,
    build_scene,
    joint_speed_limits,  # noqa: E402
    plan_trajectory,
    replay,
)
from planner.trajectory.mink_session import DAMPING, MinkSession  # noqa: E402

TARGET_S = 0.100
GRASP = np.array([0.30, 0.0, 0.15])
AXIS = np.array([1.0, 0.0, 0.0])


def _interleaved(fns: dict, repeats: int) -> tuple[dict, dict, dict, dict]:
    """Median wall time, best wall time and median CPU time [s] of each function, the
    functions run in turn in every repeat (so load on a shared machine hits them alike),
    and their last results. CPU time (``time.process_time``, one thread) is the steadier
    figure on a loaded machine."""
    out = {k: fn() for k, fn in fns.items()}  # warm-up
    wall: dict[str, list[float]] = {k: [] for k in fns}
    cpu: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(repeats):
        for k, fn in fns.items():
            c0, t0 = time.process_time(), time.perf_counter()
            out[k] = fn()
            wall[k].append(time.perf_counter() - t0)
            cpu[k].append(time.process_time() - c0)
    return (
        {k: statistics.median(v) for k, v in wall.items()},
        {k: min(v) for k, v in wall.items()},
        {k: statistics.median(v) for k, v in cpu.items()},
        out,
    )


def _step_cost(sm, settings: PlannerSettings, q_goal: np.ndarray, steps: int) -> float:
    """Median cost [s] of one mink step of the approach tracking (tasks and limits as the
    planner sets them), the tool target moving 1 mm a step along the line."""
    mk = MinkSession(sm, settings, joint_speed_limits(sm.robot))
    mk.set_q(q_goal)
    p0, R0 = mk.tool_world()
    a = R0[:, 2].copy()
    mk.posture.set_target(mk.qpos_of(q_goal))
    tasks = [mk.frame, mk.posture]
    times = []
    for k in range(steps):
        mk.set_tool_target(p0 - 0.001 * (k + 1) * a, a, None)
        t0 = time.perf_counter()
        v = mink.solve_ik(
            mk.cfg, tasks, mk.dt, settings.solver, damping=DAMPING, limits=mk.all_limits
        )
        mk.cfg.integrate_inplace(v, mk.dt)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=21)
    args = parser.parse_args()

    robot = load_robot("so101")
    scene = Scene(
        obstacles=(
            Obstacle.box("bin", (0.08, 0.08, 0.06), (0.18, 0.16, 0.03)),
            Obstacle.cylinder("post", 0.015, 0.12, (0.20, -0.14, 0.06)),
        )
    )
    sm = build_scene(robot, scene)
    q_goal = solve_ik(robot, GRASP, AXIS, exact_position=True).q
    task = GraspTask(GRASP, AXIS, pre_grasp_distance=0.05)
    with_ca = PlannerSettings(rate_hz=30.0, approach_duration=2.0)
    without_ca = PlannerSettings(rate_hz=30.0, approach_duration=2.0, collision_avoidance=False)

    med, best, cpu, out = _interleaved(
        {
            "plan": lambda: plan_trajectory(sm, task, q_goal=q_goal, settings=with_ca),
            "plan_free": lambda: plan_trajectory(sm, task, q_goal=q_goal, settings=without_ca),
            "total": lambda: replay(sm, plan_trajectory(sm, task, q_goal=q_goal, settings=with_ca)),
        },
        args.repeats,
    )
    traj, traj_free = out["plan"], out["plan_free"]
    med_r, best_r, cpu_r, out_r = _interleaved({"replay": lambda: replay(sm, traj)}, args.repeats)
    med.update(med_r)
    best.update(best_r)
    cpu.update(cpu_r)
    report = out_r["replay"]
    steps = {"ca": [], "free": []}
    for _ in range(5):  # interleaved blocks of 60 steps each
        steps["ca"].append(_step_cost(sm, with_ca, q_goal, 60))
        steps["free"].append(_step_cost(sm, without_ca, q_goal, 60))
    step_ca, step_free = statistics.median(steps["ca"]), statistics.median(steps["free"])
    t_plan, t_plan_free, t_replay, t_total = (
        med[k] for k in ("plan", "plan_free", "replay", "total")
    )
    approach = traj.phase("approach")

    rows = [
        ("plan (transfer + 2 s approach), collision avoidance", t_plan),
        ("plan, no collision avoidance", t_plan_free),
        ("validate (replay)", t_replay),
        ("plan + validate", t_total),
        ("one mink step, collision avoidance", step_ca),
        ("one mink step, no collision avoidance", step_free),
    ]
    print(
        f"trajectory benchmark: so101, {len(traj.q)} samples at 30 Hz "
        f"({traj.duration:.2f} s; approach {approach.stop - approach.start} steps), "
        f"{traj.stats.mink_steps} mink steps, median of {args.repeats}"
    )
    keys = ["plan", "plan_free", "replay", "total", None, None]
    print(f"  {'':<55s} {'median':>8s}    {'best':>8s}    {'cpu':>8s}")
    for (label, t), k in zip(rows, keys, strict=True):
        tail = f" {best[k] * 1e3:8.3f} ms {cpu[k] * 1e3:8.3f} ms" if k is not None else ""
        print(f"  {label:<55s} {t * 1e3:8.3f} ms{tail}")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"  collision avoidance costs x{step_ca / step_free:.2f} per mink step; plan + validate "
        f"{'meets' if t_total < TARGET_S else 'misses'} the {TARGET_S * 1e3:.0f} ms target "
        f"(wall median; CPU median {cpu['total'] * 1e3:.1f} ms; load average {load:.1f} "
        f"on {os.cpu_count()} cores)"
    )
    print(
        f"  replay: {report.status}, lateral {report.approach_max_lateral_deviation_m * 1e3:.4f} mm, "
        f"axis (last 2 cm) {report.approach_near_max_axis_deviation_deg:.5f} deg, "
        f"clearance {report.min_clearance_m * 1e3:.2f} mm ({report.min_clearance.object}), "
        f"speed ratio {report.max_speed_ratio:.3f}"
    )
    print(
        json.dumps(
            {
                "benchmark": "trajectory",
                "robot": "so101",
                "machine": platform.machine(),
                "python": platform.python_version(),
                "samples": len(traj.q),
                "duration_s": traj.duration,
                "approach_s": traj.stats.approach_duration,
                "mink_steps": traj.stats.mink_steps,
                "plan_ms": t_plan * 1e3,
                "plan_no_collision_ms": t_plan_free * 1e3,
                "validate_ms": t_replay * 1e3,
                "plan_and_validate_ms": t_total * 1e3,
                "plan_and_validate_best_ms": best["total"] * 1e3,
                "plan_and_validate_cpu_ms": cpu["total"] * 1e3,
                "load_average": load,
                "target_ms": TARGET_S * 1e3,
                "meets_target": t_total < TARGET_S,
                "mink_step_ms": step_ca * 1e3,
                "mink_step_no_collision_ms": step_free * 1e3,
                "collision_step_ratio": step_ca / step_free,
                "replay_status": report.status,
                "lateral_deviation_mm": report.approach_max_lateral_deviation_m * 1e3,
                "axis_deviation_last_2cm_deg": report.approach_near_max_axis_deviation_deg,
                "min_clearance_mm": report.min_clearance_m * 1e3,
                "max_speed_ratio": report.max_speed_ratio,
                "no_collision_plan_clearance_mm": replay(sm, traj_free).min_clearance_m * 1e3,
            }
        )
    )


if __name__ == "__main__":
    main()
