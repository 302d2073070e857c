"""Error metrics between reproduced and demonstrated motion.

Velocity metrics compare a model's velocities ``V_pred`` with the
demonstrated ones ``V_true`` at the same states, both of shape (n, D) (stack
the demonstrations first, e.g. ``demos.stacked("xdot")``):

* :func:`mse` -- ``(1/T) sum_t ||v_t - v_hat_t||^2``;
* :func:`direction_error` -- ``(1/T) sum_t (1 - v_t^T v_hat_t / (||v_t|| ||v_hat_t|| + eps))^2``;
* :func:`dsopt_rmse`, :func:`dsopt_edot` -- the RMSE and e_dot of the LASA
  benchmark in the ds-opt evaluation scripts (Figueroa & Billard 2018).

Trajectory metrics compare a reproduced path with a demonstrated one:

* :func:`dtw_error` -- mean DTW distance (Sakoe & Chiba 1978; root of summed squared
  point distances, or the dsopt DTWD, the sum of Euclidean point distances);
* :func:`swept_area` -- the swept error area of the LASA literature;
* :func:`final_point_distance` -- distance of the end point from the target.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from lfdkit.core.validation import check_array, check_positive
from lfdkit.core.dtw import dtw_distance

__all__ = [
    "mse",
    "direction_error",
    "dsopt_rmse",
    "dsopt_edot",
    "dtw_error",
    "swept_area",
    "resample_uniform",
    "final_point_distance",
]


def _check_velocity_pair(V_pred: Any, V_true: Any) -> tuple[np.ndarray, np.ndarray]:
    V_true = check_array(V_true, "V_true", ndim=2, min_rows=1)
    V_pred = check_array(V_pred, "V_pred", shape=V_true.shape)
    return V_pred, V_true


def mse(V_pred: Any, V_true: Any) -> float:
    """Mean squared velocity error.

    ``e_mse = (1 / T) sum_n sum_t (xi_dot - xi_dot_hat)^T (xi_dot - xi_dot_hat)``,
    the mean over all T samples (of all demonstrations) of the squared norm of
    the velocity error -- summed over dimensions, not averaged.

    Parameters
    ----------
    V_pred : array_like, shape (T, D)
        Model velocities.
    V_true : array_like, shape (T, D)
        Demonstrated velocities.

    Returns
    -------
    e_mse : float
    """
    V_pred, V_true = _check_velocity_pair(V_pred, V_true)
    return float(np.mean(np.sum((V_true - V_pred) ** 2, axis=1)))


def direction_error(V_pred: Any, V_true: Any, eps: float = 1e-8) -> float:
    """Direction error between velocities, averaged over samples.

    ``e_dir = (1 / T) sum_{n,t} (1 - v^T v_hat / (||v|| ||v_hat|| + eps))^2``
    with ``v`` the demonstrated and ``v_hat`` the model velocity, averaged over
    all samples like :func:`mse`.  ``eps`` is added to the product of the norms, so a zero
    velocity contributes ``1`` (not 0 as in :func:`dsopt_edot`), and the
    value lies in [0, 4].

    Parameters
    ----------
    V_pred, V_true : array_like, shape (T, D)
    eps : float, default 1e-8
        Added to the denominator; in velocity units squared.

    Returns
    -------
    e_dir : float
    """
    V_pred, V_true = _check_velocity_pair(V_pred, V_true)
    eps = check_positive(eps, "eps", strict=False)
    dots = np.sum(V_true * V_pred, axis=1)
    norms = np.linalg.norm(V_true, axis=1) * np.linalg.norm(V_pred, axis=1)
    if eps == 0.0 and np.any(norms == 0.0):
        raise ValueError("direction_error with eps=0 needs non-zero velocities; got a zero velocity")
    return float(np.mean((1.0 - dots / (norms + eps)) ** 2))


def dsopt_rmse(V_pred: Any, V_true: Any) -> float:
    """Velocity RMSE of the LASA dsopt protocol.

    At each sample ``sqrt(mean over dimensions of (v_pred - v_true)^2)``,
    averaged over samples.

    Parameters
    ----------
    V_pred, V_true : array_like, shape (n, D)

    Returns
    -------
    rmse : float
    """
    V_pred, V_true = _check_velocity_pair(V_pred, V_true)
    return float(np.mean(np.sqrt(np.mean((V_pred - V_true) ** 2, axis=1))))


def dsopt_edot(V_pred: Any, V_true: Any) -> float:
    """Direction error e_dot of the LASA dsopt protocol.

    Mean over samples of ``|1 - cos(angle(v_pred, v_true))|``; a sample where
    either velocity is zero (the cosine is undefined) contributes 0.

    Parameters
    ----------
    V_pred, V_true : array_like, shape (n, D)

    Returns
    -------
    edot : float, in [0, 2]
    """
    V_pred, V_true = _check_velocity_pair(V_pred, V_true)
    norms = np.linalg.norm(V_pred, axis=1) * np.linalg.norm(V_true, axis=1)
    dots = np.sum(V_pred * V_true, axis=1)
    defined = norms > 0.0
    cos = np.divide(dots, norms, out=np.ones_like(dots), where=defined)
    return float(np.mean(np.abs(1.0 - np.clip(cos, -1.0, 1.0))))


def dtw_error(
    reproductions: Sequence[Any],
    demonstrations: Sequence[Any],
    window: int | None = None,
    squared: bool = False,
) -> float:
    """Mean DTW distance between paired reproductions and demonstrations.

    Parameters
    ----------
    reproductions : sequence of array_like, each shape (n_k, D)
        Reproduced trajectories (e.g. rollouts from each demo's start); a
        single array of shape (n, D) is one pair.
    demonstrations : sequence of array_like, each shape (m_k, D)
        The demonstrations, paired by position with ``reproductions``.
    window, squared
        As in :func:`lfdkit.core.dtw.dtw_distance`: ``squared=False`` is the
        dsopt DTWD (sum of Euclidean distances), ``squared=True`` the root of
        the summed squared point distances.

    Returns
    -------
    mean_distance : float
    """
    if isinstance(reproductions, np.ndarray) and reproductions.ndim == 2:
        reproductions = [reproductions]
    if isinstance(demonstrations, np.ndarray) and demonstrations.ndim == 2:
        demonstrations = [demonstrations]
    if len(reproductions) != len(demonstrations) or len(reproductions) == 0:
        raise ValueError(
            "reproductions and demonstrations must be non-empty and pair up, got "
            f"{len(reproductions)} reproductions and {len(demonstrations)} demonstrations"
        )
    pairs = zip(reproductions, demonstrations)
    return float(np.mean([dtw_distance(r, d, window=window, squared=squared) for r, d in pairs]))


def resample_uniform(x: Any, n_points: int) -> np.ndarray:
    """Resample a trajectory at ``n_points`` evenly spaced sample indices.

    Linear interpolation in the (normalised) sample index, i.e. uniformly in
    time for uniformly sampled trajectories; the first and last points are kept.

    Parameters
    ----------
    x : array_like, shape (n, D), n >= 2
    n_points : int, >= 2

    Returns
    -------
    x_resampled : ndarray, shape (n_points, D)
    """
    x = check_array(x, "x", ndim=2, min_rows=2)
    if isinstance(n_points, bool) or int(n_points) != n_points or n_points < 2:
        raise ValueError(f"n_points must be an integer >= 2, got {n_points!r}")
    s_old = np.linspace(0.0, 1.0, x.shape[0])
    s_new = np.linspace(0.0, 1.0, int(n_points))
    return np.column_stack([np.interp(s_new, s_old, x[:, k]) for k in range(x.shape[1])])


def _triangle_areas(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Areas of triangles (p_k, q_k, r_k) in any dimension, via the Gram determinant."""
    u = q - p
    v = r - p
    uu = np.sum(u * u, axis=1)
    vv = np.sum(v * v, axis=1)
    uv = np.sum(u * v, axis=1)
    return 0.5 * np.sqrt(np.maximum(uu * vv - uv * uv, 0.0))


def swept_area(x_repro: Any, x_demo: Any, n_points: int | None = None) -> float:
    """Swept error area between a reproduced and a demonstrated path.

    Both paths are resampled to the same number of points with
    :func:`resample_uniform` (``n_points``, default: the demonstration's
    length), and the areas of the quadrilaterals
    ``(x_t, x_{t+1}, xi_{t+1}, xi_t)`` between consecutive point pairs are
    summed (Khansari-Zadeh & Billard's swept error area on LASA).  Each
    quadrilateral is split along its diagonal ``x_t - xi_{t+1}`` into two
    triangles whose unsigned areas are added: exact for planar convex
    quadrilaterals, and well defined in any dimension and for quadrilaterals
    that twist where the paths cross.

    Parameters
    ----------
    x_repro : array_like, shape (n, D)
    x_demo : array_like, shape (m, D)
    n_points : int, optional

    Returns
    -------
    area : float
        In the positions' units squared.
    """
    x_demo = check_array(x_demo, "x_demo", ndim=2, min_rows=2)
    x_repro = check_array(x_repro, "x_repro", shape=(None, x_demo.shape[1]), min_rows=2)
    n = x_demo.shape[0] if n_points is None else n_points
    a = resample_uniform(x_repro, n)
    b = resample_uniform(x_demo, n)
    area = _triangle_areas(a[:-1], a[1:], b[1:]) + _triangle_areas(a[:-1], b[1:], b[:-1])
    return float(np.sum(area))


def final_point_distance(x: Any, target: Any) -> float | np.ndarray:
    """Euclidean distance of a trajectory's last point from ``target``.

    Parameters
    ----------
    x : array_like, shape (T, D) or (n_rollouts, T, D)
    target : array_like, shape (D,)
        E.g. the attractor.

    Returns
    -------
    distance : float, or ndarray of shape (n_rollouts,) for a batch
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim not in (2, 3):
        raise ValueError(f"x must have shape (T, D) or (n_rollouts, T, D), got shape {x.shape}")
    x = check_array(x, "x")
    if x.shape[-2] == 0:
        raise ValueError(f"x must hold at least one sample, got shape {x.shape}")
    target = check_array(target, "target", shape=(x.shape[-1],))
    d = np.linalg.norm(x[..., -1, :] - target, axis=-1)
    return float(d) if x.ndim == 2 else d
