import warnings

import numpy as np
import pytest

from lfdkit.subspace.narx import ExtrapolationWarning, NARXPredictor, persistence_rmse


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


def test_narx_beats_the_constant_gyro_baseline_on_held_out_episodes():
    rng = np.random.default_rng(0)
    train = [_episode(rng) for _ in range(3)]
    test = [_episode(rng) for _ in range(2)]
    model = NARXPredictor(n_kernels=40, rng=0).fit(train)
    err = model.rmse_on(test)
    base = persistence_rmse(test)
    assert err < 0.5 * base
    assert model.train_rmse_ < base


def test_extrapolation_warns():
    rng = np.random.default_rng(1)
    model = NARXPredictor(n_kernels=20, rng=0).fit([_episode(rng, T=150)])
    far = np.array([[0.0, 50.0, 50.0]])
    with pytest.warns(ExtrapolationWarning, match="outside its training data"):
        model.predict_step(np.full(3, 30.0), np.full(3, 30.0), far, far)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s, A = _episode(rng, T=20)
        model.predict_step(s[5], s[4], A[6:7], A[5])


def test_bad_episodes_raise():
    with pytest.raises(ValueError, match="same length"):
        NARXPredictor().fit([(np.zeros((10, 3)), np.zeros((9, 3)))])
    with pytest.raises(ValueError, match=r"gyro must have shape \(n, 3\)"):
        NARXPredictor().fit([(np.zeros((10, 2)), np.zeros((10, 3)))])


def test_subspace_models_follow_the_estimator_contract():
    from lfdkit.core.estimator import clone
    from lfdkit.subspace import CylindricalEmbedding, Eigenposes

    for model in (NARXPredictor(n_kernels=7, rng=3), Eigenposes(n_components=4, ridge=1e-4), CylindricalEmbedding(n_harmonics=5)):
        copy = clone(model)
        assert copy.get_params() == model.get_params()
        assert type(model).__name__ in repr(model)
    with pytest.raises(TypeError):
        NARXPredictor(60)
