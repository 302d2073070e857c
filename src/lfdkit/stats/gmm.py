"""Gaussian mixture models fitted by expectation-maximisation (seed 002 §II-A).

A mixture of K Gaussians in D dimensions,

    p(x) = sum_k pi_k N(x | mu_k, S_k),

is held in the frozen :class:`GMMParams`.  :class:`GMM` estimates it by EM
(the single-frame case, P = 1, of eq. (1) of seed 002):

* E-step: responsibilities ``gamma[n, k] = pi_k N(x_n | mu_k, S_k) / sum_l ...``,
  computed in the log domain with a log-sum-exp, through the inverse Cholesky
  factors of all K covariances in one matrix product;
* M-step: ``pi_k = sum_n gamma_nk / N``, ``mu_k = sum_n gamma_nk x_n / sum_n gamma_nk``,
  ``S_k = sum_n gamma_nk (x_n - mu_k)(x_n - mu_k)^T / sum_n gamma_nk + reg I``,
  optionally followed by clipping the eigenvalues of each ``S_k`` to
  ``eig_bounds``.

Initialisation is k-means++ with a few Lloyd iterations (the "k-means
procedure" of seed 002) on the data scaled to unit variance per dimension (so
that, e.g., positions and velocities in different units weigh alike; EM itself
is unaffected by the scaling) and one M-step on the hard assignment; EM stops when the mean log-likelihood per sample
changes by less than ``tol``.  Model selection by the Bayesian information
criterion: :func:`select_n_components_bic`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np

from lfdkit.core.serialization import register_model
from lfdkit.core.validation import (
    ConvergenceWarning,
    check_array,
    check_is_fitted,
    check_positive,
    check_rng,
)
from lfdkit.stats.kmeans import kmeans
from lfdkit.stats.gaussian import (
    LOG_2PI,
    _clip_eigenvalues,
    _component_logpdf_from_invchol,
    _inverse_cholesky,
    _regularize,
    check_eig_bounds,
    cholesky_covariances,
    logsumexp_rows,
    transform_gaussian,
)

__all__ = [
    "GMMParams",
    "GMM",
    "ConvergenceWarning",
    "gmm_logpdf",
    "gmm_log_responsibilities",
    "em_step",
    "fit_em",
    "select_n_components_bic",
]

PRIOR_TOLERANCE = 1e-6
"""Largest accepted deviation of ``sum(priors)`` from 1."""


# ----------------------------------------------------------------------------- parameters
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

    def marginal(self, idx: Iterable[int]) -> "GMMParams":
        """Marginal mixture over the dimensions ``idx`` (same priors).

        Returns
        -------
        GMMParams with D = len(idx)
        """
        idx = _check_indices(idx, self.n_dims, "idx")
        return GMMParams(self.priors, self.means[:, idx], self.covs[np.ix_(np.arange(self.n_components), idx, idx)])

    def transform(self, A: Any, b: Any | None = None) -> "GMMParams":
        """Mixture of the images ``N(A mu_k + b, A S_k A^T)`` (a factor of eq. (2), seed 002)."""
        means, covs = transform_gaussian(self.means, self.covs, A, b)
        return GMMParams(self.priors, means, covs)

    def logpdf(self, X: Any) -> np.ndarray:
        """Log-density of the mixture at each row of ``X`` (n, D) -> (n,)."""
        return gmm_logpdf(self, X)


def _check_indices(idx: Any, n_dims: int, name: str) -> np.ndarray:
    try:
        arr = np.asarray(list(idx) if not isinstance(idx, np.ndarray) else idx)
    except TypeError:
        raise ValueError(f"{name} must be a sequence of dimension indices, got {idx!r}") from None
    if arr.ndim != 1 or arr.size == 0 or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"{name} must be a non-empty 1-D sequence of integers, got {idx!r}")
    if np.any(arr < 0) or np.any(arr >= n_dims):
        raise ValueError(f"{name} must hold indices in 0..{n_dims - 1}, got {arr.tolist()}")
    if np.unique(arr).size != arr.size:
        raise ValueError(f"{name} must not repeat an index, got {arr.tolist()}")
    return arr.astype(np.intp)


# ----------------------------------------------------------------------------- EM maths
def _weighted_log_components(X: np.ndarray, priors: np.ndarray, means: np.ndarray, covs: np.ndarray) -> np.ndarray:
    """``log pi_k + log N(x_n | mu_k, S_k)``, shape (n, K)."""
    inv_chol = _inverse_cholesky(cholesky_covariances(covs, "covs"))
    with np.errstate(divide="ignore"):
        log_priors = np.log(priors)
    return _component_logpdf_from_invchol(X, means, inv_chol) + log_priors


def gmm_log_responsibilities(params: GMMParams, X: Any) -> tuple[np.ndarray, np.ndarray]:
    """E-step of eq. (1), seed 002, in the log domain.

    Parameters
    ----------
    params : GMMParams
    X : array_like, shape (n, D)

    Returns
    -------
    log_resp : ndarray, shape (n, K)
        ``log gamma[n, k]``.
    log_density : ndarray, shape (n,)
        ``log p(x_n)``.
    """
    X = check_array(X, "X", shape=(None, params.n_dims))
    a = _weighted_log_components(X, params.priors, params.means, params.covs)
    lse = logsumexp_rows(a)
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


class _EMWorkspace:
    """Per-fit constants that make one EM iteration a handful of BLAS calls.

    The data are centered once (``X - c``); responsibilities are kept as a
    (K, n) array so that every reduction over components runs along contiguous
    memory.  With the features ``F[n] = [1, x_n, x_ni x_nj (i <= j)]``
    precomputed, ``log pi_k N(x_n | mu_k, S_k)`` of all samples and components
    is one matrix product ``W F^T`` (W holds ``-P/2``, ``P mu`` and the constant
    of each component, ``P = S^-1``), and the M-step's counts, first and second
    moments are the single product ``gamma F``.  Both
    expansions lose digits when a component is tiny compared to its distance
    from the data center; the workspace detects that (ratio above
    :data:`_CANCELLATION_LIMIT`) and then falls back to the exact centered
    formulas for that iteration.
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
        self.standardized = Xc / np.where(std > 0, std, 1.0)  # for the k-means initialisation

    # E-step: log pi_k N(x_n | mu_k, S_k) as (K, n), then normalised responsibilities
    def log_weighted(self, priors: np.ndarray, means: np.ndarray, covs: np.ndarray) -> np.ndarray:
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
        self, resp: np.ndarray, reg_covar: float, eig_bounds: tuple[float | None, float | None] | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M-step of eq. (1), seed 002 (P = 1) from (K, n) responsibilities, in centered coordinates."""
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
        covs = _regularize(covs, reg_covar)
        if eig_bounds is not None:
            covs = _clip_eigenvalues(covs, *eig_bounds)
        return nk / nk.sum(), means, covs


_CANCELLATION_LIMIT = 1e8
"""Largest scale ratio (distance^2 x precision) for which the expanded quadratic forms are used."""

_MOMENT_LIMIT = 1e6
"""Largest ``mu^2 / S_dd`` for which covariances come from second moments (relative error ~1e-10)."""


def em_step(
    params: GMMParams, X: Any, reg_covar: float = 1e-6, eig_bounds: tuple[float | None, float | None] | None = None
) -> tuple[GMMParams, float]:
    """One EM iteration (E-step then M-step) of eq. (1), seed 002.

    Returns
    -------
    new_params : GMMParams
    mean_log_likelihood : float
        Mean log-likelihood of ``X`` under the *input* ``params``.
    """
    X = check_array(X, "X", shape=(None, params.n_dims), min_rows=1)
    bounds = None if eig_bounds is None else check_eig_bounds(eig_bounds)
    ws = _EMWorkspace(X)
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
    eig_bounds: tuple[float | None, float | None] | None,
    workspace: _EMWorkspace | None = None,
) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], float, int, bool]:
    """EM from given parameters on clean arrays (the kernel of :meth:`GMM.fit`).

    Stops when the mean log-likelihood changes by less than ``tol`` between two
    E-steps, or after ``max_iter`` M-steps.

    Returns
    -------
    (priors, means, covs), mean_log_likelihood, n_iter, converged
        The log-likelihood is that of the returned parameters.
    """
    ws = _EMWorkspace(X) if workspace is None else workspace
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


def _init_from_labels(
    ws: _EMWorkspace, labels: np.ndarray, k: int, reg_covar: float, eig_bounds: tuple | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Parameters from a hard assignment (one M-step with 0/1 responsibilities), uncentered."""
    resp = np.zeros((k, ws.n))
    resp[labels, np.arange(ws.n)] = 1.0
    priors, means, covs = ws.m_step(resp, reg_covar, eig_bounds)
    # a cluster of one point has a zero covariance: give it a share of the data's spread
    small = resp.sum(axis=1) < 2
    if small.any():
        spread = (ws.X.T @ ws.X) / ws.n / k
        fill = _regularize(np.broadcast_to(spread, (int(small.sum()), ws.d, ws.d)).copy(), reg_covar)
        if eig_bounds is not None:
            fill = _clip_eigenvalues(fill, *eig_bounds)
        covs[small] = fill
    return priors, means + ws.center, covs


