"""Output folders (a dataset is a folder of files): built next to the target, moved into place.

The files go into a temporary folder beside the target; only when all of them are written
does it take the target's name (``os.rename`` within a folder), so an interrupted run
leaves the old folder or the complete new one. An existing folder is replaced only when
asked (``force``) and only when it is one of the kind being written (it holds ``marker``)
or empty: ``force`` never deletes a folder of something else.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from planner.errors import InputError, OutputExistsError
from planner.io.paths import path_kind

__all__ = ["check_output_folder", "output_folder"]


def check_output_folder(
    path: str | os.PathLike, marker: str, what: str = "output folder", force: bool = False
) -> Path:
    """The folder's path, or a one-line error: its parent is missing, a file is in the
    way, or the folder exists (without ``force``; with it, unless it holds ``marker`` or
    nothing)."""
    p = Path(path).expanduser()
    if p.name in ("", ".."):  # ".", "..", "/", "a/..": a folder that has no name of its own
        raise InputError(
            f"{what} {str(path)[:200]!r} names no folder of its own (the folder itself can "
            "be neither made nor replaced); give the new folder's name, such as ./my_dataset"
        )
    parent = p.parent if str(p.parent) else Path(".")
    if path_kind(parent)[0] != "folder":
        raise InputError(f"{what} {str(parent)[:200]!r} does not exist (create it first)")
    kind, detail = path_kind(p)
    if kind == "bad_name":
        raise InputError(f"{what} {str(p)[:200]!r} cannot be written ({detail})")
    if kind == "missing":
        return p
    if kind != "folder":
        raise InputError(f"{what} {str(p)!r} is a file, not a folder")
    if not force:
        raise OutputExistsError(what, str(p))
    if not (p / marker).is_file() and any(p.iterdir()):
        raise InputError(
            f"{what} {str(p)!r} exists and is not one to replace (it has no {marker}); "
            "choose a new folder"
        )
    return p


@contextlib.contextmanager
def output_folder(
    path: str | os.PathLike, marker: str, what: str = "output folder", force: bool = False
) -> Iterator[Path]:
    """A temporary folder to fill; on success it becomes ``path``.

    Raises:
        InputError, OutputExistsError: as :func:`check_output_folder` (checked again at
            the end, in case the folder appeared meanwhile).
    """
    p = check_output_folder(path, marker, what, force)
    try:
        tmp = Path(tempfile.mkdtemp(dir=p.parent if str(p.parent) else ".", prefix=f".{p.name}."))
    except OSError as exc:  # named by the folder asked for, not the temporary one
        raise OSError(exc.errno, exc.strerror, str(p)) from None
    try:
        yield tmp
        check_output_folder(p, marker, what, force)
        os.chmod(tmp, 0o777 & ~_umask())
        if p.exists():
            old = Path(tempfile.mkdtemp(dir=tmp.parent, prefix=f".{p.name}.old."))
            try:
                os.rename(p, old / "d")
            except OSError:  # the old folder stays where it is; no empty folder beside it
                old.rmdir()
                raise
            try:
                os.rename(tmp, p)
            except OSError:  # the old folder goes back
                os.rename(old / "d", p)
                old.rmdir()
                raise
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(tmp, p)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
