"""Action-subspace embedding: cylindrical coordinates of an eigenpose trajectory (seed 001).

A periodic eigenpose trajectory ``y = (x, y, z)`` circles the subspace's
origin in its first two coordinates, so in cylindrical coordinates

    phi = atan2(y, x),   r = sqrt(x^2 + y^2),   h = z

the gait becomes a 1-D curve parameterised by the motion phase ``phi``:
``[r, h] = g(phi)``.  For ``n > 3`` dimensions the *hyperdimensional*
embedding uses several cylindrical frames sharing ``phi`` and ``r``:
``(x, y, z_1, ..., z_{n-2}) -> (phi, r, h_1, ..., h_{n-2})`` and
``[r, h_1, ..., h_{n-2}] = g(phi)``.

``g`` is a Fourier series in ``phi`` fitted by (ridge-regularised) linear least
squares, so it is exactly 2*pi-periodic.  Phases are kept *unwrapped* (they
grow without bound along a walk); every function here is periodic in them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg

from lfdkit.core.validation import check_array, check_is_fitted

__all__ = [
    "cylindrical_from_cartesian",
    "cartesian_from_cylindrical",
    "fourier_basis",
    "fit_fourier",
    "CylindricalEmbedding",
]


def cylindrical_from_cartesian(Y: np.ndarray) -> np.ndarray:
    """``(x, y, z_1..z_m) -> (phi, r, h_1..h_m)``, shape (n, d) -> (n, d), phi in (-pi, pi].

    Parameters
    ----------
    Y : ndarray, shape (n, d), d >= 2
    """
    C = np.empty_like(Y, dtype=np.float64)
    C[:, 0] = np.arctan2(Y[:, 1], Y[:, 0])
    C[:, 1] = np.hypot(Y[:, 0], Y[:, 1])
    C[:, 2:] = Y[:, 2:]
    return C


def cartesian_from_cylindrical(C: np.ndarray) -> np.ndarray:
    """``(phi, r, h_1..h_m) -> (r cos phi, r sin phi, h_1..h_m)``, shape (n, d) -> (n, d)."""
    Y = np.empty_like(C, dtype=np.float64)
    Y[:, 0] = C[:, 1] * np.cos(C[:, 0])
    Y[:, 1] = C[:, 1] * np.sin(C[:, 0])
    Y[:, 2:] = C[:, 2:]
    return Y


def fourier_basis(phi: np.ndarray, n_harmonics: int) -> np.ndarray:
    """``[1, cos(k phi), sin(k phi)]_{k=1..K}``, shape (n,) -> (n, 2K + 1)."""
    k = np.arange(1, n_harmonics + 1)
    arg = np.asarray(phi, dtype=np.float64)[:, None] * k[None, :]
    return np.hstack([np.ones((arg.shape[0], 1)), np.cos(arg), np.sin(arg)])


def fit_fourier(phi: np.ndarray, V: np.ndarray, n_harmonics: int, ridge: float = 1e-8) -> np.ndarray:
    """Least-squares Fourier coefficients of ``V(phi)``.

    Solves ``(B^T B + ridge I) A = B^T V`` by Cholesky.

    Parameters
    ----------
    phi : ndarray, shape (n,)
    V : ndarray, shape (n, m)
    n_harmonics : int
    ridge : float

    Returns
    -------
    coef : ndarray, shape (2K + 1, m)
    """
    B = fourier_basis(phi, n_harmonics)
    G = B.T @ B + ridge * np.eye(B.shape[1])
    return scipy.linalg.cho_solve(scipy.linalg.cho_factor(G), B.T @ V)


class CylindricalEmbedding:
    """Cylindrical action-subspace embedding with a periodic embedding function ``g``.

    Parameters
    ----------
    n_harmonics : int, default 4
        Number of Fourier harmonics of ``g``.
    ridge : float, default 1e-8

    Attributes
    ----------
    direction_ : float
        +1 or -1: the sign applied to the second coordinate so that ``phi``
        increases along the training trajectory (its time order).
    coef_ : ndarray, shape (2K + 1, d - 1)
        Fourier coefficients of ``g``.
    n_dims_ : int
    """

    def __init__(self, n_harmonics: int = 4, ridge: float = 1e-8):
        self.n_harmonics = n_harmonics
        self.ridge = ridge

    def fit(self, Y: Any) -> "CylindricalEmbedding":
        """Fit ``g`` to a time-ordered eigenpose trajectory ``Y`` (n, d), d >= 3."""
        Y = check_array(Y, "Y", ndim=2, min_rows=2 * self.n_harmonics + 2)
        if Y.shape[1] < 3:
            raise ValueError(f"Y must have at least 3 columns (x, y, z), got shape {Y.shape}")
        if not isinstance(self.n_harmonics, (int, np.integer)) or self.n_harmonics < 1:
            raise ValueError(f"n_harmonics must be a positive integer, got {self.n_harmonics!r}")
        self.n_dims_ = Y.shape[1]
        turn = np.unwrap(np.arctan2(Y[:, 1], Y[:, 0]))
        self.direction_ = 1.0 if turn[-1] >= turn[0] else -1.0
        C = self.to_cylindrical(Y)
        self.coef_ = fit_fourier(C[:, 0], C[:, 1:], self.n_harmonics, self.ridge)
        self.phase_monotonic_ = bool(np.all(np.diff(np.unwrap(C[:, 0])) > 0))
        return self

    # -- coordinate changes (the direction flip is part of the embedding) -----------------
    def to_cylindrical(self, Y: Any) -> np.ndarray:
        """Eigenposes (n, d) -> (phi, r, h_1..h_{d-2}) (n, d), phi unwrapped along the rows."""
        Y = check_array(Y, "Y", ndim=2)
        Z = Y.copy()
        Z[:, 1] *= getattr(self, "direction_", 1.0)
        C = cylindrical_from_cartesian(Z)
        C[:, 0] = np.unwrap(C[:, 0])
        return C

    def from_cylindrical(self, C: Any) -> np.ndarray:
        """(phi, r, h...) (n, d) -> eigenposes (n, d)."""
        C = check_array(C, "C", ndim=2)
        Y = cartesian_from_cylindrical(C)
        Y[:, 1] *= getattr(self, "direction_", 1.0)
        return Y

    # -- the embedding function ------------------------------------------------------------
    def g(self, phi: Any) -> np.ndarray:
        """``[r, h_1..h_{d-2}] = g(phi)``, shape (n,) -> (n, d - 1); 2*pi-periodic."""
        check_is_fitted(self, "coef_")
        phi = np.atleast_1d(np.asarray(phi, dtype=np.float64))
        return fourier_basis(phi, self.n_harmonics) @ self.coef_

    def action_on_curve(self, phi: Any, scale: float = 1.0) -> np.ndarray:
        """Actions ``(phi, s r(phi), s h(phi))`` on the scaled embedded curve, shape (n, d)."""
        phi = np.atleast_1d(np.asarray(phi, dtype=np.float64))
        return np.column_stack([phi, scale * self.g(phi)])

    def eigenposes_on_curve(self, phi: Any, scale: float = 1.0) -> np.ndarray:
        """Eigenposes of the scaled embedded curve at phases ``phi``, shape (n, d)."""
        return self.from_cylindrical(self.action_on_curve(phi, scale))

    def with_coefficients(self, coef: np.ndarray) -> "CylindricalEmbedding":
        """A copy of this embedding with another ``g`` (e.g. refitted to optimised actions)."""
        check_is_fitted(self, "coef_")
        new = CylindricalEmbedding(self.n_harmonics, self.ridge)
        new.n_dims_ = self.n_dims_
        new.direction_ = self.direction_
        new.phase_monotonic_ = self.phase_monotonic_
        new.coef_ = np.array(coef, dtype=np.float64)
        return new

    def refit(self, actions: Any) -> "CylindricalEmbedding":
        """A copy whose ``g`` is fitted to actions (n, d) = (phi, r, h...) (e.g. an optimised gait)."""
        A = check_array(actions, "actions", shape=(None, self.n_dims_), min_rows=2 * self.n_harmonics + 2)
        return self.with_coefficients(fit_fourier(A[:, 0], A[:, 1:], self.n_harmonics, self.ridge))

    def to_dict(self) -> tuple[dict, dict]:
        check_is_fitted(self, "coef_")
        return {"n_harmonics": int(self.n_harmonics), "ridge": float(self.ridge), "direction": float(self.direction_)}, {"coef": self.coef_}

    @classmethod
    def from_dict(cls, params: dict, arrays: dict) -> "CylindricalEmbedding":
        obj = cls(int(params["n_harmonics"]), float(params["ridge"]))
        obj.direction_ = float(params["direction"])
        obj.coef_ = np.asarray(arrays["coef"], dtype=np.float64)
        obj.n_dims_ = obj.coef_.shape[1] + 1
        obj.phase_monotonic_ = True
        return obj
