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


def _rec(recognizer, **params):
    """A recognizer with the fixture's library and objects and other parameters (not fitted)."""
    return OnlineRecognizer(library=recognizer.library, objects=recognizer.objects, **params)


@pytest.fixture(scope="module")
def recognizer():
    lib = {name: ClosedLoopDMP(n_hidden=6, stiffness=25.0, cutoff_hz=None, max_iter=80, rng=0).fit(_action_demos(side))
           for name, side in (("up", 1.0), ("down", -1.0), ("straight", 0.0))}
    return OnlineRecognizer(library=lib, objects={"origin": np.zeros(2), "far": np.array([0.0, 1.5])}, threshold=0.1,
                            margin=0.5).fit()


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
        OnlineRecognizer(library={}, objects={"o": np.zeros(2)}).fit()


def test_path_distances_match_brute_force():
    from lfdkit.recognition import path_distances

    rng = np.random.default_rng(3)
    obs, paths = rng.normal(size=(7, 2)), rng.normal(size=(2, 12, 2))
    brute = np.array([[np.min(np.linalg.norm(paths[p] - o, axis=1)) for p in range(2)] for o in obs])
    np.testing.assert_allclose(path_distances(obs, paths, "path"), brute, atol=1e-12)
    np.testing.assert_allclose(path_distances(obs, paths, "time"), np.linalg.norm(paths[:, :7] - obs[None], axis=2).T)


@pytest.mark.parametrize("name,side", [("up", 1.0), ("down", -1.0)])
def test_evidence_rule_with_path_metric_tolerates_a_slower_demonstrator(recognizer, name, side):
    rec = _rec(recognizer, metric="path", evidence=0.3).fit()
    obs = _action_demos(side, n=1, seed=12, noise=0.002)[0]
    t_slow = np.linspace(0, 1.0, 141)  # the same path, 40 % slower
    slow = np.stack([np.interp(t_slow, np.linspace(0, 1, obs.n_samples), obs.x[:, j]) for j in range(2)], axis=1)
    res = rec.recognize(slow, dt=0.01)
    assert (res.action, res.object) == (name, "origin")
    assert res.decided and res.fraction_observed < 0.75
    # the time-aligned error blames the slower timing: its error on the right pair is larger
    timed = _rec(recognizer, metric="time", evidence=0.3).fit().recognize(slow, dt=0.01)
    i = res.pairs.index((name, "origin"))
    assert res.errors[-1, i] < 0.5 * timed.errors[-1, i]
    with pytest.raises(ValueError, match="metric must be"):
        _rec(recognizer, metric="dtw").fit()


def test_causal_state_estimate_is_exact_on_quadratics_and_causal():
    from lfdkit.recognition import causal_state_estimate

    t = np.arange(30) * 0.01
    x = np.c_[1.0 + 2.0 * t - 3.0 * t**2, 0.5 * t**2]
    X, V = causal_state_estimate(x, 0.01, window=7, xdot0=[2.0, 0.0])
    np.testing.assert_allclose(X, x, atol=1e-10)
    # exact once three samples allow the quadratic fit (sample 1 has a two-point difference)
    np.testing.assert_allclose(V[2:], np.c_[2.0 - 6.0 * t, t][2:], atol=1e-8)
    np.testing.assert_allclose(V[1], (x[1] - x[0]) / 0.01, atol=1e-10)
    later = x.copy()
    later[20:] += 5.0  # a change in the future does not alter the past estimates
    X2, V2 = causal_state_estimate(later, 0.01, window=7)
    np.testing.assert_allclose(V2[:20], causal_state_estimate(x, 0.01, window=7)[1][:20])


def test_continuation_distances_vanish_for_the_models_own_rollout(recognizer):
    from lfdkit.recognition import continuation_distances

    model = recognizer.library["up"]
    traj = model.rollout(np.array([1.0, 0.05]), np.zeros(2), dt=0.01, n_steps=60)
    x, v = traj.x[0], traj.xdot[0]
    sq, cov = continuation_distances(model, np.zeros(2), x, x, v, 0.01, horizon=8)
    assert np.all(sq < 1e-13)  # round-off of the expanded squared distance
    np.testing.assert_array_equal(cov[1:9], np.arange(1, 9))
    assert np.all(cov[9:] == 8) and cov[0] == 0
    other = continuation_distances(recognizer.library["down"], np.zeros(2), x, x, v, 0.01, horizon=8)[0]
    assert other[-20:].mean() > 1e-8


