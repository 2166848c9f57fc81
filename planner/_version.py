"""The installed package's version, from its metadata (read when asked for: reading it
costs more than the rest of ``planner --help``)."""

from __future__ import annotations

from importlib import metadata

__all__ = ["__version__"]

try:
    __version__ = metadata.version("fiveaxis-planner")
except metadata.PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"
