"""NARX sensory-motor predictor: a time-delay RBF network (Chalodhorn et al. 2007, 2010).

    s_{t+1} = F(s_t, s_{t-1}, a_t, a_{t-1})

with ``s`` the 3-axis gyroscope reading and ``a = (phi, r, h_1, ...)`` the
subspace action.  The phase enters through ``(cos phi, sin phi)`` and the phase
step ``phi_t - phi_{t-1}``; all inputs are standardised.  The network is

    F(z) = s_t + sum_k w_k exp(-|z - c_k|^2 / (2 sigma^2)) + V z + b

(K Gaussian kernels with k-means centres ``c_k`` and a shared width ``sigma``
set from the centre spacing; ``w``, ``V``, ``b`` by ridge least squares).  The
network predicts the *change* of the gyro, so a zero network is the constant
(persistence) baseline ``s_{t+1} = s_t``.

A query far from the training inputs (nearest-centre distance above
``extrapolation_factor`` times the training median) raises an
:class:`ExtrapolationWarning`.
"""

from __future__ import annotations

import warnings
from typing import Any, Sequence

import numpy as np
import scipy.linalg

from lfdkit.core.estimator import Estimator
from lfdkit.core.validation import check_array, check_is_fitted, check_rng

__all__ = ["ExtrapolationWarning", "narx_features", "episode_regressors", "NARXPredictor", "persistence_rmse"]


class ExtrapolationWarning(UserWarning):
    """The predictor was queried far outside its training data."""


def narx_features(s_t: np.ndarray, s_prev: np.ndarray, a_t: np.ndarray, a_prev: np.ndarray) -> np.ndarray:
    """Raw NARX input ``z`` for rows of (s_t, s_{t-1}, a_t, a_{t-1}).

    Parameters
    ----------
    s_t, s_prev : ndarray, shape (n, 3)
    a_t, a_prev : ndarray, shape (n, d)   (phi, r, h_1, ...)

    Returns
    -------
    z : ndarray, shape (n, 6 + 2 (d + 1) + 1)
        ``[s_t, s_prev, cos phi_t, sin phi_t, r_t, h_t.., cos phi_prev, sin phi_prev, r_prev, h_prev.., dphi]``.
    """

    def enc(a: np.ndarray) -> np.ndarray:
        return np.column_stack([np.cos(a[:, 0]), np.sin(a[:, 0]), a[:, 1:]])

    dphi = (a_t[:, 0] - a_prev[:, 0])[:, None]
    return np.hstack([s_t, s_prev, enc(a_t), enc(a_prev), dphi])


