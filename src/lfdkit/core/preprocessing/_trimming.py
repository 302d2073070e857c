"""Pre-processing steps that remove samples: motionless ends, sub-sampling, the part near the attractor.

Each step ``step(demos, ...) -> DemoSet`` returns a new set; the ``*_demo``
functions do the same to one :class:`~lfdkit.core.demonstration.Demonstration`.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, Literal

import numpy as np

from lfdkit.core.demonstration import Demonstration, DemoSet
from lfdkit.core.preprocessing._pipeline import check_demo_indices, check_demoset, derived, require_velocities
from lfdkit.core.validation import check_array, check_positive

__all__ = [
    "truncate_motionless",
    "truncate_motionless_demo",
    "downsample",
    "downsample_demo",
    "drop_near_attractor",
]


def truncate_motionless_demo(
    demo: Demonstration, start_speed: float, end_speed: float, index: int | None = None
) -> Demonstration:
    """Drop the motionless start and end of one demonstration; see :func:`truncate_motionless`."""
    where = "" if index is None else f"demo {index}: "
    start_speed = check_positive(start_speed, "start_speed", strict=False)
    end_speed = check_positive(end_speed, "end_speed", strict=False)
    v = require_velocities(demo, "truncate_motionless", index)
    speed = np.linalg.norm(v, axis=1)
    above_start = np.flatnonzero(speed > start_speed)
    above_end = np.flatnonzero(speed > end_speed)
    if above_start.size == 0:
        raise ValueError(
            f"truncate_motionless: {where}the speed never exceeds start_speed={start_speed!r} "
            f"(largest speed {speed.max():.6g})"
        )
    first = int(above_start[0])
    last = int(above_end[-1]) if above_end.size else -1
    if last - first + 1 < 2:
        raise ValueError(
            f"truncate_motionless: {where}only {max(last - first + 1, 0)} samples would remain "
            f"(speed first exceeds {start_speed!r} at sample {first}, last exceeds {end_speed!r} at "
            f"sample {last}); a demonstration needs at least 2"
        )
    return demo.take(slice(first, last + 1))


def truncate_motionless(demos: DemoSet, start_speed: float = 0.1, end_speed: float = 0.01) -> DemoSet:
    """Cut the motionless start and end of every demonstration.

    With ``s = ||xdot||``, samples before the first one with ``s > start_speed``
    and after the last one with ``s > end_speed`` are dropped (both of those
    kept).  The SEDS-on-neoDavid thesis uses 0.1 / 0.01 m/s, the closed-loop DMP
    thesis (METU 2010) 0.05 / 0.05 m/s.

    Parameters
    ----------
    demos : DemoSet
        With velocities (run :func:`differentiate` first).
    start_speed, end_speed : float, >= 0
        Thresholds in position units per second.

    Returns
    -------
    truncated : DemoSet

    Raises
    ------
    ValueError
        When velocities are missing, a speed never exceeds ``start_speed``, or
        fewer than 2 samples of a demonstration would remain.
    """
    demos = check_demoset(demos, "truncate_motionless")
    start_speed = check_positive(start_speed, "start_speed", strict=False)
    end_speed = check_positive(end_speed, "end_speed", strict=False)
    for i, d in enumerate(demos):
        require_velocities(d, "truncate_motionless", i)
    new = [truncate_motionless_demo(d, start_speed, end_speed, i) for i, d in enumerate(demos)]
    return derived(demos, new, f"truncate_motionless(start_speed={start_speed!r}, end_speed={end_speed!r})")


def _check_n_points(n_points: Any) -> None:
    if not isinstance(n_points, (int, np.integer)) or isinstance(n_points, bool) or n_points < 2:
        raise ValueError(f"n_points must be an integer >= 2, got {n_points!r}")


def _stride_for(n: int, n_points: int) -> int:
    """Integer stride whose sample count ``ceil(n / s)`` is closest to ``n_points`` (smaller s on ties)."""
    if n <= n_points:
        return 1
    lo = max(1, n // n_points)
    candidates = [s for s in (lo - 1, lo, lo + 1, lo + 2) if s >= 1]
    return min(candidates, key=lambda s: (abs(-(-n // s) - n_points), s))


def downsample_demo(demo: Demonstration, n_points: int, keep_last: bool = True) -> Demonstration:
    """Keep about ``n_points`` samples of one demonstration; see :func:`downsample`."""
    _check_n_points(n_points)
    n = demo.n_samples
    stride = _stride_for(n, n_points)
    idx = np.arange(0, n, stride)
    if keep_last and idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    if idx.size < 2:
        idx = np.array([0, n - 1])
    return demo.take(idx)


def downsample(demos: DemoSet, n_points: int = 300, keep_last: bool = True) -> DemoSet:
    """Keep about ``n_points`` samples per demonstration (about 300 in the SEDS-on-neoDavid thesis).

    Every ``s``-th sample is kept, starting with the first, with the integer
    stride ``s`` whose count ``ceil(N / s)`` is closest to ``n_points``; a
    demonstration of at most ``n_points`` samples is kept whole.  With
    ``keep_last`` the final sample (the attractor after
    :func:`shift_to_origin`) is appended when the stride skips it, so the count
    may be one more and the last time step shorter.

    Parameters
    ----------
    demos : DemoSet
    n_points : int, default 300
        Target number of samples per demonstration, >= 2.
    keep_last : bool, default True

    Returns
    -------
    downsampled : DemoSet
    """
    demos = check_demoset(demos, "downsample")
    _check_n_points(n_points)
    new = [downsample_demo(d, int(n_points), bool(keep_last)) for d in demos]
    return derived(demos, new, f"downsample(n_points={int(n_points)}, keep_last={bool(keep_last)})", retime=True)


def drop_near_attractor(
    demos: DemoSet,
    radius: float,
    demo_indices: Iterable[int] | None = None,
    center: Any = None,
    mode: Literal["truncate", "inside"] = "truncate",
) -> DemoSet:
    """Remove the part of chosen demonstrations close to the attractor.

    Near the target all demonstrations overlap and would over-represent that
    region in training; the SEDS-on-neoDavid thesis truncates some of them
    "before entering a 10 cm radius around the attractor".

    Parameters
    ----------
    demos : DemoSet
    radius : float
        Radius in position units, > 0.
    demo_indices : iterable of int, optional
        0-based indices of the demonstrations to cut (default: all).
    center : array_like, shape (D,), optional
        The attractor.  Default: ``meta["attractor"]`` when an earlier step
        set it (:func:`shift_to_origin` sets the origin), else each
        demonstration's own last point.
    mode : {"truncate", "inside"}, default "truncate"
        ``"truncate"``: keep only the samples before the first one within
        ``radius`` (the truncation described above); ``"inside"``: drop every sample within
        ``radius`` and keep those outside, also after a re-entry.  They agree
        for a path that approaches the target monotonically.

    Returns
    -------
    cut : DemoSet
        The attractor used is stored in ``meta["attractor"]`` (the mean of the
        centres) when not already there, since the cut demonstrations no
        longer end at it and :meth:`DemoSet.attractor` would be wrong.

    Raises
    ------
    ValueError
        When fewer than 2 samples of a chosen demonstration lie outside the radius.
    """
    demos = check_demoset(demos, "drop_near_attractor")
    radius = check_positive(radius, "radius")
    if mode not in ("truncate", "inside"):
        raise ValueError(f"mode must be 'truncate' or 'inside', got {mode!r}")
    chosen = check_demo_indices(demo_indices, len(demos), "drop_near_attractor")
    if center is None and "attractor" in demos.meta:
        center = demos.meta["attractor"]
    fixed = None if center is None else check_array(center, "center", shape=(demos.n_dims,))
    centers = []
    new = []
    for i, d in enumerate(demos):
        c = d.x[-1] if fixed is None else fixed
        centers.append(c)
        if i not in chosen:
            new.append(d)
            continue
        inside = np.linalg.norm(d.x - c, axis=1) <= radius
        if mode == "truncate":
            n_keep = int(np.argmax(inside)) if inside.any() else d.n_samples
            keep = np.arange(n_keep)
        else:
            keep = np.flatnonzero(~inside)
        if keep.size < 2:
            raise ValueError(
                f"drop_near_attractor: demo {i} would keep {keep.size} samples outside radius {radius!r} "
                f"(mode {mode!r}); a demonstration needs at least 2"
            )
        new.append(d.take(keep))
    meta = {} if "attractor" in demos.meta else {"attractor": np.mean(centers, axis=0)}
    entry = f"drop_near_attractor(radius={radius!r}, demo_indices={sorted(chosen)}, mode={mode!r})"
    return derived(demos, new, entry, **meta)
