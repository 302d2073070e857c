"""Reader for the demonstration files of the ds-opt MATLAB toolbox.

Format (MATLAB v5 ``.mat``, read with :func:`scipy.io.loadmat`):

* ``data``: a cell array with one demonstration per cell; each cell is a
  ``2 D x N`` array whose first ``D`` rows are positions and last ``D`` rows
  velocities, columns being samples in time order;
* ``dt`` (optional): the sampling period in seconds.

Where the file has no ``dt``, the period is taken as 0.01 s (the ds-opt
recordings are sampled at about 100 Hz) unless the caller passes ``dt``;
``DemoSet.meta["dt_estimate"]`` gives the least-squares period
``sum(dx . v) / sum(v . v)`` recovered from position differences and velocities,
for information (it is noisy because the toolbox smooths its velocities).
Time stamps are ``arange(N) * dt``.  Three-dimensional sets are in metres;
other dimensions get empty units (the toolbox does not state them).

lfdkit ships none of these files: the caller gives the path.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from lfdkit.core.demonstration import Demonstration, DemoSet
from lfdkit.core.validation import check_positive

__all__ = ["load_dsopt", "DSOPT_DEFAULT_DT", "DSOPT_MAX_BYTES"]

DSOPT_DEFAULT_DT = 0.01
"""Sampling period assumed when a ds-opt file has no ``dt`` (seconds)."""


DSOPT_MAX_BYTES = 2**28
"""Default cap (256 MiB) on the size of a ds-opt file, checked before it is read."""


def load_dsopt(path: str | Path, dt: float | None = None, *, max_bytes: int = DSOPT_MAX_BYTES) -> DemoSet:
    """Load a ds-opt demonstration file.

    Parameters
    ----------
    path : str or Path
        The ``.mat`` file.
    dt : float, optional
        Sampling period in seconds; overrides the file's ``dt``.  Without
        either, :data:`DSOPT_DEFAULT_DT` is used.
    max_bytes : int, default :data:`DSOPT_MAX_BYTES`
        Refuse files larger than this before reading them (an uncompressed ``.mat`` file holds its
        arrays at 8 bytes per number, so the file size is the estimate of their memory).

    Returns
    -------
    DemoSet
        ``name="dsopt:STEM"``, positions in ``x`` (N, D) and the file's
        velocities in ``xdot``; ``meta`` holds ``source``, ``dt_source``
        (``"argument"``, ``"file"`` or ``"default"``) and ``dt_estimate``.

    Raises
    ------
    FileNotFoundError
        When ``path`` does not exist.
    ValueError
        When the file is not a readable ``.mat`` file or its content does not
        follow the format above, or is larger than ``max_bytes``.
    """
    from scipy.io import loadmat

    if dt is not None:
        dt = check_positive(dt, "dt")
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"ds-opt file not found: {p}")
    size = p.stat().st_size
    if size > max_bytes:
        raise ValueError(
            f"{p}: {size:,} bytes, over the limit of {max_bytes:,} bytes for a ds-opt file; "
            "pass max_bytes= to load it anyway"
        )
    try:
        mat = loadmat(str(p), squeeze_me=True)
    except Exception as exc:  # scipy raises several types for non-MATLAB content
        raise ValueError(f"{p} is not a readable MATLAB .mat file: {exc}") from None
    names = sorted(k for k in mat if not k.startswith("__"))
    if "data" not in mat:
        raise ValueError(
            f"{p} has no variable 'data' (a cell array of 2D x N [position; velocity] arrays); "
            f"it holds {names}"
        )
    cells = _cells(mat["data"], p)
    positions, velocities = [], []
    n_dims = None
    for i, cell in enumerate(cells):
        try:
            arr = np.asarray(cell, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"{p}: data cell {i} is not a numeric array") from None
        if arr.ndim != 2 or arr.shape[0] < 2 or arr.shape[0] % 2 or arr.shape[1] < 2:
            raise ValueError(
                f"{p}: data cell {i} must be a 2D x N array (D position rows then D velocity rows, "
                f"N >= 2 samples), got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{p}: data cell {i} holds NaN or inf values")
        d = arr.shape[0] // 2
        if n_dims is None:
            n_dims = d
        elif d != n_dims:
            raise ValueError(f"{p}: data cell {i} has dimension {d}, cell 0 has {n_dims}")
        positions.append(np.ascontiguousarray(arr[:d].T))
        velocities.append(np.ascontiguousarray(arr[d:].T))

    if dt is not None:
        used, source = dt, "argument"
    elif "dt" in mat:
        try:
            used = check_positive(np.asarray(mat["dt"], dtype=np.float64).ravel()[0], "dt")
        except (IndexError, ValueError, TypeError):
            raise ValueError(f"{p}: variable 'dt' must be a positive number, got {mat['dt']!r}") from None
        source = "file"
    else:
        used, source = DSOPT_DEFAULT_DT, "default"

    demos = tuple(
        Demonstration(t=np.arange(x.shape[0]) * used, x=x, xdot=v) for x, v in zip(positions, velocities)
    )
    meta = {"source": str(p), "dt_source": source, "dt_estimate": _dt_estimate(positions, velocities)}
    units = "m" if n_dims == 3 else ""
    return DemoSet(demos, name=f"dsopt:{p.stem}", units=units, dt=float(used), meta=meta)


def _cells(data: Any, path: Path) -> list:
    """The demonstrations of ``data``: an object array of cells, or one numeric array."""
    arr = np.asarray(data)
    if arr.dtype == object:
        cells = list(arr.ravel())
    elif arr.ndim == 2 and np.issubdtype(arr.dtype, np.number):
        cells = [arr]  # a cell array with one demonstration squeezes to the array itself
    else:
        raise ValueError(
            f"{path}: 'data' must be a cell array of 2D x N arrays, got a {arr.dtype} array of shape {arr.shape}"
        )
    if not cells:
        raise ValueError(f"{path}: 'data' holds no demonstrations")
    return cells


def _dt_estimate(positions: list[np.ndarray], velocities: list[np.ndarray]) -> float | None:
    """Least-squares period from ``x[k+1] - x[k] = dt v[k]`` over all demos (None if undefined)."""
    num = sum(float(np.sum(np.diff(x, axis=0) * v[:-1])) for x, v in zip(positions, velocities))
    den = sum(float(np.sum(v[:-1] ** 2)) for v in velocities)
    if den <= 0 or not np.isfinite(num / den) or num <= 0:
        return None
    return num / den


def find_shared_dsopt(name: str = "3D_Cshape_bottom.mat") -> Path | None:
    """Locate one of the ds-opt recordings that tests and benchmarks use (never needed by the library).

    Looks at ``$LFDKIT_DSOPT_DIR``, then for ``shared/data/dsopt/NAME`` beside the current folder
    or any of its parents (the checkout's ``../shared``), then beside the source tree.  Returns the
    path, or None when the recordings are not on this machine.
    """
    import os

    candidates = []
    env = os.environ.get("LFDKIT_DSOPT_DIR")
    if env:
        candidates.append(Path(env) / name)
    for base in (Path.cwd(), Path(__file__).resolve()):
        for parent in (base, *base.parents):
            candidates.append(parent / "shared" / "data" / "dsopt" / name)
    for c in candidates:
        if c.is_file():
            return c
    return None
