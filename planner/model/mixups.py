"""Inputs that are easy to mix up, caught where they come in.

- **Robot names.** LeRobot calls the arms by their drivers' names (``so101_follower``,
  ``so100_follower``, ``koch_follower``, ``lekiwi``, ``lekiwi_client``) and people write
  ``SO-101``, ``so-101`` or ``SO101``: :func:`resolve_robot_name` reads each as the
  built-in robot it is, with a note saying so, and for a name that is no robot suggests
  the closest built-in.
- **Radians for degrees.** Joint values the planner reads in LeRobot degrees (joint
  limits, ``--start``) are taken to be radians when *every* value is within +-3.2
  (pi, rounded up), at least one is 0.5 or more in size, and the model's ranges of those
  joints in degrees are far wider (the widest spans over 45 deg):
  :func:`radians_hint` says so in a one-line :class:`UnitsWarning`; the values are still
  read as degrees.
- **Millimetres for metres.** A target point farther than :data:`MAX_TARGET_DISTANCE_M`
  (5 m) from the robot base is out of any of these arms' reach by a factor of ten or more,
  and is what a point in millimetres looks like: :func:`millimetres_hint` words the error.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Sequence

__all__ = [
    "MAX_TARGET_DISTANCE_M",
    "RADIANS_BOUND",
    "ROBOT_ALIASES",
    "UnitsWarning",
    "millimetres_hint",
    "radians_hint",
    "resolve_robot_name",
    "unknown_robot_hint",
]

ROBOT_ALIASES: dict[str, str] = {
    "so101follower": "so101",
    "so100follower": "so100",
    "kochfollower": "koch",
    "kochv11": "koch",
    "koch11": "koch",
    "lekiwiclient": "lekiwi",
}
"""LeRobot's driver names and common spellings, written without case, ``-``, ``_``, ``.``
or spaces, and the built-in robot each is. The built-in names themselves in that form
(``SO-101``, ``so_101``, ``SO101``) are accepted too."""

_NOT_ONE_ROBOT = {
    "sofollower": "LeRobot's so_follower is the SO-101 or the SO-100: give so101 or so100",
    "biso100follower": (
        "bi_so100_follower is two SO-100 arms; the planner plans for one: give so100"
    ),
    "bisofollower": "bi_so_follower is two SO arms; the planner plans for one: give so101 or so100",
    "so101leader": "so101_leader is the leader (teleoperation) arm; plan for the follower: so101",
    "so100leader": "so100_leader is the leader (teleoperation) arm; plan for the follower: so100",
    "kochleader": "koch_leader is the leader (teleoperation) arm; plan for the follower: koch",
}

RADIANS_BOUND = 3.2
"""[deg] Joint values all within +-RADIANS_BOUND look like radians (pi, rounded up)."""
_RADIANS_LEAST = 0.5  # at least one value this large, so that a pose at zero is not flagged
_RANGE_WIDER_DEG = 45.0  # the model's widest range of those joints spans more than this

MAX_TARGET_DISTANCE_M = 5.0
"""[m] A target point farther than this from the robot base is refused as a likely
point in millimetres (these arms reach 0.3-0.5 m)."""


class UnitsWarning(UserWarning):
    """Values that look as if they were given in other units than the ones read
    (radians where degrees are read). The CLI prints it as one line on stderr."""


def _builtin_names() -> tuple[str, ...]:
    from planner.model.robot import builtin_robot_names

    return builtin_robot_names()


def _squeezed(name: str) -> str:
    return re.sub(r"[\s._-]+", "", str(name).lower())


def resolve_robot_name(name: str) -> tuple[str | None, str | None]:
    """The built-in robot a name stands for, and a note when it is not the built-in name.

    Returns:
        ``(builtin, note)``: ``("so101", None)`` for ``"so101"``; ``("so101", "...")`` for
        ``"so101_follower"`` or ``"SO-101"``; ``(None, None)`` for a name that is no
        built-in robot (a path, or a typo: see :func:`unknown_robot_hint`).
    """
    names = _builtin_names()
    if name in names:
        return name, None
    squeezed = _squeezed(name)
    builtin = squeezed if squeezed in names else ROBOT_ALIASES.get(squeezed)
    if builtin is None:
        return None, None
    return builtin, f"robot {name!r} read as the built-in {builtin!r}"


def unknown_robot_hint(name: str) -> str:
    """What to say about a name that is no built-in robot: why (for LeRobot's names of
    other set-ups) or the closest built-in name, as ``" (...)"``; "" when nothing is near."""
    squeezed = _squeezed(name)
    if squeezed in _NOT_ONE_ROBOT:
        return f" ({_NOT_ONE_ROBOT[squeezed]})"
    spellings = {n: n for n in _builtin_names()} | ROBOT_ALIASES
    close = difflib.get_close_matches(squeezed, list(spellings), n=1, cutoff=0.6)
    return f" (did you mean {spellings[close[0]]!r}?)" if close else ""


def radians_hint(
    values_deg: Sequence[float],
    lower_deg: Sequence[float],
    upper_deg: Sequence[float],
    what: str,
) -> str | None:
    """A one-line warning when joint values read as degrees look like radians, else None.

    The rule: every value within +-:data:`RADIANS_BOUND`, at least one 0.5 or more in
    size, and the model's widest range of those joints spans more than 45 deg.

    Args:
        values_deg: the values as given (read as degrees).
        lower_deg, upper_deg: the model's ranges of the joints they belong to [deg].
        what: what the values are, for the message (``"--start"``).
    """
    v = [float(x) for x in values_deg]
    if not v or not all(math.isfinite(x) for x in v):
        return None
    if max(abs(x) for x in v) > RADIANS_BOUND or max(abs(x) for x in v) < _RADIANS_LEAST:
        return None
    widest = max(float(hi) - float(lo) for lo, hi in zip(lower_deg, upper_deg, strict=True))
    if widest <= _RANGE_WIDER_DEG:
        return None
    shown = " ".join(f"{x:g}" for x in v[:6]) + (" ..." if len(v) > 6 else "")
    as_deg = " ".join(f"{math.degrees(x):.1f}" for x in v[:6]) + (" ..." if len(v) > 6 else "")
    return (
        f"{what} ({shown}) look like radians: every value is within +-{RADIANS_BOUND:g} "
        f"while the joints' ranges span up to {widest:.0f} deg; they are read as LeRobot "
        f"degrees (in degrees they would be {as_deg})"
    )


def millimetres_hint(point_m: Sequence[float], distance_m: float, what: str) -> str | None:
    """The one-line error for a target point farther than :data:`MAX_TARGET_DISTANCE_M`
    from the robot base, else None.

    Args:
        point_m: the point as given [m].
        distance_m: its distance from the robot base [m].
        what: where it was given (``"--target"``).
    """
    if not distance_m > MAX_TARGET_DISTANCE_M:
        return None
    shown = " ".join(f"{float(x):g}" for x in point_m)
    metres = " ".join(f"{float(x) / 1000:g}" for x in point_m)
    return (
        f"{what} {shown} is {distance_m:.1f} m from the robot base, beyond any reach "
        f"(at most {MAX_TARGET_DISTANCE_M:g} m here); positions are in metres: are these "
        f"millimetres? ({metres} in metres)"
    )
