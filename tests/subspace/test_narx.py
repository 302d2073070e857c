import warnings

import numpy as np
import pytest

from lfdkit.subspace.narx import ExtrapolationWarning, NARXPredictor, episode_regressors, narx_features, persistence_rmse


def _episode(rng, T=300, step=0.12):
    """A synthetic 'robot': the gyro responds to the phase and its step (nonlinearly) with lag and noise."""
    phi = np.cumsum(step * (0.6 + 0.8 * rng.random(T)))
    r = 1.0 + 0.1 * rng.standard_normal(T)
    A = np.column_stack([phi, r, 0.2 * np.sin(phi)])
    s = np.zeros((T, 3))
    for t in range(1, T):
        dphi = phi[t] - phi[t - 1]
        drive = np.array([np.sin(phi[t]) * dphi * 8, np.cos(2 * phi[t]) * r[t], np.tanh(3 * (dphi - step))])
        s[t] = 0.6 * s[t - 1] + 0.4 * drive + 0.01 * rng.standard_normal(3)
    return s, A


NOISE = 0.02


def _phase_locked_episode(rng, T=600, step=0.1, dither=0.2):
    """A gait-like plant: the gyro decays and gets kicks at fixed phases (foot impacts), plus white noise.

    ``s[t] = 0.7 s[t-1] + f(phi_t) + e_t`` with ``f`` two sharp bumps per cycle and ``e_t ~ N(0, NOISE^2)``,
    so the best one-step predictor errs by exactly NOISE (RMS) on every axis.
    """
    u = np.convolve(rng.standard_normal(T + 40), np.hanning(21) / np.hanning(21).sum(), mode="same")[20 : 20 + T]
    dphi = step * (1.0 + dither * u / np.abs(u).max())
    phi = np.cumsum(dphi)
    A = np.column_stack([phi, 0.3 + 0.05 * np.cos(phi), 0.1 * np.sin(2 * phi)])
    amp = np.array([0.8, -0.6, 0.5])
    s = np.zeros((T, 3))
    for t in range(1, T):
        kick = np.exp(4.0 * (np.cos(phi[t] - 1.0) - 1.0)) - np.exp(4.0 * (np.cos(phi[t] - 1.0 - np.pi) - 1.0))
        s[t] = 0.7 * s[t - 1] + amp * kick + NOISE * rng.standard_normal(3)
    return s, A


def test_narx_beats_the_constant_gyro_baseline_on_held_out_episodes():
    rng = np.random.default_rng(0)
    train = [_episode(rng) for _ in range(3)]
    test = [_episode(rng) for _ in range(2)]
    model = NARXPredictor(n_kernels=40, rng=0).fit(train)
    err = model.rmse_on(test)
    base = persistence_rmse(test)
    assert err < 0.5 * base
    assert model.train_rmse_ < base


def test_phase_locked_plant_is_predicted_down_to_its_noise_level():
    rng = np.random.default_rng(3)
    train = [_phase_locked_episode(rng) for _ in range(2)]
    test = [_phase_locked_episode(rng)]
    model = NARXPredictor(rng=0).fit(train)
    err, base = model.rmse_on(test), persistence_rmse(test)
    # the noise is the floor (the RMS of 3 x 598 N(0, NOISE^2) draws lies within +-6 % of NOISE);
    # 1.5 x NOISE leaves room for the error of the learned phase response
    assert 0.9 * NOISE < err < 1.5 * NOISE
    assert err / base < 1.5 * NOISE / base < 0.3
    assert model.n_harmonics_ > 0  # validation picks the phase harmonics on a phase-locked plant


def test_constant_phase_step_training_stays_bounded_at_other_phase_steps():
    rng = np.random.default_rng(4)
    s, A = _phase_locked_episode(rng, dither=0.0)  # an unoptimised episode: dphi constant
    assert np.ptp(np.diff(A[:, 0])) < 1e-12
    model = NARXPredictor(rng=0).fit([(s, A)])
    t = 300
    for factor in (0.5, 0.9, 1.1, 2.0, 10.0):
        a = A[t - 1] + np.array([factor * 0.1, 0.0, 0.0])
        a[1:] = A[t, 1:]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ExtrapolationWarning)
            pred = model.predict_step(s[t - 1], s[t - 2], a[None, :], A[t - 1])
        assert np.all(np.isfinite(pred))
        assert np.abs(pred).max() < 2.0 * np.abs(s).max()


