"""Output files: written to a temporary file in the target folder, then moved into place.

An interrupted run (Ctrl-C, a crash, a full disk) leaves the old file or the complete new
one, never a part: the bytes go to a temporary file next to the target, are flushed to the
disk, and only then replace it (``os.replace`` is atomic within a folder). An existing
file is replaced only when asked (``force``; the CLI's ``--force``), and a folder that does
not exist is an error, not created.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from planner.errors import InputError, OutputExistsError
from planner.io.paths import path_kind

__all__ = ["check_output_file", "atomic_write"]


def check_output_file(
    path: str | os.PathLike, suffixes: tuple[str, ...], what: str = "output", force: bool = False
) -> Path:
    """The path, or a one-line error: unknown suffix, missing folder, a folder in the way,
    or an existing file without ``force``."""
    p = Path(path)
    if p.suffix.lower() not in suffixes:
        raise InputError(
            f"{what} {str(p)!r}: unknown file type {p.suffix or '(none)'!r}; "
            f"use one of {', '.join(suffixes)}"
        )
    parent = p.parent if str(p.parent) else Path(".")
    if path_kind(parent)[0] != "folder":
        raise InputError(f"{what} folder {str(parent)[:200]!r} does not exist (create it first)")
    kind, detail = path_kind(p)
    if kind == "folder":
        raise InputError(f"{what} {str(p)!r} is a folder, not a file")
    if kind == "bad_name":
        raise InputError(f"{what} {str(p)[:200]!r} cannot be written ({detail})")
    if kind != "missing" and not force:
        raise OutputExistsError(f"{what} {str(p)!r} exists; pass --force to replace it")
    return p


def _file_mode(p: Path) -> int:
    """The mode the file gets (mkstemp makes 0600): the old file's, or 0666 less the umask."""
    if p.exists():
        return p.stat().st_mode & 0o777
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def atomic_write(path: Path, payload: bytes, force: bool = False, what: str = "output") -> Path:
    """Write ``payload`` to ``path`` through a temporary file in the same folder.

    Raises:
        OutputExistsError: the file exists (or appeared meanwhile) and ``force`` is False.
    """
    p = Path(path)
    fd, tmp = tempfile.mkstemp(
        dir=p.parent if str(p.parent) else ".", prefix=f".{p.name}.", suffix=".tmp"
    )
    exists = OutputExistsError(f"{what} {str(p)!r} exists; pass --force to replace it")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _file_mode(p))
        if force:
            os.replace(tmp, p)
        else:
            # link() refuses to replace a file that appeared meanwhile; fall back to a
            # checked replace where the file system has no hard links.
            try:
                os.link(tmp, p)
            except FileExistsError:
                raise exists from None
            except OSError:
                if p.exists():
                    raise exists from None
                os.replace(tmp, p)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
    return p
