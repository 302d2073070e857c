"""Numba kernel of :func:`lfdkit.control.references.cartesian_to_joint_references` for one state.

Same equations (seed 000 eq. 5.1-5.6, 5.10, null-space derivatives solved with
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
