"""The planner's exceptions: one root, one subclass per kind of failure.

Every message is one line that says what is wrong and what would be right, so the CLI can
print it as it is and exit with status 2.
"""

from __future__ import annotations

from collections.abc import Iterable

__all__ = [
    "PlannerError",
    "InputError",
    "RobotFileError",
    "UnknownRobot",
    "UnknownFrame",
    "TopologyError",
    "JointLimitError",
    "SolverError",
    "ProblemFileError",
    "OutputExistsError",
]


def _one_line(message: str) -> str:
    return " ".join(str(message).split())


class PlannerError(Exception):
    """Root of every error the planner raises on purpose."""

    def __init__(self, message: str) -> None:
        super().__init__(_one_line(message))


class InputError(PlannerError, ValueError):
    """A number, vector, name or option given by the user is invalid."""


class RobotFileError(PlannerError):
    """A robot description file is missing, unreadable or malformed."""


class UnknownRobot(PlannerError):
    """A built-in robot name that does not exist."""

    def __init__(self, name: str, known: Iterable[str]) -> None:
        self.name = name
        self.known = tuple(known)
        super().__init__(
            f"unknown robot {name!r}; built-in robots are: {', '.join(self.known)} "
            "(or give a URDF/MJCF path)"
        )


class UnknownFrame(PlannerError):
    """A tool or base frame name that is not in the model."""

    def __init__(self, name: str, known: Iterable[str], where: str = "the model") -> None:
        self.name = name
        self.known = tuple(known)
        super().__init__(
            f"unknown frame {name!r} in {where}; frames there are: "
            f"{', '.join(self.known) or '(none)'}"
        )


class TopologyError(PlannerError):
    """The kinematic chain is not the pan + parallel flex + roll arm the planner handles."""


class JointLimitError(PlannerError):
    """Joint limits or joint values that are invalid (min > max, unknown joint, outside)."""


class SolverError(PlannerError):
    """A numerical solver failed and there is no verified answer to return."""


class ProblemFileError(PlannerError, ValueError):
    """A problem (task) file is missing, malformed or invalid.

    The message is one line, ``FILE: KEY.PATH: what is wrong; what was expected``.

    Attributes:
        file: the problem file as the user named it.
        key: the key path inside it (``targets[1].approach.axis``), or "" for the file.
    """

    def __init__(self, file: str, key: str, message: str) -> None:
        self.file = str(file)
        self.key = key
        super().__init__(f"{self.file}: {key}: {message}" if key else f"{self.file}: {message}")


class OutputExistsError(InputError):
    """An output file exists already and replacing it was not asked for (``--force``)."""
