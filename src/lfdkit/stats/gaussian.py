"""Multivariate Gaussians: log-densities, linear maps, products, covariance repair.

Notation (shared by :mod:`lfdkit.stats`): ``D`` dimensions, ``n`` samples, ``K``
mixture components, ``P`` Gaussians multiplied together (frames of a TP-GMM).
Covariances are symmetric positive definite ``(D, D)`` matrices; every density
is evaluated through a Cholesky factor ``S = L L^T`` (never an explicit inverse):

    log N(x | mu, S) = -1/2 ||L^-1 (x - mu)||^2 - sum(log diag L) - D/2 log(2 pi).

The public functions validate their input; the ``_``-prefixed kernels below
them assume clean float64 arrays and are what the estimators call in loops.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg

from lfdkit.core.validation import check_array, check_positive

__all__ = [
    "component_logpdf",
    "gaussian_logpdf",
    "gaussian_logpdf_components",
    "cholesky_covariances",
    "transform_gaussian",
    "gaussian_product",
    "regularize_covariance",
    "clip_eigenvalues",
    "logsumexp_rows",
]

LOG_2PI = float(np.log(2.0 * np.pi))


# ----------------------------------------------------------------------------- kernels
def cholesky_covariances(covs: np.ndarray, name: str = "cov") -> np.ndarray:
    """Lower Cholesky factors of one covariance or a stack of them.

    Parameters
    ----------
    covs : ndarray, shape (..., D, D)
        Symmetric positive definite matrices.
    name : str
        Name used in the error message.

    Returns
    -------
    L : ndarray, shape (..., D, D)
        Lower-triangular factors with ``covs = L @ L^T``.

    Raises
    ------
    ValueError
        When a matrix is not positive definite (naming which one).
    """
    try:
        return np.linalg.cholesky(covs)
    except np.linalg.LinAlgError:
        pass
    # find the culprit for a helpful message
    flat = covs.reshape(-1, covs.shape[-2], covs.shape[-1])
    for i, c in enumerate(flat):
        try:
            np.linalg.cholesky(c)
        except np.linalg.LinAlgError:
            w = np.linalg.eigvalsh(0.5 * (c + c.T))
            where = name
            if covs.ndim > 2:
                idx = np.unravel_index(i, covs.shape[:-2])
                where += "[" + ", ".join(str(int(j)) for j in idx) + "]"
            raise ValueError(
                f"{where} must be symmetric positive definite, got smallest eigenvalue {w[0]:.3g}"
            ) from None
    raise ValueError(f"{name} must be symmetric positive definite")  # pragma: no cover


def _inverse_cholesky(chol: np.ndarray) -> np.ndarray:
    """``L^-1`` for a stack of lower-triangular factors (batched triangular solve against I)."""
    eye = np.broadcast_to(np.eye(chol.shape[-1]), chol.shape)
    inv = np.linalg.solve(chol, eye)
    return np.tril(inv)


def _component_logpdf_from_invchol(X: np.ndarray, means: np.ndarray, inv_chol: np.ndarray) -> np.ndarray:
    """Log-density of every sample under every component, (n, K).

    ``inv_chol[k] = L_k^-1``.  The whitened residuals of all components come out
    of a single matrix product ``X @ W`` with ``W = [L_1^-T ... L_K^-T]`` of shape
    (D, K D), so the cost is one BLAS call however many components there are.
    """
    n, d = X.shape
    k = means.shape[0]
    w = inv_chol.transpose(0, 2, 1)  # (K, D, D): L_k^-T
    big = w.transpose(1, 0, 2).reshape(d, k * d)  # (D, K*D)
    shift = np.einsum("kd,kde->ke", means, w).reshape(k * d)
    y = X @ big
    y -= shift
    y = y.reshape(n, k, d)
    maha = np.einsum("nkd,nkd->nk", y, y)
    # log det L^-1 = sum log diag(L^-1)
    half_logdet_prec = np.log(np.diagonal(inv_chol, axis1=1, axis2=2)).sum(axis=1)
    return -0.5 * maha + (half_logdet_prec - 0.5 * d * LOG_2PI)


def component_logpdf(X: np.ndarray, means: np.ndarray, covs: np.ndarray) -> np.ndarray:
    """(n, K) log-densities on clean arrays; raises ``ValueError`` on a non-PD covariance."""
    chol = cholesky_covariances(covs, "covs")
    return _component_logpdf_from_invchol(X, means, _inverse_cholesky(chol))


def logsumexp_rows(a: np.ndarray) -> np.ndarray:
    """``log(sum(exp(a), axis=1))`` of an (n, K) array, stable for very negative entries.

    Rows that are entirely ``-inf`` give ``-inf``.
    """
    m = a.max(axis=1)
    m_safe = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore"):
        return np.log(np.exp(a - m_safe[:, None]).sum(axis=1)) + m_safe


# ----------------------------------------------------------------------------- public API
def gaussian_logpdf(X: Any, mean: Any, cov: Any) -> np.ndarray | float:
    """Log-density of a multivariate Gaussian, ``log N(X | mean, cov)``.

    Parameters
    ----------
    X : array_like, shape (n, D) or (D,)
        Points.
    mean : array_like, shape (D,)
    cov : array_like, shape (D, D)
        Symmetric positive definite covariance.

    Returns
    -------
    logp : ndarray, shape (n,) (a float for a single point)
    """
    mean = check_array(mean, "mean", ndim=1)
    d = mean.shape[0]
    cov = check_array(cov, "cov", shape=(d, d))
    Xa = np.asarray(X, dtype=np.float64)
    single = Xa.ndim == 1
    Xa = check_array(Xa[None, :] if single else Xa, "X", shape=(None, d))
    chol = cholesky_covariances(cov, "cov")
    z = scipy.linalg.solve_triangular(chol, (Xa - mean).T, lower=True, check_finite=False)
    out = -0.5 * np.einsum("ij,ij->j", z, z) - np.log(np.diag(chol)).sum() - 0.5 * d * LOG_2PI
    return float(out[0]) if single else out


def gaussian_logpdf_components(X: Any, means: Any, covs: Any) -> np.ndarray:
    """Log-density of each point under each of K Gaussians at once.

    Parameters
    ----------
    X : array_like, shape (n, D)
    means : array_like, shape (K, D)
    covs : array_like, shape (K, D, D)

    Returns
    -------
    logp : ndarray, shape (n, K)
        ``logp[i, k] = log N(X[i] | means[k], covs[k])``.
    """
    means = check_array(means, "means", ndim=2)
    k, d = means.shape
    covs = check_array(covs, "covs", shape=(k, d, d))
    X = check_array(X, "X", shape=(None, d))
    return component_logpdf(X, means, covs)


def transform_gaussian(mean: Any, cov: Any, A: Any, b: Any | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Image of a Gaussian under the affine map ``x -> A x + b``.

    ``N(A mu + b, A S A^T)``: the factors of the product of linearly transformed
    Gaussians in the task-parameterized GMM (Calinon 2016).

    Parameters
    ----------
    mean : array_like, shape (..., D)
        One mean or a stack of them (e.g. all components of a GMM).
    cov : array_like, shape (..., D, D)
    A : array_like, shape (E, D)
    b : array_like, shape (E,), optional
        Zero when omitted.

    Returns
    -------
    mean_t : ndarray, shape (..., E)
    cov_t : ndarray, shape (..., E, E)
    """
    mean = check_array(mean, "mean")
    if mean.ndim < 1:
        raise ValueError(f"mean must have shape (..., D), got shape {mean.shape}")
    d = mean.shape[-1]
    cov = check_array(cov, "cov")
    if cov.shape != mean.shape + (d,):
        raise ValueError(f"cov must have shape {mean.shape + (d, d)} to match mean, got shape {cov.shape}")
    A = check_array(A, "A", shape=(None, d))
    e = A.shape[0]
    b = np.zeros(e) if b is None else check_array(b, "b", shape=(e,))
    mean_t = mean @ A.T + b
    cov_t = A @ cov @ A.T
    cov_t = 0.5 * (cov_t + np.swapaxes(cov_t, -1, -2))
    return mean_t, cov_t


