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


def test_phase_clock_reproduces_uneven_phase_and_inverts():
    from lfdkit.subspace.clock import PhaseClock, fit_phase_clock

    T = 40
    base = 2 * np.pi * np.arange(T) / T
    phi = base + 0.3 * np.sin(base) + 0.1 * np.cos(2 * base) + 1.0  # uneven, monotone (rate >= 0.5)
    clock = fit_phase_clock(phi, n_harmonics=4)
    theta = base + np.mean(phi - base)
    np.testing.assert_allclose(clock.phase(theta), phi, atol=1e-5)
    # periodic, increasing, and the inverse undoes it
    grid = np.linspace(-7, 7, 301)
    np.testing.assert_allclose(clock.phase(grid + 2 * np.pi), clock.phase(grid) + 2 * np.pi, atol=1e-12)
    assert np.all(clock.rate(grid) > 0)
    np.testing.assert_allclose(clock.clock(clock.phase(grid)), grid, atol=1e-9)
    # rate is the derivative (finite differences)
    h = 1e-6
    np.testing.assert_allclose(clock.rate(grid), (clock.phase(grid + h) - clock.phase(grid - h)) / (2 * h), atol=1e-6)
    # a phase that stalls is made strictly increasing, at the set minimum rate
    stall = base + 0.99 * np.sin(base)
    c2 = fit_phase_clock(stall, n_harmonics=3, min_rate=0.25)
    assert c2.rate(grid).min() == pytest.approx(0.25, abs=2e-3)
    assert PhaseClock.identity().is_identity and np.all(PhaseClock.identity().phase(grid) == grid)
    with pytest.raises(ValueError, match="min_rate"):
        fit_phase_clock(phi, min_rate=1.5)


def test_clock_search_space_steps_follow_the_clock():
    from lfdkit.subspace.action_selection import SearchSpace, sample_search_space
    from lfdkit.subspace.clock import PhaseClock

    clock = PhaseClock(np.array([0.0, 0.0, 0.4, 0.0]))  # phi = theta + 0.4 sin(theta)
    space = SearchSpace(eps_phi=0.2, min_phase_step=0.1, n_samples=50)
    g = lambda p: np.column_stack([np.ones_like(p), np.zeros_like(p)])  # noqa: E731
    a = sample_search_space(0.0, g, space, rng=0, clock=clock)
    steps = clock.clock(a[:, 0]) - clock.clock(np.array([0.0]))[0]
    assert np.all(steps > 0.1 - 1e-12) and np.all(steps <= 0.2 + 1e-12)
    # at theta = 0 the clock runs 1.4 x faster than phi's nominal step
    assert np.all(a[:, 0] > 1.3 * 0.1)


def _looped_cycle(T=60):
    """A cycle whose two leading (largest-variance) axes carry a 2nd harmonic: their angle loops backwards."""
    t = 2 * np.pi * np.arange(T) / T
    Y = np.column_stack([2.0 * np.cos(2 * t) + 0.3 * np.cos(t), 0.2 * np.sin(2 * t) + 0.4 * np.sin(t), 0.8 * np.cos(t + 0.3), 0.5 * np.sin(t), 0.2 * np.cos(3 * t)])
    return t, Y - Y.mean(axis=0)


def test_fundamental_plane_makes_the_phase_monotone():
    from lfdkit.subspace.cylindrical import fundamental_plane_basis, phase_steps

    t, Y = _looped_cycle()
    lead = CylindricalEmbedding(n_harmonics=6).fit(Y)
    assert not lead.phase_monotonic_ and np.any(phase_steps(lead.to_cylindrical(Y)[:, 0]) <= 0)
    emb = CylindricalEmbedding(n_harmonics=6, phase_plane="fundamental").fit(Y)
    assert emb.phase_monotonic_
    C = emb.to_cylindrical(Y)
    steps = phase_steps(C[:, 0])
    # only the first harmonic is in the phase plane, as a circle: phi advances uniformly (= t + const)
    np.testing.assert_allclose(steps, 2 * np.pi / len(t), atol=1e-9)
    np.testing.assert_allclose(C[:, 1], C[0, 1], atol=1e-9)
    # the h's carry no first harmonic
    F = np.fft.rfft(C[:, 2:], axis=0)
    assert np.abs(F[1]).max() < 1e-9 * np.abs(F).max()
    # an exact, invertible change of coordinates, and g reproduces the cycle
    np.testing.assert_allclose(emb.from_cylindrical(C), Y, atol=1e-12)
    np.testing.assert_allclose(emb.eigenposes_on_curve(C[:, 0]), Y, atol=1e-8)
    np.testing.assert_allclose(emb.eigenposes_on_curve(C[:, 0], 0.4), 0.4 * Y, atol=1e-8)  # scaling about the origin
    B = fundamental_plane_basis(Y)
    assert B.shape == (5, 5) and np.linalg.cond(B) < 1e6


def test_fundamental_plane_embedding_survives_to_dict_and_refit():
    t, Y = _looped_cycle()
    emb = CylindricalEmbedding(n_harmonics=6, phase_plane="fundamental").fit(Y)
    params, arrays = emb.to_dict()
    assert params["phase_plane"] == "fundamental" and arrays["basis"].shape == (5, 5)
    back = CylindricalEmbedding.from_dict(params, arrays)
    np.testing.assert_allclose(back.to_cylindrical(Y), emb.to_cylindrical(Y), atol=1e-12)
    np.testing.assert_allclose(back.g(t), emb.g(t), atol=1e-12)
    C = emb.to_cylindrical(Y)
    ref = emb.refit(np.column_stack([C[:, 0], 0.5 * C[:, 1:]]))
    np.testing.assert_allclose(ref.eigenposes_on_curve(C[:, 0]), 0.5 * Y, atol=1e-8)
    with pytest.raises(ValueError, match="phase_plane"):
        CylindricalEmbedding(phase_plane="widest").fit(Y)
