"""OnlineRecognizer refuses observations whose path errors overflow float64 (instead of deciding on NaN
errors), and a sampling period that would make the imagined rollouts unbounded."""

import numpy as np
import pytest

from lfdkit.core.demonstration import Demonstration, DemoSet
from lfdkit.dmp import ClosedLoopDMP
from lfdkit.recognition import OnlineRecognizer


@pytest.fixture(scope="module")
def recognizers():
    t = np.linspace(0, 1.0, 41)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    lib = {}
    for name, side in (("up", 1.0), ("down", -1.0)):
        x = np.array([1.0, 0.0])[None] * (1 - s[:, None]) + np.c_[np.zeros_like(s), side * 0.4 * np.sin(np.pi * s)]
        lib[name] = ClosedLoopDMP(n_hidden=3, stiffness=25.0, cutoff_hz=None, max_iter=5, rng=0).fit(
            DemoSet((Demonstration(t=t, x=x),), dt=0.025))
    objects = {"origin": np.zeros(2)}
    return (OnlineRecognizer(library=lib, objects=objects).fit(),
            OnlineRecognizer(library=lib, objects=objects, predictive=4, sigma=0.05).fit())


def test_observations_beyond_float64_range_raise(recognizers):
    obs = np.array([[1.0, 0.0], [0.9, 0.1], [1e200, 1e200], [0.7, 0.1]])
    for rec in recognizers:
        assert np.isfinite(rec.recognize(obs[[0, 1, 3]], dt=0.025).errors).all()
        with pytest.raises(ValueError, match=r"the path error of the imagined .* is not finite at observed\[2\]"):
            rec.recognize(obs, dt=0.025)


def test_a_huge_sampling_period_is_refused_before_the_rollouts(recognizers):
    obs = np.array([[1.0, 0.0], [0.9, 0.1], [0.8, 0.1]])
    first, predictive = recognizers
    assert np.isfinite(first.recognize(obs, dt=1e300).errors).all()  # diverged rollouts are frozen, finite
    # the continuations subdivide dt into the models' training period: 4e301 steps, refused up front
    with pytest.raises(ValueError, match="GiB, over the limit"):
        predictive.recognize(obs, dt=1e300)