def gaussian_product(means: Any, covs: Any) -> tuple[np.ndarray, np.ndarray]:
    """Product of P Gaussians, renormalised (the TP-GMM product of Calinon 2016).

    ``prod_j N(mu_j, S_j) ∝ N(mu, S)`` with precision sum
    ``S = (sum_j S_j^-1)^-1`` and ``mu = S sum_j S_j^-1 mu_j``.

    Parameters
    ----------
    means : array_like, shape (..., P, D)
        Means of the factors; leading axes are batch axes (e.g. K components).
    covs : array_like, shape (..., P, D, D)

    Returns
    -------
    mean : ndarray, shape (..., D)
    cov : ndarray, shape (..., D, D)
    """
    means = check_array(means, "means")
    if means.ndim < 2:
        raise ValueError(f"means must have shape (..., P, D), got shape {means.shape}")
    d = means.shape[-1]
    covs = check_array(covs, "covs")
    if covs.shape != means.shape + (d,):
        raise ValueError(f"covs must have shape {means.shape + (d,)} to match means, got shape {covs.shape}")
    if means.shape[-2] < 1:
        raise ValueError("gaussian_product needs at least one Gaussian, got P = 0")
    cholesky_covariances(covs, "covs")  # positive definiteness, with a clear message
    eye = np.broadcast_to(np.eye(d), covs.shape)
    precisions = np.linalg.solve(covs, eye)  # (..., P, D, D)
    info = np.linalg.solve(covs, means[..., None])[..., 0]  # S_j^-1 mu_j, (..., P, D)
    prec = precisions.sum(axis=-3)
    prec = 0.5 * (prec + np.swapaxes(prec, -1, -2))
    chol = np.linalg.cholesky(prec)
    eye_d = np.broadcast_to(np.eye(d), prec.shape)
    inv_chol = np.linalg.solve(chol, eye_d)
    cov = np.swapaxes(inv_chol, -1, -2) @ inv_chol
    cov = 0.5 * (cov + np.swapaxes(cov, -1, -2))
    mean = (cov @ info.sum(axis=-2)[..., None])[..., 0]
    return mean, cov


