"""A demonstration dataset the tests write (it was the README's first diagnose example): the
dataset ``pick_mug_side`` and its task ``mug_side.toml`` of the ``planner diagnose``
example (a sideways approach to a mug handle, 30 deg off radial, demonstrated four times:
three compensate with the radial approach, one grasps 40 mm aside).

Written with pyarrow in LeRobot's layout (``tests/lerobot_data.py``); the joint values come
from known poses, so every run writes the same bytes.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from planner import load_robot

__all__ = ["write_mug_side_demo"]


def write_mug_side_demo(folder: Path) -> tuple[Path, Path]:
    """Write ``folder/pick_mug_side`` (a LeRobot dataset) and ``folder/mug_side.toml``;
    return both paths. Needs pyarrow."""
    from lerobot_data import (
        pan_axis_point,
        radial_axis,
        target_episodes,
        turn_about_z,
        write_dataset,
    )

    robot = load_robot("so101")
    c = pan_axis_point(robot)
    point = np.array([c[0] + 0.30, c[1], 0.15])
    radial = radial_axis(robot, point)
    required = turn_about_z(radial, 30.0)
    t = math.radians(5.0)
    tilted = np.array([radial[0] * math.cos(t), radial[1] * math.cos(t), -math.sin(t)])
    demos = [
        (radial, None, "compensating"),
        (radial, None, "compensating"),
        (None, np.array([0.0, 0.04, 0.0]), "off-target"),
        (tilted, None, "compensating"),
    ]
    episodes, _ = target_episodes(
        robot, point, required, demos, n_approach=[40, 33, 52, 45], noise_deg=0.05, seed=3
    )
    root = write_dataset(Path(folder) / "pick_mug_side", robot, episodes, frames_per_file=120)

    def vec(v):
        return "[" + ", ".join(repr(float(x)) for x in v) + "]"

    task = Path(folder) / "mug_side.toml"
    task.write_text(
        "# Pick up a mug by the handle, the handle pointing sideways (30 deg off radial)\n"
        'robot = "so101"\n\n[[targets]]\nname = "handle"\n'
        f"point = {vec(point)}\n"
        f'approach = {{ kind = "axis_free_roll", axis = {vec(required)} }}\n'
        "tolerance_deg = 3.0\ntolerance_mm = 5.0\n"
    )
    return root, task
