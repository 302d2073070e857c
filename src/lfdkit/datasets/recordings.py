"""CSV and NPZ files of user recordings (import and export of a :class:`~lfdkit.core.DemoSet`).

CSV layout
----------
A UTF-8 text file (a byte-order mark, as Excel writes, is accepted) with
comma-separated values, one sample per row, in this order:

1. optional metadata lines before the header, each ``# key: value`` with key
   ``name``, ``units`` or ``dt`` (the set's nominal sampling period in
   seconds); any other line starting with ``#`` is a comment and is ignored;
2. one header row naming the columns, exactly
   ``demo,t,x1,...,xD[,xdot1,...,xdotD][,xddot1,...,xddotD][,qw,qx,qy,qz]``
   (brackets mark optional groups; D >= 1; the groups keep this order);
3. the data rows: ``demo`` is an integer label of the demonstration the row
   belongs to, ``t`` the time stamp in seconds, then the position components,
   optionally the velocity and acceleration components (same D) and
   optionally a unit quaternion, scalar first.

Demonstrations appear in the order of their first row; within one
demonstration the rows keep the file order and their ``t`` must be strictly
increasing.  Every cell must hold a number.  Written files use labels
``0..n-1`` and ``repr``-exact numbers (17 significant digits).

Files written by :func:`save_csv` start with the line ``# lfdkit-csv 1 ...``
and end with ``# lfdkit rows=N sha256=HEX``: the number of data rows and the
SHA-256 of every line before it (UTF-8, each line ended by ``\n``, so a change
of line endings does not matter).  When the first line is present,
:func:`load_csv` requires the last line and checks both, so a file cut short
(even at a line boundary) or edited raises ``ValueError``; to load a file
edited on purpose, delete those two lines.  Files without the first line
(other people's CSVs) load without the check.

NPZ layout
----------
A NumPy ``.npz`` archive (read with ``allow_pickle=False``) holding, for
demonstrations ``i = 0 .. n-1`` (numbered without gaps):

* ``demo_{i}_t``: (N_i,) time stamps; ``demo_{i}_x``: (N_i, D) positions;
* optionally ``demo_{i}_xdot``, ``demo_{i}_xddot`` (N_i, D) and ``demo_{i}_q`` (N_i, 4);
* optionally ``name`` and ``units`` (0-d string arrays) and ``dt`` (0-d float).

The zip archive carries a CRC per member and its directory at the end, so a
cut or damaged file raises ``ValueError``.

Both formats
------------
Task frames (``Demonstration.frames``) are stored by neither format; saving a
set that has frames raises ``ValueError``.  Saving checks the path first
(:func:`lfdkit.core.files.check_output_path`: not a folder, not a device, in a
writable folder) and writes through :func:`lfdkit.core.files.atomic_write`: a
save that fails part-way leaves the previous file as it was.

Loading estimates the memory of the numeric data before parsing it (rows x
columns x 8 bytes, from the CSV's line count and header, or from the NPZ's
``.npy`` headers) and raises ``ValueError`` naming the figure when it exceeds
``max_bytes`` (:data:`DATA_MAX_BYTES` by default).  Quaternions must have unit
norm within :data:`lfdkit.core.validation.QUATERNION_TOLERANCE`; with
``normalize_quaternions=True`` rows within :data:`QUATERNION_NORMALIZE_TOLERANCE`
of unit norm (e.g. written to 4 decimals) are divided by their norm instead.
"""

from __future__ import annotations

import csv
import hashlib
import re
from pathlib import Path

import numpy as np

from lfdkit.core.demonstration import Demonstration, DemoSet
from lfdkit.core.files import ArchiveError, atomic_write, check_output_path, read_npz
from lfdkit.core.validation import check_quaternions

__all__ = [
    "load_csv",
    "save_csv",
    "load_npz",
    "save_npz",
    "load_recording",
    "save_recording",
    "DATA_MAX_BYTES",
    "QUATERNION_NORMALIZE_TOLERANCE",
]

DATA_MAX_BYTES = 2**28
"""Default cap (256 MiB) on a recording's numeric data, rows x columns x 8 bytes, checked before parsing."""
QUATERNION_NORMALIZE_TOLERANCE = 1e-2
"""With ``normalize_quaternions=True``, rows whose norm is within this of 1 are normalised; others are refused."""

