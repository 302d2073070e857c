"""Direct MSE cost, exact gradient and Gauss-Newton matrix of the SEDS problem in ``theta``.

The SEDS mean squared velocity error ``J = (1/N) sum_n w_n |f(xi_n) - xi_dot_n|^2``
(Khansari-Zadeh & Billard 2011, ``f(xi) = sum_k h_k(xi) A_k xi``) without CasADi: the
compiled kernels of :mod:`lfdkit.ds.seds._kernels` give the cost, its gradient and the
residual Jacobian in the per-component quantities ``s_k = [c_k, vec(U_k), nu_k, vec(A_k)]``;
the chain rule to ``theta`` (:mod:`lfdkit.ds.seds.parametrization`) is applied here.  The
Gauss-Newton matrix ``(2/N) J_theta^T W J_theta`` is what the Levenberg-Marquardt solver of
:mod:`lfdkit.ds.seds.solvers` uses.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from lfdkit.ds.seds.parametrization import components_from_theta, ntri, theta_gradient, tril_indices, triu_strict_indices

if TYPE_CHECKING:
    from lfdkit.ds.seds.problem import SEDSProblem

__all__ = ["mse_value_and_grad", "ridge_term", "mse_gauss_newton_theta"]


def mse_value_and_grad(
    prob: SEDSProblem, X: np.ndarray, Y: np.ndarray, theta: np.ndarray, weights: np.ndarray | None = None
) -> tuple[float, np.ndarray]:
    """The MSE cost ``J(theta)`` and its exact gradient, shape (n_theta,), without CasADi.

    ``weights`` (N,), optional: per-sample weights of the weighted MSE (default all 1).

    The same function as :class:`lfdkit.ds.seds.problem.CostFunctions` for ``objective="mse"`` (compiled kernel of
    :mod:`lfdkit.ds.seds._kernels` plus :func:`~lfdkit.ds.seds.parametrization.theta_gradient`); valid for any ``bounds`` (the
    slack parameters do not enter the cost and get a zero gradient).
    """
    from lfdkit.ds.seds._kernels import mse_cost_grad

    if prob.objective != "mse":
        raise ValueError(f"mse_value_and_grad needs objective 'mse', got {prob.objective!r}")
    comps = components_from_theta(prob, theta)
    c, U, nu, A = comps[:4]
    cost, dc, dU, dnu, dA = mse_cost_grad(X, Y, c, U, nu, A, True, weights)
    r, dr = ridge_term(prob, A)
    return float(cost) + r, theta_gradient(prob, comps, dc, dU, dnu, dA + dr)


def ridge_term(prob: SEDSProblem, A: np.ndarray) -> tuple[float, np.ndarray]:
    """``ridge sum_k |A_k|_F^2`` and its gradient ``2 ridge A`` (K, D, D).

    Without it, nearly degenerate demonstrations (a straight line) let a Gaussian
    collapse across the data and its ``A_k`` grow without bound to fit the training
    velocities exactly, which wrecks the velocities just beside the demonstrations.
    """
    return prob.ridge * float(np.sum(A * A)), 2.0 * prob.ridge * A


def _component_jacobians(prob: SEDSProblem, comps: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``d s_k / d theta`` for the kernel's component vectors ``s_k = [c, vec(U), nu, vec(A)]``.

    Returns
    -------
    T : ndarray (K, S, P)
        Per-component Jacobians w.r.t. the component's own parameters
        ``[nu_k (D), U_k entries (t), M_k entries (t), W_k entries (D(D-1)/2)]``.
    idx : ndarray (K, P) of int
        Where those parameters sit in ``theta``.
    Lg : ndarray (K, K - 1)
        ``d c_k / d logit_j = delta_kj - pi_j`` (only ``c_k`` depends on the logits).
    """
    K, D = prob.K, prob.D
    _, U, _, _, M, log_pi = comps
    t = ntri(D)
    tri = tril_indices(D)
    ts = triu_strict_indices(D)
    nw = len(ts)
    S = 1 + 2 * D * D + D
    P = D + 2 * t + nw
    oU, onu, oA = 1, 1 + D * D, 1 + D * D + D
    T = np.zeros((K, S, P))
    for i in range(D):
        T[:, onu + i, i] = 1.0
    for n, (i, j) in enumerate(tri):
        col = D + n
        if i == j:
            T[:, 0, col] = 1.0
            T[:, oU + i * D + j, col] = U[:, i, i]
        else:
            T[:, oU + i * D + j, col] = 1.0
        # dA[a, b] / dM[i, j] = -(delta_ai M[b, j] + delta_bi M[a, j])
        col = D + t + n
        for b in range(D):
            T[:, oA + i * D + b, col] -= M[:, b, j]
            T[:, oA + b * D + i, col] -= M[:, b, j]
    for n, (i, j) in enumerate(ts):
        col = D + 2 * t + n
        T[:, oA + i * D + j, col] = 1.0
        T[:, oA + j * D + i, col] = -1.0
    idx = np.empty((K, P), dtype=np.int64)
    for k in range(K):
        idx[k, :D] = prob.offsets["mu"][0] + k * D + np.arange(D)
        idx[k, D : D + t] = prob.offsets["B"][0] + k * t + np.arange(t)
        idx[k, D + t : D + 2 * t] = prob.offsets["M"][0] + k * t + np.arange(t)
        idx[k, D + 2 * t :] = prob.offsets["W"][0] + k * nw + np.arange(nw)
    pi = np.exp(log_pi)
    Lg = (np.eye(K) - pi[None, :])[:, 1:]
    return T, idx, Lg


