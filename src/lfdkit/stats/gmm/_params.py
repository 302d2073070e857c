"""The parameters of a Gaussian mixture and the densities computed from them.

A mixture of K Gaussians in D dimensions,

    p(x) = sum_k pi_k N(x | mu_k, S_k),

is held in the frozen :class:`GMMParams`.  The responsibilities (the E-step of
EM, Dempster et al. 1977) are computed in the log domain,

    log gamma_nk = log pi_k + log N(x_n | mu_k, S_k) - log p(x_n),

with a log-sum-exp over the components.  The Bayesian information criterion
(Schwarz 1978) of a mixture fitted to n samples is

    BIC = -2 sum_n log p(x_n) + p log n,   p = (K - 1) + K D + K D (D + 1) / 2.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np

from lfdkit.core.validation import check_array, check_finite_output, check_indices
from lfdkit.stats.gaussian import (
    _component_logpdf_from_invchol,
    _inverse_cholesky,
    cholesky_covariances,
    logsumexp_rows,
    transform_gaussian,
)

__all__ = [
    "GMMParams",
    "gmm_logpdf",
    "gmm_log_responsibilities",
    "gmm_n_parameters",
    "gmm_bic",
    "PRIOR_TOLERANCE",
]

PRIOR_TOLERANCE = 1e-6
"""Largest accepted deviation of ``sum(priors)`` from 1."""


@dataclass(frozen=True, eq=False)
class GMMParams:
    """Parameters of a Gaussian mixture (immutable; change by building a new one).

    Parameters
    ----------
    priors : array_like, shape (K,)
        Mixing weights ``pi_k >= 0`` summing to 1.
    means : array_like, shape (K, D)
    covs : array_like, shape (K, D, D)
        Symmetric positive definite covariances.
    """

    priors: np.ndarray
    means: np.ndarray
    covs: np.ndarray

    def __post_init__(self) -> None:
        priors = check_array(self.priors, "priors", ndim=1, min_rows=1)
        k = priors.shape[0]
        means = check_array(self.means, "means", shape=(k, None))
        d = means.shape[1]
        if d < 1:
            raise ValueError(f"means must have shape ({k}, D) with D >= 1, got shape {means.shape}")
        covs = check_array(self.covs, "covs", shape=(k, d, d))
        if np.any(priors < 0):
            i = int(np.argmax(priors < 0))
            raise ValueError(f"priors must be >= 0, got priors[{i}] = {priors[i]!r}")
        total = float(priors.sum())
        if abs(total - 1.0) > PRIOR_TOLERANCE:
            raise ValueError(f"priors must sum to 1 (within {PRIOR_TOLERANCE:g}), got sum {total!r}")
        asym = np.abs(covs - covs.transpose(0, 2, 1)).max() if k else 0.0
        scale = max(np.abs(covs).max(), 1e-300)
        if asym > 1e-8 * scale:
            raise ValueError(f"covs must be symmetric, got max |S - S^T| = {asym:.3g}")
        cholesky_covariances(covs, "covs")
        for name, arr in (("priors", priors), ("means", means), ("covs", covs)):
            arr = np.array(arr, dtype=np.float64, copy=True)
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)

    @property
    def n_components(self) -> int:
        """Number of components K."""
        return int(self.priors.shape[0])

    @property
    def n_dims(self) -> int:
        """Dimension D."""
        return int(self.means.shape[1])

    def marginal(self, idx: Iterable[int]) -> GMMParams:
        """Marginal mixture over the dimensions ``idx`` (same priors).

        Returns
        -------
        GMMParams with D = len(idx)
        """
        idx = check_indices(idx, self.n_dims, "idx")
        return GMMParams(self.priors, self.means[:, idx], self.covs[np.ix_(np.arange(self.n_components), idx, idx)])

    def transform(self, A: Any, b: Any | None = None) -> GMMParams:
        """Mixture of the images ``N(A mu_k + b, A S_k A^T)`` of every component.

        This is one factor of the product of linearly transformed Gaussians of
        the task-parameterized GMM (Calinon 2016, eq. 2).

        Parameters
        ----------
        A : array_like, shape (D', D)
        b : array_like, shape (D',), optional

        Returns
        -------
        GMMParams with D = D'
        """
        means, covs = transform_gaussian(self.means, self.covs, A, b)
        return GMMParams(self.priors, means, covs)

    def logpdf(self, X: Any) -> np.ndarray:
        """Log-density of the mixture at each row of ``X`` (n, D) -> (n,)."""
        return gmm_logpdf(self, X)


def _weighted_log_components(X: np.ndarray, priors: np.ndarray, means: np.ndarray, covs: np.ndarray) -> np.ndarray:
    """``log pi_k + log N(x_n | mu_k, S_k)``, shape (n, K)."""
    inv_chol = _inverse_cholesky(cholesky_covariances(covs, "covs"))
    with np.errstate(divide="ignore"):
        log_priors = np.log(priors)
    return _component_logpdf_from_invchol(X, means, inv_chol) + log_priors


def gmm_log_responsibilities(params: GMMParams, X: Any) -> tuple[np.ndarray, np.ndarray]:
    """Log-responsibilities and log-densities (the E-step of EM).

    Parameters
    ----------
    params : GMMParams
    X : array_like, shape (n, D)

    Returns
    -------
    log_resp : ndarray, shape (n, K)
        ``log gamma[n, k] = log pi_k N(x_n | mu_k, S_k) - log p(x_n)``.
    log_density : ndarray, shape (n,)
        ``log p(x_n)``.

    Raises
    ------
    ValueError
        When ``log p(x_n)`` is not finite for some finite ``x_n`` (a query so far from every
        component, ``|x| ~ 1e150`` and beyond, that its squared Mahalanobis distance
        overflows), naming the row.
    """
    X = check_array(X, "X", shape=(None, params.n_dims))
    a = _weighted_log_components(X, params.priors, params.means, params.covs)
    lse = logsumexp_rows(a)
    check_finite_output(lse, X, "X", "the log-density of the mixture")
    return a - lse[:, None], lse


def gmm_logpdf(params: GMMParams, X: Any) -> np.ndarray:
    """Log-density of the mixture, ``log sum_k pi_k N(x | mu_k, S_k)``.

    Parameters
    ----------
    params : GMMParams
    X : array_like, shape (n, D)

    Returns
    -------
    logp : ndarray, shape (n,)
    """
    return gmm_log_responsibilities(params, X)[1]


def gmm_n_parameters(n_components: int, n_dims: int) -> int:
    """Free parameters of a full-covariance mixture: ``(K - 1) + K D + K D (D + 1) / 2``."""
    k, d = int(n_components), int(n_dims)
    return (k - 1) + k * d + k * d * (d + 1) // 2


def gmm_bic(params: GMMParams, X: Any) -> float:
    """Bayesian information criterion (Schwarz 1978) of a mixture on samples ``X``.

    ``BIC = -2 sum_n log p(x_n) + p log n`` with ``p`` from
    :func:`gmm_n_parameters`; lower is better.

    Parameters
    ----------
    params : GMMParams
    X : array_like, shape (n, D)

    Returns
    -------
    bic : float
    """
    logp = gmm_logpdf(params, X)
    n = logp.shape[0]
    return float(-2.0 * logp.sum() + gmm_n_parameters(params.n_components, params.n_dims) * np.log(n))
