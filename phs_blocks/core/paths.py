"""The one check of a path a user gives, before anything is built or run.

A file to read must be a regular file that can be opened (not a folder, a FIFO, a socket or a
device: opening a FIFO waits for a writer forever); a file or folder to write must have a
folder above it in which a file can be created (tried, not guessed: ``os.access`` says yes to a
superuser everywhere) and must not be a folder, resp. a file, already. An empty string is no
path (``Path("")`` is the working folder). Every refusal is a :class:`PhsBlocksError` whose path
is the path as given.
"""

from __future__ import annotations

import os
import shutil
import stat
import tempfile
from pathlib import Path
from typing import Any

from .errors import PhsBlocksError

#: What a path may be given as.
PathLike = str | os.PathLike


def as_path(path: Any, what: str = "path") -> Path:
    """``path`` (a non-empty string or path object) as a :class:`Path`.

    Raises
    ------
    PhsBlocksError
        For anything else, naming ``what``.
    """
    if isinstance(path, os.PathLike):
        path = os.fspath(path)
    if isinstance(path, bytes):
        path = os.fsdecode(path)
    if not isinstance(path, str):
        raise PhsBlocksError(f"expected a file path (a string or a path), got {_kind(path)}", what)
    if not path.strip():
        raise PhsBlocksError("an empty string is no file path", what)
    if "\0" in path:
        raise PhsBlocksError("a file path cannot hold a NUL character", what)
    return Path(path)


def readable_file(path: Any, what: str = "path") -> Path:
    """``path`` if it is a regular file that can be read (opened and closed here).

    Raises
    ------
    PhsBlocksError
        For a missing file, a folder, a FIFO, socket or device, or a file that cannot be opened;
        the error's path is the path as given.
    """
    path = as_path(path, what)
    where = str(path)
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise PhsBlocksError("file not found", where) from None
    except OSError as err:
        raise PhsBlocksError(f"cannot read: {err.strerror or err}", where) from None
    if stat.S_ISDIR(mode):
        raise PhsBlocksError("is a folder, not a file", where)
    if not stat.S_ISREG(mode):
        kind = "a FIFO (named pipe)" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode) else "a device"
        raise PhsBlocksError(f"is {kind}, not a regular file", where)
    try:
        with open(path, "rb"):
            pass
    except OSError as err:
        raise PhsBlocksError(f"cannot read: {err.strerror or err}", where) from None
    return path


def writable_folder(path: Any, what: str = "path") -> Path:
    """``path`` if results can be written to the folder it names.

    It may not exist yet (it is created when the results are written); then its nearest
    existing parent must be a folder in which a file can be created. Nothing is left on disk.

    Raises
    ------
    PhsBlocksError
        Naming the path as given.
    """
    out = as_path(path, what)
    if out.exists() and not out.is_dir():
        raise PhsBlocksError("exists and is not a folder", str(out))
    base = out
    while not base.exists() and base != base.parent:
        base = base.parent
    if not base.is_dir():
        raise PhsBlocksError(f"cannot create a folder here: {base} is a file", str(out))
    _probe(base, out)
    return out


def writable_file(path: Any, what: str = "path", suffix: str | None = None) -> Path:
    """``path`` if a file can be written there: its folder exists and takes a new file, and it
    is not a folder nor anything but a regular file already (``suffix``: the name must end so).

    Raises
    ------
    PhsBlocksError
        Naming the path as given.
    """
    out = as_path(path, what)
    if suffix is not None and out.suffix != suffix:
        raise PhsBlocksError(f"the file name must end in {suffix}", str(out))
    try:
        mode = os.stat(out).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as err:
        raise PhsBlocksError(f"cannot write there: {err.strerror or err}", str(out)) from None
    if mode is not None and stat.S_ISDIR(mode):
        raise PhsBlocksError("is a folder; give a file name", str(out))
    if mode is not None and not stat.S_ISREG(mode):
        raise PhsBlocksError("exists and is not a regular file", str(out))
    folder = out.parent
    if not folder.is_dir():
        raise PhsBlocksError("no such folder" if not folder.exists() else "is not a folder", str(folder))
    _probe(folder, out)
    return out


def _probe(folder: Path, out: Path) -> None:
    """Create and remove a file in ``folder``, or refuse ``out``."""
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".phs-blocks-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as err:
        where = "" if folder == out else f" (in {folder})"
        raise PhsBlocksError(f"cannot write there{where}: {err.strerror or err}", str(out)) from None


def _kind(value: Any) -> str:
    if value is None:
        return "nothing (None)"
    return f"{type(value).__name__} ({value!r})"[:80]


def move_into_place(staged: Path, target: Path) -> Path:
    """Put the finished file ``staged`` at ``target`` at once: copied next to it under a hidden
    name, then renamed over it, so that a failure or an interrupt leaves the earlier file or
    none, never a half-written one.

    Raises
    ------
    PhsBlocksError
        When ``target`` cannot be written (naming it).
    """
    target = Path(target)
    partial = target.with_name(f".{target.name}.partial")
    try:
        shutil.copyfile(staged, partial)
        os.replace(partial, target)
    except OSError as err:
        raise PhsBlocksError(f"cannot write there: {err.strerror or err}", str(target)) from None
    finally:
        if partial.exists():
            partial.unlink()
    return target
