"""Start-up of the ``planner`` command: how long a user waits for a short answer.

Times, in one run on one machine, the commands a new user types first, each as a fresh
process (``python -m planner ...``, the interpreter running this script):

- ``planner --help``;
- ``planner ik`` for one point;
- ``planner check`` on one shipped problem file;
- ``planner trajectory`` on a shipped problem file;

against the baseline ``python -c "import numpy, mujoco"`` (the two libraries every
command but --help needs), timed the same way in the same run. Each figure is the median
of --runs warm runs (one untimed run first fills the compiled-kernel cache and the disk
cache). Absolute times on a shared machine are noise; the ratio to the baseline is what
compares between runs and machines. The targets (absolute, on an idle machine): --help
under 0.3 s, ik and check under 1.0 s, trajectory under 2 s; each is also given as a
multiple of the baseline measured when they were set (0.45 s on the development machine),
which is what "meets" is judged on.

    python benchmarks/cli.py [--runs 5]

Prints a table, then one JSON line with the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import statistics
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
PY = sys.executable

BASELINE = [PY, "-c", "import numpy, mujoco"]
BASELINE_REF_S = 0.45
"""The baseline on the machine the targets were set on [s]: the targets' ratios are the
targets divided by this."""

COMMANDS = {
    "--help": (["--help"], 0.3),
    "ik": (["ik", "--robot", "so101", "--target", "0.3388", "0", "0.15", "--approach",
            "0.866", "0.5", "0"], 1.0),
    "check": (["check", "problems/usb_socket_facing_arm.toml"], 1.0),
    "trajectory": (["trajectory", "problems/pick_cube_into_bin.toml"], 2.0),
}


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env["COLUMNS"] = "100"
    return env


def _time(cmd: list[str]) -> float:
    """Wall time of one run of ``cmd`` [s]; a run that fails stops the benchmark."""
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=ROOT, env=_env(), capture_output=True, text=True)
    elapsed = time.perf_counter() - t0
    if done.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(cmd)}: exit {done.returncode}\n{done.stderr[-2000:]}")
    return elapsed


def _median(cmd: list[str], runs: int) -> float:
    _time(cmd)  # warm: the kernel cache, the disk cache
    return statistics.median(_time(cmd) for _ in range(runs))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5, help="timed runs per command (median)")
    args = parser.parse_args(argv)

    figures: dict[str, dict[str, float | bool]] = {}
    base = _median(BASELINE, args.runs)
    for name, (cli, target_s) in COMMANDS.items():
        t = _median([PY, "-m", "planner", *cli], args.runs)
        ratio = t / base
        target_ratio = target_s / BASELINE_REF_S
        figures[name] = {
            "median_s": round(t, 3),
            "ratio": round(ratio, 2),
            "target_s": target_s,
            "target_ratio": round(target_ratio, 2),
            "meets": ratio <= target_ratio,
        }

    print(f"baseline  python -c 'import numpy, mujoco'  {base:.3f} s (median of {args.runs})")
    print(f"{'command':<12}{'median s':>10}{'x base':>9}{'target s':>10}{'target x':>10}  meets")
    for name, f in figures.items():
        print(
            f"{name:<12}{f['median_s']:>10.3f}{f['ratio']:>9.2f}{f['target_s']:>10.1f}"
            f"{f['target_ratio']:>10.2f}  {'yes' if f['meets'] else 'no'}"
        )
    print(
        json.dumps(
            {
                "benchmark": "cli",
                "python": platform.python_version(),
                "runs": args.runs,
                "baseline_s": round(base, 3),
                "commands": figures,
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
