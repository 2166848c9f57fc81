"""The ``planner`` subcommands: name, the module under :mod:`planner.cli` that holds it,
and its one-line help.

``planner --help`` lists them from this table alone, and ``planner COMMAND`` imports only
the module that holds COMMAND (each module's imports are what its commands need: MuJoCo,
numba, CasADi, mink, cvxpy), so a short answer does not wait for libraries it does not use.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["COMMANDS", "Command", "command_help", "module_of"]


class Command(NamedTuple):
    """One subcommand.

    Attributes:
        name: what the user types (``planner NAME``).
        module: the module under :mod:`planner.cli` whose ``add_parser`` adds it.
        help: the one-line help, in ``planner --help`` and atop ``planner NAME --help``.
    """

    name: str
    module: str
    help: str


COMMANDS: tuple[Command, ...] = (
    Command(
        "describe", "describe", "measure an arm's geometry: axes, offsets, reach, the arm plane"
    ),
    Command("ik", "ik", "best joint configuration for a target point and approach axis"),
    Command("sweep", "ik", "approach error against the approach's azimuth offset from radial"),
    Command(
        "map",
        "map",
        "approach error over a grid: radius and height in the arm plane, or x and y on a desk",
    ),
    Command(
        "check",
        "check",
        "verdict per target of problem files: works, marginal or impossible, and why",
    ),
    Command("place", "place", "fixture placement and turntable angle that make every target exact"),
    Command(
        "base",
        "base",
        "LeKiwi base pose that makes every world-fixed target exact, with the odometry spread",
    ),
    Command(
        "handover",
        "handover",
        "hand-over: where a helper arm holds the part so that every target becomes exact",
    ),
    Command(
        "trajectory",
        "trajectory",
        "plan a collision-free approach trajectory for a problem file (mink in MuJoCo)",
    ),
    Command(
        "view",
        "trajectory",
        "play a problem's trajectory in MuJoCo's interactive viewer (needs a display)",
    ),
    Command("viz", "viz", "an interactive 3D page: drag a target, watch the arm and the verdict"),
    Command(
        "diagnose",
        "diagnose",
        "check recorded LeRobot demonstrations against a task's required approach",
    ),
    Command(
        "warm-up",
        "warmup",
        "compile the numerical kernels now (done once after install; later runs load them)",
    ),
)


def command_help(name: str) -> str:
    """The one-line help of command ``name``."""
    return next(c.help for c in COMMANDS if c.name == name)


def module_of(name: str) -> str | None:
    """The module under :mod:`planner.cli` that holds command ``name`` (None: no such command)."""
    return next((c.module for c in COMMANDS if c.name == name), None)
