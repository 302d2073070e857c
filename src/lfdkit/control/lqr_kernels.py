"""Compiled (numba) kernels of the double-integrator LQRs (Calinon et al. 2014, eqs. 5-6).

Public for callers that step a controller online and want the bare kernel
(e.g. ``lfdkit bench tpgmm-speed``): inputs are not validated, arrays must be
float64 and C-contiguous.  The numpy functions of
:mod:`lfdkit.control.finite_horizon` (:func:`~lfdkit.control.finite_horizon.finite_horizon_tracking_lqr`
on the full ``2d`` state) and :mod:`lfdkit.control.infinite_horizon`
(:func:`~lfdkit.control.infinite_horizon.infinite_horizon_gain` through scipy)
are the reference implementations and the oracles of the tests.  The kernels
exploit the structure of the zero-order-hold double integrator

    A = [[I, h I], [0, I]],   B = [[a I], [h I]],   a = h^2 / 2,

so every product is a ``d x d`` block product and the only factorisation per
step is the Cholesky factor of the ``d x d`` matrix ``S = R + B^T P B``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["di_tracking_riccati", "di_dare_gains_batch", "scalar_di_dare"]


@njit(cache=True)
def _chol_solve(L, Y):
    """Solve ``L L^T X = Y`` for X (d, m), L lower triangular (d, d)."""
    d, m = Y.shape
    X = Y.copy()
    for c in range(m):
        for i in range(d):
            s = X[i, c]
            for k in range(i):
                s -= L[i, k] * X[k, c]
            X[i, c] = s / L[i, i]
        for i in range(d - 1, -1, -1):
            s = X[i, c]
            for k in range(i + 1, d):
                s -= L[k, i] * X[k, c]
            X[i, c] = s / L[i, i]
    return X


@njit(cache=True)
def _cholesky(S):
    d = S.shape[0]
    L = np.zeros_like(S)
    for j in range(d):
        s = S[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if s <= 0.0:
            s = 1e-300
        L[j, j] = np.sqrt(s)
        for i in range(j + 1, d):
            s = S[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    return L


@njit(cache=True)
def di_tracking_riccati(Qp, Qv, qr, R, h, P11, P12, P22, p1, p2, want_affine):
    """Backward recursion of the finite-horizon tracking LQR of the double integrator (eq. 5).

    Cost ``sum_{n<T} (s_n - s*_n)^T Q_n (s_n - s*_n) + u_n^T R u_n + V_T``,
    ``Q_n = blockdiag(Qp_n, Qv_n)``, value ``V_n(s) = s^T P_n s - 2 s^T p_n + c``.

    Parameters
    ----------
    Qp, Qv : (T, d, d)
    qr : (T, 2d)
        ``Q_n s*_n`` (the reference weighted by its precision).
    R : (d, d)
    h : float
        Control period.
    P11, P12, P22 : (d, d)
        Blocks of the final value matrix ``P_T``.
    p1, p2 : (d,)
        Final linear term ``p_T``.
    want_affine : bool
        Also run the affine recursion (feed-forward).

    Returns
    -------
    KP, KV : (T, d, d)
        ``u_n = -KP_n x_n - KV_n xdot_n + k_n``.
    k : (T, d)
    """
    T, d, _ = Qp.shape
    a = 0.5 * h * h
    KP = np.empty((T, d, d))
    KV = np.empty((T, d, d))
    kff = np.zeros((T, d))
    P11 = P11.copy()
    P12 = P12.copy()
    P22 = P22.copy()
    q1 = p1.copy()
    q2 = p2.copy()
    M1 = np.empty((d, d))
    M2 = np.empty((d, d))
    S = np.empty((d, d))
    for n in range(T - 1, -1, -1):
        # M = A^T P B  (2d x d) = [P B]_1 ; h [P B]_1 + [P B]_2, with [P B] = [a P11 + h P12 ; a P21 + h P22]
        for i in range(d):
            for j in range(d):
                pb1 = a * P11[i, j] + h * P12[i, j]
                pb2 = a * P12[j, i] + h * P22[i, j]
                M1[i, j] = pb1
                M2[i, j] = h * pb1 + pb2
        # S = R + B^T P B = R + a [PB]_1 + h [PB]_2 ; [PB]_2 = M2 - h M1
        for i in range(d):
            for j in range(d):
                S[i, j] = R[i, j] + a * M1[i, j] + h * (M2[i, j] - h * M1[i, j])
        for i in range(d):
            for j in range(i):
                s = 0.5 * (S[i, j] + S[j, i])
                S[i, j] = s
                S[j, i] = s
        L = _cholesky(S)
        # K = S^-1 M^T : KP = S^-1 M1^T, KV = S^-1 M2^T
        G1 = _chol_solve(L, M1.T.copy())
        G2 = _chol_solve(L, M2.T.copy())
        KP[n] = G1
        KV[n] = G2
        if want_affine:
            # k = S^-1 B^T p ;  p_new = Q s* + (A - B K)^T p = Q s* + A^T p - K^T (B^T p)
            w = np.empty((d, 1))
            for i in range(d):
                w[i, 0] = a * q1[i] + h * q2[i]
            kk = _chol_solve(L, w)
            for i in range(d):
                kff[n, i] = kk[i, 0]
            n1 = q1.copy()
            n2 = h * q1 + q2
            for i in range(d):
                s1 = 0.0
                s2 = 0.0
                for j in range(d):
                    s1 += G1[j, i] * w[j, 0]
                    s2 += G2[j, i] * w[j, 0]
                n1[i] -= s1
                n2[i] -= s2
            for i in range(d):
                q1[i] = qr[n, i] + n1[i]
                q2[i] = qr[n, d + i] + n2[i]
        # P_new = Q + A^T P A - M S^-1 M^T, with M S^-1 M^T = [M1; M2] [G1, G2]
        N11 = P11 - M1 @ G1
        N12 = h * P11 + P12 - M1 @ G2
        N22 = h * h * P11 + h * (P12 + P12.T) + P22 - M2 @ G2
        for i in range(d):
            for j in range(d):
                P11[i, j] = Qp[n, i, j] + 0.5 * (N11[i, j] + N11[j, i])
                P22[i, j] = Qv[n, i, j] + 0.5 * (N22[i, j] + N22[j, i])
                P12[i, j] = N12[i, j]
    return KP, KV, kff


@njit(cache=True)
def _stable_root(u):
    """Root ``y`` of ``y^2 - u y - u = 0`` with ``|1 + y| < 1`` (a stable closed-loop pole ``z = 1 + y``)."""
    disc = np.sqrt(u * u + 4.0 * u + 0j)
    y1 = 0.5 * (u + disc)
    y2 = 0.5 * (u - disc)
    return y1 if abs(1.0 + y1) < abs(1.0 + y2) else y2


@njit(cache=True)
def scalar_di_dare(q, h):
    """Gains of the DARE of ``x'' = u`` (zero-order hold, step h), ``Q = diag(q, 0)``, ``R = 1``, in closed form.

    The optimal closed-loop poles are the stable roots of the return-difference
    equation ``(z - 1)^4 + c z (z + 1)^2 = 0``, ``c = q h^4 / 4`` (position
    transfer function ``h^2 (z + 1) / (2 (z - 1)^2)``).  The quartic is
    palindromic: with ``u = z + 1/z - 2`` it becomes ``u^2 + c u + 4 c = 0``
    and each ``u`` gives one stable pole ``z = 1 + y``,
    ``y^2 - u y - u = 0``.  Matching ``det(zI - A + bK)`` to
    ``(z - z1)(z - z2)`` gives ``k1 = y1 y2 / h^2`` and
    ``k2 = -(2 (y1 + y2) + y1 y2) / (2 h)``.

    Returns
    -------
    gain : (2,)
        ``u = -gain[0] x - gain[1] xdot``.
    """
    out = np.zeros(2)
    if q <= 0.0:
        return out
    c = 0.25 * q * h * h * h * h
    disc = np.sqrt(c * c - 16.0 * c + 0j)
    y1 = _stable_root(0.5 * (-c + disc))
    y2 = _stable_root(0.5 * (-c - disc))
    prod = y1 * y2
    out[0] = prod.real / (h * h)
    out[1] = -(2.0 * (y1 + y2) + prod).real / (2.0 * h)
    return out


@njit(cache=True)
def di_dare_gains_batch(Qp, r_half, r_mhalf, h):
    """Infinite-horizon gains (eq. 6) of one DARE per ``Qp[n]``, decoupled through ``W = R^-1/2 Q R^-1/2``.

    Parameters
    ----------
    Qp : (T, d, d)
        Position weights, symmetric positive semi-definite.
    r_half, r_mhalf : (d, d)
        ``R^{1/2}`` and ``R^{-1/2}`` (:func:`lfdkit.control.problem.matrix_sqrt_factors`).
    h : float
        Control period.

    Returns
    -------
    KP, KV : (T, d, d)
    """
    T, d, _ = Qp.shape
    KP = np.empty((T, d, d))
    KV = np.empty((T, d, d))
    for n in range(T):
        W = r_mhalf @ Qp[n] @ r_mhalf
        W = 0.5 * (W + W.T)
        ww, V = np.linalg.eigh(W)
        wmax = ww[-1]
        left = r_mhalf @ V
        right = V.T @ r_half
        g0 = np.zeros(d)
        g1 = np.zeros(d)
        if wmax > 0.0:
            for i in range(d):
                if ww[i] > 1e-14 * wmax:
                    g = scalar_di_dare(ww[i], h)
                    g0[i] = g[0]
                    g1[i] = g[1]
        L0 = left * g0.reshape(1, d)
        L1 = left * g1.reshape(1, d)
        KP[n] = L0 @ right
        KV[n] = L1 @ right
    return KP, KV