# ----------------------------------------------------------------------------- estimator
@register_model("GMM")
class GMM:
    """Gaussian mixture model estimated by EM (seed 002 §II-A, eq. (1) with P = 1).

    Parameters
    ----------
    n_components : int, default 1
        Number of Gaussians K.
    reg_covar : float, default 1e-6
        Added to the diagonal of every covariance after each M-step.
    eig_bounds : (lower, upper) or None
        Clip the eigenvalues of every covariance to ``[lower, upper]`` after each
        M-step (either side may be ``None``).  ``0 < lower < upper``.
    max_iter : int, default 200
        Maximum number of EM iterations per initialisation.
    tol : float, default 1e-4
        Convergence threshold on the change of the mean log-likelihood per sample.
    n_init : int, default 1
        Number of k-means++ initialisations (k-means runs on the data scaled to
        unit variance per dimension); the run with the highest final
        log-likelihood is kept.
    n_lloyd : int, default 10
        Lloyd iterations after k-means++ seeding.
    rng : None, int or numpy Generator
        Source of randomness of the initialisation.
    progress : bool, default False
        Show a progress bar over the ``n_init`` restarts (only if they take > 1 s).

    Attributes
    ----------
    params_ : GMMParams
        Fitted parameters.
    log_likelihood_ : float
        Mean log-likelihood per training sample of ``params_``.
    n_iter_ : int
        EM iterations of the kept run.
    converged_ : bool
    n_dims_ : int
    """

    def __init__(
        self,
        n_components: int = 1,
        *,
        reg_covar: float = 1e-6,
        eig_bounds: tuple[float | None, float | None] | None = None,
        max_iter: int = 200,
        tol: float = 1e-4,
        n_init: int = 1,
        n_lloyd: int = 10,
        rng: Any = None,
        progress: bool = False,
    ) -> None:
        self.n_components = n_components
        self.reg_covar = reg_covar
        self.eig_bounds = eig_bounds
        self.max_iter = max_iter
        self.tol = tol
        self.n_init = n_init
        self.n_lloyd = n_lloyd
        self.rng = rng
        self.progress = progress
        self.params_: GMMParams | None = None

    # ---------------------------------------------------------------- checks
    def _check_hyperparameters(self) -> tuple[int, float, tuple | None, int, float, int, int]:
        k = _check_int(self.n_components, "n_components", 1)
        reg = check_positive(self.reg_covar, "reg_covar", strict=False)
        bounds = None if self.eig_bounds is None else check_eig_bounds(self.eig_bounds)
        if bounds == (None, None):
            bounds = None
        max_iter = _check_int(self.max_iter, "max_iter", 0)
        tol = check_positive(self.tol, "tol", strict=False)
        n_init = _check_int(self.n_init, "n_init", 1)
        n_lloyd = _check_int(self.n_lloyd, "n_lloyd", 0)
        return k, reg, bounds, max_iter, tol, n_init, n_lloyd

    def _check_X(self, X: Any) -> np.ndarray:
        check_is_fitted(self, "params_")
        return check_array(X, "X", shape=(None, self.params_.n_dims))

    # ---------------------------------------------------------------- fitting
    def fit(self, X: Any) -> "GMM":
        """Estimate the mixture from samples ``X`` of shape (n, D) by EM.

        Returns
        -------
        self
        """
        k, reg, bounds, max_iter, tol, n_init, n_lloyd = self._check_hyperparameters()
        X = check_array(X, "X", ndim=2, min_rows=1)
        n, d = X.shape
        if d < 1:
            raise ValueError(f"X must have at least one column, got shape {X.shape}")
        if k > n:
            raise ValueError(f"n_components={k} must be <= the number of samples, got {n} samples")
        rng = check_rng(self.rng)
        ws = _EMWorkspace(X)
        best = None
        runs = range(n_init)
        if self.progress and n_init > 1:
            from tqdm.auto import tqdm

            runs = tqdm(runs, desc=f"GMM EM (K={k})", delay=1.0, leave=False)
        for _ in runs:
            _, labels = kmeans(ws.standardized, k, rng, n_lloyd)
            init = _init_from_labels(ws, labels, k, reg, bounds)
            result = fit_em(X, *init, max_iter=max_iter, tol=tol, reg_covar=reg, eig_bounds=bounds, workspace=ws)
            if best is None or result[1] > best[1]:
                best = result
        (priors, means, covs), ll, n_iter, converged = best
        self.params_ = GMMParams(priors, means, covs)
        self.log_likelihood_ = ll
        self.n_iter_ = n_iter
        self.converged_ = converged
        self.n_dims_ = d
        if not converged and max_iter > 0:
            warnings.warn(
                f"EM did not converge within max_iter={max_iter} iterations (tol={tol:g}); "
                "increase max_iter or tol",
                ConvergenceWarning,
                stacklevel=2,
            )
        return self

    @classmethod
    def from_params(cls, params: GMMParams, **kwargs: Any) -> "GMM":
        """A fitted-looking GMM wrapping given parameters (no EM)."""
        if not isinstance(params, GMMParams):
            raise ValueError(f"params must be a GMMParams, got {type(params).__name__}")
        gmm = cls(params.n_components, **kwargs)
        gmm.params_ = params
        gmm.log_likelihood_ = None
        gmm.n_iter_ = 0
        gmm.converged_ = True
        gmm.n_dims_ = params.n_dims
        return gmm

    # ---------------------------------------------------------------- inference
    @property
    def priors_(self) -> np.ndarray:
        check_is_fitted(self, "params_")
        return self.params_.priors

    @property
    def means_(self) -> np.ndarray:
        check_is_fitted(self, "params_")
        return self.params_.means

    @property
    def covs_(self) -> np.ndarray:
        check_is_fitted(self, "params_")
        return self.params_.covs

    def score_samples(self, X: Any) -> np.ndarray:
        """Log-density ``log p(x)`` of each row of ``X`` (n, D) -> (n,)."""
        X = self._check_X(X)
        return gmm_log_responsibilities(self.params_, X)[1]

    def score(self, X: Any) -> float:
        """Mean log-likelihood per sample of ``X`` (n, D)."""
        return float(self.score_samples(X).mean())

    def predict_proba(self, X: Any) -> np.ndarray:
        """Responsibilities ``gamma[n, k]`` (E-step of eq. (1), seed 002), shape (n, K)."""
        X = self._check_X(X)
        return np.exp(gmm_log_responsibilities(self.params_, X)[0])

    def predict(self, X: Any) -> np.ndarray:
        """Most responsible component of each sample, shape (n,)."""
        return np.argmax(self.predict_proba(X), axis=1)

    @property
    def n_parameters(self) -> int:
        """Free parameters: ``(K - 1) + K D + K D (D + 1) / 2``."""
        check_is_fitted(self, "params_")
        k, d = self.params_.n_components, self.params_.n_dims
        return (k - 1) + k * d + k * d * (d + 1) // 2

    def bic(self, X: Any) -> float:
        """Bayesian information criterion ``-2 log L + p log n`` (lower is better)."""
        X = self._check_X(X)
        n = X.shape[0]
        return float(-2.0 * self.score_samples(X).sum() + self.n_parameters * np.log(n))

    def aic(self, X: Any) -> float:
        """Akaike information criterion ``-2 log L + 2 p`` (lower is better)."""
        X = self._check_X(X)
        return float(-2.0 * self.score_samples(X).sum() + 2.0 * self.n_parameters)

    def sample(self, n_samples: int, rng: Any = None) -> np.ndarray:
        """Draw ``n_samples`` points from the mixture.

        Returns
        -------
        X : ndarray, shape (n_samples, D)
        """
        check_is_fitted(self, "params_")
        n = _check_int(n_samples, "n_samples", 0)
        rng = check_rng(rng)
        p = self.params_
        comp = rng.choice(p.n_components, size=n, p=p.priors)
        z = rng.standard_normal((n, p.n_dims))
        chol = np.linalg.cholesky(p.covs)
        return p.means[comp] + np.einsum("nij,nj->ni", chol[comp], z)

    # ---------------------------------------------------------------- files
    def to_dict(self) -> tuple[dict, dict[str, np.ndarray]]:
        """JSON parameters and arrays for :func:`lfdkit.core.serialization.save_model`."""
        check_is_fitted(self, "params_")
        rng = self.rng if isinstance(self.rng, int) and not isinstance(self.rng, bool) else None
        params = {
            "n_components": int(self.n_components),
            "reg_covar": float(self.reg_covar),
            "eig_bounds": None
            if self.eig_bounds is None
            else [None if b is None else float(b) for b in self.eig_bounds],
            "max_iter": int(self.max_iter),
            "tol": float(self.tol),
            "n_init": int(self.n_init),
            "n_lloyd": int(self.n_lloyd),
            "rng": rng,
            "log_likelihood": None if self.log_likelihood_ is None else float(self.log_likelihood_),
            "n_iter": int(self.n_iter_),
            "converged": bool(self.converged_),
        }
        extra = getattr(self, "training_data_", None)
        if isinstance(extra, dict):
            params["training_data"] = extra
        arrays = {"priors": self.params_.priors, "means": self.params_.means, "covs": self.params_.covs}
        return params, arrays

    @classmethod
    def from_dict(cls, params: dict, arrays: dict[str, np.ndarray]) -> "GMM":
        """Rebuild a fitted GMM written by :meth:`to_dict`."""
        bounds = params.get("eig_bounds")
        gmm = cls(
            int(params["n_components"]),
            reg_covar=float(params["reg_covar"]),
            eig_bounds=None if bounds is None else tuple(bounds),
            max_iter=int(params["max_iter"]),
            tol=float(params["tol"]),
            n_init=int(params["n_init"]),
            n_lloyd=int(params.get("n_lloyd", 10)),
            rng=params.get("rng"),
        )
        gmm.params_ = GMMParams(arrays["priors"], arrays["means"], arrays["covs"])
        gmm.log_likelihood_ = params.get("log_likelihood")
        gmm.n_iter_ = int(params.get("n_iter", 0))
        gmm.converged_ = bool(params.get("converged", True))
        gmm.n_dims_ = gmm.params_.n_dims
        if "training_data" in params:
            gmm.training_data_ = params["training_data"]
        return gmm

    def __repr__(self) -> str:
        state = "unfitted" if self.params_ is None else f"D={self.params_.n_dims}"
        return f"GMM(n_components={self.n_components}, {state})"


