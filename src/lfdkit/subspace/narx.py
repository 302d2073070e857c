"""NARX sensory-motor predictor: a time-delay RBF network (Chalodhorn et al. 2007, 2010).

    s_{t+1} = F(s_t, s_{t-1}, a_t, a_{t-1})

with ``s`` the 3-axis gyroscope reading and ``a = (phi, r, h_1, ...)`` the
subspace action.  The network predicts the *change* of the gyro,

    F = s_t + sum_k w_k exp(-|D (u - c_k)|^2 / (2 sigma^2)) + V x + b,

so a zero network is the persistence baseline ``s_{t+1} = s_t``.

* Kernel inputs ``u = (cos phi_t, sin phi_t, s_t, s_t - s_{t-1}, phi_t - phi_{t-1})``
  (standardised; ``D`` weights the phase pair by ``phase_weight``, because the
  gyro of a gait is phase-locked: foot impacts fall at fixed phases).  ``K``
  centres ``c_k`` by k-means, one width ``sigma`` from the centre spacing.
* Linear readout ``x``: the raw NARX input (:func:`narx_features`), the phase
  harmonics ``cos m phi_t, sin m phi_t`` (m = 1..M) and their products with
  ``s_t``, ``s_t - s_{t-1}`` and ``(r_t, h_t)`` (a phase-varying linear response
  whose phase-locked part grows with the motion's amplitude), standardised.
* ``w``, ``V``, ``b`` by ridge least squares.  When ``ridge`` or
  ``n_harmonics`` lists several values, the pair with the lowest one-step error
  on a held-out part of the training data (the last episode, or the last
  ``validation_fraction`` of the rows in time order) is chosen, then the
  network is refitted on all rows.

Every scale of the standardisation is floored *relative* to the feature's own
magnitude (``1e-2 x mean |x|``, never an absolute epsilon), and the readout's
inputs are clipped to their training range widened by 10 % of it, so a feature
that was constant in training (e.g. the phase step of an unoptimised episode)
gets no weight and a query anywhere gives a bounded prediction.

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

_FLOOR = 1e-2  # scale floor relative to a feature's mean magnitude
_VARYING_U = np.array([0, 1, 8])  # kernel inputs that depend on a_t: cos phi_t, sin phi_t, dphi
_VARYING_Z = np.array([0, 1, -1])  # the same three in the candidates' part of z
_MARGIN = 0.1  # linear inputs are clipped to their training range widened by this share of it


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


def _candidates(value: Any, name: str, integer: bool = False) -> tuple:
    vals = tuple(np.atleast_1d(np.asarray(value, dtype=np.float64)).ravel())
    if not vals or not all(np.isfinite(v) and v >= 0 for v in vals):
        raise ValueError(f"{name} must be a non-negative number or a non-empty sequence of them, got {value!r}")
    if integer:
        if any(v != int(v) for v in vals):
            raise ValueError(f"{name} must hold integers, got {value!r}")
        return tuple(int(v) for v in vals)
    return vals


def _robust_scale(X: np.ndarray) -> np.ndarray:
    """Column standard deviations floored at ``_FLOOR`` x the column's mean magnitude (1 for all-zero columns)."""
    scale = np.maximum(X.std(axis=0), _FLOOR * np.abs(X).mean(axis=0))
    return np.where(scale > 0, scale, 1.0)


