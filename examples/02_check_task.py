"""Check my task: can the arm do it, how far off will it be, and why.

Two tasks from the task library in ``problems/``: plugging a USB stick into a socket that
faces the arm, and into the same socket on a side wall. For each target the planner gives
a verdict (works, marginal or impossible), the best approach error with the tool point
inside the position tolerance, a certified lower bound on the error with the tool point
exactly on the target, and the reason, the same rows as ``planner check``. Then it turns
the side-wall target round until it points along the radial line from the pan axis, and
the error goes away: the arm cannot choose the azimuth of its approach.

Run it from anywhere:

    python examples/02_check_task.py
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np

from planner import load_problem, resolve_targets, robot_for, solve_ik
from planner.verdict import check_problem, radial_direction

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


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


def check(name: str) -> None:
    for row in check_problem(PROBLEMS / name):
        v = row.verdict
        say(
            f"{name}: {row.target}: {v.verdict}, approach error "
            f"{math.degrees(v.approach_error_rad):.1f} deg at {v.position_error_m * 1000:.1f} mm "
            f"(tolerance {row.tolerance_deg:g} deg, {row.tolerance_mm:g} mm; certified >= "
            f"{math.degrees(v.lower_bound_rad):.1f} deg): {v.reason_text}"
        )
        if row.fix:
            say(f"   fix: {row.fix}")


def turn_to_radial(name: str) -> None:
    """The same point with the approach turned onto the radial line: exact."""
    problem = load_problem(PROBLEMS / name)
    robot = robot_for(problem)
    target = resolve_targets(problem, robot)[0]
    radial = radial_direction(robot, target.point)
    for label, axis in (("as required", target.approach.axis), ("turned radial", radial)):
        r = solve_ik(robot, target.point, axis, exact_position=True)
        say(
            f"{name}: {target.name} {label} (axis {np.round(axis, 3).tolist()}): approach "
            f"error {math.degrees(r.approach_error_rad):.2f} deg with the tool point on it"
        )


def main() -> None:
    check("usb_socket_facing_arm.toml")
    check("usb_socket_side_wall.toml")
    turn_to_radial("usb_socket_side_wall.toml")


if __name__ == "__main__":
    main()
