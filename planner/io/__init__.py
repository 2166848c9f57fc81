"""Files the planner reads and writes: paths checked without the system's refusals
escaping (:mod:`~planner.io.paths`), JSON and TOML documents parsed with bounded work
(:mod:`~planner.io.documents`), outputs published through a temporary file
(:mod:`~planner.io.files`), and pictures (:mod:`~planner.io.plots`, matplotlib loaded only
when a picture is drawn)."""

from planner._lazy import lazy_exports

__all__ = [
    "DocumentError",
    "DuplicateKeyError",
    "atomic_write",
    "check_output_file",
    "check_output_paths",
    "check_tree",
    "decode_utf8",
    "parse_json",
    "parse_toml",
    "path_kind",
    "read_bounded",
    "unique_keys",
]


__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        "planner.io.documents": (
            "DocumentError",
            "DuplicateKeyError",
            "check_tree",
            "decode_utf8",
            "parse_json",
            "parse_toml",
            "read_bounded",
            "unique_keys",
        ),
        "planner.io.files": ("atomic_write", "check_output_file", "check_output_paths"),
        "planner.io.paths": ("path_kind",),
    },
)
