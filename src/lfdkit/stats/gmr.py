"""Gaussian mixture regression (GMR; Ghahramani & Jordan 1994, Calinon et al. 2007).

For a mixture over ``xi = [xi_I, xi_O]`` (any split of the D dimensions into
input indices ``I`` and output indices ``O``), the conditional ``p(xi_O | xi_I)``
is again a mixture, with

* activations ``h_k(x) = pi_k N(x | mu_k^I, S_k^I) / sum_l pi_l N(x | mu_l^I, S_l^I)``;
* component means ``m_k(x) = mu_k^O + S_k^OI (S_k^I)^-1 (x - mu_k^I)``;
* component covariances ``S_k^O - S_k^OI (S_k^I)^-1 S_k^IO`` (independent of x).

GMR returns the mean ``m(x) = sum_k h_k m_k`` and, by default, the
exact covariance of the conditional mixture (``covariance="mixture"``; law of total covariance)

    S(x) = sum_k h_k [S_k^O|I + (m_k - m)(m_k - m)^T];

``covariance="squared-weights"`` gives instead ``sum_k h_k^2 S_k^O|I``, the
covariance of a weighted sum of independent Gaussians written in Calinon et al. (2007).

Everything that does not depend on the query is computed once by
:func:`precompute_gmr` into a frozen :class:`GMRPrecomputed`; every function
accepts either that or a :class:`~lfdkit.stats.gmm.GMMParams` (then the
precomputation runs on each call).  Queries are processed as one batch (no
Python loop over points).

Queries must be finite, and so must the result: a query so far from every
component (``|x| ~ 1e150`` and beyond) that its squared Mahalanobis distance
overflows float64 raises ``ValueError`` naming the row, in :func:`gmr`,
:func:`gmr_mean`, :func:`responsibilities` and :func:`gmr_condition`.  The
unchecked fast paths :func:`gmr_mean_precomputed` and :func:`gmr_components`
(for rollouts, which flag a non-finite velocity as divergence) return NaN there;
callers that answer user queries check their result with
:func:`lfdkit.core.validation.check_finite_output`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np

from lfdkit.core.validation import check_array, check_finite_output, check_indices
from lfdkit.stats.gaussian import LOG_2PI, _inverse_cholesky, cholesky_covariances
from lfdkit.stats.gmm import GMMParams

__all__ = [
    "GMRPrecomputed",
    "precompute_gmr",
    "responsibilities",
    "gmr",
    "gmr_mean",
    "gmr_mean_precomputed",
    "gmr_components",
    "gmr_condition",
]


@dataclass(frozen=True, eq=False)
class GMRPrecomputed:
    """Query-independent quantities of GMR for one input/output split.

    Attributes
    ----------
    in_idx : ndarray of int, shape (d_in,)
    out_idx : ndarray of int, shape (d_out,)
    priors : ndarray, shape (K,)
    log_weights : ndarray, shape (K,)
        ``log pi_k + log`` of the normaliser of the input marginal ``N(mu_k^I, S_k^I)``.
    means_in : ndarray, shape (K, d_in)
    whiten : ndarray, shape (d_in, K d_in)
        ``[L_1^-T ... L_K^-T]`` with ``S_k^I = L_k L_k^T``.
    whiten_shift : ndarray, shape (K d_in,)
        ``mu_k^I`` pushed through the same map.
    slopes : ndarray, shape (d_in, K d_out)
        ``[A_1^T ... A_K^T]`` with ``A_k = S_k^OI (S_k^I)^-1``.
    intercepts : ndarray, shape (K d_out,)
        ``mu_k^O - A_k mu_k^I``, flattened.
    cond_covs : ndarray, shape (K, d_out, d_out)
        ``S_k^O - A_k S_k^IO``.
    """

    in_idx: np.ndarray
    out_idx: np.ndarray
    priors: np.ndarray
    log_weights: np.ndarray
    means_in: np.ndarray
    whiten: np.ndarray
    whiten_shift: np.ndarray
    slopes: np.ndarray
    intercepts: np.ndarray
    cond_covs: np.ndarray

    @property
    def n_components(self) -> int:
        return int(self.priors.shape[0])

    @property
    def d_in(self) -> int:
        return int(self.in_idx.shape[0])

    @property
    def d_out(self) -> int:
        return int(self.out_idx.shape[0])

    def regression_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``A_k`` (K, d_out, d_in) and ``b_k`` (K, d_out) of the local linear models ``m_k = A_k x + b_k``."""
        k, di, do = self.n_components, self.d_in, self.d_out
        A = self.slopes.reshape(di, k, do).transpose(1, 2, 0)
        return A, self.intercepts.reshape(k, do)


