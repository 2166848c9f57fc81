"""Demonstration diagnosis throughput, FK part: read a recorded LeRobot dataset and run
forward kinematics over every frame.

A dataset of at least 1,000,000 frames is written into a temporary folder in LeRobot's
v3.0 layout (with the test helper ``tests/lerobot_data.py``: smooth joint trajectories in
LeRobot degrees, float32, as LeRobot records them). Then, each timed apart:

- read: ``planner.lerobot.read_dataset`` (parquet files -> per-episode radians, with the
  name mapping, NaN check and unit conversion), and the bare ``pyarrow`` read inside it;
- FK: ``planner.lerobot.tool_track`` over all frames (batched numpy FK, one thread per
  core), and the same FK on one thread;
- the usual alternative: MuJoCo's ``mj_kinematics`` frame by frame (on a subsample, it is
  slow), checked to agree with the batched FK;
- the whole diagnosis (``planner.lerobot.diagnosis.diagnose_dataset``: FK, grasp moments, errors,
  verdicts, and the exact-IK optimum at the task point) for one target.

- ``diagnose --rrd``: reading ``--rrd-frames`` frames of it (whole episodes), the
  diagnosis and the rerun recording (:func:`planner.recording.record_diagnosis`: the arm,
  the errors over time, the axes at every grasp), where rerun-sdk is installed.

- many small files: ``planner diagnose`` (a subprocess each: wall and CPU time, peak RSS,
  its ``read_time_ms``) on a v2.1 dataset of ``--files`` episodes of ``--file-frames``
  frames, one parquet file each as lerobot 0.3 writes them: the whole dataset (at most
  :data:`~planner.lerobot.dataset.MAX_FILES_READ` files are read at once; beyond it the
  one-line refusal is timed, then the first that many episodes) and ``--episodes 0-10``
  (only those episodes' files are opened).

Targets: at least 1,000,000 frames per second of FK; ``diagnose --rrd`` on 100,000 frames
under 5 s; a dataset of ``MAX_FILES_READ`` small files diagnosed in under 15 s. Absolute
rates on shared machines are noise; the ratios are the result.

    python benchmarks/diagnose.py [--robot so101] [--frames 1000000] [--episodes 1000]
                                  [--repeats 3] [--workers N] [--loop-n 20000]
                                  [--rrd-frames 100000] [--files 10000] [--file-frames 3]
                                  [--part all|fk|files]

Prints a table, then one JSON line with the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))  # the dataset-writing helper

from lerobot_data import smooth_random_episodes, write_dataset  # noqa: E402

from planner import load_robot  # noqa: E402
from planner.approach import ApproachSet  # noqa: E402
from planner.lerobot import read_dataset, tool_track  # noqa: E402
from planner.lerobot.batch_fk import default_workers  # noqa: E402
from planner.lerobot.dataset import MAX_FILES_READ  # noqa: E402
from planner.lerobot.diagnosis import diagnose_dataset  # noqa: E402

TARGET_PER_S = 1_000_000
RRD_TARGET_S = 5.0
FILES_TARGET_S = 15.0
TASK = HERE.parent / "problems" / "mug_handle_sideways.toml"  # an SO-101 task


_CHILD = """
import sys
from planner.cli import main
try:
    code = main(sys.argv[1:])
finally:
    try:  # this process's own peak (ru_maxrss would count the parent it was forked from)
        hwm = [l for l in open("/proc/self/status") if l.startswith("VmHWM:")][0].split()[1]
    except (OSError, IndexError):
        import resource
        hwm = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    sys.stderr.write(f"\\npeak-rss-kb {hwm}\\n")
