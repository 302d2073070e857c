"""Expectation-maximisation for Gaussian mixtures (Dempster et al. 1977): the numerical kernel.

One iteration from responsibilities ``gamma_nk``:

* E-step: ``gamma_nk = pi_k N(x_n | mu_k, S_k) / sum_l pi_l N(x_n | mu_l, S_l)``,
  in the log domain with a log-sum-exp;
* M-step: ``N_k = sum_n gamma_nk``, ``pi_k = N_k / N``,
  ``mu_k = sum_n gamma_nk x_n / N_k``,
  ``S_k = sum_n gamma_nk (x_n - mu_k)(x_n - mu_k)^T / N_k + r I``,
  optionally followed by clipping the eigenvalues of each ``S_k`` to ``eig_bounds``.

The ridge ``r`` is relative to the data's scale: ``r = reg_covar * s`` with
``s = (1/D) sum_d Var(x_d)`` the mean per-dimension variance of the samples
(``s = 1`` when every dimension is constant).  Scaling the data by ``c`` scales
``s`` by ``c^2``, so a motion fitted in metres, millimetres or micrometres gives
the same mixture up to that change of unit.

EM stops when the mean log-likelihood per sample changes by less than ``tol``
between two E-steps (the change is itself independent of the unit).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.core.validation import check_array, check_positive
from lfdkit.stats.gaussian import (
    LOG_2PI,
    _clip_eigenvalues,
    _inverse_cholesky,
    _regularize,
    check_eig_bounds,
    cholesky_covariances,
)
from lfdkit.stats.gmm._params import GMMParams

__all__ = ["EMWorkspace", "em_step", "fit_em", "init_from_labels"]

EigBounds = tuple[float | None, float | None] | None

_CANCELLATION_LIMIT = 1e8
"""Largest scale ratio (distance^2 x precision) for which the expanded quadratic forms are used."""

_MOMENT_LIMIT = 1e6
"""Largest ``mu^2 / S_dd`` for which covariances come from second moments (relative error ~1e-10)."""


class EMWorkspace:
    """Per-fit constants that make one EM iteration a handful of BLAS calls.

    The data are centered once (``X - c``); responsibilities are kept as a
    (K, n) array so that every reduction over components runs along contiguous
    memory.  With the features ``F[n] = [1, x_n, x_ni x_nj (i <= j)]``
    precomputed, ``log pi_k N(x_n | mu_k, S_k)`` of all samples and components
    is one matrix product ``W F^T`` (W holds ``-P/2``, ``P mu`` and the constant
    of each component, ``P = S^-1``), and the M-step's counts, first and second
    moments are the single product ``gamma F``.  Both expansions lose digits
    when a component is tiny compared to its distance from the data center; the
    workspace detects that (ratio above ``_CANCELLATION_LIMIT``) and then falls
    back to the exact centered formulas for that iteration.

    Parameters
    ----------
    X : ndarray, shape (n, D)
        Clean float64 samples.

    Attributes
    ----------
    center : ndarray, shape (D,)
        Mean of the samples; means inside the workspace are relative to it.
    covar_scale : float
        Mean per-dimension variance ``s`` of the samples (1 when it is 0):
        the unit of ``reg_covar``.
    standardized : ndarray, shape (n, D)
        Centered samples divided by their per-dimension standard deviation
        (what the k-means initialisation clusters).
    """

    def __init__(self, X: np.ndarray) -> None:
        n, d = X.shape
        self.n, self.d = n, d
        self.center = X.mean(axis=0)
        Xc = X - self.center
        self.X = np.ascontiguousarray(Xc)
        iu0, iu1 = np.triu_indices(d)
        self.iu0, self.iu1 = iu0, iu1
        Q = Xc[:, iu0] * Xc[:, iu1]
        self.F = np.ascontiguousarray(np.hstack([np.ones((n, 1)), Xc, Q]))  # (n, 1 + D + T)
        self.FT = np.ascontiguousarray(self.F.T)
        self.tri_weight = np.where(iu0 == iu1, 1.0, 2.0)
        self.x_norm_max = float(np.sqrt(np.einsum("nd,nd->n", Xc, Xc).max()))
        self.const = -0.5 * d * LOG_2PI
        std = Xc.std(axis=0)
        scale = float(np.mean(std * std))
        self.covar_scale = scale if scale > 0 else 1.0
        self.standardized = Xc / np.where(std > 0, std, 1.0)

    def log_weighted(self, priors: np.ndarray, means: np.ndarray, covs: np.ndarray) -> np.ndarray:
        """``log pi_k N(x_n | mu_k, S_k)`` as (K, n), ``means`` relative to :attr:`center`."""
        inv_chol = _inverse_cholesky(cholesky_covariances(covs, "covs"))
        half_logdet_prec = np.log(np.diagonal(inv_chol, axis1=1, axis2=2)).sum(axis=1)
        with np.errstate(divide="ignore"):
            offset = half_logdet_prec + np.log(priors) + self.const
        reach = (self.x_norm_max + np.sqrt(np.einsum("kd,kd->k", means, means).max())) ** 2
        prec_norm = np.einsum("kij,kij->k", inv_chol, inv_chol).max()  # >= largest precision eigenvalue
        if reach * prec_norm < _CANCELLATION_LIMIT:
            prec = inv_chol.transpose(0, 2, 1) @ inv_chol  # S_k^-1
            pm = np.einsum("kij,kj->ki", prec, means)
            w = np.empty((means.shape[0], self.F.shape[1]))
            w[:, 0] = offset - 0.5 * np.einsum("kd,kd->k", pm, means)
            w[:, 1 : 1 + self.d] = pm
            w[:, 1 + self.d :] = (-0.5 * self.tri_weight) * prec[:, self.iu0, self.iu1]
            return w @ self.FT
        y = np.matmul(inv_chol, self.FT[None, 1 : 1 + self.d, :] - means[:, :, None])  # (K, D, n)
        maha = np.einsum("kdn,kdn->kn", y, y)
        maha *= -0.5
        maha += offset[:, None]
        return maha

    def e_step(self, priors: np.ndarray, means: np.ndarray, covs: np.ndarray) -> tuple[np.ndarray, float]:
        """Responsibilities (K, n) and the mean log-likelihood of the given parameters."""
        a = self.log_weighted(priors, means, covs)
        m = a.max(axis=0)
        a -= m
        np.maximum(a, -700.0, out=a)  # exp of < -708 underflows, and underflow is slow
        np.exp(a, out=a)
        s = a.sum(axis=0)
        ll = float(np.mean(np.log(s) + m))
        a /= s
        return a, ll

    def m_step(
        self, resp: np.ndarray, reg_covar: float, eig_bounds: EigBounds
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M-step from (K, n) responsibilities, in centered coordinates.

        ``reg_covar`` is relative: ``reg_covar * covar_scale`` is added to every diagonal.
        """
        k, d = resp.shape[0], self.d
        g = resp @ self.F  # (K, 1 + D + T): counts, first and second moments
        nk = g[:, 0] + 10.0 * np.finfo(np.float64).eps
        means = g[:, 1 : 1 + d] / nk[:, None]
        tri = g[:, 1 + d :] / nk[:, None] - means[:, self.iu0] * means[:, self.iu1]
        diag = tri[:, self.iu0 == self.iu1]
        ratio = np.max(np.square(means) / np.maximum(diag, 1e-300))
        if ratio < _MOMENT_LIMIT and np.all(diag > 0):
            covs = np.empty((k, d, d))
            covs[:, self.iu0, self.iu1] = tri
            covs[:, self.iu1, self.iu0] = tri
        else:  # exact, centered per component
            xc = self.F[None, :, 1 : 1 + d] - means[:, None, :]
            covs = np.matmul((xc * resp[:, :, None]).transpose(0, 2, 1), xc) / nk[:, None, None]
        covs = _regularize(covs, reg_covar * self.covar_scale)
        if eig_bounds is not None:
            covs = _clip_eigenvalues(covs, *eig_bounds)
        return nk / nk.sum(), means, covs


