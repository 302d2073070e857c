"""Task-parameterized GMM learned by EM over frames (seed 002 §II-A, eq. 1).

Parameters ``{pi_i, {mu_i^(j), Sigma_i^(j)}_j}_i`` are fitted to the tensor
dataset ``X (N, P, D)``: the E-step weighs each component by the *product* of
its per-frame likelihoods,

    gamma_{n,i} ∝ pi_i prod_j N(X_n^(j) | mu_i^(j), Sigma_i^(j)),

and the M-step re-estimates each frame's centers and covariances from the
shared responsibilities (eq. 1).  Everything is vectorised over samples and
frames; the per-frame log-densities come from :mod:`lfdkit.stats.gaussian`.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lfdkit.core.demonstration import DemoSet
from lfdkit.core.serialization import register_model
from lfdkit.core.validation import check_array, check_is_fitted, check_positive, check_rng
from lfdkit.stats.kmeans import kmeans
from lfdkit.stats.gaussian import component_logpdf, logsumexp_rows
from lfdkit.tpgmm.frames import FrameSet, frames_of_demos, tensor_dataset

__all__ = [
    "TPGMMParams",
    "tpgmm_log_joint",
    "tpgmm_e_step",
    "shrink_covariances",
    "distance_covariance_floor",
    "tpgmm_m_step",
    "tpgmm_initialize",
    "tpgmm_em",
    "tpgmm_n_parameters",
    "tpgmm_bic",
    "TPGMM",
]


@dataclass(frozen=True, eq=False)
class TPGMMParams:
    """Parameters of a task-parameterized GMM.

    Attributes
    ----------
    priors : ndarray, shape (K,)
        Mixing coefficients ``pi_i``.
    means : ndarray, shape (P, K, D)
        ``means[j, i] = mu_i^(j)``, the center of component i seen from frame j.
    covs : ndarray, shape (P, K, D, D)
        ``covs[j, i] = Sigma_i^(j)``.
    """

    priors: np.ndarray
    means: np.ndarray
    covs: np.ndarray

    def __post_init__(self) -> None:
        priors = check_array(self.priors, "priors", ndim=1)
        k = priors.shape[0]
        means = check_array(self.means, "means", shape=(None, k, None))
        p, _, d = means.shape
        covs = check_array(self.covs, "covs", shape=(p, k, d, d))
        if np.any(priors < 0) or not np.isclose(priors.sum(), 1.0, atol=1e-8):
            raise ValueError(f"priors must be non-negative and sum to 1, got sum {priors.sum():.6g}")
        object.__setattr__(self, "priors", priors)
        object.__setattr__(self, "means", means)
        object.__setattr__(self, "covs", covs)

    @property
    def n_components(self) -> int:
        """K."""
        return self.priors.shape[0]

    @property
    def n_frames(self) -> int:
        """P."""
        return self.means.shape[0]

    @property
    def n_dims(self) -> int:
        """D."""
        return self.means.shape[2]

    def frame_gmm(self, j: int):
        """The local GMM of frame ``j`` as :class:`lfdkit.stats.gmm.GMMParams`."""
        from lfdkit.stats.gmm import GMMParams

        return GMMParams(self.priors.copy(), self.means[j].copy(), self.covs[j].copy())


# ----------------------------------------------------------------------------- EM kernels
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
    the training situations never moved (cone 1 in the peg task, seed 002
    §III) looks precise far from its origin in the directions the training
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
        each dimension scaled to unit variance (seed 002 §II-A);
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
    """Bayesian information criterion ``-2 log L + n_params log N`` (seed 002 §II-A, [10])."""
    _, ll = tpgmm_e_step(X, params)
    n = X.shape[0]
    return float(-2.0 * ll * n + tpgmm_n_parameters(params.n_components, params.n_frames, params.n_dims) * np.log(n))


def _regularisation(X: np.ndarray, reg_covar: float) -> np.ndarray:
    """Per-frame, per-dimension diagonal loading: ``reg_covar`` times the data variance (floor 1e-12)."""
    var = X.var(axis=0)  # (P, D)
    return np.maximum(reg_covar * var, 1e-12)


# ----------------------------------------------------------------------------- estimator
@register_model("TPGMM")
class TPGMM:
    """Task-parameterized Gaussian mixture model (seed 002 §II).

    Parameters
    ----------
    n_components : int or "bic"
        K, or ``"bic"`` to pick K among ``candidates`` by the Bayesian
        information criterion (the seed picks K = 3 this way).
    candidates : sequence of int
        K values tried when ``n_components="bic"``.
    reg_covar : float
        Covariance regularisation, relative: ``reg_covar * var`` of each
        dimension of each frame is added to the diagonal at every M-step.
    shrinkage : float in [0, 1)
        Shrinkage of every covariance towards a diagonal at each M-step
        (see :func:`tpgmm_m_step`); 0 gives the plain M-step of eq. (1).
    shrink : {"joint", "conditional"}
        What is shrunk: the whole joint covariance (default, the behaviour the
        peg-transport benchmarks were measured with), or only the covariance of
        the outputs given the input (time), keeping the time-output
        correlations.  ``"conditional"`` is what ``lfdkit fit tpgmm`` uses: joint
        shrinkage blurs every component by the part of the motion that time
        explains, so a frame in which the demonstrations agree (the end frame
        of LASA start-end tasks) no longer dominates the product of eq. (2)
        (see :func:`shrink_covariances`; LASA Angle, K = 4, start frame turned
        by 30 degrees: the reference ends 18.6 mm from the end frame with joint
        shrinkage, 5.2 mm with conditional, 1.4 mm with the rest phase of
        :func:`lfdkit.tpgmm.lasa_frame_task` too).
    distance_floor : float
        Angular uncertainty (rad) of the frames: after EM, each component's
        covariance in frame j gets ``distance_floor^2 ||mu_i^(j)[floor_dims]||^2``
        on the diagonal of ``floor_dims``, so a frame cannot be precise far
        from its own origin (:func:`distance_covariance_floor`; 0: none, the
        plain eq. 1).  Applied after EM, not at every M-step: EM learns the
        statistics the demonstrations support, the floor only limits how much
        the product of eq. (2) trusts them far from each frame (inside EM it
        also changes the clustering; on the synthetic peg task a floor at
        every M-step above 0.12 rad broke the start and end of the motion).
        ``log_likelihood_`` and ``bic_`` are those of the EM fit, before the floor.
    floor_dims : sequence of int, optional
        Datapoint dimensions the floor acts on (the frames' position
        dimensions, e.g. ``(1, 2, 3)`` for ``[t, x, y, z, ...]``; default: all
        output dimensions).
    floor_power : float
        The floor's standard deviation grows as ``distance_floor * r^floor_power``
        (1: a fixed angular uncertainty; 2: one growing with the distance,
        ``distance_floor`` in rad per unit length).
    max_iter, tol : int, float
        EM stopping rule on the mean log-likelihood.
    n_init : int
        EM restarts (different k-means seeds); the best likelihood wins.
    init : {"kbins", "kmeans"}
        Initialisation: K equal time bins (default; with time as the input it
        places one component per phase of the motion), or k-means++ on all
        frames' standardised coordinates (seed 002 §II-A), which on trajectory
        data tends to group components by position rather than by phase.
    time_input : bool
        Datapoints are ``[t, x]`` with time as the GMR input (default); else the
        first coordinate of the data itself is the input.
    rng : None, int or Generator

    Attributes
    ----------
    params_ : TPGMMParams
    n_components_, n_frames_, n_dims_ : int
    log_likelihood_ : float
        Mean log-likelihood of the training tensor.
    bic_ : float
    bics_ : dict of int to float (only with ``n_components="bic"``)
    n_iter_ : int
    converged_ : bool
    t_ref_ : ndarray, shape (N,)
        Mean time stamps of the training demonstrations (the default reproduction time grid).
    train_frames_A_, train_frames_b_ : ndarray, shapes (M, T, P, D, D), (M, T, P, D)
        The frames of the training situations (T = 1 for fixed frames).
    """

    def __init__(
        self,
        n_components: int | str = 3,
        *,
        candidates: Sequence[int] = (1, 2, 3, 4, 5, 6),
        reg_covar: float = 1e-4,
        shrinkage: float = 0.2,
        shrink: str = "joint",
        distance_floor: float = 0.0,
        floor_dims: Sequence[int] | None = None,
        floor_power: float = 1.0,
        max_iter: int = 200,
        tol: float = 1e-6,
        n_init: int = 1,
        init: str = "kbins",
        time_input: bool = True,
        rng: Any = None,
    ) -> None:
        self.n_components = n_components
        self.candidates = candidates
        self.reg_covar = reg_covar
        self.shrinkage = shrinkage
        self.shrink = shrink
        self.distance_floor = distance_floor
        self.floor_dims = floor_dims
        self.floor_power = floor_power
        self.max_iter = max_iter
        self.tol = tol
        self.n_init = n_init
        self.init = init
        self.time_input = time_input
        self.rng = rng
        self.params_: TPGMMParams | None = None

    # --- learning ------------------------------------------------------------------
    def _check_hyper(self) -> None:
        if self.n_components != "bic" and (int(self.n_components) != self.n_components or self.n_components < 1):
            raise ValueError(f"n_components must be an integer >= 1 or 'bic', got {self.n_components!r}")
        if self.n_components == "bic":
            cands = [int(c) for c in self.candidates]
            if not cands or min(cands) < 1:
                raise ValueError(f"candidates must be integers >= 1, got {list(self.candidates)}")
        check_positive(self.reg_covar, "reg_covar", strict=False)
        if not 0.0 <= float(self.shrinkage) < 1.0:
            raise ValueError(f"shrinkage must be in [0, 1), got {self.shrinkage!r}")
        if self.shrink not in ("conditional", "joint"):
            raise ValueError(f"shrink must be 'conditional' or 'joint', got {self.shrink!r}")
        check_positive(self.distance_floor, "distance_floor", strict=False)
        check_positive(self.floor_power, "floor_power")
        check_positive(self.tol, "tol", strict=False)
        if int(self.max_iter) < 1 or int(self.n_init) < 1:
            raise ValueError(f"max_iter and n_init must be >= 1, got {self.max_iter}, {self.n_init}")
        if self.init not in ("kmeans", "kbins"):
            raise ValueError(f"init must be 'kmeans' or 'kbins', got {self.init!r}")

    def fit(self, demos: DemoSet, frames: Sequence[FrameSet] | None = None) -> TPGMM:
        """Fit to demonstrations observed from their task frames.

        Parameters
        ----------
        demos : DemoSet
            M aligned demonstrations of equal length N (datapoints ``[t, x]``).
        frames : sequence of FrameSet, optional
            One per demonstration, acting on ``[t, x]`` (default: the
            ``TaskFrame`` objects attached to each demonstration, lifted with an
            untransformed time coordinate).

        Returns
        -------
        self
        """
        self._check_hyper()
        if frames is None:
            frames = frames_of_demos(demos, self.time_input)
        X = tensor_dataset(demos, frames, time_input=self.time_input)
        self._fit_tensor(X)
        n = demos[0].n_samples
        self.t_ref_ = np.mean([d.t - d.t[0] for d in demos], axis=0) if self.time_input else np.arange(n, dtype=float)
        steps = {f.n_steps for f in frames}
        t = max(steps)
        self.train_frames_A_ = np.stack([f.expand(t).A for f in frames])
        self.train_frames_b_ = np.stack([f.expand(t).b for f in frames])
        self.frame_names_ = tuple(frames[0].names)
        self.dt_ = float(demos.dt)
        return self

    def fit_tensor(self, X: Any) -> TPGMM:
        """Fit to a tensor dataset ``X (N, P, D)`` directly (no frames needed, seed 002 §II-A)."""
        self._check_hyper()
        X = check_array(X, "X", ndim=3)
        self._fit_tensor(X)
        self.t_ref_ = np.unique(X[:, 0, 0]) if self.time_input else None
        self.train_frames_A_ = None
        self.train_frames_b_ = None
        self.frame_names_ = ()
        self.dt_ = None
        return self

    def _fit_tensor(self, X: np.ndarray) -> None:
        n, p, d = X.shape
        ks = [int(c) for c in self.candidates] if self.n_components == "bic" else [int(self.n_components)]
        too_many = [k for k in ks if k > n]
        if too_many:
            raise ValueError(f"n_components must not exceed the number of samples ({n}), got {too_many}")
        rng = check_rng(self.rng)
        reg = _regularisation(X, float(self.reg_covar))
        n_in = len(self.in_idx_) if self.shrink == "conditional" else 0
        if self.floor_dims is None:
            fdims = list(range(len(self.in_idx_) if self.time_input else 0, d))
        else:
            fdims = [int(v) for v in self.floor_dims]
            if not fdims or min(fdims) < 0 or max(fdims) >= d:
                raise ValueError(f"floor_dims must be indices in 0..{d - 1}, got {list(self.floor_dims)}")
        best_by_k = {}
        for k in ks:
            best = None
            for _ in range(int(self.n_init)):
                init = tpgmm_initialize(X, k, rng, reg, self.init, float(self.shrinkage), n_in)
                fit = tpgmm_em(X, init, reg, int(self.max_iter), float(self.tol), float(self.shrinkage), n_in)
                if best is None or fit[1] > best[1]:
                    best = fit
            best_by_k[k] = best
        bics = {k: tpgmm_bic(X, fit[0]) for k, fit in best_by_k.items()}
        k_best = min(bics, key=bics.get)
        params, ll, n_iter, converged = best_by_k[k_best]
        if not converged:
            warnings.warn(
                f"TP-GMM EM did not converge in {self.max_iter} iterations (K = {k_best}); "
                "raise max_iter or tol", RuntimeWarning, stacklevel=3,
            )
        if self.distance_floor:
            params = TPGMMParams(
                params.priors, params.means,
                distance_covariance_floor(params.means, params.covs, float(self.distance_floor), fdims, float(self.floor_power)),
            )
        self.params_ = params
        self.n_components_, self.n_frames_, self.n_dims_ = k_best, p, d
        self.log_likelihood_ = ll
        self.bic_ = bics[k_best]
        self.bics_ = bics if self.n_components == "bic" else None
        self.n_iter_ = n_iter
        self.converged_ = converged
        self.reg_ = reg

    # --- reproduction ----------------------------------------------------------------
    @property
    def in_idx_(self) -> list[int]:
        """Input (time) dimension of the datapoints for GMR."""
        return [0]

    @property
    def out_idx_(self) -> list[int]:
        """Output dimensions of the datapoints for GMR."""
        check_is_fitted(self, "params_")
        return list(range(1, self.n_dims_))

    def check_frames(self, frames: FrameSet | Sequence) -> FrameSet:
        """Accept a FrameSet or a sequence of TaskFrame objects and check it fits the model."""
        check_is_fitted(self, "params_")
        if not isinstance(frames, FrameSet):
            frames = FrameSet.from_task_frames(frames, n_dims=self.n_dims_, time_input=self.time_input)
        if frames.n_frames != self.n_frames_:
            raise ValueError(f"the model was learned with {self.n_frames_} frames, got {frames.n_frames}")
        if frames.n_dims != self.n_dims_:
            raise ValueError(f"frames must act on {self.n_dims_}-D datapoints, got {frames.n_dims}-D")
        return frames

    def training_frames(self, i: int) -> FrameSet:
        """The frames of training situation ``i``."""
        check_is_fitted(self, "params_")
        if self.train_frames_A_ is None:
            raise ValueError("this model was fitted on a bare tensor and records no training frames")
        m = self.train_frames_A_.shape[0]
        if not 0 <= i < m:
            raise ValueError(f"training situation index must be in 0..{m - 1}, got {i}")
        return FrameSet(self.train_frames_A_[i], self.train_frames_b_[i], self.frame_names_)

    def temporary_gmm(self, frames: FrameSet | Sequence) -> tuple[np.ndarray, np.ndarray]:
        """The temporary GMM of eq. (2) for given frames: ``(means (T, K, D), covs (T, K, D, D))``."""
        from lfdkit.tpgmm.reproduction import product_of_transformed_gaussians

        frames = self.check_frames(frames)
        return product_of_transformed_gaussians(self.params_, frames.A, frames.b)

    def reproduce(self, frames: FrameSet | Sequence, t: Any = None, cov_rule: str = "seed"):
        """Flow tube ``N(x_hat_n, Sigma_hat_n)`` for new frames (eq. 2 then GMR with time input, eq. 3).

        Parameters
        ----------
        frames : FrameSet or sequence of TaskFrame
            Fixed, or moving with one step per entry of ``t``.
        t : array_like, shape (T,), optional
            Query times (default: the training time grid ``t_ref_``).
        cov_rule : {"seed", "mixture"}
            See :func:`lfdkit.tpgmm.reproduction.gmr_per_step`.

        Returns
        -------
        Reproduction
        """
        from lfdkit.tpgmm.reproduction import reproduce

        frames = self.check_frames(frames)
        if t is None:
            if self.t_ref_ is None:
                raise ValueError("pass the query times t")
            t = self.t_ref_
        t = check_array(t, "t", ndim=1)
        return reproduce(self.params_, frames, t, self.in_idx_, self.out_idx_, cov_rule)

    # --- serialization -----------------------------------------------------------------
    def to_dict(self) -> tuple[dict, dict[str, np.ndarray]]:
        check_is_fitted(self, "params_")
        params = {
            "n_components": self.n_components,
            "candidates": [int(c) for c in self.candidates],
            "reg_covar": float(self.reg_covar),
            "shrinkage": float(self.shrinkage),
            "shrink": self.shrink,
            "distance_floor": float(self.distance_floor),
            "floor_dims": None if self.floor_dims is None else [int(v) for v in self.floor_dims],
            "floor_power": float(self.floor_power),
            "max_iter": int(self.max_iter),
            "tol": float(self.tol),
            "n_init": int(self.n_init),
            "init": self.init,
            "time_input": bool(self.time_input),
            "log_likelihood": float(self.log_likelihood_),
            "bic": float(self.bic_),
            "n_iter": int(self.n_iter_),
            "converged": bool(self.converged_),
            "frame_names": list(self.frame_names_),
            "dt": self.dt_,
            "training_data": getattr(self, "training_data_", None),
            "frames_spec": getattr(self, "frames_spec_", None),
        }
        arrays = {"priors": self.params_.priors, "means": self.params_.means, "covs": self.params_.covs, "reg": self.reg_}
        if self.t_ref_ is not None:
            arrays["t_ref"] = self.t_ref_
        if self.train_frames_A_ is not None:
            arrays["train_frames_A"] = self.train_frames_A_
            arrays["train_frames_b"] = self.train_frames_b_
        return params, arrays

    @classmethod
    def from_dict(cls, params: dict, arrays: dict[str, np.ndarray]) -> TPGMM:
        model = cls(
            params["n_components"], candidates=params["candidates"], reg_covar=params["reg_covar"],
            shrinkage=params.get("shrinkage", 0.0), shrink=params.get("shrink", "joint"),
            distance_floor=params.get("distance_floor", 0.0), floor_dims=params.get("floor_dims"),
            floor_power=params.get("floor_power", 1.0), max_iter=params["max_iter"], tol=params["tol"], n_init=params["n_init"], init=params["init"],
            time_input=params["time_input"],
        )
        model.params_ = TPGMMParams(arrays["priors"], arrays["means"], arrays["covs"])
        p, k, d = model.params_.means.shape
        model.n_components_, model.n_frames_, model.n_dims_ = k, p, d
        model.log_likelihood_ = params["log_likelihood"]
        model.bic_ = params["bic"]
        model.bics_ = None
        model.n_iter_ = params["n_iter"]
        model.converged_ = params["converged"]
        model.reg_ = arrays["reg"]
        model.t_ref_ = arrays.get("t_ref")
        model.train_frames_A_ = arrays.get("train_frames_A")
        model.train_frames_b_ = arrays.get("train_frames_b")
        model.frame_names_ = tuple(params.get("frame_names") or ())
        model.dt_ = params.get("dt")
        if params.get("training_data") is not None:
            model.training_data_ = params["training_data"]
        if params.get("frames_spec") is not None:
            model.frames_spec_ = params["frames_spec"]
        return model
