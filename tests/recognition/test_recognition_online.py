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


def test_path_distances_match_brute_force():
    from lfdkit.recognition import path_distances

    rng = np.random.default_rng(3)
    obs, paths = rng.normal(size=(7, 2)), rng.normal(size=(2, 12, 2))
    brute = np.array([[np.min(np.linalg.norm(paths[p] - o, axis=1)) for p in range(2)] for o in obs])
    np.testing.assert_allclose(path_distances(obs, paths, "path"), brute, atol=1e-12)
    np.testing.assert_allclose(path_distances(obs, paths, "time"), np.linalg.norm(paths[:, :7] - obs[None], axis=2).T)


@pytest.mark.parametrize("name,side", [("up", 1.0), ("down", -1.0)])
def test_evidence_rule_with_path_metric_tolerates_a_slower_demonstrator(recognizer, name, side):
    rec = OnlineRecognizer(recognizer.library, recognizer.objects, metric="path", evidence=0.3)
    obs = _action_demos(side, n=1, seed=12, noise=0.002)[0]
    t_slow = np.linspace(0, 1.0, 141)  # the same path, 40 % slower
    slow = np.stack([np.interp(t_slow, np.linspace(0, 1, obs.n_samples), obs.x[:, j]) for j in range(2)], axis=1)
    res = rec.recognize(slow, dt=0.01)
    assert (res.action, res.object) == (name, "origin")
    assert res.decided and res.fraction_observed < 0.75
    # the time-aligned error blames the slower timing: its error on the right pair is larger
    timed = OnlineRecognizer(recognizer.library, recognizer.objects, metric="time", evidence=0.3).recognize(slow, dt=0.01)
    i = res.pairs.index((name, "origin"))
    assert res.errors[-1, i] < 0.5 * timed.errors[-1, i]
    with pytest.raises(ValueError, match="metric must be"):
        OnlineRecognizer(recognizer.library, recognizer.objects, metric="dtw")
