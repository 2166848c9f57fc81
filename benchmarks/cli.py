"""Start-up of the ``planner`` command: how long a user waits for a short answer.

Times, in one run on one machine, the commands a new user types first, each as a fresh
process (``python -m planner ...``, the interpreter running this script):

- ``planner --help``;
- ``planner ik`` for one point;
- ``planner check`` on one shipped problem file;
- ``planner trajectory`` on a shipped problem file;

and the README's first command (``planner check`` on the fixture-placement file) as the
first run after an install, with numba's cache empty (``NUMBA_CACHE_DIR`` a fresh folder;
target < 30 s: it may not wait for the kernels to compile), against the baseline
``python -c "import numpy, mujoco"`` (the two libraries every
command but --help needs), timed the same way in the same run. The baseline imports mujoco
as a user's script does, GLFW and its version probe (a Python subprocess) included; the
``planner`` command turns MuJoCo's OpenGL off (it never renders with it), 0.1-0.3 s less. Each figure is the median
of --runs warm runs (one untimed run first fills the compiled-kernel cache and the disk
cache), run in rounds: each command once per round beside the baseline, and compared with
that round's baseline, so that a burst of load on a shared machine weighs on both alike.
The CPU time (user + system) of each command is given beside it: it moves less than the
wall time when other processes share the cores.

Absolute times on a shared machine are noise; the ratio to the baseline is what compares
between runs and machines. The targets are absolute, for an idle machine: --help under
0.3 s, ik and check under 1.0 s, trajectory under 2 s. "meets" judges the ratio against
the target divided by BASELINE_REF_S, an idle machine's baseline (an estimate: on the
shared two-core development machine under loads of 4 to 12 the baseline took 0.65 to 6 s).

    python benchmarks/cli.py [--runs 5]

Prints a table, then one JSON line with the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
PY = sys.executable

BASELINE = [PY, "-c", "import numpy, mujoco"]
BASELINE_REF_S = 0.45
"""[s] The baseline on an idle machine (an estimate): the targets' ratios are the targets
divided by this."""

COMMANDS = {
    "--help": (["--help"], 0.3),
    "ik": (
        [
            "ik",
            "--robot",
            "so101",
            "--target",
            "0.3388",
            "0",
            "0.15",
            "--approach",
            "0.866",
            "0.5",
            "0",
        ],
        1.0,
    ),
    "check": (["check", "problems/usb_socket_facing_arm.toml"], 1.0),
    "trajectory": (["trajectory", "problems/pick_cube_into_bin.toml"], 2.0),
}


FIRST_RUN = (["check", "problems/fix_placement_usb_side_socket.toml"], 30.0)
"""The README's first command, timed once with numba's cache empty, and its target [s]."""


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env["COLUMNS"] = "100"
    return env


def _time(cmd: list[str], **extra: str) -> tuple[float, float]:
    """Wall time and CPU time (user + system) of one run of ``cmd`` [s]; a run that fails
    stops the benchmark."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=ROOT, env=_env() | extra, capture_output=True, text=True)
    elapsed = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(cmd)}: exit {done.returncode}\n{done.stderr[-2000:]}")
    return elapsed, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5, help="timed rounds (medians)")
    args = parser.parse_args(argv)

    runs = {"baseline": BASELINE} | {
        name: [PY, "-m", "planner", *cli] for name, (cli, _) in COMMANDS.items()
    }
    with tempfile.TemporaryDirectory(prefix="planner-cold-cache-") as cold:
        first_s, first_cpu = _time([PY, "-m", "planner", *FIRST_RUN[0]], NUMBA_CACHE_DIR=cold)
    for cmd in runs.values():
        _time(cmd)  # warm: the kernel cache, the disk cache
    # in rounds, each command once per round beside the baseline, so that a burst of load
    # on a shared machine weighs on one round's commands and baseline alike
    times: dict[str, list[float]] = {name: [] for name in runs}
    cpu: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(args.runs):
        for name, cmd in runs.items():
            wall, used = _time(cmd)
            times[name].append(wall)
            cpu[name].append(used)
    base = statistics.median(times["baseline"])
    base_cpu = statistics.median(cpu["baseline"])
    figures: dict[str, dict[str, float | bool]] = {}
    for name, (_, target_s) in COMMANDS.items():
        ratio = statistics.median(
            t / b for t, b in zip(times[name], times["baseline"], strict=True)
        )
        target_ratio = target_s / BASELINE_REF_S
        figures[name] = {
            "median_s": round(statistics.median(times[name]), 3),
            "cpu_s": round(statistics.median(cpu[name]), 3),
            "ratio": round(ratio, 2),
            "target_s": target_s,
            "target_ratio": round(target_ratio, 2),
            "meets": ratio <= target_ratio,
        }

    print(
        f"baseline  python -c 'import numpy, mujoco'  {base:.3f} s, CPU {base_cpu:.3f} s "
        f"(medians of {args.runs})"
    )
    print(
        f"{'command':<12}{'median s':>9}{'CPU s':>8}{'x base':>8}{'target s':>10}{'target x':>10}  meets"
    )
    for name, f in figures.items():
        print(
            f"{name:<12}{f['median_s']:>9.3f}{f['cpu_s']:>8.3f}{f['ratio']:>8.2f}"
            f"{f['target_s']:>10.1f}{f['target_ratio']:>10.2f}  {'yes' if f['meets'] else 'no'}"
        )
    first_meets = first_s < FIRST_RUN[1]
    print(
        f"first run, numba's cache empty: planner {' '.join(FIRST_RUN[0])}  {first_s:.2f} s, "
        f"CPU {first_cpu:.2f} s (target < {FIRST_RUN[1]:.0f} s: "
        f"{'meets' if first_meets else 'misses'})"
    )
    print(
        json.dumps(
            {
                "benchmark": "cli",
                "python": platform.python_version(),
                "runs": args.runs,
                "baseline_s": round(base, 3),
                "baseline_cpu_s": round(base_cpu, 3),
                "commands": figures,
                "first_run": {
                    "command": " ".join(FIRST_RUN[0]),
                    "wall_s": round(first_s, 3),
                    "cpu_s": round(first_cpu, 3),
                    "target_s": FIRST_RUN[1],
                    "meets": first_meets,
                },
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
