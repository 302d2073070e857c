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

from lfdkit.robots.humanoid import JOINT_NAMES, SIDES, HumanoidSpec, frontal_hip_roll, humanoid_mjcf, joint_range, level_ankles
from lfdkit.subspace.lipm import _lipm_retarget, lipm_sway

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
