"""Infinite-horizon LQR: stationary gains of the algebraic Riccati equation, per step of a reference.

Calinon et al. (2014), eq. (6): at each step the gain is the stationary LQR gain of the
current precision ``Q_n`` (the controller does not anticipate how the
reference will change),

    P = A^T P A - A^T P B (R + B^T P B)^-1 B^T P A + Q_n,   K = (R + B^T P B)^-1 B^T P A,

solved by scipy (:func:`infinite_horizon_gain`), in closed form for the
continuous-time double integrator (:func:`double_integrator_care_gain`), or
decoupled into scalar double integrators solved from their optimal
closed-loop poles (:func:`double_integrator_dare_gain`, compiled).
:func:`infinite_horizon_preview` adds a short preview window of ``Q_n`` and
the reference, closed by the stationary value.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg

from lfdkit.control.problem import check_weight_matrix, double_integrator, matrix_sqrt_factors, position_cost
from lfdkit.core.validation import check_array, check_positive

__all__ = [
    "infinite_horizon_gain",
    "double_integrator_care_gain",
    "double_integrator_dare_gain",
    "infinite_horizon_gains",
    "infinite_horizon_preview",
]


def infinite_horizon_gain(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, discrete: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Stationary LQR gain for a constant ``Q`` (Calinon et al. 2014, eq. 6).

    Parameters
    ----------
    A, B : ndarray
        Discrete system (``discrete=True``) or continuous ``sdot = A s + B u``.
    Q : ndarray, shape (n, n)
    R : ndarray, shape (m, m)
    discrete : bool
        Solve the discrete (``scipy.linalg.solve_discrete_are``) or continuous
        (``solve_continuous_are``) algebraic Riccati equation.

    Returns
    -------
    K : ndarray, shape (m, n)
        ``u = -K s``.
    P : ndarray, shape (n, n)
        Riccati solution.
    """
    if discrete:
        P = scipy.linalg.solve_discrete_are(A, B, Q, R)
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    else:
        P = scipy.linalg.solve_continuous_are(A, B, Q, R)
        K = np.linalg.solve(R, B.T @ P)
    return K, 0.5 * (P + P.T)


