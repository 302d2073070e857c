import warnings

import numpy as np
import pytest

from lfdkit.datasets.mocap import load_deepmimic_clip
from lfdkit.subspace.retargeting import retarget_deepmimic
from lfdkit.subspace.eigenposes import Eigenposes, pca_fit


@pytest.fixture(scope="module")
def angles():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return retarget_deepmimic(load_deepmimic_clip("walk")).angles


def test_pca_round_trip_on_the_walk_clip(angles):
    eig = Eigenposes(n_components=3).fit(angles)
    assert eig.explained_variance_ratio_.sum() > 0.9
    assert np.all(np.diff(eig.explained_variance_ratio_) <= 0)
    # stated error: 3 eigenposes reproduce the walk within 3 degrees RMS
    assert np.rad2deg(eig.reconstruction_rmse(angles)) < 3.0
    # more components -> smaller error; all 20 -> exact
    assert Eigenposes(n_components=6).fit(angles).reconstruction_rmse(angles) < eig.reconstruction_rmse(angles)
    assert Eigenposes(n_components=20).fit(angles).reconstruction_rmse(angles) < 1e-10


def test_pca_matches_scikit_learn(angles):
    from sklearn.decomposition import PCA

    mean, comps, ratio = pca_fit(angles, 3)
    sk = PCA(3).fit(angles)
    np.testing.assert_allclose(ratio, sk.explained_variance_ratio_, rtol=1e-8)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", comps, sk.components_)), 1.0, atol=1e-8)
    np.testing.assert_allclose(comps @ comps.T, np.eye(3), atol=1e-12)


def test_isomap_reducer_has_an_inverse(angles):
    eig = Eigenposes(n_components=3, reducer="isomap", n_neighbors=6).fit(angles)
    Y = eig.transform(angles)
    assert Y.shape == (38, 3)
    # the fitted RBF inverse interpolates the training postures
    assert np.rad2deg(eig.reconstruction_rmse(angles)) < 1.0


def test_bad_input():
    with pytest.raises(ValueError, match="n_components"):
        Eigenposes(n_components=0).fit(np.zeros((10, 4)))
    with pytest.raises(ValueError, match="reducer"):
        Eigenposes(n_components=2, reducer="tsne").fit(np.random.default_rng(0).normal(size=(10, 4)))
    eig = Eigenposes(n_components=2).fit(np.random.default_rng(0).normal(size=(10, 4)))
    with pytest.raises(ValueError, match=r"X must have shape \(n, 4\)"):
        eig.transform(np.zeros((3, 5)))
