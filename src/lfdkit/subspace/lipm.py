"""The linear-inverted-pendulum part of the ``lateral="lipm"`` retargeting.

The robot's centre of mass follows the periodic solution of the linear
inverted pendulum ``y'' = w^2 (y - p)``, ``w^2 = g / z_c`` (Kajita et al. 2001)
for a zero-moment-point reference ``p`` on the stance soles; the legs then
reach the footholds relative to that centre of mass
(:func:`lfdkit.subspace.retargeting.retarget_deepmimic` calls this).
"""

from __future__ import annotations

import numpy as np

from lfdkit.robots.humanoid import JOINT_NAMES, SIDES, SOLE_FORWARD, HumanoidSpec, humanoid_mjcf, leg_ik, level_ankles

__all__ = ["lipm_sway"]

def lipm_sway(zmp: np.ndarray, period_s: float, com_height: float, gravity: float = 9.81) -> np.ndarray:
    """Periodic CoM trajectory of the linear inverted pendulum for a periodic ZMP reference.

    Solves ``y''(t) = w^2 (y(t) - p(t))``, ``w^2 = gravity / com_height``, for the
    periodic ``y`` of period ``period_s``: with ``Omega = 2 pi / period_s`` each
    Fourier coefficient is ``Y_k = P_k w^2 / (w^2 + k^2 Omega^2)`` (a low-pass).

    Parameters
    ----------
    zmp : ndarray, shape (T,)
        ZMP reference over one cycle, sampled uniformly.
    period_s : float
        Cycle duration (s).
    com_height : float
        Height of the centre of mass above the floor (m).
    gravity : float, default 9.81

    Returns
    -------
    com : ndarray, shape (T,)
    """
    zmp = np.asarray(zmp, dtype=np.float64)
    w2 = gravity / float(com_height)
    k = np.arange(zmp.size // 2 + 1)
    return np.fft.irfft(np.fft.rfft(zmp) * w2 / (w2 + (2.0 * np.pi * k / float(period_s)) ** 2), n=zmp.size)


def _leg_fk(angles: np.ndarray, spec: HumanoidSpec) -> np.ndarray:
    """Ankle positions relative to the pelvis, shape (T, 2 sides, 3), from hip yaw/roll/pitch and knee."""
    index = {n: i for i, n in enumerate(JOINT_NAMES)}
    l1, l2 = spec.thigh_length, spec.shin_length
    out = np.empty((angles.shape[0], 2, 3))
    for k, side in enumerate(SIDES):
        yaw, roll, p, kn = (angles[:, index[f"{side}_{j}"]] for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee"))
        vx = -l1 * np.sin(p) - l2 * np.sin(p + kn)
        vz = -l1 * np.cos(p) - l2 * np.cos(p + kn)
        x, y, z = vx, -np.sin(roll) * vz, np.cos(roll) * vz
        hip_y = spec.hip_offset[0] if side == "left" else -spec.hip_offset[0]
        out[:, k] = np.column_stack([np.cos(yaw) * x - np.sin(yaw) * y, np.sin(yaw) * x + np.cos(yaw) * y + hip_y, z + spec.hip_offset[1]])
    return out


def _with_legs(angles: np.ndarray, ankles: np.ndarray, spec: HumanoidSpec) -> np.ndarray:
    """Angles (T, J) whose legs reach ``ankles`` (T, 2, 3) (relative to the pelvis), soles levelled."""
    index = {n: i for i, n in enumerate(JOINT_NAMES)}
    out = np.array(angles, dtype=np.float64, copy=True)
    for k, side in enumerate(SIDES):
        hip = np.array([0.0, spec.hip_offset[0] if side == "left" else -spec.hip_offset[0], spec.hip_offset[1]])
        sol = leg_ik(out[:, index[f"{side}_hip_yaw"]], ankles[:, k] - hip, spec)
        for j, name in enumerate(("hip_roll", "hip_pitch", "knee")):
            out[:, index[f"{side}_{name}"]] = sol[:, j]
    return level_ankles(out)


def _circular_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Runs ``[a, b)`` of True in a periodic mask (T,); ``b`` may exceed T (the run wraps)."""
    T = mask.size
    if mask.all():
        return [(0, T)]
    start = int(np.flatnonzero(~mask)[0])  # begin scanning at a False frame
    runs, t = [], 0
    while t < T:
        i = (start + t) % T
        if mask[i]:
            a = start + t
            while t < T and mask[(start + t) % T]:
                t += 1
            runs.append((a % T, a % T + (start + t - a)))
        else:
            t += 1
    return runs


def _clean_swing(clearance: np.ndarray, max_gap: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """One swing per cycle: the longest run of ``clearance > 0`` (gaps <= ``max_gap`` frames bridged).

    Returns the swing mask (T,) and a smooth height profile ``h_max sin(pi f)`` over it
    (``f`` the fraction of the swing, ``h_max`` the run's largest clearance).
    """
    T = clearance.size
    mask = clearance > 0.0
    for a, b in _circular_runs(~mask):  # bridge short dips
        if b - a <= max_gap and not (~mask).all():
            mask[np.arange(a, b) % T] = True
    runs = _circular_runs(mask)
    height = np.zeros(T)
    swing = np.zeros(T, dtype=bool)
    if not runs or mask.all():
        return swing, height
    a, b = max(runs, key=lambda r: r[1] - r[0])
    idx = np.arange(a, b) % T
    f = (np.arange(b - a) + 1.0) / (b - a + 1.0)
    swing[idx] = True
    height[idx] = float(np.max(clearance[idx])) * np.sin(np.pi * f)
    return swing, height


def _clean_footholds(foot_w: np.ndarray, swing: np.ndarray, stride: float) -> np.ndarray:
    """World x of a foot (T,) that stays put in stance and moves smoothly in swing.

    ``foot_w`` is the raw world position over one cycle (unrolled: frame ``t + T``
    is frame ``t`` one ``stride`` further).  The foothold of the stance before the
    swing ``[a, b)`` is the median of the raw positions over that stance; the next
    foothold is one stride further, reached by ``(1 - cos(pi f)) / 2`` with ``f``
    the fraction of the swing.
    """
    T = foot_w.size
    runs = _circular_runs(swing)
    if not runs:
        return foot_w.copy()
    a, b = runs[0]
    stance = np.arange(b - T, a)
    p0 = float(np.median(foot_w[stance % T] + stride * np.floor_divide(stance, T)))

    def smooth(u):
        return 0.5 * (1.0 - np.cos(np.pi * (u - a + 1.0) / (b - a + 1.0)))

    out = np.empty(T)
    for t in range(T):
        if a <= t < b:
            out[t] = p0 + stride * smooth(t)
        elif a <= t + T < b:
            out[t] = p0 - stride + stride * smooth(t + T)
        elif t >= b:
            out[t] = p0 + stride
        else:
            out[t] = p0
    return out


def _lipm_retarget(
    angles: np.ndarray, w_r: float, period_s: float, zmp_gain: float, ds_height: float, spec: HumanoidSpec, n_iter: int = 4, knee_bend: float | None = None, footsteps: bool = False, turn: float = 0.0
) -> np.ndarray:
    """Legs of the ``lateral="lipm"`` retargeting (see :func:`retarget_deepmimic`), shape (T, J)."""
    import mujoco

    ank = _leg_fk(angles, spec)  # human sagittal pattern, flat soles: ankle heights = sole heights
    z = ank[:, :, 2]
    low = z.min(axis=1, keepdims=True)
    clearance = np.maximum(z - low - ds_height, 0.0)
    if footsteps:  # one clean swing per foot and cycle, with a smooth height profile
        clean = [_clean_swing(clearance[:, k]) for k in range(2)]
        clearance = np.column_stack([c[1] for c in clean])
        # foot yaw in the world: fixed in stance, smooth in swing; the hip yaw is its difference from the heading
        T0 = len(angles)
        trend = turn * np.arange(T0) / T0
        angles = np.array(angles, copy=True)
        for k, side in enumerate(SIDES):
            col = JOINT_NAMES.index(f"{side}_hip_yaw")
            foot_yaw = _clean_footholds(trend + angles[:, col], clean[k][0], turn)
            angles[:, col] = foot_yaw - trend
    if knee_bend is not None:  # a constant pelvis height: the stance ankle this far below the hip
        low = np.full_like(low, spec.hip_offset[1] - _stance_leg_height(float(knee_bend), spec))
    ank[:, :, 2] = low + clearance
    # ZMP reference: +w_r on the left sole, -w_r on the right, linear across double support
    swing = clearance > 0.0
    T = len(angles)
    p_ref = np.full(T, np.nan)
    p_ref[swing[:, 1] & ~swing[:, 0]] = w_r * zmp_gain  # right foot up: left stance
    p_ref[swing[:, 0] & ~swing[:, 1]] = -w_r * zmp_gain
    known = np.flatnonzero(np.isfinite(p_ref))
    if known.size == 0:
        p_ref[:] = 0.0
    else:
        tt = np.arange(T)
        p_ref = np.interp(tt, np.r_[known - T, known, known + T], np.tile(p_ref[known], 3))
    zc = _com_height(spec)
    y_com = lipm_sway(p_ref, period_s, zc)
    # sagittal: the pelvis's world motion implied by the stance feet, the footholds, and the LIPM CoM for them
    sole_x = ank[:, :, 0] + SOLE_FORWARD
    support = np.where(clearance[:, 0] <= clearance[:, 1], 0, 1)
    X = np.zeros(T + 1)
    for t in range(T):
        k = support[t]
        X[t + 1] = X[t] - (sole_x[(t + 1) % T, k] - sole_x[t, k])
    stride = X[T] - X[0]
    v_t = stride * np.arange(T) / T
    X = X[:T]
    foot_w = X[:, None] + sole_x
    if footsteps:  # feet fixed on the floor in stance (no skating), smooth in swing
        foot_w = np.column_stack([_clean_footholds(foot_w[:, k], swing[:, k], stride) for k in range(2)])
    p_x = np.full(T, np.nan)
    ss_left, ss_right = swing[:, 1] & ~swing[:, 0], swing[:, 0] & ~swing[:, 1]
    p_x[ss_left], p_x[ss_right] = foot_w[ss_left, 0], foot_w[ss_right, 1]
    known = np.flatnonzero(np.isfinite(p_x))
    rel_p = p_x - v_t
    if known.size:
        rel_p = np.interp(np.arange(T), np.r_[known - T, known, known + T], np.tile(rel_p[known], 3))
    else:
        rel_p = X - v_t
    x_com = v_t + lipm_sway(rel_p, period_s, zc)
    model = mujoco.MjModel.from_xml_string(humanoid_mjcf(spec))
    data = mujoco.MjData(model)
    qadr = np.array([model.jnt_qposadr[model.joint(n).id] for n in JOINT_NAMES])
    torso = model.body("torso").id
    y_p, x_p = y_com.copy(), x_com.copy()
    for _ in range(n_iter + 1):
        ank[:, 0, 1] = w_r - y_p
        ank[:, 1, 1] = -w_r - y_p
        ank[:, :, 0] = foot_w - SOLE_FORWARD - x_p[:, None]
        out = _with_legs(angles, ank, spec)
        rel = np.empty((T, 2))
        for t, q in enumerate(out):
            data.qpos[:] = model.qpos0
            data.qpos[qadr] = q
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            rel[t] = data.subtree_com[torso][:2] - data.xpos[torso][:2]
        # the subspace origin (mean posture) is where a walk starts: keep its CoM over its soles
        data.qpos[:] = model.qpos0
        data.qpos[qadr] = out.mean(axis=0)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        x_com = x_com - (data.subtree_com[torso][0] - np.mean([data.geom_xpos[model.geom(f"{s}_foot").id][0] for s in SIDES]))
        y_p = y_com - rel[:, 1]
        x_p = x_com - rel[:, 0]
    return out


def _stance_leg_height(knee_bend: float, spec: HumanoidSpec) -> float:
    """Hip-to-ankle distance (m) of a leg whose knee is bent by ``knee_bend`` (rad)."""
    l1, l2 = spec.thigh_length, spec.shin_length
    return float(np.sqrt(l1**2 + l2**2 + 2.0 * l1 * l2 * np.cos(knee_bend)))


def _com_height(spec: HumanoidSpec) -> float:
    """CoM height (m) of the robot standing straight."""
    import mujoco

    model = mujoco.MjModel.from_xml_string(humanoid_mjcf(spec))
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    lowest = min(data.geom_xpos[model.geom(f"{s}_foot").id][2] - spec.foot_size[2] / 2 for s in SIDES)
    return float(data.subtree_com[model.body("torso").id][2] - lowest)
