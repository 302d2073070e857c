"""Lateral pushes on the walking humanoid: the force, the protocol's determinism, falls, bad input."""

import numpy as np
import pytest

from lfdkit.robots.humanoid import HumanoidSim
from lfdkit.subspace.learning import NominalController, run_episode
from lfdkit.robots.humanoid import JOINT_NAMES
from lfdkit.subspace.balance import RollFeedback
from lfdkit.subspace.pushes import LateralPush, PushReport, push_trials
from lfdkit.subspace.walk import make_spec, prepare_gait


@pytest.fixture(scope="module")
def walk():
    spec = make_spec("balanced")
    gait, _ = prepare_gait("walk", spec=spec, retarget="balanced")
    sim = HumanoidSim(spec)

    def make_controller():
        return NominalController(lambda p: gait.embedding.g(p), gait.phase_rate * sim.control_dt, clock=gait.clock)

    return sim, gait, make_controller


class _COMVelocity:
    """Hook recording the centre-of-mass velocity and the heading before every step."""

    def reset(self, sim):
        self.v, self.heading = [], []

    def before_step(self, t, sim):
        self.v.append(sim.com_velocity())
        self.heading.append(sim.torso_heading())


def test_free_flight_momentum_change_is_the_impulse(walk):
    # lifted off the floor, only gravity and the push act: m dv_xy = J exactly (to one physics step of lag
    # in the velocity read-out, which the extra control steps after the push remove)
    sim, _, _ = walk
    sim.reset()
    yaw = 0.6
    sim.data.qpos[2] += 1.0
    sim.data.qpos[3:7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
    sim._mj.mj_forward(sim.model, sim.data)
    q = sim.joint_positions()
    v0 = sim.com_velocity()
    push = LateralPush(impulse=1.5, t=0.0, duration=0.1, direction=-1)
    push.reset(sim)
    for t in range(8):
        push.before_step(t, sim)
        sim.step(q)
    dv = sim.com_velocity() - v0
    psi = sim.torso_heading()
    assert push.applied_t == 0.0
    expected = -1.5 / sim.mass * np.array([-np.sin(yaw), np.cos(yaw)])
    np.testing.assert_allclose(dv[:2], expected, atol=0.01 * 1.5 / sim.mass)
    assert abs(psi - yaw) < 0.3  # the heading the force was aimed from
    np.testing.assert_array_equal(sim.data.xfrc_applied, 0.0)  # cleared after the push


def test_push_while_walking_moves_the_robot_sideways(walk):
    # on the floor, friction at the stance foot takes a part of the impulse, never adds to it
    sim, gait, mk = walk
    J, tp = 1.0, 1.0
    r0, r1 = _COMVelocity(), _COMVelocity()
    run_episode(sim, gait, mk(), 1.0, tp + 0.3, hooks=[r0])
    push = LateralPush(J, tp, 0.1, +1)
    run_episode(sim, gait, mk(), 1.0, tp + 0.3, hooks=[push, r1])
    k = int(round(tp / sim.control_dt))
    assert push.applied_t == pytest.approx(tp)
    np.testing.assert_allclose(r0.v[k - 1], r1.v[k - 1])  # nothing before the push
    dv = np.asarray(r1.v[k + 6]) - np.asarray(r0.v[k + 6])
    psi = r1.heading[k]
    left = np.array([-np.sin(psi), np.cos(psi)])
    ratio = dv[:2] @ left / (J / sim.mass)
    assert 0.75 < ratio < 1.02
    assert abs(dv[:2] @ np.array([left[1], -left[0]])) < 0.1 * J / sim.mass
    np.testing.assert_allclose(np.linalg.norm(push.force), J / 0.1)


def test_zero_impulse_leaves_the_episode_identical(walk):
    sim, gait, mk = walk
    a = run_episode(sim, gait, mk(), 1.0, 1.5)
    b = run_episode(sim, gait, mk(), 1.0, 1.5, hooks=[LateralPush(0.0, 0.5)])
    np.testing.assert_array_equal(a.gyro, b.gyro)
    np.testing.assert_array_equal(a.xy, b.xy)


def test_big_push_makes_it_fall_and_reset_cancels_a_push(walk):
    sim, gait, mk = walk
    ep = run_episode(sim, gait, mk(), 1.0, 3.0, hooks=[LateralPush(6.0, 1.0, direction=-1)])
    assert ep.fell and 1.0 < ep.fall_time < 3.0
    # a push still acting when the robot is reset is cancelled
    sim.reset()
    sim.push(np.array([0.0, 200.0, 0.0]), 1.0)
    g_reset = sim.reset()
    fresh = HumanoidSim(sim.spec)
    np.testing.assert_array_equal(g_reset, fresh.reset())
    np.testing.assert_array_equal(sim.step(np.zeros(sim.n_joints)), fresh.step(np.zeros(sim.n_joints)))


def test_same_seed_same_pushes(walk):
    sim, gait, mk = walk
    kw = dict(impulse_range=(0.2, 0.5), time_range=(0.05, 0.2), after_s=0.2)
    a = push_trials(sim, gait, mk, 1.0, n_pushes=3, seed=7, **kw)
    b = push_trials(sim, gait, mk, 1.0, n_pushes=3, seed=7, **kw)
    c = push_trials(sim, gait, mk, 1.0, n_pushes=2, seed=7, **kw)
    d = push_trials(sim, gait, mk, 1.0, n_pushes=2, seed=8, **kw)
    assert isinstance(a, PushReport)
    assert a.to_dict() == b.to_dict()
    assert [(p.impulse, p.t, p.direction) for p in c.pushes] == [(p.impulse, p.t, p.direction) for p in a.pushes[:2]]
    assert [p.impulse for p in d.pushes] != [p.impulse for p in c.pushes]
    for p in a.pushes:
        assert 0.2 <= p.impulse <= 0.5 and 0.05 <= p.t <= 0.2 and p.direction in (1, -1)
    rec = a.to_dict()
    assert rec["n_pushes"] == 3 and rec["mass_kg"] == pytest.approx(sim.mass)
    assert rec["survival"] == pytest.approx(np.mean([p["survived"] for p in rec["pushes"]]))
    assert set(rec["pushes"][0]) == {"impulse", "t", "direction", "survived", "fall_time"}


def test_big_pushes_give_zero_survival(walk):
    sim, gait, mk = walk
    r = push_trials(sim, gait, mk, 1.0, n_pushes=1, impulse_range=(6.0, 6.0), time_range=(1.0, 1.0), after_s=2.0)
    assert r.survival == 0.0 and r.pushes[0].fall_time > 1.0 and not r.pushes[0].survived


def test_roll_feedback_adds_the_roll_rate_to_the_ankle_rolls(walk):
    sim, _, _ = walk
    fb = RollFeedback(gain=0.2, start_s=1.0)
    fb.reset(sim)
    q = np.linspace(-0.3, 0.3, len(JOINT_NAMES))
    gyro = np.array([0.5, -0.7, 0.9])
    np.testing.assert_array_equal(fb.command(49, q, gyro), q)  # before start_s
    out = fb.command(50, q, gyro)
    cols = [JOINT_NAMES.index("left_ankle_roll"), JOINT_NAMES.index("right_ankle_roll")]
    np.testing.assert_allclose(out[cols] - q[cols], 0.2 * 0.5)
    np.testing.assert_array_equal(np.delete(out, cols), np.delete(q, cols))


def test_roll_feedback_survives_a_push_the_pattern_falls_from(walk):
    # the same push (1.2-1.7 N s at 3.2 s give the same two outcomes) with and without the ankle feedback
    sim, gait, mk = walk
    push = LateralPush(1.4, 3.2, 0.1, -1)
    plain = run_episode(sim, gait, mk(), 1.0, 7.2, hooks=[push])
    damped = run_episode(sim, gait, mk(), 1.0, 7.2, hooks=[RollFeedback(), push])
    assert plain.fell and plain.fall_time > 3.2
    assert not damped.fell


@pytest.mark.parametrize("kwargs", [dict(gain=-0.1), dict(gain=float("inf")), dict(start_s=-1.0)])
def test_roll_feedback_refuses_bad_input(kwargs):
    with pytest.raises(ValueError, match="RollFeedback"):
        RollFeedback(**kwargs)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(impulse=-1.0, t=1.0), "impulse"),
        (dict(impulse=1.0, t=float("nan")), r"LateralPush\.t"),
        (dict(impulse=1.0, t=-1.0), r"LateralPush\.t"),
        (dict(impulse=1.0, t=1.0, duration=0.0), "duration"),
        (dict(impulse=1.0, t=1.0, direction=0), "direction"),
        (dict(impulse=1.0, t=1.0, direction=True), "direction"),
        (dict(impulse="big", t=1.0), "impulse"),
    ],
)
def test_lateral_push_refuses_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        LateralPush(**kwargs)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(n_pushes=0), "n_pushes"),
        (dict(n_pushes=2.5), "n_pushes"),
        (dict(impulse_range=(2.0, 1.0)), "impulse_range"),
        (dict(impulse_range=3.0), "impulse_range"),
        (dict(time_range=(-1.0, 2.0)), "time_range"),
        (dict(after_s=0.0), "after_s"),
        (dict(seed=1.5), "seed"),
    ],
)
def test_push_trials_refuses_bad_input(walk, kwargs, match):
    sim, gait, mk = walk
    with pytest.raises(ValueError, match=match):
        push_trials(sim, gait, mk, 1.0, **kwargs)
    with pytest.raises(ValueError, match="make_controller"):
        push_trials(sim, gait, None, 1.0)


def test_sim_push_refuses_bad_input(walk):
    sim, _, _ = walk
    with pytest.raises(ValueError, match="force"):
        sim.push(np.zeros(2), 0.1)
    with pytest.raises(ValueError, match="duration"):
        sim.push(np.zeros(3), 0.0)
