"""GMM by EM: ground-truth recovery, BIC, EM invariants, eigenvalue bounds, files, errors."""

import warnings

import numpy as np
import pytest
from scipy.stats import multivariate_normal

import lfdkit
from lfdkit.core.validation import ConvergenceWarning, NotFittedError
from lfdkit.stats.gmm import _em as em_kernel
from lfdkit.stats.kmeans import kmeans
from lfdkit.stats.gmm import GMM, GMMParams, em_step, gmm_bic, gmm_logpdf

TRUE = GMMParams(
    priors=np.array([0.5, 0.3, 0.2]),
    means=np.array([[0.0, 0.0], [8.0, 1.0], [2.0, 9.0]]),
    covs=np.array(
        [
            [[1.0, 0.3], [0.3, 0.5]],
            [[0.6, -0.2], [-0.2, 1.2]],
            [[0.8, 0.0], [0.0, 0.8]],
        ]
    ),
)


@pytest.fixture(scope="module")
def data():
    return GMM.from_params(TRUE).sample(3000, rng=np.random.default_rng(0))


def _match(means_est, means_true):
    """Index of the estimated component nearest each true mean."""
    d = np.linalg.norm(means_true[:, None] - means_est[None], axis=2)
    order = np.argmin(d, axis=1)
    assert len(set(order.tolist())) == len(order)
    return order


def test_em_recovers_sampled_parameters(data):
    g = GMM(n_components=3, rng=1).fit(data)
    assert g.converged_
    idx = _match(g.params_.means, TRUE.means)
    np.testing.assert_allclose(g.params_.priors[idx], TRUE.priors, atol=0.03)
    np.testing.assert_allclose(g.params_.means[idx], TRUE.means, atol=0.1)
    np.testing.assert_allclose(g.params_.covs[idx], TRUE.covs, atol=0.15)


def test_bic_picks_true_number_of_components(data):
    g = GMM(n_components="bic", max_components=5, rng=0).fit(data)
    k, bics = g.n_components_, g.bic_scores_
    assert k == 3
    assert g.params_.n_components == 3
    assert set(bics) == {1, 2, 3, 4, 5}
    assert bics[3] == min(bics.values())
    assert bics[3] == pytest.approx(gmm_bic(g.params_, data), rel=1e-12)


def test_log_likelihood_matches_scorer_and_scipy(data):
    g = GMM(n_components=3, rng=2).fit(data)
    assert g.log_likelihood_ == pytest.approx(g.score(data), abs=1e-10)
    p = g.params_
    dens = sum(w * multivariate_normal(m, c).pdf(data[:100]) for w, m, c in zip(p.priors, p.means, p.covs))
    np.testing.assert_allclose(g.score_samples(data[:100]), np.log(dens), rtol=1e-10)
    proba = g.predict_proba(data[:100])
    comp = np.stack([w * multivariate_normal(m, c).pdf(data[:100]) for w, m, c in zip(p.priors, p.means, p.covs)], 1)
    np.testing.assert_allclose(proba, comp / comp.sum(1, keepdims=True), atol=1e-12)
    n = len(data)
    assert g.bic(data) == pytest.approx(-2 * g.score(data) * n + 17 * np.log(n))


def test_em_steps_never_decrease_likelihood(data):
    params = GMMParams(np.full(3, 1 / 3), data[[0, 1, 2]], np.stack([np.eye(2)] * 3))
    lls = []
    for _ in range(15):
        params, ll = em_step(params, data, reg_covar=0.0)
        lls.append(ll)
    assert np.all(np.diff(lls) >= -1e-10)
    assert lls[-1] > lls[0]


