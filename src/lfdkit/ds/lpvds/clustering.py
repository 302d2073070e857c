"""Mixing functions of LPV-DS: directionality-aware clustering of demonstrations.

LPV-DS uses a GMM over *positions* only for its mixing weights
``gamma_k(x) = pi_k N(x | mu_k, S_k) / sum_j pi_j N(x | mu_j, S_j)``, but the
clusters that define the Gaussians should respect the *direction* of motion:
two stretches of a demonstration that pass close to each other in opposite
directions need different local matrices ``A_k``.  The physically-consistent
GMM of Figueroa & Billard (2018) gets this from a distance-dependent CRP
whose similarity mixes position and velocity direction.  We use a simpler,
deterministic-given-a-seed equivalent:

* ``"directional"``: k-means++ (restarts, best inertia) on the features
  ``[x / s, beta * xdot / |xdot|]`` (``s`` the positions' RMS spread), so a
  cluster is compact in position *and* in heading;
* ``"phase"``: the same with a third block ``alpha * phi``, ``phi`` in [0, 1]
  the normalised arc length along each demonstration: clusters are also
  contiguous along the motion, which splits a demonstration into K ordered
  pieces (what a linear local model fits best) and keeps clusters of
  different demonstrations at the same phase together;
* ``"em"``: a plain EM GMM on positions (the EM-GMM baseline of the paper).

Each cluster then becomes a position Gaussian (mean, regularised covariance,
prior = share of the samples), :func:`gmm_from_labels`.
"""

from __future__ import annotations

import numpy as np

from lfdkit.stats.gaussian import component_logpdf, logsumexp_rows
from lfdkit.stats.gmm import GMMParams

__all__ = [
    "CLUSTERINGS",
    "mixing_weights",
    "arc_length_phase",
    "directional_features",
    "cluster_demonstrations",
    "gmm_from_labels",
]

CLUSTERINGS = ("phase", "directional", "em")


def mixing_weights(params: GMMParams, X: np.ndarray) -> np.ndarray:
    """Posterior responsibilities ``gamma_k(x)`` (rows sum to 1), shape (n, K).

    Parameters
    ----------
    params : GMMParams
        Position mixture (D-dimensional).
    X : ndarray, shape (n, D)
    """
    a = component_logpdf(X, params.means, params.covs) + np.log(params.priors)
    return np.exp(a - logsumexp_rows(a)[:, None])


def arc_length_phase(x: np.ndarray) -> np.ndarray:
    """Normalised arc length ``phi`` in [0, 1] along one trajectory ``x`` (N, D), shape (N,)."""
    seg = np.linalg.norm(np.diff(x, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    return s / s[-1] if s[-1] > 0 else np.linspace(0.0, 1.0, len(x))


def directional_features(
    X: np.ndarray, V: np.ndarray, phase: np.ndarray | None, beta: float, alpha: float
) -> np.ndarray:
    """Clustering features ``[x / s, beta xdot/|xdot|, alpha phi]``, shape (n, D + D (+1))."""
    s = np.sqrt(np.mean(np.sum((X - X.mean(axis=0)) ** 2, axis=1))) or 1.0
    nv = np.linalg.norm(V, axis=1, keepdims=True)
    U = np.where(nv > 0, V / np.maximum(nv, 1e-300), 0.0)
    blocks = [X / s, beta * U]
    if phase is not None:
        blocks.append(alpha * phase[:, None])
    return np.hstack(blocks)


def cluster_demonstrations(
    xs: list[np.ndarray],
    vs: list[np.ndarray],
    n_components: int,
    rng: np.random.Generator,
    method: str = "phase",
    beta: float = 1.0,
    alpha: float = 2.0,
    n_init: int = 5,
    n_iter: int = 50,
) -> np.ndarray:
    """Hard cluster labels of the stacked samples of several demonstrations.

    Parameters
    ----------
    xs, vs : list of ndarray, each shape (N_j, D)
        Positions and velocities of each demonstration.
    n_components : int
    rng : Generator
    method : {"phase", "directional", "em"}
    beta, alpha : float
        Weights of the heading and phase features.
    n_init, n_iter : int
        k-means restarts and Lloyd iterations.

    Returns
    -------
    labels : ndarray of int, shape (sum N_j,), values in 0..K-1 (every label used).
    """
    from lfdkit.stats.kmeans import kmeans

    X, V = np.vstack(xs), np.vstack(vs)
    if method == "em":
        from lfdkit.stats.gmm import GMM

        gmm = GMM(n_components=n_components, reg_covar=1e-6, n_init=n_init, rng=rng).fit(X)
        labels = gmm.predict(X)
    else:
        phase = np.concatenate([arc_length_phase(x) for x in xs]) if method == "phase" else None
        F = directional_features(X, V, phase, beta, alpha)
        best, labels = np.inf, None
        for _ in range(int(n_init)):
            centers, lab = kmeans(F, n_components, rng, n_iter=n_iter)
            inertia = float(np.sum((F - centers[lab]) ** 2))
            if inertia < best:
                best, labels = inertia, lab
    # drop empty labels, renumber
    _, labels = np.unique(labels, return_inverse=True)
    return labels


def gmm_from_labels(X: np.ndarray, labels: np.ndarray, reg_covar: float = 1e-3) -> GMMParams:
    """Position Gaussians of hard clusters: priors = shares, means, covariances + ``reg_covar s^2 I``.

    ``s`` is the RMS spread of all positions, so ``reg_covar`` is unit-free; clusters
    of fewer than D + 1 samples get an isotropic covariance of that size times 10.

    Returns
    -------
    GMMParams with K = number of distinct labels.
    """
    n, d = X.shape
    k = int(labels.max()) + 1
    s2 = float(np.mean(np.sum((X - X.mean(axis=0)) ** 2, axis=1))) / d
    priors, means, covs = np.zeros(k), np.zeros((k, d)), np.zeros((k, d, d))
    for j in range(k):
        Xj = X[labels == j]
        priors[j] = len(Xj) / n
        means[j] = Xj.mean(axis=0)
        if len(Xj) > d:
            C = np.cov(Xj.T, bias=True).reshape(d, d)
            covs[j] = C + reg_covar * s2 * np.eye(d)
        else:
            covs[j] = 10 * reg_covar * s2 * np.eye(d)
    return GMMParams(priors, means, covs)