def test_predict_sequence_matches_predict_step_and_a_manual_loop():
    rng = np.random.default_rng(5)
    train = [_phase_locked_episode(rng, T=300) for _ in range(2)]
    model = NARXPredictor(rng=0).fit(train)
    s, A = train[0]
    t, H, n = 100, 5, 4
    acts = A[t : t + H][None] + 0.01 * rng.standard_normal((n, H, 3))
    seq = model.predict_sequence(s[t - 1], s[t - 2], acts, A[t - 1], warn=False)
    assert seq.shape == (n, H, 3)
    one = model.predict_sequence(s[t - 1], s[t - 2], acts[:, :1], A[t - 1], warn=False)
    np.testing.assert_allclose(one[:, 0], model.predict_step(s[t - 1], s[t - 2], acts[:, 0], A[t - 1], warn=False), rtol=1e-12, atol=1e-12)
    for i in range(n):
        cur, prev, a_prev = s[t - 1], s[t - 2], A[t - 1]
        for j in range(H):
            nxt = model.predict_step(cur, prev, acts[i, j][None], a_prev, warn=False)[0]
            np.testing.assert_allclose(seq[i, j], nxt, rtol=1e-12, atol=1e-12)
            prev, cur, a_prev = cur, nxt, acts[i, j]


def test_predict_step_equals_predict_on_the_narx_features():
    rng = np.random.default_rng(6)
    model = NARXPredictor(rng=0, n_harmonics=3, ridge=1e-3).fit([_phase_locked_episode(rng, T=300)])
    s, A = _phase_locked_episode(rng, T=50)
    cands = A[20] + 0.05 * rng.standard_normal((16, 3))
    z = narx_features(np.tile(s[19], (16, 1)), np.tile(s[18], (16, 1)), cands, np.tile(A[19], (16, 1)))
    np.testing.assert_allclose(model.predict_step(s[19], s[18], cands, A[19], warn=False), model.predict(z, np.tile(s[19], (16, 1)), warn=False), rtol=1e-12, atol=1e-12)
    z, s_t, s_next = episode_regressors(s, A)
    assert model.predict(z, s_t, warn=False).shape == s_next.shape


def test_extrapolation_warns():
    rng = np.random.default_rng(1)
    model = NARXPredictor(n_kernels=20, rng=0).fit([_episode(rng, T=150)])
    far = np.array([[0.0, 50.0, 50.0]])
    with pytest.warns(ExtrapolationWarning, match="outside its training data"):
        model.predict_step(np.full(3, 30.0), np.full(3, 30.0), far, far[0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s, A = _episode(rng, T=20)
        model.predict_step(s[5], s[4], A[6:7], A[5])


def test_bad_input_raises():
    with pytest.raises(ValueError, match="same length"):
        NARXPredictor().fit([(np.zeros((10, 3)), np.zeros((9, 3)))])
    with pytest.raises(ValueError, match=r"gyro must have shape \(n, 3\)"):
        NARXPredictor().fit([(np.zeros((10, 2)), np.zeros((10, 3)))])
    with pytest.raises(ValueError, match="ridge must be"):
        NARXPredictor(ridge=-1.0).fit([_episode(np.random.default_rng(0), T=50)])
    model = NARXPredictor(rng=0).fit([_episode(np.random.default_rng(0), T=50)])
    with pytest.raises(ValueError, match=r"actions must have shape \(n, H, 3\)"):
        model.predict_sequence(np.zeros(3), np.zeros(3), np.zeros((2, 3)), np.zeros(3))
    with pytest.raises(ValueError, match=r"a_t of shape \(n, 3\)"):
        model.predict_step(np.zeros(3), np.zeros(3), np.zeros((2, 4)), np.zeros(3))


def test_subspace_models_follow_the_estimator_contract():
    from lfdkit.core.estimator import clone
    from lfdkit.subspace import CylindricalEmbedding, Eigenposes

    for model in (NARXPredictor(n_kernels=7, rng=3), Eigenposes(n_components=4, ridge=1e-4), CylindricalEmbedding(n_harmonics=5)):
        copy = clone(model)
        assert copy.get_params() == model.get_params()
        assert type(model).__name__ in repr(model)
    with pytest.raises(TypeError):
        NARXPredictor(60)