def precompute_gmr(params: GMMParams, in_idx: Iterable[int], out_idx: Iterable[int] | None = None) -> GMRPrecomputed:
    """Precompute the per-component regression matrices of GMR.

    Parameters
    ----------
    params : GMMParams
        Joint mixture over D dimensions.
    in_idx : sequence of int
        Input dimensions ``I``.
    out_idx : sequence of int, optional
        Output dimensions ``O`` (default: all the others), disjoint from ``in_idx``.

    Returns
    -------
    GMRPrecomputed
    """
    if not isinstance(params, GMMParams):
        raise ValueError(f"params must be a GMMParams, got {type(params).__name__}")
    d = params.n_dims
    i_in = check_indices(in_idx, d, "in_idx")
    if out_idx is None:
        i_out = np.setdiff1d(np.arange(d), i_in).astype(np.intp)
        if i_out.size == 0:
            raise ValueError(f"in_idx covers all {d} dimensions: there is nothing left to predict")
    else:
        i_out = check_indices(out_idx, d, "out_idx")
    common = np.intersect1d(i_in, i_out)
    if common.size:
        raise ValueError(f"in_idx and out_idx must be disjoint, got both containing {common.tolist()}")
    k = params.n_components
    di, do = i_in.size, i_out.size
    covs, means = params.covs, params.means
    s_oi = covs[:, i_out[:, None], i_in[None, :]]  # (K, do, di)
    s_oo = covs[:, i_out[:, None], i_out[None, :]]  # (K, do, do)
    mu_i, mu_o = means[:, i_in], means[:, i_out]
    log_weights, whiten, whiten_shift, inv_chol = _input_terms(params, i_in)
    # A_k = S_oi S_ii^-1 = (S_oi L^-T) L^-1
    A = (s_oi @ inv_chol.transpose(0, 2, 1)) @ inv_chol  # (K, do, di)
    cond = s_oo - A @ s_oi.transpose(0, 2, 1)
    cond = 0.5 * (cond + cond.transpose(0, 2, 1))
    slopes = A.transpose(2, 0, 1).reshape(di, k * do)
    intercepts = (mu_o - np.einsum("kij,kj->ki", A, mu_i)).reshape(k * do)
    arrays = dict(
        in_idx=i_in,
        out_idx=i_out,
        priors=params.priors,
        log_weights=log_weights,
        means_in=mu_i,
        whiten=whiten,
        whiten_shift=whiten_shift,
        slopes=np.ascontiguousarray(slopes),
        intercepts=intercepts,
        cond_covs=cond,
    )
    for a in arrays.values():
        a.flags.writeable = False
    return GMRPrecomputed(**arrays)


