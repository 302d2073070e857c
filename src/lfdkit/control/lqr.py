"""Linear quadratic regulators for minimal intervention control (seed 002 §II-C, eqs. 4-6).

The controlled system is a double integrator per dimension, state
``s = [x, xdot]`` (2d), command ``u = xddot`` (d); with step ``dt`` and a
zero-order hold it is exactly

    s_{n+1} = A s_n + B u_n,   A = [[I, dt I], [0, I]],   B = [[dt^2/2 I], [dt I]].

Tracking a reference ``x_hat_n`` with the cost of eq. (5),
``sum_n (x_hat_n - x_n)^T Q_n (x_hat_n - x_n) + u_n^T R u_n``, is solved on the
error state ``e = s - [x_hat; 0]``; the feedback ``u = -K e`` with
``K = [K^P, K^V]`` is the spring-damper law of eq. (4),
``u = K^P (x_hat - x) - K^V xdot``.

* :func:`finite_horizon_lqr`: backward Riccati recursion with time-varying
  ``Q_n`` and a final value (zero final feedback by default), eq. (5);
* :func:`infinite_horizon_gain`: the stationary gain of the current ``Q_n``
  from the algebraic Riccati equation (discrete via scipy's
  ``solve_discrete_are``, or continuous in closed form), eq. (6);
* :func:`pd_gains`: the constant-gain baseline of §III (``K^P = 100 I``,
  damping ratio ``1/sqrt(2)``).

Conventions of the finite-horizon problem: ``T`` steps, states ``s_0..s_T``,
commands ``u_0..u_{T-1}``, cost
``sum_{n<T} s_n^T Q_n s_n + u_n^T R u_n + s_T^T P_T s_T`` whose optimum from
step ``n`` is ``s_n^T P_n s_n``.

**Tracking a moving reference** (the choice made for the minimal intervention
controller, documented here once).  Eq. (5) penalises ``x_hat_n - x_n`` for a
reference that moves; regulating the error state ``[x - x_hat_n, xdot]`` as if
``x_hat`` were still (eq. 4 read literally) makes the tracked system lag and cut
corners.  The library therefore tracks the full reference state
``s*_n = [x_hat_n; xdot_hat_n]`` (``xdot_hat`` by differentiating ``x_hat``):

* finite horizon (:func:`finite_horizon_tracking_lqr`,
  :func:`double_integrator_tracking_lqr`): the exact minimiser of eq. (5) for
  the time-varying ``x_hat``, by the standard affine backward recursion
  ``V_n(s) = s^T P_n s - 2 s^T p_n + c_n``,
  ``p_n = Q_n s*_n + (A - B K_n)^T p_{n+1}``, ``k_n = S_n^-1 B^T p_{n+1}``; the
  command ``u_n = -K_n s_n + k_n`` is written in the form of eq. (4),
  ``u = K^P (x_hat - x) + K^V (xdot_hat - xdot) + u_ff`` with the feed-forward
  ``u_ff = k - K s*``;
* infinite horizon (eq. 6): the stationary gains of ``Q_n`` act on the error to
  the reference state, ``u = K^P (x_hat - x) + K^V (xdot_hat - xdot)``, i.e.
  eq. (6) solved in error coordinates for a target point moving at the
  reference velocity (no feed-forward: the controller does not know how the
  reference will change, as the seed describes);
* the constant-gain baseline uses the same law with ``K^P = 100 I``.

``reference="position"`` in :func:`tracking_law` gives eq. (4) read literally
(``xdot_hat = 0``, no feed-forward) for comparison.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from lfdkit.core.validation import check_array, check_positive

__all__ = [
    "double_integrator",
    "check_weight_matrix",
    "precision_from_covariance",
    "position_cost",
    "stiffness_matched_R",
    "LQRSolution",
    "finite_horizon_lqr",
    "TrackingLQRSolution",
    "finite_horizon_tracking_lqr",
    "double_integrator_tracking_lqr",
    "infinite_horizon_gain",
    "infinite_horizon_gains",
    "double_integrator_care_gain",
    "double_integrator_dare_gain",
    "pd_gains",
    "split_gains",
    "tracking_gains",
    "TrackingLaw",
    "tracking_law",
    "reference_velocity",
    "TrackingResult",
    "simulate_tracking",
    "simulate_law",
    "cumulated_acceleration_jerk",
    "quadratic_cost",
    "infinite_horizon_preview",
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
    constant-gain baseline (``K^P = k I``, seed 002 §III: ``k = 100``) at the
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
    """Backward Riccati recursion with time-varying state weights (seed 002 eq. 5).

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
    from lfdkit.control._lqr_kernels import di_tracking_riccati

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


