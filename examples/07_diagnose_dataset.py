"""Diagnose a recorded dataset: which approach did the demonstrations really use?

``problems/mug_handle_sideways.toml`` asks for a sideways approach into a mug's handle,
which the arm cannot make. This example writes four demonstrations of it as a small
LeRobot v3.0 dataset (pyarrow, the ``lerobot`` extra), the way a teleoperator would
record them: three reach the handle with the nearest approach the arm can make (the
error the certificate says no demonstration can avoid), one grasps 40 mm beside it. Then
it reads the dataset back and diagnoses every episode, as ``planner diagnose`` does:
batched FK over every frame, the grasp moment, the approach used there, and a verdict
(fine, compensating or off-target).

The dataset goes into a temporary folder, or into FOLDER when one is given, to try
``planner diagnose FOLDER --task problems/mug_handle_sideways.toml`` on it. An existing
FOLDER is left as it is unless ``--force`` is given (then a dataset there is replaced;
a folder that is not a dataset never is):

    python examples/07_diagnose_dataset.py [FOLDER] [--force]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import textwrap
from pathlib import Path

import numpy as np

from planner import best_approach, load_problem, resolve_targets, robot_for
from planner.errors import PlannerError
from planner.lerobot import (
    LeRobotEpisode,
    diagnose_dataset,
    motor_names,
    read_dataset,
    write_lerobot_dataset,
)

PROBLEM = Path(__file__).resolve().parent.parent / "problems" / "mug_handle_sideways.toml"
FPS = 30


def say(text: str) -> None:
    """Print text wrapped to 80 columns, continuation lines indented under it."""
    indent = text[: len(text) - len(text.lstrip())]
    lines = textwrap.wrap(
        text.lstrip(),
        80,
        initial_indent=indent,
        subsequent_indent=indent + "  ",
        break_long_words=False,
        break_on_hyphens=False,
    )
    print("\n".join(lines))


def demonstration(q_grasp: np.ndarray, n_approach: int, rng: np.random.Generator) -> np.ndarray:
    """(K, 6) one episode in LeRobot units: the arm moves from home (every joint at
    LeRobot's 0 deg) to ``q_grasp`` [rad] in ``n_approach`` frames, then the gripper
    closes from 50 to 0 over 10 frames and holds for 10; small servo noise throughout."""
    s = np.linspace(0.0, 1.0, n_approach)
    s = s * s * (3.0 - 2.0 * s)  # smooth start and stop
    q = np.vstack([np.outer(s, q_grasp), np.repeat(q_grasp[None], 20, axis=0)])
    q_deg = np.degrees(q) + 0.05 * rng.standard_normal(q.shape)
    gripper = np.concatenate([np.full(n_approach, 50.0), np.linspace(50.0, 0.0, 10), np.zeros(10)])
    return np.column_stack([q_deg, gripper])


def write_demos(folder: Path, force: bool = False) -> Path:
    problem = load_problem(PROBLEM)
    robot = robot_for(problem)
    target = resolve_targets(problem, robot)[0]
    rng = np.random.default_rng(0)
    radial = target.point[:2] - robot.chain.A[0, :2, 3]
    radial /= np.linalg.norm(radial)
    aside = np.array([-radial[1], radial[0], 0.0]) * 0.04  # 40 mm across the radial line
    episodes = []
    for n_approach, offset in [(40, None), (33, None), (52, aside), (45, None)]:
        point = target.point if offset is None else target.point + offset
        q_grasp = best_approach(robot, point, target.approach).q  # the nearest it can make
        episodes.append(
            LeRobotEpisode(task=problem.description, action=demonstration(q_grasp, n_approach, rng))
        )
    names = [f"{m}.pos" for m in motor_names(robot)]
    return write_lerobot_dataset(
        folder, episodes, names=names, fps=FPS, robot_type="so_follower", force=force
    )


def diagnose(root: Path) -> None:
    problem = load_problem(PROBLEM)
    robot = robot_for(problem)
    target = resolve_targets(problem, robot)[0]
    dataset = read_dataset(root, robot)
    result = diagnose_dataset(
        robot, dataset, target.point, target.approach, target.tolerance_deg, target.tolerance_mm
    )
    say(
        f"{root.name}: {len(dataset.episodes)} episodes, {len(dataset.q)} frames, against "
        f"{PROBLEM.name}, target {target.name} (tolerance {target.tolerance_deg:g} deg, "
        f"{target.tolerance_mm:g} mm); the best approach there is "
        f"{result.best_error_deg:.1f} deg off"
    )
    for ep in result.episodes:
        say(
            f"   episode {ep.episode}: grasp at frame {ep.grasp_frame}, "
            f"{ep.position_error_mm:.1f} mm and {ep.approach_error_deg:.1f} deg off: {ep.verdict}"
        )
    say(f"   {result.summary}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", nargs="?", type=Path, help="where to write the dataset")
    ap.add_argument("--force", action="store_true", help="replace a dataset in FOLDER")
    args = ap.parse_args()
    try:
        if args.folder is not None:
            diagnose(write_demos(args.folder, args.force))
            return
        with tempfile.TemporaryDirectory() as tmp:
            diagnose(write_demos(Path(tmp) / "mug_sideways_demos"))
    except PlannerError as e:  # an existing folder, a file in the way: one line
        print(f"07_diagnose_dataset.py: error: {e}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
