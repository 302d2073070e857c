"""EM over frames for a task-parameterized GMM (Calinon et al. 2014, Sec. II-A, eq. 1).

Parameters ``{pi_i, {mu_i^(j), Sigma_i^(j)}_j}_i`` are fitted to the tensor
dataset ``X (N, P, D)``: the E-step weighs each component by the *product* of
its per-frame likelihoods,

    gamma_{n,i} = pi_i prod_j N(X_n^(j) | mu_i^(j), Sigma_i^(j)) / sum_k pi_k prod_j N(X_n^(j) | mu_k^(j), Sigma_k^(j)),

and the M-step re-estimates each frame's centers and covariances from the
shared responsibilities,

    pi_i = sum_n gamma_{n,i} / N,   mu_i^(j) = sum_n gamma_{n,i} X_n^(j) / sum_n gamma_{n,i},
    Sigma_i^(j) = sum_n gamma_{n,i} (X_n^(j) - mu_i^(j)) (X_n^(j) - mu_i^(j))^T / sum_n gamma_{n,i}.

Everything is vectorised over samples and frames; the per-frame
log-densities come from :mod:`lfdkit.stats.gaussian`.  Model selection uses
the Bayesian information criterion (Schwarz 1978).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from lfdkit.stats.gaussian import component_logpdf, logsumexp_rows
from lfdkit.stats.kmeans import kmeans
from lfdkit.tpgmm.params import TPGMMParams

__all__ = [
    "tpgmm_log_joint",
    "tpgmm_e_step",
    "shrink_covariances",
    "distance_covariance_floor",
    "tpgmm_m_step",
    "tpgmm_initialize",
    "tpgmm_em",
    "tpgmm_n_parameters",
    "tpgmm_bic",
    "relative_regularisation",
]


def tpgmm_log_joint(X: np.ndarray, params: TPGMMParams) -> np.ndarray:
    """``log pi_i + sum_j log N(X_n^(j) | mu_i^(j), Sigma_i^(j))`` for every sample and component.

    Parameters
    ----------
    X : ndarray, shape (N, P, D)
    params : TPGMMParams

    Returns
    -------
    log_joint : ndarray, shape (N, K)
        The numerator of the E-step of eq. (1), in logs.
    """
    out = np.zeros((X.shape[0], params.n_components))
    for j in range(params.n_frames):
        out += component_logpdf(X[:, j], params.means[j], params.covs[j])
    with np.errstate(divide="ignore"):
        out += np.log(params.priors)
    return out


def tpgmm_e_step(X: np.ndarray, params: TPGMMParams) -> tuple[np.ndarray, float]:
    """E-step of eq. (1): responsibilities from the product of per-frame likelihoods.

    Returns
    -------
    gamma : ndarray, shape (N, K)
    mean_loglik : float
        Mean over samples of ``log sum_i pi_i prod_j N(...)``.
    """
    lj = tpgmm_log_joint(X, params)
    norm = logsumexp_rows(lj)
    gamma = np.exp(lj - norm[:, None])
    return gamma, float(norm.mean())


def shrink_covariances(covs: np.ndarray, shrinkage: float, n_inputs: int = 0) -> np.ndarray:
    """Shrink covariances towards a diagonal, either jointly or on the output-given-input part.

    ``n_inputs = 0``: ``(1 - s) Sigma + s diag(Sigma)`` on the whole matrix.
    ``n_inputs = m > 0`` (the first ``m`` dimensions are the GMR inputs, e.g.
    time): only the conditional covariance
    ``C = Sigma_OO - Sigma_OI Sigma_II^-1 Sigma_IO`` is shrunk,
    ``C' = (1 - s) C + s diag(C)``, and ``Sigma_OO = C' + Sigma_OI Sigma_II^-1 Sigma_IO``
    is rebuilt; ``Sigma_II``, ``Sigma_IO`` and so the regression of the outputs
    on the input (the mean of eq. 3) are kept.  Shrinking ``Sigma_IO`` too
    (``n_inputs = 0`` on ``[t, x]`` data) would leave part of the motion that
    time explains as spurious output variance: a component spanning a moving
    segment then looks imprecise in every frame, also in the frame where the
    demonstrations agree (e.g. the end frame at the end), and the product of
    eq. (2) no longer favours that frame.

    Parameters
    ----------
    covs : ndarray, shape (..., D, D)
    shrinkage : float in [0, 1)
    n_inputs : int

    Returns
    -------
    covs : ndarray, shape (..., D, D)
        A new array.
    """
    covs = np.array(covs, dtype=float)
    s = float(shrinkage)
    if not s:
        return covs
    m = int(n_inputs)
    d = covs.shape[-1]
    if m <= 0:
        idx = np.arange(d)
        diag = covs[..., idx, idx].copy()
        covs *= 1.0 - s
        covs[..., idx, idx] += s * diag
        return covs
    s_ii = covs[..., :m, :m]
    s_oi = covs[..., m:, :m]
    expl = s_oi @ np.linalg.solve(s_ii, np.swapaxes(s_oi, -1, -2))  # Sigma_OI Sigma_II^-1 Sigma_IO
    expl = 0.5 * (expl + np.swapaxes(expl, -1, -2))
    cond = covs[..., m:, m:] - expl
    io = np.arange(d - m)
    diag = cond[..., io, io].copy()
    cond *= 1.0 - s
    cond[..., io, io] += s * diag
    covs[..., m:, m:] = cond + expl
    return covs


def tpgmm_m_step(
    X: np.ndarray,
    gamma: np.ndarray,
    reg: np.ndarray,
    shrinkage: float = 0.0,
    n_inputs: int = 0,
) -> TPGMMParams:
    """M-step of eq. (1) with covariance regularisation.

    Parameters
    ----------
    X : ndarray, shape (N, P, D)
    gamma : ndarray, shape (N, K)
    reg : ndarray, shape (P, D)
        Added to the diagonal of every frame's covariances.
    shrinkage : float in [0, 1)
        Shrink each covariance towards a diagonal (:func:`shrink_covariances`;
        0: the plain eq. 1).  With few demonstrations a frame that is
        irrelevant in a phase sees only a handful of distinct situations, and
        its covariance is spuriously precise in some directions; shrinkage
        removes that false precision (and keeps the genuinely small variances
        of the relevant frame).
    n_inputs : int
        Leading input dimensions whose cross-covariances are kept (1 for time
        input: only the conditional covariance given time is shrunk); 0 shrinks
        the whole matrix.
    Returns
    -------
    params : TPGMMParams
    """
    n, p, d = X.shape
    nk = gamma.sum(axis=0) + 10.0 * np.finfo(float).eps  # (K,)
    priors = nk / nk.sum()
    means = np.einsum("nk,npd->pkd", gamma, X) / nk[None, :, None]
    diff = X[:, :, None, :] - means[None]  # (N, P, K, D)
    wdiff = diff * gamma[:, None, :, None]
    covs = np.einsum("npkd,npke->pkde", wdiff, diff) / nk[None, :, None, None]
    covs = 0.5 * (covs + np.swapaxes(covs, -1, -2))
    idx = np.arange(d)
    covs[:, :, idx, idx] += reg[:, None, :]  # (shrinking keeps diagonals: same as loading afterwards)
    if shrinkage:
        covs = shrink_covariances(covs, shrinkage, n_inputs)
    return TPGMMParams(priors, means, covs)


def distance_covariance_floor(
    means: np.ndarray, covs: np.ndarray, angle: float, dims: Sequence[int] | None = None, power: float = 1.0
) -> np.ndarray:
    """Add an isotropic floor ``angle^2 ||mu_i^(j)[dims]||^2 I`` on ``dims`` to each frame's covariances.

    A frame known only up to a small rotation of ``angle`` rad moves a point at
    distance ``r`` from its origin by about ``angle * r``: a frame's precision
    must degrade with the distance from it.  Without the floor, a frame that
    the training situations never moved (cone 1 in the peg task of Calinon et al. 2014,
    Sec. III) looks precise far from its origin in the directions the training
    situations did not excite, and in a new situation that frame's false
    precision pulls the product of eq. (2) away from the relevant frame.

    Parameters
    ----------
    means : ndarray, shape (P, K, D)
        Component centers in each frame's coordinates (origin = the frame).
    covs : ndarray, shape (P, K, D, D)
    angle : float
        Angular uncertainty of the frames, rad (>= 0).
    dims : sequence of int, optional
        The position dimensions (those a rotation acts on); default: all.
    power : float
        The floor's standard deviation is ``angle * r^power``: 1 for a fixed
        angular uncertainty; 2 for one growing with the distance (``angle`` is
        then in rad per unit length), which keeps a frame precise close to
        itself, where its own geometry decides the motion, and lets it lose
        precision fast far away, where the training situations may not have
        shown how the motion relates to it.

    Returns
    -------
    covs : ndarray, shape (P, K, D, D)
        A new array.
    """
    covs = np.array(covs, dtype=float)
    idx = np.arange(means.shape[-1]) if dims is None else np.asarray(dims, dtype=np.intp)
    r2 = np.sum(means[..., idx] ** 2, axis=-1)  # (P, K)
    covs[..., idx, idx] += (float(angle) ** 2 * r2 ** float(power))[..., None]
    return covs


def tpgmm_initialize(
    X: np.ndarray,
    n_components: int,
    rng: np.random.Generator,
    reg: np.ndarray,
    method: str = "kmeans",
    shrinkage: float = 0.0,
    n_inputs: int = 0,
) -> TPGMMParams:
    """Initial parameters: hard assignments from k-means (on all frames' coordinates) or time bins.

    Parameters
    ----------
    X : ndarray, shape (N, P, D)
    n_components : int
    rng : numpy Generator
    reg : ndarray, shape (P, D)
    method : {"kmeans", "kbins"}
        ``"kmeans"``: k-means++ and Lloyd on the flattened ``(N, P*D)`` data,
        each dimension scaled to unit variance (the initialisation of Calinon et al. 2014, Sec. II-A);
        ``"kbins"``: K equal bins of the first coordinate (time).
    shrinkage, n_inputs : float, int
        See :func:`tpgmm_m_step`.
    """
    n = X.shape[0]
    if method == "kmeans":
        flat = X.reshape(n, -1)
        std = flat.std(axis=0)
        flat = (flat - flat.mean(axis=0)) / np.where(std > 0, std, 1.0)
        _, labels = kmeans(flat, n_components, rng, n_iter=30)
    elif method == "kbins":
        order = np.argsort(X[:, 0, 0], kind="stable")
        labels = np.empty(n, dtype=np.intp)
        labels[order] = (np.arange(n) * n_components) // n
    else:
        raise ValueError(f"init must be 'kmeans' or 'kbins', got {method!r}")
    gamma = np.zeros((n, n_components))
    gamma[np.arange(n), labels] = 1.0
    return tpgmm_m_step(X, gamma, reg, shrinkage, n_inputs)


def tpgmm_em(
    X: np.ndarray,
    init: TPGMMParams,
    reg: np.ndarray,
    max_iter: int = 200,
    tol: float = 1e-6,
    shrinkage: float = 0.0,
    n_inputs: int = 0,
) -> tuple[TPGMMParams, float, int, bool]:
    """Run EM (eq. 1) from ``init`` until the mean log-likelihood gains less than ``tol``.

    ``shrinkage`` and ``n_inputs`` are those of :func:`tpgmm_m_step`.

    Returns
    -------
    params : TPGMMParams
    mean_loglik : float
        Mean log-likelihood of the returned parameters.
    n_iter : int
    converged : bool
    """
    params = init
    prev = -np.inf
    for it in range(1, max_iter + 1):
        gamma, ll = tpgmm_e_step(X, params)
        if abs(ll - prev) < tol:
            return params, ll, it, True
        prev = ll
        params = tpgmm_m_step(X, gamma, reg, shrinkage, n_inputs)
    _, ll = tpgmm_e_step(X, params)
    return params, ll, max_iter, False


def tpgmm_n_parameters(n_components: int, n_frames: int, n_dims: int) -> int:
    """Free parameters: ``K - 1`` priors plus, per component and frame, a mean and a covariance."""
    return (n_components - 1) + n_components * n_frames * (n_dims + n_dims * (n_dims + 1) // 2)


def tpgmm_bic(X: np.ndarray, params: TPGMMParams) -> float:
    """Bayesian information criterion ``-2 log L + n_params log N`` (Schwarz 1978; used for K by Calinon et al. 2014, Sec. III)."""
    _, ll = tpgmm_e_step(X, params)
    n = X.shape[0]
    return float(-2.0 * ll * n + tpgmm_n_parameters(params.n_components, params.n_frames, params.n_dims) * np.log(n))


def relative_regularisation(X: np.ndarray, reg_covar: float) -> np.ndarray:
    """Per-frame, per-dimension diagonal loading: ``reg_covar`` times the data variance (floor 1e-12).

    Parameters
    ----------
    X : ndarray, shape (N, P, D)
    reg_covar : float

    Returns
    -------
    reg : ndarray, shape (P, D)
        Added to the diagonal of every covariance at each M-step.
    """
    var = X.var(axis=0)  # (P, D)
    return np.maximum(reg_covar * var, 1e-12)
