"""Kinematic helpers on Jacobians handed in: pure maths, no robot model imported.

Used to run the minimal intervention controller in joint space (Calinon et al. 2014,
Sec. II-C, last paragraph, and Sec. III): a task-space reference is mapped to joint
space by damped least-squares inverse kinematics, and the task precision
``Q_x = Sigma_hat^-1`` is pulled back through the Jacobian,
``Q_q = J^T Q_x J`` (the quadratic tracking cost of eq. 5 to first order).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from lfdkit.core.validation import check_array, check_positive

__all__ = [
    "damped_pinv",
    "pullback_precision",
    "pushforward_covariance",
    "task_to_joint_acceleration",
    "skew",
    "pan_tilt_jacobian",
    "track_task_reference",
]


def damped_pinv(J: np.ndarray, damping: float = 1e-3) -> np.ndarray:
    """Damped least-squares pseudo-inverse ``J^T (J J^T + lambda^2 I)^-1``.

    Parameters
    ----------
    J : ndarray, shape (..., m, n)
    damping : float
        ``lambda`` (>= 0); zero gives the Moore-Penrose inverse of a full-row-rank J.

    Returns
    -------
    J_pinv : ndarray, shape (..., n, m)
    """
    J = np.asarray(J, dtype=float)
    m = J.shape[-2]
    lam2 = float(damping) ** 2
    G = J @ np.swapaxes(J, -1, -2) + lam2 * np.eye(m)
    return np.swapaxes(np.linalg.solve(G, J), -1, -2)


def pullback_precision(J: np.ndarray, Q_task: np.ndarray, reg: float = 0.0) -> np.ndarray:
    """Joint-space weight ``J^T Q_x J + reg I`` of a task-space quadratic cost.

    Parameters
    ----------
    J : ndarray, shape (..., m, n)
    Q_task : ndarray, shape (..., m, m)
    reg : float
        Added to the diagonal so the joint-space weight is definite (the
        redundant joint directions then get a small, not zero, precision).

    Returns
    -------
    Q_joint : ndarray, shape (..., n, n)
    """
    Qq = np.swapaxes(J, -1, -2) @ Q_task @ J
    Qq = 0.5 * (Qq + np.swapaxes(Qq, -1, -2))
    if reg:
        n = Qq.shape[-1]
        Qq = Qq + float(reg) * np.eye(n)
    return Qq


def pushforward_covariance(J_pinv: np.ndarray, cov_task: np.ndarray) -> np.ndarray:
    """Joint-space covariance ``J^+ Sigma_x J^+T`` of a task-space covariance."""
    out = J_pinv @ cov_task @ np.swapaxes(J_pinv, -1, -2)
    return 0.5 * (out + np.swapaxes(out, -1, -2))


def task_to_joint_acceleration(
    J: np.ndarray, xddot: np.ndarray, jdot_qdot: np.ndarray | None = None, damping: float = 1e-3
) -> np.ndarray:
    """``qddot = J^+ (xddot - Jdot qdot)`` with the damped pseudo-inverse.

    Parameters
    ----------
    J : ndarray, shape (m, n)
    xddot : ndarray, shape (m,)
    jdot_qdot : ndarray, shape (m,), optional
    damping : float

    Returns
    -------
    qddot : ndarray, shape (n,)
    """
    rhs = xddot if jdot_qdot is None else xddot - jdot_qdot
    return damped_pinv(J, damping) @ rhs


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix ``[v]_x`` (..., 3, 3) with ``[v]_x w = v x w``."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def pan_tilt_jacobian(u: np.ndarray) -> np.ndarray:
    """Derivative of ``(pan, tilt)`` with respect to the direction ``u`` (..., 2, 3).

    For the convention of :func:`lfdkit.tpgmm.frames.pan_tilt_from_direction`:
    ``pan = atan2(-u_y, rho)``, ``tilt = atan2(u_x, u_z)``, ``rho = sqrt(u_x^2 + u_z^2)``.
    Compose with ``udot = omega x u`` (``-[u]_x J_omega``) to get the pan-tilt
    rows of a task Jacobian.
    """
    u = np.asarray(u, dtype=float)
    ux, uy, uz = u[..., 0], u[..., 1], u[..., 2]
    rho2 = ux * ux + uz * uz
    rho = np.sqrt(rho2)
    n2 = rho2 + uy * uy
    out = np.zeros(u.shape[:-1] + (2, 3))
    out[..., 0, 0] = uy * ux / (rho * n2)
    out[..., 0, 1] = -rho / n2
    out[..., 0, 2] = uy * uz / (rho * n2)
    out[..., 1, 0] = uz / rho2
    out[..., 1, 2] = -ux / rho2
    return out


def track_task_reference(
    task_fn: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    x_ref: Any,
    q0: Any,
    damping: float = 1e-2,
    n_iter: int = 3,
    q_rest: Any | None = None,
    null_gain: float = 0.0,
    first_iter: int = 50,
) -> np.ndarray:
    """Joint reference for a task-space reference by damped least-squares IK, step after step.

    At each step the previous solution is refined by ``n_iter`` Newton steps
    ``q += J^+ (x_ref - x(q)) + (I - J^+ J) null_gain (q_rest - q)``
    (``first_iter`` steps for the first point).

    Parameters
    ----------
    task_fn : callable
        ``q (n,) -> (x (m,), J (m, n))``: task coordinates and their Jacobian.
    x_ref : array_like, shape (T, m)
    q0 : array_like, shape (n,)
        Initial guess for the first point.
    damping : float
    n_iter, first_iter : int
    q_rest : array_like, shape (n,), optional
        Rest posture pulled towards in the null space (default ``q0``).
    null_gain : float

    Returns
    -------
    q_ref : ndarray, shape (T, n)
    """
    x_ref = check_array(x_ref, "x_ref", ndim=2)
    q = check_array(q0, "q0", ndim=1).copy()
    q_rest = q.copy() if q_rest is None else check_array(q_rest, "q_rest", shape=q.shape)
    check_positive(damping, "damping", strict=False)
    out = np.empty((x_ref.shape[0], q.shape[0]))
    eye = np.eye(q.shape[0])
    for n, target in enumerate(x_ref):
        for _ in range(first_iter if n == 0 else n_iter):
            x, J = task_fn(q)
            Jp = damped_pinv(J, damping)
            q = q + Jp @ (target - x)
            if null_gain:
                q = q + (eye - Jp @ J) @ (null_gain * (q_rest - q))
        out[n] = q
    return out
