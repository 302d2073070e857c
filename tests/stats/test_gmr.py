"""GMR (Calinon et al. 2007): analytic Gaussian conditionals and the conditional mixture as oracles."""

import numpy as np
import pytest

from lfdkit.stats.gmm import GMM, GMMParams
from lfdkit.stats.gmr import (
    gmr,
    gmr_components,
    gmr_condition,
    gmr_mean,
    gmr_mean_precomputed,
    precompute_gmr,
    responsibilities,
)


def _spd(rng, d):
    A = rng.standard_normal((d, d))
    return A @ A.T + 0.3 * np.eye(d)


@pytest.fixture(scope="module")
def mixture():
    rng = np.random.default_rng(0)
    k, d = 4, 4
    pri = rng.random(k) + 0.2
    return GMMParams(pri / pri.sum(), rng.standard_normal((k, d)) * 2, np.stack([_spd(rng, d) for _ in range(k)]))


def _analytic_conditional(mu, S, i_in, i_out, x):
    s_ii = S[np.ix_(i_in, i_in)]
    s_oi = S[np.ix_(i_out, i_in)]
    mean = mu[i_out] + s_oi @ np.linalg.solve(s_ii, x - mu[i_in])
    cov = S[np.ix_(i_out, i_out)] - s_oi @ np.linalg.solve(s_ii, s_oi.T)
    return mean, cov


@pytest.mark.parametrize("i_in,i_out", [([0], [1, 2]), ([2, 0], [1]), ([1, 2], [0])])
def test_single_gaussian_equals_analytic_conditional(i_in, i_out):
    rng = np.random.default_rng(1)
    mu, S = rng.standard_normal(3), _spd(rng, 3)
    params = GMMParams(np.array([1.0]), mu[None], S[None])
    X = rng.standard_normal((25, len(i_in)))
    for covariance in ("mixture", "squared-weights"):
        means, covs = gmr(params, X, i_in, i_out, covariance=covariance)
        for n in range(len(X)):
            m_ref, c_ref = _analytic_conditional(mu, S, i_in, i_out, X[n])
            np.testing.assert_allclose(means[n], m_ref, rtol=1e-10, atol=1e-12)
            np.testing.assert_allclose(covs[n], c_ref, rtol=1e-10, atol=1e-12)


def test_total_covariance_is_covariance_of_conditional_mixture(mixture):
    i_in, i_out = [0, 3], [1, 2]
    X = np.random.default_rng(2).standard_normal((10, 2))
    means, covs = gmr(mixture, X, i_in, i_out)
    for n in range(len(X)):
        cond = gmr_condition(mixture, X[n], i_in, i_out)
        # per-component conditionals from the analytic formula
        for k in range(mixture.n_components):
            m_ref, c_ref = _analytic_conditional(mixture.means[k], mixture.covs[k], i_in, i_out, X[n])
            np.testing.assert_allclose(cond.means[k], m_ref, atol=1e-10)
            np.testing.assert_allclose(cond.covs[k], c_ref, atol=1e-10)
        h = cond.priors
        m = h @ cond.means
        second = sum(h[k] * (cond.covs[k] + np.outer(cond.means[k], cond.means[k])) for k in range(len(h)))
        np.testing.assert_allclose(means[n], m, atol=1e-10)
        np.testing.assert_allclose(covs[n], second - np.outer(m, m), atol=1e-9)
        eq3 = sum(h[k] ** 2 * cond.covs[k] for k in range(len(h)))
        np.testing.assert_allclose(gmr(mixture, X[n], i_in, i_out, covariance="squared-weights")[1], eq3, atol=1e-10)


def test_responsibilities_are_posteriors_of_input_marginal(mixture):
    X = np.random.default_rng(3).standard_normal((30, 2))
    h = responsibilities(mixture, X, [1, 3])
    ref = GMM.from_params(mixture.marginal([1, 3])).predict_proba(X)
    np.testing.assert_allclose(h, ref, atol=1e-12)
    np.testing.assert_allclose(h.sum(1), 1.0)
    pre = precompute_gmr(mixture, [1, 3])
    np.testing.assert_allclose(responsibilities(pre, X), h, atol=1e-14)