class NARXPredictor(Estimator):
    """Time-delay RBF network predicting the next gyro reading.

    Fitted on recorded episodes with :meth:`fit`, or on ready NARX regressors
    with :meth:`fit_regressors`.  The weights minimise
    ``|Phi w - (s_{t+1} - s_t)|^2 + ridge * n |w|^2`` over the ``n`` training
    rows (columns of ``Phi`` centred, so the offset is not penalised).

    Parameters
    ----------
    n_kernels : int, default 40
    width_factor : float, default 1.5
        Kernel width sigma = width_factor * median distance between a centre and its nearest other centre.
    ridge : float or sequence of float, default (1e-4, 1e-3, 1e-2, 1e-1)
        Ridge penalty (scaled by the number of rows); several values: chosen by held-out validation.
    n_harmonics : int or sequence of int, default (0, 4, 8)
        Phase harmonics M of the linear readout; several values: chosen by held-out validation.
    phase_weight : float, default 3.0
        Weight of the standardised (cos phi, sin phi) pair in the kernel distance.
    validation_fraction : float, default 0.2
        Share of the rows (the last ones in time order) held out to choose ``ridge`` and
        ``n_harmonics`` when :meth:`fit` gets a single episode (with several, the last episode is held out).
    extrapolation_factor : float, default 4.0
    rng : int or Generator, optional
        Seeds the k-means initialisation.

    Attributes
    ----------
    centers_ : ndarray, shape (K, 9)   (weighted, standardised kernel space)
    sigma_ : float
    weights_ : ndarray, shape (K + n_linear, 3)
    ridge_, n_harmonics_ : float, int   (the chosen values)
    validation_rmse_ : float or None
    train_rmse_ : float
    """

    def __init__(
        self,
        *,
        n_kernels: int = 40,
        width_factor: float = 1.5,
        ridge: Any = (1e-4, 1e-3, 1e-2, 1e-1),
        n_harmonics: Any = (0, 4, 8),
        phase_weight: float = 3.0,
        validation_fraction: float = 0.2,
        extrapolation_factor: float = 4.0,
        rng: Any = None,
    ):
        self.n_kernels = n_kernels
        self.width_factor = width_factor
        self.ridge = ridge
        self.n_harmonics = n_harmonics
        self.phase_weight = phase_weight
        self.validation_fraction = validation_fraction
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
        n_last = len(parts[-1][0])
        n_val = n_last if len(parts) > 1 and n_last >= 20 and len(z) - n_last >= 20 else None
        return self._fit(z, s_t, s_next, n_val)

    def fit_regressors(self, z: Any, s_t: Any, s_next: Any) -> "NARXPredictor":
        """Fit on NARX inputs ``z`` (n, F), current gyro ``s_t`` (n, 3) and targets ``s_next`` (n, 3); returns ``self``.

        The rows are taken in time order: the last ``validation_fraction`` of them choose the hyper-parameters.
        """
        z = check_array(z, "z", ndim=2, min_rows=2)
        s_t = check_array(s_t, "s_t", shape=(z.shape[0], 3))
        s_next = check_array(s_next, "s_next", shape=(z.shape[0], 3))
        return self._fit(z, s_t, s_next, None)

    def _fit(self, z: np.ndarray, s_t: np.ndarray, s_next: np.ndarray, n_val: int | None) -> "NARXPredictor":
        if z.shape[1] < 11 or (z.shape[1] - 9) % 2:
            raise ValueError(f"z must have 2 d + 9 columns (narx_features of d >= 1 action dims), got {z.shape[1]}")
        ridges = _candidates(self.ridge, "ridge")
        harmonics = _candidates(self.n_harmonics, "n_harmonics", integer=True)
        if not 0.0 < float(self.validation_fraction) < 1.0:
            raise ValueError(f"validation_fraction must be in (0, 1), got {self.validation_fraction!r}")
        n = z.shape[0]
        self.n_features_ = z.shape[1]
        self.n_harmonics_max_ = max(harmonics)
        rng = check_rng(self.rng)
        U = self._kernel_inputs(z)
        self.u_mean_, self.u_scale_ = U.mean(axis=0), _robust_scale(U)
        self.u_weight_ = np.ones(U.shape[1])
        self.u_weight_[:2] = float(self.phase_weight)
        Us = (U - self.u_mean_) / self.u_scale_ * self.u_weight_
        K = int(min(self.n_kernels, max(1, n // 3)))
        from lfdkit.stats.kmeans import kmeans

        self.centers_, _ = kmeans(Us, K, rng, n_iter=15)
        if K > 1:
            d = np.sqrt(_sq(self.centers_, self.centers_))
            np.fill_diagonal(d, np.inf)
            spacing = float(np.median(d.min(axis=1)))
        else:
            spacing = float(np.sqrt(Us.shape[1]))
        self.sigma_ = float(self.width_factor) * max(spacing, 1e-3)
        span = z.max(axis=0) - z.min(axis=0)
        self.z_low_, self.z_high_ = z.min(axis=0) - _MARGIN * span, z.max(axis=0) + _MARGIN * span
        X = self._linear_inputs(z, self.n_harmonics_max_)
        self.x_mean_, self.x_scale_ = X.mean(axis=0), _robust_scale(X)
        Phi = np.hstack([self._kernels(Us), (X - self.x_mean_) / self.x_scale_])
        Y = s_next - s_t
        # hyper-parameters by held-out validation (time order), then refit on all rows
        self.validation_rmse_ = None
        best = (np.inf, ridges[0], harmonics[0])
        if len(ridges) * len(harmonics) > 1:
            nv = int(n_val) if n_val is not None else max(1, int(round(self.validation_fraction * n)))
            if n - nv >= 2:
                for m in harmonics:
                    cols = self._columns(K, m)
                    A, B = Phi[: n - nv][:, cols], Phi[n - nv :][:, cols]
                    mean, ym = A.mean(axis=0), Y[: n - nv].mean(axis=0)
                    A = A - mean
                    lam, V = scipy.linalg.eigh(A.T @ A)
                    proj = V.T @ (A.T @ (Y[: n - nv] - ym))
                    Bv = (B - mean) @ V
                    for r in ridges:
                        pred = Bv @ (proj / (np.maximum(lam, 0.0) + r * len(A) + 1e-12 * lam.max())[:, None]) + ym
                        err = float(np.sqrt(np.mean((pred - Y[n - nv :]) ** 2)))
                        if err < best[0]:
                            best = (err, r, m)
                self.validation_rmse_ = best[0]
        self.ridge_, self.n_harmonics_ = float(best[1]), int(best[2])
        cols = self._columns(K, self.n_harmonics_)
        A = Phi[:, cols]
        self.phi_mean_ = A.mean(axis=0)
        A = A - self.phi_mean_
        self.y_mean_ = Y.mean(axis=0)
        G = A.T @ A
        G[np.diag_indices_from(G)] += self.ridge_ * n + 1e-12 * max(float(np.trace(G)), 1.0)
        self.weights_ = scipy.linalg.cho_solve(scipy.linalg.cho_factor(G), A.T @ (Y - self.y_mean_))
        self.columns_ = cols
        # prediction in raw units: F - s_t = k(u) W_k + clip(x) (W_x / x_scale) + offset
        lin = cols[K:] - K
        Wk, Wx = self.weights_[:K], self.weights_[K:]
        self.kernel_weights_ = Wk
        self.linear_weights_ = Wx / self.x_scale_[lin][:, None]
        self.offset_ = self.y_mean_ - self.phi_mean_ @ self.weights_ - (self.x_mean_[lin] / self.x_scale_[lin]) @ Wx
        self.u_mul_ = self.u_weight_ / self.u_scale_
        self.u_off_ = self.u_mean_ * self.u_mul_
        M, F = self.n_harmonics_, self.n_features_
        Wi = self.linear_weights_[F + 2 * M :].reshape(2 * M, 6 + (F - 11) // 2, 3)  # (harmonic, [s_t, ds, r_t, h_t..], axis)
        self.interaction_weights_ = Wi[:, :6].transpose(1, 0, 2).reshape(6, 6 * M)
        self.action_interaction_weights_ = Wi[:, 6:].reshape(-1, 3)
        self.center_sq_v_ = (self.centers_[:, _VARYING_U] ** 2).sum(axis=1)
        self.centers_v_ = -2.0 * self.centers_[:, _VARYING_U].T
        F, d1 = self.n_features_, (self.n_features_ - 11) // 2
        self.z_varying_ = np.r_[6 : 8 + d1, F - 1]  # cos phi_t, sin phi_t, r_t, h_t.., dphi
        self.z_shared_ = np.r_[0:6, 8 + d1 : F - 1]  # s_t, s_prev, cos phi_prev, sin phi_prev, r_prev, h_prev..
        self.train_distance_ = float(np.median(np.sqrt(_sq(Us, self.centers_).min(axis=1))))
        self.train_rmse_ = float(np.sqrt(np.mean((self.predict(z, s_t, warn=False) - s_next) ** 2)))
        return self

    # -- the network ----------------------------------------------------------------------
    @staticmethod
    def _kernel_inputs(z: np.ndarray) -> np.ndarray:
        """``u = (cos phi_t, sin phi_t, s_t, s_t - s_{t-1}, dphi)`` (n, 9) from NARX inputs."""
        return np.hstack([z[:, 6:8], z[:, :3], z[:, :3] - z[:, 3:6], z[:, -1:]])

    @staticmethod
    def _linear_inputs(z: np.ndarray, M: int) -> np.ndarray:
        """``[z, cos m phi, sin m phi (m = 1..M), harmonics x s_t, harmonics x (s_t - s_{t-1})]``."""
        if M == 0:
            return z
        H = _harmonics(z[:, 6], z[:, 7], M)
        d1 = (z.shape[1] - 11) // 2
        L = np.hstack([z[:, :3], z[:, :3] - z[:, 3:6], z[:, 8 : 8 + d1]])
        inter = (H[:, :, None] * L[:, None, :]).reshape(z.shape[0], -1)
        return np.hstack([z, H, inter])

    def _columns(self, K: int, m: int) -> np.ndarray:
        """Design columns used with ``m`` harmonics (the design is built for ``n_harmonics_max_``)."""
        F, Mx = self.n_features_, self.n_harmonics_max_
        idx = list(range(K + F))
        idx += [K + F + j for j in range(2 * m)]
        base = K + F + 2 * Mx
        idx += [base + j for j in range(2 * m * (6 + (F - 11) // 2))]
        return np.asarray(idx)

    def _kernels(self, Us: np.ndarray) -> np.ndarray:
        return np.exp(-_sq(Us, self.centers_) / (2.0 * self.sigma_**2))

    def _warn_far(self, d2: np.ndarray, stacklevel: int) -> None:
        far = d2.min(axis=1) > (self.extrapolation_factor * max(self.train_distance_, 1e-6)) ** 2
        if far.any():
            warnings.warn(
                f"NARX predictor queried outside its training data for {int(far.sum())} of {len(far)} inputs "
                f"(nearest-kernel distance > {self.extrapolation_factor:g} x the training median)",
                ExtrapolationWarning,
                stacklevel=stacklevel + 1,
            )

    def _delta(self, z: np.ndarray, warn: bool, stacklevel: int = 3) -> np.ndarray:
        """Predicted ``s_{t+1} - s_t`` (n, 3) for NARX inputs ``z`` (n, F)."""
        Us = self._kernel_inputs(z) * self.u_mul_ - self.u_off_
        d2 = _sq(Us, self.centers_)
        if warn:
            self._warn_far(d2, stacklevel)
        X = self._linear_inputs(np.clip(z, self.z_low_, self.z_high_), self.n_harmonics_)
        return np.exp(d2 * (-0.5 / self.sigma_**2)) @ self.kernel_weights_ + X @ self.linear_weights_ + self.offset_

    # -- prediction -------------------------------------------------------------------------
    def predict(self, z: Any, s_t: Any, warn: bool = True) -> np.ndarray:
        """Predicted ``s_{t+1}`` (n, 3) for NARX inputs ``z`` (n, F) and current gyro ``s_t`` (n, 3)."""
        check_is_fitted(self, "weights_")
        z = np.asarray(z, dtype=np.float64)
        if z.ndim != 2 or z.shape[1] != self.n_features_:
            raise ValueError(f"z must have shape (n, {self.n_features_}), got shape {z.shape}")
        return np.asarray(s_t, dtype=np.float64) + self._delta(z, warn)

    def predict_step(self, s_t: np.ndarray, s_prev: np.ndarray, a_t: np.ndarray, a_prev: np.ndarray, warn: bool = True) -> np.ndarray:
        """``F(s_t, s_{t-1}, a_t, a_{t-1})`` for candidate actions ``a_t`` (n, d); states (3,) and ``a_prev`` (d,) shared.

        The same network as :meth:`predict`, evaluated with the terms the
        candidates share computed once.

        Returns
        -------
        s_next : ndarray, shape (n, 3)
        """
        check_is_fitted(self, "weights_")
        a_t = np.atleast_2d(np.asarray(a_t, dtype=np.float64))
        s_t = np.asarray(s_t, dtype=np.float64).reshape(-1)
        s_prev = np.asarray(s_prev, dtype=np.float64).reshape(-1)
        a_prev = np.asarray(a_prev, dtype=np.float64).reshape(-1)
        d = (self.n_features_ - 9) // 2
        if a_t.shape[1] != d or a_prev.shape != (d,) or s_t.shape != (3,) or s_prev.shape != (3,):
            raise ValueError(
                f"predict_step needs s_t, s_prev of shape (3,), a_t of shape (n, {d}) and a_prev of shape ({d},), "
                f"got {s_t.shape}, {s_prev.shape}, {a_t.shape}, {a_prev.shape}"
            )
        n = a_t.shape[0]
        zv = np.empty((n, d + 2))  # the candidates' part of z: cos phi_t, sin phi_t, r_t, h_t.., dphi
        zv[:, 0], zv[:, 1], zv[:, 2:-1], zv[:, -1] = np.cos(a_t[:, 0]), np.sin(a_t[:, 0]), a_t[:, 1:], a_t[:, 0] - a_prev[0]
        # kernels: the candidates differ only in (cos phi_t, sin phi_t, dphi)
        Uv = zv[:, _VARYING_Z] * self.u_mul_[_VARYING_U] - self.u_off_[_VARYING_U]
        u_sh = np.concatenate([s_t, s_t - s_prev]) * self.u_mul_[2:8] - self.u_off_[2:8]
        d2 = (Uv * Uv).sum(axis=1)[:, None] + Uv @ self.centers_v_ + (self.center_sq_v_ + ((u_sh - self.centers_[:, 2:8]) ** 2).sum(axis=1))
        np.maximum(d2, 0.0, out=d2)
        if warn:
            self._warn_far(d2, stacklevel=2)
        # linear readout on the clipped NARX input
        np.minimum(np.maximum(zv, self.z_low_[self.z_varying_], out=zv), self.z_high_[self.z_varying_], out=zv)
        z_sh = np.concatenate([s_t, s_prev, [np.cos(a_prev[0]), np.sin(a_prev[0])], a_prev[1:]])
        z_sh = np.minimum(np.maximum(z_sh, self.z_low_[self.z_shared_]), self.z_high_[self.z_shared_])
        np.multiply(d2, -0.5 / self.sigma_**2, out=d2)
        out = np.exp(d2, out=d2) @ self.kernel_weights_ + zv @ self.linear_weights_[self.z_varying_]
        out += z_sh @ self.linear_weights_[self.z_shared_] + self.offset_ + s_t
        M = self.n_harmonics_
        if M:
            F = self.n_features_
            L = np.concatenate([z_sh[:3], z_sh[:3] - z_sh[3:6]])
            WH = self.linear_weights_[F : F + 2 * M] + (L @ self.interaction_weights_).reshape(2 * M, 3)
            H = _harmonics(zv[:, 0], zv[:, 1], M)
            out += H @ WH + (H[:, :, None] * zv[:, None, 2:-1]).reshape(n, -1) @ self.action_interaction_weights_
        return out

    def predict_sequence(self, s_t: np.ndarray, s_prev: np.ndarray, actions: Any, a_prev: np.ndarray, warn: bool = True) -> np.ndarray:
        """Roll the network forward ``H`` steps on its own predictions, for ``n`` candidate action sequences.

        ``s_{t+j+1} = F(s_{t+j}, s_{t+j-1}, a_{t+j}, a_{t+j-1})`` for j = 0..H-1, with the
        predicted readings fed back in place of measurements.

        Parameters
        ----------
        s_t, s_prev : ndarray, shape (3,) or (n, 3)
            The last two measured readings.
        actions : ndarray, shape (n, H, d)
            Candidate action sequences ``a_t .. a_{t+H-1}``.
        a_prev : ndarray, shape (d,) or (n, d)
            The action executed before ``a_t``.

        Returns
        -------
        s_future : ndarray, shape (n, H, 3)
            Predicted ``s_{t+1} .. s_{t+H}``.
        """
        check_is_fitted(self, "weights_")
        actions = np.asarray(actions, dtype=np.float64)
        d = (self.n_features_ - 9) // 2
        if actions.ndim != 3 or actions.shape[2] != d or actions.shape[1] < 1:
            raise ValueError(f"actions must have shape (n, H, {d}) with H >= 1, got shape {actions.shape}")
        n, H = actions.shape[:2]
        cur = np.array(np.broadcast_to(np.asarray(s_t, dtype=np.float64), (n, 3)))
        prev = np.broadcast_to(np.asarray(s_prev, dtype=np.float64), (n, 3))
        a_before = np.broadcast_to(np.asarray(a_prev, dtype=np.float64), (n, d))
        out = np.empty((n, H, 3))
        for j in range(H):
            z = narx_features(cur, prev, actions[:, j], a_before)
            out[:, j] = cur + self._delta(z, warn)
            prev, cur, a_before = cur, out[:, j], actions[:, j]
        return out

    def rmse_on(self, episodes: Sequence[tuple[np.ndarray, np.ndarray]]) -> float:
        """One-step prediction RMS error (rad/s) on held-out episodes of (gyro, actions)."""
        parts = [episode_regressors(np.asarray(g, float), np.asarray(a, float)) for g, a in episodes if len(g) > 2]
        if not parts:
            raise ValueError("rmse_on needs at least one episode with 3 or more steps")
        z, s_t, s_next = (np.concatenate(p) for p in zip(*parts))
        return float(np.sqrt(np.mean((self.predict(z, s_t, warn=False) - s_next) ** 2)))


def _harmonics(c: np.ndarray, s: np.ndarray, M: int) -> np.ndarray:
    """``[cos phi, sin phi, cos 2 phi, sin 2 phi, ..]`` (n, 2 M) of ``phi = atan2(s, c)``."""
    kphi = np.arctan2(s, c)[:, None] * np.arange(1, M + 1)
    return np.stack([np.cos(kphi), np.sin(kphi)], axis=2).reshape(len(c), 2 * M)


def _sq(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Squared Euclidean distances between rows, (n, m)."""
    d2 = np.einsum("ij,ij->i", A, A)[:, None] - 2.0 * A @ B.T + np.einsum("ij,ij->i", B, B)[None, :]
    return np.maximum(d2, 0.0)