_CSV_MARKER = "# lfdkit-csv 1 (the last line counts the data rows and holds the SHA-256 of the lines before it)"
_CSV_MARKER_PREFIX = "# lfdkit-csv"
_CSV_TRAILER = re.compile(r"^#\s*lfdkit rows=(\d+) sha256=([0-9a-f]{64})\s*$")
_META_KEYS = ("name", "units", "dt")
_NPZ_KEY = re.compile(r"^demo_(\d+)_(t|x|xdot|xddot|q)$")
_Q_COLUMNS = ["qw", "qx", "qy", "qz"]


# ---- dispatch ------------------------------------------------------------------------------
def load_recording(
    path: str | Path, *, normalize_quaternions: bool = False, max_bytes: int = DATA_MAX_BYTES
) -> DemoSet:
    """Load a ``.csv`` or ``.npz`` recording (see the module docstring for the layouts).

    Parameters
    ----------
    path : str or Path
        A file ending in ``.csv`` or ``.npz``.
    normalize_quaternions : bool, default False
        Divide quaternions whose norm is within :data:`QUATERNION_NORMALIZE_TOLERANCE` of 1 by
        their norm (e.g. written to 4 decimals) instead of refusing them.
    max_bytes : int, default :data:`DATA_MAX_BYTES`
        Refuse files whose numeric data (rows x columns x 8 bytes) would exceed this.

    Returns
    -------
    DemoSet

    Raises
    ------
    ValueError
        For malformed, truncated or edited content (the message names the file), or data over
        ``max_bytes``.
    FileNotFoundError
        When the file does not exist.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".csv":
        return load_csv(p, normalize_quaternions=normalize_quaternions, max_bytes=max_bytes)
    if suffix == ".npz":
        return load_npz(p, normalize_quaternions=normalize_quaternions, max_bytes=max_bytes)
    raise ValueError(f"a recording must be a .csv or .npz file, got {str(p)!r}")


def save_recording(demos: DemoSet, path: str | Path) -> Path:
    """Write ``demos`` to a ``.csv`` or ``.npz`` file chosen by the suffix; returns the path."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".csv":
        return save_csv(demos, p)
    if suffix == ".npz":
        return save_npz(demos, p)
    raise ValueError(f"a recording must be a .csv or .npz file, got {str(p)!r}")


# ---- CSV --------------------------------------------------------------------------------------
def save_csv(demos: DemoSet, path: str | Path) -> Path:
    """Write ``demos`` as CSV (layout in the module docstring).

    A group of columns (velocities, accelerations, quaternions) is written
    when every demonstration has it; a set where only some have it raises
    ``ValueError`` (a CSV row cannot leave cells empty).
    """
    _check_saveable(demos)
    d = demos.n_dims
    groups = [g for g in ("xdot", "xddot", "q") if _all_or_none(demos, g)]
    header = ["demo", "t"] + [f"x{j + 1}" for j in range(d)]
    for g in groups:
        header += _Q_COLUMNS if g == "q" else [f"{g}{j + 1}" for j in range(d)]
    for key, value in (("name", demos.name), ("units", demos.units)):
        if "\n" in str(value) or "\r" in str(value):
            raise ValueError(f"the set's {key} must fit on one line, got {value!r}")
    p = check_output_path(path)  # not a folder, not a device, a writable folder
    p.parent.mkdir(parents=True, exist_ok=True)
    digest = hashlib.sha256()
    n_rows = 0
    with atomic_write(p, "w", encoding="utf-8") as fh:

        def emit(line: str) -> None:
            text = line + "\n"
            digest.update(text.encode("utf-8"))
            fh.write(text)

        emit(_CSV_MARKER)
        for key, value in (("name", demos.name), ("units", demos.units), ("dt", repr(float(demos.dt)))):
            emit(f"# {key}: {value}")
        emit(",".join(header))
        for i, demo in enumerate(demos):
            cols = [demo.t, *demo.x.T]
            for g in groups:
                cols += list(getattr(demo, g).T)
            for row in np.column_stack(cols):
                emit(f"{i}," + ",".join(repr(float(v)) for v in row))
                n_rows += 1
        fh.write(f"# lfdkit rows={n_rows} sha256={digest.hexdigest()}\n")
    return p


