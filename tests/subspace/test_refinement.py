"""Pattern refinement on a synthetic periodic plant (no MuJoCo).

The plant's gyro is a phase-locked disturbance ``c(theta)`` plus a known
finite-impulse response to the commanded action offset, plus white noise:
``omega_t = c(theta_t) + sum_j H_j (a_t - a_nom(theta_t))_{t-j} + sigma n_t``.
A pattern correction ``u`` with ``Hhat_k U_k = -C_k`` cancels the disturbance
exactly, so the best cycle cost is known.
"""

import numpy as np
import pytest

from lfdkit.subspace.cylindrical import fourier_basis
from lfdkit.subspace.refinement import (
    PatternController,
    PatternCorrection,
    fit_gyro_response,
    refine_correction,
    smooth_dither,
)
from plant_tools import UprightPlant

STEP = 2.0 * np.pi / 50  # 50 steps a cycle
D = 3  # action dims (phase, r, h)
SIGMA = 0.01


def g(phi):
    phi = np.atleast_1d(phi)
    return np.column_stack([1.0 + 0.2 * np.cos(phi), 0.3 * np.sin(2 * phi)])


class ActionEmbedding:
    """Just ``g``: the plant of these tests responds to the action offsets themselves (space="cylindrical")."""

    g = staticmethod(g)


EMB = ActionEmbedding()


def make_plant(seed=0):
    r = np.random.default_rng(seed)
    lags = np.arange(6)
    H = np.exp(-lags / 2.0)[:, None, None] * r.normal(size=(1, 3, D))  # (L, 3, d), decaying
    c = np.zeros((2 * 3 + 1, 3))
    c[1], c[4], c[2] = [0.3, -0.2, 0.1], [0.1, 0.25, -0.1], [0.0, 0.2, 0.05]  # harmonics 1 (cos, sin) and 2 (cos)
    return H, c


def run_plant(H, c, ctrl, n_steps, seed):
    """Drive the plant with a PatternController; returns (theta, dither, gyro)."""
    A = np.array([ctrl.act(t, None, None, None, 1.0) for t in range(n_steps)])
    th = np.asarray(ctrl.theta)
    offs = A - np.column_stack([th, ctrl.scale * g(th)])
    G = fourier_basis(th, 3) @ c + np.random.default_rng(seed).normal(scale=SIGMA, size=(n_steps, 3))
    for j in range(H.shape[0]):
        G[j:] += offs[: n_steps - j] @ H[j].T
    return th, np.asarray(ctrl.applied), G


def test_fit_recovers_impulse_response_and_disturbance():
    H, c = make_plant()
    E = smooth_dither(2000, D, 0.02, 20.0, 1) * 0.1
    data = run_plant(H, c, PatternController(EMB, 1.0, STEP, PatternCorrection.zeros(3, D), E, space="cylindrical"), 2000, 2)
    m = fit_gyro_response([data], STEP, n_lags=8, n_harmonics=5, ridge=1e-8, skip=20)
    # noise 0.01 against a dither response of ~0.1-0.3: coefficients within a few per cent
    assert np.max(np.abs(m.impulse[:6] - H)) < 0.05 * np.max(np.abs(H))
    assert np.max(np.abs(m.impulse[6:])) < 0.05 * np.max(np.abs(H))
    P = m.phase_locked[0]  # layout [1, cos 1..5, sin 1..5]
    assert np.max(np.abs(P[[0, 1, 2, 3, 6, 7, 8]] - c)) < 0.01
    assert np.max(np.abs(P[[4, 5, 9, 10]])) < 0.01
    assert np.allclose(m.residual_rms, SIGMA, rtol=0.15)


