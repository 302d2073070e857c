"""Heading of a walk: the clip's turn rate, the gyro heading feedback law, and its effect on the robot."""

import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lfdkit.datasets.mocap import DEEPMIMIC_TO_Z_UP, MocapClip, load_deepmimic_clip
from lfdkit.robots.humanoid import JOINT_NAMES
from lfdkit.subspace.heading import HeadingFeedback, clip_root_yaw, clip_turn_per_cycle, turn_rate_of_clip
from lfdkit.subspace.retargeting import retarget_deepmimic

YL, YR, PL, PR = (JOINT_NAMES.index(n) for n in ("left_hip_yaw", "right_hip_yaw", "left_hip_pitch", "right_hip_pitch"))


class _Sim:
    control_dt = 0.02


def _synthetic_clip(yaw: np.ndarray, dt: float = 0.03) -> MocapClip:
    """A clip whose root turns by ``yaw`` (rad) about the vertical (the clip's y axis)."""
    R = Rotation.from_euler("y", yaw[:, None]).as_quat(scalar_first=True)
    T = yaw.size
    return MocapClip("synthetic", dt, np.zeros((T, 3)), R, {}, loop=True)


def test_root_yaw_is_the_rotation_about_the_robots_vertical():
    yaw = np.linspace(0.0, 1.0, 20)
    clip = _synthetic_clip(yaw)
    np.testing.assert_allclose(clip_root_yaw(clip), yaw, atol=1e-12)
    # the clip's y axis is the robot's z axis
    np.testing.assert_allclose(DEEPMIMIC_TO_Z_UP @ [0.0, 1.0, 0.0], [0.0, 0.0, 1.0])


def test_turn_per_cycle_ignores_a_seam_jump_and_recovers_the_rate():
    rng = np.random.default_rng(0)
    T, dt, rate = 38, 0.03, 0.2  # rad/s
    t = np.arange(T) * dt
    wobble = 0.05 * np.sin(2 * np.pi * t / (T * dt)) + 0.002 * rng.standard_normal(T)
    yaw = rate * t + wobble
    clean = _synthetic_clip(yaw, dt)
    # without a jump: the end-to-end change over T - 1 intervals, per cycle of T frames
    assert clip_turn_per_cycle(clean) == pytest.approx((yaw[-1] - yaw[0]) * T / (T - 1), rel=1e-9)
    assert turn_rate_of_clip(clean) == pytest.approx(rate, abs=0.02)
    # a seam where the yaw restarts (a mirrored half cycle) is not a turn
    seamed = yaw.copy()
    seamed[19:] += 0.13
    assert turn_rate_of_clip(_synthetic_clip(seamed, dt)) == pytest.approx(rate, abs=0.02)
    assert turn_rate_of_clip(_synthetic_clip(seamed, dt)) == pytest.approx(turn_rate_of_clip(clean), abs=0.01)
    # the end-to-end change reads the seam as a turn
    assert (seamed[-1] - seamed[0]) / ((T - 1) * dt) > rate + 0.1


def test_turn_of_the_deepmimic_clips():
    walk, left = load_deepmimic_clip("walk"), load_deepmimic_clip("turn_left0")
    # walk's root travels straight (its chord along +x) while its yaw ends 7 degrees up (a seam)
    yaw = clip_root_yaw(walk)
    chord = (walk.root_pos[-1] - walk.root_pos[0]) @ DEEPMIMIC_TO_Z_UP.T
    assert abs(np.degrees(np.arctan2(chord[1], chord[0]))) < 1.0
    assert np.degrees(yaw[-1] - yaw[0]) > 6.0
    assert abs(np.degrees(clip_turn_per_cycle(walk))) < 1.0
    # turn_left0 turns left by its root yaw change, about 30 degrees a cycle of 1.27 s
    y = clip_root_yaw(left)
    T = left.n_frames
    assert clip_turn_per_cycle(left) == pytest.approx((y[-1] - y[0]) * T / (T - 1), rel=1e-9)
    assert np.degrees(turn_rate_of_clip(left)) == pytest.approx(30.8 / (T * left.frame_dt), rel=0.02)