def load_csv(
    path: str | Path, *, normalize_quaternions: bool = False, max_bytes: int = DATA_MAX_BYTES
) -> DemoSet:
    """Read a CSV recording (layout in the module docstring).

    Parameters are those of :func:`load_recording`.  A file written by :func:`save_csv` is checked
    against its last line (row count and SHA-256): a cut or edited file raises ``ValueError``.
    """
    p = _existing(path)
    n_lines, n_cols = _csv_extent(p)
    estimate = n_lines * n_cols * 8
    if estimate > max_bytes:
        raise ValueError(
            f"{p}: about {n_lines:,} lines x {n_cols} columns x 8 bytes = {estimate:,} bytes, over the limit of "
            f"{max_bytes:,} bytes; pass max_bytes= to load it anyway"
        )
    raw = p.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ValueError(
            f"{p}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}: {exc.reason}); "
            "save the CSV as UTF-8"
        ) from None
    del raw
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    del text
    if lines and lines[0].startswith(_CSV_MARKER_PREFIX):
        lines = _check_trailer(lines, p)
    meta: dict[str, str] = {}
    start = 0
    for start, line in enumerate(lines):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            m = re.match(r"#\s*(\w+)\s*:\s*(.*)$", stripped)
            if m and m.group(1) in _META_KEYS:
                meta[m.group(1)] = m.group(2).strip()
            continue
        break
    else:
        raise ValueError(f"{p}: no header row found (expected 'demo,t,x1,...')")
    header = [h.strip() for h in _split_row(lines[start], p, start + 1)]
    d, groups = _parse_header(header, p)
    body = [(n, line) for n, line in enumerate(lines[start + 1 :], start=start + 2) if line.strip()]
    if not body:
        raise ValueError(f"{p}: the file has a header but no data rows")
    data = np.empty((len(body), len(header)))
    k = 0
    for lineno, line in body:
        row = _split_row(line, p, lineno)
        if all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise ValueError(f"{p}, line {lineno}: expected {len(header)} values, got {len(row)}")
        try:
            data[k] = [float(c) for c in row]
        except ValueError:
            bad = next(c for c in row if not _is_float(c))
            raise ValueError(f"{p}, line {lineno}: {bad!r} is not a number") from None
        k += 1
    del body, lines
    if k == 0:
        raise ValueError(f"{p}: the file has a header but no data rows")
    data = data[:k]
    labels = data[:, 0]
    if not np.all(np.isfinite(labels)) or np.any(labels != np.round(labels)):
        i = int(np.argmax(~np.isfinite(labels) | (labels != np.round(labels))))
        raise ValueError(f"{p}: the demo column must hold integer labels, got {float(labels[i])!r}")
    _, first = np.unique(labels, return_index=True)
    order = labels[np.sort(first)]
    demos = []
    for label in order:
        block = data[labels == label]
        fields = {"t": block[:, 1], "x": block[:, 2 : 2 + d]}
        col = 2 + d
        for g in groups:
            width = 4 if g == "q" else d
            fields[g] = block[:, col : col + width]
            col += width
        demos.append(_demonstration(fields, f"{p}, demo {int(label)}", normalize_quaternions))
    return _make_set(demos, meta, p)


def _csv_extent(path: Path) -> tuple[int, int]:
    """Lines and header columns of a CSV, read in 1 MiB chunks (the memory estimate before parsing)."""
    n_newlines = n_returns = 0
    last = b""
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            n_newlines += chunk.count(b"\n")
            n_returns += chunk.count(b"\r")
            last = chunk[-1:]
        fh.seek(0)
        n_cols = 1
        for _ in range(10_000):  # the header follows a few metadata lines
            line = fh.readline(1 << 20)
            if not line:
                break
            stripped = line.lstrip(b"\xef\xbb\xbf").strip()
            if stripped and not stripped.startswith(b"#"):
                n_cols = stripped.count(b",") + 1
                break
    n_lines = (n_newlines or n_returns) + (1 if last not in (b"", b"\n", b"\r") else 0)
    return n_lines, n_cols


def _check_trailer(lines: list[str], path: Path) -> list[str]:
    """Check the row count and SHA-256 of a file written by :func:`save_csv`; return the lines before it."""
    last = len(lines) - 1
    while last >= 0 and not lines[last].strip():
        last -= 1
    m = _CSV_TRAILER.match(lines[last]) if last > 0 else None
    if m is None:
        raise ValueError(
            f"{path}: written by lfdkit but its last line is not '# lfdkit rows=N sha256=...': the file was cut "
            "short (truncated) or had lines added; to load a file edited on purpose, delete its first line "
            f"({_CSV_MARKER_PREFIX} ...)"
        )
    content = lines[:last]
    rows = sum(1 for line in content if line.strip() and not line.lstrip().startswith("#"))
    expected = int(m.group(1))
    if rows - 1 != expected:  # the header row is not counted
        raise ValueError(
            f"{path}: has {rows - 1} data rows, its last line says {expected}: the file was cut short or edited"
        )
    digest = hashlib.sha256()
    for line in content:
        digest.update((line + "\n").encode("utf-8"))
    if digest.hexdigest() != m.group(2):
        raise ValueError(
            f"{path}: SHA-256 mismatch, the file was modified or damaged after lfdkit wrote it; to load a file "
            f"edited on purpose, delete its first ({_CSV_MARKER_PREFIX} ...) and last (# lfdkit rows=...) lines"
        )
    return content