def test_fast_kernels_equal_exact_kernels(data, monkeypatch):
    shifted = data + np.array([1e3, -2e3])  # far from the origin: exercises the centering
    fast = GMM(n_components=3, max_iter=30, tol=0, rng=3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        fast.fit(shifted)
        monkeypatch.setattr(em_kernel, "_CANCELLATION_LIMIT", 0.0)
        monkeypatch.setattr(em_kernel, "_MOMENT_LIMIT", 0.0)
        exact = GMM(n_components=3, max_iter=30, tol=0, rng=3).fit(shifted)
    np.testing.assert_allclose(fast.params_.means, exact.params_.means, rtol=1e-9)
    np.testing.assert_allclose(fast.params_.covs, exact.params_.covs, rtol=1e-7, atol=1e-9)
    assert fast.log_likelihood_ == pytest.approx(exact.log_likelihood_, abs=1e-9)


def test_tight_far_cluster_uses_exact_path():
    rng = np.random.default_rng(4)
    X = np.vstack([rng.normal(0, 1, (200, 2)), 1e4 + 1e-4 * rng.standard_normal((200, 2))])
    g = GMM(n_components=2, reg_covar=0.0, rng=0).fit(X)
    tight = int(np.argmax(g.params_.means[:, 0]))
    np.testing.assert_allclose(np.diag(g.params_.covs[tight]), np.var(X[200:], axis=0), rtol=1e-6)


def test_eig_bounds_respected(data):
    g = GMM(n_components=3, eig_bounds=(0.7, 0.9), rng=5).fit(data)
    w = np.linalg.eigvalsh(g.params_.covs)
    assert w.min() >= 0.7 - 1e-9 and w.max() <= 0.9 + 1e-9
    g2 = GMM(n_components=3, eig_bounds=(0.75, None), rng=5).fit(data)
    assert np.linalg.eigvalsh(g2.params_.covs).min() >= 0.75 - 1e-9


def test_n_init_keeps_best_and_is_reproducible(data):
    one = GMM(n_components=5, n_init=1, rng=7).fit(data)
    many = GMM(n_components=5, n_init=4, rng=7).fit(data)
    assert many.log_likelihood_ >= one.log_likelihood_ - 1e-12
    again = GMM(n_components=5, n_init=4, rng=7).fit(data)
    np.testing.assert_array_equal(many.params_.means, again.params_.means)


def test_convergence_warning():
    X = GMM.from_params(TRUE).sample(300, rng=0)
    with pytest.warns(ConvergenceWarning, match="did not converge within max_iter=1"):
        g = GMM(n_components=3, max_iter=1, tol=0.0, rng=0).fit(X)
    assert not g.converged_ and g.n_iter_ == 1


def test_sample_reproducible_and_moments():
    g = GMM.from_params(TRUE)
    a = g.sample(20000, rng=1)
    np.testing.assert_array_equal(a, g.sample(20000, rng=1))
    np.testing.assert_allclose(a.mean(0), TRUE.priors @ TRUE.means, atol=0.1)


def test_kmeans_finds_separated_centers():
    rng = np.random.default_rng(8)
    centers = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0], [10.0, 10.0]])
    X = np.vstack([c + 0.3 * rng.standard_normal((100, 2)) for c in centers])
    found, labels = kmeans(X, 4, rng, n_iter=20)
    idx = _match(found, centers)
    np.testing.assert_allclose(found[idx], centers, atol=0.1)
    assert np.bincount(labels).tolist() == [100] * 4


def test_save_load_round_trip(tmp_path, data):
    g = GMM(n_components=3, eig_bounds=(1e-3, None), rng=9).fit(data)
    path = g.save(tmp_path / "gmm")
    back = lfdkit.load(path)
    assert isinstance(back, GMM)
    np.testing.assert_array_equal(back.params_.covs, g.params_.covs)
    np.testing.assert_array_equal(back.params_.priors, g.params_.priors)
    assert back.eig_bounds == (1e-3, None)
    assert back.score(data) == g.score(data)


def test_params_transform_and_marginal():
    A, b = np.array([[0.0, 2.0], [1.0, 0.0]]), np.array([1.0, -1.0])
    t = TRUE.transform(A, b)
    np.testing.assert_allclose(t.means[1], A @ TRUE.means[1] + b)
    np.testing.assert_allclose(t.covs[2], A @ TRUE.covs[2] @ A.T)
    m = TRUE.marginal([1])
    np.testing.assert_allclose(m.covs[:, 0, 0], TRUE.covs[:, 1, 1])
    x = np.array([[0.5, 1.5]])
    assert gmm_logpdf(TRUE, x)[0] == pytest.approx(np.log(sum(
        w * multivariate_normal(mu, c).pdf(x[0]) for w, mu, c in zip(TRUE.priors, TRUE.means, TRUE.covs))))
    assert not TRUE.means.flags.writeable


