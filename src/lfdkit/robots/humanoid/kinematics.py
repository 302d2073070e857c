"""Leg kinematics of the HOAP-2-like humanoid in closed form: leg inverse kinematics, hip rolls, level soles.

A leg's ankle relative to its hip joint is ``R_z(yaw) R_x(roll) v`` with the
sagittal leg vector ``v = R_y(pitch) [(0, 0, -l_1) + R_y(knee) (0, 0, -l_2)]``
(``l_1``, ``l_2`` the thigh and shin lengths); the functions below solve it for
the joints that place an ankle or level a sole.
"""

from __future__ import annotations

import numpy as np

from lfdkit.robots.humanoid.spec import JOINT_NAMES, SIDES, HumanoidSpec

__all__ = ["leg_ik", "frontal_hip_roll", "level_ankles"]


def leg_ik(hip_yaw: np.ndarray, ankle: np.ndarray, spec: HumanoidSpec | None = None) -> np.ndarray:
    """Hip roll, hip pitch and knee that put an ankle at a position relative to its hip joint.

    The ankle relative to the hip is ``R_z(yaw) R_x(roll) (v_x, 0, v_z)`` with
    ``v = R_y(pitch) [(0, 0, -l_1) + R_y(knee) (0, 0, -l_2)]``.  With
    ``r' = R_z(-yaw) r``: ``roll = atan2(r'_y, -r'_z)``, ``v_x = r'_x``,
    ``v_z = -hypot(r'_y, r'_z)``; ``cos(knee) = (|v|^2 - l_1^2 - l_2^2) / (2 l_1 l_2)``
    (clipped to the reachable range) and
    ``pitch = atan2(-v_x, -v_z) - atan2(l_2 sin(knee), l_1 + l_2 cos(knee))``.

    Parameters
    ----------
    hip_yaw : ndarray, shape (T,)
    ankle : ndarray, shape (T, 3)
        Ankle-joint positions relative to the hip joint, in the pelvis frame (m).
    spec : HumanoidSpec, optional

    Returns
    -------
    roll_pitch_knee : ndarray, shape (T, 3)
    """
    spec = spec or HumanoidSpec()
    l1, l2 = spec.thigh_length, spec.shin_length
    yaw = np.asarray(hip_yaw, dtype=np.float64)
    r = np.asarray(ankle, dtype=np.float64)
    c, sn = np.cos(yaw), np.sin(yaw)
    rx, ry, rz = c * r[:, 0] + sn * r[:, 1], -sn * r[:, 0] + c * r[:, 1], r[:, 2]
    roll = np.arctan2(ry, -rz)
    vx, vz = rx, -np.hypot(ry, rz)
    ck = np.clip((vx**2 + vz**2 - l1**2 - l2**2) / (2.0 * l1 * l2), np.cos(2.3), 1.0)
    knee = np.arccos(ck)
    pitch = np.arctan2(-vx, -vz) - np.arctan2(l2 * np.sin(knee), l1 + l2 * np.cos(knee))
    return np.column_stack([roll, pitch, knee])


def frontal_hip_roll(angles: np.ndarray, foot_y: np.ndarray, spec: HumanoidSpec | None = None) -> np.ndarray:
    """Hip rolls that put each ankle at a given lateral offset from the pelvis (upright trunk).

    The ankle relative to the hip is ``R_z(yaw) R_x(roll) v`` with the sagittal leg
    vector ``v = R_y(pitch) [(0, 0, -l_1) + R_y(knee) (0, 0, -l_2)] = (v_x, 0, v_z)``, so
    its lateral component is ``sin(yaw) v_x - cos(yaw) sin(roll) v_z``; solving for
    the roll gives ``sin(roll) = (d - sin(yaw) v_x) / (-cos(yaw) v_z)`` with ``d`` the
    wanted ankle offset from the hip.

    Parameters
    ----------
    angles : ndarray, shape (T, J)
        Joint angles in :data:`JOINT_NAMES` order; yaw, pitch and knee are kept.
    foot_y : ndarray, shape (T, 2)
        Wanted lateral ankle positions relative to the pelvis origin (m, +y = left),
        columns (left, right).
    spec : HumanoidSpec, optional

    Returns
    -------
    angles : ndarray, shape (T, J)
        A copy with the two hip rolls replaced (ankles not yet levelled: see :func:`level_ankles`).
    """
    spec = spec or HumanoidSpec()
    out = np.array(angles, dtype=np.float64, copy=True)
    foot_y = np.asarray(foot_y, dtype=np.float64)
    if foot_y.shape != (out.shape[0], 2):
        raise ValueError(f"foot_y must have shape ({out.shape[0]}, 2), got {foot_y.shape}")
    index = {n: i for i, n in enumerate(JOINT_NAMES)}
    l1, l2 = spec.thigh_length, spec.shin_length
    for k, side in enumerate(SIDES):
        yaw, p, kn = (out[:, index[f"{side}_{j}"]] for j in ("hip_yaw", "hip_pitch", "knee"))
        # R_y(a) (0, 0, -l) = (-l sin a, 0, -l cos a)
        vx = -l1 * np.sin(p) - l2 * np.sin(p + kn)
        vz = -l1 * np.cos(p) - l2 * np.cos(p + kn)
        d = foot_y[:, k] - (spec.hip_offset[0] if side == "left" else -spec.hip_offset[0])
        s_roll = (d - np.sin(yaw) * vx) / (-np.cos(yaw) * vz)
        out[:, index[f"{side}_hip_roll"]] = np.arcsin(np.clip(s_roll, -1.0, 1.0))
    return out


def level_ankles(angles: np.ndarray) -> np.ndarray:
    """Ankle pitch/roll that keep each sole parallel to the (upright) torso's horizontal plane.

    The shin's orientation is ``R_a = Rz(hip_yaw) Rx(hip_roll) Ry(hip_pitch + knee)``;
    the sole is level when ``Ry(ankle_pitch) Rx(ankle_roll) e_z = R_a^T e_z = v``,
    i.e. ``ankle_roll = -asin(v_y)`` and ``ankle_pitch = atan2(v_x, v_z)``.

    Parameters
    ----------
    angles : ndarray, shape (T, J)

    Returns
    -------
    angles : ndarray, shape (T, J)
        A copy with the four ankle angles replaced.
    """
    from scipy.spatial.transform import Rotation

    out = np.array(angles, dtype=np.float64, copy=True)
    index = {n: i for i, n in enumerate(JOINT_NAMES)}
    for side in SIDES:
        y, r, p, k = (out[:, index[f"{side}_{j}"]] for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee"))
        Ra = Rotation.from_euler("ZXY", np.stack([y, r, p + k], axis=1)).as_matrix()
        v = Ra[:, 2, :]  # R_a^T e_z = third row of R_a
        out[:, index[f"{side}_ankle_roll"]] = -np.arcsin(np.clip(v[:, 1], -1.0, 1.0))
        out[:, index[f"{side}_ankle_pitch"]] = np.arctan2(v[:, 0], v[:, 2])
    return out
