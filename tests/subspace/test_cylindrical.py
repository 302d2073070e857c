import numpy as np
import pytest

from lfdkit.subspace.cylindrical import (
    CylindricalEmbedding,
    cartesian_from_cylindrical,
    cylindrical_from_cartesian,
    fit_fourier,
    fourier_basis,
)


def test_cylindrical_round_trip():
    rng = np.random.default_rng(0)
    for d in (3, 5):
        Y = rng.normal(size=(50, d))
        C = cylindrical_from_cartesian(Y)
        assert np.all(C[:, 1] >= 0) and np.all(np.abs(C[:, 0]) <= np.pi)
        np.testing.assert_allclose(cartesian_from_cylindrical(C), Y, atol=1e-12)


def _loop(n=80, d=3, clockwise=False):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    s = -1.0 if clockwise else 1.0
    r = 1.0 + 0.2 * np.cos(2 * t)
    cols = [r * np.cos(t), s * r * np.sin(t)] + [0.3 * np.sin(t + k) for k in range(d - 2)]
    return t, np.column_stack(cols), r


def test_g_recovers_a_known_curve_and_is_periodic():
    t, Y, r = _loop()
    emb = CylindricalEmbedding(n_harmonics=4).fit(Y)
    assert emb.direction_ == 1.0 and emb.phase_monotonic_
    G = emb.g(t)
    np.testing.assert_allclose(G[:, 0], r, atol=1e-6)
    np.testing.assert_allclose(G[:, 1], 0.3 * np.sin(t), atol=1e-6)
    phi = np.linspace(-7, 7, 31)
    np.testing.assert_allclose(emb.g(phi), emb.g(phi + 2 * np.pi), atol=1e-10)
    np.testing.assert_allclose(emb.g(phi), emb.g(phi - 4 * np.pi), atol=1e-10)
    np.testing.assert_allclose(emb.eigenposes_on_curve(t), Y, atol=1e-6)


def test_clockwise_data_gets_an_increasing_phase():
    _, Y, _ = _loop(clockwise=True)
    emb = CylindricalEmbedding().fit(Y)
    assert emb.direction_ == -1.0
    C = emb.to_cylindrical(Y)
    assert np.all(np.diff(C[:, 0]) > 0)
    np.testing.assert_allclose(emb.from_cylindrical(C), Y, atol=1e-12)


def test_hyperdimensional_frames_share_phi():
    t, Y, r = _loop(d=6)
    emb = CylindricalEmbedding(n_harmonics=3).fit(Y)
    assert emb.g(t).shape == (80, 5)  # [r, h_1..h_4] = g(phi)
    np.testing.assert_allclose(emb.eigenposes_on_curve(t), Y, atol=1e-6)
    np.testing.assert_allclose(emb.eigenposes_on_curve(t, 0.5), 0.5 * Y, atol=1e-6)  # scaling about the origin


def test_fourier_fit_matches_lstsq():
    rng = np.random.default_rng(1)
    phi = rng.uniform(0, 2 * np.pi, 40)
    V = rng.normal(size=(40, 2))
    coef = fit_fourier(phi, V, 3, ridge=0.0 + 1e-14)
    ref = np.linalg.lstsq(fourier_basis(phi, 3), V, rcond=None)[0]
    np.testing.assert_allclose(coef, ref, atol=1e-8)


def test_bad_input():
    with pytest.raises(ValueError, match="at least 3 columns"):
        CylindricalEmbedding().fit(np.zeros((20, 2)))