def regularize_covariance(cov: Any, reg: float) -> np.ndarray:
    """Symmetrise and add ``reg`` to the diagonal: ``(S + S^T)/2 + reg I``.

    Parameters
    ----------
    cov : array_like, shape (..., D, D)
    reg : float, >= 0

    Returns
    -------
    cov_reg : ndarray, shape (..., D, D)
    """
    cov = check_array(cov, "cov")
    if cov.ndim < 2 or cov.shape[-1] != cov.shape[-2]:
        raise ValueError(f"cov must have shape (..., D, D), got shape {cov.shape}")
    reg = check_positive(reg, "reg", strict=False)
    return _regularize(cov, reg)


def _regularize(cov: np.ndarray, reg: float) -> np.ndarray:
    out = 0.5 * (cov + np.swapaxes(cov, -1, -2))
    if reg:
        d = cov.shape[-1]
        out[..., np.arange(d), np.arange(d)] += reg
    return out


def clip_eigenvalues(cov: Any, lower: float | None = None, upper: float | None = None) -> np.ndarray:
    """Clip the eigenvalues of covariance matrices to ``[lower, upper]``.

    ``S = V diag(w) V^T  ->  V diag(clip(w, lower, upper)) V^T``: eigenvalue
    bounds on the covariances (as in the SEDS-on-neoDavid thesis) imposed by
    projection onto the bounded set.

    Parameters
    ----------
    cov : array_like, shape (..., D, D)
        Symmetric matrices (the symmetric part is used).
    lower, upper : float or None
        Bounds, ``0 < lower < upper``; ``None`` leaves that side open.

    Returns
    -------
    cov_clipped : ndarray, shape (..., D, D)
    """
    cov = check_array(cov, "cov")
    if cov.ndim < 2 or cov.shape[-1] != cov.shape[-2]:
        raise ValueError(f"cov must have shape (..., D, D), got shape {cov.shape}")
    lower, upper = check_eig_bounds((lower, upper))
    return _clip_eigenvalues(cov, lower, upper)


def check_eig_bounds(bounds: Any) -> tuple[float | None, float | None]:
    """Validate ``(lower, upper)`` eigenvalue bounds (either may be ``None``)."""
    try:
        lower, upper = bounds
    except (TypeError, ValueError):
        raise ValueError(f"eig_bounds must be a pair (lower, upper), got {bounds!r}") from None
    if lower is not None:
        lower = check_positive(lower, "eig_bounds lower")
    if upper is not None:
        upper = check_positive(upper, "eig_bounds upper")
    if lower is not None and upper is not None and lower >= upper:
        raise ValueError(f"eig_bounds must satisfy lower < upper, got lower={lower!r} >= upper={upper!r}")
    return lower, upper


def _clip_eigenvalues(cov: np.ndarray, lower: float | None, upper: float | None) -> np.ndarray:
    sym = 0.5 * (cov + np.swapaxes(cov, -1, -2))
    if lower is None and upper is None:
        return sym
    w, v = np.linalg.eigh(sym)
    w = np.clip(w, lower, upper)
    out = (v * w[..., None, :]) @ np.swapaxes(v, -1, -2)
    return 0.5 * (out + np.swapaxes(out, -1, -2))
