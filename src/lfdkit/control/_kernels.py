"""Numba kernel of :func:`lfdkit.control.references.cartesian_to_joint_references` for one state.

Same equations (SEDS-on-neoDavid thesis, eq. 5.1-5.6, 5.10, null-space derivatives solved with
the references, ``null_state="reference"``); the numpy function is the
reference implementation and the oracle of the tests.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["references_single"]


@njit(cache=True)
def references_single(J, Jd, Jdd, v, a, j, order, q, qd, K, D, qn, use_null, damping, psi_v, psi_a, psi_j):
    """Joint references ``(qdot_ref, qddot_ref, q3_ref)`` (n,) for one state; ``order`` 1, 2 or 3."""
    m, n = J.shape
    Z = J @ J.T
    for i in range(m):
        Z[i, i] += damping
    Zi = np.linalg.inv(Z)
    Jp = J.T @ Zi
    Zd = Jd @ J.T + J @ Jd.T
    dZi = -(Zi @ Zd @ Zi)
    Jpd = Jd.T @ Zi + J.T @ dZi
    qdr = Jp @ v
    qddr = np.zeros(n)
    q3r = np.zeros(n)
    if order >= 2:
        qddr = Jp @ (a - Jd @ qdr)
    Jpdd = np.zeros((n, m))
    if order >= 3:
        Zdd = Jdd @ J.T + 2.0 * (Jd @ Jd.T) + J @ Jdd.T
        ddZi = -(dZi @ Zd @ Zi) - Zi @ Zdd @ Zi - Zi @ Zd @ dZi
        Jpdd = Jdd.T @ Zi + 2.0 * (Jd.T @ dZi) + J.T @ ddZi
        q3r = Jp @ (j - 2.0 * (Jd @ qddr) - Jdd @ qdr)
    if use_null:
        N = np.eye(n) - Jp @ J
        vn = K * (qn - q) - D * qd
        qdr = qdr + N @ vn
        if order >= 2:
            G = np.eye(n) + N * D.reshape(1, n)
            Nd = -(Jp @ Jd + Jpd @ J)
            qddr = np.linalg.solve(G, qddr + N @ (-K * qd) + Nd @ vn)
            an = -K * qd - D * qddr
            if order >= 3:
                Ndd = -(Jpdd @ J + 2.0 * (Jpd @ Jd) + Jp @ Jdd)
                q3r = np.linalg.solve(G, q3r + N @ (-K * qddr) + 2.0 * (Nd @ an) + Ndd @ vn)
    return qdr * psi_v, qddr * psi_a, q3r * psi_j


@njit(cache=True)
def torque_command(J, Jd, Jdd, sig, order, q, qd, null, use_null, scal, M, bias, Kv, dampj, lim, out):
    """Joint references (SEDS-on-neoDavid thesis, eq. 5.1-5.6, 5.10) and the tracking torque, for one control period.

    Parameters
    ----------
    J, Jd, Jdd : (m, n) task Jacobian and derivatives; sig : (3, m) rows v, a, j (Cartesian references)
    order : 1, 2 or 3; q, qd : (n,) measured; null : (3, n) rows K, D, q_nominal; use_null : bool
    scal : (6,) damping, psi_v, psi_a, psi_j, actuator lag, (unused)
    M : (n, n) inertia; bias : (n,) gravity + Coriolis; Kv, dampj, lim : (n,) velocity gain, joint
    damping, torque limits
    out : (4, n) receives qdot_ref, qddot_ref, q3_ref and the clipped command

    Returns
    -------
    saturated : bool -- some command was clipped.
    ``u = bias + dampj qd + M (qddot_ref + Kv (qdot_ref - qd)) + lag M q3_ref`` (qddot_ref and q3_ref
    zero below ``order`` 2 / 3).
    """
    n = q.shape[0]
    qdr, qddr, q3r = references_single(J, Jd, Jdd, sig[0], sig[1], sig[2], order, q, qd, null[0], null[1], null[2],
                                       use_null, scal[0], scal[1], scal[2], scal[3])
    lag = scal[4]
    acc = np.empty(n)
    for i in range(n):
        acc[i] = Kv[i] * (qdr[i] - qd[i])
        if order >= 2:
            acc[i] += qddr[i]
        if order >= 3 and lag > 0.0:
            acc[i] += lag * q3r[i]
    sat = False
    for i in range(n):
        u = bias[i] + dampj[i] * qd[i]
        for c in range(n):
            u += M[i, c] * acc[c]
        if u > lim[i]:
            u = lim[i]
            sat = True
        elif u < -lim[i]:
            u = -lim[i]
            sat = True
        out[0, i] = qdr[i]
        out[1, i] = qddr[i]
        out[2, i] = q3r[i]
        out[3, i] = u
    return sat