def double_integrator_care_gain(Q_pos: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form continuous-time LQR gains of ``xddot = u`` with cost ``x^T Q x + u^T R u``.

    In the coordinates ``z = R^{1/2} x`` the problem decouples into
    ``K^P_z = W^{1/2}``, ``K^V_z = (2 K^P_z)^{1/2}`` with
    ``W = R^{-1/2} Q R^{-1/2}``; mapping back gives
    ``K^P = R^{-1/2} K^P_z R^{1/2}`` and ``K^V = R^{-1/2} K^V_z R^{1/2}``.
    (Matches ``scipy.linalg.solve_continuous_are``, at the cost of three
    symmetric eigendecompositions.)

    Parameters
    ----------
    Q_pos : ndarray, shape (d, d)
        Position weight, symmetric positive semi-definite.
    R : ndarray, shape (d, d)
        Command weight, symmetric positive definite.

    Returns
    -------
    KP, KV : ndarray, shape (d, d)
    """
    wr, vr = np.linalg.eigh(R)
    r_half = (vr * np.sqrt(wr)) @ vr.T
    r_mhalf = (vr / np.sqrt(wr)) @ vr.T
    W = r_mhalf @ Q_pos @ r_mhalf
    ww, vw = np.linalg.eigh(0.5 * (W + W.T))
    kp_z_eig = np.sqrt(np.sqrt(np.maximum(ww, 0.0)))  # eigenvalues of W^{1/2} are sqrt(ww); K^P_z = W^{1/2}
    kp_z = (vw * (kp_z_eig**2)) @ vw.T
    kv_z = (vw * np.sqrt(2.0) * kp_z_eig) @ vw.T  # (2 W^{1/2})^{1/2}
    return r_mhalf @ kp_z @ r_half, r_mhalf @ kv_z @ r_half


def double_integrator_dare_gain(Q_pos: np.ndarray, R: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Discrete-time infinite-horizon LQR gains of the zero-order-hold double integrator (eq. 6), fast.

    In the coordinates ``z = V^T R^{1/2} x``, with ``V`` the eigenvectors of
    ``W = R^{-1/2} Q R^{-1/2}`` (eigenvalues ``w_i``), the discrete ARE splits
    into ``d`` scalar double integrators with cost ``w_i z_i^2 + v_i^2``; each
    2-state ARE is solved in closed form from its optimal closed-loop poles
    (compiled, :func:`lfdkit.control.lqr_kernels.scalar_di_dare`).  Equals
    ``scipy.linalg.solve_discrete_are`` on the full ``2d``-state system.

    Parameters
    ----------
    Q_pos : ndarray, shape (d, d)
        Position weight, symmetric positive semi-definite.
    R : ndarray, shape (d, d)
        Command weight, symmetric positive definite.
    dt : float

    Returns
    -------
    KP, KV : ndarray, shape (d, d)
        ``u = -KP x - KV xdot``.
    """
    from lfdkit.control.lqr_kernels import di_dare_gains_batch

    Q_pos = np.asarray(Q_pos, dtype=float)
    r_half, r_mhalf = matrix_sqrt_factors(np.asarray(R, dtype=float))
    KP, KV = di_dare_gains_batch(np.ascontiguousarray(Q_pos[None]), r_half, r_mhalf, float(dt))
    return KP[0], KV[0]


def infinite_horizon_gains(
    Q_pos: np.ndarray, R: Any, dt: float, method: str = "discrete"
) -> tuple[np.ndarray, np.ndarray]:
    """Per-step infinite-horizon gains for the double integrator, one ARE per ``Q_n`` (eq. 6).

    Parameters
    ----------
    Q_pos : ndarray, shape (T, d, d)
        Position weights ``Q_n``.
    R : array_like, shape (d, d) or float
    dt : float
        Control period (for the discrete ARE).
    method : {"discrete", "scipy", "continuous"}
        Discrete ARE of the zero-order-hold system, solved by the decoupled
        compiled solver (default, see :func:`double_integrator_dare_gain`) or by
        ``scipy.linalg.solve_discrete_are`` on the full system (slow), or the
        closed-form continuous-time gains (:func:`double_integrator_care_gain`).

    Returns
    -------
    KP, KV : ndarray, shape (T, d, d)
    """
    Q_pos = check_array(Q_pos, "Q", ndim=3)
    T, d, _ = Q_pos.shape
    R = check_weight_matrix(R, d, "R")
    if method == "discrete":
        from lfdkit.control.lqr_kernels import di_dare_gains_batch

        r_half, r_mhalf = matrix_sqrt_factors(R)
        return di_dare_gains_batch(np.ascontiguousarray(Q_pos), r_half, r_mhalf, float(check_positive(dt, "dt")))
    KP = np.empty((T, d, d))
    KV = np.empty((T, d, d))
    if method == "scipy":
        A, B = double_integrator(d, dt)
        for n in range(T):
            K, _ = infinite_horizon_gain(A, B, position_cost(Q_pos[n]), R)
            KP[n], KV[n] = K[:, :d], K[:, d:]
    elif method == "continuous":
        for n in range(T):
            KP[n], KV[n] = double_integrator_care_gain(Q_pos[n], R)
    else:
        raise ValueError(f"method must be 'discrete', 'scipy' or 'continuous', got {method!r}")
    return KP, KV


def infinite_horizon_preview(
    Q_pos: Any, R: Any, dt: float, x_ref: Any, xdot_ref: Any, preview: int = 10
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Infinite-horizon LQR (eq. 6) with a short preview of ``Q_n`` and the reference, per step.

    At step ``n`` the problem of eq. (5) is solved over the window
    ``n .. j = min(n + preview, T - 1)`` with the time-varying ``Q_n .. Q_{j-1}``
    and reference states ``s*_n .. s*_{j-1}``, closed by the infinite-horizon
    value of eq. (6) for ``Q_j`` (the ARE solution ``P_j``, reference held at
    ``s*_j`` beyond the window); only the first command is used.  With
    ``preview = 0`` this is the plain per-step gain of eq. (6) regulating to
    ``s*_n``.  Written as eq. (4): ``u = KP (x_hat - x) + KV (xdot_hat - xdot) + u_ff``.

    Parameters
    ----------
    Q_pos : array_like, shape (T, d, d)
    R : array_like, shape (d, d) or float
    dt : float
    x_ref, xdot_ref : array_like, shape (T, d)
    preview : int
        Window length in steps (>= 0).

    Returns
    -------
    KP, KV : ndarray, shape (T, d, d)
    u_ff : ndarray, shape (T, d)
    """
    from lfdkit.control.lqr_kernels import di_tracking_riccati

    Q_pos = check_array(Q_pos, "Q_pos", ndim=3)
    T, d, _ = Q_pos.shape
    R = check_weight_matrix(R, d, "R")
    dt = check_positive(dt, "dt")
    x_ref = check_array(x_ref, "x_ref", shape=(T, d))
    xdot_ref = check_array(xdot_ref, "xdot_ref", shape=(T, d))
    if int(preview) != preview or preview < 0:
        raise ValueError(f"preview must be an integer >= 0 steps, got {preview!r}")
    preview = int(preview)
    A, B = double_integrator(d, dt)
    S = np.concatenate([x_ref, xdot_ref], axis=1)
    KPs, KVs = infinite_horizon_gains(Q_pos, R, dt)
    qr = np.zeros((T, 2 * d))
    qr[:, :d] = np.einsum("tij,tj->ti", Q_pos, x_ref)
    Zv = np.zeros((T, d, d))
    KP = np.empty((T, d, d))
    KV = np.empty((T, d, d))
    u_ff = np.empty((T, d))
    for n in range(T):
        j = min(n + preview, T - 1)
        K = np.hstack([KPs[j], KVs[j]])
        Acl = A - B @ K
        P = scipy.linalg.solve_discrete_lyapunov(Acl.T, position_cost(Q_pos[j]) + K.T @ R @ K)  # ARE value of Q_j
        P = 0.5 * (P + P.T)
        p = P @ S[j]
        if j == n:
            kp, kv = KPs[n], KVs[n]
            k0 = np.linalg.solve(R + B.T @ P @ B, B.T @ p)
        else:
            c = np.ascontiguousarray
            a, b, k = di_tracking_riccati(c(Q_pos[n:j]), c(Zv[n:j]), c(qr[n:j]), c(R), float(dt),
                                          c(P[:d, :d]), c(P[:d, d:]), c(P[d:, d:]), c(p[:d]), c(p[d:]), True)
            kp, kv, k0 = a[0], b[0], k[0]
        KP[n], KV[n] = kp, kv
        u_ff[n] = k0 - kp @ x_ref[n] - kv @ xdot_ref[n]
    return KP, KV, u_ff
