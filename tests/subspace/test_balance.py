"""Learned lateral balance feedback: the hook's offsets, the phase-locked reference, the gains' file form, the search."""

import json

import numpy as np
import pytest

from lfdkit.robots.humanoid import JOINT_NAMES, HumanoidSim
from lfdkit.subspace.balance import BalanceConfig, BalanceFeedback, BalanceGains, learn_balance, phase_locked_roll, training_push_seed
from lfdkit.subspace.cylindrical import fourier_basis
from lfdkit.subspace.heading import HeadingFeedback
from lfdkit.subspace.learning import NominalController
from lfdkit.subspace.walk import balance_gains, make_spec, prepare_gait, walk_hooks

HIP_L, HIP_R = JOINT_NAMES.index("left_hip_roll"), JOINT_NAMES.index("right_hip_roll")
ANK = [JOINT_NAMES.index("left_ankle_roll"), JOINT_NAMES.index("right_ankle_roll")]


class _Soles:
    """A simulator stand-in with settable touch-sensor forces (left, right) in N."""

    control_dt = 0.02

    def __init__(self, contacts):
        self.contacts = np.asarray(contacts, dtype=float)

    def foot_contacts(self):
        return self.contacts


def test_offsets_follow_the_gains_and_only_the_swing_hip_steps():
    q = np.linspace(-0.1, 0.1, len(JOINT_NAMES))
    gyro = np.array([0.4, -0.3, 0.2])
    zero = BalanceFeedback(start_s=0.0)
    zero.reset(_Soles([50.0, 0.0]))
    np.testing.assert_array_equal(zero.command(5, q, gyro), q)
    for contacts, swing in (([0.0, 60.0], HIP_L), ([60.0, 0.5], HIP_R), ([30.0, 30.0], None)):
        hook = BalanceFeedback(BalanceGains(ankle_gain=0.2, step_gain=-0.5), start_s=0.0, tau_s=0.0)
        hook.reset(_Soles(contacts))
        out = hook.command(5, q, gyro)
        dq = out - q
        np.testing.assert_allclose(dq[ANK], 0.2 * 0.4)
        expected = np.zeros(len(q))
        expected[ANK] = 0.2 * 0.4
        if swing is not None:
            expected[swing] = -0.5 * 0.4  # no reference: the deviation is the roll rate itself
        np.testing.assert_allclose(dq, expected, atol=1e-15)
    late = BalanceFeedback(BalanceGains(ankle_gain=0.2), start_s=1.0)
    late.reset(_Soles([0.0, 60.0]))
    np.testing.assert_array_equal(late.command(49, q, gyro), q)  # 0.98 s: before start_s
    assert not np.array_equal(late.command(50, q, gyro), q)


def test_the_step_reacts_to_the_deviation_from_the_reference_through_the_low_pass():
    step = 0.1
    ref = np.zeros(5)
    ref[[1, 3]] = (0.3, -0.2)  # omega_ref = 0.3 cos(theta) - 0.2 sin(theta)
    hook = BalanceFeedback(BalanceGains(0.0, 1.0, tuple(ref), step), start_s=0.0, tau_s=0.1)
    hook.reset(_Soles([0.0, 60.0]))
    q = np.zeros(len(JOINT_NAMES))
    a = 0.02 / 0.1
    e_bar = 0.0
    for t in range(1, 30):
        omega = float(fourier_basis(np.array([(t - 1) * step]), 2)[0] @ ref) + (0.5 if t >= 10 else 0.0)
        e_bar += a * (0.5 if t >= 10 else 0.0) - a * e_bar
        out = hook.command(t, q, np.array([omega, 0.0, 0.0]))
        assert out[HIP_L] == pytest.approx(e_bar, abs=1e-12)  # the rocking of the pattern itself moves no foot
    assert out[HIP_L] > 0.45  # the step answers a sustained deviation


