"""Dynamic time warping (DTW) between two D-dimensional trajectories.

DTW finds the monotone alignment (warping path) of two sampled signals
``a`` (n, D) and ``b`` (m, D) that minimises the accumulated point cost,
with the classic recursion (Sakoe & Chiba; seed 000 eq. 4.46; seed 002 §II)

.. math::

    C(i, j) = c(a_i, b_j) + \\min\\{C(i-1, j-1),\\ C(i-1, j),\\ C(i, j-1)\\},
    \\qquad C(0, 0) = c(a_0, b_0),

over paths from (0, 0) to (n-1, m-1).  Two point costs are offered:

* ``squared=False`` (default): ``c = ||a_i - b_j||`` (Euclidean) and the
  distance is ``C(n-1, m-1)``, the *sum of Euclidean point distances along the
  optimal path, with no normalisation* -- the DTWD of the LASA "dsopt" protocol
  (``/work/shared/anchors/lasa_dsopt.md``);
* ``squared=True``: ``c = ||a_i - b_j||^2`` and the distance is
  ``sqrt(C(n-1, m-1))``, seed 000 eq. (4.46), ``DTW(A, B) = min sqrt(sum d(a_i, b_j)^2)``.

An optional Sakoe-Chiba band ``|i - j| <= window`` limits the path; it is
widened to ``|n - m|`` when shorter so that a path always exists.

The recursion runs in numba-compiled loops (``@njit(cache=True)``); the first
call in a fresh environment compiles them (about a second), later calls and
later processes reuse the cache.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from ..core.validation import check_array

__all__ = ["dtw_distance", "dtw_path"]


# --- compiled kernels (clean, C-contiguous float64 inputs) --------------------------------


@njit(cache=True, inline="always")
def _point_cost(a: np.ndarray, b: np.ndarray, i: int, j: int, squared: bool) -> float:
    s = 0.0
    for k in range(a.shape[1]):
        d = a[i, k] - b[j, k]
        s += d * d
    if squared:
        return s
    return math.sqrt(s)


@njit(cache=True)
def _dtw_distance_kernel(a: np.ndarray, b: np.ndarray, window: int, squared: bool) -> float:
    """Accumulated cost C(n-1, m-1) with two rolling rows (O(m) memory).

    Rows are padded: index 0 is the virtual boundary (inf, except (0, 0) = 0).
    The band [lo, hi] of row i moves right by at most one cell per row, so
    invalidating the cell left of the band and the cell right of it keeps
    stale values of older rows from being read.
    """
    n = a.shape[0]
    m = b.shape[0]
    inf = np.inf
    prev = np.full(m + 1, inf)
    curr = np.full(m + 1, inf)
    prev[0] = 0.0
    for i in range(1, n + 1):
        lo = max(1, i - window)
        hi = min(m, i + window)
        curr[lo - 1] = inf
        if hi < m:
            curr[hi + 1] = inf
        for j in range(lo, hi + 1):
            best = prev[j - 1]
            if prev[j] < best:
                best = prev[j]
            if curr[j - 1] < best:
                best = curr[j - 1]
            curr[j] = best + _point_cost(a, b, i - 1, j - 1, squared)
        prev, curr = curr, prev
    return prev[m]


@njit(cache=True)
def _dtw_matrix_kernel(a: np.ndarray, b: np.ndarray, window: int, squared: bool) -> np.ndarray:
    """Full accumulated-cost matrix, shape (n + 1, m + 1), boundary row/column inf."""
    n = a.shape[0]
    m = b.shape[0]
    C = np.full((n + 1, m + 1), np.inf)
    C[0, 0] = 0.0
    for i in range(1, n + 1):
        lo = max(1, i - window)
        hi = min(m, i + window)
        for j in range(lo, hi + 1):
            best = C[i - 1, j - 1]
            if C[i - 1, j] < best:
                best = C[i - 1, j]
            if C[i, j - 1] < best:
                best = C[i, j - 1]
            C[i, j] = best + _point_cost(a, b, i - 1, j - 1, squared)
    return C


@njit(cache=True)
def _backtrack(C: np.ndarray) -> np.ndarray:
    """Optimal path from (n-1, m-1) back to (0, 0); ties prefer the diagonal."""
    i = C.shape[0] - 1
    j = C.shape[1] - 1
    path = np.empty((i + j, 2), dtype=np.int64)
    k = 0
    while True:
        path[k, 0] = i - 1
        path[k, 1] = j - 1
        k += 1
        if i == 1 and j == 1:
            break
        diag = C[i - 1, j - 1]
        up = C[i - 1, j]
        left = C[i, j - 1]
        if diag <= up and diag <= left:
            i -= 1
            j -= 1
        elif up <= left:
            i -= 1
        else:
            j -= 1
    return path[:k][::-1].copy()


# --- public API -----------------------------------------------------------------------------


def _check_pair(a: Any, b: Any) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(a, dtype=np.float64) if not isinstance(a, np.ndarray) else a
    b = np.asarray(b, dtype=np.float64) if not isinstance(b, np.ndarray) else b
    if a.ndim == 1:
        a = a[:, None]
    if b.ndim == 1:
        b = b[:, None]
    a = check_array(a, "a", ndim=2, min_rows=1)
    b = check_array(b, "b", ndim=2, min_rows=1)
    if a.shape[1] != b.shape[1]:
        raise ValueError(
            f"a and b must have the same number of dimensions, got a {a.shape} and b {b.shape}"
        )
    return np.ascontiguousarray(a), np.ascontiguousarray(b)


def _check_window(window: Any, n: int, m: int) -> int:
    if window is None:
        return max(n, m)
    if isinstance(window, bool) or int(window) != window or window < 0:
        raise ValueError(f"window must be None or an integer >= 0, got {window!r}")
    return max(int(window), abs(n - m))


def dtw_distance(a: Any, b: Any, window: int | None = None, squared: bool = False) -> float:
    """DTW distance between two trajectories.

    Parameters
    ----------
    a : array_like, shape (n, D) (or (n,) for D = 1)
    b : array_like, shape (m, D) (or (m,))
    window : int, optional
        Sakoe-Chiba band half-width in samples, ``|i - j| <= window``; widened
        to ``|n - m|`` when smaller.  ``None`` (default): no constraint.
    squared : bool, default False
        ``False``: sum of Euclidean point distances along the optimal path, no
        normalisation (LASA dsopt DTWD).  ``True``: square root of the minimal
        sum of squared point distances, seed 000 eq. (4.46).

    Returns
    -------
    distance : float

    Examples
    --------
    >>> dtw_distance([[0.0], [1.0], [2.0]], [[0.0], [0.0], [1.0], [2.0]])
    0.0
    """
    a, b = _check_pair(a, b)
    w = _check_window(window, a.shape[0], b.shape[0])
    cost = float(_dtw_distance_kernel(a, b, w, bool(squared)))
    return math.sqrt(cost) if squared else cost


def dtw_path(
    a: Any, b: Any, window: int | None = None, squared: bool = False
) -> tuple[np.ndarray, float]:
    """Optimal DTW warping path and its distance.

    Parameters
    ----------
    a, b, window, squared
        As in :func:`dtw_distance`.

    Returns
    -------
    path : ndarray of int64, shape (L, 2)
        Index pairs ``(i, j)`` from ``(0, 0)`` to ``(n-1, m-1)``, each step
        advancing ``i``, ``j`` or both by one; ``max(n, m) <= L <= n + m - 1``.
        Ties between predecessors prefer the diagonal.
    distance : float
        Same value as :func:`dtw_distance` with the same arguments.
    """
    a, b = _check_pair(a, b)
    w = _check_window(window, a.shape[0], b.shape[0])
    C = _dtw_matrix_kernel(a, b, w, bool(squared))
    path = _backtrack(C)
    cost = float(C[-1, -1])
    return path, (math.sqrt(cost) if squared else cost)
