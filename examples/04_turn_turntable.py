"""Turn a turntable: the angle that makes a sideways grasp possible.

A mug stands on a turntable with its handle pointing sideways
(``problems/fix_turntable_mug_sideways.toml``): reaching into the handle is a tangential
approach, which the arm cannot make. Turning the table turns the handle; each target
condition is a sinusoid in the angle, so the angles that work are intervals, found in
closed form and checked with exact IK. ``choose_turntable_angle`` returns the working
angle nearest the current one, as ``planner place`` prints it.

Run it from anywhere:

    python examples/04_turn_turntable.py
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

from planner import load_problem
from planner.placement import choose_turntable_angle

PROBLEM = Path(__file__).resolve().parent.parent / "problems" / "fix_turntable_mug_sideways.toml"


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
    result = choose_turntable_angle(problem)
    say(f"{PROBLEM.name}: status {result.status}")
    if result.angle_deg is None:
        say(f"   no angle: {result.reason}")
        return
    spans = ", ".join(f"{a:.1f}..{b:.1f}" for a, b in result.intervals_deg)
    say(
        f"   turn the turntable from {result.current_deg:.1f} deg to {result.angle_deg:.1f} deg "
        f"(angles that work: {spans} deg)"
    )
    for before, after in zip(result.before, result.targets, strict=True):
        say(
            f"   {after.name}: approach error {math.degrees(before.approach_error_rad):.2f} deg "
            f"-> {math.degrees(after.approach_error_rad):.3f} deg, within tolerance: "
            f"{after.within_tolerance}"
        )


if __name__ == "__main__":
    main()