def test_refinement_lowers_the_cycle_cost_to_the_noise_floor():
    H, c = make_plant()
    w = np.array([0.1, 0.2, 0.3])
    corr = PatternCorrection.zeros(3, D)
    rng = np.random.default_rng(3)
    costs = []
    data = []
    for ep in range(5):
        E = smooth_dither(1000, D, 0.02, 20.0, rng) * (0.05 * w)
        data.append(run_plant(H, c, PatternController(EMB, 1.0, STEP, corr, E, space="cylindrical"), 1000, 10 + ep))
        m = fit_gyro_response(data[-3:], STEP, n_lags=8, n_harmonics=5, skip=20)
        corr, gamma_now, gamma_pred = refine_correction(m, corr, w, radius=1.0)
        costs.append(gamma_now)
        assert gamma_pred <= gamma_now + 1e-12
    # the disturbance's cycle Gamma: 0.5 sum |C_k|^2
    gamma0 = 0.5 * np.sum(c[1:] ** 2)
    assert costs[0] == pytest.approx(gamma0, rel=0.1)
    # what is left after the last step: a fresh, undithered run measures it
    _, _, G = run_plant(H, c, PatternController(EMB, 1.0, STEP, corr, None, space="cylindrical"), 1000, 99)
    m = fit_gyro_response([(np.arange(1000) * STEP, np.zeros((1000, D)), G)], STEP, n_lags=1, n_harmonics=5, skip=20)
    C = m.gyro_harmonics(0, 3)
    left = 0.5 * np.sum(np.abs(C) ** 2)
    # the noise floor of a harmonic estimate: sigma^2 * 2 / n per coefficient, 18 coefficients; margin x 50
    assert left < 50 * 18 * SIGMA**2 * 2 / 980 + 1e-3 * gamma0
    assert np.sqrt(np.mean(G[20:] ** 2)) < 1.5 * SIGMA


def test_trust_region_bounds_the_step():
    H, c = make_plant()
    E = smooth_dither(1000, D, 0.02, 20.0, 4) * 0.05
    data = run_plant(H, c, PatternController(EMB, 1.0, STEP, PatternCorrection.zeros(3, D), E, space="cylindrical"), 1000, 5)
    m = fit_gyro_response([data], STEP, n_lags=8, n_harmonics=5, skip=20)
    w = np.ones(D)
    new, g0, g1 = refine_correction(m, PatternCorrection.zeros(3, D), w, radius=0.01)
    assert new.rms(w) == pytest.approx(0.01, rel=1e-3)
    assert g1 < g0


def test_scaled_keeps_the_phase_offset():
    corr = PatternCorrection(np.arange(21.0).reshape(7, 3))
    s = corr.scaled(2.0, 1)
    assert np.array_equal(s.coef[:, 0], corr.coef[:, 0]) and np.array_equal(s.coef[:, 1:], 2.0 * corr.coef[:, 1:])
    assert np.array_equal(corr.scaled(2.0).coef, 2.0 * corr.coef)


def test_bad_inputs_are_refused():
    theta = np.arange(400) * STEP
    with pytest.raises(ValueError, match="at least one episode"):
        fit_gyro_response([], STEP)
    with pytest.raises(ValueError, match="gyro"):
        fit_gyro_response([(theta, np.zeros((400, D)), np.zeros((400, 2)))], STEP)
    with pytest.raises(ValueError, match="steps"):
        fit_gyro_response([(theta[:100], np.zeros((100, D)), np.zeros((100, 3)))], STEP)
    with pytest.raises(ValueError, match="phase_step"):
        fit_gyro_response([(theta, np.zeros((400, D)), np.zeros((400, 3)))], -1.0)
    m = fit_gyro_response([(theta, np.random.default_rng(0).normal(size=(400, D)), np.random.default_rng(1).normal(size=(400, 3)))], STEP, skip=10)
    with pytest.raises(ValueError, match="weights"):
        refine_correction(m, PatternCorrection.zeros(3, D), np.ones(2), 0.1)
    with pytest.raises(ValueError, match="radius"):
        refine_correction(m, PatternCorrection.zeros(3, D), np.ones(D), 0.0)
    with pytest.raises(ValueError, match="weights"):
        refine_correction(m, PatternCorrection.zeros(3, D), -np.ones(D), 0.1)


class PeriodicPlant(UprightPlant):
    """A black-box robot for run_episode: gyro = c(theta_t) + FIR of the posture's deviation from the nominal pattern + noise."""

    def __init__(self, gait, H_q, c, seed):
        self.gait, self.H_q, self.c, self.seed = gait, H_q, c, seed
        self.step_theta = gait.phase_rate * self.control_dt

    def reset(self, q0):
        self.t, self.dev, self.rng = 0, [], np.random.default_rng(self.seed)
        self.seed += 1
        return np.zeros(3)

    def step(self, q):
        th = self.t * self.step_theta
        q_nom = self.gait.posture(np.column_stack([[th], self.gait.embedding.g(np.array([th]))]))[0]
        self.dev.append(q - q_nom)
        omega = fourier_basis(np.array([th]), 3)[0] @ self.c + self.rng.normal(scale=SIGMA, size=3)
        for j in range(min(len(self.H_q), len(self.dev))):
            omega = omega + self.H_q[j] @ self.dev[-1 - j]
        self.t += 1
        return omega


