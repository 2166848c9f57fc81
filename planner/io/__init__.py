"""Files the planner reads and writes: paths checked without the system's refusals
escaping (:mod:`~planner.io.paths`), JSON and TOML documents parsed with bounded work
(:mod:`~planner.io.documents`), outputs published through a temporary file
(:mod:`~planner.io.files`), and pictures (:mod:`~planner.io.plots`, matplotlib loaded only
when a picture is drawn)."""

from planner._lazy import lazy_exports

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


__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "planner.io.documents": (
            "DocumentError",
            "check_tree",
            "decode_utf8",
            "parse_json",
            "parse_toml",
            "read_bounded",
        ),
        "planner.io.files": ("atomic_write", "check_output_file"),
        "planner.io.paths": ("path_kind",),
    },
)
