"""The ways a target can be made exact by moving things about the vertical.

Moving a workpiece on the table, turning a turntable or driving a mobile base never
changes a target's height above the arm's base or the pitch of its approach; it changes
where the target sits around the pan axis and which way the approach points. A target is
exact (tool point on it, approach error zero) when, for one member of its approach set:

- ``radial``: the member's horizontal part is along the arm plane, i.e. the target lies on
  the line from the pan axis along that direction ``e`` (within the few millimetres either
  side that the roll offset allows), at a distance inside the reachable interval for the
  member's pitch at that height (:func:`planner.placement.reach.radial_reach`);
- ``annulus``: the member is vertical (or the set holds it at every azimuth, as a cup
  symmetric about the vertical does): any direction works, and only the horizontal
  distance from the pan axis must lie in the reachable interval.

:func:`target_options` lists those choices for one target, in a frame ``F`` that moves
with the thing being placed (the workpiece frame, or the world for a mobile base).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.approach import ApproachSet
from planner.errors import InputError
from planner.model import Robot
from planner.placement.reach import LATERAL_BAND, VERTICAL_TOL, RadialReach, radial_reach

__all__ = ["TargetOption", "target_options"]

_DOWN = np.array([0.0, 0.0, -1.0])
_BAND_SAMPLES = 3  # pitches sampled across a band about the vertical


@dataclass(frozen=True, eq=False)
class TargetOption:
    """One way to make one target exact (see the module docstring).

    Attributes:
        target: the target's name; index: its position in the problem.
        kind: "radial" or "annulus".
        point: (2,) the target's (x, y) in the moving frame F [m].
        z: its height in the robot base frame [m].
        e: (2,) unit direction of the arm plane in F (radial); zeros for an annulus.
        axis: (3,) the member of the approach set this option makes exact, in F (for an
            annulus at a non-vertical pitch: the member at azimuth 0 of F).
        reach: the reachable distances for that pitch and height.
        interval: (lo, hi) [m] the one interval of ``reach`` this option uses.
        tolerance_rad: the target's approach tolerance.
        tolerance_m: the target's position tolerance.
    """

    target: str
    index: int
    kind: str
    point: np.ndarray
    z: float
    e: np.ndarray
    axis: np.ndarray
    reach: RadialReach
    interval: tuple[float, float]
    tolerance_rad: float
    tolerance_m: float

    @property
    def n(self) -> np.ndarray:
        """(2,) the left normal of e (lateral offsets are measured along it)."""
        return np.array([-self.e[1], self.e[0]])

    @property
    def lateral_band(self) -> tuple[float, float]:
        return self.reach.lateral_band_m

    @property
    def pan_offset(self) -> tuple[float, float]:
        return self.reach.pan_offset_rad

    def describe(self) -> str:
        if self.kind == "annulus":
            lo, hi = self.interval
            what = "top-down" if self.reach.vertical else "any azimuth"
            return f"{what}, {1000 * lo:.0f}-{1000 * hi:.0f} mm from the pan axis"
        lo, hi = self.interval
        return f"radial, {1000 * lo:.0f}-{1000 * hi:.0f} mm out along its approach"


def _members(aset: ApproachSet) -> list[tuple[str, np.ndarray]]:
    """Representative members of the set (in the set's frame): ("any_azimuth", axis)
    when the set holds the axis at every azimuth about the vertical, else ("axis", a)."""
    c = np.asarray(aset.centre, dtype=float)
    horizontal_c = math.hypot(c[0], c[1])
    if aset.is_single_axis and aset.kind != "symmetric":
        return [("axis", np.asarray(aset.axis, dtype=float))]
    if horizontal_c < VERTICAL_TOL:
        # a band of polar angles about the vertical: every azimuth works; sample pitches
        up = 1.0 if c[2] > 0 else -1.0
        lo, hi = aset.min_angle_rad, aset.max_angle_rad
        out = []
        for ang in np.unique(np.linspace(lo, hi, _BAND_SAMPLES if hi > lo else 1)):
            out.append(("any_azimuth", np.array([math.sin(ang), 0.0, up * math.cos(ang)])))
        return out
    out = [("axis", np.asarray(aset.axis, dtype=float))]
    if float(aset.distance(_DOWN)) <= 1e-9:
        out.append(("axis", _DOWN.copy()))
    return out


def target_options(
    robot: Robot,
    name: str,
    index: int,
    point_F: np.ndarray,
    aset_F: ApproachSet,
    z_base: float,
    tolerance_rad: float,
    tolerance_m: float,
    band_fraction: float = LATERAL_BAND,
) -> list[TargetOption]:
    """Every way to make one target exact, in the moving frame F.

    Args:
        robot: the arm.
        name, index: the target's name and position in the problem.
        point_F: (3,) the target point in F [m] (F's z axis vertical).
        aset_F: its approach set in F.
        z_base: its height in the robot base frame [m].
        tolerance_rad, tolerance_m: its tolerances.
        band_fraction: of the lateral range the roll allows, the band a horizontal axis'
            options hold across (:func:`planner.placement.reach.radial_reach`).

    Returns:
        The options (possibly none: then no placement can make the target exact).
    """
    aset = aset_F
    p = np.asarray(point_F, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError(f"target {name!r}: point must be three finite numbers")
    out: list[TargetOption] = []
    for how, a in _members(aset):
        h = np.array([a[0], a[1]])
        hn = float(np.linalg.norm(h))
        if how == "any_azimuth" or hn < VERTICAL_TOL:
            reach = radial_reach(robot, z_base, hn, float(a[2]))
            if hn >= VERTICAL_TOL:  # the arm may also point the member back at itself
                back = radial_reach(robot, z_base, -hn, float(a[2]))
                reaches = [reach, back]
            else:
                reaches = [reach]
            for rc in reaches:
                for iv in rc.intervals_m:
                    out.append(
                        TargetOption(
                            name,
                            index,
                            "annulus",
                            p[:2].copy(),
                            z_base,
                            np.zeros(2),
                            a,
                            rc,
                            iv,
                            tolerance_rad,
                            tolerance_m,
                        )
                    )
            continue
        for sign in (1.0, -1.0):
            e = sign * h / hn
            reach = radial_reach(robot, z_base, sign * hn, float(a[2]), band_fraction)
            for iv in reach.intervals_m:
                out.append(
                    TargetOption(
                        name,
                        index,
                        "radial",
                        p[:2].copy(),
                        z_base,
                        e,
                        a,
                        reach,
                        iv,
                        tolerance_rad,
                        tolerance_m,
                    )
                )
    return out