def test_refine_pattern_learns_on_a_black_box_plant():
    from lfdkit.subspace.learning import build_gait, run_episode
    from lfdkit.subspace.refinement import RefinementConfig, refine_pattern

    phase = np.linspace(0, 2 * np.pi, 50, endpoint=False)
    r = np.random.default_rng(7)
    angles = np.column_stack([np.cos(phase), np.sin(phase), 0.3 * np.cos(2 * phase), 0.2 * np.sin(2 * phase + 0.4), 0.1 * np.cos(3 * phase)]) @ r.normal(size=(5, 6))
    gait = build_gait(angles, period_s=1.0, n_components=4, n_harmonics=3, phase_plane="leading")
    H_q = np.exp(-np.arange(5) / 2.0)[:, None, None] * r.normal(size=(1, 3, 6))  # posture -> gyro
    _, c = make_plant()
    plant = PeriodicPlant(gait, H_q, c, 100)
    step = gait.phase_rate * plant.control_dt
    nominal = run_episode(plant, gait, PatternController(gait.embedding, 1.0, step, PatternCorrection.zeros(3, 4)), 1.0, duration_s=6.0, ramp_s=0.0)
    cfg = RefinementConfig(n_episodes=3, n_harmonics=3, start_scale=1.0, dither=0.05, radius=0.3, max_radius=1.0, cutoff_hz=10.0, n_lags=6, skip=20, episode_s=6.0, ramp_s=0.0)
    res = refine_pattern(plant, gait, cfg, rng=0)
    assert res.falls == 0 and len(res.episodes) == 3
    learned = run_episode(plant, gait, PatternController(gait.embedding, 1.0, step, res.correction), 1.0, duration_s=6.0, ramp_s=0.0)
    # the disturbance (RMS ~0.3) is cancellable; the noise floor is SIGMA = 0.01 per axis (measured: 0.06 of the
    # nominal RMS left, the cycle cost down to 2e-4 of the first episode's)
    assert learned.gyro_rms < 0.25 * nominal.gyro_rms
    gammas = [e["gamma"] for e in res.log]
    assert gammas[-1] < 0.2 * gammas[0]


def test_corrected_gait_plays_the_corrected_pattern():
    from lfdkit.subspace.learning import NominalController, build_gait

    phase = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    angles = np.column_stack([np.cos(phase), np.sin(phase), 0.3 * np.cos(2 * phase), 0.2 * np.sin(2 * phase + 0.4), 0.1 * np.cos(3 * phase)])
    gait = build_gait(angles, period_s=1.0, n_components=4, n_harmonics=6)
    corr = PatternCorrection.zeros(2, 4)
    corr.coef[1] = [0.05, -0.03, 0.02, 0.01]
    corr.coef[4] = [0.0, 0.04, -0.02, 0.0]
    from lfdkit.subspace.refinement import corrected_gait

    g2 = corrected_gait(gait, corr, 0.8)
    step = 2 * np.pi / 200
    want = PatternController(gait.embedding, 0.8, step, corr)
    play = NominalController(lambda p: 0.8 * g2.embedding.g(p), step, clock=g2.clock)
    a_prev, Qw, Qp = None, [], []
    for t in range(200):
        Qw.append(gait.posture(want.act(t, None, None, None, 1.0)[None])[0])
    th0 = g2.clock.clock(np.array([want.embedding.to_cylindrical(gait.eigenposes.transform(Qw[0][None]))[0, 0]]))[0]
    play.phi0 = float(g2.clock.phase(np.array([th0]))[0])
    for t in range(200):
        a_prev = play.act(t, None, None, a_prev, 1.0)
        Qp.append(gait.posture(a_prev[None])[0])
    # only the Fourier truncation of g' (6 harmonics) and of the clock (6) separates them: 4e-4 of the range measured
    assert np.max(np.abs(np.array(Qw) - np.array(Qp))) < 3e-3 * np.ptp(angles)
