"""Output files: written to a temporary file in the target folder, then published.

An interrupted run (Ctrl-C, SIGTERM, SIGHUP, a crash, a full disk) leaves the old file or
the complete new one, never a part, and no temporary file: the bytes go to a temporary
file next to the target, are flushed to the disk, and only then become the target.

Publishing does not replace anything unless asked (``force``; the CLI's ``--force``): the
temporary file is hard-linked to the target name, which fails if any entry has that name,
a file created meanwhile by another program or another run, or a symbolic link (even one
that points nowhere). Where the file system has no hard links, ``renameat2`` with
``RENAME_NOREPLACE`` does the same; only where neither exists is the name checked just
before an ``os.replace``. With ``force`` the target is replaced atomically
(``os.replace``: a symbolic link is replaced itself, not written through). The start-up
check (:func:`check_output_file`) gives the same error before any work, but the publish
step is what makes it hold.

Writers that take no ``force`` argument (the pictures of placement and diagnosis) follow
:func:`replacing`, which the ``planner`` command sets from ``--force``; the default is not
to replace.
"""

from __future__ import annotations

import contextlib
import contextvars
import ctypes
import ctypes.util
import errno
import functools
import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from planner._startup import deferred_signals
from planner.errors import InputError, OutputExistsError
from planner.io.paths import path_kind

__all__ = [
    "DATASET_MARKER",
    "atomic_write",
    "check_output_file",
    "check_output_paths",
    "publish",
    "replacing",
    "replace_outputs",
]

DATASET_MARKER = os.path.join("meta", "info.json")
"""The file that makes a folder a LeRobot dataset (``planner.lerobot.dataset.INFO_PATH``):
no single-file output is written into a folder below one that holds it."""

_REPLACE: contextvars.ContextVar[bool] = contextvars.ContextVar("replace_outputs", default=False)


@contextlib.contextmanager
def replacing(force: bool) -> Iterator[None]:
    """Within the block, writers called without ``force`` replace existing files if and
    only if ``force`` (the ``planner`` command runs each subcommand inside it)."""
    token = _REPLACE.set(bool(force))
    try:
        yield
    finally:
        _REPLACE.reset(token)


def replace_outputs(force: bool | None = None) -> bool:
    """``force`` if given, else the policy of the enclosing :func:`replacing` (False)."""
    return _REPLACE.get() if force is None else bool(force)


def _exists_error(what: str, p: Path) -> OutputExistsError:
    return OutputExistsError(what, str(p))


def _shown(path: str | os.PathLike) -> str:
    """A path as an error message quotes it (at most 200 characters)."""
    return repr(os.fspath(path)[:200])


def _real(path: str | os.PathLike, folder: bool) -> tuple[str, str] | None:
    """(the path as the writer uses it, its resolved form), or None for a name the system
    refuses (a NUL byte; the path's own check says so)."""
    try:
        p = os.fspath(path)
        if folder:  # output folders are taken with ~ expanded (check_output_folder)
            p = os.path.expanduser(p)
        return p, os.path.realpath(p)
    except (ValueError, OSError):
        return None


def _same(a: tuple[str, str], b: tuple[str, str]) -> bool:
    """One file or folder: the same resolved path, or (both existing) the same inode,
    which also catches a hard link."""
    if a[1] == b[1]:
        return True
    try:
        return os.path.samefile(a[0], b[0])
    except (OSError, ValueError):
        return False


def _inside(inner: tuple[str, str], outer: tuple[str, str]) -> bool:
    return inner[1] != outer[1] and Path(inner[1]).is_relative_to(outer[1])


def check_output_paths(
    outputs: Iterable[tuple[str, str | os.PathLike | None, bool]],
    inputs: Iterable[tuple[str, str | os.PathLike | None]] = (),
) -> None:
    """A one-line error, before any work, for a command's outputs that clash: two of them
    naming one path, one inside an output folder (written as a whole, so the file would
    be deleted), or one that is a file the command reads (even with ``force``: ``force``
    replaces outputs, never an input) or an output folder holding one.

    Args:
        outputs: (flag, path or None when not given, True for an output folder).
        inputs: (what, path or None) of the files the command reads, such as
            ("problem file", FILE).
    """
    outs = [(flag, p, folder) for flag, p, folder in outputs if p is not None]
    ins = [(what, q) for what, q in inputs if q is not None]
    for i, (flag, p, folder) in enumerate(outs):
        me = _real(p, folder)
        if me is None:
            continue
        for what, q in ins:
            other = _real(q, False)
            if other is None or not os.path.exists(other[0]):  # its own check says so
                continue
            if _same(me, other):
                raise InputError(
                    f"{flag} {_shown(p)} is the {what} being read; write the output "
                    "elsewhere (--force replaces outputs, never an input)"
                )
            if folder and _inside(other, me):
                raise InputError(
                    f"{flag} {_shown(p)} holds the {what} {_shown(q)} being read, and "
                    "writing the folder would delete it; choose another folder"
                )
        for flag2, p2, folder2 in outs[i + 1 :]:
            other = _real(p2, folder2)
            if other is None:
                continue
            if _same(me, other):
                raise InputError(
                    f"{flag} and {flag2} both name {os.fspath(p)[:200]}: one output would "
                    "overwrite the other; give each its own path"
                )
            for (fa, pa, a), (fb, pb, b), outer_folder in (
                ((flag, p, me), (flag2, p2, other), folder2),
                ((flag2, p2, other), (flag, p, me), folder),
            ):
                if outer_folder and _inside(a, b):
                    raise InputError(
                        f"{fa} {_shown(pa)} is inside the {fb} folder {_shown(pb)}, which is "
                        "written as a whole (the file would be deleted); write it elsewhere"
                    )