def episode_regressors(gyro: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Training pairs from one episode.

    ``gyro[t]`` is the reading *after* executing ``actions[t]`` (so
    ``s_{t+1} = gyro[t]`` follows ``a_t = actions[t]`` given ``s_t = gyro[t-1]``).

    Parameters
    ----------
    gyro : ndarray, shape (T, 3)
    actions : ndarray, shape (T, d)

    Returns
    -------
    z : ndarray, shape (T - 2, n_features)
    s_t : ndarray, shape (T - 2, 3)
    s_next : ndarray, shape (T - 2, 3)
    """
    s_t, s_prev, s_next = gyro[1:-1], gyro[:-2], gyro[2:]
    a_t, a_prev = actions[2:], actions[1:-1]
    return narx_features(s_t, s_prev, a_t, a_prev), s_t, s_next


def persistence_rmse(episodes: Sequence[tuple[np.ndarray, np.ndarray]]) -> float:
    """RMS error of the constant-gyro baseline ``s_{t+1} = s_t`` over episodes of (gyro, actions)."""
    errs = [g[2:] - g[1:-1] for g, _ in episodes if len(g) > 2]
    if not errs:
        raise ValueError("persistence_rmse needs at least one episode with 3 or more steps")
    return float(np.sqrt(np.mean(np.concatenate(errs) ** 2)))


class NARXPredictor(Estimator):
    """Time-delay RBF network predicting the next gyro reading.

    Fitted on recorded episodes with :meth:`fit`, or on ready NARX regressors
    with :meth:`fit_regressors`.  The weights minimise
    ``|Phi w - (s_{t+1} - s_t)|^2 + ridge * n |w|^2`` over the ``n`` training rows.

    Parameters
    ----------
    n_kernels : int, default 60
    width_factor : float, default 1.5
        Kernel width sigma = width_factor * median distance between a centre and its nearest other centre.
    ridge : float, default 1e-3
        Ridge penalty of the least-squares weights (scaled by the number of rows).
    extrapolation_factor : float, default 4.0
    rng : int or Generator, optional
        Seeds the k-means initialisation.

    Attributes
    ----------
    centers_ : ndarray, shape (K, n_features)   (standardised space)
    sigma_ : float
    weights_ : ndarray, shape (K + n_features + 1, 3)
    z_mean_, z_scale_ : ndarray, shape (n_features,)
    train_rmse_ : float
    """

    def __init__(self, *, n_kernels: int = 60, width_factor: float = 1.5, ridge: float = 1e-3, extrapolation_factor: float = 4.0, rng: Any = None):
        self.n_kernels = n_kernels
        self.width_factor = width_factor
        self.ridge = ridge
        self.extrapolation_factor = extrapolation_factor
        self.rng = rng

    # -- fitting -----------------------------------------------------------------------------
    def fit(self, episodes: Sequence[tuple[np.ndarray, np.ndarray]]) -> "NARXPredictor":
        """Fit on recorded episodes, each a pair (gyro (T, 3), actions (T, d)); returns ``self``."""
        parts = []
        for i, (g, a) in enumerate(episodes):
            g = check_array(g, f"episode {i} gyro", shape=(None, 3))
            a = check_array(a, f"episode {i} actions", ndim=2)
            if a.shape[0] != g.shape[0]:
                raise ValueError(f"episode {i}: gyro and actions must have the same length, got {g.shape[0]} and {a.shape[0]}")
            if g.shape[0] > 2:
                parts.append(episode_regressors(g, a))
        if not parts:
            raise ValueError("fit needs at least one episode with 3 or more steps")
        z, s_t, s_next = (np.concatenate(p) for p in zip(*parts))
        return self.fit_regressors(z, s_t, s_next)

    def fit_regressors(self, z: Any, s_t: Any, s_next: Any) -> "NARXPredictor":
        """Fit on NARX inputs ``z`` (n, F), current gyro ``s_t`` (n, 3) and targets ``s_next`` (n, 3); returns ``self``."""
        z = check_array(z, "z", ndim=2, min_rows=2)
        s_t = check_array(s_t, "s_t", shape=(z.shape[0], 3))
        s_next = check_array(s_next, "s_next", shape=(z.shape[0], 3))
        rng = check_rng(self.rng)
        self.z_mean_ = z.mean(axis=0)
        self.z_scale_ = np.maximum(z.std(axis=0), 1e-6)
        Zs = (z - self.z_mean_) / self.z_scale_
        K = int(min(self.n_kernels, max(1, z.shape[0] // 3)))
        from lfdkit.stats.kmeans import kmeans

        self.centers_, _ = kmeans(Zs, K, rng, n_iter=15)
        if K > 1:
            d = np.sqrt(np.maximum(_sq(self.centers_, self.centers_), 0.0))
            np.fill_diagonal(d, np.inf)
            spacing = float(np.median(d.min(axis=1)))
        else:
            spacing = float(np.sqrt(Zs.shape[1]))
        self.sigma_ = self.width_factor * max(spacing, 1e-3)
        Phi = self._design(Zs)
        G = Phi.T @ Phi + self.ridge * Phi.shape[0] * np.eye(Phi.shape[1])
        self.weights_ = scipy.linalg.cho_solve(scipy.linalg.cho_factor(G), Phi.T @ (s_next - s_t))
        nearest = np.sqrt(_sq(Zs, self.centers_).min(axis=1))
        self.train_distance_ = float(np.median(nearest))
        self.n_features_ = z.shape[1]
        self.train_rmse_ = float(np.sqrt(np.mean((self.predict(z, s_t, warn=False) - s_next) ** 2)))
        return self

    def _design(self, Zs: np.ndarray) -> np.ndarray:
        kern = np.exp(-_sq(Zs, self.centers_) / (2.0 * self.sigma_**2))
        return np.hstack([kern, Zs, np.ones((Zs.shape[0], 1))])

    # -- prediction -------------------------------------------------------------------------
    def predict(self, z: Any, s_t: Any, warn: bool = True) -> np.ndarray:
        """Predicted ``s_{t+1}`` (n, 3) for NARX inputs ``z`` (n, F) and current gyro ``s_t`` (n, 3)."""
        check_is_fitted(self, "weights_")
        z = np.asarray(z, dtype=np.float64)
        if z.ndim != 2 or z.shape[1] != self.n_features_:
            raise ValueError(f"z must have shape (n, {self.n_features_}), got shape {z.shape}")
        Zs = (z - self.z_mean_) / self.z_scale_
        if warn:
            far = np.sqrt(_sq(Zs, self.centers_).min(axis=1)) > self.extrapolation_factor * max(self.train_distance_, 1e-6)
            if far.any():
                warnings.warn(
                    f"NARX predictor queried outside its training data for {int(far.sum())} of {len(far)} inputs "
                    f"(nearest-kernel distance > {self.extrapolation_factor:g} x the training median)",
                    ExtrapolationWarning,
                    stacklevel=2,
                )
        return np.asarray(s_t, dtype=np.float64) + self._design(Zs) @ self.weights_

    def predict_step(self, s_t: np.ndarray, s_prev: np.ndarray, a_t: np.ndarray, a_prev: np.ndarray, warn: bool = True) -> np.ndarray:
        """``F(s_t, s_{t-1}, a_t, a_{t-1})`` for candidate actions ``a_t`` (n, d); states (3,) broadcast."""
        a_t = np.atleast_2d(a_t)
        n = a_t.shape[0]
        S = np.broadcast_to(s_t, (n, 3))
        z = narx_features(S, np.broadcast_to(s_prev, (n, 3)), a_t, np.broadcast_to(a_prev, (n, a_t.shape[1])))
        return self.predict(z, S, warn=warn)

    def rmse_on(self, episodes: Sequence[tuple[np.ndarray, np.ndarray]]) -> float:
        """One-step prediction RMS error (rad/s) on held-out episodes of (gyro, actions)."""
        parts = [episode_regressors(np.asarray(g, float), np.asarray(a, float)) for g, a in episodes if len(g) > 2]
        if not parts:
            raise ValueError("rmse_on needs at least one episode with 3 or more steps")
        z, s_t, s_next = (np.concatenate(p) for p in zip(*parts))
        return float(np.sqrt(np.mean((self.predict(z, s_t, warn=False) - s_next) ** 2)))


def _sq(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Squared Euclidean distances between rows, (n, m)."""
    d2 = np.einsum("ij,ij->i", A, A)[:, None] - 2.0 * A @ B.T + np.einsum("ij,ij->i", B, B)[None, :]
    return np.maximum(d2, 0.0)