@pytest.mark.parametrize("name,side", [("up", 1.0), ("down", -1.0), ("straight", 0.0)])
def test_predictive_rule_recognizes_early_with_a_posterior(recognizer, name, side):
    train = {a: _action_demos(s) for a, s in (("up", 1.0), ("down", -1.0), ("straight", 0.0))}
    rec = _rec(recognizer, predictive=8, confidence=0.99).fit(train)
    assert 0.0 < rec.sigma_ < 0.01
    obs = _action_demos(side, n=1, seed=11, noise=0.002)[0]
    res = rec.recognize(obs.x, dt=0.01)
    assert (res.action, res.object) == (name, "origin")
    assert res.decided and res.fraction_observed < 0.5 and res.confidence >= 0.99
    np.testing.assert_allclose(res.posterior.sum(axis=1), 1.0)
    assert res.posterior[-1, res.pairs.index((name, "origin"))] > 0.99


def test_predictive_rule_needs_a_scale(recognizer):
    rec = _rec(recognizer, predictive=8).fit()
    with pytest.raises(ValueError, match="needs the error scale"):
        rec.recognize(_action_demos(1.0, n=1)[0].x, dt=0.01)
    with pytest.raises(ValueError, match="confidence must be in"):
        _rec(recognizer, predictive=8, confidence=1.0).fit()
    with pytest.raises(ValueError, match="window must be an integer >= 2"):
        _rec(recognizer, predictive=8, window=1).fit()
    with pytest.raises(ValueError, match="calibrating on training data needs the predictive rule"):
        _rec(recognizer).fit({"up": _action_demos(1.0)})


def test_first_state_distances_vanish_for_the_models_own_rollout(recognizer):
    from lfdkit.recognition import first_state_distances

    model = recognizer.library["up"]
    traj = model.rollout(np.array([1.0, 0.05]), np.zeros(2), dt=0.01, n_steps=60).x[0]
    d = first_state_distances(model, np.zeros(2), traj, 0.01)
    assert d.shape == (61,) and np.all(d < 1e-12)
    other = first_state_distances(recognizer.library["down"], np.zeros(2), traj, 0.01)
    assert other[0] == 0.0 and other[-20:].mean() > 1e-3


@pytest.mark.parametrize("name,side", [("up", 1.0), ("down", -1.0)])
def test_predictive_rule_with_first_state_evidence_and_log_margin(recognizer, name, side):
    train = {a: _action_demos(s) for a, s in (("up", 1.0), ("down", -1.0), ("straight", 0.0))}
    rec = _rec(recognizer, predictive=8, first_weight=0.3, log_margin=3.0).fit(train)
    assert 0.0 < rec.sigma_first_ < 0.05
    obs = _action_demos(side, n=1, seed=11, noise=0.002)[0]
    res = rec.recognize(obs.x, dt=0.01)
    assert (res.action, res.object) == (name, "origin")
    assert res.decided and res.fraction_observed < 0.5
    ll_gap = np.sort(np.log(res.posterior[res.step]))[-2:]
    assert ll_gap[1] - ll_gap[0] >= 3.0 - 1e-9  # the margin held at the decision (posterior ratio = likelihood ratio)
    if res.step > 2:
        prev = np.sort(np.log(res.posterior[res.step - 1]))[-2:]
        assert prev[1] - prev[0] < 3.0  # and not one sample earlier


def test_first_weight_and_log_margin_validation(recognizer):
    with pytest.raises(ValueError, match="first_weight"):
        _rec(recognizer, predictive=8, first_weight=-1.0).fit()
    with pytest.raises(ValueError, match="log_margin"):
        _rec(recognizer, predictive=8, log_margin=0.0).fit()
    rec = _rec(recognizer, predictive=8, sigma=0.01, first_weight=1.0).fit()
    with pytest.raises(ValueError, match="first-rollout scale"):
        rec.recognize(_action_demos(1.0, n=1)[0].x, dt=0.01)


def test_shrink_variances_is_a_geometric_interpolation():
    from lfdkit.recognition import shrink_variances

    own = np.array([1.0, 4.0, 0.25])
    np.testing.assert_allclose(shrink_variances(own, 2.0, 0.0), own)
    np.testing.assert_allclose(shrink_variances(own, 2.0, 1.0), 2.0)
    np.testing.assert_allclose(shrink_variances(own, 2.0, 0.5), np.sqrt(own * 2.0))
    with pytest.raises(ValueError, match="shrinkage must be in"):
        shrink_variances(own, 2.0, 1.5)
    with pytest.raises(ValueError, match="variances must be positive"):
        shrink_variances(np.array([1.0, 0.0]), 2.0, 0.5)


