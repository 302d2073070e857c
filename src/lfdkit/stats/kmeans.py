"""k-means++ (Arthur & Vassilvitskii 2007) and Lloyd iterations (Lloyd 1982): the initialisation of EM.

:class:`lfdkit.stats.gmm.GMM` calls :func:`kmeans` on clean arrays; Lloyd's
iteration alternates ``labels_n = argmin_k ||x_n - c_k||^2`` and
``c_k = mean of the x_n labelled k``.  All randomness comes from the ``rng`` argument.
"""

from __future__ import annotations

import numpy as np

__all__ = ["kmeans_plusplus", "lloyd", "kmeans"]


def _sq_dists(X: np.ndarray, sq_norms: np.ndarray, centers: np.ndarray) -> np.ndarray:
    """Squared Euclidean distances, (n, C), through one matrix product."""
    d2 = sq_norms[:, None] - 2.0 * (X @ centers.T) + np.einsum("cd,cd->c", centers, centers)[None, :]
    np.maximum(d2, 0.0, out=d2)
    return d2


def kmeans_plusplus(
    X: np.ndarray, n_clusters: int, rng: np.random.Generator, n_trials: int | None = None
) -> np.ndarray:
    """Greedy k-means++ seeding (Arthur & Vassilvitskii 2007).

    The first center is a uniformly drawn sample; every next one is drawn with
    probability proportional to the squared distance to the closest center
    chosen so far.  ``n_trials`` candidates are drawn per step and the one that
    lowers the total potential most is kept (``2 + log K`` by default).

    Parameters
    ----------
    X : ndarray, shape (n, D)
    n_clusters : int, 1 <= K <= n
    rng : numpy Generator
    n_trials : int, optional

    Returns
    -------
    centers : ndarray, shape (K, D)
    """
    n = X.shape[0]
    if n_trials is None:
        n_trials = 2 + int(np.log(n_clusters))
    sq_norms = np.einsum("nd,nd->n", X, X)
    idx = np.empty(n_clusters, dtype=np.intp)
    idx[0] = rng.integers(n)
    closest = _sq_dists(X, sq_norms, X[idx[:1]])[:, 0]
    for c in range(1, n_clusters):
        total = closest.sum()
        if total <= 0.0:  # all points coincide with chosen centers: pick any unused sample
            unused = np.setdiff1d(np.arange(n), idx[:c])
            idx[c] = rng.choice(unused) if unused.size else rng.integers(n)
            continue
        cum = np.cumsum(closest)
        cand = np.searchsorted(cum, rng.random(n_trials) * cum[-1])
        np.minimum(cand, n - 1, out=cand)
        d_cand = np.minimum(closest[None, :], _sq_dists(X, sq_norms, X[cand]).T)  # (trials, n)
        best = int(np.argmin(d_cand.sum(axis=1)))
        idx[c] = cand[best]
        closest = d_cand[best]
    return X[idx].copy()


def lloyd(X: np.ndarray, centers: np.ndarray, n_iter: int) -> tuple[np.ndarray, np.ndarray]:
    """Run up to ``n_iter`` Lloyd iterations (assign, re-center) from ``centers``.

    An empty cluster is moved to the sample farthest from its current center.
    Stops early when the assignment no longer changes.

    Returns
    -------
    centers : ndarray, shape (K, D)
    labels : ndarray of int, shape (n,)
    """
    n, d = X.shape
    k = centers.shape[0]
    sq_norms = np.einsum("nd,nd->n", X, X)
    centers = centers.copy()
    labels = np.full(n, -1, dtype=np.intp)
    for _ in range(max(int(n_iter), 1)):
        d2 = _sq_dists(X, sq_norms, centers)
        new = np.argmin(d2, axis=1)
        if np.array_equal(new, labels):
            break
        labels = new
        counts = np.bincount(labels, minlength=k)
        sums = np.zeros((k, d))
        _segment_sum(sums, labels, X)
        empty = counts == 0
        centers[~empty] = sums[~empty] / counts[~empty, None]
        if empty.any():
            far = np.argsort(d2[np.arange(n), labels])[::-1]
            centers[empty] = X[far[: int(empty.sum())]]
    d2 = _sq_dists(X, sq_norms, centers)
    return centers, np.argmin(d2, axis=1)


def _segment_sum(out: np.ndarray, labels: np.ndarray, X: np.ndarray) -> None:
    """``out[k] = sum of X[labels == k]`` via one sparse-free matrix product."""
    k = out.shape[0]
    onehot = np.zeros((X.shape[0], k))
    onehot[np.arange(X.shape[0]), labels] = 1.0
    out[:] = onehot.T @ X


def kmeans(X: np.ndarray, n_clusters: int, rng: np.random.Generator, n_iter: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """k-means++ seeding followed by ``n_iter`` Lloyd iterations.

    Returns
    -------
    centers : ndarray, shape (K, D)
    labels : ndarray of int, shape (n,)
    """
    return lloyd(X, kmeans_plusplus(X, n_clusters, rng), n_iter)