sys.exit(code)
"""


def _run_diagnose(root: Path, extra: list[str]) -> dict:
    """``planner diagnose`` in a subprocess: status, wall and CPU time, peak RSS (its
    own, VmHWM), and its read_time_ms (or its one-line error)."""
    cmd = [sys.executable, "-c", _CHILD, "diagnose", str(root), "--task", str(TASK)]
    cmd += ["--units", "degrees", "--json", *extra]
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        t = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=out, stderr=err, text=True)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        stdout, stderr = out.read(), err.read()
    lines = [line for line in stderr.splitlines() if line.strip()]
    peak = [line for line in lines if line.startswith("peak-rss-kb ")]
    lines = [line for line in lines if not line.startswith("peak-rss-kb ")]
    result = {
        "args": extra,
        "status": proc.returncode,
        "wall_s": round(wall, 3),
        "cpu_s": round(usage.ru_utime + usage.ru_stime, 3),
        "peak_rss_mb": round(int(peak[-1].split()[1]) / 1024, 1) if peak else None,
    }
    if proc.returncode == 0:
        j = json.loads(stdout)
        result["read_time_ms"] = j["read_time_ms"]
        result["diagnose_time_ms"] = j["diagnose_time_ms"]
        result["episodes"] = j["summary"]["episodes"]
    else:
        result["error"] = lines[-1][:300] if lines else ""
    return result


def _many_files(robot, n_files: int, frames: int, tmp: Path) -> dict:
    """``planner diagnose`` on a v2.1 dataset of ``n_files`` episodes of ``frames``
    frames, one file each: the whole of it (or its refusal and its first
    MAX_FILES_READ episodes) and --episodes 0-10."""
    t0 = time.perf_counter()
    episodes = smooth_random_episodes(robot, n_files, frames, seed=1)
    root = write_dataset(tmp / "many", robot, episodes, layout="v2.1")
    write_s = time.perf_counter() - t0
    runs = [_run_diagnose(root, [])]
    if n_files > MAX_FILES_READ:
        runs.append(_run_diagnose(root, ["--episodes", f"0-{MAX_FILES_READ - 1}"]))
    runs.append(_run_diagnose(root, ["--episodes", "0-10"]))
    return {"files": n_files, "frames_per_file": frames, "write_s": round(write_s, 2), "runs": runs}


def _rrd(robot, root: Path, per_episode: int, frames: int, path: Path) -> dict | None:
    """Read ``frames`` frames (whole episodes), diagnose them and write the recording."""
    try:
        import rerun  # noqa: F401
    except ImportError:
        return None
    from planner.recording import record_diagnosis

    t0 = time.perf_counter()
    ds = read_dataset(root, robot, episodes=range(-(-frames // per_episode)))
    t1 = time.perf_counter()
    target = robot.fk_position_axis(ds.q[ds.n_frames // 2])
    diag = diagnose_dataset(robot, ds, target[0], ApproachSet.free_roll(target[1]), 5.0, 5.0)
    t2 = time.perf_counter()
    record_diagnosis(path, robot, ds, diag)
    t3 = time.perf_counter()
    return {
        "frames": ds.n_frames,
        "episodes": len(ds.episodes),
        "read_s": round(t1 - t0, 4),
        "diagnose_s": round(t2 - t1, 4),
        "record_s": round(t3 - t2, 4),
        "total_s": round(t3 - t0, 4),
        "mb": round(path.stat().st_size / 1e6, 2),
    }


def _best(fn, repeats: int):
    times, out = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def _mujoco_loop(robot, q: np.ndarray) -> np.ndarray:
    """Tool-point positions in the base frame, one mj_kinematics call per frame."""
    model = robot.model
    data = mujoco.MjData(model)
    adr = np.asarray(robot.chain.qpos_adr)
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, robot.tool_frame)
    bid = -1 if sid >= 0 else model.body(robot.tool_frame).id
    out = np.empty((q.shape[0], 3))
    for i in range(q.shape[0]):
        data.qpos[adr] = q[i]
        mujoco.mj_kinematics(model, data)
        out[i] = data.site_xpos[sid] if sid >= 0 else data.xpos[bid]
    T_base_world = np.linalg.inv(robot.T_world_base)
    return out @ T_base_world[:3, :3].T + T_base_world[:3, 3]


def _fk_part(args, robot) -> dict:
    """The read, FK, diagnosis and --rrd figures on ``--frames`` frames (printed)."""
    per_episode = -(-args.frames // args.episodes)
    workers = args.workers or default_workers()
    with tempfile.TemporaryDirectory(prefix="planner-diagnose-bench-") as tmp:
        t0 = time.perf_counter()
        episodes = smooth_random_episodes(robot, args.episodes, per_episode, seed=0)
        root = write_dataset(Path(tmp) / "ds", robot, episodes, frames_per_file=250_000)
        write_s = time.perf_counter() - t0
        n_files = len(list((root / "data").glob("chunk-*/file-*.parquet")))
        size_mb = sum(p.stat().st_size for p in (root / "data").rglob("*.parquet")) / 1e6

        import pyarrow.parquet as pq

        files = sorted((root / "data").glob("chunk-*/file-*.parquet"))
        cols = ["observation.state", "action", "episode_index", "frame_index", "timestamp"]
        pyarrow_s, _ = _best(lambda: [pq.read_table(f, columns=cols) for f in files], args.repeats)
        read_s, ds = _best(lambda: read_dataset(root, robot), args.repeats)
        rrd = _rrd(robot, root, per_episode, args.rrd_frames, Path(tmp) / "d.rrd")
    n = ds.n_frames
    q = ds.q
    src = np.concatenate([e.q for e in episodes])
    max_q_err = float(np.abs(q - src).max())  # float32 storage of degrees

    fk_s, (pos, axis) = _best(lambda: tool_track(robot, q, workers=workers), args.repeats)
    fk1_s, (pos1, _) = _best(lambda: tool_track(robot, q, workers=1), args.repeats)
    sub = np.linspace(0, n - 1, min(args.loop_n, n)).astype(int)
    loop_s, pos_mj = _best(lambda: _mujoco_loop(robot, q[sub]), 1)
    err_mujoco = float(np.abs(pos_mj - pos[sub]).max())
    target = pos[n // 2]
    aset = ApproachSet.free_roll(axis[n // 2])
    diag_s, diag = _best(
        lambda: diagnose_dataset(robot, ds, target, aset, 5.0, 5.0, workers=workers), 1
    )
    err_threads = float(np.abs(pos1 - pos).max())

    fk_rate = n / fk_s
    fk1_rate = n / fk1_s
    loop_rate = sub.size / loop_s
    read_rate = n / read_s
    print(
        f"dataset: {n:,} frames in {len(ds.episodes):,} episodes, {n_files} parquet files, "
        f"{size_mb:.1f} MB (written in {write_s:.2f} s)"
    )
    print(
        f"read_dataset            {read_s:8.3f} s  {read_rate:>14,.0f} frames/s "
        f"(pyarrow read alone {pyarrow_s:.3f} s)"
    )
    print(f"FK, {workers} threads           {fk_s:8.3f} s  {fk_rate:>14,.0f} frames/s")
    print(f"FK, 1 thread            {fk1_s:8.3f} s  {fk1_rate:>14,.0f} frames/s")
    print(
        f"diagnose_dataset        {diag_s:8.3f} s  {n / diag_s:>14,.0f} frames/s "
        f"({len(diag.episodes):,} episodes, one target)"
    )
    print(f"MuJoCo loop ({sub.size:,})   {loop_s:8.3f} s  {loop_rate:>14,.0f} frames/s")
    verdict = "meets" if fk_rate >= TARGET_PER_S else "MISSES"
    print(
        f"target {TARGET_PER_S:,} frames/s of FK: {verdict}; "
        f"read + FK {read_s + fk_s:.3f} s for {n:,} frames"
    )
    print(
        f"agreement: MuJoCo {err_mujoco:.1e} m, 1 vs {workers} threads {err_threads:.1e} m, "
        f"joint angles after float32 storage {max_q_err:.1e} rad"
    )
    if rrd is None:
        print("diagnose --rrd: rerun-sdk is not installed; not measured")
    else:
        verdict_rrd = "meets" if rrd["total_s"] < RRD_TARGET_S else "MISSES"
        print(
            f"diagnose --rrd on {rrd['frames']:,} frames: read {rrd['read_s']:.3f} s, diagnose "
            f"{rrd['diagnose_s']:.3f} s, recording {rrd['record_s']:.3f} s ({rrd['mb']:.1f} MB); "
            f"total {rrd['total_s']:.3f} s, target {RRD_TARGET_S:g} s: {verdict_rrd}"
        )

    result = {
        "benchmark": "diagnose_fk",
        "robot": args.robot,
        "python": platform.python_version(),
        "frames": n,
        "episodes": len(ds.episodes),
        "parquet_files": n_files,
        "parquet_mb": round(size_mb, 1),
        "workers": workers,
        "read_s": round(read_s, 4),
        "pyarrow_read_s": round(pyarrow_s, 4),
        "read_frames_per_s": round(read_rate),
        "fk_s": round(fk_s, 4),
        "fk_frames_per_s": round(fk_rate),
        "fk_1_thread_s": round(fk1_s, 4),
        "fk_1_thread_frames_per_s": round(fk1_rate),
        "diagnose_s": round(diag_s, 4),
        "diagnose_frames_per_s": round(n / diag_s),
        "mujoco_loop_frames": int(sub.size),
        "mujoco_loop_frames_per_s": round(loop_rate),
        "fk_vs_mujoco_loop": round(fk_rate / loop_rate, 1),
        "read_plus_fk_s": round(read_s + fk_s, 4),
        "target_fk_frames_per_s": TARGET_PER_S,
        "meets_target": bool(fk_rate >= TARGET_PER_S),
        "max_abs_diff_mujoco_m": err_mujoco,
        "max_abs_diff_threads_m": err_threads,
        "max_abs_q_error_float32_rad": max_q_err,
        "rrd": rrd,
        "rrd_target_s": RRD_TARGET_S,
        "rrd_meets_target": None if rrd is None else bool(rrd["total_s"] < RRD_TARGET_S),
    }
    return result


def _files_part(args, robot) -> dict:
    """The many-small-files figures (printed)."""
    with tempfile.TemporaryDirectory(prefix="planner-diagnose-files-") as tmp:
        many = _many_files(robot, args.files, args.file_frames, Path(tmp))
    print(
        f"many small files: {many['files']:,} episodes of {many['frames_per_file']} frames, "
        f"one v2.1 file each (written in {many['write_s']:.1f} s); at most "
        f"{MAX_FILES_READ:,} files read at once"
    )
    for run in many["runs"]:
        what = " ".join(run["args"]) or "all episodes"
        if run["status"] == 0:
            detail = (
                f"read {run['read_time_ms'] / 1000:.2f} s, diagnose "
                f"{run['diagnose_time_ms'] / 1000:.2f} s, {run['episodes']:,} episodes"
            )
        else:
            detail = f"status {run['status']}: {run['error']}"
        print(
            f"  diagnose {what:22s} wall {run['wall_s']:7.2f} s  CPU {run['cpu_s']:7.2f} s  "
            f"peak RSS {run['peak_rss_mb'] or 0:6.0f} MB  ({detail})"
        )
    whole = next((r for r in many["runs"] if r["status"] == 0), None)
    many["max_files_read"] = MAX_FILES_READ
    many["target_s"] = FILES_TARGET_S
    many["meets_target"] = bool(whole is not None and whole["wall_s"] < FILES_TARGET_S)
    print(
        f"target: {FILES_TARGET_S:g} s for the files read at once: "
        f"{'meets' if many['meets_target'] else 'MISSES'}"
    )
    return many


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="so101")
    ap.add_argument("--frames", type=int, default=1_000_000)
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--loop-n", type=int, default=20_000)
    ap.add_argument("--rrd-frames", type=int, default=100_000)
    ap.add_argument("--files", type=int, default=MAX_FILES_READ)
    ap.add_argument("--file-frames", type=int, default=3)
    ap.add_argument("--part", choices=("all", "fk", "files"), default="all")
    args = ap.parse_args(argv)

    robot = load_robot(args.robot)
    result: dict = {"benchmark": "diagnose_fk", "robot": args.robot}
    if args.part in ("all", "fk"):
        result.update(_fk_part(args, robot))
    if args.part in ("all", "files") and args.files > 0:
        if args.robot != "so101":
            print("many small files: measured on so101 only (its task file)")
        else:
            result["many_files"] = _files_part(args, robot)
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
