"""Output files of trajectories: see :mod:`planner._files` (a temporary file in the target
folder, moved into place; an existing file replaced only with ``force``)."""

from __future__ import annotations

from .._files import atomic_write, check_output_file

__all__ = ["check_output_file", "atomic_write"]