def test_phase_locked_roll_recovers_the_rocking():
    rng = np.random.default_rng(0)
    step = 2 * np.pi / 63.3
    theta = np.arange(2000) * step
    true = np.zeros(21)
    true[[0, 1, 11, 2]] = (0.01, 0.5, -0.3, 0.1)
    G = np.zeros((2000, 3))
    G[:, 0] = fourier_basis(theta, 10) @ true + 0.05 * rng.standard_normal(2000)
    np.testing.assert_allclose(phase_locked_roll(G, step), true, atol=5 * 0.05 * np.sqrt(2 / 1850))
    with pytest.raises(ValueError, match="T > "):
        phase_locked_roll(G[:200], step)


def test_gains_round_trip_through_json_and_bad_ones_are_refused():
    g = BalanceGains(0.15, -0.05, (0.1, 0.2, -0.3), 0.099)
    back = BalanceGains.from_dict(json.loads(json.dumps(g.to_dict())))
    assert back == g
    assert balance_gains({"balance": {"gains": g.to_dict()}}) == g and balance_gains({}) is None
    with pytest.raises(ValueError, match="2M \\+ 1"):
        BalanceGains.from_dict({**g.to_dict(), "reference": [0.1, 0.2]})
    with pytest.raises(ValueError, match="ankle_gain"):
        BalanceGains.from_dict({**g.to_dict(), "ankle_gain": float("nan")})
    with pytest.raises(ValueError, match="must be a dict"):
        BalanceGains.from_dict([0.1])
    with pytest.raises(ValueError, match="BalanceGains"):
        BalanceFeedback(gains=(0.1, 0.2))
    with pytest.raises(ValueError, match="foot_contacts"):
        BalanceFeedback(BalanceGains(step_gain=0.1)).reset(type("Plant", (), {"control_dt": 0.02})())
    assert training_push_seed(2) == 1002 and training_push_seed(np.random.default_rng(0)) >= 1000


def test_preset_hooks_carry_the_learned_gains():
    g = BalanceGains(0.2, -0.1)
    hooks = walk_hooks("walk", "balanced", 2.0, g)
    assert [type(h).__name__ for h in hooks] == ["HeadingFeedback", "BalanceFeedback"] and hooks[1].gains == g
    assert walk_hooks("walk", "balanced", 2.0)[1].gains == BalanceGains()


@pytest.fixture(scope="module")
def walk():
    spec = make_spec("balanced")
    gait, _ = prepare_gait("walk", spec=spec, retarget="balanced")
    sim = HumanoidSim(spec)
    step = gait.phase_rate * sim.control_dt
    return sim, gait, lambda: NominalController(lambda p: gait.embedding.g(p), step, clock=gait.clock)


def test_search_from_zero_learns_a_gain_that_lowers_the_measured_cost(walk):
    # three candidates on real pushed episodes: the ankle gain the search keeps must have a lower measured cost
    # (survival of the same training pushes, plus the unpushed gyro) than no feedback, and it is not 0
    sim, gait, mk = walk
    cfg = BalanceConfig(n_pushes=4, max_evaluations=3, impulse_range=(1.2, 1.8), episode_s=8.0)
    res = learn_balance(sim, gait, mk, 1000, cfg, hooks=(HeadingFeedback(start_s=1.0),))
    zero, chosen = res.history[0], min(res.history, key=lambda h: h["cost"])
    assert (zero["ankle_gain"], zero["step_gain"]) == (0.0, 0.0)
    assert res.gains.ankle_gain != 0.0 or res.gains.step_gain != 0.0
    assert chosen["cost"] < zero["cost"] and res.cost == chosen["cost"]
    assert len(res.history) == 3 and res.pushed_episodes == 12 and 0 <= res.pushed_falls <= 12
    assert len(res.gains.reference) == 21  # refitted on the chosen candidate's own unpushed episode
    with pytest.raises(ValueError, match="n_pushes"):
        learn_balance(sim, gait, mk, 1000, BalanceConfig(n_pushes=0))
    with pytest.raises(ValueError, match="push_seed"):
        learn_balance(sim, gait, mk, 1.5)