def _dataset_holding(folder: Path, below: bool = False) -> str | None:
    """The LeRobot dataset folder (one with :data:`DATASET_MARKER`) that is ``folder`` or
    holds it (``below``: that holds it, not the folder itself), as the user would name it,
    or None."""
    try:
        real = Path(os.path.realpath(folder))
    except (ValueError, OSError):
        return None
    for d in real.parents if below else (real, *real.parents):
        if path_kind(d / DATASET_MARKER)[0] == "file":
            try:
                rel = os.path.relpath(d)
            except ValueError:
                rel = ".."
            return str(d) if rel.startswith("..") else rel
    return None


def check_output_file(
    path: str | os.PathLike,
    suffixes: tuple[str, ...],
    what: str = "output",
    force: bool | None = None,
) -> Path:
    """The path, or a one-line error: unknown suffix, missing folder, a folder in the way,
    a path in a folder of a LeRobot dataset (its meta/ or data/: a file written there
    would corrupt it; even with ``force``; beside them at its top is allowed), or an
    existing entry (a file, or a symbolic link even if it points nowhere) without
    ``force`` (None: :func:`replace_outputs`). A command's outputs against each other and
    against its inputs: :func:`check_output_paths`."""
    p = Path(path)
    if p.suffix.lower() not in suffixes:
        raise InputError(
            f"{what} {str(p)[:200]!r}: unknown file type {p.suffix[:20] or '(none)'!r}; "
            f"use one of {', '.join(suffixes)}"
        )
    parent = p.parent if str(p.parent) else Path(".")
    if path_kind(parent)[0] != "folder":
        raise InputError(f"{what} folder {str(parent)[:200]!r} does not exist (create it first)")
    kind, detail = path_kind(p)
    if kind == "folder":
        raise InputError(f"{what} {str(p)[:200]!r} is a folder, not a file")
    if kind == "bad_name":
        raise InputError(f"{what} {str(p)[:200]!r} cannot be written ({detail})")
    dataset = _dataset_holding(parent, below=True)  # (a plot beside meta/ harms nothing)
    if dataset is not None:
        raise InputError(
            f"{what} {str(p)[:200]!r} is inside the LeRobot dataset {dataset[:200]!r} (it "
            f"has {DATASET_MARKER}): a file written there would corrupt it; write it elsewhere"
        )
    if (kind != "missing" or os.path.lexists(p)) and not replace_outputs(force):
        raise _exists_error(what, p)
    return p


def _file_mode(p: Path) -> int:
    """The mode the file gets (mkstemp makes 0600): the old file's, or 0666 less the umask."""
    if p.exists():
        return p.stat().st_mode & 0o777
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


_RENAME_NOREPLACE = 1
_AT_FDCWD = -100


@functools.lru_cache(maxsize=1)
def _renameat2():
    """libc's renameat2, or None (not Linux, or a C library without it)."""
    name = ctypes.util.find_library("c")
    if name is None:
        return None
    try:
        return getattr(ctypes.CDLL(name, use_errno=True), "renameat2", None)
    except OSError:
        return None


def _rename_noreplace(src: str, dst: str) -> bool:
    """renameat2(RENAME_NOREPLACE): True when done, False when the system lacks it.

    Raises:
        FileExistsError: ``dst`` exists.
    """
    fn = _renameat2()
    if fn is None:
        return False
    rc = fn(_AT_FDCWD, os.fsencode(src), _AT_FDCWD, os.fsencode(dst), _RENAME_NOREPLACE)
    if rc == 0:
        return True
    err = ctypes.get_errno()
    if err == errno.EEXIST:
        raise FileExistsError(err, os.strerror(err), dst)
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), dst)


def publish(tmp: str | os.PathLike, path: str | os.PathLike, force: bool, what: str) -> None:
    """Make the complete file ``tmp`` (in the folder of ``path``) the file ``path``.

    Without ``force`` nothing that exists is replaced (see the module docstring); ``tmp``
    is left for the caller to remove.

    Raises:
        OutputExistsError: ``path`` exists (or appeared meanwhile) and ``force`` is False.
    """
    p = Path(path)
    if force:
        os.replace(tmp, p)
        return
    try:
        os.link(tmp, p)
        return
    except FileExistsError:
        raise _exists_error(what, p) from None
    except OSError as exc:  # no hard links here (FAT, some network file systems)
        if exc.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP, errno.EMLINK):
            raise
    try:
        if _rename_noreplace(os.fspath(tmp), os.fspath(p)):
            return
    except FileExistsError:
        raise _exists_error(what, p) from None
    if os.path.lexists(p):
        raise _exists_error(what, p)
    os.replace(tmp, p)


def atomic_write(
    path: Path, payload: bytes, force: bool | None = None, what: str = "output"
) -> Path:
    """Write ``payload`` to ``path`` through a temporary file in the same folder.

    Args:
        force: replace an existing file; None: :func:`replace_outputs` (the CLI's
            ``--force``, else False).

    Raises:
        OutputExistsError: the file exists (or appeared meanwhile) and replacing it was
            not asked for.
    """
    p = Path(path)
    force = replace_outputs(force)
    fd = tmp = None
    try:
        with deferred_signals():  # a stop now would leave a temporary file nobody removes
            try:
                fd, tmp = tempfile.mkstemp(
                    dir=p.parent if str(p.parent) else ".",
                    prefix=f".{p.name[:100]}.",
                    suffix=".tmp",
                )
            except OSError as exc:  # named by the file asked for, not the temporary one
                raise OSError(exc.errno, exc.strerror, str(p)) from None
        with os.fdopen(fd, "wb") as fh:
            fd = None  # the file object closes it
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _file_mode(p))
        publish(tmp, p, force, what)
    finally:
        if fd is not None:
            os.close(fd)
        if tmp is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
    return p
