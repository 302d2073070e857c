"""Evaluation: error metrics between reproduced and demonstrated motion, and the LASA benchmark protocol.

* :mod:`lfdkit.eval.metrics` -- :func:`mse` ``(1/T) sum_t ||v_t - v_hat_t||^2``,
  :func:`direction_error`, :func:`dtw_error` (dynamic time warping, Sakoe & Chiba
  1978, computed by :mod:`lfdkit.core.dtw`), :func:`swept_area`,
  :func:`final_point_distance`, and the dsopt :func:`dsopt_rmse` / :func:`dsopt_edot`;
* :mod:`lfdkit.eval.lasa_protocol` -- the LASA evaluation of the ds-opt scripts
  (Figueroa & Billard 2018) on the LASA handwriting dataset (Khansari-Zadeh &
  Billard 2011; Lemme et al. 2015).
"""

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
    "mse",
    "direction_error",
    "dsopt_rmse",
    "dsopt_edot",
    "dtw_error",
    "swept_area",
    "resample_uniform",
    "final_point_distance",
]
