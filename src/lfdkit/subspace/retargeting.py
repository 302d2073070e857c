"""Retargeting of DeepMimic motion-capture clips (Peng et al. 2018) onto the HOAP-2-like humanoid.

:func:`retarget_deepmimic` maps a clip's ball joints onto the robot's hinges
(intrinsic Euler angles in the robot's z-up frame), levels the soles, and
retargets the frontal plane either from the human's lateral weight shift
(``lateral="sway"``) or from the robot's own linear-inverted-pendulum dynamics
(``lateral="lipm"``, :func:`lipm_sway`).  The result, a
:class:`RetargetedMotion`, is the human gait the subspace learner imitates
(Chalodhorn et al. 2007, 2010).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lfdkit.robots.humanoid import (
    JOINT_NAMES,
    SIDES,
    SOLE_FORWARD,
    HumanoidSpec,
    frontal_hip_roll,
    humanoid_mjcf,
    joint_range,
    leg_ik,
    level_ankles,
)

__all__ = ["RetargetedMotion", "retarget_deepmimic", "lipm_sway"]


@dataclass(frozen=True)
class RetargetedMotion:
    """Joint-angle trajectories of the robot obtained from a mocap clip.

    Attributes
    ----------
    t : ndarray, shape (T,)
    angles : ndarray, shape (T, J)
        Robot joint angles in :data:`JOINT_NAMES` order (radians).
    joint_names : tuple of str
    dt : float
    loop : bool
    root_pos : ndarray, shape (T, 3)
        Human root trajectory in the robot's z-up frame, scaled by the leg-length ratio.
    unmapped : tuple of str
        Clip joints the robot lacks (reported, ignored).
    residual_deg : dict of str -> float
        RMS rotation (degrees) of each ball joint that the robot's hinges cannot express.
    clipped_fraction : float
        Fraction of angle samples that had to be clipped to the robot's joint ranges.
    offsets : dict of str -> float
        Constant offsets (radians) added to joints by the upright-torso calibration.
    """

    t: np.ndarray
    angles: np.ndarray
    joint_names: tuple
    dt: float
    loop: bool
    root_pos: np.ndarray
    unmapped: tuple = ()
    residual_deg: dict = field(default_factory=dict)
    clipped_fraction: float = 0.0
    offsets: dict = field(default_factory=dict)


# ball joint -> (robot joints, intrinsic Euler sequence, which Euler angles go to them)
_BALL_MAP = {
    "hip": (("hip_yaw", "hip_roll", "hip_pitch"), "ZXY", (0, 1, 2)),
    "ankle": (("ankle_pitch", "ankle_roll"), "YXZ", (0, 1)),
    "shoulder": (("shoulder_pitch", "shoulder_roll", "shoulder_yaw"), "YXZ", (0, 1, 2)),
}
_HINGE_MAP = {"knee": "knee", "elbow": "elbow"}
_HUMAN_LEG_LENGTH = 0.85  # DeepMimic humanoid hip height (m)


def retarget_deepmimic(
    clip: Any,
    spec: HumanoidSpec | None = None,
    level_torso: bool = True,
    fold_pelvis_tilt: bool = True,
    flat_feet: bool = True,
    warn: bool = True,
    lateral: str = "sway",
    sway_gain: float = 2.0,
    stance_half_width: float | None = None,
    sway_lag: float = 0.0,
    zmp_gain: float = 1.0,
    double_support_mm: float = 12.0,
    knee_bend: float | None = None,
    footsteps: bool = False,
    fold_pelvis_yaw: bool = False,
    hip_yaw: str = "clip",
    smooth_harmonics: int | None = None,
    turn: str | float = "trend",
) -> RetargetedMotion:
    """Map a DeepMimic clip (y-up) onto the robot's hinge joints.

    Every ball-joint rotation is expressed in the robot's z-up frame,
    ``R_robot = C R_clip C^T`` with ``C`` = :data:`lfdkit.datasets.mocap.DEEPMIMIC_TO_Z_UP`,
    and decomposed into the robot's hinge sequence by intrinsic Euler angles
    (hip: yaw-roll-pitch ``ZXY``; ankle: pitch-roll ``YXZ``, yaw dropped;
    shoulder: pitch-roll-yaw ``YXZ``).  Knee and elbow hinges turn about the
    clip's ``z`` = the robot's ``-y``, so their sign flips.  The angles are
    finally clipped to the robot's joint ranges.

    The robot's trunk is rigid and its pelvis is the root, so the human's
    pelvis is level; with ``level_torso`` constant offsets calibrate the
    motion so that it stands: ankle pitch/roll and hip roll offsets level each
    sole over its stance frames and set the stance width to the robot's hip
    width, and a lean of both legs about the ankles puts the centre of mass of
    the mean posture over the soles (see ``offsets`` and ``_calibrate_posture``).  Clip joints the robot lacks
    (chest, neck) are listed in ``unmapped`` and a warning is issued.

    Parameters
    ----------
    clip : lfdkit.datasets.mocap.MocapClip
    spec : HumanoidSpec, optional
    level_torso : bool, default True
    fold_pelvis_tilt : bool, default True
        Pre-multiply each hip rotation by the human pelvis's pitch/roll (its
        heading removed): the robot's trunk stays upright, so the hips must
        carry the pelvis tilt for the soles to meet the floor as the human's do.
    flat_feet : bool, default True
        Replace the human ankle angles by those that keep each sole parallel to
        the floor (:func:`level_ankles`): the robot has flat, toeless soles, and
        the human's heel-strike / toe-off rotations (up to 60 degrees) would
        leave it standing on a sole edge, also in the mean posture.  The
        human ankles' RMS deviation from level is reported in ``residual_deg``.
    warn : bool, default True
    lateral : {"sway", "clip", "lipm"}, default "sway"
        How the frontal plane (hip roll) is retargeted.  ``"clip"``: the hip
        rolls of the clip, widened by constant offsets to the robot's hip
        width (this drops most of the human's weight shift).  ``"sway"``: the
        human's lateral weight shift is kept, normalised by stance width: with
        ``u(t)`` the pelvis's position between the feet in units of the human
        half stance width (:func:`lfdkit.datasets.mocap.lateral_sway`, its
        cycle mean removed), the robot's pelvis is put at
        ``y_p = sway_gain * u * w_r`` between feet that tread on two lines
        ``+/- w_r`` apart, and the hip rolls that place the ankles there are
        solved (:func:`frontal_hip_roll`).  The clip's own swing-leg abduction
        (and its landing snaps) is replaced by the straight lateral foot lines.
    sway_gain : float, default 2.0
        Multiplies the normalised sway (1 = the human's fraction of the stance width).
    stance_half_width : float, optional
        ``w_r`` (m); default the hip's lateral offset + 6 mm (soles 12 mm apart).
    sway_lag : float, default 0.0
        Delay of the sway (fraction of the cycle) for a looping clip.
    zmp_gain : float, default 1.0
        For ``lateral="lipm"``: the lateral ZMP reference is ``+/- zmp_gain * w_r``
        (1 = the centre of the stance sole).
    double_support_mm : float, default 12.0
        For ``lateral="lipm"``: a robot sole less than this above the other is put
        on the floor (the human's heel-off / toe-off, which a flat sole turns into
        a hovering foot, becomes double support); higher swing heights are
        lowered by the same amount.

    hip_yaw : {"clip", "constant"}, default "clip"
        ``"constant"`` holds each hip yaw at its cycle mean before the legs are
        solved (the swing leg's and pelvis's yaw wobble spins a small robot about
        the vertical; note that it also drops a turning clip's turn).
    smooth_harmonics : int, optional
        For a looping clip, keep only the first ``smooth_harmonics`` Fourier
        harmonics of every joint angle (after levelling, before clipping): the
        footstep cleaning leaves frame-to-frame jumps of up to 30 degrees that
        torque-limited servos cannot follow.
    turn : {"trend", "robust"} or float, default "trend"
        With ``fold_pelvis_yaw``: the heading change per cycle (rad, + = left)
        that the smoothed heading ``psi_0 + turn * t / T`` (frame ``t`` of ``T``)
        and the clean footholds keep (``psi_0``: the mean of ``psi_t - turn t / T``).
        ``"trend"``: the slope of the least-squares line through the root yaw
        ``psi_t``; ``"robust"``: :func:`lfdkit.subspace.heading.clip_turn_per_cycle`
        (DeepMimic's ``walk`` restarts its pelvis yaw at a seam, which the
        line reads as a 7 degree turn per cycle); a number sets it.

    Notes
    -----
    ``lateral="lipm"`` (used by the ``"lipm-steps"`` and ``"balanced"`` presets of
    :mod:`lfdkit.subspace.walk`; a uniform phase clock squeezes its
    double-support frames, and the knee stop of a straight stance leg keeps the
    double support from being exact unless ``knee_bend`` is given) derives the
    sway from the robot's own tipping dynamics instead of the human's: the stance foot of each frame is the human's lower
    ankle; the lateral ZMP reference ``p(t)`` is a square wave at the stance
    sole's centre (``+/- zmp_gain * w_r``), and the centre of mass follows the
    periodic solution of the linear inverted pendulum ``y'' = w^2 (y - p)``
    with ``w^2 = g / z_c`` (``z_c`` = the robot's CoM height),
    which in the Fourier domain is ``Y_k = P_k w^2 / (w^2 + (k Omega)^2)``
    (``Omega`` = the gait's angular frequency; :func:`lipm_sway`).  The stance
    phases are the robot's own: the sole heights of the flat-footed human
    pattern, with those within ``double_support_mm`` of the floor put on it
    (double support, during which the ZMP reference moves linearly from one
    sole to the other).  The legs are then solved by inverse kinematics
    (:func:`leg_ik`): ankles at the human's fore-aft positions, at the corrected
    heights and on the lines ``+/- w_r``, with the pelvis offset that puts the
    robot's CoM (legs included) on the LIPM curve (a fixed-point iteration on
    the kinematics).

    Returns
    -------
    RetargetedMotion
    """
    from scipy.spatial.transform import Rotation

    from lfdkit.datasets.mocap import DEEPMIMIC_TO_Z_UP as C

    spec = spec or HumanoidSpec()
    T = clip.n_frames
    angles = np.zeros((T, len(JOINT_NAMES)))
    index = {n: i for i, n in enumerate(JOINT_NAMES)}
    used: set[str] = set()
    residual: dict[str, float] = {}
    # pelvis pitch/roll in the robot frame (heading removed): folded into the hips, since the
    # robot's pelvis stays level while its soles must meet the floor as the human's do
    root = Rotation.from_matrix(np.einsum("ij,tjk,lk->til", C, Rotation.from_quat(clip.root_rot, scalar_first=True).as_matrix(), C))
    yaw = np.unwrap(root.as_euler("ZYX")[:, 0])
    turn_per_cycle = _turn_per_cycle(turn, clip, yaw)
    if fold_pelvis_yaw and T > 2:  # the smoothed heading (a linear trend): the yaw wobble goes to the hips
        ramp = turn_per_cycle * np.arange(T) / T
        yaw = ramp + np.mean(yaw - ramp)
    heading = Rotation.from_euler("Z", yaw[:, None])
    turn = turn_per_cycle if (fold_pelvis_yaw and T > 2) else 0.0
    tilt = (heading.inv() * root).as_matrix()
    for cname, values in clip.joints.items():
        parts = cname.split("_", 1)
        if len(parts) != 2 or parts[0] not in SIDES:
            continue
        side, kind = parts
        if kind in _BALL_MAP:
            names, seq, take = _BALL_MAP[kind]
            R = Rotation.from_quat(values, scalar_first=True).as_matrix()
            Rr = np.einsum("ij,tjk,lk->til", C, R, C)
            if kind == "hip" and fold_pelvis_tilt:
                Rr = np.einsum("tij,tjk->tik", tilt, Rr)
            eul = Rotation.from_matrix(Rr).as_euler(seq)
            for name, k in zip(names, take):
                angles[:, index[f"{side}_{name}"]] = eul[:, k]
            if len(take) < 3:
                left = np.zeros_like(eul)
                left[:, list(take)] = eul[:, list(take)]
                approx = Rotation.from_euler(seq, left).as_matrix()
                err = Rotation.from_matrix(np.einsum("tji,tjk->tik", approx, Rr)).magnitude()
                residual[cname] = float(np.rad2deg(np.sqrt(np.mean(err**2))))
            used.add(cname)
        elif kind in _HINGE_MAP:
            angles[:, index[f"{side}_{_HINGE_MAP[kind]}"]] = -np.asarray(values)
            used.add(cname)
    if lateral not in ("sway", "clip", "lipm"):
        raise ValueError(f"lateral must be 'sway', 'clip' or 'lipm', got {lateral!r}")
    if hip_yaw not in ("clip", "constant"):
        raise ValueError(f"hip_yaw must be 'clip' or 'constant', got {hip_yaw!r}")
    if smooth_harmonics is not None and int(smooth_harmonics) < 1:
        raise ValueError(f"smooth_harmonics must be a positive integer or None, got {smooth_harmonics!r}")
    if hip_yaw == "constant":
        for side in SIDES:
            col = index[f"{side}_hip_yaw"]
            angles[:, col] = angles[:, col].mean()
    if lateral == "lipm":
        w_r = float(stance_half_width) if stance_half_width is not None else spec.hip_offset[0] + 0.006
        angles = _lipm_retarget(angles, w_r, clip.frame_dt * T, float(zmp_gain), float(double_support_mm) * 1e-3, spec, knee_bend=knee_bend, footsteps=footsteps, turn=turn)
    if lateral == "sway":
        from lfdkit.datasets.mocap import lateral_sway

        u, _, _ = lateral_sway(clip)
        if sway_lag and clip.loop:  # delay the sway by a fraction of the cycle (periodic shift)
            k = np.arange(len(u) // 2 + 1)
            u = np.fft.irfft(np.fft.rfft(u) * np.exp(-2j * np.pi * k * float(sway_lag)), n=len(u))
        w_r = float(stance_half_width) if stance_half_width is not None else spec.hip_offset[0] + 0.006
        y_p = float(sway_gain) * (u - u.mean()) * w_r
        angles = frontal_hip_roll(angles, np.column_stack([w_r - y_p, -w_r - y_p]), spec)
    offsets: dict[str, float] = {}
    if level_torso and lateral != "lipm":  # "lipm" places the CoM itself (a lean would lift one sole)
        off = _calibrate_posture(angles, spec, flat_feet, widen=lateral == "clip")
        angles += off
        offsets = {n: float(v) for n, v in zip(JOINT_NAMES, off) if v != 0.0}
    if flat_feet:
        leveled = level_ankles(angles)
        for side in SIDES:
            cols = [index[f"{side}_ankle_pitch"], index[f"{side}_ankle_roll"]]
            dev = np.rad2deg(np.sqrt(np.mean((leveled[:, cols] - angles[:, cols]) ** 2)))
            residual[f"{side}_ankle_vs_level"] = float(dev)
        angles = leveled
    if smooth_harmonics is not None and clip.loop and T > 2 * int(smooth_harmonics) + 2:
        F = np.fft.rfft(angles, axis=0)
        F[int(smooth_harmonics) + 1 :] = 0.0
        angles = np.fft.irfft(F, n=T, axis=0)
    unmapped = tuple(n for n in clip.joints if n not in used)
    if unmapped and warn:
        warnings.warn(f"clip {clip.name!r}: the robot has no joints for {list(unmapped)}; they are ignored", stacklevel=2)
    lo = np.array([joint_range(n)[0] for n in JOINT_NAMES])
    hi = np.array([joint_range(n)[1] for n in JOINT_NAMES])
    clipped = np.clip(angles, lo, hi)
    frac = float(np.mean(np.abs(clipped - angles) > 1e-9))
    scale = (spec.thigh_length + spec.shin_length + spec.ankle_height) / _HUMAN_LEG_LENGTH
    root = (clip.root_pos @ C.T) * scale
    return RetargetedMotion(clip.t, clipped, JOINT_NAMES, clip.frame_dt, clip.loop, root, unmapped, residual, frac, offsets)


def _turn_per_cycle(turn: str | float, clip: Any, yaw: np.ndarray) -> float:
    """The heading change per cycle (rad) that ``turn`` of :func:`retarget_deepmimic` names."""
    if turn == "trend":
        return float(np.polyfit(np.arange(yaw.size), yaw, 1)[0] * yaw.size) if yaw.size > 2 else 0.0
    if turn == "robust":
        from lfdkit.subspace.heading import clip_turn_per_cycle

        return clip_turn_per_cycle(clip)
    if isinstance(turn, str) or turn is None:
        raise ValueError(f"turn must be 'trend', 'robust' or a number (rad per cycle), got {turn!r}")
    from lfdkit.core.validation import check_finite_float

    return check_finite_float(turn, "turn")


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


def _calibrate_posture(angles: np.ndarray, spec: HumanoidSpec, flat_feet: bool = True, widen: bool = True) -> np.ndarray:
    """Constant hip offsets (J,) that let the retargeted motion stand on the robot's soles.

    With the trunk upright (the robot's pelvis is its root) and, for
    ``flat_feet``, the ankles recomputed by :func:`level_ankles`:

    1. the *stance* frames of each leg are those where its sole is the lower one;
    2. (``widen``) per leg, a hip-roll offset puts the stance foot at the robot's hip width
       (human feet tread nearly on a line; the robot's wider soles would collide);
    3. one hip-pitch offset of both legs (a lean about the ankles, which follow)
       puts the centre of mass of the mean posture above the middle of the soles.
    """
    import mujoco
    from scipy.optimize import brentq

    model = mujoco.MjModel.from_xml_string(humanoid_mjcf(spec))
    data = mujoco.MjData(model)
    index = {n: i for i, n in enumerate(JOINT_NAMES)}
    qadr = np.array([model.jnt_qposadr[model.joint(n).id] for n in JOINT_NAMES])
    feet = {s: model.geom(f"{s}_foot").id for s in SIDES}
    J = len(JOINT_NAMES)
    fix = level_ankles if flat_feet else (lambda a: a)

    def soles(Q: np.ndarray) -> np.ndarray:
        """Sole centres, shape (T, 2 sides, 3)."""
        out = np.empty((Q.shape[0], 2, 3))
        for t, q in enumerate(Q):
            data.qpos[:] = model.qpos0
            data.qpos[qadr] = q
            mujoco.mj_kinematics(model, data)
            out[t] = [data.geom_xpos[feet[s]] for s in SIDES]
        return out

    base = fix(angles)
    pos = soles(base)
    off = np.zeros(J)
    for k, side in enumerate(SIDES if widen else ()):
        frames = np.flatnonzero(pos[:, k, 2] <= pos[:, 1 - k, 2])
        frames = frames if frames.size else np.arange(angles.shape[0])
        target = spec.hip_offset[0] * (1.0 if k == 0 else -1.0)
        col = index[f"{side}_hip_roll"]

        def width_error(x: float) -> float:
            o = off.copy()
            o[col] += x
            return float(np.mean(soles(fix(angles[frames] + o))[:, k, 1]) - target)

        try:
            off[col] += brentq(width_error, -0.3, 0.3, xtol=1e-6)
        except ValueError:
            pass

    def com_minus_feet(delta: float) -> float:
        o = off.copy()
        for side in SIDES:
            o[index[f"{side}_hip_pitch"]] -= delta
        q = fix((angles + o).mean(axis=0, keepdims=True))
        p = soles(q)[0]
        mujoco.mj_comPos(model, data)
        return float(data.subtree_com[model.body("torso").id][0] - p[:, 0].mean())

    try:
        delta = float(brentq(com_minus_feet, -0.6, 0.6, xtol=1e-6))
    except ValueError:  # no sign change: keep the legs as they are
        delta = 0.0
    for side in SIDES:
        off[index[f"{side}_hip_pitch"]] -= delta
    return off