def _check_int(value: Any, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def select_n_components_bic(
    X: Any,
    candidates: Iterable[int],
    rng: Any = None,
    progress: bool = True,
    **gmm_kwargs: Any,
) -> tuple[int, GMM, dict[int, float]]:
    """Choose the number of components by the Bayesian information criterion.

    Fits one :class:`GMM` per candidate K (with ``gmm_kwargs``) and keeps the
    one of lowest BIC (seed 002 §III selects K this way).

    Parameters
    ----------
    X : array_like, shape (n, D)
    candidates : iterable of int
        Numbers of components to try, each in 1..n.
    rng : None, int or Generator
        Each candidate gets an independent child stream.
    progress : bool, default True
        Progress bar over the candidates (shown only if the search takes > 1 s).

    Returns
    -------
    best_k : int
    best_gmm : GMM
        The fitted model of ``best_k`` components.
    bics : dict of int to float
        BIC of every candidate.
    """
    X = check_array(X, "X", ndim=2, min_rows=1)
    try:
        cands = [c for c in candidates]
    except TypeError:
        raise ValueError(f"candidates must be an iterable of integers, got {candidates!r}") from None
    if not cands:
        raise ValueError("candidates must hold at least one number of components, got none")
    cands = [_check_int(c, "each candidate", 1) for c in cands]
    if max(cands) > X.shape[0]:
        raise ValueError(f"candidates must be <= the number of samples ({X.shape[0]}), got {max(cands)}")
    if "rng" in gmm_kwargs:
        raise ValueError("pass rng as the rng argument of select_n_components_bic, not in gmm_kwargs")
    streams = check_rng(rng).spawn(len(cands))
    it = zip(cands, streams)
    if progress:
        from tqdm.auto import tqdm

        it = tqdm(it, total=len(cands), desc="BIC model selection", delay=1.0, leave=False)
    bics: dict[int, float] = {}
    models: dict[int, GMM] = {}
    for k, stream in it:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            gmm = GMM(k, rng=stream, **gmm_kwargs).fit(X)
        bics[k] = gmm.bic(X)
        models[k] = gmm
    best_k = min(bics, key=bics.get)
    return best_k, models[best_k], bics
