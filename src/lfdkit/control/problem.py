"""The LQR problem of minimal intervention control: the double-integrator system, its weights and cost.

Minimal intervention control (the minimal intervention principle of Todorov &
Jordan 2002, applied to TP-GMM flow tubes by Calinon et al. 2014, Sec. II-C,
eqs. 4-6, and Calinon 2016) tracks a reference ``N(x_hat_n, Sigma_hat_n)`` and
corrects only the deviations that matter: the tracking error is weighted by
the reference precision ``Q_n = Sigma_hat_n^-1``.

The controlled system is a double integrator per dimension, state
``s = [x, xdot]`` (2d), command ``u = xddot`` (d); with step ``dt`` and a
zero-order hold it is exactly

    s_{n+1} = A s_n + B u_n,   A = [[I, dt I], [0, I]],   B = [[dt^2/2 I], [dt I]],

and the cost of a finite-horizon problem with ``T`` steps (states ``s_0..s_T``,
commands ``u_0..u_{T-1}``) is

    sum_{n<T} s_n^T Q_n s_n + u_n^T R u_n + s_T^T P_T s_T.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from lfdkit.core.validation import check_array, check_positive

__all__ = [
    "double_integrator",
    "check_weight_matrix",
    "precision_from_covariance",
    "stiffness_matched_R",
    "position_cost",
    "quadratic_cost",
    "matrix_sqrt_factors",
]


def double_integrator(n_dims: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of ``xddot = u`` in ``n_dims`` dimensions.

    Returns
    -------
    A : ndarray, shape (2d, 2d)
    B : ndarray, shape (2d, d)
    """
    d = int(n_dims)
    if d < 1:
        raise ValueError(f"n_dims must be >= 1, got {n_dims!r}")
    dt = check_positive(dt, "dt")
    eye = np.eye(d)
    A = np.block([[eye, dt * eye], [np.zeros((d, d)), eye]])
    B = np.vstack([0.5 * dt * dt * eye, dt * eye])
    return A, B


def check_weight_matrix(M: Any, n: int, name: str = "R", strict: bool = True) -> np.ndarray:
    """Check a weight matrix is ``(n, n)``, symmetric and positive (semi-)definite.

    A scalar is read as ``M I``.  Raises ``ValueError`` otherwise.
    """
    arr = np.asarray(M, dtype=float)
    if arr.ndim == 0:
        arr = float(arr) * np.eye(n)
    arr = check_array(arr, name, shape=(n, n))
    if not np.allclose(arr, arr.T, rtol=1e-8, atol=1e-12 * max(1.0, np.abs(arr).max())):
        raise ValueError(f"{name} must be symmetric")
    w = np.linalg.eigvalsh(0.5 * (arr + arr.T))
    if (w[0] <= 0) if strict else (w[0] < -1e-12 * max(1.0, abs(w[-1]))):
        kind = "positive definite" if strict else "positive semi-definite"
        raise ValueError(f"{name} must be {kind}, got smallest eigenvalue {w[0]:.3g}")
    return 0.5 * (arr + arr.T)


def precision_from_covariance(cov: Any, max_condition: float = 1e8, name: str = "covariance") -> np.ndarray:
    """``Q_n = Sigma_hat_n^-1`` (eq. 5), regularising near-singular covariances with a warning.

    Eigenvalues below ``lambda_max / max_condition`` are raised to that floor
    before inverting (through the eigendecomposition), so ``Q`` stays finite.

    Parameters
    ----------
    cov : array_like, shape (T, d, d) or (d, d)
    max_condition : float

    Returns
    -------
    Q : ndarray, same shape as ``cov``
    """
    cov = check_array(cov, name)
    if cov.ndim not in (2, 3) or cov.shape[-1] != cov.shape[-2]:
        raise ValueError(f"{name} must have shape (T, d, d) or (d, d), got {cov.shape}")
    max_condition = check_positive(max_condition, "max_condition")
    w, v = np.linalg.eigh(0.5 * (cov + np.swapaxes(cov, -1, -2)))
    floor = np.maximum(w[..., -1:], np.finfo(float).tiny) / max_condition
    low = w < floor
    if low.any():
        n_bad = int(low.any(axis=-1).sum()) if cov.ndim == 3 else 1
        warnings.warn(
            f"{n_bad} {name} matri{'x is' if n_bad == 1 else 'ces are'} singular or badly conditioned; "
            f"eigenvalues were raised to lambda_max / {max_condition:.0e} before inverting (Q = Sigma^-1)",
            RuntimeWarning,
            stacklevel=2,
        )
        w = np.maximum(w, floor)
    Q = (v / w[..., None, :]) @ np.swapaxes(v, -1, -2)
    return 0.5 * (Q + np.swapaxes(Q, -1, -2))


