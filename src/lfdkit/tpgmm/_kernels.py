"""Numba kernel of one online reproduction step (Calinon et al. 2014, eq. 2 then eq. 3 with a scalar input).

Same equations as :func:`lfdkit.tpgmm.reproduction.reproduce` (the numpy
reference and oracle of the tests), for one time step: with ``W_j = A_j^-1``
and the local precisions ``Lambda_i^(j) = Sigma_i^(j)^-1`` precomputed,

    Sigma_i^-1 = sum_j W_j^T Lambda_i^(j) W_j,
    Sigma_i^-1 mu_i = sum_j W_j^T (Lambda_i^(j) mu_i^(j) + Lambda_i^(j) W_j b_j),

then GMR on the first (input) coordinate.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["online_step"]


@njit(cache=True)
def _inv_spd(M):
    """Inverse of a symmetric positive definite matrix through its Cholesky factor."""
    d = M.shape[0]
    L = np.zeros((d, d))
    for j in range(d):
        s = M[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        L[j, j] = np.sqrt(max(s, 1e-300))
        for i in range(j + 1, d):
            s = M[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    Li = np.zeros((d, d))
    for c in range(d):
        Li[c, c] = 1.0 / L[c, c]
        for i in range(c + 1, d):
            s = 0.0
            for k in range(c, i):
                s -= L[i, k] * Li[k, c]
            Li[i, c] = s / L[i, i]
    return Li.T @ Li


@njit(cache=True)
def online_step(x_in, A, b, prec, prec_mu, log_priors):
    """Reference mean (d,) and covariance (d, d) at input ``x_in`` for frames ``A (P, D, D)``, ``b (P, D)``.

    Parameters
    ----------
    x_in : float
    A : (P, D, D)
    b : (P, D)
    prec : (P, K, D, D)
        ``Sigma_i^(j)^-1``.
    prec_mu : (P, K, D)
        ``Sigma_i^(j)^-1 mu_i^(j)``.
    log_priors : (K,)
    """
    P, K, D, _ = prec.shape
    lam = np.zeros((K, D, D))
    eta = np.zeros((K, D))
    for j in range(P):
        W = np.linalg.inv(A[j])
        Wb = W @ b[j]
        Wt = W.T.copy()
        for i in range(K):
            Lw = prec[j, i] @ W
            lam[i] += Wt @ Lw
            eta[i] += Wt @ (prec_mu[j, i] + prec[j, i] @ Wb)
    d = D - 1
    logp = np.empty(K)
    m = np.empty((K, d))
    sc = np.empty((K, d, d))
    for i in range(K):
        S = _inv_spd(0.5 * (lam[i] + lam[i].T))
        mu = S @ eta[i]
        s = S[0, 0]
        dx = x_in - mu[0]
        logp[i] = log_priors[i] - 0.5 * (dx * dx / s + np.log(s))
        for a in range(d):
            m[i, a] = mu[a + 1] + S[a + 1, 0] * dx / s
            for c in range(d):
                sc[i, a, c] = S[a + 1, c + 1] - S[a + 1, 0] * S[0, c + 1] / s
    w = np.exp(logp - logp.max())
    w /= w.sum()
    mean = np.zeros(d)
    cov = np.zeros((d, d))
    for i in range(K):
        mean += w[i] * m[i]
        cov += (w[i] * w[i]) * sc[i]
    return mean, 0.5 * (cov + cov.T)