def infinite_horizon_gain(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, discrete: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Stationary LQR gain for a constant ``Q`` (seed 002 eq. 6).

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
    (compiled, :func:`lfdkit.control._lqr_kernels.scalar_di_dare`).  Equals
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
    from lfdkit.control._lqr_kernels import di_dare_gains_batch

    Q_pos = np.asarray(Q_pos, dtype=float)
    r_half, r_mhalf = _sqrt_factors(np.asarray(R, dtype=float))
    KP, KV = di_dare_gains_batch(np.ascontiguousarray(Q_pos[None]), r_half, r_mhalf, float(dt))
    return KP[0], KV[0]


def _sqrt_factors(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``R^{1/2}`` and ``R^{-1/2}`` of a symmetric positive definite matrix."""
    wr, vr = np.linalg.eigh(R)
    return np.ascontiguousarray((vr * np.sqrt(wr)) @ vr.T), np.ascontiguousarray((vr / np.sqrt(wr)) @ vr.T)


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
        from lfdkit.control._lqr_kernels import di_dare_gains_batch

        r_half, r_mhalf = _sqrt_factors(R)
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


def pd_gains(n_dims: int, stiffness: float = 100.0, damping_ratio: float = 1.0 / np.sqrt(2.0)) -> tuple[np.ndarray, np.ndarray]:
    """Constant diagonal gains of the §III baseline: ``K^P = k I``, ``K^V = 2 zeta sqrt(k) I``."""
    k = check_positive(stiffness, "stiffness")
    z = check_positive(damping_ratio, "damping_ratio")
    eye = np.eye(int(n_dims))
    return k * eye, 2.0 * z * np.sqrt(k) * eye


def split_gains(K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``K = [K^P, K^V]`` (..., d, 2d) -> stiffness and damping (..., d, d) of eq. (4)."""
    d = K.shape[-2]
    return K[..., :d], K[..., d:]


def tracking_gains(
    cov: Any,
    dt: float,
    controller: str = "lqr-finite",
    R: Any = 1.0,
    stiffness: float = 100.0,
    damping_ratio: float = 1.0 / np.sqrt(2.0),
    max_condition: float = 1e8,
    infinite_method: str = "discrete",
) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and damping along a flow tube ``Sigma_hat_n`` for one of the three controllers.

    Parameters
    ----------
    cov : array_like, shape (T, d, d)
        Reference covariances; ``Q_n = Sigma_hat_n^-1`` (regularised, with a warning, when singular).
    dt : float
    controller : {"lqr-finite", "lqr-infinite", "pd"}
    R : array_like or float
        Command weight (positive definite); seed 002 uses ``R = I``.
    stiffness, damping_ratio : float
        Of the constant-gain baseline.
    max_condition : float
        See :func:`precision_from_covariance`.
    infinite_method : {"discrete", "scipy", "continuous"}

    Returns
    -------
    KP, KV : ndarray, shape (T, d, d)
    """
    cov = check_array(cov, "cov", ndim=3)
    T, d, _ = cov.shape
    if controller == "pd":
        kp, kv = pd_gains(d, stiffness, damping_ratio)
        return np.broadcast_to(kp, (T, d, d)).copy(), np.broadcast_to(kv, (T, d, d)).copy()
    if controller not in ("lqr-finite", "lqr-infinite"):
        raise ValueError(f"controller must be 'lqr-finite', 'lqr-infinite' or 'pd', got {controller!r}")
    R = check_weight_matrix(R, d, "R")
    Q = precision_from_covariance(cov, max_condition, "reference covariance")
    if controller == "lqr-infinite":
        return infinite_horizon_gains(Q, R, dt, infinite_method)
    KP, KV, _ = double_integrator_tracking_lqr(Q, R, check_positive(dt, "dt"), check=False)
    return KP, KV


def reference_velocity(x_ref: Any, dt: float) -> np.ndarray:
    """``xdot_hat_n`` of a sampled reference by central differences (one-sided at the ends), shape (T, d)."""
    x_ref = check_array(x_ref, "x_ref", ndim=2)
    if x_ref.shape[0] < 2:
        return np.zeros_like(x_ref)
    return np.gradient(x_ref, float(dt), axis=0)


@dataclass(frozen=True, eq=False)
class TrackingLaw:
    """The control law of eq. (4) with a reference state and feed-forward, along ``T`` steps.

    ``u_n = KP_n (x_ref_n - x_n) + KV_n (xdot_ref_n - xdot_n) + u_ff_n``.

    Attributes
    ----------
    KP, KV : ndarray, shape (T, d, d)
        Stiffness and damping.
    x_ref, xdot_ref : ndarray, shape (T, d)
        Reference state (``xdot_ref = 0`` for eq. 4 read literally).
    u_ff : ndarray, shape (T, d)
        Feed-forward acceleration (non-zero only for the finite-horizon LQR).
    controller : str
    """

    KP: np.ndarray
    KV: np.ndarray
    x_ref: np.ndarray
    xdot_ref: np.ndarray
    u_ff: np.ndarray
    controller: str

    def command(self, n: int, x: np.ndarray, xdot: np.ndarray) -> np.ndarray:
        """Acceleration command (d,) at step ``n`` for the state ``(x, xdot)``."""
        return self.KP[n] @ (self.x_ref[n] - x) + self.KV[n] @ (self.xdot_ref[n] - xdot) + self.u_ff[n]


def tracking_law(
    x_ref: Any,
    dt: float,
    cov: Any | None = None,
    Q: Any | None = None,
    controller: str = "lqr-finite",
    R: Any = 1.0,
    stiffness: float = 100.0,
    damping_ratio: float = 1.0 / np.sqrt(2.0),
    max_condition: float = 1e8,
    reference: str = "velocity",
    xdot_ref: Any | None = None,
) -> TrackingLaw:
    """Controller tracking a flow tube ``N(x_hat_n, Sigma_hat_n)`` (eqs. 4-6; see the module doc).

    Parameters
    ----------
    x_ref : array_like, shape (T, d)
        ``x_hat_n``.
    dt : float
        Control period.
    cov : array_like, shape (T, d, d), optional
        ``Sigma_hat_n``; ``Q_n = Sigma_hat_n^-1`` (regularised when singular).
    Q : array_like, shape (T, d, d), optional
        The precision weights directly (e.g. pulled back to joint space); give
        exactly one of ``cov`` and ``Q`` for the LQRs (neither is needed for "pd").
    controller : {"lqr-finite", "lqr-infinite", "pd"}
    R : array_like or float
        Command weight, positive definite.
    stiffness, damping_ratio : float
        Of the constant-gain baseline (seed 002 §III: 100, 1/sqrt(2)).
    max_condition : float
    reference : {"velocity", "position"}
        ``"velocity"`` (default): track ``[x_hat; xdot_hat]``, with the exact
        feed-forward of eq. (5) for the finite-horizon LQR; ``"position"``:
        eq. (4) literally, ``xdot_hat = 0`` and no feed-forward.
    xdot_ref : array_like, shape (T, d), optional
        Reference velocity (default: :func:`reference_velocity` of ``x_ref``).

    Returns
    -------
    TrackingLaw
    """
    x_ref = check_array(x_ref, "x_ref", ndim=2)
    T, d = x_ref.shape
    dt = check_positive(dt, "dt")
    if controller not in ("lqr-finite", "lqr-infinite", "pd"):
        raise ValueError(f"controller must be 'lqr-finite', 'lqr-infinite' or 'pd', got {controller!r}")
    if reference not in ("velocity", "position"):
        raise ValueError(f"reference must be 'velocity' or 'position', got {reference!r}")
    if reference == "position":
        v_ref = np.zeros_like(x_ref)
    else:
        v_ref = reference_velocity(x_ref, dt) if xdot_ref is None else check_array(xdot_ref, "xdot_ref", shape=(T, d))
    u_ff = np.zeros_like(x_ref)
    if controller == "pd":
        kp, kv = pd_gains(d, stiffness, damping_ratio)
        KP, KV = np.broadcast_to(kp, (T, d, d)).copy(), np.broadcast_to(kv, (T, d, d)).copy()
        return TrackingLaw(KP, KV, x_ref, v_ref, u_ff, controller)
    if (cov is None) == (Q is None):
        raise ValueError("give exactly one of cov (reference covariances) and Q (precision weights) for an LQR")
    if Q is None:
        Q = precision_from_covariance(check_array(cov, "cov", shape=(T, d, d)), max_condition, "reference covariance")
    else:
        Q = check_array(Q, "Q", shape=(T, d, d))
    R = check_weight_matrix(R, d, "R")
    if controller == "lqr-infinite":
        KP, KV = infinite_horizon_gains(Q, R, dt)
        return TrackingLaw(KP, KV, x_ref, v_ref, u_ff, controller)
    if reference == "position":
        KP, KV, _ = double_integrator_tracking_lqr(Q, R, dt, check=False)
        return TrackingLaw(KP, KV, x_ref, v_ref, u_ff, controller)
    KP, KV, k = double_integrator_tracking_lqr(Q, R, dt, x_ref=x_ref, check=False)
    # u = -KP x - KV xdot + k = KP (x_hat - x) + KV (xdot_hat - xdot) + (k - KP x_hat - KV xdot_hat)
    u_ff = k - np.einsum("tij,tj->ti", KP, x_ref) - np.einsum("tij,tj->ti", KV, v_ref)
    return TrackingLaw(KP, KV, x_ref, v_ref, u_ff, controller)


@dataclass(frozen=True, eq=False)
class TrackingResult:
    """A simulated double-integrator tracking run.

    Attributes
    ----------
    x, xdot : ndarray, shape (T + 1, d)
        Positions and velocities at steps 0..T.
    u : ndarray, shape (T, d)
        Commands (accelerations) of eq. (4) at steps 0..T-1.
    """

    x: np.ndarray
    xdot: np.ndarray
    u: np.ndarray


def simulate_tracking(
    x_ref: Any,
    KP: Any,
    KV: Any,
    dt: float,
    x0: Any | None = None,
    xdot0: Any | None = None,
    xdot_ref: Any | None = None,
    u_ff: Any | None = None,
) -> TrackingResult:
    """Simulate ``u_n = K^P_n (x_hat_n - x_n) + K^V_n (xdot_hat_n - xdot_n) + u_ff_n`` on the exact double integrator.

    With ``xdot_ref`` and ``u_ff`` left out this is eq. (4) as written,
    ``u_n = K^P_n (x_hat_n - x_n) - K^V_n xdot_n``.

    Parameters
    ----------
    x_ref : array_like, shape (T, d)
    KP, KV : array_like, shape (T, d, d) or (d, d)
    dt : float
    x0, xdot0 : array_like, shape (d,), optional
        Initial state (default: ``x_ref[0]`` at rest).
    xdot_ref : array_like, shape (T, d), optional
        Reference velocities (zero by default).
    u_ff : array_like, shape (T, d), optional
        Feed-forward accelerations (zero by default).

    Returns
    -------
    TrackingResult
    """
    x_ref = check_array(x_ref, "x_ref", ndim=2)
    T, d = x_ref.shape
    KP = np.broadcast_to(check_array(KP, "KP"), (T, d, d))
    KV = np.broadcast_to(check_array(KV, "KV"), (T, d, d))
    dt = check_positive(dt, "dt")
    v_ref = np.zeros((T, d)) if xdot_ref is None else check_array(xdot_ref, "xdot_ref", shape=(T, d))
    ff = np.zeros((T, d)) if u_ff is None else check_array(u_ff, "u_ff", shape=(T, d))
    x = np.empty((T + 1, d))
    v = np.empty((T + 1, d))
    u = np.empty((T, d))
    x[0] = x_ref[0] if x0 is None else check_array(x0, "x0", shape=(d,))
    v[0] = 0.0 if xdot0 is None else check_array(xdot0, "xdot0", shape=(d,))
    for n in range(T):
        un = KP[n] @ (x_ref[n] - x[n]) + KV[n] @ (v_ref[n] - v[n]) + ff[n]
        u[n] = un
        x[n + 1] = x[n] + dt * v[n] + 0.5 * dt * dt * un
        v[n + 1] = v[n] + dt * un
    return TrackingResult(x, v, u)


def simulate_law(law: TrackingLaw, dt: float, x0: Any | None = None, xdot0: Any | None = None) -> TrackingResult:
    """:func:`simulate_tracking` of a :class:`TrackingLaw`."""
    return simulate_tracking(law.x_ref, law.KP, law.KV, dt, x0, xdot0, law.xdot_ref, law.u_ff)


def cumulated_acceleration_jerk(u: Any, dt: float) -> tuple[float, float]:
    """Cumulated acceleration ``sum_n ||u_n|| dt`` and jerk ``sum_n ||(u_{n+1} - u_n) / dt|| dt`` (seed 002 Fig. 4).

    Parameters
    ----------
    u : array_like, shape (T, d)
        Accelerations (commands) at the control steps.
    dt : float

    Returns
    -------
    acc, jerk : float
    """
    u = check_array(u, "u", ndim=2)
    dt = check_positive(dt, "dt")
    acc = float(np.linalg.norm(u, axis=1).sum() * dt)
    jerk = float(np.linalg.norm(np.diff(u, axis=0), axis=1).sum()) if u.shape[0] > 1 else 0.0
    return acc, jerk


def quadratic_cost(s: np.ndarray, u: np.ndarray, Q: np.ndarray, R: np.ndarray, P_final: np.ndarray | None = None) -> float:
    """``sum_{n<T} s_n^T Q_n s_n + u_n^T R u_n + s_T^T P_final s_T`` for states (T+1, n) and commands (T, m)."""
    c = float(np.einsum("ti,tij,tj->", s[:-1], Q, s[:-1]) + np.einsum("ti,ij,tj->", u, R, u))
    if P_final is not None:
        c += float(s[-1] @ P_final @ s[-1])
    return c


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
    from lfdkit.control._lqr_kernels import di_tracking_riccati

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