def test_feedback_sign_saturation_and_reset():
    fb = HeadingFeedback(target_rate=0.5, gain=0.5, integral_gain=0.0, max_yaw=0.15)
    fb.reset(_Sim())
    # the robot stands still while the target turns left: steering grows positive, then saturates
    u = [fb.steering(t, np.zeros(3)) for t in range(100)]
    assert u[0] == 0.0 and u[1] == pytest.approx(0.5 * 0.5 * 0.02)
    assert np.all(np.diff(u) >= 0.0) and max(u) == pytest.approx(0.15)
    # turning left faster than the target: steering negative (to the right)
    fb.reset(_Sim())
    u = [fb.steering(t, np.array([0.0, 0.0, 1.0])) for t in range(10)]
    assert np.all(np.array(u[1:]) < 0.0)
    assert fb.heading_[-1] == pytest.approx(1.0 * 9 * 0.02)
    # reset clears heading, integral and the recorded history
    fb.reset(_Sim())
    assert fb.heading_.size == 0 and fb.steering(0, np.array([0.0, 0.0, 3.0])) == 0.0
    # the integral removes a steady error that the proportional term leaves
    fb = HeadingFeedback(gain=0.0, integral_gain=1.0, max_yaw=1.0)
    fb.reset(_Sim())
    u = [fb.steering(t, np.array([0.0, 0.0, -0.1])) for t in range(11)]
    e = 0.1 * 0.02 * np.arange(11)
    assert u[-1] == pytest.approx(0.02 * e.sum())
    # the target starts turning at start_s
    fb = HeadingFeedback(target_rate=0.5, gain=1.0, integral_gain=0.0, start_s=0.1)
    fb.reset(_Sim())
    u = [fb.steering(t, np.zeros(3)) for t in range(8)]
    np.testing.assert_allclose(u, 0.5 * np.maximum(0.0, 0.02 * np.arange(8) - 0.1), atol=1e-15)
    with pytest.raises(ValueError, match="start_s"):
        HeadingFeedback(start_s=-1.0)
    with pytest.raises(ValueError, match="max_yaw"):
        HeadingFeedback(max_yaw=0.0)
    with pytest.raises(ValueError, match="target_rate"):
        HeadingFeedback(target_rate=float("nan"))


def test_feedback_turns_the_hip_yaws_in_antiphase_with_the_leg_split():
    fb = HeadingFeedback(target_rate=0.0, gain=1.0, integral_gain=0.0, max_yaw=0.2, window_s=2.0)
    fb.reset(_Sim())
    n = 300
    t = np.arange(n)
    split = 0.4 * np.sin(2 * np.pi * t * 0.02 / 1.2)  # pitch_right - pitch_left: + when the left thigh leads
    dyl, dyr, sig = np.zeros(n), np.zeros(n), np.zeros(n)
    for k in range(n):
        q = np.zeros(len(JOINT_NAMES))
        q[PL], q[PR] = -0.2 - split[k] / 2, -0.2 + split[k] / 2
        gyro = np.array([0.0, 0.0, -0.5 if k < 10 else 0.0])  # turned right: heading error > 0
        out = fb.command(k, q, gyro)
        dyl[k], dyr[k] = out[YL] - q[YL], out[YR] - q[YR]
        sig[k] = np.sign(split[k])
        assert np.array_equal(np.delete(out, [YL, YR]), np.delete(q, [YL, YR]))
    u = fb.steering_
    assert np.all(u[10:] > 0.0)
    np.testing.assert_allclose(dyl, -dyr)
    late = slice(150, n)  # after the running statistics settle
    # the left hip turns left (yaw +) while the left leg leads, by up to the steering amplitude
    assert np.corrcoef(dyl[late], split[late])[0, 1] > 0.95
    assert np.max(np.abs(dyl[late])) == pytest.approx(u[-1], rel=0.05)