def em_step(
    params: GMMParams, X: Any, reg_covar: float = 1e-6, eig_bounds: EigBounds = None
) -> tuple[GMMParams, float]:
    """One EM iteration (E-step then M-step).

    Parameters
    ----------
    params : GMMParams
    X : array_like, shape (n, D)
    reg_covar : float, default 1e-6
        Covariance regularisation relative to the data's scale: ``reg_covar``
        times the mean per-dimension variance of ``X`` is added to every diagonal.
    eig_bounds : (lower, upper) or None
        Absolute eigenvalue bounds applied after the M-step.

    Returns
    -------
    new_params : GMMParams
    mean_log_likelihood : float
        Mean log-likelihood of ``X`` under the *input* ``params``.
    """
    X = check_array(X, "X", shape=(None, params.n_dims), min_rows=1)
    bounds = None if eig_bounds is None else check_eig_bounds(eig_bounds)
    ws = EMWorkspace(X)
    resp, ll = ws.e_step(params.priors, params.means - ws.center, params.covs)
    priors, means, covs = ws.m_step(resp, check_positive(reg_covar, "reg_covar", strict=False), bounds)
    return GMMParams(priors, means + ws.center, covs), ll


def fit_em(
    X: np.ndarray,
    priors: np.ndarray,
    means: np.ndarray,
    covs: np.ndarray,
    max_iter: int,
    tol: float,
    reg_covar: float,
    eig_bounds: EigBounds,
    workspace: EMWorkspace | None = None,
) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], float, int, bool]:
    """EM from given parameters on clean arrays (the kernel of :meth:`GMM.fit`).

    Stops when the mean log-likelihood changes by less than ``tol`` between two
    E-steps, or after ``max_iter`` M-steps.  ``reg_covar`` is relative to the
    mean per-dimension variance of ``X`` (see :func:`em_step`).

    Parameters
    ----------
    X : ndarray, shape (n, D)
    priors : ndarray, shape (K,)
    means : ndarray, shape (K, D)
    covs : ndarray, shape (K, D, D)
    max_iter : int
    tol : float
    reg_covar : float
    eig_bounds : (lower, upper) or None
    workspace : EMWorkspace, optional
        Built from ``X`` when not given.

    Returns
    -------
    (priors, means, covs), mean_log_likelihood, n_iter, converged
        The log-likelihood is that of the returned parameters.
    """
    ws = EMWorkspace(X) if workspace is None else workspace
    means = means - ws.center
    ll_prev = -np.inf
    ll = -np.inf
    converged = False
    n_iter = 0
    for it in range(max_iter + 1):
        resp, ll = ws.e_step(priors, means, covs)
        if abs(ll - ll_prev) < tol:
            converged = True
            break
        if it == max_iter:
            break
        priors, means, covs = ws.m_step(resp, reg_covar, eig_bounds)
        ll_prev = ll
        n_iter += 1
    return (priors, means + ws.center, covs), ll, n_iter, converged


def init_from_labels(
    ws: EMWorkspace, labels: np.ndarray, k: int, reg_covar: float, eig_bounds: EigBounds
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Parameters from a hard assignment (one M-step with 0/1 responsibilities), uncentered.

    A cluster of fewer than two points gets the data's covariance divided by K
    (plus the ridge) instead of a zero covariance.

    Returns
    -------
    priors : ndarray, shape (K,)
    means : ndarray, shape (K, D)
    covs : ndarray, shape (K, D, D)
    """
    resp = np.zeros((k, ws.n))
    resp[labels, np.arange(ws.n)] = 1.0
    priors, means, covs = ws.m_step(resp, reg_covar, eig_bounds)
    small = resp.sum(axis=1) < 2
    if small.any():
        spread = (ws.X.T @ ws.X) / ws.n / k
        fill = _regularize(np.broadcast_to(spread, (int(small.sum()), ws.d, ws.d)).copy(), reg_covar * ws.covar_scale)
        if eig_bounds is not None:
            fill = _clip_eigenvalues(fill, *eig_bounds)
        covs[small] = fill
    return priors, means + ws.center, covs
