"""What a path a user gave names, without letting the operating system's refusals escape.

``Path.exists()`` and friends raise ``OSError`` for a name the system will not take (longer
than NAME_MAX, say) and ``ValueError`` for a NUL byte in it; the loaders turn every case
into their own one-line error instead.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

__all__ = ["path_kind"]


def path_kind(path: str | os.PathLike) -> tuple[str, str]:
    """(kind, detail) for a path: kind is "file" (a regular file), "folder", "missing",
    "other" (a device, a pipe, a socket) or "bad_name" (a name the system refuses; detail
    says why)."""
    try:
        mode = Path(path).stat().st_mode
    except FileNotFoundError:
        return "missing", ""
    except NotADirectoryError:
        return "missing", "a part of the path is not a folder"
    except ValueError as exc:  # embedded NUL byte
        return "bad_name", str(exc)
    except OSError as exc:
        if exc.errno is not None and exc.strerror:
            return "bad_name", exc.strerror
        return "bad_name", str(exc)
    if stat.S_ISREG(mode):
        return "file", ""
    if stat.S_ISDIR(mode):
        return "folder", ""
    return "other", ""
