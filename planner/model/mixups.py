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
  read as degrees. Other angles read in degrees (yaws, a turntable's range, a cone's half
  angle, a tolerance) look like radians when one lies near a multiple of pi/12 (15 deg
  steps) up to 2 pi and none is beyond 2 pi: :func:`radian_angles_hint`.
- **Millimetres for metres.** A target point farther than :data:`MAX_TARGET_DISTANCE_M`
  (5 m) from the robot base is out of any of these arms' reach by a factor of ten or more,
  and is what a point in millimetres looks like: :func:`millimetres_hint` words the error.
  A robot file whose chain has a segment (joint to joint) longer than
  :data:`MAX_SEGMENT_M` (2 m), or is longer than :data:`MAX_CHAIN_M` (5 m) end to end,
  is in millimetres (these arms' segments are 0.03-0.12 m, 0.5 m in all):
  :func:`millimetre_lengths_error` words the error.
- **Angles in the other unit in a robot file.** URDF limits are radians, and so are MJCF
  ranges under ``<compiler angle="radian">``; MJCF's default unit is degrees. Ranges read
  as radians that reach beyond :data:`MAX_LIMIT_RAD` (two turns) from zero are degrees;
  ranges read as degrees that are all within +-:data:`RADIANS_BOUND` deg are radians
  (:func:`angle_units_error`).
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Sequence

__all__ = [
    "ANGLE_LIKE_COMPONENT",
    "MAX_CHAIN_M",
    "MAX_LIMIT_RAD",
    "MAX_SEGMENT_M",
    "MAX_TARGET_DISTANCE_M",
    "MAX_WORLD_DISTANCE_M",
    "RADIANS_BOUND",
    "ROBOT_ALIASES",
    "UnitsWarning",
    "angle_units_error",
    "millimetre_lengths_error",
    "millimetres_hint",
    "radian_angles_hint",
    "axis_angles_hint",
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

MAX_WORLD_DISTANCE_M = 100.0
"""[m] A LeKiwi base's position, the floor region it drives in, and a workpiece pose given
to :func:`planner.problem.resolve_targets` lie within this of the world origin; farther is
refused as a likely position in millimetres."""


MAX_SEGMENT_M = 2.0
"""[m] A chain segment (base to pan joint, joint to joint, roll joint to tool) longer than
this is refused as a likely length in millimetres (these arms' are 0.03-0.12 m)."""

MAX_CHAIN_M = 5.0
"""[m] A chain whose segments add up to more than this is refused as a likely description
in millimetres (these arms' add up to about 0.5 m)."""

MAX_LIMIT_RAD = 4 * math.pi
"""[rad] A joint limit read as radians beyond this (two turns, 720 deg) from zero is
refused as a likely limit in degrees. A range of a turn or more within it is a full turn
(``-180..180 deg``), as a continuous joint is."""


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


_PI_QUARTERS_TOL = 0.005
"""How near a multiple of pi/12 (1 to 24 of them: 15 deg steps) an angle read as degrees
must be to look like radians: pi, pi/2, pi/3, pi/6 as people write them (3.1416, 3.14,
1.5708, 1.57, 1.0472, 0.5236, 6.28)."""

_PI_TWELFTHS = 24
"""The multiples of pi/12 that look like radians: 1 to 24 (pi/12 to 2 pi)."""


def _plural(what: str) -> bool:
    """True when ``what`` names several things (its last word an English plural: "the
    azimuth offsets"), so the verb agrees with it whatever the count of values; a key
    (``scene.turntable.range_deg``) or a single word ("yaw") is not."""
    words = what.split()
    last = words[-1].strip("'\"()[]{}:,.") if words else ""
    return (
        last.isalpha()
        and last.lower().endswith("s")
        and not last.lower().endswith(("ss", "us", "is"))
    )


def radian_angles_hint(
    values_deg: Sequence[float], what: str, *, plural: bool | None = None
) -> str | None:
    """A one-line warning when angles read as degrees (a yaw, a turntable's range, a cone's
    half angle, a tolerance) look like radians, else None.

    The rule: at least one value within :data:`_PI_QUARTERS_TOL` of a nonzero multiple of
    pi/12 up to 2 pi in size (3.1416, 1.5708, 1.0472, 0.785, 0.5236, -3.14, ...), every
    value at most 2 pi + that tolerance in size. Degrees written so are rare; radians so
    are the rule (a turntable range of [-3.1416, 3.1416] read as degrees turned the table
    6 deg in all; a cone of 0.7854 read as degrees made a task that works impossible).

    Args:
        values_deg: the angles as given (read as degrees).
        what: what they are, for the message (``"scene.turntable.range_deg"``).
        plural: whether ``what`` names several things, for the verb ("the azimuth offsets
            (0.7854) look like"); default: a plural last word, or more than one value.
    """
    v = [float(x) for x in values_deg]
    if not v or not all(math.isfinite(x) for x in v):
        return None
    top = 2.0 * math.pi + _PI_QUARTERS_TOL
    if max(abs(x) for x in v) > top:
        return None
    twelfth = math.pi / 12.0

    def twelfths(x: float) -> int | None:
        """The multiple of pi/12 that x lies near, or None."""
        k = round(abs(x) / twelfth)
        close = abs(abs(x) - k * twelfth) <= _PI_QUARTERS_TOL
        return k if 1 <= k <= _PI_TWELFTHS and close else None

    near = [k for k in map(twelfths, v) if k is not None]
    if not near:
        return None
    step = "pi/4" if all(k % 3 == 0 for k in near) else "pi/12"
    many = (len(v) > 1 or _plural(what)) if plural is None else bool(plural)
    shown = " ".join(f"{x:g}" for x in v)
    as_deg = " ".join(f"{math.degrees(x):.1f}" for x in v)
    return (
        f"{what} ({shown}) {'look' if many else 'looks'} like radians (multiples of "
        f"{step}); {'they are' if many else 'it is'} read as degrees (were "
        f"{'they' if many else 'it'} radians, in degrees: {as_deg})"
    )


ANGLE_LIKE_COMPONENT = 10.0
"""A direction given with a component this large in size (90 0 0, 0 0 -90, 0 30 45) looks
like angles in degrees: directions are written as unit vectors or small integers."""


def axis_angles_hint(vector: Sequence[float], what: str) -> str | None:
    """A one-line warning when a direction (read as a vector and normalised) looks like
    angles in degrees, else None.

    The rule: some component at least :data:`ANGLE_LIKE_COMPONENT` in size. ``--approach
    90 0 0`` was read as 1 0 0, and 90 -30 0 as (0.95, -0.32, 0), without a word.

    Args:
        vector: the three numbers as given.
        what: what they are, for the message (``"--approach"``).
    """
    v = [float(x) for x in vector]
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        return None
    if max(abs(x) for x in v) < ANGLE_LIKE_COMPONENT:
        return None
    n = math.sqrt(sum(x * x for x in v))
    shown = " ".join(f"{x:g}" for x in v)
    unit = " ".join(f"{x / n:.3g}" for x in v)
    return (
        f"{what} ({shown}) looks like angles in degrees: it is a direction, read as the unit "
        f"vector ({unit}); give the axis's components (0 0 -1 is straight down)"
    )


def _as_metres(values: Sequence[float]) -> list[float]:
    """Values that look like millimetres, in metres: all of them divided by 1000 where
    none is a nonzero value under 1 in size (260 100 50); else only those over 1 (a
    height of 20 beside an x of 0.3191 m: the x was right, the height was not)."""
    small = any(0.0 < abs(x) < 1.0 for x in values)
    return [x / 1000.0 if not small or abs(x) > 1.0 else x for x in values]


def millimetres_hint(
    point_m: Sequence[float],
    distance_m: float,
    what: str,
    *,
    origin: str = "the robot base",
    bound_m: float = MAX_TARGET_DISTANCE_M,
) -> str | None:
    """The one-line error for a point farther than ``bound_m`` (a target:
    :data:`MAX_TARGET_DISTANCE_M`) from ``origin``, else None.

    Args:
        point_m: the point as given [m].
        distance_m: its distance from ``origin`` [m].
        what: where it was given (``"--target"``).
        origin: what the distance is from, in words.
        bound_m: the farthest a point may be.
    """
    if not distance_m > bound_m:
        return None
    shown = " ".join(f"{float(x):g}" for x in point_m)
    metres = " ".join(f"{x:g}" for x in _as_metres([float(x) for x in point_m]))
    return (
        f"{what} {shown} is {distance_m:.1f} m from {origin}, beyond any reach "
        f"(at most {bound_m:g} m here); positions are in metres: are these "
        f"millimetres? ({metres} in metres)"
    )


def millimetre_lengths_error(
    segments_m: Sequence[float], labels: Sequence[str], where: str
) -> str | None:
    """The one-line error for a chain whose lengths look like millimetres, else None.

    Args:
        segments_m: the lengths of the chain's segments [m], as read.
        labels: what each segment is (``"elbow_flex to wrist_flex"``).
        where: the file.
    """
    lengths = [float(x) for x in segments_m]
    i = max(range(len(lengths)), key=lengths.__getitem__)
    total = sum(lengths)
    if lengths[i] <= MAX_SEGMENT_M and total <= MAX_CHAIN_M:
        return None
    return (
        f"{where}: the arm is {total:.3g} m long from base to tool, its longest segment "
        f"({labels[i]}) {lengths[i]:.3g} m, where these arms are under 1 m (segments over "
        f"{MAX_SEGMENT_M:g} m or {MAX_CHAIN_M:g} m in all are refused): the lengths look like "
        "millimetres; robot files are in metres: scale every length in the file by 0.001"
    )


def angle_units_error(
    ranges: Sequence[tuple[str, float, float]], file_unit: str, where: str
) -> str | None:
    """The one-line error for a file's joint ranges that look like the other angle unit.

    Args:
        ranges: ``(joint, lo, hi)`` of the arm joints that have a range, in the file's unit.
        file_unit: ``"urdf"`` (radians by the URDF spec), ``"mjcf-radian"`` (MJCF under
            ``<compiler angle="radian">``) or ``"mjcf-degree"`` (MJCF's default).
        where: the file.
    """
    if not ranges:
        return None
    if file_unit == "mjcf-degree":
        largest = max(max(abs(lo), abs(hi)) for _n, lo, hi in ranges)
        if largest > RADIANS_BOUND or largest < _RADIANS_LEAST:
            return None
        shown = ", ".join(f"{n} {lo:.3g}..{hi:.3g}" for n, lo, hi in ranges[:5])
        return (
            f"{where}: every arm joint's range is within +-{RADIANS_BOUND:g} deg ({shown}): "
            "they look like radians, but MJCF reads angles in degrees unless the file has "
            '<compiler angle="radian">; add angle="radian" to its <compiler> element (or '
            "write the ranges in degrees)"
        )
    beyond = [(n, lo, hi) for n, lo, hi in ranges if max(abs(lo), abs(hi)) > MAX_LIMIT_RAD]
    if not beyond:
        return None
    n, lo, hi = beyond[0]
    more = f" (and {len(beyond) - 1} more arm joints)" if len(beyond) > 1 else ""
    radians = f"{math.radians(lo):.4g} {math.radians(hi):.4g}"
    if file_unit == "urdf":
        return (
            f"{where}: joint {n!r} has limits {lo:g} {hi:g}{more}, more than two turns from "
            "zero in radians (URDF limits are radians): they look like degrees; write them "
            f"in radians ({radians})"
        )
    return (
        f"{where}: joint {n!r} has the range {lo:g} {hi:g}{more}, more than two turns from "
        'zero in radians (the file has <compiler angle="radian">): it looks like degrees; '
        f'write the ranges in radians ({radians}), or drop angle="radian" if every angle '
        "in the file is in degrees"
    )
