"""What the arm can do over a region: maps in the arm plane and on a desk, and the azimuth
sweep.

- :mod:`~planner.maps.cells`: grids with a size bound, and the one batched solve over their
  cells (:func:`planner.ik.solve_ik_batch`).
- :mod:`~planner.maps.arm_plane`: :func:`reach_map`, the approach error over radius and
  height for one kind of approach.
- :mod:`~planner.maps.desk`: :func:`desk_map`, the approach error over a horizontal plane
  for one world-fixed approach axis.
- :mod:`~planner.maps.sweep`: :func:`azimuth_sweep`, how the best approach degrades as the
  required approach turns away from radial.
"""

from planner._lazy import lazy_exports

__all__ = [
    "DEFAULT_OFFSETS_DEG",
    "DeskMap",
    "MAP_MODES",
    "MAX_CELLS",
    "ReachMap",
    "SweepRow",
    "map_plane",
    "azimuth_sweep",
    "desk_frame",
    "desk_map",
    "desk_range",
    "map_approach",
    "offset_axis",
    "parse_approach",
    "reach_map",
    "solve_cells",
]


__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "planner.maps.arm_plane": (
            "ReachMap",
            "map_approach",
            "map_plane",
            "parse_approach",
            "reach_map",
        ),
        "planner.maps.cells": ("MAP_MODES", "MAX_CELLS", "solve_cells"),
        "planner.maps.desk": ("DeskMap", "desk_frame", "desk_map", "desk_range"),
        "planner.maps.sweep": ("DEFAULT_OFFSETS_DEG", "SweepRow", "azimuth_sweep", "offset_axis"),
    },
)