def test_precomputed_paths_agree(mixture):
    X = np.random.default_rng(4).standard_normal((50, 2))
    pre = precompute_gmr(mixture, [0, 1], [2, 3])
    m1 = gmr_mean(mixture, X, [0, 1], [2, 3])
    np.testing.assert_allclose(gmr_mean(pre, X), m1, atol=1e-13)
    np.testing.assert_allclose(gmr_mean_precomputed(pre, X), m1, atol=1e-13)
    np.testing.assert_allclose(gmr(pre, X)[0], m1, atol=1e-13)
    single = gmr_mean(pre, X[3])
    assert single.shape == (2,)
    np.testing.assert_allclose(single, m1[3], atol=1e-13)
    mean1, cov1 = gmr(pre, list(X[3]))
    assert mean1.shape == (2,) and cov1.shape == (2, 2)
    A, b = pre.regression_matrices()
    _, c = _analytic_conditional(mixture.means[2], mixture.covs[2], [0, 1], [2, 3], X[0])
    m_ref, _ = _analytic_conditional(mixture.means[2], mixture.covs[2], [0, 1], [2, 3], X[0])
    np.testing.assert_allclose(A[2] @ X[0] + b[2], m_ref, atol=1e-12)
    np.testing.assert_allclose(pre.cond_covs[2], c, atol=1e-12)


def test_matches_gmr_package(mixture):
    gmr_pkg = pytest.importorskip("gmr")
    X = np.random.default_rng(5).standard_normal((40, 2))
    ref = gmr_pkg.GMM(4, priors=mixture.priors, means=mixture.means, covariances=mixture.covs).predict([0, 2], X)
    np.testing.assert_allclose(gmr_mean(mixture, X, [0, 2]), ref, atol=1e-10)


def test_far_queries_stay_finite(mixture):
    X = np.array([[1e3, -1e3], [1e6, 1e6]])
    means, covs = gmr(mixture, X, [0, 1])
    assert np.all(np.isfinite(means)) and np.all(np.isfinite(covs))


def test_bad_inputs_raise(mixture):
    X = np.zeros((3, 2))
    with pytest.raises(ValueError, match="must be disjoint"):
        gmr(mixture, X, [0, 1], [1, 2])
    with pytest.raises(ValueError, match=r"in_idx must hold indices in 0..3, got \[0, 7\]"):
        gmr(mixture, X, [0, 7])
    with pytest.raises(ValueError, match="nothing left to predict"):
        gmr_mean(mixture, np.zeros((3, 4)), [0, 1, 2, 3])
    with pytest.raises(ValueError, match=r"X_in must have shape \(n, 2\), got shape \(3, 3\)"):
        gmr_mean(mixture, np.zeros((3, 3)), [0, 1])
    with pytest.raises(ValueError, match="does not match the precomputed in_idx"):
        gmr_mean(precompute_gmr(mixture, [0, 1]), X, [1, 2])
    with pytest.raises(ValueError, match="X_in must be finite"):
        gmr_mean(precompute_gmr(mixture, [0, 1]), np.array([[np.nan, 0.0]]))
    with pytest.raises(ValueError, match="covariance must be 'mixture' or 'squared-weights'"):
        gmr(mixture, X, [0, 1], covariance="h2")
    with pytest.raises(ValueError, match="in_idx is required"):
        gmr_mean(mixture, X)


def test_gmr_components_are_the_parts_of_the_mean(mixture):
    pre = precompute_gmr(mixture, [0, 2], [1, 3])
    X = np.random.default_rng(5).standard_normal((30, 2)) * 2
    h, means, m2 = gmr_components(pre, X)
    np.testing.assert_allclose(np.einsum("nk,nkd->nd", h, means), gmr_mean(pre, X), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(h, responsibilities(mixture, X, [0, 2]), rtol=1e-10, atol=1e-14)
    for k in range(mixture.n_components):
        S = mixture.covs[k][np.ix_([0, 2], [0, 2])]
        dev = X - mixture.means[k, [0, 2]]
        np.testing.assert_allclose(m2[:, k], np.einsum("ni,ni->n", dev, np.linalg.solve(S, dev.T).T), rtol=1e-10)
        m_ref = np.array([_analytic_conditional(mixture.means[k], mixture.covs[k], [0, 2], [1, 3], x)[0] for x in X])
        np.testing.assert_allclose(means[:, k], m_ref, rtol=1e-10, atol=1e-12)
