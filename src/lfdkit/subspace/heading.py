"""Heading of a walk: the human clip's turn rate and a gyro-based heading feedback for the robot.

The subspace learner (Chalodhorn et al. 2007, 2010) treats the robot as a black
box that takes postures and returns gyro readings.  An open-loop pattern does
not hold a heading by itself: the footholds of an asymmetric pattern, servo
lag and sole slip about the vertical make it turn slowly.
:class:`HeadingFeedback` closes that loop with the robot's own gyroscope and,
like the learner, no dynamic model: the heading is the integral of the measured
yaw rate (dead reckoning; a gyro bias ``b`` would drift it by ``b t``) and the
hip yaws steer the next footholds.  :func:`turn_rate_of_clip` gives the rate
the clip's human turned at, the target for a turning clip.

    >>> from lfdkit.subspace.heading import HeadingFeedback, turn_rate_of_clip
    >>> from lfdkit.datasets.mocap import load_deepmimic_clip          # doctest: +SKIP
    >>> rate = turn_rate_of_clip(load_deepmimic_clip("turn_left0"))    # doctest: +SKIP
    >>> hook = HeadingFeedback(target_rate=rate)                       # doctest: +SKIP
    >>> episode = run_episode(sim, gait, controller, 1.0, hooks=[hook])  # doctest: +SKIP
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.core.validation import check_finite_float, check_positive
from lfdkit.robots.humanoid import JOINT_NAMES
from lfdkit.stats.quaternion import quat_from_rotvec, quat_multiply

__all__ = ["clip_root_yaw", "clip_turn_per_cycle", "turn_rate_of_clip", "HeadingFeedback"]

_JUMP_MIN = np.deg2rad(3.0)  # a frame-to-frame yaw step smaller than this is never a jump
_JUMP_SIGMAS = 5.0


def clip_root_yaw(clip: Any) -> np.ndarray:
    """Unwrapped yaw (rad) of the clip's root (pelvis) forward axis in the z-up frame, shape (T,).

    ``psi_t = atan2(R_t[1, 0], R_t[0, 0])`` with ``R_t = C R_clip,t C^T`` and
    ``C`` = :data:`lfdkit.datasets.mocap.DEEPMIMIC_TO_Z_UP`.
    """
    from scipy.spatial.transform import Rotation

    from lfdkit.datasets.mocap import DEEPMIMIC_TO_Z_UP as C

    R = np.einsum("ij,tjk,lk->til", C, Rotation.from_quat(clip.root_rot, scalar_first=True).as_matrix(), C)
    return np.unwrap(np.arctan2(R[:, 1, 0], R[:, 0, 0]))


def clip_turn_per_cycle(clip: Any) -> float:
    """Heading change (rad, + = left) of the clip's human over one cycle of ``T`` frames.

    The mean frame-to-frame root yaw increment ``d_t = psi_{t+1} - psi_t`` times
    ``T``, leaving out isolated jumps: increments further than
    ``max(5 sigma, 3 deg)`` from the median, with ``sigma = 1.4826 MAD`` (a robust
    standard deviation).  A clip assembled from a mirrored half cycle restarts its
    pelvis yaw at the seam (DeepMimic's ``walk`` jumps by 7 degrees there although
    its root travels in a straight line); the end-to-end change ``psi_{T-1} - psi_0``
    would count that jump as a turn.  For a clip without jumps the result is
    ``(psi_{T-1} - psi_0) T / (T - 1)``.  Meant for walking clips (the yaw of a
    spin or a roll is all jumps).
    """
    yaw = clip_root_yaw(clip)
    T = yaw.size
    if T < 2:
        return 0.0
    d = np.diff(yaw)
    med = float(np.median(d))
    sigma = 1.4826 * float(np.median(np.abs(d - med)))
    keep = np.abs(d - med) <= max(_JUMP_SIGMAS * sigma, _JUMP_MIN)
    return float(np.mean(d[keep]) * T) if keep.any() else 0.0


def turn_rate_of_clip(clip: Any) -> float:
    """The human's turn rate (rad/s, + = left): :func:`clip_turn_per_cycle` over the cycle's duration ``T dt``.

    Use it as :class:`HeadingFeedback`'s ``target_rate`` when the robot plays
    the clip at its own cycle duration.  The human's heading change over a walk
    of ``n`` cycles is ``n`` times :func:`clip_turn_per_cycle`.
    """
    return clip_turn_per_cycle(clip) / (clip.n_frames * clip.frame_dt)


class HeadingFeedback:
    """Hold ``heading(t) = target_rate * max(0, t - start_s)`` with the gyro and the hip yaws (a :func:`run_episode` hook).

    The heading estimate is the yaw of the torso attitude integrated from the
    measured angular velocity (the torso gyro ``omega`` (3,), rad/s in the torso
    frame: the robot's own IMU, no dynamic model), as a unit quaternion
    starting from the identity: ``q_{t+1} = q_t (x) exp(omega_t dt / 2)`` and
    ``psi_hat_t = atan2(2 (w z + x y), 1 - 2 (y^2 + z^2))``, unwrapped.  (Integrating
    ``omega_z`` alone mistakes the rolling and pitching of a walk for yaw: 4 to 6
    degrees over 20 s of walking.)  The error is
    ``e_t = target_rate * max(0, t dt - start_s) - psi_hat_t``.  A steering amplitude

        ``u_t = clip(gain * e_t + integral_gain * sum_{k<=t} e_k dt, -max_yaw, max_yaw)``

    turns the hip yaws in antiphase with the legs' fore-aft split:

        ``yaw_left += u_t sigma_t``,  ``yaw_right -= u_t sigma_t``,
        ``sigma_t = clip((x_t - m_t) / (sqrt(2) s_t), -1, 1)``,

    where ``x_t = pitch_right - pitch_left`` is the commanded hip-pitch split
    (positive when the left thigh is ahead) and ``m_t``, ``s_t`` its running
    mean and standard deviation (exponential averages over ``window_s``).  At
    a left touchdown (``sigma = +1``) the landing left foot is turned by ``2 u``
    with respect to the right; over the following stance its hip yaw goes from
    ``+u`` to ``-u``, which turns the pelvis by ``2 u`` over that foot, and the
    right foot lands turned by ``2 u`` again: the gait turns by about ``4 u``
    per cycle, left for ``u > 0``.  This is the footstep turn of a walking
    pattern (foot yaw fixed in stance, moving in swing) with its size set by
    the heading error.  The offset is added to the posture command after the
    controller's action, so it works with any controller.

    Parameters
    ----------
    target_rate : float, default 0.0
        Wanted yaw rate (rad/s, + = left); :func:`turn_rate_of_clip` for a turning clip.
    gain : float, default 0.25
        Steering amplitude per radian of heading error (rad/rad).
    integral_gain : float, default 0.1
        Per radian-second of accumulated error (1/s): removes the steady error
        of a pattern that turns by itself.
    max_yaw : float, default 0.1
        Saturation of ``u`` (rad).  The steering costs gyro: the defaults
        (gain, integral gain, saturation) are the best measured on the
        ``balanced`` walk refined by :func:`lfdkit.subspace.refinement.refine_pattern`
        with this hook and :class:`lfdkit.subspace.balance.RollFeedback` on
        every episode: 0.5 / 0.2 / 0.15 left the refined walk at 0.79 of the
        unoptimised gyro RMS, these at 0.77 (one held-out seed, the same
        refinement); with the refinement's defaults 0.70 (median of three),
        the straight walk within 1 degree of its heading and ``turn_left0``
        turning 463-464 degrees in 20 s (the human: 486).
    start_s : float, default 0.0
        When the target starts turning (s).  A walk whose amplitude ramps up
        linearly over ``ramp_s`` (:func:`~lfdkit.subspace.learning.run_episode`)
        covers ``t - ramp_s / 2`` full-amplitude seconds by time ``t``; with
        ``start_s = ramp_s / 2`` a turning robot is not asked to turn before it
        steps (measured on ``turn_left0``, 11 ramps: 0 falls instead of 5).
    window_s : float, default 2.0
        Time constant of the running mean / deviation of the hip-pitch split (s);
        longer than a gait cycle, so that ``m_t`` and ``s_t`` hardly ripple.

    Attributes
    ----------
    heading_ : ndarray, shape (n,)
        ``psi_hat`` at every command of the last episode (rad).
    steering_ : ndarray, shape (n,)
        ``u`` at every command (rad).
    """

    def __init__(
        self,
        target_rate: float = 0.0,
        gain: float = 0.25,
        integral_gain: float = 0.1,
        max_yaw: float = 0.1,
        start_s: float = 0.0,
        window_s: float = 2.0,
    ):
        self.target_rate = check_finite_float(target_rate, "target_rate")
        self.gain = check_positive(gain, "gain", strict=False)
        self.integral_gain = check_positive(integral_gain, "integral_gain", strict=False)
        self.max_yaw = check_positive(max_yaw, "max_yaw")
        self.start_s = check_positive(start_s, "start_s", strict=False)
        self.window_s = check_positive(window_s, "window_s")
        self._cols = tuple(JOINT_NAMES.index(n) for n in ("left_hip_yaw", "right_hip_yaw", "left_hip_pitch", "right_hip_pitch"))
        self.reset(None)

    def reset(self, sim: Any = None) -> None:
        """Start a new episode: zero heading, error integral and split statistics; ``dt`` from ``sim.control_dt``."""
        if sim is not None:
            self.dt = check_positive(sim.control_dt, "sim.control_dt")
        elif not hasattr(self, "dt"):
            self.dt = 0.02
        self._psi = 0.0
        self._q = np.array([1.0, 0.0, 0.0, 0.0])
        self._integral = 0.0
        self._mean = None
        self._var = 0.0
        self._headings: list[float] = []
        self._steering: list[float] = []

    def steering(self, t: int, gyro: np.ndarray) -> float:
        """Update the heading estimate with the reading ``gyro`` (3,) (rad/s) before step ``t``; return ``u_t`` (rad)."""
        if t > 0:
            q = quat_multiply(self._q, quat_from_rotvec(np.asarray(gyro, dtype=np.float64) * self.dt))
            self._q = w, x, y, z = q / np.linalg.norm(q)
            yaw = float(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))
            self._psi += (yaw - self._psi + np.pi) % (2.0 * np.pi) - np.pi
        e = self.target_rate * max(0.0, t * self.dt - self.start_s) - self._psi
        self._integral += e * self.dt
        u = float(np.clip(self.gain * e + self.integral_gain * self._integral, -self.max_yaw, self.max_yaw))
        if self.integral_gain > 0.0 and abs(u) >= self.max_yaw:  # anti-windup: no integration while saturated
            self._integral -= e * self.dt
        self._headings.append(self._psi)
        self._steering.append(u)
        return u

    def phase_signal(self, q: np.ndarray) -> float:
        """``sigma`` in [-1, 1] of a posture command (J,): the normalised hip-pitch split (+1: left thigh ahead)."""
        _, _, pl, pr = self._cols
        x = float(q[pr] - q[pl])
        a = min(1.0, self.dt / self.window_s)
        if self._mean is None:
            self._mean = x
        dx = x - self._mean
        self._mean += a * dx
        self._var = (1.0 - a) * (self._var + a * dx * dx)
        s = np.sqrt(2.0 * self._var)
        return 0.0 if s < 1e-6 else float(np.clip((x - self._mean) / s, -1.0, 1.0))

    def command(self, t: int, q: np.ndarray, gyro: np.ndarray) -> np.ndarray:
        """The posture command (J,) with the steering added to the hip yaws (``gyro`` (3,): the last reading)."""
        u = self.steering(t, gyro)
        sigma = self.phase_signal(q)
        yl, yr = self._cols[0], self._cols[1]
        q = np.array(q, dtype=np.float64, copy=True)
        q[yl] += u * sigma
        q[yr] -= u * sigma
        return q

    @property
    def heading_(self) -> np.ndarray:
        return np.asarray(self._headings)

    @property
    def steering_(self) -> np.ndarray:
        return np.asarray(self._steering)

    def __repr__(self) -> str:
        return f"HeadingFeedback(target_rate={self.target_rate!r}, gain={self.gain!r}, integral_gain={self.integral_gain!r}, max_yaw={self.max_yaw!r}, start_s={self.start_s!r}, window_s={self.window_s!r})"
