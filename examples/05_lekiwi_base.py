"""Plan a LeKiwi base pose: where to park so that the arm's approach becomes radial.

On LeKiwi the SO-101 arm rides a three-omniwheel base, and the base's yaw is the freedom
the arm lacks. ``problems/fix_lekiwi_wall_socket.toml`` has a USB socket in a wall off
the arm's radial line; ``place_base`` finds the base pose with the least travel that makes
the approach exact, inside the floor region and clear of keep-outs, then turns the
odometry error of the drive into the spread of the tool point and of the approach
(predicted, and by Monte Carlo), as ``planner base`` prints it.

Run it from anywhere:

    python examples/05_lekiwi_base.py
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

from planner import load_problem
from planner.placement import place_base

PROBLEM = Path(__file__).resolve().parent.parent / "problems" / "fix_lekiwi_wall_socket.toml"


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
    result = place_base(problem)
    say(f"{PROBLEM.name}: status {result.status}")
    if result.pose is None:
        say(f"   no pose: {result.reason}")
        return
    (x0, y0, yaw0), (x1, y1, yaw1) = result.current, result.pose
    say(
        f"   drive the base from ({x0:.3f}, {y0:.3f}) m, {math.degrees(yaw0):.1f} deg to "
        f"({x1:.3f}, {y1:.3f}) m, {math.degrees(yaw1):.1f} deg (travel {result.travel_m:.3f} m)"
    )
    for before, after in zip(result.before, result.targets, strict=True):
        say(
            f"   {after.name}: approach error {math.degrees(before.approach_error_rad):.2f} deg "
            f"-> {math.degrees(after.approach_error_rad):.3f} deg"
            + (
                ""
                if after.jaw_error_rad is None
                else f" (jaw line {math.degrees(after.jaw_error_rad):.3f} deg)"
            )
            + f", within tolerance: {after.within_tolerance}"
        )
    s = result.spread
    if s is not None:
        say(
            f"   after the drive: tool point RMS {s.position_rms_m * 1000:.1f} mm predicted, "
            f"{s.mc_position_rms_m * 1000:.1f} mm Monte Carlo; approach RMS "
            f"{math.degrees(s.approach_rms_rad):.2f} deg predicted"
        )


if __name__ == "__main__":
    main()
