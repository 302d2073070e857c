"""Files lfdkit writes and the archives it reads: atomic replacement, output paths checked before any
work, and ``.npz`` archives read with their sizes checked before anything is allocated.

:func:`atomic_write` writes to a temporary file in the target's folder, flushes and ``fsync``s it,
then ``os.replace``s it onto the target (and ``fsync``s the folder, so that the rename survives a
crash): a reader sees either the old file or the complete new one,
a write that fails part-way (a full disk, a size limit, Ctrl-C) leaves the old file as it was, and of
two concurrent writers one complete file wins.

:func:`check_output_path` refuses, before any work starts, an output that is a folder, a device, in
a folder that does not exist or cannot be written, or the same file as one of the inputs.

:func:`read_npz` reads a NumPy ``.npz`` archive (a zip of ``.npy`` members) without pickle: it parses
every member's ``.npy`` header first (``numpy.lib.format.read_magic`` and
``read_array_header_1_0`` / ``_2_0``), checks that the dtype is a plain one, that the member's size in
the zip directory matches the header, and that the arrays together fit in ``max_bytes``, and only then
reads the data.  Every failure is an :class:`ArchiveError` (a ``ValueError``).
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import stat
import struct
import tempfile
import zipfile
import zlib
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO

import numpy as np

__all__ = [
    "atomic_write",
    "check_output_path",
    "OutputPathError",
    "read_npz",
    "ArchiveError",
    "NPY_MAGIC",
    "json_nesting_depth",
]

NPY_MAGIC = b"\x93NUMPY"
"""The first six bytes of a ``.npy`` file."""

_PLAIN_DTYPE_KINDS = "biufcUS"  # bool, integers, floats, complex, str, bytes: no objects, no records
_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*"', re.DOTALL)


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
        _fsync_folder(folder)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _fsync_folder(folder: Path) -> None:
    """Make the rename itself durable (where the platform allows opening a folder)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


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


class ArchiveError(ValueError):
    """An ``.npz`` archive that cannot be read safely; the message says why (callers name the file).

    ``names`` holds the member names (``.npy`` suffix removed) when the zip directory could be read,
    else None.
    """

    def __init__(self, message: str, names: list[str] | None = None):
        super().__init__(message)
        self.names = names


# errors that zipfile, zlib and numpy's header parser raise on damaged or foreign bytes
_READ_ERRORS = (
    OSError,
    EOFError,
    ValueError,
    TypeError,
    SyntaxError,
    OverflowError,
    KeyError,
    RuntimeError,
    NotImplementedError,
    struct.error,
    zlib.error,
    zipfile.BadZipFile,
)


def read_npz(path: str | Path, *, max_bytes: int, bytes_per_item: int | None = None) -> dict[str, np.ndarray]:
    """Read every array of an ``.npz`` archive, checking sizes before allocating anything.

    Parameters
    ----------
    path : str or Path
        The archive.
    max_bytes : int
        The most bytes the arrays may take together, computed from the ``.npy`` headers
        (product of the shape times the item size) before any data is read.
    bytes_per_item : int, optional
        Count every item as this many bytes instead of its dtype's size (8 for data that the caller
        converts to float64).

    Returns
    -------
    dict of str to ndarray
        One array per member, named without the ``.npy`` suffix, in archive order.

    Raises
    ------
    ArchiveError
        When the file is a bare ``.npy`` array or not a zip archive, a member is not an ``.npy``
        array (or appears twice), an array has an object or record dtype (only a pickle could hold
        it), a header disagrees with the member's size (truncated or padded), the arrays exceed
        ``max_bytes``, or the zip data is damaged (CRC mismatch).
    """
    p = Path(path)
    try:
        with open(p, "rb") as fh:
            start = fh.read(len(NPY_MAGIC))
    except OSError as exc:
        raise ArchiveError(f"cannot be opened ({type(exc).__name__}: {exc})") from None
    if start == NPY_MAGIC:
        raise ArchiveError("a single .npy array, not an .npz archive")
    try:
        with zipfile.ZipFile(p) as zf:
            members = _npy_headers(zf, max_bytes, bytes_per_item)
            return {name: _read_member(zf, info, *header) for name, (info, *header) in members.items()}
    except ArchiveError:
        raise
    except _READ_ERRORS as exc:
        raise ArchiveError(f"{type(exc).__name__}: {exc}") from None