def _input_terms(params: GMMParams, i_in: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Log-weights, whitening map and shift of the input marginals, and ``L_k^-1``."""
    k, di = params.n_components, i_in.size
    s_ii = params.covs[:, i_in[:, None], i_in[None, :]]  # (K, di, di)
    inv_chol = _inverse_cholesky(cholesky_covariances(s_ii, "input covariances"))
    w = inv_chol.transpose(0, 2, 1)  # L^-T: whitened residual = x @ L^-T
    whiten = np.ascontiguousarray(w.transpose(1, 0, 2).reshape(di, k * di))
    whiten_shift = np.einsum("kd,kde->ke", params.means[:, i_in], w).reshape(k * di)
    half_logdet_prec = np.log(np.diagonal(inv_chol, axis1=1, axis2=2)).sum(axis=1)
    with np.errstate(divide="ignore"):
        log_weights = np.log(params.priors) + half_logdet_prec - 0.5 * di * LOG_2PI
    return log_weights, whiten, whiten_shift, inv_chol


def _resolve(params: GMMParams | GMRPrecomputed, in_idx: Any, out_idx: Any) -> GMRPrecomputed:
    if isinstance(params, GMRPrecomputed):
        if in_idx is not None and not np.array_equal(np.asarray(in_idx), params.in_idx):
            raise ValueError(
                f"in_idx {list(np.asarray(in_idx))} does not match the precomputed in_idx {params.in_idx.tolist()}"
            )
        if out_idx is not None and not np.array_equal(np.asarray(out_idx), params.out_idx):
            raise ValueError(
                f"out_idx {list(np.asarray(out_idx))} does not match the precomputed out_idx {params.out_idx.tolist()}"
            )
        return params
    if in_idx is None:
        raise ValueError("in_idx is required when params is a GMMParams")
    return precompute_gmr(params, in_idx, out_idx)


def _check_queries(X_in: Any, d_in: int) -> tuple[np.ndarray, bool]:
    if isinstance(X_in, np.ndarray) and X_in.dtype == np.float64 and X_in.ndim == 2 and X_in.shape[1] == d_in:
        Xa = X_in  # fast path for clean arrays (still checked for finiteness)
        if not np.isfinite(Xa).all():
            check_array(Xa, "X_in", shape=(None, d_in))
        return Xa, False
    Xa = np.asarray(X_in, dtype=np.float64)
    single = Xa.ndim == 1
    Xa = check_array(Xa[None, :] if single else Xa, "X_in", shape=(None, d_in))
    return Xa, single


def _activations(pre: GMRPrecomputed, X: np.ndarray) -> np.ndarray:
    """Activations ``h`` (n, K), one matrix product for all components."""
    m2 = _mahalanobis2(X, pre.whiten, pre.whiten_shift, pre.n_components, pre.d_in)
    return _activations_from_m2(m2, pre.log_weights, overwrite=True)


def _mahalanobis2(X: np.ndarray, whiten: np.ndarray, shift: np.ndarray, k: int, di: int) -> np.ndarray:
    """Squared Mahalanobis distances (n, K) of the queries to the input marginals, one matrix product."""
    n = X.shape[0]
    y = X @ whiten
    y -= shift
    y = y.reshape(n, k, di)
    return np.einsum("nkd,nkd->nk", y, y)


def _activations_from_m2(m2: np.ndarray, log_weights: np.ndarray, overwrite: bool = False) -> np.ndarray:
    """``h`` (n, K) from squared Mahalanobis distances; ``overwrite`` reuses ``m2``'s memory (hot loops)."""
    a = m2 if overwrite else m2.copy()
    a *= -0.5
    a += log_weights
    a -= a.max(axis=1, keepdims=True)
    np.maximum(a, -700.0, out=a)  # exp below -708 underflows (and is slow); h stays exact to 1e-300
    np.exp(a, out=a)
    a /= a.sum(axis=1, keepdims=True)
    return a


def _component_means(pre: GMRPrecomputed, X: np.ndarray) -> np.ndarray:
    """``m_k(x)`` for all queries and components, (n, K, d_out)."""
    m = X @ pre.slopes
    m += pre.intercepts
    return m.reshape(X.shape[0], pre.n_components, pre.d_out)


def responsibilities(
    params: GMMParams | GMRPrecomputed, X_in: Any, in_idx: Iterable[int] | None = None
) -> np.ndarray:
    """Activations ``h_k(x)`` of GMR, from the input marginals.

    Parameters
    ----------
    params : GMMParams or GMRPrecomputed
    X_in : array_like, shape (n, d_in) or (d_in,)
    in_idx : sequence of int
        Input dimensions (optional with a GMRPrecomputed).

    Returns
    -------
    h : ndarray, shape (n, K) (or (K,) for a single point); rows sum to 1.
    """
    if isinstance(params, GMMParams):
        i_in = check_indices(in_idx, params.n_dims, "in_idx")
        log_weights, whiten, shift, _ = _input_terms(params, i_in)
        X, single = _check_queries(X_in, i_in.size)
        m2 = _mahalanobis2(X, whiten, shift, params.n_components, i_in.size)
        h = _activations_from_m2(m2, log_weights, overwrite=True)
    else:
        pre = _resolve(params, in_idx, None)
        X, single = _check_queries(X_in, pre.d_in)
        h = _activations(pre, X)
    check_finite_output(h, X, "X_in", "the GMR activations")
    return h[0] if single else h


def gmr_mean(
    params: GMMParams | GMRPrecomputed,
    X_in: Any,
    in_idx: Iterable[int] | None = None,
    out_idx: Iterable[int] | None = None,
) -> np.ndarray:
    """Conditional mean ``sum_k h_k(x) m_k(x)`` of GMR (no covariance: faster).

    Parameters
    ----------
    params : GMMParams or GMRPrecomputed
    X_in : array_like, shape (n, d_in) or (d_in,)
    in_idx, out_idx : sequence of int
        Input and output dimensions (``out_idx`` defaults to the complement;
        both optional with a GMRPrecomputed).

    Returns
    -------
    mean : ndarray, shape (n, d_out) (or (d_out,) for a single point)
    """
    pre = _resolve(params, in_idx, out_idx)
    X, single = _check_queries(X_in, pre.d_in)
    h = _activations(pre, X)
    m = _component_means(pre, X)
    out = np.einsum("nk,nkd->nd", h, m)
    check_finite_output(out, X, "X_in", "the GMR mean")
    return out[0] if single else out


def gmr_mean_precomputed(pre: GMRPrecomputed, X: np.ndarray) -> np.ndarray:
    """Fast path of :func:`gmr_mean` for inner loops (rollouts): no input checks.

    Parameters
    ----------
    pre : GMRPrecomputed
    X : ndarray of float64, shape (n, d_in)
        Must already be a clean, finite 2-D array (the caller validated it).

    Returns
    -------
    mean : ndarray, shape (n, d_out)
        NaN in the rows whose query lies beyond the representable range (module docstring);
        check with :func:`lfdkit.core.validation.check_finite_output` where that must raise.
    """
    h = _activations(pre, X)
    m = _component_means(pre, X)
    return np.einsum("nk,nkd->nd", h, m)


def gmr_components(pre: GMRPrecomputed, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The parts of GMR, for callers that reshape them (no input checks).

    Parameters
    ----------
    pre : GMRPrecomputed
    X : ndarray of float64, shape (n, d_in), clean and finite.

    Returns
    -------
    h : ndarray (n, K), activations; means : ndarray (n, K, d_out), ``m_k(x) = A_k x + b_k``;
    m2 : ndarray (n, K), squared Mahalanobis distances of x to the input marginals ``N(mu_k^I, S_k^I)``.
    """
    m2 = _mahalanobis2(X, pre.whiten, pre.whiten_shift, pre.n_components, pre.d_in)
    return _activations_from_m2(m2, pre.log_weights), _component_means(pre, X), m2


def gmr(
    params: GMMParams | GMRPrecomputed,
    X_in: Any,
    in_idx: Iterable[int] | None = None,
    out_idx: Iterable[int] | None = None,
    covariance: str = "mixture",
) -> tuple[np.ndarray, np.ndarray]:
    """Gaussian mixture regression: the conditional ``p(xi_O | xi_I = x)`` of a mixture.

    Parameters
    ----------
    params : GMMParams or GMRPrecomputed
    X_in : array_like, shape (n, d_in) or (d_in,)
        Query inputs.
    in_idx, out_idx : sequence of int
        Input and output dimensions (``out_idx`` defaults to the complement;
        both optional with a GMRPrecomputed).
    covariance : {"mixture", "squared-weights"}
        ``"mixture"`` (default): exact covariance of the conditional mixture,
        ``sum_k h_k [S_k^O|I + (m_k - m)(m_k - m)^T]``; ``"squared-weights"``: the
        ``sum_k h_k^2 S_k^O|I`` of Calinon et al. (2007).

    Returns
    -------
    means : ndarray, shape (n, d_out)
    covs : ndarray, shape (n, d_out, d_out)
        (shapes (d_out,) and (d_out, d_out) for a single point).
    """
    if covariance not in ("mixture", "squared-weights"):
        raise ValueError(f"covariance must be 'mixture' or 'squared-weights', got {covariance!r}")
    pre = _resolve(params, in_idx, out_idx)
    X, single = _check_queries(X_in, pre.d_in)
    n, k, do = X.shape[0], pre.n_components, pre.d_out
    h = _activations(pre, X)
    m = _component_means(pre, X)
    mean = np.einsum("nk,nkd->nd", h, m)
    flat_cond = pre.cond_covs.reshape(k, do * do)
    if covariance == "mixture":
        cov = (h @ flat_cond).reshape(n, do, do)
        dm = m - mean[:, None, :]
        cov += np.matmul((dm * h[:, :, None]).transpose(0, 2, 1), dm)
    else:
        cov = (np.square(h) @ flat_cond).reshape(n, do, do)
    cov = 0.5 * (cov + cov.transpose(0, 2, 1))
    check_finite_output(mean, X, "X_in", "the GMR mean")
    check_finite_output(cov, X, "X_in", "the GMR covariance")
    if single:
        return mean[0], cov[0]
    return mean, cov


def gmr_condition(
    params: GMMParams | GMRPrecomputed,
    x_in: Any,
    in_idx: Iterable[int] | None = None,
    out_idx: Iterable[int] | None = None,
) -> GMMParams:
    """The full conditional mixture ``p(xi_O | xi_I = x_in)`` at one input point.

    Parameters
    ----------
    x_in : array_like, shape (d_in,)

    Returns
    -------
    GMMParams over the ``d_out`` output dimensions, with priors ``h_k(x_in)``.
    """
    pre = _resolve(params, in_idx, out_idx)
    x = check_array(x_in, "x_in", shape=(pre.d_in,))[None, :]
    h = check_finite_output(_activations(pre, x), x, "x_in", "the GMR activations")[0]
    m = check_finite_output(_component_means(pre, x), x, "x_in", "the GMR component means")[0]
    return GMMParams(h / h.sum(), m, pre.cond_covs)
