"""Forward-kinematics throughput: the planner's batched numpy FK against a plain
per-configuration loop of 4x4 products and against MuJoCo's ``mj_kinematics`` in a loop.

All three run in the same process on the same random configurations, on one thread (BLAS
pools sized to one before numpy is imported; ``--core N`` also pins the process to one
CPU), and are checked to agree before they are timed. Each rate is the best of several
runs, the least disturbed one.
Absolute rates on shared machines are noise; the ratios are the result. The target for the
batched FK is 1,000,000 configurations per second on one core.

    python benchmarks/fk.py [--robot so101] [--n 100000] [--loop-n 20000] [--repeats 5] [--core N]

Prints a table, then one JSON line with the figures.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy is imported, or the BLAS pool is already sized

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from planner import fk, load_robot  # noqa: E402

TARGET_PER_S = 1_000_000


def _pin_to_core(core: int | None) -> int | None:
    if core is None or not hasattr(os, "sched_setaffinity"):
        return None
    os.sched_setaffinity(0, {core})
    return core


def _best_time(fn, repeats: int) -> float:
    """Smallest wall time of ``repeats`` calls [s] (the least disturbed run)."""
    fn()  # warm-up: caches, lazy imports, first-touch allocation
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _rz(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    T = np.eye(4)
    T[0, 0], T[0, 1], T[1, 0], T[1, 1] = c, -s, s, c
    return T


def loop_numpy(A: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The plain way: one configuration at a time, a 4x4 product per joint and segment."""
    out = np.empty((q.shape[0], 4, 4))
    for k in range(q.shape[0]):
        T = A[0]
        for i in range(5):
            T = T @ _rz(q[k, i]) @ A[i + 1]
        out[k] = T
    return out


def loop_mujoco(robot, q: np.ndarray) -> np.ndarray:
    """MuJoCo's own FK (the whole model) per configuration, reading the tool site."""
    model, data = robot.model, mujoco.MjData(robot.model)
    adr = list(robot.chain.qpos_adr)
    sid = model.site(robot.tool_frame).id
    T_base_world = np.linalg.inv(robot.T_world_base)
    out = np.empty((q.shape[0], 4, 4))
    T = np.eye(4)
    for k in range(q.shape[0]):
        data.qpos[adr] = q[k]
        mujoco.mj_kinematics(model, data)
        T[:3, :3] = data.site_xmat[sid].reshape(3, 3)
        T[:3, 3] = data.site_xpos[sid]
        out[k] = T_base_world @ T
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="so101")
    parser.add_argument("--n", type=int, default=100_000, help="batch size for the batched FK")
    parser.add_argument("--loop-n", type=int, default=20_000, help="configurations per loop run")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument(
        "--core", type=int, default=None, help="also pin the process to this CPU (Linux)"
    )
    args = parser.parse_args(argv)

    core = _pin_to_core(args.core)
    robot = load_robot(args.robot)
    chain = robot.chain
    q = robot.random_configurations(args.n, seed=0)
    q_loop = q[: args.loop_n]

    # agree first (1e-10 m and 1e-10 on rotation entries), then time
    T_batch = fk(chain, q_loop)
    err_numpy = float(np.abs(loop_numpy(chain.A, q_loop) - T_batch).max())
    err_mujoco = float(np.abs(loop_mujoco(robot, q_loop) - T_batch).max())
    if max(err_numpy, err_mujoco) > 1e-10:
        raise SystemExit(f"backends disagree: numpy loop {err_numpy:.2e}, MuJoCo {err_mujoco:.2e}")

    rates = {}
    rates["batched"] = args.n / _best_time(lambda: fk(chain, q), args.repeats)
    rates["numpy_loop"] = args.loop_n / _best_time(
        lambda: loop_numpy(chain.A, q_loop), max(1, args.repeats // 2)
    )
    rates["mujoco_loop"] = args.loop_n / _best_time(
        lambda: loop_mujoco(robot, q_loop), max(1, args.repeats // 2)
    )
    by_batch = {}
    for n in (100, 1_000, 10_000, 100_000, 1_000_000):
        qb = robot.random_configurations(n, seed=1)
        reps = max(3, min(50, 1_000_000 // n))
        by_batch[n] = n / _best_time(lambda qb=qb: fk(chain, qb), reps)

    rows = [
        (f"planner.kinematics.fk, batch of {args.n:,}", rates["batched"]),
        ("plain numpy loop, 4x4 products per configuration", rates["numpy_loop"]),
        ("MuJoCo mj_kinematics in a loop", rates["mujoco_loop"]),
    ]
    print(
        f"FK throughput, robot {args.robot}, one thread"
        + (f" pinned to core {core}" if core is not None else "")
        + f", {platform.processor() or platform.machine()}, numpy {np.__version__}, "
        f"mujoco {mujoco.__version__}"
    )
    print(f"{'method':<52} {'configs/s':>14} {'batched is x faster':>20}")
    for label, rate in rows:
        print(f"{label:<52} {rate:>14,.0f} {rates['batched'] / rate:>20.1f}")
    print("batched FK by batch size:")
    for n, rate in by_batch.items():
        print(f"  {n:>9,} configurations {rate:>14,.0f} /s")
    verdict = "meets" if rates["batched"] >= TARGET_PER_S else "MISSES"
    print(f"target {TARGET_PER_S:,} configurations/s on one core: {verdict}")
    print(f"agreement with the batched FK: numpy loop {err_numpy:.1e}, MuJoCo {err_mujoco:.1e}")

    result = {
        "benchmark": "fk",
        "robot": args.robot,
        "threads": 1,
        "core": core,
        "batch_size": args.n,
        "batched_per_s": round(rates["batched"]),
        "numpy_loop_per_s": round(rates["numpy_loop"]),
        "mujoco_loop_per_s": round(rates["mujoco_loop"]),
        "batched_vs_numpy_loop": round(rates["batched"] / rates["numpy_loop"], 2),
        "batched_vs_mujoco_loop": round(rates["batched"] / rates["mujoco_loop"], 2),
        "batched_per_s_by_batch_size": {str(n): round(r) for n, r in by_batch.items()},
        "target_per_s": TARGET_PER_S,
        "meets_target": bool(rates["batched"] >= TARGET_PER_S),
        "max_abs_diff_numpy_loop": err_numpy,
        "max_abs_diff_mujoco": err_mujoco,
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
