"""Gaussian basis functions over the phase and the forcing-term design matrix.

``psi_i(s) = exp(-h_i (s - c_i)^2)`` and ``f(s) = sum_i psi_i(s) w_i / sum_i psi_i(s) * s`` (Ijspeert et al.
2013; METU 2010 eq. 2.11-2.12).
"""

from __future__ import annotations

import numpy as np

__all__ = ["basis_centers_widths", "gaussian_basis", "forcing_features"]


def basis_centers_widths(n_basis: int, alpha: float, overlap: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Centres ``c_i`` equally spaced in *time* (so in phase ``c_i = exp(-alpha i/(B-1))``) and widths.

    The bandwidth ``h_i = -ln(overlap) / (c_{i+1} - c_i)^2`` makes neighbouring
    Gaussians cross at value ``overlap`` (the last one copies its neighbour's).

    Returns
    -------
    centers, widths : ndarray, shape (n_basis,)
    """
    if int(n_basis) != n_basis or n_basis < 2:
        raise ValueError(f"n_basis must be an integer >= 2, got {n_basis!r}")
    if not 0.0 < overlap < 1.0:
        raise ValueError(f"overlap must be in (0, 1), got {overlap!r}")
    n_basis = int(n_basis)
    centers = np.exp(-alpha * np.linspace(0.0, 1.0, n_basis))
    gaps = np.abs(np.diff(centers))
    widths = np.empty(n_basis)
    widths[:-1] = -np.log(overlap) / gaps**2
    widths[-1] = widths[-2]
    return centers, widths


def gaussian_basis(s: np.ndarray, centers: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """``psi_i(s) = exp(-h_i (s - c_i)^2)`` (eq. 2.12), shape (N, B) for s of shape (N,)."""
    s = np.asarray(s, dtype=float)
    return np.exp(-widths[None, :] * (s[:, None] - centers[None, :]) ** 2)


def forcing_features(s: np.ndarray, centers: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """Design matrix Phi of eq. 2.11 / A.3: ``Phi[n, i] = psi_i(s_n) s_n / sum_j psi_j(s_n)``.

    Returns
    -------
    Phi : ndarray, shape (N, B); ``f(s_n) = Phi[n] @ w``.
    """
    psi = gaussian_basis(s, centers, widths)
    tot = psi.sum(axis=1, keepdims=True)
    tot = np.where(tot > 1e-300, tot, 1.0)
    return psi * (np.asarray(s, dtype=float)[:, None] / tot)
