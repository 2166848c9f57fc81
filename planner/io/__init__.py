"""Files the planner reads and writes: paths checked without the system's refusals
escaping (:mod:`~planner.io.paths`), JSON and TOML documents parsed with bounded work
(:mod:`~planner.io.documents`), outputs published through a temporary file
(:mod:`~planner.io.files`), and pictures (:mod:`~planner.io.plots`, matplotlib loaded only
when a picture is drawn)."""

from planner.io.documents import (
    DocumentError,
    check_tree,
    decode_utf8,
    parse_json,
    parse_toml,
    read_bounded,
)
from planner.io.files import atomic_write, check_output_file
from planner.io.paths import path_kind

__all__ = [
    "DocumentError",
    "atomic_write",
    "check_output_file",
    "check_tree",
    "decode_utf8",
    "parse_json",
    "parse_toml",
    "path_kind",
    "read_bounded",
]
