import numpy as np
import pytest

from lfdkit.subspace.action_selection import SearchSpace, gyro_cost, sample_search_space, select_action


def g(phi):
    phi = np.asarray(phi)
    return np.column_stack([1.0 + 0.1 * np.cos(phi), 0.5 * np.sin(phi)])


def test_samples_lie_in_the_search_space():
    space = SearchSpace(eps_phi=0.4, eps_r=0.05, eps_h=0.02, min_phase_step=0.1, n_samples=500)
    A = sample_search_space(3.0, g, space, rng=0, scale=0.5)
    assert A.shape == (500, 3)
    assert np.all(A[:, 0] > 3.1) and np.all(A[:, 0] <= 3.4)
    ref = 0.5 * g(A[:, 0])
    assert np.all(np.abs(A[:, 1] - ref[:, 0]) <= 0.05) and np.all(np.abs(A[:, 2] - ref[:, 1]) <= 0.02)


def test_motion_phase_mode_stays_on_the_curve():
    space = SearchSpace(eps_phi=0.3, n_samples=50)
    assert space.phase_only
    A = sample_search_space(0.0, g, space, rng=1)
    np.testing.assert_allclose(A[:, 1:], g(A[:, 0]), atol=1e-12)


def test_selector_picks_the_minimum_gamma_sample():
    lambdas = (1.0, 2.0, 0.5)
    space = SearchSpace(eps_phi=1.0, eps_r=0.1, eps_h=0.1, n_samples=200, lambdas=lambdas)
    A = sample_search_space(0.0, g, space, rng=2)

    def predictor(a):  # synthetic: predicted gyro vanishes at phi = 0.37, r on the curve + 0.03
        return np.column_stack([a[:, 0] - 0.37, (a[:, 1] - 1.0 - 0.1 * np.cos(a[:, 0]) - 0.03), 0.1 * a[:, 2]])

    best, i, gammas, omega = select_action(predictor, A, lambdas)
    brute = min(range(len(A)), key=lambda k: lambdas[0] * omega[k, 0] ** 2 + lambdas[1] * omega[k, 1] ** 2 + lambdas[2] * omega[k, 2] ** 2)
    assert i == brute
    np.testing.assert_allclose(best, A[brute])
    np.testing.assert_allclose(gammas, gyro_cost(predictor(A), lambdas))
    assert abs(best[0] - 0.37) < 0.1


def test_search_space_validation():
    with pytest.raises(ValueError, match="eps_phi"):
        SearchSpace(eps_phi=7.0)
    with pytest.raises(ValueError, match="min_phase_step"):
        SearchSpace(eps_phi=0.2, min_phase_step=0.3)
    with pytest.raises(ValueError, match="lambdas"):
        SearchSpace(lambdas=(1.0, -1.0, 1.0))
