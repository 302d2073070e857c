"""Gaussian kernels: scipy as oracle for densities, closed forms and quadrature for products."""

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from lfdkit.stats.gaussian import (
    clip_eigenvalues,
    gaussian_logpdf,
    gaussian_logpdf_components,
    gaussian_product,
    logsumexp_rows,
    regularize_covariance,
    transform_gaussian,
)


def _spd(rng, d, scale=1.0):
    A = rng.standard_normal((d, d))
    return scale * (A @ A.T + 0.5 * np.eye(d))


def test_logpdf_matches_scipy():
    rng = np.random.default_rng(0)
    mean, cov = rng.standard_normal(3), _spd(rng, 3)
    X = rng.standard_normal((50, 3)) * 2
    np.testing.assert_allclose(gaussian_logpdf(X, mean, cov), multivariate_normal(mean, cov).logpdf(X), rtol=1e-12)
    single = gaussian_logpdf(X[0], mean, cov)
    assert isinstance(single, float)
    assert single == pytest.approx(multivariate_normal(mean, cov).logpdf(X[0]), rel=1e-12)


def test_logpdf_components_matches_scipy_per_component():
    rng = np.random.default_rng(1)
    k, d = 4, 3
    means = rng.standard_normal((k, d)) * 3
    covs = np.stack([_spd(rng, d, 0.5 + i) for i in range(k)])
    X = rng.standard_normal((40, d)) * 3
    out = gaussian_logpdf_components(X, means, covs)
    assert out.shape == (40, k)
    for j in range(k):
        np.testing.assert_allclose(out[:, j], multivariate_normal(means[j], covs[j]).logpdf(X), rtol=1e-11)


def test_logsumexp_rows_stable():
    a = np.array([[-1000.0, -1000.0], [0.0, np.log(3.0)], [-np.inf, -np.inf]])
    out = logsumexp_rows(a)
    np.testing.assert_allclose(out[:2], [-1000.0 + np.log(2.0), np.log(4.0)])
    assert out[2] == -np.inf


def test_transform_gaussian_closed_form_and_monte_carlo():
    rng = np.random.default_rng(2)
    mean, cov = rng.standard_normal(3), _spd(rng, 3)
    A, b = rng.standard_normal((2, 3)), rng.standard_normal(2)
    m2, c2 = transform_gaussian(mean, cov, A, b)
    np.testing.assert_allclose(m2, A @ mean + b)
    np.testing.assert_allclose(c2, A @ cov @ A.T)
    samples = rng.multivariate_normal(mean, cov, size=40000) @ A.T + b
    np.testing.assert_allclose(samples.mean(0), m2, atol=0.05)
    np.testing.assert_allclose(np.cov(samples.T), c2, rtol=0.05, atol=0.05)
    # stacks of components, b omitted
    ms, cs = transform_gaussian(np.stack([mean, -mean]), np.stack([cov, 2 * cov]), A)
    np.testing.assert_allclose(ms[1], -A @ mean)
    np.testing.assert_allclose(cs[1], 2 * A @ cov @ A.T)


def test_gaussian_product_closed_form():
    rng = np.random.default_rng(3)
    means = rng.standard_normal((3, 2))
    covs = np.stack([_spd(rng, 2) for _ in range(3)])
    m, c = gaussian_product(means, covs)
    precs = [np.linalg.inv(s) for s in covs]
    c_ref = np.linalg.inv(sum(precs))
    m_ref = c_ref @ sum(p @ mu for p, mu in zip(precs, means))
    np.testing.assert_allclose(c, c_ref, rtol=1e-10)
    np.testing.assert_allclose(m, m_ref, rtol=1e-10, atol=1e-12)
    # the product density is proportional to N(m, c): log-ratio constant over points
    X = rng.standard_normal((20, 2))
    logprod = sum(multivariate_normal(mu, s).logpdf(X) for mu, s in zip(means, covs))
    ratio = logprod - multivariate_normal(m, c).logpdf(X)
    assert np.ptp(ratio) < 1e-9


