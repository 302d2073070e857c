"""A GMM file re-checked on load (priors on the simplex, SPD covariances, n_components consistent with
the arrays), and GMM / GMR queries beyond the range float64 represents raise ValueError naming the
query instead of returning NaN or -inf."""


import numpy as np
import pytest

import lfdkit
from lfdkit.core.serialization import ModelFileError
from lfdkit.stats.gmm import GMM
from lfdkit.stats.gmr import gmr, gmr_condition, gmr_mean, gmr_mean_precomputed, precompute_gmr, responsibilities
from model_file_tools import rewrite
from model_file_tools import set_entry as _set


@pytest.fixture(scope="module")
def gmm():
    rng = np.random.default_rng(0)
    X = np.concatenate([rng.normal(c, 0.3, (80, 2)) for c in ([0.0, 0.0], [3.0, 1.0], [0.0, 3.0])])
    return GMM(n_components=3, n_init=2, rng=0).fit(X)


@pytest.fixture(scope="module")
def gmm_file(gmm, tmp_path_factory):
    return gmm.save(tmp_path_factory.mktemp("gmm") / "gmm.npz")


@pytest.mark.parametrize("arrays, params, condition", [
    ({"priors": _set(0, np.nan)}, None, "priors must be finite"),
    ({"priors": lambda p: np.array([-0.2, 0.6, 0.6])}, None, r"priors must be >= 0.*priors\[0\] = -0.2"),
    ({"priors": lambda p: p * 1.1}, None, "priors must sum to 1"),
    ({"covs": _set(1, np.diag([1.0, -0.5]))}, None, r"covs\[1\] must be symmetric positive definite"),
    ({"covs": _set((2, 0, 1), 5.0)}, None, r"covs\[2\] must be symmetric"),
    ({"means": _set((0, 0), np.inf)}, None, "means must be finite"),
    ({"covs": lambda c: c[:2]}, None, r"covs must have shape \(3, "),
    (None, {"n_components": 4}, "'n_components' must be 'bic' or the number of stored components 3"),
    (None, {"n_components": "many"}, "'n_components' must be 'bic'"),
])
def test_gmm_load_rejects_a_tampered_file_naming_the_condition(gmm_file, tmp_path, arrays, params, condition):
    lfdkit.load(rewrite(gmm_file, tmp_path / "same.npz"))
    with pytest.raises(ModelFileError, match=condition):
        lfdkit.load(rewrite(gmm_file, tmp_path / "bad.npz", arrays, params))


def test_gmm_queries_beyond_the_representable_range_raise(gmm):
    far = np.array([[0.0, 0.0], [1e300, 1e300]])
    for query in (gmm.score_samples, gmm.predict_proba, gmm.predict, gmm.score, gmm.bic):
        with pytest.raises(ValueError, match=r"log-density of the mixture is not finite at X\[1\]"):
            query(far)
    assert np.isfinite(gmm.score_samples(far[:1])).all()
    assert np.isfinite(gmm.score_samples([[1e6, -1e6]])).all()  # far but representable


def test_gmr_queries_beyond_the_representable_range_raise(gmm):
    p = gmm.params_
    pre = precompute_gmr(p, [0], [1])
    for call in (lambda x: gmr_mean(pre, x), lambda x: gmr(pre, x), lambda x: gmr(p, x, [0], [1]),
                 lambda x: responsibilities(pre, x), lambda x: gmr_condition(pre, x[0])):
        with pytest.raises(ValueError, match=r"not finite at X_in\[0\]|not finite at x_in\[0\]"):
            call(np.array([[1e300]]))
        call(np.array([[1.0]]))  # an ordinary query still answers
    # the unchecked fast path of the rollouts returns NaN there (a rollout flags it as divergence)
    assert np.isnan(gmr_mean_precomputed(pre, np.array([[1e300]]))).all()
    assert np.isfinite(gmr_mean(pre, np.array([[1e6]]))).all()


def test_gmm_from_dict_type_checks_its_parameters(gmm):
    params, arrays = gmm.to_dict()
    for key, value, condition in (("max_iter", float("inf"), "'max_iter' must be an integer"),
                                  ("reg_covar", None, "'reg_covar' must be a finite number"),
                                  ("tol", -1.0, "'tol' must be >= 0"),
                                  ("converged", "yes", "'converged' must be true or false"),
                                  ("eig_bounds", [1.0], "'eig_bounds' must be null or"),
                                  ("bic_scores", {"x": 1}, "'bic_scores' must map K to a number")):
        with pytest.raises(ValueError, match=condition):  # were OverflowError / TypeError, or accepted
            GMM.from_dict({**params, key: value}, arrays)


def test_gmm_sample_is_bounded_before_it_starts(gmm):
    with pytest.raises(ValueError, match=r"drawing 1000000000000 samples of a 2-D GMM would take 6.71e\+04 GiB"):
        gmm.sample(10**12)  # was a MemoryError
    with pytest.raises(ValueError, match="over the limit"):
        gmm.sample(100, max_bytes=100)
    assert gmm.sample(5, rng=0).shape == (5, 2)