def stiffness_matched_R(Q: Any, stiffness: float = 100.0) -> np.ndarray:
    """Unit-aware command weight: ``R = (q_max / k^2) I`` with ``q_max = max_n lambda_max(Q_n)``.

    The rule used by the minimal intervention controller when ``R="auto"``
    (documented here once).  With ``Q_n = Sigma_hat_n^-1`` in 1 / length^2 and
    ``R`` fixed (e.g. ``R = I``), the LQR stiffness depends on the length unit:
    the continuous-time infinite-horizon gain of the double integrator with
    ``R = r I`` is ``K^P = (Q / r)^(1/2)`` (s^-2, see
    :func:`double_integrator_care_gain`), so ``R = 1`` is stiff in metres
    (``K^P = 316`` for a 3 mm spread) and ~1000 times too soft in millimetres.
    Choosing ``r = q_max / k^2`` makes the LQR exactly as stiff as the
    constant-gain baseline (``K^P = k I``, Calinon et al. 2014, Sec. III: ``k = 100``) at the
    tightest covariance of the flow tube and softer by
    ``(q / q_max)^(1/2)`` elsewhere (the minimal intervention principle), the
    same in any length unit (scaling lengths by ``s`` scales ``Q`` and ``R``
    by ``1 / s^2`` and leaves every gain unchanged).  The baseline's ``K^P`` is
    itself length-free (``u`` and the error share the length unit); both are
    stated per second, the time unit of the data.

    Parameters
    ----------
    Q : array_like, shape (T, d, d) or (d, d)
        Precision weights along the reference.
    stiffness : float
        ``k``, the stiffness (s^-2) wanted at the tightest precision.

    Returns
    -------
    R : ndarray, shape (d, d)
    """
    Q = check_array(Q, "Q")
    if Q.ndim == 2:
        Q = Q[None]
    if Q.ndim != 3 or Q.shape[-1] != Q.shape[-2]:
        raise ValueError(f"Q must have shape (T, d, d) or (d, d), got {Q.shape}")
    k = check_positive(stiffness, "stiffness")
    q_max = float(np.linalg.eigvalsh(0.5 * (Q + np.swapaxes(Q, -1, -2)))[..., -1].max())
    if not q_max > 0:
        raise ValueError(f"Q must have a positive eigenvalue somewhere along the reference, got largest {q_max:.3g}")
    return (q_max / (k * k)) * np.eye(Q.shape[-1])


def position_cost(Q_pos: np.ndarray, Q_vel: np.ndarray | float = 0.0) -> np.ndarray:
    """State weight ``blockdiag(Q_pos, Q_vel)`` for the double-integrator state ``[x, xdot]``.

    Parameters
    ----------
    Q_pos : ndarray, shape (..., d, d)
    Q_vel : ndarray (..., d, d) or float

    Returns
    -------
    Q : ndarray, shape (..., 2d, 2d)
    """
    Q_pos = np.asarray(Q_pos, dtype=float)
    d = Q_pos.shape[-1]
    out = np.zeros(Q_pos.shape[:-2] + (2 * d, 2 * d))
    out[..., :d, :d] = Q_pos
    out[..., d:, d:] = Q_vel if np.ndim(Q_vel) else float(Q_vel) * np.eye(d)
    return out


def quadratic_cost(s: np.ndarray, u: np.ndarray, Q: np.ndarray, R: np.ndarray, P_final: np.ndarray | None = None) -> float:
    """``sum_{n<T} s_n^T Q_n s_n + u_n^T R u_n + s_T^T P_final s_T`` for states (T+1, n) and commands (T, m)."""
    c = float(np.einsum("ti,tij,tj->", s[:-1], Q, s[:-1]) + np.einsum("ti,ij,tj->", u, R, u))
    if P_final is not None:
        c += float(s[-1] @ P_final @ s[-1])
    return c


def matrix_sqrt_factors(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``R^{1/2}`` and ``R^{-1/2}`` of a symmetric positive definite matrix (from its eigendecomposition).

    The factors that decouple the double-integrator Riccati equations
    (``W = R^{-1/2} Q R^{-1/2}``, see
    :func:`lfdkit.control.infinite_horizon.double_integrator_dare_gain`);
    compute them once for a fixed ``R``.

    Parameters
    ----------
    R : ndarray, shape (d, d)
        Symmetric positive definite.

    Returns
    -------
    r_half, r_mhalf : ndarray, shape (d, d), C-contiguous
    """
    wr, vr = np.linalg.eigh(R)
    return np.ascontiguousarray((vr * np.sqrt(wr)) @ vr.T), np.ascontiguousarray((vr / np.sqrt(wr)) @ vr.T)
