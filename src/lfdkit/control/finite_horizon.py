"""Finite-horizon LQR: backward Riccati recursion and the exact tracking optimum for a moving reference.

Calinon et al. (2014), eq. (5): the tracking cost
``sum_n (x_hat_n - x_n)^T Q_n (x_hat_n - x_n) + u_n^T R u_n`` with time-varying
``Q_n = Sigma_hat_n^-1`` is minimised over a horizon of ``T`` steps by the
backward recursion (``P_T = P_final``, zero by default: the robot becomes
compliant at the end)

    S_n = R + B^T P_{n+1} B,   K_n = S_n^-1 B^T P_{n+1} A,   P_n = Q_n + A^T P_{n+1} (A - B K_n),

and, for a reference state ``s*_n`` that moves, the affine terms
``p_n = Q_n s*_n + (A - B K_n)^T p_{n+1}``, ``k_n = S_n^-1 B^T p_{n+1}``
(value ``V_n(s) = s^T P_n s - 2 s^T p_n + c_n``, command ``u_n = -K_n s_n + k_n``).
:func:`finite_horizon_lqr` and :func:`finite_horizon_tracking_lqr` are the
generic numpy versions (the test oracles); :func:`double_integrator_tracking_lqr`
is the compiled recursion on ``d x d`` blocks of the double integrator.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lfdkit.control.problem import check_weight_matrix
from lfdkit.core.validation import check_array, check_positive

__all__ = [
    "LQRSolution",
    "finite_horizon_lqr",
    "TrackingLQRSolution",
    "finite_horizon_tracking_lqr",
    "double_integrator_tracking_lqr",
]


@dataclass(frozen=True, eq=False)
class LQRSolution:
    """Gains and value matrices of a finite-horizon LQR.

    Attributes
    ----------
    K : ndarray, shape (T, m, n)
        Feedback gains, ``u_n = -K_n s_n``.
    P : ndarray, shape (T + 1, n, n)
        Value matrices, ``V_n(s) = s^T P_n s`` (``P[T]`` is the final value).
    """

    K: np.ndarray
    P: np.ndarray


def _riccati_inputs(A, B, Q, R, P_final, check: bool):
    """Validated (A, Q, R, P_final) of a backward Riccati recursion; ``P_final`` defaults to zero."""
    n, m = B.shape
    if check:
        A = check_array(A, "A", shape=(n, n))
        Q = check_array(Q, "Q", shape=(None, n, n))
        R = check_weight_matrix(R, m, "R")
        if P_final is not None:
            P_final = check_weight_matrix(P_final, n, "P_final", strict=False)
    if P_final is None:
        P_final = np.zeros((n, n))
    return A, Q, R, P_final


def finite_horizon_lqr(
    A: np.ndarray, B: np.ndarray, Q: Any, R: Any, P_final: Any | None = None, check: bool = True
) -> LQRSolution:
    """Backward Riccati recursion with time-varying state weights (Calinon et al. 2014, eq. 5).

    ``P_T = P_final``; for ``n = T-1 .. 0``:
    ``K_n = (R + B^T P_{n+1} B)^-1 B^T P_{n+1} A`` and
    ``P_n = Q_n + A^T P_{n+1} (A - B K_n)``.  With ``P_final = 0`` (default) the
    last feedback ``K_{T-1}`` is zero: the robot becomes compliant at the end.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)
    Q : array_like, shape (T, n, n)
        State weights, symmetric positive semi-definite.
    R : array_like, shape (m, m) or float
        Command weight, positive definite.
    P_final : array_like, shape (n, n), optional
        Final value matrix (zero by default).
    check : bool
        Validate the inputs (skip in inner loops on clean arrays).

    Returns
    -------
    LQRSolution
    """
    n, m = B.shape
    A, Q, R, P_final = _riccati_inputs(A, B, Q, R, P_final, check)
    T = Q.shape[0]
    K = np.empty((T, m, n))
    P = np.empty((T + 1, n, n))
    P[T] = P_final
    At = A.T
    Bt = B.T
    for k in range(T - 1, -1, -1):
        Pn = P[k + 1]
        PB = Pn @ B
        PA = Pn @ A
        S = R + Bt @ PB
        Kk = np.linalg.solve(S, Bt @ PA)
        K[k] = Kk
        Pk = Q[k] + At @ (PA - PB @ Kk)
        P[k] = 0.5 * (Pk + Pk.T)
    return LQRSolution(K, P)


@dataclass(frozen=True, eq=False)
class TrackingLQRSolution:
    """Finite-horizon LQR tracking a time-varying reference: ``u_n = -K_n s_n + k_n``.

    Attributes
    ----------
    K : ndarray, shape (T, m, n)
        Feedback gains.
    k : ndarray, shape (T, m)
        Feed-forward terms of the affine recursion.
    P : ndarray, shape (T + 1, n, n)
        Quadratic value terms.
    p : ndarray, shape (T + 1, n)
        Linear value terms, ``V_n(s) = s^T P_n s - 2 s^T p_n + c_n``.
    """

    K: np.ndarray
    k: np.ndarray
    P: np.ndarray
    p: np.ndarray


def finite_horizon_tracking_lqr(
    A: np.ndarray, B: np.ndarray, Q: Any, R: Any, s_ref: Any, P_final: Any | None = None, check: bool = True
) -> TrackingLQRSolution:
    """Exact minimiser of eq. (5) for a moving reference: Riccati plus the affine recursion (reference code).

    Minimises ``sum_{n<T} (s_n - s*_n)^T Q_n (s_n - s*_n) + u_n^T R u_n
    + (s_T - s*_T)^T P_final (s_T - s*_T)`` on ``s_{n+1} = A s_n + B u_n``:
    ``P_T = P_final``, ``p_T = P_final s*_T`` and for ``n = T-1 .. 0``

        S_n = R + B^T P_{n+1} B,   K_n = S_n^-1 B^T P_{n+1} A,   k_n = S_n^-1 B^T p_{n+1},
        P_n = Q_n + A^T P_{n+1} (A - B K_n),   p_n = Q_n s*_n + (A - B K_n)^T p_{n+1}.

    The optimal command is ``u_n = -K_n s_n + k_n``.  Generic and plain numpy
    (the oracle of :func:`double_integrator_tracking_lqr`).

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)
    Q : array_like, shape (T, n, n)
    R : array_like, shape (m, m) or float
    s_ref : array_like, shape (T + 1, n) or (T, n)
        Reference states ``s*_0..s*_T`` (with T rows the last one is repeated for ``s*_T``).
    P_final : array_like, shape (n, n), optional
        Zero by default (zero final feedback, the robot becomes compliant).
    check : bool

    Returns
    -------
    TrackingLQRSolution
    """
    n, m = B.shape
    A, Q, R, P_final = _riccati_inputs(A, B, Q, R, P_final, check)
    if check:
        s_ref = check_array(s_ref, "s_ref", shape=(None, n))
    T = Q.shape[0]
    if s_ref.shape[0] == T:
        s_ref = np.vstack([s_ref, s_ref[-1:]])
    if s_ref.shape[0] != T + 1:
        raise ValueError(f"s_ref must have {T} or {T + 1} rows (one per step), got {s_ref.shape[0]}")
    K = np.empty((T, m, n))
    k = np.empty((T, m))
    P = np.empty((T + 1, n, n))
    p = np.empty((T + 1, n))
    P[T] = P_final
    p[T] = P_final @ s_ref[T]
    for t in range(T - 1, -1, -1):
        Pn = P[t + 1]
        S = R + B.T @ Pn @ B
        K[t] = np.linalg.solve(S, B.T @ Pn @ A)
        k[t] = np.linalg.solve(S, B.T @ p[t + 1])
        Acl = A - B @ K[t]
        Pt = Q[t] + A.T @ Pn @ Acl
        P[t] = 0.5 * (Pt + Pt.T)
        p[t] = Q[t] @ s_ref[t] + Acl.T @ p[t + 1]
    return TrackingLQRSolution(K, k, P, p)


def double_integrator_tracking_lqr(
    Q_pos: Any,
    R: Any,
    dt: float,
    x_ref: Any | None = None,
    Q_vel: Any | None = None,
    xdot_ref: Any | None = None,
    check: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Finite-horizon LQR of the double integrator (eq. 5), fast: gains and, with a reference, feed-forward.

    The recursion of :func:`finite_horizon_tracking_lqr` for
    ``A = [[I, dt I], [0, I]]``, ``B = [[dt^2/2 I], [dt I]]``,
    ``Q_n = blockdiag(Q_pos_n, Q_vel_n)``, zero final value, written on
    ``d x d`` blocks with one Cholesky factorisation per step (compiled).

    Parameters
    ----------
    Q_pos : array_like, shape (T, d, d)
        ``Q_n = Sigma_hat_n^-1`` (eq. 5).
    R : array_like, shape (d, d) or float
    dt : float
    x_ref : array_like, shape (T, d), optional
        Reference positions ``x_hat_n``; without it only the gains are computed
        (``k = 0``: regulation to the origin).
    Q_vel : array_like, shape (T, d, d), optional
        Velocity weight (zero by default, as in eq. 5).
    xdot_ref : array_like, shape (T, d), optional
        Reference velocities (only matter when ``Q_vel`` is given).
    check : bool

    Returns
    -------
    KP, KV : ndarray, shape (T, d, d)
    k : ndarray, shape (T, d)
        ``u_n = -KP_n x_n - KV_n xdot_n + k_n``.
    """
    from lfdkit.control.lqr_kernels import di_tracking_riccati

    if check:
        Q_pos = check_array(Q_pos, "Q_pos", ndim=3)
    T, d, _ = Q_pos.shape
    if check:
        R = check_weight_matrix(R, d, "R")
        dt = check_positive(dt, "dt")
    Qv = np.zeros((T, d, d)) if Q_vel is None else np.ascontiguousarray(np.broadcast_to(np.asarray(Q_vel, float), (T, d, d)))
    qr = np.zeros((T, 2 * d))
    affine = x_ref is not None
    if affine:
        x_ref = check_array(x_ref, "x_ref", shape=(T, d)) if check else x_ref
        qr[:, :d] = np.einsum("tij,tj->ti", Q_pos, x_ref)
        if Q_vel is not None and xdot_ref is not None:
            v = check_array(xdot_ref, "xdot_ref", shape=(T, d)) if check else xdot_ref
            qr[:, d:] = np.einsum("tij,tj->ti", Qv, v)
    z = np.zeros((d, d))
    zv = np.zeros(d)
    return di_tracking_riccati(
        np.ascontiguousarray(Q_pos, dtype=float), Qv, qr, np.ascontiguousarray(R, dtype=float), float(dt),
        z, z, z, zv, zv, affine,
    )