def _split_row(line: str, path: Path, lineno: int) -> list[str]:
    """One CSV row split into cells (quotes handled by :mod:`csv`)."""
    try:
        return next(csv.reader([line]), [])
    except csv.Error as exc:
        raise ValueError(f"{path}, line {lineno}: {exc}") from None


def _parse_header(header: list[str], path: Path) -> tuple[int, list[str]]:
    """Check the header row; return D and the optional groups present, in order."""
    layout = "demo,t,x1..xD[,xdot1..xdotD][,xddot1..xddotD][,qw,qx,qy,qz]"
    if header[:2] != ["demo", "t"]:
        raise ValueError(f"{path}: the header must start with 'demo,t', got {','.join(header[:2])!r}; layout {layout}")
    rest = header[2:]
    d = 0
    while d < len(rest) and rest[d] == f"x{d + 1}":
        d += 1
    if d == 0:
        raise ValueError(f"{path}: the header needs position columns x1..xD after 'demo,t'; layout {layout}")
    rest = rest[d:]
    groups = []
    for g in ("xdot", "xddot"):
        names = [f"{g}{j + 1}" for j in range(d)]
        if rest[:1] == [names[0]]:
            if rest[:d] != names:
                raise ValueError(f"{path}: expected columns {','.join(names)}, got {','.join(rest[:d])}")
            groups.append(g)
            rest = rest[d:]
    if rest[:1] == ["qw"]:
        if rest[:4] != _Q_COLUMNS:
            raise ValueError(f"{path}: expected columns qw,qx,qy,qz, got {','.join(rest[:4])}")
        groups.append("q")
        rest = rest[4:]
    if rest:
        raise ValueError(f"{path}: unexpected header columns {rest} for D = {d}; layout {layout}")
    return d, groups


# ---- NPZ --------------------------------------------------------------------------------------
def save_npz(demos: DemoSet, path: str | Path) -> Path:
    """Write ``demos`` as NPZ (layout in the module docstring)."""
    _check_saveable(demos)
    arrays: dict[str, np.ndarray] = {
        "name": np.asarray(str(demos.name)),
        "units": np.asarray(str(demos.units)),
        "dt": np.asarray(float(demos.dt)),
    }
    for i, demo in enumerate(demos):
        for g in ("t", "x", "xdot", "xddot", "q"):
            value = getattr(demo, g)
            if value is not None:
                arrays[f"demo_{i}_{g}"] = np.asarray(value)
    p = check_output_path(path)  # not a folder, not a device, a writable folder
    p.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(p) as fh:  # a file handle also keeps numpy from appending ".npz" to other suffixes
        np.savez(fh, **arrays)
    return p


def load_npz(
    path: str | Path, *, normalize_quaternions: bool = False, max_bytes: int = DATA_MAX_BYTES
) -> DemoSet:
    """Read an NPZ recording (layout in the module docstring).

    Parameters are those of :func:`load_recording`; the arrays' sizes are checked against
    ``max_bytes`` from their ``.npy`` headers before any is read.
    """
    p = _existing(path)
    try:
        archive = read_npz(p, max_bytes=max_bytes, bytes_per_item=8)
    except ArchiveError as exc:
        if "single .npy array" in str(exc):
            raise ValueError(f"{p} holds a single array, not an .npz archive of demo_i_t, demo_i_x arrays") from None
        if "(max_bytes)" in str(exc):
            raise ValueError(f"{p}: {exc}; pass max_bytes= to load it anyway") from None
        raise ValueError(f"{p} is not a readable .npz archive: {exc}") from None
    per_demo: dict[int, dict[str, np.ndarray]] = {}
    meta: dict[str, str] = {}
    for key, value in archive.items():
        m = _NPZ_KEY.match(key)
        if m:
            per_demo.setdefault(int(m.group(1)), {})[m.group(2)] = value
        elif key in _META_KEYS:
            if value.ndim != 0:
                raise ValueError(f"{p}: {key!r} must be a scalar, got shape {value.shape}")
            item = value.item()
            meta[key] = item.decode("utf-8", "replace") if isinstance(item, bytes) else str(item)
        else:
            raise ValueError(
                f"{p}: unexpected array {key!r}; accepted names are demo_<i>_t, demo_<i>_x, "
                f"demo_<i>_xdot, demo_<i>_xddot, demo_<i>_q, name, units, dt"
            )
    if not per_demo:
        raise ValueError(f"{p}: no demonstrations (expected arrays demo_0_t, demo_0_x, ...)")
    idx = sorted(per_demo)
    if idx != list(range(len(idx))):
        raise ValueError(f"{p}: demonstrations must be numbered 0..{len(idx) - 1} without gaps, got {idx}")
    demos = []
    for i in idx:
        fields = per_demo[i]
        missing = [g for g in ("t", "x") if g not in fields]
        if missing:
            raise ValueError(f"{p}: demo {i} lacks {', '.join(f'demo_{i}_{g}' for g in missing)}")
        demos.append(_demonstration(fields, f"{p}, demo {i}", normalize_quaternions))
    return _make_set(demos, meta, p)


