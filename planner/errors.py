"""The planner's exceptions: one root, one subclass per kind of failure.

Every message is one line that says what is wrong and what would be right, so the CLI can
print it as it is and exit with status 2.
"""

from __future__ import annotations

import os
from collections.abc import Iterable

__all__ = [
    "PlannerError",
    "InputError",
    "RobotFileError",
    "UnknownRobot",
    "UnknownFrame",
    "NoToolFrame",
    "ConventionError",
    "ToolAxisError",
    "TopologyError",
    "JointLimitError",
    "SolverError",
    "ProblemFileError",
    "OutputExistsError",
    "require_loaded",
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

    def __init__(self, name: str, known: Iterable[str], hint: str = "") -> None:
        self.name = name
        self.known = tuple(known)
        super().__init__(
            f"unknown robot {name!r}{hint}; built-in robots are: {', '.join(self.known)} "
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


class NoToolFrame(UnknownFrame):
    """No tool frame was given and the file has none of the known tool-frame names.

    Attributes:
        known: the frames (sites, then bodies) the file has.
        where: the file.
        guesses: the names that were looked for.
    """

    def __init__(self, known: Iterable[str], where: str, guesses: Iterable[str]) -> None:
        self.name = ""
        self.known = tuple(known)
        self.where = where
        self.guesses = tuple(guesses)
        PlannerError.__init__(
            self,
            f"{where}: no tool frame given, and no site or body has a known tool-frame name "
            f"({', '.join(self.guesses)}); name the one at the fingertips; frames in {where}: "
            f"{', '.join(self.known) or '(none)'}",
        )


class ConventionError(InputError):
    """A user's file and the conventions asked for it do not fit (tool axis, joint names,
    zero offsets).

    Attributes:
        option: the option that is wrong: ``tool_axis``, ``joint_names``, ``zero`` or
            ``zero_offsets_deg``.
    """

    def __init__(self, message: str, option: str) -> None:
        self.option = option
        super().__init__(message)


class ToolAxisError(ConventionError):
    """The chosen approach axis of the tool frame does not run along the wrist_roll axis,
    while another axis of that frame does.

    Attributes:
        chosen: the axis asked for (``z``...).
        suggested: the frame's axis that runs along the wrist_roll axis out of the fingers.
    """

    def __init__(self, message: str, chosen: str, suggested: str) -> None:
        self.chosen = chosen
        self.suggested = suggested
        super().__init__(message, "tool_axis")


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
    """An output file or folder exists already and replacing it was not asked for
    (``force=True``, or :func:`planner.io.replacing`).

    Attributes:
        what: what the output is ("the plot", "dataset folder").
        path: the path as given (at most 200 characters).
    """

    def __init__(self, what: str, path: str) -> None:
        self.what = what
        self.path = str(path)[:200]
        super().__init__(
            f"{what} {self.path!r} exists and is kept (replacing it was not asked for)"
        )


def require_loaded(
    value, cls: type, loader: str, *, what: str | None = None, expected: str | None = None
):
    """``value`` if it is a ``cls``, else a one-line :class:`InputError`: a name or a path
    given where a loaded object is read says to load it first with ``planner.<loader>``
    (:func:`planner.model.require_robot`, :func:`planner.problem.require_problem`).

    Args:
        what: the argument's name in the message (default: the class's, lower case).
        expected: what it must be, in words (default: "a <class>")."""
    if isinstance(value, cls):
        return value
    what = what or cls.__name__.lower()
    expected = expected or f"a {cls.__name__}"
    if isinstance(value, (str, os.PathLike)):
        shown = repr(str(value)[:80])
        raise InputError(
            f"{what} must be {expected}, got the {type(value).__name__} {shown}: load it "
            f"first, planner.{loader}({shown})"
        )
    raise InputError(f"{what} must be {expected} (planner.{loader}), got {type(value).__name__}")
