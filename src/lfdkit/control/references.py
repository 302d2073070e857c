"""Cartesian-to-joint reference signals: pure maths on Jacobians handed in.

The reference chain of the SEDS-on-neoDavid thesis (a master's thesis using
SEDS as the reaching motion generator of the humanoid arm neoDavid),
Sec. 5.2.1, eqs. 5.1-5.10.

A motion generator (SEDS and its analytic derivatives) gives a desired Cartesian
velocity ``xdot_d``, acceleration ``xddot_d`` and jerk ``x3_d``; with the
task Jacobian ``J (m, n)`` and its time derivatives ``J_dot``, ``J_ddot``:

* right pseudo-inverse ``J# = J^T Z^-1`` with ``Z = J J^T`` (eq. 5.2), in practice
  the damped form ``Z = J J^T + lambda I``, ``lambda = 1e-4`` (footnote 1 of Sec. 5.2.1;
  note lambda, not lambda^2);
* its derivatives (eq. 5.4-5.5) ``d(Z^-1) = -Z^-1 (J_dot J^T + J J_dot^T) Z^-1``,
  ``dd(Z^-1) = -d(Z^-1) Z' Z^-1 - Z^-1 (J_ddot J^T + 2 J_dot J_dot^T + J J_ddot^T) Z^-1 - Z^-1 Z' d(Z^-1)``,
  ``J#' = J_dot^T Z^-1 + J^T d(Z^-1)``, ``J#'' = J_ddot^T Z^-1 + 2 J_dot^T d(Z^-1) + J^T dd(Z^-1)``;
* joint references (eq. 5.1) ``qdot_d = J# xdot_d``, ``qddot_d = J# (xddot_d - J_dot qdot_d)``,
  ``q3_d = J# (x3_d - 2 J_dot qddot_d - J_ddot qdot_d)``;
* a null-space PD controller towards ``q_nominal`` (eq. 5.6-5.9) projected by
  ``N = I - J# J`` and its derivatives ``N' = -(J# J_dot + J#' J)``,
  ``N'' = -(J#'' J + 2 J#' J_dot + J# J_ddot)`` (eq. 5.3);
* a ramp-up ``psi(t) = min(1, kappa t)`` of each signal (eq. 5.10, kappa = 6, 20, 50
  for velocity, acceleration and jerk: full scale after 1/6 s, 1/20 s, 1/50 s).

Every function accepts single matrices or batches ``(..., m, n)``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lfdkit.core.validation import check_array, check_positive

__all__ = [
    "DLS_DAMPING",
    "RAMP_FACTORS",
    "SingularJacobianWarning",
    "pseudo_inverse",
    "pseudo_inverse_derivatives",
    "joint_references",
    "NullSpaceGains",
    "null_space_references",
    "null_space_projection",
    "ramp_up",
    "JointReferences",
    "cartesian_to_joint_references",
]

DLS_DAMPING = 1e-4
"""``lambda`` of the damped least-squares pseudo-inverse (SEDS-on-neoDavid thesis, Sec. 5.2.1, footnote 1)."""

RAMP_FACTORS = (6.0, 20.0, 50.0)
"""Ramp-up factors ``kappa`` for velocity, acceleration and jerk (SEDS-on-neoDavid thesis, eq. 5.10)."""

SINGULAR_COND = 1e12
"""Condition number of ``J J^T`` above which an undamped pseudo-inverse is refused."""


class SingularJacobianWarning(RuntimeWarning):
    """The Jacobian is (near) singular and the undamped pseudo-inverse was replaced by the damped one."""


def _T(A: np.ndarray) -> np.ndarray:
    return np.swapaxes(A, -1, -2)


def _check_J(J: Any) -> np.ndarray:
    J = check_array(J, "J")
    if J.ndim < 2:
        raise ValueError(f"J must have shape (..., m, n), got {J.shape}")
    if J.shape[-2] > J.shape[-1]:
        raise ValueError(
            f"J must have at most as many rows (task dims) as columns (joints) for a right pseudo-inverse, got {J.shape}"
        )
    return J


def _Zinv(J: np.ndarray, damping: float) -> tuple[np.ndarray, float]:
    m = J.shape[-2]
    check_positive(damping, "damping", strict=False)
    Z = J @ _T(J)
    if damping == 0.0:
        cond = np.linalg.cond(Z)
        if np.any(~np.isfinite(cond) | (cond > SINGULAR_COND)):
            warnings.warn(
                f"J J^T is singular or near-singular (condition number {np.max(cond):.3g} > {SINGULAR_COND:.0e}); "
                f"using the damped pseudo-inverse with lambda = {DLS_DAMPING}",
                SingularJacobianWarning,
                stacklevel=3,
            )
            damping = DLS_DAMPING
    Z = Z + damping * np.eye(m)
    return np.linalg.solve(Z, np.broadcast_to(np.eye(m), Z.shape)), damping


def pseudo_inverse(J: Any, damping: float = DLS_DAMPING) -> np.ndarray:
    """Right pseudo-inverse ``J# = J^T (J J^T + lambda I)^-1`` (SEDS-on-neoDavid thesis, eq. 5.2 and footnote 1).

    Parameters
    ----------
    J : array_like, shape (..., m, n), m <= n
    damping : float, default 1e-4
        ``lambda``; 0 gives the exact pseudo-inverse of a full-row-rank J (a
        :class:`SingularJacobianWarning` is raised and ``lambda = 1e-4`` used when
        ``J J^T`` is near singular).

    Returns
    -------
    J_pinv : ndarray, shape (..., n, m)
    """
    J = _check_J(J)
    Zi, _ = _Zinv(J, float(damping))
    return _T(J) @ Zi


def pseudo_inverse_derivatives(
    J: Any, J_dot: Any, J_ddot: Any = None, damping: float = DLS_DAMPING
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``J#``, ``J#_dot`` and ``J#_ddot`` from ``J`` and its time derivatives (SEDS-on-neoDavid thesis, eq. 5.4-5.5).

    Parameters
    ----------
    J, J_dot : array_like, shape (..., m, n)
    J_ddot : array_like, shape (..., m, n), optional
    damping : float, default 1e-4

    Returns
    -------
    J_pinv, J_pinv_dot : ndarray, shape (..., n, m)
    J_pinv_ddot : ndarray, shape (..., n, m), or None without ``J_ddot``
    """
    J = _check_J(J)
    Jd = check_array(J_dot, "J_dot", shape=J.shape)
    Zi, _ = _Zinv(J, float(damping))
    Zd = Jd @ _T(J) + J @ _T(Jd)
    dZi = -Zi @ Zd @ Zi  # (5.4a)
    Jp = _T(J) @ Zi
    Jpd = _T(Jd) @ Zi + _T(J) @ dZi  # (5.5a)
    if J_ddot is None:
        return Jp, Jpd, None
    Jdd = check_array(J_ddot, "J_ddot", shape=J.shape)
    Zdd = Jdd @ _T(J) + 2.0 * Jd @ _T(Jd) + J @ _T(Jdd)
    ddZi = -dZi @ Zd @ Zi - Zi @ Zdd @ Zi - Zi @ Zd @ dZi  # (5.4b)
    Jpdd = _T(Jdd) @ Zi + 2.0 * _T(Jd) @ dZi + _T(J) @ ddZi  # (5.5b)
    return Jp, Jpd, Jpdd


