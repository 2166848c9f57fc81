"""Files the planner reads and writes: paths checked without the system's refusals
escaping (:mod:`~planner.io.paths`), outputs written through a temporary file
(:mod:`~planner.io.files`), and pictures (:mod:`~planner.io.plots`, matplotlib loaded only
when a picture is drawn)."""

from planner.io.files import atomic_write, check_output_file
from planner.io.paths import path_kind

__all__ = ["atomic_write", "check_output_file", "path_kind"]
