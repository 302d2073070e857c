"""Damped least-squares inverse kinematics for the tool position and the full tool pose.

Each iteration takes the step ``dq = J^T (J J^T + lambda I)^{-1} e`` (clipped to
0.2 rad per joint, then to the joint limits) for the task error ``e``: the
position error, and for the pose the rotation vector of ``q_goal q^*`` as well.
Both return the residual left when the target is out of reach.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.core.validation import check_array
from lfdkit.robots.chains import ReducedChain
from lfdkit.robots.kernels import quat_from_rotation
from lfdkit.stats.quaternion import quat_conjugate, quat_multiply, quat_to_rotvec

__all__ = ["inverse_kinematics", "pose_inverse_kinematics"]


def inverse_kinematics(
    task: ReducedChain, x_target: Any, q0: Any, max_iter: int = 200, tol: float = 1e-6, damping: float = 1e-3,
    joint_limits: bool = True,
) -> tuple[np.ndarray, float]:
    """Damped least-squares IK for the tool position; returns ``(q, residual)`` -- it never fails silently.

    The residual (m) is the distance left when the target is out of reach; the
    caller decides what to do with it.

    Parameters
    ----------
    task : ReducedChain
        Active joints and task rows (``task.n_rows`` entries of ``x_target``).
    x_target : array_like (n_rows,)
    q0 : array_like (n_active,)
        Start of the iteration.
    max_iter : int
    tol : float
        Stop when the task error is below ``tol`` (m).
    damping : float
        ``lambda`` of the step ``J^T (J J^T + lambda I)^{-1} e``.
    joint_limits : bool
        Clip every iterate to the chain's joint limits.

    Returns
    -------
    q : ndarray (n_active,)
    residual : float (m)
    """
    x_target = check_array(x_target, "x_target", shape=(task.n_rows,))
    q = check_array(q0, "q0", shape=(task.n_joints,)).copy()
    lim = task.joint_limits if joint_limits else None
    for _ in range(max_iter):
        k = task.kinematics(q)
        e = x_target - k.position
        if np.linalg.norm(e) < tol:
            break
        J = k.J
        dq = J.T @ np.linalg.solve(J @ J.T + damping * np.eye(J.shape[0]), e)
        q = q + np.clip(dq, -0.2, 0.2)
        if lim is not None:
            q = np.clip(q, lim[:, 0], lim[:, 1])
    res = float(np.linalg.norm(x_target - task.kinematics(q).position))
    return q, res


def pose_inverse_kinematics(
    task: ReducedChain, x_target: Any, quat_target: Any, q0: Any, max_iter: int = 300, tol: float = 1e-7,
    damping: float = 1e-3, joint_limits: bool = True,
) -> tuple[np.ndarray, float, float]:
    """Damped least-squares IK for the full tool pose (position and orientation).

    Parameters
    ----------
    task : ReducedChain
        With ``rows="full"`` (6 x n Jacobian).
    x_target : array_like (3,)
    quat_target : array_like (4,)
        Goal orientation (w, x, y, z) in the base frame.
    q0 : array_like (n_active,)

    Returns
    -------
    q : ndarray (n_active,)
    position_residual : float (m)
    orientation_residual : float (degrees)
    """
    if task.n_rows != 6:
        raise ValueError(f"pose IK needs a task with all 6 Jacobian rows (rows='full'), got {task.n_rows} rows")
    x_target = check_array(x_target, "x_target", shape=(3,))
    qt = check_array(quat_target, "quat_target", shape=(4,))
    qt = qt / np.linalg.norm(qt)
    q = check_array(q0, "q0", shape=(task.n_joints,)).copy()
    lim = task.joint_limits if joint_limits else None
    ref = qt.copy()

    def error(qq):
        k = task.kinematics(qq)
        qc = quat_from_rotation(np.ascontiguousarray(k.pose[:3, :3]), ref)
        rot = quat_to_rotvec(quat_multiply(qt, quat_conjugate(qc)))  # world-frame rotation to the goal, shortest
        return np.concatenate([x_target - k.position, rot]), k.J

    for _ in range(max_iter):
        e, J = error(q)
        if np.linalg.norm(e) < tol:
            break
        dq = J.T @ np.linalg.solve(J @ J.T + damping * np.eye(6), e)
        q = q + np.clip(dq, -0.2, 0.2)
        if lim is not None:
            q = np.clip(q, lim[:, 0], lim[:, 1])
    e, _ = error(q)
    return q, float(np.linalg.norm(e[:3])), float(np.degrees(np.linalg.norm(e[3:])))