def _mv(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    return (A @ x[..., None])[..., 0]


def joint_references(
    J_pinv: Any, J_dot: Any, J_ddot: Any, xdot: Any, xddot: Any = None, x3: Any = None
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Joint velocity, acceleration and jerk references from Cartesian ones (SEDS-on-neoDavid thesis, eq. 5.1).

    Parameters
    ----------
    J_pinv : array_like, shape (..., n, m)
    J_dot, J_ddot : array_like, shape (..., m, n) (``J_ddot`` may be None without ``x3``)
    xdot : array_like, shape (..., m)
    xddot, x3 : array_like, shape (..., m), optional

    Returns
    -------
    qdot_d : ndarray (..., n)                                   (5.1a)
    qddot_d : ndarray (..., n) or None                          (5.1b)
    q3_d : ndarray (..., n) or None                             (5.1c)
    """
    Jp = check_array(J_pinv, "J_pinv")
    m = Jp.shape[-1]
    xdot = check_array(xdot, "xdot")
    if xdot.shape[-1] != m:
        raise ValueError(f"xdot must have {m} entries (the task dimension of J), got shape {xdot.shape}")
    qd = _mv(Jp, xdot)
    if xddot is None:
        return qd, None, None
    Jd = check_array(J_dot, "J_dot")
    xddot = check_array(xddot, "xddot", shape=xdot.shape)
    qdd = _mv(Jp, xddot - _mv(Jd, qd))
    if x3 is None:
        return qd, qdd, None
    Jdd = check_array(J_ddot, "J_ddot", shape=Jd.shape)
    x3 = check_array(x3, "x3", shape=xdot.shape)
    q3 = _mv(Jp, x3 - 2.0 * _mv(Jd, qdd) - _mv(Jdd, qd))
    return qd, qdd, q3


def _pattern_diag(n: int, first: float, rest: float) -> np.ndarray:
    return np.array([first if i < 4 else rest for i in range(n)])


@dataclass(frozen=True, eq=False)
class NullSpaceGains:
    """Gains of the null-space PD controller (SEDS-on-neoDavid thesis, eq. 5.6-5.9).

    The defaults are the SEDS-on-neoDavid thesis' five joints: ``K = diag(5, 5, 5, 5, 2)`` (5.7),
    ``D = diag(1, 1, 1, 1, 0.1)`` (5.8), ``q_nominal = [0, 30, 0, 30, 0] deg`` (5.9).
    :meth:`for_joints` extends the pattern (first 4 joints strong, the rest weak)
    to ``n`` joints.
    """

    K: np.ndarray = field(default_factory=lambda: np.array([5.0, 5.0, 5.0, 5.0, 2.0]))
    D: np.ndarray = field(default_factory=lambda: np.array([1.0, 1.0, 1.0, 1.0, 0.1]))
    q_nominal: np.ndarray = field(default_factory=lambda: np.deg2rad([0.0, 30.0, 0.0, 30.0, 0.0]))

    def __post_init__(self) -> None:
        K = check_array(self.K, "K", ndim=1)
        D = check_array(self.D, "D", shape=K.shape)
        qn = check_array(self.q_nominal, "q_nominal", shape=K.shape)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "D", D)
        object.__setattr__(self, "q_nominal", qn)

    @property
    def n_joints(self) -> int:
        return self.K.shape[0]

    @classmethod
    def for_joints(cls, n: int, q_nominal: Any = None) -> "NullSpaceGains":
        """The SEDS-on-neoDavid thesis' gain pattern for ``n`` joints; ``q_nominal`` defaults to its [0, 30, 0, 30, 0] deg for n = 5, else zeros."""
        if int(n) != n or n < 1:
            raise ValueError(f"n must be a positive integer, got {n!r}")
        if q_nominal is None:
            q_nominal = np.deg2rad([0.0, 30.0, 0.0, 30.0, 0.0]) if n == 5 else np.zeros(n)
        return cls(_pattern_diag(n, 5.0, 2.0), _pattern_diag(n, 1.0, 0.1), q_nominal)


def null_space_references(
    gains: NullSpaceGains, q: Any, qdot: Any, qddot: Any = None, q3: Any = None
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Null-space PD command and its derivatives (SEDS-on-neoDavid thesis, eq. 5.6).

    ``qdot_null = K (q_nominal - q) - D qdot``, ``qddot_null = -K qdot - D qddot``,
    ``q3_null = -K qddot - D q3`` (diagonal gains).

    Parameters
    ----------
    gains : NullSpaceGains
    q, qdot : array_like, shape (..., n)
    qddot, q3 : array_like, shape (..., n), optional
    """
    q = check_array(q, "q")
    n = gains.n_joints
    if q.shape[-1] != n:
        raise ValueError(f"q must have {n} entries (one per null-space gain), got shape {q.shape}")
    qdot = check_array(qdot, "qdot", shape=q.shape)
    v = gains.K * (gains.q_nominal - q) - gains.D * qdot
    if qddot is None:
        return v, None, None
    qddot = check_array(qddot, "qddot", shape=q.shape)
    a = -gains.K * qdot - gains.D * qddot
    if q3 is None:
        return v, a, None
    q3 = check_array(q3, "q3", shape=q.shape)
    return v, a, -gains.K * qddot - gains.D * q3


def null_space_projection(
    J: np.ndarray, J_dot: np.ndarray, J_ddot: np.ndarray | None, Jp: np.ndarray, Jpd: np.ndarray, Jpdd: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``N = I - J# J`` and its time derivatives ``N'``, ``N''`` (the matrices of eq. 5.3), shape (..., n, n)."""
    n = J.shape[-1]
    N = np.eye(n) - Jp @ J
    Nd = -(Jp @ J_dot + Jpd @ J)
    Ndd = None
    if J_ddot is not None and Jpdd is not None:
        Ndd = -(Jpdd @ J + 2.0 * Jpd @ J_dot + Jp @ J_ddot)
    return N, Nd, Ndd


def ramp_up(t: Any, kappa: float) -> np.ndarray:
    """Ramp-up factor ``psi(t) = min(1, kappa t)`` for ``t >= 0`` (SEDS-on-neoDavid thesis, eq. 5.10, ``psi(0) = 0``).

    Parameters
    ----------
    t : float or array_like
        Time since the start of the motion, seconds.
    kappa : float
        6, 20 and 50 for velocity, acceleration and jerk in the SEDS-on-neoDavid thesis (:data:`RAMP_FACTORS`).
    """
    check_positive(kappa, "kappa")
    t = np.asarray(t, dtype=float)
    return np.clip(kappa * t, 0.0, 1.0)


@dataclass(frozen=True)
class JointReferences:
    """Joint reference signals (..., n): velocity, acceleration and jerk (zeros where not requested)."""

    qdot: np.ndarray
    qddot: np.ndarray
    q3: np.ndarray


def cartesian_to_joint_references(
    J: Any,
    J_dot: Any,
    J_ddot: Any,
    xdot: Any,
    xddot: Any = None,
    x3: Any = None,
    q: Any = None,
    qdot: Any = None,
    qddot: Any = None,
    q3: Any = None,
    gains: NullSpaceGains | None = None,
    damping: float = DLS_DAMPING,
    t: float | None = None,
    ramp: tuple[float, float, float] | None = RAMP_FACTORS,
    null_state: str = "reference",
) -> JointReferences:
    """The whole reference chain of the SEDS-on-neoDavid thesis, Sec. 5.2.1: eq. 5.1 + null space 5.3/5.6 + ramp-up 5.10.

    Parameters
    ----------
    J, J_dot, J_ddot : array_like, shape (m, n)
        Task Jacobian and its time derivatives at the current state.
    xdot, xddot, x3 : array_like, shape (m,)
        Desired Cartesian velocity, acceleration, jerk (``xddot`` / ``x3`` None: not used,
        the corresponding joint references are zero -- the velocity-only set-up of its Sec. 5.3.2).
    q, qdot, qddot, q3 : array_like, shape (n,)
        Measured joint state for the null-space PD (``gains``); ``qddot`` / ``q3``
        default to zero.
    gains : NullSpaceGains, optional
        None: no null-space term.
    damping : float, default 1e-4
    t : float, optional
        Time since the start; with ``ramp`` every signal is scaled by :func:`ramp_up`.
    ramp : (kappa_v, kappa_a, kappa_j) or None
    null_state : {"reference", "measured"}
        What ``qddot`` and ``q3`` are in the null-space derivatives (5.6b-c).
        ``"measured"``: the given measured values -- in closed loop this is an
        algebraic loop of gain ``-N D`` (with the thesis' ``D = 1`` on the edge of
        stability once delayed).  ``"reference"`` (default): the joint references
        themselves (the arm is taken to follow them), which makes (5.3b-c) linear
        equations ``(I + N D) y = ...`` solved exactly.

    Returns
    -------
    JointReferences
    """
    J = _check_J(J)
    if J.ndim != 2:
        raise ValueError(f"J must have shape (m, n) here, got {J.shape}")
    n = J.shape[-1]
    Jd = check_array(J_dot, "J_dot", shape=J.shape)
    want_a, want_j = xddot is not None, x3 is not None and xddot is not None
    Jdd = check_array(J_ddot, "J_ddot", shape=J.shape) if want_j else None
    Jp, Jpd, Jpdd = pseudo_inverse_derivatives(J, Jd, Jdd, damping)
    qd_d, qdd_d, q3_d = joint_references(Jp, Jd, Jdd, xdot, xddot, x3 if want_j else None)
    qdd_d = np.zeros(n) if qdd_d is None else qdd_d
    q3_d = np.zeros(n) if q3_d is None else q3_d
    if gains is not None:
        if gains.n_joints != n:
            raise ValueError(f"null-space gains are for {gains.n_joints} joints, J has {n} columns")
        if q is None or qdot is None:
            raise ValueError("the null-space term needs the measured q and qdot")
        if null_state not in ("reference", "measured"):
            raise ValueError(f"null_state must be 'reference' or 'measured', got {null_state!r}")
        q = check_array(q, "q", shape=(n,))
        qdot = check_array(qdot, "qdot", shape=(n,))
        vn = gains.K * (gains.q_nominal - q) - gains.D * qdot  # (5.6a)
        N, Nd, Ndd = null_space_projection(J, Jd, Jdd, Jp, Jpd, Jpdd)
        qd_d = qd_d + N @ vn  # (5.3a)
        if null_state == "reference":
            # qddot and q3 in (5.6b-c) are the references being computed: (I + N D) y = rhs
            G = np.eye(n) + N * gains.D
        if want_a:
            if null_state == "measured":
                qdd_m = np.zeros(n) if qddot is None else check_array(qddot, "qddot", shape=(n,))
                an = -gains.K * qdot - gains.D * qdd_m  # (5.6b)
                qdd_d = qdd_d + N @ an + Nd @ vn  # (5.3b)
            else:
                qdd_d = np.linalg.solve(G, qdd_d + N @ (-gains.K * qdot) + Nd @ vn)
                an = -gains.K * qdot - gains.D * qdd_d
                qdd_m = qdd_d
        if want_j:
            if null_state == "measured":
                q3_m = np.zeros(n) if q3 is None else check_array(q3, "q3", shape=(n,))
                jn = -gains.K * qdd_m - gains.D * q3_m  # (5.6c)
                q3_d = q3_d + N @ jn + 2.0 * Nd @ an + Ndd @ vn  # (5.3c)
            else:
                q3_d = np.linalg.solve(G, q3_d + N @ (-gains.K * qdd_m) + 2.0 * Nd @ an + Ndd @ vn)
    if ramp is not None and t is not None:
        kv, ka, kj = ramp
        qd_d = qd_d * ramp_up(t, kv)
        qdd_d = qdd_d * ramp_up(t, ka)
        q3_d = q3_d * ramp_up(t, kj)
    return JointReferences(qd_d, qdd_d, q3_d)