def _npy_headers(zf: zipfile.ZipFile, max_bytes: int, bytes_per_item: int | None) -> dict[str, tuple]:
    """Parse every member's ``.npy`` header; check dtypes, sizes and the total against ``max_bytes``."""
    members: dict[str, tuple] = {}
    infos = zf.infolist()
    names = [i.filename[: -len(".npy")] if i.filename.endswith(".npy") else i.filename for i in infos]
    total = 0
    for info in infos:
        name = info.filename
        if not name.endswith(".npy") or info.is_dir():
            raise ArchiveError(f"member {name!r} is not an .npy array", names)
        key = name[: -len(".npy")]
        if key in members:
            raise ArchiveError(f"member {name!r} appears twice", names)
        with zf.open(info) as fh:
            try:
                version = np.lib.format.read_magic(fh)
            except ValueError:
                raise ArchiveError(f"member {name!r} is not an .npy array (no NUMPY magic)") from None
            if version == (1, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_1_0(fh)
            elif version == (2, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_2_0(fh)
            else:
                raise ArchiveError(f"member {name!r} has .npy format version {version}, not 1.0 or 2.0")
            offset = fh.tell()
        if dtype.hasobject or dtype.kind not in _PLAIN_DTYPE_KINDS or dtype.fields is not None:
            raise ArchiveError(f"array {key!r} has dtype {dtype}, which only a pickle could hold")
        if not all(isinstance(n, int) and n >= 0 for n in shape):
            raise ArchiveError(f"array {key!r} has an invalid shape {shape!r}")
        nbytes = math.prod(shape) * dtype.itemsize
        total += math.prod(shape) * (bytes_per_item or dtype.itemsize)
        if total > max_bytes:
            raise ArchiveError(
                f"array {key!r} of shape {shape} brings the arrays to {total:,} bytes, "
                f"over the limit of {max_bytes:,} bytes (max_bytes)",
                names,
            )
        if info.file_size != offset + nbytes:
            raise ArchiveError(
                f"member {name!r} holds {info.file_size - offset:,} data bytes, its header claims {nbytes:,} "
                f"(shape {shape}, dtype {dtype}): truncated or damaged"
            )
        members[key] = (info, shape, fortran, dtype, offset, nbytes)
    return members


def _read_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, shape, fortran, dtype, offset, nbytes) -> np.ndarray:
    """The data of one member whose header was checked by :func:`_npy_headers`."""
    buf = bytearray(nbytes)
    with zf.open(info) as fh:
        fh.read(offset)
        got = fh.readinto(buf) if nbytes else 0
        if got != nbytes or fh.read(1):  # reading to the end also checks the zip CRC
            raise ArchiveError(f"member {info.filename!r} is truncated")
    if dtype.itemsize == 0:
        return np.zeros(shape, dtype=dtype)
    flat = np.frombuffer(buf, dtype=dtype)
    return flat.reshape(shape[::-1]).transpose() if fortran else flat.reshape(shape)


def json_nesting_depth(text: str) -> int:
    """Deepest nesting of ``[`` / ``{`` in a JSON text, counted without recursing.

    String literals are skipped, so brackets inside strings do not count.  Check this against a
    limit before ``json.loads``, whose parser recurses once per level (a text nested 100 000 deep
    raises ``RecursionError``).

    Parameters
    ----------
    text : str
        The JSON text (it need not be valid).

    Returns
    -------
    int
        The largest number of brackets open at once (0 for a scalar).
    """
    bare = _JSON_STRING.sub('""', text).encode("utf-8", "replace")
    codes = np.frombuffer(bare, dtype=np.uint8)
    step = np.isin(codes, (91, 123)).astype(np.int64) - np.isin(codes, (93, 125)).astype(np.int64)
    return int(np.cumsum(step).max(initial=0))