def mse_gauss_newton_theta(
    prob: SEDSProblem, X: np.ndarray, Y: np.ndarray, theta: np.ndarray, weights: np.ndarray | None = None
) -> tuple[float, np.ndarray, np.ndarray]:
    """MSE cost, exact gradient and Gauss-Newton matrix ``(2/N) J_theta^T W J_theta`` in ``theta``.

    ``weights`` (N,), optional: per-sample weights ``w_n`` (``W``) of the weighted MSE
    ``(1/N) sum_n w_n |f_n - xi_dot_n|^2`` (default all 1).

    ``J_theta = J_s ds/dtheta`` with ``J_s`` the residual Jacobian in the component
    quantities (compiled, :func:`lfdkit.ds.seds._kernels.mse_gauss_newton`) and ``ds/dtheta``
    from :func:`_component_jacobians`; ``theta`` entries of the bound slacks (if any) get zeros.

    Returns
    -------
    cost : float
    grad : ndarray (n_theta,)
    H : ndarray (n_theta, n_theta)
    """
    from lfdkit.ds.seds._kernels import mse_gauss_newton

    comps = components_from_theta(prob, theta)
    c, U, nu, A = comps[:4]
    cost, gs, Hs = mse_gauss_newton(X, Y, c, U, nu, A, weights)
    K, D = prob.K, prob.D
    if prob.ridge > 0:  # the ridge term is quadratic in A: exact second derivative 2 ridge I
        P0 = gs.shape[1] - D * D
        r, dr = ridge_term(prob, A)
        cost += r
        gs[:, P0:] += dr.reshape(K, D * D)
        for k in range(K):
            Hs[k, P0:, k, P0:] += 2.0 * prob.ridge * np.eye(D * D)
    T, idx, Lg = _component_jacobians(prob, comps)
    # blocks T_k^T Hs[k, l] T_l, then the logits through the c rows
    S, Pk = T.shape[1], T.shape[2]
    Kp = K * Pk
    TH = np.matmul(T.transpose(0, 2, 1), Hs.reshape(K, S, K * S))  # (K, P, K S): T_k^T Hs[k, l]
    TH = TH.reshape(Kp, K, S).transpose(1, 0, 2)  # (K_l, K P, S)
    Hc = np.matmul(TH, T).transpose(1, 0, 2)  # (K P, K_l, P): ... T_l
    n = prob.n_theta
    H = np.zeros((n, n))
    flat = idx.ravel()
    H[np.ix_(flat, flat)] = Hc.reshape(Kp, Kp)
    grad = np.zeros(n)
    grad[flat] = np.einsum("ksp,ks->kp", T, gs).ravel()
    lo, hi = prob.offsets["logits"]
    if hi > lo:
        Hcs = Hs[:, 0]  # (K, K, S): rows c_k
        cross = Lg.T @ np.matmul(Hcs.transpose(1, 0, 2), T).transpose(1, 0, 2).reshape(K, Kp)  # (K-1, K P)
        H[lo:hi, flat] = cross
        H[flat, lo:hi] = cross.T
        H[lo:hi, lo:hi] = Lg.T @ Hs[:, 0, :, 0] @ Lg
        grad[lo:hi] = Lg.T @ gs[:, 0]
    return float(cost), grad, H