def test_per_action_scales_match_single_action_calibration(recognizer):
    train = {a: _action_demos(s) for a, s in (("up", 1.0), ("down", -1.0), ("straight", 0.0))}
    rec = _rec(recognizer, predictive=8, shrinkage=0.0).fit(train)
    pooled = _rec(recognizer, predictive=8).fit(train)
    assert rec.sigma_ == pytest.approx(pooled.sigma_)
    np.testing.assert_allclose(list(pooled.sigma_by_action_.values()), pooled.sigma_, rtol=1e-12)
    for a in train:
        alone = _rec(recognizer, predictive=8).fit({a: train[a]})
        assert rec.sigma_by_action_[a] == pytest.approx(alone.sigma_, rel=1e-10)
        assert rec.sigma_first_by_action_[a] == pytest.approx(alone.sigma_first_, rel=1e-10)
    with pytest.raises(ValueError, match="shrinkage must be in"):
        _rec(recognizer, predictive=8, shrinkage=-0.1).fit()


def test_per_action_rule_reduces_to_pooled_with_equal_scales_and_recognizes(recognizer):
    train = {a: _action_demos(s) for a, s in (("up", 1.0), ("down", -1.0), ("straight", 0.0))}
    obs = _action_demos(-1.0, n=1, seed=11, noise=0.002)[0]
    rec = _rec(recognizer, predictive=8, first_weight=0.5, log_margin=2.5, shrinkage=0.25, sigma=0.01,
               sigma_first=0.01).fit()
    with pytest.raises(ValueError, match="per-action scales"):
        rec.recognize(obs.x, dt=0.01)
    rec = _rec(recognizer, predictive=8, first_weight=0.5, log_margin=2.5, shrinkage=0.25)
    rec.fit(train)
    res = rec.recognize(obs.x, dt=0.01)
    assert (res.action, res.object) == ("down", "origin") and res.decided and res.fraction_observed < 0.5
    pooled = _rec(recognizer, predictive=8, first_weight=0.5, log_margin=2.5).fit(train)
    rec.sigma_by_action_ = {a: pooled.sigma_ for a in train}  # equal scales: the normaliser cancels
    rec.sigma_first_by_action_ = {a: pooled.sigma_first_ for a in train}
    np.testing.assert_allclose(rec.recognize(obs.x, dt=0.01).posterior, pooled.recognize(obs.x, dt=0.01).posterior,
                               rtol=1e-9, atol=1e-300)


def test_first_library_imagines_the_first_state_path_with_other_models(recognizer):
    from lfdkit.dmp import DMP

    train = {a: _action_demos(s) for a, s in (("up", 1.0), ("down", -1.0), ("straight", 0.0))}
    dmps = {a: DMP(n_basis=15, stiffness=25.0, multi="optimization").fit(d) for a, d in train.items()}
    rec = _rec(recognizer, predictive=8, first_weight=0.5, log_margin=2.5, first_library=dmps).fit(train)
    own = _rec(recognizer, predictive=8, first_weight=0.5, log_margin=2.5).fit(train)
    assert rec.sigma_ == pytest.approx(own.sigma_)  # the continuations still come from the library
    assert rec.sigma_first_ != pytest.approx(own.sigma_first_)  # the first-state path does not
    obs = _action_demos(1.0, n=1, seed=11, noise=0.002)[0]
    res = rec.recognize(obs.x, dt=0.01)
    assert (res.action, res.object) == ("up", "origin") and res.decided and res.fraction_observed < 0.5
    with pytest.raises(ValueError, match="first_library must hold a model for every action.*straight"):
        _rec(recognizer, predictive=8, first_library={a: dmps[a] for a in ("up", "down")}).fit()


def test_recognizing_at_another_rate_than_the_training_warns(recognizer):
    train = {a: _action_demos(s) for a, s in (("up", 1.0), ("down", -1.0), ("straight", 0.0))}
    rec = _rec(recognizer, predictive=8).fit(train)
    assert rec.calibration_dt_ == pytest.approx(0.01)
    obs = _action_demos(1.0, n=1, seed=11)[0].x
    with pytest.warns(UserWarning, match="calibrated at dt = 0.01"):
        rec.recognize(obs[::2], dt=0.02)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rec.recognize(obs, dt=0.01)  # same rate: silent
