"""Predictive action selection in the action subspace (Chalodhorn et al. 2007, 2010).

The next action minimises the predicted gyroscope cost

    a*_t = argmin_{a in S} Gamma(F(omega_t, omega_{t-1}, a, a_{t-1})),
    Gamma(omega) = lambda_x omega_x^2 + lambda_y omega_y^2 + lambda_z omega_z^2,

over the constrained search space

    S = {(phi_s, r_s, h_s) :  phi_{t-1} < phi_s <= phi_{t-1} + eps_phi,
                               [r_a, h_a] = g(phi_s),
                               r_a - eps_r <= r_s <= r_a + eps_r,
                               h_a - eps_h <= h_s <= h_a + eps_h},

sampled uniformly.  With ``eps_r = eps_h = 0`` only the phase is optimised
(motion-phase optimisation: ``r`` and ``h`` follow ``g``).

``min_phase_step`` (>= 0) bounds the phase step from below,
``phi_{t-1} + min_phase_step < phi_s`` (0 gives the open lower bound of
Chalodhorn et al.).  With the open bound a gyro-minimising choice can crawl
through the gait; half the nominal step keeps the robot walking.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from lfdkit.core.validation import check_array, check_positive, check_rng

__all__ = ["SearchSpace", "gyro_cost", "sample_search_space", "select_action"]


@dataclass(frozen=True)
class SearchSpace:
    """Bounds of the search space S (radians for phi, subspace units for r and h).

    Attributes
    ----------
    eps_phi : float
        Largest phase step, 0 < eps_phi < 2 pi.
    eps_r, eps_h : float
        Half-widths around ``g(phi_s)``; both 0 gives motion-phase optimisation.
    min_phase_step : float
        Smallest phase step (0 = the open lower bound of Chalodhorn et al.).
    n_samples : int
        Uniform samples drawn per step.
    lambdas : tuple of 3 floats
        Weights (lambda_x, lambda_y, lambda_z) of Gamma.
    rate_change : float
        For decision windows (:class:`~lfdkit.subspace.controllers.PredictiveController`):
        the largest relative change of the phase step from one window to the
        next, ``|rho_k / rho_{k-1} - 1| <= rate_change``; 0 = unlimited.
    """

    eps_phi: float = 0.3
    eps_r: float = 0.0
    eps_h: float = 0.0
    min_phase_step: float = 0.0
    n_samples: int = 64
    lambdas: tuple = (1.0, 1.0, 1.0)
    rate_change: float = 0.0

    def __post_init__(self) -> None:
        check_positive(self.rate_change, "rate_change", strict=False)
        check_positive(self.eps_phi, "eps_phi")
        if not self.eps_phi < 2 * np.pi:
            raise ValueError(f"eps_phi must be < 2 pi, got {self.eps_phi}")
        check_positive(self.eps_r, "eps_r", strict=False)
        check_positive(self.eps_h, "eps_h", strict=False)
        check_positive(self.min_phase_step, "min_phase_step", strict=False)
        if self.min_phase_step >= self.eps_phi:
            raise ValueError(f"min_phase_step must be < eps_phi = {self.eps_phi}, got {self.min_phase_step}")
        if int(self.n_samples) < 1:
            raise ValueError(f"n_samples must be >= 1, got {self.n_samples}")
        if len(self.lambdas) != 3 or any(float(v) < 0 for v in self.lambdas):
            raise ValueError(f"lambdas must be 3 non-negative weights, got {self.lambdas!r}")

    @property
    def phase_only(self) -> bool:
        return self.eps_r == 0.0 and self.eps_h == 0.0


def gyro_cost(omega: np.ndarray, lambdas: Any = (1.0, 1.0, 1.0)) -> np.ndarray:
    """``Gamma(omega) = sum_i lambda_i omega_i^2``, shape (n, 3) -> (n,)."""
    return np.asarray(omega, dtype=np.float64) ** 2 @ np.asarray(lambdas, dtype=np.float64)


def sample_search_space(
    phi_prev: float,
    g: Callable[[np.ndarray], np.ndarray],
    space: SearchSpace,
    rng: Any = None,
    scale: float = 1.0,
    clock: Any = None,
) -> np.ndarray:
    """Uniform samples of S around ``phi_prev``.

    With a ``clock`` (:class:`~lfdkit.subspace.clock.PhaseClock`) the phase
    steps are drawn on the clock phase, ``phi_s = c(c^{-1}(phi_{t-1}) + step)``,
    so ``min_phase_step`` and ``eps_phi`` are relative to the clip's own phase
    speed at that phase (``dphi = c'(theta) dtheta``).

    Parameters
    ----------
    phi_prev : float
        The previous (unwrapped) phase phi_{t-1}.
    g : callable
        ``g(phi (n,)) -> (n, d - 1)`` = ``[r, h_1, ...]``.
    space : SearchSpace
    rng : int or Generator, optional
    scale : float, default 1.0
        Multiplies ``g`` (motion scaling).
    clock : PhaseClock, optional

    Returns
    -------
    actions : ndarray, shape (n_samples, d)
        Rows (phi_s, r_s, h_s, ...).
    """
    rng = check_rng(rng)
    n = int(space.n_samples)
    lo = space.min_phase_step
    # (lo, eps] : uniform on the half-open interval, via 1 - U with U in [0, 1)
    steps = lo + (space.eps_phi - lo) * (1.0 - rng.random(n))
    if clock is None or clock.is_identity:
        phi = phi_prev + steps
    else:
        phi = clock.phase(clock.clock(np.array([float(phi_prev)]))[0] + steps)
    curve = scale * np.asarray(g(phi), dtype=np.float64)
    if curve.ndim != 2 or curve.shape[0] != n:
        raise ValueError(f"g must return shape ({n}, d - 1), got {curve.shape}")
    half = np.zeros(curve.shape[1])
    half[0] = space.eps_r
    half[1:] = space.eps_h
    offsets = (2.0 * rng.random(curve.shape) - 1.0) * half
    return np.column_stack([phi, curve + offsets])


def select_action(
    predict: Callable[[np.ndarray], np.ndarray],
    candidates: np.ndarray,
    lambdas: Any = (1.0, 1.0, 1.0),
) -> tuple[np.ndarray, int, np.ndarray, np.ndarray]:
    """The candidate with the smallest predicted Gamma.

    Parameters
    ----------
    predict : callable
        ``predict(candidates (n, d)) -> predicted omega_{t+1} (n, 3)``
        (e.g. ``lambda a: narx.predict_step(s_t, s_prev, a, a_prev)``).
    candidates : ndarray, shape (n, d)
    lambdas : 3 floats

    Returns
    -------
    best : ndarray, shape (d,)
    index : int
    gammas : ndarray, shape (n,)
    predicted : ndarray, shape (n, 3)
    """
    candidates = check_array(candidates, "candidates", ndim=2, min_rows=1)
    omega = np.asarray(predict(candidates), dtype=np.float64)
    if omega.shape != (candidates.shape[0], 3):
        raise ValueError(f"predict must return shape ({candidates.shape[0]}, 3), got {omega.shape}")
    gammas = gyro_cost(omega, lambdas)
    i = int(np.argmin(gammas))
    return candidates[i].copy(), i, gammas, omega