def test_feedback_holds_the_heading_of_a_walk_that_turns_by_itself():
    from lfdkit.robots.humanoid import HumanoidSim
    from lfdkit.subspace.learning import NominalController, build_gait, run_episode
    from lfdkit.subspace.walk import PRESETS, make_spec

    p = PRESETS["balanced"]
    spec = make_spec("balanced")
    clip = load_deepmimic_clip("walk")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        # footholds that turn left by 0.13 rad (7.4 degrees) a cycle
        motion = retarget_deepmimic(clip, spec, **{**p.retarget, "turn": 0.13})
    gait = build_gait(motion.angles, motion.dt * len(motion.angles), p.n_components, p.n_harmonics, phase_clock=p.phase_clock, phase_plane=p.phase_plane)
    sim = HumanoidSim(spec)
    ctrl = NominalController(gait.embedding.g, gait.phase_rate * sim.control_dt)
    free = run_episode(sim, gait, ctrl, 1.0, 5.0, 2.0)
    hook = HeadingFeedback()
    held = run_episode(sim, gait, ctrl, 1.0, 5.0, 2.0, hooks=[hook])
    assert not free.fell and not held.fell
    assert free.heading_change_deg > 12.0  # the pattern turns left
    assert abs(held.heading_change_deg) < 0.4 * free.heading_change_deg
    # the estimate (integrated gyro z) follows the torso's heading
    assert np.degrees(hook.heading_[-1]) == pytest.approx(held.heading_change_deg, abs=3.0)
    assert held.gyro_rms < 1.25 * free.gyro_rms


def test_retargeting_turn_option_sets_the_footholds_heading_change():
    from lfdkit.subspace.walk import PRESETS

    clip = load_deepmimic_clip("walk")
    opts = PRESETS["balanced"].retarget
    col = JOINT_NAMES.index("left_hip_yaw")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        trend = retarget_deepmimic(clip, **{**opts, "turn": "trend"})
        robust = retarget_deepmimic(clip, **{**opts, "turn": "robust"})
        straight = retarget_deepmimic(clip, **{**opts, "turn": 0.0})
        wide = retarget_deepmimic(clip, **{**opts, "turn": 0.3})
    # the line through walk's root yaw climbs 7 degrees a cycle: the footholds turn, the hip yaw sweeps
    y = clip_root_yaw(clip)
    T = y.size
    slope = np.polyfit(np.arange(T), y, 1)[0] * T
    assert np.degrees(slope) > 6.0
    sweep = np.ptp(trend.angles[:, col])
    assert 0.5 * slope < sweep < 1.01 * slope
    # a straight cycle holds the hip yaw; walk's robust turn is within 0.05 degrees of straight
    assert np.ptp(straight.angles[:, col]) < 1e-9
    assert np.ptp(robust.angles[:, col]) < np.radians(0.05)
    assert 0.5 * 0.3 < np.ptp(wide.angles[:, col]) < 1.01 * 0.3
    for bad in ("left", float("inf"), None):
        with pytest.raises(ValueError, match="turn must be"):
            retarget_deepmimic(clip, warn=False, turn=bad)


def test_heading_estimate_is_the_yaw_of_the_integrated_attitude():
    # a torso that yaws at 0.3 rad/s while it rolls and pitches like a walk: R_t = Rz(psi) Ry(theta) Rx(phi)
    n, dt = 400, 0.02
    t = np.arange(n + 1) * dt
    psi, theta, phi = 0.3 * t, 0.15 * np.sin(2 * np.pi * t / 1.27 + 1.0), 0.2 * np.sin(2 * np.pi * t / 1.27)
    R = Rotation.from_euler("ZYX", np.column_stack([psi, theta, phi]))
    R = R[0].inv() * R  # start at the identity, as the estimate does
    gyro = (R[:-1].inv() * R[1:]).as_rotvec() / dt  # body-frame angular velocity, constant over each step
    fb = HeadingFeedback()
    fb.reset(_Sim())
    for k in range(n + 1):
        fb.steering(k, gyro[k - 1] if k else np.zeros(3))
    truth = np.unwrap(R.as_euler("ZYX")[:, 0])
    np.testing.assert_allclose(fb.heading_, truth, atol=1e-9)
    # integrating the body z rate alone does not give the heading
    assert abs(np.sum(gyro[:, 2]) * dt - truth[-1]) > 0.01
