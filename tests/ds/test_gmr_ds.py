"""GMRDS: the GMR velocity field reproduces a known linear field and survives save/load."""

import numpy as np
import pytest

import lfdkit
from lfdkit import DemoSet
from lfdkit.core.validation import NotFittedError
from lfdkit.ds import GMRDS


def _linear_demos(rng, A, n_demos=4, n=200, dt=0.01):
    demos = []
    for _ in range(n_demos):
        x = np.empty((n, 2))
        x[0] = rng.uniform(-1, 1, 2) * 5
        for i in range(n - 1):
            x[i + 1] = x[i] + dt * (A @ x[i])
        demos.append(lfdkit.Demonstration(t=np.arange(n) * dt, x=x, xdot=x @ A.T))
    return DemoSet(tuple(demos), name="linear", dt=dt)


def test_gmr_ds_recovers_linear_field_and_round_trips(tmp_path):
    rng = np.random.default_rng(0)
    A = np.array([[-1.0, -2.0], [2.0, -1.0]])
    demos = _linear_demos(rng, A)
    model = GMRDS(n_components=3, rng=1).fit(demos)
    X = demos.stacked("x")
    V = model.velocity(X)
    rel = np.linalg.norm(V - X @ A.T) / np.linalg.norm(X @ A.T)
    assert rel < 0.05
    path = model.save(tmp_path / "m.npz")
    loaded = lfdkit.load(path)
    np.testing.assert_allclose(loaded.velocity(X), V, rtol=1e-12, atol=1e-12)
    assert loaded.velocity(X[0]).shape == (2,)
    cov = loaded.velocity_covariance(X[:5])
    assert cov.shape == (5, 2, 2)


def test_gmr_ds_errors():
    with pytest.raises(NotFittedError, match="not fitted"):
        GMRDS().velocity(np.zeros((1, 2)))
    rng = np.random.default_rng(0)
    demos = _linear_demos(rng, -np.eye(2), n_demos=2, n=50)
    model = GMRDS(n_components=2, rng=0).fit(demos)
    with pytest.raises(ValueError, match=r"shape \(n, 2\)"):
        model.velocity(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="n_components"):
        GMRDS(n_components=0).fit(demos)
    with pytest.raises(ValueError, match="DemoSet"):
        GMRDS().fit(np.zeros((10, 2)))
