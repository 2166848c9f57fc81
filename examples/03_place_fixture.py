"""Place a fixture: where to put and how to turn a workpiece so that the task works.

The USB socket on the side wall of a hub (``problems/fix_placement_usb_side_socket.toml``)
asks for a sideways approach, which the arm cannot make: its approach always lies in the
vertical plane that shoulder_pan aims. The file lets the hub move inside a region, clear
of keep-outs, put down within a stated error. ``place_fixture`` finds the pose that makes
the approach radial (small convex programs, checked with exact IK where the target ends
up), the same answer as ``planner place``.

Run it from anywhere:

    python examples/03_place_fixture.py
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

from planner import load_problem
from planner.placement import place_fixture

PROBLEM = Path(__file__).resolve().parent.parent / "problems" / "fix_placement_usb_side_socket.toml"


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
    result = place_fixture(problem)
    say(f"{PROBLEM.name}: status {result.status}")
    if result.pose is None:
        say(f"   no pose: {result.reason}")
        return
    (x0, y0, yaw0), (x1, y1, yaw1) = result.current, result.pose
    say(
        f"   move '{result.workpiece}' from ({x0:.3f}, {y0:.3f}) m, {math.degrees(yaw0):.1f} deg "
        f"to ({x1:.3f}, {y1:.3f}) m, {math.degrees(yaw1):.1f} deg"
    )
    for before, after in zip(result.before, result.targets, strict=True):
        say(
            f"   {after.name}: approach error {math.degrees(before.approach_error_rad):.2f} deg "
            f"-> {math.degrees(after.approach_error_rad):.3f} deg, position error "
            f"{after.position_error_m * 1000:.3f} mm, within tolerance: {after.within_tolerance}"
        )


if __name__ == "__main__":
    main()
