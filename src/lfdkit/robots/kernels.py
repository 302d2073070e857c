"""Numba kernels for one configuration: FK, geometric Jacobian and its two time derivatives.

Same maths as :mod:`lfdkit.robots.derivatives` (which is the vectorised,
validated reference and the oracle of the tests); written as loops so that a
7-DOF chain costs a few microseconds -- the closed-loop runner calls it every
control period.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["kinematics_single", "task_kinematics", "quat_from_rotation"]


@njit(cache=True, inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True)
def kinematics_single(table, modified, base, tool, q, qd, qdd, order):
    """FK and Jacobian derivatives of one configuration.

    Parameters
    ----------
    table : (n, 4) rows (a, alpha, d, offset); modified : bool
    base, tool : (4, 4); q, qd, qdd : (n,)
    order : 0 -> J only, 1 -> + J_dot, 2 -> + J_ddot

    Returns
    -------
    pose (4, 4), J (6, n), J_dot (6, n), J_ddot (6, n) (zeros where not computed)
    """
    n = q.shape[0]
    T = base.copy()
    z = np.empty((n, 3))
    o = np.empty((n, 3))
    A = np.zeros((4, 4))
    A[3, 3] = 1.0
    for i in range(n):
        a, al, d, off = table[i, 0], table[i, 1], table[i, 2], table[i, 3]
        th = q[i] + off
        ct, st, ca, sa = np.cos(th), np.sin(th), np.cos(al), np.sin(al)
        if not modified:
            for r in range(3):
                z[i, r] = T[r, 2]
                o[i, r] = T[r, 3]
            A[0, 0], A[0, 1], A[0, 2], A[0, 3] = ct, -st * ca, st * sa, a * ct
            A[1, 0], A[1, 1], A[1, 2], A[1, 3] = st, ct * ca, -ct * sa, a * st
            A[2, 0], A[2, 1], A[2, 2], A[2, 3] = 0.0, sa, ca, d
            T = T @ A
        else:
            A[0, 0], A[0, 1], A[0, 2], A[0, 3] = ct, -st, 0.0, a
            A[1, 0], A[1, 1], A[1, 2], A[1, 3] = st * ca, ct * ca, -sa, -sa * d
            A[2, 0], A[2, 1], A[2, 2], A[2, 3] = st * sa, ct * sa, ca, ca * d
            T = T @ A
            for r in range(3):
                z[i, r] = T[r, 2]
                o[i, r] = T[r, 3]
    T = T @ tool
    p0, p1, p2 = T[0, 3], T[1, 3], T[2, 3]
    J = np.zeros((6, n))
    Jd = np.zeros((6, n))
    Jdd = np.zeros((6, n))
    for i in range(n):
        c0, c1, c2 = _cross(z[i, 0], z[i, 1], z[i, 2], p0 - o[i, 0], p1 - o[i, 1], p2 - o[i, 2])
        J[0, i], J[1, i], J[2, i] = c0, c1, c2
        J[3, i], J[4, i], J[5, i] = z[i, 0], z[i, 1], z[i, 2]
    if order < 1:
        return T, J, Jd, Jdd
    # velocities of the axes (zd), axis points (od) and tool point (pd)
    zd = np.zeros((n, 3))
    od = np.zeros((n, 3))
    w = np.zeros((n, 3))
    w0 = w1 = w2 = 0.0
    for i in range(n):
        w[i, 0], w[i, 1], w[i, 2] = w0, w1, w2
        zd[i, 0], zd[i, 1], zd[i, 2] = _cross(w0, w1, w2, z[i, 0], z[i, 1], z[i, 2])
        w0 += z[i, 0] * qd[i]
        w1 += z[i, 1] * qd[i]
        w2 += z[i, 2] * qd[i]
        s0 = s1 = s2 = 0.0
        for k in range(i):
            c0, c1, c2 = _cross(z[k, 0], z[k, 1], z[k, 2], o[i, 0] - o[k, 0], o[i, 1] - o[k, 1], o[i, 2] - o[k, 2])
            s0 += c0 * qd[k]
            s1 += c1 * qd[k]
            s2 += c2 * qd[k]
        od[i, 0], od[i, 1], od[i, 2] = s0, s1, s2
    pd0 = pd1 = pd2 = 0.0
    for k in range(n):
        pd0 += J[0, k] * qd[k]
        pd1 += J[1, k] * qd[k]
        pd2 += J[2, k] * qd[k]
    for i in range(n):
        a0, a1, a2 = _cross(zd[i, 0], zd[i, 1], zd[i, 2], p0 - o[i, 0], p1 - o[i, 1], p2 - o[i, 2])
        b0, b1, b2 = _cross(z[i, 0], z[i, 1], z[i, 2], pd0 - od[i, 0], pd1 - od[i, 1], pd2 - od[i, 2])
        Jd[0, i], Jd[1, i], Jd[2, i] = a0 + b0, a1 + b1, a2 + b2
        Jd[3, i], Jd[4, i], Jd[5, i] = zd[i, 0], zd[i, 1], zd[i, 2]
    if order < 2:
        return T, J, Jd, Jdd
    zdd = np.zeros((n, 3))
    odd = np.zeros((n, 3))
    v0 = v1 = v2 = 0.0  # w_dot
    for i in range(n):
        c0, c1, c2 = _cross(v0, v1, v2, z[i, 0], z[i, 1], z[i, 2])
        e0, e1, e2 = _cross(w[i, 0], w[i, 1], w[i, 2], zd[i, 0], zd[i, 1], zd[i, 2])
        zdd[i, 0], zdd[i, 1], zdd[i, 2] = c0 + e0, c1 + e1, c2 + e2
        v0 += zd[i, 0] * qd[i] + z[i, 0] * qdd[i]
        v1 += zd[i, 1] * qd[i] + z[i, 1] * qdd[i]
        v2 += zd[i, 2] * qd[i] + z[i, 2] * qdd[i]
    # accelerations of the axis points and of the tool point (index n)
    pdd0 = pdd1 = pdd2 = 0.0
    for i in range(n + 1):
        if i < n:
            r0, r1, r2 = o[i, 0], o[i, 1], o[i, 2]
            rd0, rd1, rd2 = od[i, 0], od[i, 1], od[i, 2]
            kmax = i
        else:
            r0, r1, r2 = p0, p1, p2
            rd0, rd1, rd2 = pd0, pd1, pd2
            kmax = n
        s0 = s1 = s2 = 0.0
        for k in range(kmax):
            x0, x1, x2 = r0 - o[k, 0], r1 - o[k, 1], r2 - o[k, 2]
            a0, a1, a2 = _cross(zd[k, 0], zd[k, 1], zd[k, 2], x0, x1, x2)
            b0, b1, b2 = _cross(z[k, 0], z[k, 1], z[k, 2], rd0 - od[k, 0], rd1 - od[k, 1], rd2 - od[k, 2])
            c0, c1, c2 = _cross(z[k, 0], z[k, 1], z[k, 2], x0, x1, x2)
            s0 += (a0 + b0) * qd[k] + c0 * qdd[k]
            s1 += (a1 + b1) * qd[k] + c1 * qdd[k]
            s2 += (a2 + b2) * qd[k] + c2 * qdd[k]
        if i < n:
            odd[i, 0], odd[i, 1], odd[i, 2] = s0, s1, s2
        else:
            pdd0, pdd1, pdd2 = s0, s1, s2
    for i in range(n):
        x0, x1, x2 = p0 - o[i, 0], p1 - o[i, 1], p2 - o[i, 2]
        y0, y1, y2 = pd0 - od[i, 0], pd1 - od[i, 1], pd2 - od[i, 2]
        a0, a1, a2 = _cross(zdd[i, 0], zdd[i, 1], zdd[i, 2], x0, x1, x2)
        b0, b1, b2 = _cross(zd[i, 0], zd[i, 1], zd[i, 2], y0, y1, y2)
        c0, c1, c2 = _cross(z[i, 0], z[i, 1], z[i, 2], pdd0 - odd[i, 0], pdd1 - odd[i, 1], pdd2 - odd[i, 2])
        Jdd[0, i], Jdd[1, i], Jdd[2, i] = a0 + 2.0 * b0 + c0, a1 + 2.0 * b1 + c1, a2 + 2.0 * b2 + c2
        Jdd[3, i], Jdd[4, i], Jdd[5, i] = zdd[i, 0], zdd[i, 1], zdd[i, 2]
    return T, J, Jd, Jdd


@njit(cache=True)
def task_kinematics(table, modified, base, tool, act, qf, qdf, qddf, q, qd, qdd, m, order):
    """Kinematics of the active joints for the closed loop, one call per control period.

    ``q, qd, qdd`` (n_active,) are scattered into the full vectors ``qf, qdf, qddf``
    (n,) (buffers holding the locked values); returns the tool pose (4, 4), the first
    ``m`` rows (3: position, 6: position + orientation) of ``J``, ``J_dot``, ``J_ddot``
    at the active columns (m, n_active), contiguous, and the task velocity ``J qd`` (m,).
    """
    na = act.shape[0]
    for i in range(na):
        qf[act[i]] = q[i]
        qdf[act[i]] = qd[i]
        qddf[act[i]] = qdd[i]
    T, Jf, Jdf, Jddf = kinematics_single(table, modified, base, tool, qf, qdf, qddf, order)
    J = np.empty((m, na))
    Jd = np.empty((m, na))
    Jdd = np.empty((m, na))
    xd = np.zeros(m)
    for r in range(m):
        s = 0.0
        for i in range(na):
            c = act[i]
            J[r, i] = Jf[r, c]
            Jd[r, i] = Jdf[r, c]
            Jdd[r, i] = Jddf[r, c]
            s += Jf[r, c] * qd[i]
        xd[r] = s
    return T, J, Jd, Jdd, xd


@njit(cache=True)
def quat_from_rotation(R, ref):
    """Unit quaternion (w, x, y, z) of a rotation matrix (3, 3), sign chosen so that ``q . ref >= 0``."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    q = np.empty(4)
    if tr > 0.0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q[0] = 0.25 * s
        q[1] = (R[2, 1] - R[1, 2]) / s
        q[2] = (R[0, 2] - R[2, 0]) / s
        q[3] = (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q[0] = (R[2, 1] - R[1, 2]) / s
        q[1] = 0.25 * s
        q[2] = (R[0, 1] + R[1, 0]) / s
        q[3] = (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q[0] = (R[0, 2] - R[2, 0]) / s
        q[1] = (R[0, 1] + R[1, 0]) / s
        q[2] = 0.25 * s
        q[3] = (R[1, 2] + R[2, 1]) / s
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q[0] = (R[1, 0] - R[0, 1]) / s
        q[1] = (R[0, 2] + R[2, 0]) / s
        q[2] = (R[1, 2] + R[2, 1]) / s
        q[3] = 0.25 * s
    q /= np.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    if q[0] * ref[0] + q[1] * ref[1] + q[2] * ref[2] + q[3] * ref[3] < 0.0:
        q *= -1.0
    return q
