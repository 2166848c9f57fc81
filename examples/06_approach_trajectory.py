"""Plan and export an approach trajectory: from home to the grasp, straight along the axis.

For the cube of ``problems/pick_cube_into_bin.toml`` this plans the motion the way
``planner trajectory`` does: mink in MuJoCo from the home pose to a pre-grasp point 20 mm
back along the approach axis, then straight in to the exact-IK grasp, with joint, speed
and collision limits; the gripper closes at the grasp. The plan is replayed in MuJoCo and
measured independently of the planner, then written, into a temporary folder, as a CSV
file with LeRobot's action names and as a LeRobot v3.0 dataset that ``lerobot-replay``
can play on the arm.

Run it from anywhere:

    python examples/06_approach_trajectory.py
"""

from __future__ import annotations

import tempfile
import textwrap
from pathlib import Path

from planner import load_problem
from planner.trajectory import (
    PlannerSettings,
    build_scene,
    plan_trajectory,
    replay,
    request_from_problem,
    tabulate,
    write_lerobot,
    write_trajectory,
)

PROBLEM = Path(__file__).resolve().parent.parent / "problems" / "pick_cube_into_bin.toml"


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


def main() -> None:
    problem = load_problem(PROBLEM)
    request = request_from_problem(problem, "grasp_cube", pre_grasp_distance=0.02)
    scene = build_scene(request.robot, request.scene)
    traj = plan_trajectory(
        scene,
        request.task,
        q_goal=request.q_goal,
        settings=PlannerSettings(dwell=request.gripper.dwell_s),
    )
    report = replay(scene, traj)
    table = tabulate(scene, traj, 30.0, request.gripper)
    duration = table.timestamp[-1] - table.timestamp[0]
    say(
        f"{PROBLEM.name}: target {request.target.name}, {len(table.timestamp)} frames at 30 fps "
        f"({duration:.2f} s); replay {report.status}"
    )
    say(
        f"   on the approach line within {report.approach_max_lateral_deviation_m * 1000:.3f} mm; "
        f"final position error {report.final_position_error_m * 1000:.3f} mm, approach axis "
        f"{report.final_axis_error_deg:.3f} deg off; clearance to the scene >= "
        f"{report.min_clearance_m * 1000:.1f} mm"
    )
    with tempfile.TemporaryDirectory() as tmp:
        csv = write_trajectory(table, Path(tmp) / "approach.csv")
        header = csv.read_text().splitlines()[0]
        say(f"   {csv.name}: columns {', '.join(header.split(','))}")
        root = write_lerobot([(table, request.task_text)], Path(tmp) / "pick_plan")
        files = sorted(p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file())
        say(f"   LeRobot dataset {root.name}/: {', '.join(files)}")


if __name__ == "__main__":
    main()
