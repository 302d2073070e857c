"""Levenberg-Marquardt least squares (Marquardt 1963), the network trainer of the closed-loop DMP.

The trainer of the closed-loop DMP thesis (METU 2010, §5.3), as Matlab's ``trainlm``.

Minimises ``L(theta) = 1/2 |r(theta)|^2`` by solving, at every iteration,
``(J^T J + mu I) delta = -J^T r``: a step is accepted when it lowers the loss
(then ``mu <- mu * mu_dec``), otherwise ``mu <- mu * mu_inc`` and the step is
retried.  ``mu`` blends Gauss-Newton (small mu) and gradient descent (large mu).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg

__all__ = ["LMResult", "levenberg_marquardt"]


@dataclass(frozen=True, eq=False)
class LMResult:
    """Outcome of :func:`levenberg_marquardt`.

    Attributes
    ----------
    theta : (P,) final parameters; loss : final ``1/2 |r|^2``;
    loss_history : (n_iter + 1,) loss after every accepted iteration (first = initial);
    n_iter : iterations run; mu : final damping; status : why it stopped.
    """

    theta: np.ndarray
    loss: float
    loss_history: np.ndarray
    n_iter: int
    mu: float
    status: str


def levenberg_marquardt(
    residuals_jacobian: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    theta0: np.ndarray,
    max_iter: int = 100,
    mu: float = 1e-3,
    mu_dec: float = 0.1,
    mu_inc: float = 10.0,
    mu_max: float = 1e10,
    grad_tol: float = 1e-10,
    rel_tol: float = 1e-9,
    residuals: Callable[[np.ndarray], np.ndarray] | None = None,
    ridge: float = 0.0,
    monitor: Callable[[np.ndarray], float] | None = None,
    patience: int = 6,
) -> LMResult:
    """Minimise ``1/2 |r(theta)|^2`` by Levenberg-Marquardt.

    Parameters
    ----------
    residuals_jacobian : callable
        ``theta -> (r (m,), J (m, P))``.
    theta0 : ndarray (P,)
    max_iter : int
        Maximum accepted iterations.
    mu, mu_dec, mu_inc, mu_max : float
        Initial damping, its decrease and increase factors, and the largest value
        before giving up (Matlab's defaults).
    grad_tol : float
        Stop when ``max |J^T r| < grad_tol``.
    rel_tol : float
        Stop when an accepted step lowers the loss by less than ``rel_tol`` relatively.
    residuals : callable, optional
        ``theta -> r`` (cheaper than the Jacobian) for evaluating trial steps.
    ridge : float, default 0
        ``lambda`` of the penalised loss ``1/2 |r|^2 + lambda/2 |theta|^2`` (a ridge penalty, or
        weight decay: the prior of Matlab's Bayesian-regularised ``trainbr`` with a fixed ratio): the normal
        equations become ``(J^T J + (lambda + mu) I) delta = -(J^T r + lambda theta)``.
    monitor : callable, optional
        ``theta -> float`` evaluated after every accepted step (e.g. the loss on held-out
        validation data).  With it the returned ``theta`` is the one with the lowest
        monitored value and iteration stops after ``patience`` steps without improvement
        (early stopping, Matlab's ``max_fail``).
    patience : int, default 6

    Returns
    -------
    LMResult
    """
    theta = np.array(theta0, dtype=float)
    resid = residuals if residuals is not None else (lambda th: residuals_jacobian(th)[0])
    lam = float(ridge)
    if not np.isfinite(lam) or lam < 0:
        raise ValueError(f"ridge must be a finite value >= 0, got {ridge!r}")

    def total(r_, th):
        return 0.5 * float(r_ @ r_) + 0.5 * lam * float(th @ th)

    r, J = residuals_jacobian(theta)
    loss = total(r, theta)
    history = [loss]
    status = "max_iter"
    it = 0
    P = theta.shape[0]
    best_theta, best_val, n_fail = theta.copy(), (monitor(theta) if monitor is not None else np.inf), 0
    while it < max_iter:
        g = J.T @ r + lam * theta
        if float(np.max(np.abs(g))) < grad_tol:
            status = "grad_tol"
            break
        JtJ = J.T @ J
        accepted = False
        while mu <= mu_max:
            A = JtJ.copy()
            A[np.diag_indices(P)] += mu + lam
            try:
                step = scipy.linalg.solve(A, -g, assume_a="pos")
            except (np.linalg.LinAlgError, scipy.linalg.LinAlgError):
                mu *= mu_inc
                continue
            trial = theta + step
            r_trial = resid(trial)
            loss_trial = total(r_trial, trial)
            if np.isfinite(loss_trial) and loss_trial < loss:
                accepted = True
                break
            mu *= mu_inc
        if not accepted:
            status = "mu_max"
            break
        it += 1
        rel = (loss - loss_trial) / max(loss, 1e-300)
        theta = trial
        loss = loss_trial
        history.append(loss)
        mu = max(mu * mu_dec, 1e-20)
        if monitor is not None:
            val = float(monitor(theta))
            if np.isfinite(val) and val < best_val:
                best_theta, best_val, n_fail = theta.copy(), val, 0
            else:
                n_fail += 1
                if n_fail >= patience:
                    status = "early_stop"
                    break
        if rel < rel_tol:
            status = "rel_tol"
            break
        r, J = residuals_jacobian(theta)
    if monitor is not None and np.isfinite(best_val):
        theta = best_theta
        loss = total(resid(theta), theta)
    return LMResult(theta=theta, loss=loss, loss_history=np.asarray(history), n_iter=it, mu=mu, status=status)
