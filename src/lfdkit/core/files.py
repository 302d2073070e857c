"""Writing files so that nothing is lost: atomic replacement and output paths checked before any work.

:func:`atomic_write` writes to a temporary file in the target's folder, flushes and ``fsync``s it,
then ``os.replace``s it onto the target: a reader sees either the old file or the complete new one,
a write that fails part-way (a full disk, a size limit, Ctrl-C) leaves the old file as it was, and of
two concurrent writers one complete file wins.

:func:`check_output_path` refuses, before any work starts, an output that is a folder, a device, in
a folder that does not exist or cannot be written, or the same file as one of the inputs.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO

__all__ = ["atomic_write", "check_output_path", "OutputPathError"]


class OutputPathError(ValueError):
    """An output path that lfdkit will not write to (a folder, a device, unwritable, or an input)."""


@contextlib.contextmanager
def atomic_write(path: str | Path, mode: str = "wb", encoding: str | None = None) -> Iterator[IO]:
    """Open a temporary file beside ``path``; on success it replaces ``path`` atomically.

    Parameters
    ----------
    path : str or Path
        The final file.
    mode : {"wb", "w"}
        Binary or text.
    encoding : str, optional
        Text encoding (``"utf-8"`` when ``mode="w"`` and not given).

    Yields
    ------
    file object
        Write to it; do not close it.  If the ``with`` block raises, the temporary file is removed
        and ``path`` is left untouched.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"mode must be 'wb' or 'w', got {mode!r}")
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        if mode == "w":
            fh = os.fdopen(fd, "w", encoding=encoding or "utf-8", newline="")
        else:
            fh = os.fdopen(fd, "wb")
        with fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        try:  # keep the permissions a plain open() would have given (mkstemp makes 0600)
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
        except OSError:
            pass
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def check_output_path(path: str | Path, inputs: Iterable[str | Path] = (), suffix: str | None = None) -> Path:
    """The output path, checked before any work starts.

    Parameters
    ----------
    path : str or Path
        Where a result will be written.
    inputs : iterable of str or Path
        Files the command reads; writing over one of them is refused.
    suffix : str, optional
        Appended when the name does not end with it (``".npz"`` for model files).

    Returns
    -------
    Path
        The path that will be written.

    Raises
    ------
    OutputPathError
        When the path is a folder or a device, its folder is missing, not a folder or not writable,
        or it is the same file as an input.
    """
    p = Path(path)
    if str(path).endswith(os.sep) or (p.exists() and p.is_dir()):
        raise OutputPathError(f"output {str(path)!r} is a folder; give a file name inside it")
    if p.exists() and not stat.S_ISREG(p.stat().st_mode):
        raise OutputPathError(f"output {str(path)!r} is not a regular file (a device or a pipe); give a file name")
    if suffix and p.suffix != suffix:
        p = p.with_name(p.name + suffix)
        if p.exists() and not stat.S_ISREG(p.stat().st_mode):
            raise OutputPathError(f"output {str(p)!r} is not a regular file; give another name")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.exists():
        ancestor = parent
        while not ancestor.exists() and ancestor != ancestor.parent:
            ancestor = ancestor.parent
        if not ancestor.is_dir():
            raise OutputPathError(f"cannot write {str(p)!r}: {str(ancestor)!r} is a file, not a folder")
        if not os.access(ancestor, os.W_OK | os.X_OK):
            raise OutputPathError(f"cannot write {str(p)!r}: folder {str(ancestor)!r} is not writable")
    elif not parent.is_dir():
        raise OutputPathError(f"cannot write {str(p)!r}: {str(parent)!r} is not a folder")
    elif not os.access(parent, os.W_OK | os.X_OK):
        raise OutputPathError(f"cannot write {str(p)!r}: folder {str(parent)!r} is not writable")
    if p.exists():
        for src in inputs:
            q = Path(src)
            try:
                if q.exists() and os.path.samefile(p, q):
                    raise OutputPathError(f"output {str(p)!r} is the input file {str(src)!r}; choose another name")
            except OSError:
                continue
    return p
