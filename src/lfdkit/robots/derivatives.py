"""Time derivatives of the geometric Jacobian of a D-H chain: ``J_dot(q, qdot)`` and ``J_ddot(q, qdot, qddot)``.

The geometric Jacobian of a revolute chain has the columns

    J_i = [ z_i x (p - o_i) ;  z_i ]

with ``z_i`` the axis and ``o_i`` a point on the axis of joint ``i`` and ``p`` the
tool point, all in the base frame (:meth:`lfdkit.robots.DHChain.jacobian`).
Differentiating along a joint trajectory only needs the velocities and
accelerations of these vectors, which are propagated along the chain (the
Cartesian-to-joint layer of the SEDS-on-neoDavid thesis needs ``J_dot`` and
``J_ddot`` for ``qddot = J^+ (xddot - J_dot qdot)`` and the joint jerk):

* the frame that carries ``z_i`` turns with ``w_i = sum_{k<i} z_k qdot_k``, so
  ``z_i' = w_i x z_i`` and ``z_i'' = w_i' x z_i + w_i x z_i'`` with
  ``w_i' = sum_{k<i} (z_k' qdot_k + z_k qddot_k)``;
* a point ``r`` moved by the joints ``k`` in its mask has
  ``r' = sum_k z_k x (r - o_k) qdot_k`` and
  ``r'' = sum_k [z_k' x (r - o_k) + z_k x (r' - o_k')] qdot_k + z_k x (r - o_k) qddot_k``;
* then ``J_i' = [z_i' x (p - o_i) + z_i x (p' - o_i') ; z_i']`` and
  ``J_i'' = [z_i'' x (p - o_i) + 2 z_i' x (p' - o_i') + z_i x (p'' - o_i'') ; z_i'']``.

The sums over ``k < i`` are strictly lower-triangular masks, so every quantity
is one vectorised expression over a batch of configurations ``(..., n)``.  The
same formulas hold for the standard and the modified convention (a joint's own
rotation leaves its axis and its axis point unchanged).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lfdkit.core.validation import check_array
from lfdkit.robots.dh import DHChain

__all__ = [
    "ChainKinematics",
    "select_rows",
    "axes_and_points",
    "jacobian_derivatives",
    "jacobian_dot",
    "jacobian_ddot",
    "chain_kinematics",
]

_ROWS = {"full": slice(0, 6), "position": slice(0, 3), "orientation": slice(3, 6)}


def select_rows(rows: Any) -> slice | np.ndarray:
    """Rows of the 6 x n Jacobian to keep: ``"full"``, ``"position"``, ``"orientation"`` or indices in 0..5."""
    if isinstance(rows, str):
        if rows not in _ROWS:
            raise ValueError(f"rows must be one of {sorted(_ROWS)} or a list of indices in 0..5, got {rows!r}")
        return _ROWS[rows]
    idx = np.asarray(rows)
    if idx.ndim != 1 or idx.size == 0 or not np.issubdtype(idx.dtype, np.integer) or idx.min() < 0 or idx.max() > 5:
        raise ValueError(f"rows must be a non-empty list of integers in 0..5, got {rows!r}")
    return idx


@dataclass(frozen=True)
class ChainKinematics:
    """Kinematic state of a chain at one or many configurations (one FK pass).

    Attributes
    ----------
    pose : ndarray, shape (..., 4, 4)
        Tool pose in the world.
    J : ndarray, shape (..., m, n)
        Geometric Jacobian (selected rows).
    J_dot : ndarray, shape (..., m, n) or None
    J_ddot : ndarray, shape (..., m, n) or None
    """

    pose: np.ndarray
    J: np.ndarray
    J_dot: np.ndarray | None = None
    J_ddot: np.ndarray | None = None

    @property
    def position(self) -> np.ndarray:
        """Tool position, shape (..., 3)."""
        return self.pose[..., :3, 3]


def axes_and_points(chain: DHChain, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Joint axes ``z (..., n, 3)``, axis points ``o (..., n, 3)``, tool point ``p (..., 3)`` and tool pose.

    One call of :meth:`DHChain.link_transforms`; the axis of joint ``i`` is the z
    axis of frame ``i - 1`` (standard) or of frame ``i`` (modified).
    """
    Ts = chain.link_transforms(q)
    n = chain.n_joints
    frames = Ts[..., 0:n, :, :] if chain.convention == "standard" else Ts[..., 1 : n + 1, :, :]
    return frames[..., :3, 2], frames[..., :3, 3], Ts[..., -1, :3, 3], Ts[..., -1, :, :]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` over the last axis (broadcasting); much cheaper than ``np.cross`` on small arrays."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _strict_lower(n: int) -> np.ndarray:
    return np.tril(np.ones((n, n)), -1)  # M[i, k] = 1 for k < i


def _derivs(z: np.ndarray, o: np.ndarray, p: np.ndarray, qd: np.ndarray, qdd: np.ndarray | None):
    """Core propagation; see the module docstring.  Returns (J, J_dot, J_ddot) all (..., 6, n)."""
    n = z.shape[-2]
    L = _strict_lower(n)
    # points: the n axis points then the tool point; mask of the joints that move each one
    P = np.concatenate([o, p[..., None, :]], axis=-2)  # (..., n+1, 3)
    M = np.vstack([L, np.ones((1, n))])  # (n+1, n)
    zq = z * qd[..., :, None]  # z_k qdot_k, (..., n, 3)
    w = np.einsum("ik,...kd->...id", L, zq)  # angular velocity of the frame carrying z_i
    zd = _cross(w, z)
    R = P[..., None, :, :] - o[..., :, None, :]  # R[k, j] = P_j - o_k, (..., n, n+1, 3)
    C = _cross(z[..., :, None, :], R)  # z_k x (P_j - o_k)
    Pd = np.einsum("jk,...kjd,...k->...jd", M, C, qd)  # (..., n+1, 3)
    od, pd = Pd[..., :n, :], Pd[..., n, :]
    r = p[..., None, :] - o  # (..., n, 3)
    rd = pd[..., None, :] - od
    J = np.concatenate([np.swapaxes(_cross(z, r), -1, -2), np.swapaxes(z, -1, -2)], axis=-2)
    Jv_dot = _cross(zd, r) + _cross(z, rd)
    J_dot = np.concatenate([np.swapaxes(Jv_dot, -1, -2), np.swapaxes(zd, -1, -2)], axis=-2)
    if qdd is None:
        return J, J_dot, None
    wd = np.einsum("ik,...kd->...id", L, zd * qd[..., :, None] + z * qdd[..., :, None])
    zdd = _cross(wd, z) + _cross(w, zd)
    Rd = Pd[..., None, :, :] - od[..., :, None, :]  # P_j' - o_k'
    term = (_cross(zd[..., :, None, :], R) + _cross(z[..., :, None, :], Rd)) * qd[..., :, None, None]
    term = term + C * qdd[..., :, None, None]
    Pdd = np.einsum("jk,...kjd->...jd", M, term)
    odd, pdd = Pdd[..., :n, :], Pdd[..., n, :]
    rdd = pdd[..., None, :] - odd
    Jv_ddot = _cross(zdd, r) + 2.0 * _cross(zd, rd) + _cross(z, rdd)
    J_ddot = np.concatenate([np.swapaxes(Jv_ddot, -1, -2), np.swapaxes(zdd, -1, -2)], axis=-2)
    return J, J_dot, J_ddot


def _check_like(x: Any, name: str, q: np.ndarray) -> np.ndarray:
    x = check_array(x, name)
    if x.shape != q.shape:
        raise ValueError(f"{name} must have the shape of q {q.shape}, got {x.shape}")
    return x


def chain_kinematics(
    chain: DHChain, q: Any, qdot: Any = None, qddot: Any = None, rows: Any = "full"
) -> ChainKinematics:
    """Tool pose, Jacobian and (optionally) its first and second time derivatives in one FK pass.

    Parameters
    ----------
    chain : DHChain
    q : array_like, shape (n,) or (..., n)
    qdot : array_like, shape like q, optional
        Needed for ``J_dot``.
    qddot : array_like, shape like q, optional
        Needed (with ``qdot``) for ``J_ddot``.
    rows : {"full", "position", "orientation"} or sequence of int
        Rows of the 6 x n Jacobian to return ("position", 3 x n, for a position task).

    Returns
    -------
    ChainKinematics
    """
    sel = select_rows(rows)
    q = chain._check_q(q)
    z, o, p, pose = axes_and_points(chain, q)
    if qdot is None:
        if qddot is not None:
            raise ValueError("qddot needs qdot (J_ddot depends on both)")
        lin = _cross(z, p[..., None, :] - o)
        J = np.concatenate([np.swapaxes(lin, -1, -2), np.swapaxes(z, -1, -2)], axis=-2)
        return ChainKinematics(pose, J[..., sel, :])
    qd = _check_like(qdot, "qdot", q)
    qdd = None if qddot is None else _check_like(qddot, "qddot", q)
    J, Jd, Jdd = _derivs(z, o, p, qd, qdd)
    return ChainKinematics(pose, J[..., sel, :], Jd[..., sel, :], None if Jdd is None else Jdd[..., sel, :])


def jacobian_derivatives(
    chain: DHChain, q: Any, qdot: Any, qddot: Any = None, rows: Any = "full"
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``(J, J_dot, J_ddot)`` at ``q`` moving with ``qdot`` and ``qddot``, each shape (..., m, n).

    ``J_ddot`` is None when ``qddot`` is not given.  See :func:`chain_kinematics`.
    """
    k = chain_kinematics(chain, q, qdot, qddot, rows)
    return k.J, k.J_dot, k.J_ddot


def jacobian_dot(chain: DHChain, q: Any, qdot: Any, rows: Any = "full") -> np.ndarray:
    """``J_dot(q, qdot) = dJ/dt``, shape (..., m, n) (``xddot = J qddot + J_dot qdot``)."""
    return chain_kinematics(chain, q, qdot, None, rows).J_dot


def jacobian_ddot(chain: DHChain, q: Any, qdot: Any, qddot: Any, rows: Any = "full") -> np.ndarray:
    """``J_ddot(q, qdot, qddot) = d^2 J/dt^2``, shape (..., m, n) (``x_dddot = J q_dddot + 2 J_dot qddot + J_ddot qdot``)."""
    return chain_kinematics(chain, q, qdot, qddot, rows).J_ddot
