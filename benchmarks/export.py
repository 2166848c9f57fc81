"""Plan export cost: a 10 s plan at 30 fps as a LeRobot v3.0 dataset, against the other ways
out, in the same run.

The plan is the SO-101's radial grasp at (0.30, 0, 0.15) m along +x with a retreat, its
dwell at the grasp stretched so that the whole plan lasts 10 s (301 frames at 30 fps).
Planned once, outside the timing. Timed (median of ``--repeats`` runs, the candidates in
turn in every repeat):

- dataset: :func:`planner.trajectory.tabulate` (resampling, MuJoCo tool poses, the
  gripper) and :func:`planner.trajectory.export.write_lerobot` (the dataset folder with
  pyarrow: data, episodes, tasks, info, stats; built beside the target, moved into place);
- csv: ``tabulate`` and :func:`planner.trajectory.write_trajectory` to a CSV file;
- lerobot: lerobot's own ``LeRobotDataset.create`` + ``add_frame`` per frame +
  ``save_episode`` + ``finalize`` on the same frames, where lerobot is importable (it needs
  torch; otherwise the row says so).

Target: the dataset export under 100 ms. Absolute times on shared machines are noise; the
ratios are the result.

    python benchmarks/export.py [--repeats 21]

Prints a table, then one JSON line with the figures.
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from planner import load_robot
from planner.ik import solve_ik
from planner.trajectory import (
    GraspTask,
    GripperPlan,
    PlannerSettings,
    Scene,
    build_scene,
    lerobot_names,
    plan_trajectory,
    tabulate,
    write_lerobot,
    write_trajectory,
)

TARGET_S = 0.100
PLAN_S = 10.0
FPS = 30
GRASP = np.array([0.30, 0.0, 0.15])
AXIS = np.array([1.0, 0.0, 0.0])


def _plan():
    robot = load_robot("so101")
    sm = build_scene(robot, Scene())
    q_goal = solve_ik(robot, GRASP, AXIS, exact_position=True).q
    task = GraspTask(GRASP, AXIS, 0.05, retreat_distance=0.05)
    short = plan_trajectory(sm, task, q_goal=q_goal, settings=PlannerSettings(dwell=0.5))
    dwell = 0.5 + PLAN_S - short.duration
    traj = plan_trajectory(sm, task, q_goal=q_goal, settings=PlannerSettings(dwell=dwell))
    return sm, traj


def _lerobot_writer():
    try:
        from lerobot.datasets.lerobot_dataset import LeRobotDataset
    except ImportError:
        return None
    return LeRobotDataset


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=21)
    args = ap.parse_args(argv)

    sm, traj = _plan()
    gripper = GripperPlan("grasp")
    table = tabulate(sm, traj, FPS, gripper)
    frames = len(table.timestamp)
    names = lerobot_names(table)
    LeRobotDataset = _lerobot_writer()

    with tempfile.TemporaryDirectory(prefix="planner-export-bench-") as tmp:
        tmp = Path(tmp)

        def dataset():
            shutil.rmtree(tmp / "ds", ignore_errors=True)
            t = tabulate(sm, traj, FPS, gripper)
            return write_lerobot([(t, "pick the part")], tmp / "ds")

        def csv():
            t = tabulate(sm, traj, FPS, gripper)
            return write_trajectory(t, tmp / "a.csv", force=True)

        def lerobot():
            shutil.rmtree(tmp / "lr", ignore_errors=True)
            t = tabulate(sm, traj, FPS, gripper)
            vec = {"dtype": "float32", "shape": (len(names),), "names": names}
            ds = LeRobotDataset.create(
                "local/bench",
                fps=FPS,
                features={"action": vec, "observation.state": vec},
                robot_type="so_follower",
                root=tmp / "lr",
                use_videos=False,
            )
            values = t.action.astype(np.float32)
            for row in values:
                ds.add_frame({"action": row, "observation.state": row, "task": "pick the part"})
            ds.save_episode()
            ds.finalize()

        fns = {"dataset": dataset, "csv": csv}
        if LeRobotDataset is not None:
            fns["lerobot"] = lerobot
        for fn in fns.values():  # warm-up: imports, first parquet write
            fn()
        times: dict[str, list[float]] = {k: [] for k in fns}
        for _ in range(args.repeats):
            for k, fn in fns.items():
                t0 = time.perf_counter()
                fn()
                times[k].append(time.perf_counter() - t0)
        size_kb = sum(p.stat().st_size for p in (tmp / "ds").rglob("*") if p.is_file()) / 1e3
    med = {k: statistics.median(v) for k, v in times.items()}
    t0 = time.perf_counter()
    tabulate(sm, traj, FPS, gripper)
    tab_s = time.perf_counter() - t0

    print(
        f"plan: {traj.duration:.2f} s, {frames} frames at {FPS} fps ({len(names)} values a frame)"
    )
    print(f"dataset (tabulate + write_lerobot)  {med['dataset'] * 1e3:8.2f} ms  ({size_kb:.0f} kB)")
    print(f"csv (tabulate + write_trajectory)   {med['csv'] * 1e3:8.2f} ms")
    print(f"tabulate alone                      {tab_s * 1e3:8.2f} ms")
    if "lerobot" in med:
        print(
            f"lerobot LeRobotDataset (create, add_frame x{frames}, save_episode) "
            f"{med['lerobot'] * 1e3:8.2f} ms  ({med['lerobot'] / med['dataset']:.1f}x the dataset export)"
        )
    else:
        print("lerobot: not installed (it needs torch); no comparison in this run")
    verdict = "meets" if med["dataset"] < TARGET_S else "MISSES"
    print(
        f"target: a {PLAN_S:g} s plan at {FPS} fps as a dataset under {TARGET_S * 1e3:g} ms: {verdict}"
    )
    result = {
        "benchmark": "export",
        "python": platform.python_version(),
        "plan_s": round(traj.duration, 4),
        "frames": frames,
        "repeats": args.repeats,
        "dataset_ms": round(med["dataset"] * 1e3, 3),
        "csv_ms": round(med["csv"] * 1e3, 3),
        "dataset_kb": round(size_kb, 1),
        "dataset_vs_csv": round(med["dataset"] / med["csv"], 2),
        "lerobot_ms": round(med["lerobot"] * 1e3, 3) if "lerobot" in med else None,
        "lerobot_vs_dataset": round(med["lerobot"] / med["dataset"], 2)
        if "lerobot" in med
        else None,
        "target_ms": TARGET_S * 1e3,
        "meets_target": bool(med["dataset"] < TARGET_S),
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
