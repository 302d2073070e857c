"""Online recognition picks the right action on clearly separated synthetic actions."""

import numpy as np
import pytest

from lfdkit.core.demonstration import Demonstration, DemoSet
from lfdkit.dmp import ClosedLoopDMP
from lfdkit.recognition import OnlineRecognizer


def _action_demos(side, n=5, seed=0, noise=0.0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1.0, 101)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    demos = []
    for _ in range(n):
        x0 = np.array([rng.uniform(0.9, 1.1), rng.uniform(-0.1, 0.1)])
        x = x0[None] * (1 - s[:, None]) + np.c_[np.zeros_like(s), side * 0.4 * np.sin(np.pi * s)]
        demos.append(Demonstration(t=t, x=x + rng.normal(0, noise, x.shape)))
    return DemoSet(tuple(demos), dt=0.01)


@pytest.fixture(scope="module")
def recognizer():
    lib = {name: ClosedLoopDMP(n_hidden=6, K=25.0, cutoff_hz=None, max_iter=80, rng=0).fit(_action_demos(side))
           for name, side in (("up", 1.0), ("down", -1.0), ("straight", 0.0))}
    return OnlineRecognizer(lib, {"origin": np.zeros(2), "far": np.array([0.0, 1.5])}, threshold=0.1, margin=0.5)


@pytest.mark.parametrize("name,side", [("up", 1.0), ("down", -1.0), ("straight", 0.0)])
def test_recognizes_the_right_action_early(recognizer, name, side):
    obs = _action_demos(side, n=1, seed=11, noise=0.002)[0]
    res = recognizer.recognize(obs.x, dt=0.01)
    assert (res.action, res.object) == (name, "origin")
    assert res.decided and res.fraction_observed < 0.5
    assert 0.0 < res.confidence <= 1.0
    assert res.errors.shape == (obs.n_samples, 6)


def test_threshold_blocks_decisions_on_unknown_motion(recognizer):
    t = np.linspace(0, 1.0, 101)
    weird = np.c_[1.0 + 3.0 * t, -2.0 * t]  # moves fast away from every goal
    res = recognizer.recognize(weird, dt=0.01)
    assert not res.decided and res.fraction_observed == 1.0


def test_unknown_action_names_raise(recognizer):
    obs = _action_demos(1.0, n=1)[0].x
    with pytest.raises(ValueError, match="unknown action name"):
        recognizer.recognize(obs, dt=0.01, actions=["jump"])
    with pytest.raises(ValueError, match="observed must have shape"):
        recognizer.recognize(np.zeros((10, 3)), dt=0.01)
    with pytest.raises(ValueError, match="at least one action"):
        OnlineRecognizer({}, {"o": np.zeros(2)})