def test_bad_inputs_raise(data):
    with pytest.raises(ValueError, match="n_components=5 must be <= the number of samples, got 4"):
        GMM(n_components=5).fit(data[:4])
    bad = data[:50].copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="X must be finite, got 1 NaN"):
        GMM(n_components=2).fit(bad)
    with pytest.raises(ValueError, match="eig_bounds lower must be finite and > 0"):
        GMM(n_components=2, eig_bounds=(0.0, 1.0)).fit(data)
    with pytest.raises(ValueError, match="eig_bounds upper must be finite and > 0"):
        GMM(n_components=2, eig_bounds=(None, -1.0)).fit(data)
    with pytest.raises(ValueError, match="lower < upper"):
        GMM(n_components=2, eig_bounds=(2.0, 1.0)).fit(data)
    with pytest.raises(ValueError, match="n_components must be an integer >= 1, got 0"):
        GMM(n_components=0).fit(data)
    with pytest.raises(ValueError, match=r"X must have shape \(n, 2\), got shape \(3, 3\)"):
        GMM(n_components=2, rng=0).fit(data).score(np.zeros((3, 3)))
    with pytest.raises(NotFittedError, match="not fitted yet"):
        GMM(n_components=2).score(data)
    with pytest.raises(ValueError, match="priors must sum to 1"):
        GMMParams(np.array([0.5, 0.6]), np.zeros((2, 1)), np.ones((2, 1, 1)))
    with pytest.raises(ValueError, match=r"covs\[0\] must be symmetric positive definite, got smallest eigenvalue -1"):
        GMMParams(np.array([1.0]), np.zeros((1, 2)), -np.eye(2)[None])
    with pytest.raises(ValueError, match="max_components=4 must be <= the number of samples, got 3"):
        GMM(n_components="bic", max_components=4).fit(data[:3])
    with pytest.raises(ValueError, match="n_components must be an integer >= 1 or 'bic'"):
        GMM(n_components="aic").fit(data)


@pytest.mark.parametrize("unit", [1e-6, 1e-3, 1.0, 1e3, 1e6])
def test_fit_and_gmr_scale_with_the_unit_of_the_data(unit):
    """reg_covar is relative: the same motion in any unit gives the same mixture and predictions."""
    from lfdkit.stats.gmr import gmr

    rng = np.random.default_rng(11)
    t = np.tile(np.linspace(0.0, 1.0, 100), 3)
    x = np.stack([np.sin(3 * t), t * t + 0.3 * np.cos(5 * t)], axis=1) + 1e-3 * rng.standard_normal((t.size, 2))
    Z = np.column_stack([t, x])
    reg = 1e-2  # large enough that an absolute ridge would change the fit between units
    ref = GMM(n_components=4, reg_covar=reg, n_init=2, rng=0).fit(Z)
    scaled = GMM(n_components=4, reg_covar=reg, n_init=2, rng=0).fit(Z * unit)
    np.testing.assert_allclose(scaled.params_.priors, ref.params_.priors, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(scaled.params_.means / unit, ref.params_.means, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(scaled.params_.covs / unit**2, ref.params_.covs, rtol=1e-8, atol=1e-14)
    q = np.linspace(0.0, 1.0, 37)[:, None]
    mean_ref, cov_ref = gmr(ref.params_, q, [0], [1, 2])
    mean_s, cov_s = gmr(scaled.params_, q * unit, [0], [1, 2])
    np.testing.assert_allclose(mean_s / unit, mean_ref, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(cov_s / unit**2, cov_ref, rtol=1e-8, atol=1e-14)
    assert scaled.n_iter_ == ref.n_iter_


def test_estimator_contract():
    from lfdkit.core.estimator import Estimator, clone

    g = GMM(n_components="bic", max_components=4, reg_covar=1e-3, rng=3)
    assert isinstance(g, Estimator)
    assert g.get_params()["max_components"] == 4
    assert repr(g) == "GMM(n_components='bic', max_components=4, reg_covar=0.001, rng=3)"
    assert clone(g).get_params() == g.get_params()
    with pytest.raises(TypeError):
        GMM(3)
    assert not hasattr(g, "params_")