# ---- shared helpers ------------------------------------------------------------------------
def _existing(path: str | Path) -> Path:
    p = Path(path)
    if p.exists() and not p.is_file():
        raise ValueError(f"{p} is not a regular file (a folder, a device or a pipe); give a recording file")
    if not p.is_file():
        raise FileNotFoundError(f"recording not found: {p}")
    return p


def _demonstration(fields: dict[str, np.ndarray], where: str, normalize_quaternions: bool) -> Demonstration:
    """A :class:`Demonstration` from loaded arrays; errors name ``where`` (file and demo)."""
    q = fields.get("q")
    if q is not None:
        fields = dict(fields, q=_unit_quaternions(q, where, normalize_quaternions))
    try:
        return Demonstration(**fields)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{where}: {exc}") from None


def _unit_quaternions(q: np.ndarray, where: str, normalize: bool) -> np.ndarray:
    """Check (or, with ``normalize``, normalise near-unit) quaternions of shape (N, 4)."""
    try:
        q = np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: q must hold numbers, got dtype {np.asarray(q).dtype}") from None
    if q.ndim != 2 or q.shape[1] != 4 or not np.all(np.isfinite(q)):
        return q  # Demonstration reports the shape or the non-finite values
    norms = np.linalg.norm(q, axis=1)
    near = np.abs(norms - 1.0) <= QUATERNION_NORMALIZE_TOLERANCE
    if normalize:
        if not near.all():
            i = int(np.argmax(~near))
            raise ValueError(
                f"{where}: |q[{i}]| = {norms[i]:.9g} is too far from 1 to be a rounded unit quaternion "
                f"(normalize_quaternions accepts norms within {QUATERNION_NORMALIZE_TOLERANCE:g} of 1)"
            )
        return q / norms[:, None]
    try:
        return check_quaternions(q, "q")
    except ValueError as exc:
        hint = ""
        if near.all():
            hint = (
                "; to normalise near-unit quaternions (e.g. written to 4 decimals) on load, pass "
                "normalize_quaternions=True (load_recording, load_dataset, load_demos)"
            )
        raise ValueError(f"{where}: {exc}{hint}") from None


def _make_set(demos: list[Demonstration], meta: dict[str, str], path: Path) -> DemoSet:
    dt = None
    if meta.get("dt"):
        try:
            dt = float(meta["dt"])
        except ValueError:
            raise ValueError(f"{path}: dt must be a number, got {meta['dt']!r}") from None
    name = meta.get("name") or path.stem
    try:
        return DemoSet(tuple(demos), name=name, units=meta.get("units", ""), dt=dt, meta={"source": str(path)})
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None


def _check_saveable(demos: DemoSet) -> None:
    if not isinstance(demos, DemoSet):
        raise ValueError(f"demos must be a DemoSet, got {type(demos).__name__}")
    if any(demo.frames for demo in demos):
        raise ValueError(
            "recordings do not store task frames; drop them first, e.g. demos.map(lambda d: d.replace(frames=()))"
        )


def _all_or_none(demos: DemoSet, field: str) -> bool:
    have = [getattr(demo, field) is not None for demo in demos]
    if any(have) and not all(have):
        missing = [i for i, h in enumerate(have) if not h]
        raise ValueError(
            f"a CSV recording needs {field!r} in every demonstration or in none; demos {missing} lack it"
        )
    return all(have)


def _is_float(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True
