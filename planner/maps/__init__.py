"""What the arm can do over a region: maps in the arm plane, and the azimuth sweep.

- :mod:`~planner.maps.arm_plane`: :func:`reach_map`, the approach error over radius and
  height for one kind of approach.
- :mod:`~planner.maps.sweep`: :func:`azimuth_sweep`, how the best approach degrades as the
  required approach turns away from radial.
"""

from planner.maps.arm_plane import ReachMap, map_approach, parse_approach, reach_map
from planner.maps.sweep import DEFAULT_OFFSETS_DEG, SweepRow, azimuth_sweep, offset_axis

__all__ = [
    "DEFAULT_OFFSETS_DEG",
    "ReachMap",
    "SweepRow",
    "azimuth_sweep",
    "map_approach",
    "offset_axis",
    "parse_approach",
    "reach_map",
]
