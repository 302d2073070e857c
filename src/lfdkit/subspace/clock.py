"""A phase clock: the training data's phase-versus-time curve, as a monotone periodic map.

The cylindrical phase ``phi`` of a recorded gait does not advance evenly in
time: the eigenpose trajectory slows down in double support and speeds up in
swing (the human walk clip's phase step per frame ranges from 0.003 to 0.28 rad
around a mean of 0.165).  Stepping ``phi`` at a constant rate therefore
distorts the gait's timing.  A *clock phase* ``theta``, which advances
uniformly in time, is mapped to the gait phase by

    phi = c(theta) = theta + d(theta),   d(theta) = sum_k a_k cos(k theta) + b_k sin(k theta),

a Fourier series fitted to the clip's frames ``(theta_i, phi_i)`` with
``theta_i = theta_0 + 2 pi i / T`` (``theta_0`` makes the mean of ``d`` zero, so
``theta`` and ``phi`` agree on average), so ``c(theta + 2 pi) = c(theta) + 2 pi``.
It is kept strictly increasing: ``c'(theta) = 1 + d'(theta) >= min_rate``
(the deviation is shrunk uniformly when the fit dips below that).  Uniform
steps of ``theta`` reproduce the clip's timing; the inverse ``theta = c^{-1}(phi)``
is found by Newton's method.  The identity clock (no coefficients) is the
uniform phase of Chalodhorn et al. (2007, 2010).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lfdkit.core.validation import check_array

__all__ = ["PhaseClock", "fit_phase_clock"]


def _basis(theta: np.ndarray, n_harmonics: int) -> tuple[np.ndarray, np.ndarray]:
    """``[cos(k theta), sin(k theta)]`` and its theta-derivative, shapes (n, 2K)."""
    k = np.arange(1, n_harmonics + 1)
    arg = theta[:, None] * k[None, :]
    c, s = np.cos(arg), np.sin(arg)
    return np.hstack([c, s]), np.hstack([-s * k, c * k])


@dataclass(frozen=True)
class PhaseClock:
    """``phi = c(theta) = theta + d(theta)``: clock phase -> gait phase (see the module docstring).

    Attributes
    ----------
    coef : ndarray, shape (2K,)
        ``[a_1..a_K, b_1..b_K]`` of the periodic deviation ``d``; empty = the identity clock.
    """

    coef: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def n_harmonics(self) -> int:
        return int(np.asarray(self.coef).size // 2)

    @property
    def is_identity(self) -> bool:
        return self.n_harmonics == 0 or not np.any(self.coef)

    def phase(self, theta: Any) -> np.ndarray:
        """Gait phase ``c(theta)``, shape (n,) -> (n,) (scalars broadcast)."""
        theta = np.asarray(theta, dtype=np.float64)
        if self.is_identity:
            return theta.copy()
        B, _ = _basis(np.atleast_1d(theta).ravel(), self.n_harmonics)
        return (np.atleast_1d(theta).ravel() + B @ self.coef).reshape(theta.shape)

    def rate(self, theta: Any) -> np.ndarray:
        """``dphi / dtheta = c'(theta)`` (> 0), shape (n,) -> (n,)."""
        theta = np.asarray(theta, dtype=np.float64)
        if self.is_identity:
            return np.ones_like(theta)
        _, dB = _basis(np.atleast_1d(theta).ravel(), self.n_harmonics)
        return (1.0 + dB @ self.coef).reshape(theta.shape)

    def clock(self, phi: Any, n_iter: int = 30) -> np.ndarray:
        """Inverse map ``theta = c^{-1}(phi)`` by safeguarded Newton iterations, shape (n,) -> (n,)."""
        phi = np.asarray(phi, dtype=np.float64)
        if self.is_identity:
            return phi.copy()
        bound = float(np.sum(np.abs(self.coef)))  # |d| <= bound, so theta lies in [phi - bound, phi + bound]
        theta = phi.copy()
        lo, hi = phi - bound, phi + bound
        for _ in range(n_iter):
            err = self.phase(theta) - phi
            lo = np.where(err < 0, theta, lo)
            hi = np.where(err > 0, theta, hi)
            new = theta - err / self.rate(theta)
            outside = (new <= lo) | (new >= hi)
            new = np.where(outside, 0.5 * (lo + hi), new)
            if np.all(np.abs(new - theta) < 1e-13):
                theta = new
                break
            theta = new
        return theta

    def to_arrays(self) -> dict:
        return {"clock_coef": np.asarray(self.coef, dtype=np.float64)}

    @classmethod
    def identity(cls) -> "PhaseClock":
        return cls(np.zeros(0))


def fit_phase_clock(phi: Any, n_harmonics: int = 6, min_rate: float = 0.25, ridge: float = 1e-6) -> PhaseClock:
    """Fit the clock of a cycle of phases sampled uniformly in time.

    Parameters
    ----------
    phi : ndarray, shape (T,)
        Unwrapped, overall increasing phases of consecutive frames of one cycle
        (frame ``T`` would be frame 0 one turn later).
    n_harmonics : int, default 6
        Harmonics of the deviation ``d`` (at most ``(T - 1) // 2``).
    min_rate : float, default 0.25
        Lower bound of ``c'(theta)`` (0 < min_rate < 1).
    ridge : float, default 1e-6

    Returns
    -------
    PhaseClock
    """
    phi = check_array(phi, "phi", ndim=1)
    T = phi.size
    if T < 4:
        raise ValueError(f"phi must hold at least 4 frames, got {T}")
    if not 0.0 < float(min_rate) < 1.0:
        raise ValueError(f"min_rate must be in (0, 1), got {min_rate}")
    K = int(min(int(n_harmonics), (T - 1) // 2))
    if K < 1:
        raise ValueError(f"n_harmonics must be >= 1, got {n_harmonics}")
    turn = phi[-1] - phi[0] + (phi[-1] - phi[-2])
    if turn <= 0:
        raise ValueError("phi must increase over the cycle (unwrap it and orient the embedding first)")
    base = 2.0 * np.pi * np.arange(T) / T
    theta = base + float(np.mean(phi - base))
    B, _ = _basis(theta, K)
    dev = phi - theta
    coef = np.linalg.solve(B.T @ B + ridge * np.eye(2 * K), B.T @ dev)
    grid = np.linspace(0.0, 2.0 * np.pi, 2048, endpoint=False)
    _, dB = _basis(grid, K)
    lowest = float(np.min(dB @ coef))
    if 1.0 + lowest < min_rate:
        coef = coef * ((1.0 - min_rate) / -lowest)
    return PhaseClock(coef)