def test_gaussian_product_1d_numeric_quadrature():
    mus, sig2 = np.array([[-1.0], [2.0]]), np.array([[[0.5]], [[2.0]]])
    m, c = gaussian_product(mus, sig2)
    x = np.linspace(-10, 10, 200001)
    dens = np.exp(-0.5 * (x + 1.0) ** 2 / 0.5) * np.exp(-0.5 * (x - 2.0) ** 2 / 2.0)
    dens /= np.trapezoid(dens, x)
    mean_num = np.trapezoid(x * dens, x)
    var_num = np.trapezoid((x - mean_num) ** 2 * dens, x)
    assert m[0] == pytest.approx(mean_num, abs=1e-8)
    assert c[0, 0] == pytest.approx(var_num, rel=1e-7)
    assert c[0, 0] == pytest.approx(1.0 / (1 / 0.5 + 1 / 2.0))


def test_gaussian_product_batched_and_single_factor():
    rng = np.random.default_rng(4)
    means = rng.standard_normal((5, 2, 3))  # K=5 components, P=2 frames
    covs = np.stack([[_spd(rng, 3) for _ in range(2)] for _ in range(5)])
    m, c = gaussian_product(means, covs)
    assert m.shape == (5, 3) and c.shape == (5, 3, 3)
    m2, c2 = gaussian_product(means[2], covs[2])
    np.testing.assert_allclose(m[2], m2)
    np.testing.assert_allclose(c[2], c2)
    m1, c1 = gaussian_product(means[0, :1], covs[0, :1])
    np.testing.assert_allclose(m1, means[0, 0], atol=1e-12)
    np.testing.assert_allclose(c1, covs[0, 0], rtol=1e-10)


def test_clip_eigenvalues_respects_bounds_and_keeps_eigenvectors():
    rng = np.random.default_rng(5)
    Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    cov = Q @ np.diag([1e-4, 1.0, 50.0]) @ Q.T
    out = clip_eigenvalues(cov, 0.01, 10.0)
    w, V = np.linalg.eigh(out)
    np.testing.assert_allclose(w, [0.01, 1.0, 10.0], rtol=1e-10)
    np.testing.assert_allclose(np.abs(V.T @ Q).max(axis=0), 1.0, atol=1e-10)
    inside = Q @ np.diag([0.5, 1.0, 2.0]) @ Q.T
    np.testing.assert_allclose(clip_eigenvalues(np.stack([inside, cov]), 0.1, None)[0], inside, atol=1e-12)
    assert np.linalg.eigvalsh(clip_eigenvalues(cov, upper=5.0)).max() == pytest.approx(5.0)


def test_regularize_covariance():
    c = np.array([[1.0, 2.0], [0.0, 1.0]])
    out = regularize_covariance(c, 0.5)
    np.testing.assert_allclose(out, [[1.5, 1.0], [1.0, 1.5]])
    with pytest.raises(ValueError, match="reg must be finite and >= 0"):
        regularize_covariance(c, -1.0)


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="symmetric positive definite"):
        gaussian_logpdf(np.zeros((2, 2)), np.zeros(2), np.array([[1.0, 0.0], [0.0, -1.0]]))
    with pytest.raises(ValueError, match=r"covs\[1\] must be symmetric positive definite"):
        gaussian_logpdf_components(np.zeros((2, 2)), np.zeros((2, 2)), np.stack([np.eye(2), -np.eye(2)]))
    with pytest.raises(ValueError, match=r"X must have shape \(n, 3\)"):
        gaussian_logpdf(np.zeros((4, 2)), np.zeros(3), np.eye(3))
    with pytest.raises(ValueError, match="finite"):
        gaussian_logpdf(np.array([[np.nan, 0.0]]), np.zeros(2), np.eye(2))
    with pytest.raises(ValueError, match=r"A must have shape \(n, 3\)"):
        transform_gaussian(np.zeros(3), np.eye(3), np.eye(2))
    with pytest.raises(ValueError, match="lower < upper"):
        clip_eigenvalues(np.eye(2), 2.0, 1.0)
    with pytest.raises(ValueError, match="eig_bounds lower must be finite and > 0"):
        clip_eigenvalues(np.eye(2), 0.0, 1.0)
    with pytest.raises(ValueError, match="covs must have shape"):
        gaussian_product(np.zeros((2, 3)), np.stack([np.eye(2), np.eye(2)]))
