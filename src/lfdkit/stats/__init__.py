"""Statistics: Gaussians, Gaussian mixtures (EM, k-means++ initialisation, BIC), GMR, quaternions.

Notation: D dimensions, n samples, K components; a mixture is a
:class:`GMMParams` ``(priors (K,), means (K, D), covs (K, D, D))``.

* :mod:`lfdkit.stats.gaussian`: log-densities through Cholesky factors, affine
  maps and products of Gaussians, covariance regularisation and eigenvalue clipping;
* :mod:`lfdkit.stats.gmm`: :class:`GMM` fitted by expectation-maximisation
  (Dempster et al. 1977), with ``n_components="bic"`` model selection (Schwarz 1978);
* :mod:`lfdkit.stats.gmr`: Gaussian mixture regression (Calinon et al. 2007);
* :mod:`lfdkit.stats.kmeans`: k-means++ and Lloyd iterations (the GMM initialisation);
* :mod:`lfdkit.stats.quaternion`: unit-quaternion (Riemannian) operations on S^3.
"""

from lfdkit.stats.gaussian import (
    clip_eigenvalues,
    gaussian_logpdf,
    gaussian_logpdf_components,
    gaussian_product,
    regularize_covariance,
    transform_gaussian,
)
from lfdkit.stats.gmm import GMM, GMMParams, gmm_bic, gmm_logpdf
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
    "gmm_logpdf",
    "gmm_bic",
    "GMRPrecomputed",
    "precompute_gmr",
    "gmr",
    "gmr_mean",
    "gmr_mean_precomputed",
    "gmr_condition",
    "responsibilities",
]
