"""Evaluation: DTW and error metrics (seed 000 §4.6.1; LASA dsopt protocol).

* :mod:`lfdkit.core.dtw` -- numba-compiled dynamic time warping,
  :func:`dtw_distance` and :func:`dtw_path`;
* :mod:`lfdkit.eval.metrics` -- :func:`mse` (eq. 4.44), :func:`direction_error`
  (eq. 4.45), :func:`dtw_error` (eq. 4.46), :func:`swept_area`,
  :func:`final_point_distance`, and the dsopt :func:`dsopt_rmse` / :func:`dsopt_edot`;
* :mod:`lfdkit.eval.lasa_protocol` -- the full LASA dsopt evaluation.
"""

from lfdkit.core.dtw import dtw_distance, dtw_path
from lfdkit.eval.metrics import (
    direction_error,
    dsopt_edot,
    dsopt_rmse,
    dtw_error,
    final_point_distance,
    mse,
    resample_uniform,
    swept_area,
)

__all__ = [
    "dtw_distance",
    "dtw_path",
    "mse",
    "direction_error",
    "dsopt_rmse",
    "dsopt_edot",
    "dtw_error",
    "swept_area",
    "resample_uniform",
    "final_point_distance",
]
