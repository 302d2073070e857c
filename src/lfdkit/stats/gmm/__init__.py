"""Gaussian mixture models fitted by expectation-maximisation (Dempster et al. 1977).

A mixture of K Gaussians in D dimensions,

    p(x) = sum_k pi_k N(x | mu_k, S_k),

is held in the frozen :class:`GMMParams`; :class:`GMM` estimates it from n samples:

* E-step: ``gamma_nk = pi_k N(x_n | mu_k, S_k) / sum_l pi_l N(x_n | mu_l, S_l)``,
  in the log domain with a log-sum-exp;
* M-step: ``pi_k = sum_n gamma_nk / n``, ``mu_k = sum_n gamma_nk x_n / sum_n gamma_nk``,
  ``S_k = sum_n gamma_nk (x_n - mu_k)(x_n - mu_k)^T / sum_n gamma_nk + reg_covar s I``,
  with ``s`` the mean per-dimension variance of the samples (so ``reg_covar`` is
  relative to the data's scale), optionally followed by clipping the eigenvalues
  of each ``S_k`` to ``eig_bounds``;
* initialisation: k-means++ (Arthur & Vassilvitskii 2007) and Lloyd iterations on
  the data scaled to unit variance per dimension, then one M-step on the hard
  assignment; ``n_init`` such runs, the most likely kept;
* model selection: ``n_components="bic"`` keeps the K in ``1..max_components`` of
  lowest ``BIC = -2 log L + p log n`` (Schwarz 1978), ``p = (K - 1) + K D + K D (D + 1) / 2``.

This is the single-frame case of the EM of the task-parameterized GMM (Calinon 2016).
Import every name from this package: the ``_params`` (parameters and densities),
``_em`` (the EM kernel) and ``_estimator`` (:class:`GMM`) modules are its parts.
"""

from lfdkit.stats.gmm._em import em_step, fit_em
from lfdkit.stats.gmm._estimator import GMM
from lfdkit.stats.gmm._params import GMMParams, gmm_bic, gmm_log_responsibilities, gmm_logpdf, gmm_n_parameters

__all__ = [
    "GMMParams",
    "GMM",
    "gmm_logpdf",
    "gmm_log_responsibilities",
    "gmm_n_parameters",
    "gmm_bic",
    "em_step",
    "fit_em",
]
