"""CSV and NPZ files of user recordings (import and export of a :class:`~lfdkit.core.DemoSet`).

CSV layout
----------
A text file with comma-separated values, one sample per row, in this order:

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

NPZ layout
----------
A NumPy ``.npz`` archive (read with ``allow_pickle=False``) holding, for
demonstrations ``i = 0 .. n-1`` (numbered without gaps):

* ``demo_{i}_t``: (N_i,) time stamps; ``demo_{i}_x``: (N_i, D) positions;
* optionally ``demo_{i}_xdot``, ``demo_{i}_xddot`` (N_i, D) and ``demo_{i}_q`` (N_i, 4);
* optionally ``name`` and ``units`` (0-d string arrays) and ``dt`` (0-d float).

Task frames (``Demonstration.frames``) are stored by neither format; saving a
set that has frames raises ``ValueError``.
"""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

import numpy as np

from lfdkit.core.demonstration import Demonstration, DemoSet

__all__ = ["load_csv", "save_csv", "load_npz", "save_npz", "load_recording", "save_recording"]

_META_KEYS = ("name", "units", "dt")
_NPZ_KEY = re.compile(r"^demo_(\d+)_(t|x|xdot|xddot|q)$")
_Q_COLUMNS = ["qw", "qx", "qy", "qz"]


# ---- dispatch ------------------------------------------------------------------------------
def load_recording(path: str | Path) -> DemoSet:
    """Load a ``.csv`` or ``.npz`` recording (see the module docstring for the layouts)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".csv":
        return load_csv(p)
    if suffix == ".npz":
        return load_npz(p)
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
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with open(p, "w", newline="", encoding="utf-8") as fh:
        for key, value in (("name", demos.name), ("units", demos.units), ("dt", repr(float(demos.dt)))):
            if "\n" in str(value) or "\r" in str(value):
                raise ValueError(f"the set's {key} must fit on one line, got {value!r}")
            fh.write(f"# {key}: {value}\n")
        fh.write(",".join(header) + "\n")
        for i, demo in enumerate(demos):
            cols = [demo.t, *demo.x.T]
            for g in groups:
                cols += list(getattr(demo, g).T)
            for row in np.column_stack(cols):
                fh.write(f"{i}," + ",".join(repr(float(v)) for v in row) + "\n")
    return p


def load_csv(path: str | Path) -> DemoSet:
    """Read a CSV recording (layout in the module docstring)."""
    p = _existing(path)
    text = p.read_text(encoding="utf-8")
    meta: dict[str, str] = {}
    lines = text.splitlines()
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
    reader = csv.reader(io.StringIO("\n".join(lines[start:])))
    header = [h.strip() for h in next(reader)]
    d, groups = _parse_header(header, p)
    rows = []
    for lineno, row in enumerate(reader, start=start + 2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise ValueError(f"{p}, line {lineno}: expected {len(header)} values, got {len(row)}")
        try:
            rows.append([float(c) for c in row])
        except ValueError:
            bad = next(c for c in row if not _is_float(c))
            raise ValueError(f"{p}, line {lineno}: {bad!r} is not a number") from None
    if not rows:
        raise ValueError(f"{p}: the file has a header but no data rows")
    data = np.asarray(rows)
    labels = data[:, 0]
    if np.any(labels != np.round(labels)):
        i = int(np.argmax(labels != np.round(labels)))
        raise ValueError(f"{p}: the demo column must hold integer labels, got {labels[i]!r}")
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
        try:
            demos.append(Demonstration(**fields))
        except ValueError as exc:
            raise ValueError(f"{p}, demo {int(label)}: {exc}") from None
    return _make_set(demos, meta, p)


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
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with open(p, "wb") as fh:  # a file handle keeps numpy from appending ".npz" to other suffixes
        np.savez(fh, **arrays)
    return p


def load_npz(path: str | Path) -> DemoSet:
    """Read an NPZ recording (layout in the module docstring)."""
    p = _existing(path)
    try:
        archive = np.load(p, allow_pickle=False)
    except Exception as exc:  # zipfile / numpy raise several types for foreign content
        raise ValueError(f"{p} is not a readable .npz archive: {exc}") from None
    with archive:
        if not hasattr(archive, "files"):
            raise ValueError(f"{p} holds a single array, not an .npz archive of demo_i_t, demo_i_x arrays")
        per_demo: dict[int, dict[str, np.ndarray]] = {}
        meta: dict[str, str] = {}
        for key in archive.files:
            m = _NPZ_KEY.match(key)
            if m:
                try:
                    per_demo.setdefault(int(m.group(1)), {})[m.group(2)] = archive[key]
                except ValueError as exc:
                    raise ValueError(f"{p}: array {key!r} cannot be read without pickle: {exc}") from None
            elif key in _META_KEYS:
                value = archive[key]
                if value.ndim != 0:
                    raise ValueError(f"{p}: {key!r} must be a scalar, got shape {value.shape}")
                meta[key] = str(value.item())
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
        try:
            demos.append(Demonstration(**fields))
        except ValueError as exc:
            raise ValueError(f"{p}, demo {i}: {exc}") from None
    return _make_set(demos, meta, p)


# ---- shared helpers ------------------------------------------------------------------------
def _existing(path: str | Path) -> Path:
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"recording not found: {p}")
    return p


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
