"""Statistics core: Gaussians, Gaussian mixtures (EM, k-means++ init, BIC) and GMR.

Notation (seed 002 §II): D dimensions, n samples, K components; a mixture is a
:class:`GMMParams` ``(priors (K,), means (K, D), covs (K, D, D))``.

* :mod:`lfdkit.stats.gaussian`: log-densities through Cholesky factors, affine
  maps and products of Gaussians (eq. 2), covariance regularisation and
  eigenvalue clipping;
* :mod:`lfdkit.stats.gmm`: :class:`GMM` fitted by EM (eq. 1 with one frame),
  :func:`select_n_components_bic`;
* :mod:`lfdkit.stats.gmr`: Gaussian mixture regression (eq. 3).
"""

from lfdkit.stats.gaussian import (
    clip_eigenvalues,
    gaussian_logpdf,
    gaussian_logpdf_components,
    gaussian_product,
    regularize_covariance,
    transform_gaussian,
)
from lfdkit.stats.gmm import GMM, ConvergenceWarning, GMMParams, gmm_logpdf, select_n_components_bic
from lfdkit.stats.gmr import (
    GMRPrecomputed,
    gmr,
    gmr_condition,
    gmr_mean,
    gmr_mean_precomputed,
    precompute_gmr,
    responsibilities,
)

__all__ = [
    "gaussian_logpdf",
    "gaussian_logpdf_components",
    "gaussian_product",
    "transform_gaussian",
    "regularize_covariance",
    "clip_eigenvalues",
    "GMMParams",
    "GMM",
    "ConvergenceWarning",
    "gmm_logpdf",
    "select_n_components_bic",
    "GMRPrecomputed",
    "precompute_gmr",
    "gmr",
    "gmr_mean",
    "gmr_mean_precomputed",
    "gmr_condition",
    "responsibilities",
]
